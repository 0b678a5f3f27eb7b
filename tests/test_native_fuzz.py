"""Random call sequences and values against every native FMU, FMI 2.0 and FMI 3.0, from a C
program (tests/chost/fuzz.c): every call returns OK, Warning, Discard or Error (never Fatal,
never a crash), wrong GUIDs and event mode are refused, and the fuzzing gets as far as
successful steps. Then the same with the FMUs and the fuzzer built with
-fsanitize=address,undefined,float-cast-overflow (any memory error or undefined behaviour, a
double too large for the integer it is cast to included, aborts the run), and the native pool
once through the C host under the sanitizers, equal to our master's run bit for bit. The
fuzzer's values include the edges of double (+-inf, NaN, +-1e308, +-DBL_MAX, denormals), set on
the inputs before most steps; the Sonar at such positions equals its Python twin step by step,
and so do the navigators (LMS, sliding-mode, EKF) fed such ranges, speeds and angles.
"""

import os
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from auvnav.cosim.master import simulate_system
from auvnav.cosim.native import build_native_fmus, cc_command, find_cc, fmi_headers_dir

import chost_tools as ct
from reliability import check_row
from native_helpers import NATIVE_MODELS, SYSTEMS, same

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
SANITIZE = ["-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g"]
ASAN_ENV = {"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=23",
            "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=24"}


def _compile_fuzzer(out: Path, flags=()) -> Path:
    subprocess.run([*cc_command(), "-std=c99", "-O1", "-Wall", "-Wextra", *flags, f"-I{fmi_headers_dir()}", "-o", str(out),
                    str(REPO / "tests" / "chost" / "fuzz.c"), "-ldl", "-lm"], check=True, capture_output=True, text=True)
    return out


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory):
    if not find_cc():
        pytest.skip("no C compiler (cc on PATH)")
    return _compile_fuzzer(tmp_path_factory.mktemp("fuzz") / "fuzz")


def _sanitizers_work(tmp: Path) -> bool:
    src = tmp / "t.c"
    src.write_text("int main(void) { return 0; }\n")
    p = subprocess.run([*cc_command(), *SANITIZE, "-o", str(tmp / "t"), str(src)], capture_output=True)
    return p.returncode == 0 and subprocess.run([str(tmp / "t")], capture_output=True).returncode == 0


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory, fmu_dir, native_fmu3_dir):
    """The fuzzer, the C host and the native FMUs (FMI 2 and 3) built with ASan and UBSan."""
    if not find_cc():
        pytest.skip("no C compiler (cc on PATH)")
    tmp = tmp_path_factory.mktemp("asan")
    if not _sanitizers_work(tmp):
        pytest.skip("the C compiler cannot build with -fsanitize=address,undefined (libasan/libubsan missing)")
    fmus = {2: build_native_fmus(fmu_dir, 2, python_dir=fmu_dir, out_dir=tmp / "fmi2", extra_flags=SANITIZE),
            3: build_native_fmus(native_fmu3_dir.parent, 3, python_dir=native_fmu3_dir, out_dir=tmp / "fmi3",
                                 extra_flags=SANITIZE)}
    return {"fuzzer": _compile_fuzzer(tmp / "fuzz", SANITIZE),
            "host": ct.compile_host(tmp / "chost", extra_flags=SANITIZE), "fmus": fmus, "tmp": tmp}


# hostile files for the String parameters (the Playback's log_path): long lines, NUL bytes, huge
# numbers, bad UTF-8, no trailing newline, decreasing times, a good log, a folder, a missing file
HOSTILE_LOGS = {
    "good.csv": b"# a log\ntime,bearing_deg,range_ft\n0,1,2\n0.045,3,4\n0.09,5,-1\n",
    "long-line.csv": b"0,1,2\n" + b"7" * 300_000 + b",1,2\n",
    "long-field.csv": b"0,1,2\n1,2," + b"x" * 100_000 + b"\n",
    "nul.csv": b"0,1,2\n1\x00,2,3\n\x00\x00\x00\n",
    "huge.csv": b"0,1e308,2\n1,1e309,3\n" + b"9" * 5000 + b",1,2\n",
    "huge-ok.csv": b"0,1e308,2\n1,-1.7976931348623157e308,4.9e-324\n" + b"1" * 400 + b"e-390,2,3\n",
    "no-newline.csv": b"0,1,2\n1,2,3",
    "bad-utf8.csv": b"0,1,2\n\xe2\x28\xa1,1,2\n",
    "decreasing.csv": b"0,1,2\n1,1,2\n0.5,1,2\n",
    "empty.csv": b"",
    "unicode.csv": "0,\u0661.\u0665,2\u3000\n1_0,1,\ufeff\n".encode(),
}


def _fuzz_args(fmu: Path, where: Path):
    """(library, GUID, real VRs, integer VRs, boolean VRs, real input VRs, resources folder,
    string VRs, string values) of an FMU, its library and resources extracted to ``where``, the
    hostile logs written there."""
    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as z:
        name = next(n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so"))
        lib = where / f"{fmu.stem}-{md.fmiVersion}.so"
        lib.write_bytes(z.read(name))
        resources = where / f"{fmu.stem}-{md.fmiVersion}-resources"
        resources.mkdir(exist_ok=True)
        for n in z.namelist():
            if n.startswith("resources/") and not n.endswith("/"):
                (resources / Path(n).name).write_bytes(z.read(n))
    logs = where / "hostile-logs"
    logs.mkdir(exist_ok=True)
    for n, data in HOSTILE_LOGS.items():
        (logs / n).write_bytes(data)
    values = [str(logs / n) for n in HOSTILE_LOGS] + [str(logs), str(logs / "missing.csv"), ""]

    def vrs(*types, causality=None):
        return ",".join(str(v.valueReference) for v in md.modelVariables
                        if v.type in types and causality in (None, v.causality)) or "-"

    return (str(lib), md.guid, vrs("Real", "Float64"), vrs("Integer", "Int32"), vrs("Boolean"),
            vrs("Real", "Float64", causality="input"), str(resources), vrs("String"), *values)


def _counts(stdout: str) -> dict:
    words = stdout.split()
    return {words[i]: int(words[i + 1]) for i in range(0, len(words) - 1, 2)}


def _fuzz(fuzzer, fmu, version, seed, iterations, tmp_path, env=None):
    lib, guid, reals, ints, bools, inputs, *strings = _fuzz_args(fmu, tmp_path)
    proc = subprocess.run([str(fuzzer), lib, guid, str(version), str(seed), str(iterations), reals, ints, bools, inputs,
                           *strings], capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, f"{fmu.name} FMI {version} seed {seed}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
    counts = _counts(proc.stdout)
    assert counts["fatal"] == 0 and counts["error"] > 100 and counts["ok"] > 100
    assert counts["inits_ok"] > 10 and counts["steps_ok"] > 100, counts      # got to the step mode
    assert counts["messages"] > 0
    return counts


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_random_call_sequences(fuzzer, native_fmu_dir, native_fmu3_dir, model, version, tmp_path):
    fmu = (native_fmu_dir if version == 2 else native_fmu3_dir / "native") / f"{model}.fmu"
    for seed in (1, 2, 3):
        _fuzz(fuzzer, fmu, version, seed, 100_000, tmp_path)


def _learning_env(fmu, env=None) -> dict:
    """The fuzzer's environment with the Navigator's learn_map held true (FUZZ_TRUE): every setup
    the fuzzer gets through learns its map, with the fuzzer's values (+-inf, NaN, huge) on the
    inputs and the learning parameters."""
    vr = next(v.valueReference for v in read_model_description(str(fmu)).modelVariables if v.name == "learn_map")
    return {**(os.environ if env is None else env), "FUZZ_TRUE": str(vr)}


@pytest.mark.parametrize("version", [2, 3])
def test_random_call_sequences_with_map_learning(fuzzer, native_fmu_dir, native_fmu3_dir, version, tmp_path):
    fmu = (native_fmu_dir if version == 2 else native_fmu3_dir / "native") / "Navigator.fmu"
    for seed in (1, 2, 3):
        _fuzz(fuzzer, fmu, version, seed, 100_000, tmp_path, env=_learning_env(fmu))


@pytest.mark.slow      # builds the eight FMUs, the fuzzer and the C host with the sanitizers
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_random_call_sequences_under_sanitizers(sanitized, model, version, tmp_path):
    _fuzz(sanitized["fuzzer"], sanitized["fmus"][version][model], version, 7, 20_000, tmp_path, env=ASAN_ENV)


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_map_learning_call_sequences_under_sanitizers(sanitized, version, tmp_path):
    fmu = sanitized["fmus"][version]["Navigator"]
    _fuzz(sanitized["fuzzer"], fmu, version, 7, 20_000, tmp_path, env=_learning_env(fmu, ASAN_ENV))


@pytest.mark.slow
@pytest.mark.parametrize("system", ["pool", "pool-unmodeled-learn"])
def test_pool_in_c_host_under_sanitizers(sanitized, fmu_dir, tmp_path, system):
    """The pool, and the pool learning its two cylinders (the native map learning under ASan and
    UBSan), in the C host: our master's all-Python run bit for bit."""
    fmus = sanitized["fmus"][2]
    folder = Path(next(iter(fmus.values()))).parent
    plan = tmp_path / "pool.plan"
    columns = ct.write_plan(SYSTEMS / system, [folder, fmu_dir], plan, tmp_path / "fmus")
    proc = ct.run_host(sanitized["host"], plan, tmp_path / "pool.csv", ASAN_ENV)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ours = simulate_system(SYSTEMS / system, build_dir=fmu_dir, algorithm="jacobi", echo_log=False)
    got = ct.read_csv(tmp_path / "pool.csv")
    assert list(got)[1:] == columns == list(ours.columns)
    assert all(same(got[c], ours[c]) for c in ours.columns)
    if system == "pool-unmodeled-learn":
        assert got["navigator.learned_count"][-1] == 2


# ------------------------------------------------------------------ the edges of double, twin against twin
DBL_MAX = 1.7976931348623157e308
INF, NAN = float("inf"), float("nan")
# (x, y) of the vehicle: the first in Initialization Mode, one per step after it; each path
# passes a move that overflows (a direction of NaN), a position at infinity or NaN, a hit
EDGE_PATHS = {
    "finite-overflow": [(-DBL_MAX, 5.0), (DBL_MAX, 5.0), (5.0, 5.0), (-DBL_MAX, -DBL_MAX), (5.0, 5.0),
                        (1e308, 1e308), (-1e308, 5.0), (5e-324, -5e-324), (2.2250738585072009e-308, 5.0)],
    "infinite": [(5.0, 5.0), (INF, 5.0), (5.0, 5.0), (5.0, -INF), (-INF, INF), (6.0, 6.0)],
    "nan": [(5.0, 5.0), (NAN, 5.0), (5.0, NAN), (5.0, 5.0), (NAN, NAN), (6.0, 6.0)],
    "hit-then-edges": [(5.0, 5.0), (1e308, 5.0), (INF, 5.0), (NAN, 5.0), (-DBL_MAX, 5.0), (5.0, 5.0)],
}


def _drive_sonar(fmu, path):
    """Each step's (status, outputs): 0 and the outputs while the steps succeed, then the status
    of the first step refused (a later step is not taken)."""
    from fmpy.fmi1 import FMICallException
    from native_helpers import Instance

    inst = Instance(fmu, name="sonar")
    outputs = ["range", "bearing", "head", "surface", "clearance", "clearance_surface"]
    rows = []
    try:
        inst.enter()
        inst.set({"x": path[0][0], "y": path[0][1]})
        inst.exit()
        rows.append((0, inst.get(outputs)))
        for k, (x, y) in enumerate(path[1:]):
            inst.set({"x": x, "y": y})
            try:
                inst.step(k * 0.0225, 0.0225)
            except FMICallException as e:
                rows.append((e.status, None))
                break
            rows.append((0, inst.get(outputs)))
    finally:
        inst.close()
    return rows


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("path", list(EDGE_PATHS), ids=list(EDGE_PATHS))
def test_sonar_at_the_edges_of_double_like_python(fmu_dir, native_fmu_dir, native_fmu3_dir, path, version):
    """A vehicle at +-inf, NaN, +-DBL_MAX or a denormal, or a move whose length overflows: the
    native Sonar (which crashed the host with SIGSEGV: a move that hit nothing was taken for a
    collision with surface 0, whose caster is NULL) does what the Python Sonar does, step by step,
    bit for bit; a position at infinity or NaN hits nothing."""
    twins = ((fmu_dir, native_fmu_dir) if version == 2 else (native_fmu3_dir, native_fmu3_dir / "native"))
    py, c = (_drive_sonar(d / "Sonar.fmu", EDGE_PATHS[path]) for d in twins)
    assert [s for s, _ in c] == [s for s, _ in py]
    assert all(same(a, b) for (_, a), (_, b) in zip(py, c) if a is not None)
    # finite values are always taken; an infinite or NaN input may be refused (by both alike)
    if path == "finite-overflow":
        assert len(c) == len(EDGE_PATHS[path]) and all(s == 0 for s, _ in c)
    if path == "hit-then-edges":
        assert c[1][0] == 0
        assert c[1][1][4] == -(1e308 - 12.0) and c[1][1][5] == 11.0     # through the right wall x = 12
    if path == "infinite" and c[1][0] == 0:
        assert c[1][1][0] == 0.0 and c[1][1][3] == 0.0 and c[1][1][4] == INF   # nothing in range, hit, near
    check_row("13.1", None, "")


# the navigators' inputs (range, bearing, speed, heading) at the edges of double: step k of the
# recorded pool inputs gets the values given; a NaN holds the estimate, an infinite value refuses
# the step (Discard), a huge finite one is computed with (an estimate may overflow to inf or NaN)
NAV_EDGES = {
    "huge-speed": {5: {"speed": DBL_MAX}, 6: {"speed": -DBL_MAX}, 9: {"speed": 1e308}, 12: {"speed": 5e-324}},
    "huge-angles": {5: {"heading": 1e308}, 6: {"bearing": -DBL_MAX}, 8: {"heading": DBL_MAX, "bearing": DBL_MAX},
                    11: {"heading": -1e308}},
    "huge-range": {5: {"range": DBL_MAX}, 7: {"range": 1e308}, 9: {"range": 5e-324}, 11: {"range": 1e-300}},
    "non-finite": {5: {"range": NAN}, 6: {"speed": INF}, 7: {"heading": NAN, "bearing": -INF}, 9: {"range": INF}},
    "everything-huge": {k: {"range": DBL_MAX, "speed": DBL_MAX, "heading": -DBL_MAX, "bearing": 1e308}
                        for k in range(4, 20, 3)},
}
NAVIGATORS = ["EkfNavigator", "Navigator", "SlidingObserver"]


def _drive_navigator(fmu, model, edges, n=30, inputs=None, params=None):
    """Each step's (status, outputs), as _drive_sonar; after an infinite input's Discard the
    run goes on (a refused step keeps the state), after any other failure it stops."""
    from fmpy.fmi1 import FMICallException
    from native_helpers import Instance, recorded_inputs

    inputs = {k: v[:n] for k, v in (inputs or recorded_inputs(model)).items()}
    inst = Instance(fmu, name="nav")
    outputs = inst.outputs()
    rows = []
    try:
        inst.enter()
        inst.set(params or {})
        inst.set({k: v[0] for k, v in inputs.items()})
        inst.exit()
        rows.append((0, inst.get(outputs)))
        for k in range(1, n):
            inst.set({**{key: v[k] for key, v in inputs.items()}, **edges.get(k, {})})
            try:
                inst.step((k - 1) * 0.0225, 0.0225)
            except FMICallException as e:
                rows.append((e.status, inst.get(outputs)))
                if e.status != 2:
                    break
                continue
            rows.append((0, inst.get(outputs)))
    finally:
        inst.close()
    return rows


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("edges", list(NAV_EDGES), ids=list(NAV_EDGES))
@pytest.mark.parametrize("model", NAVIGATORS)
def test_navigators_at_the_edges_of_double_like_python(fmu_dir, native_fmu_dir, native_fmu3_dir, model, edges,
                                                       version):
    """Huge, denormal, NaN and infinite navigation inputs: the native twin takes the steps the
    Python twin takes, with its outputs bit for bit (overflowed estimates included), and refuses
    the steps it refuses (an infinite input: Discard by both, the state kept)."""
    twins = ((fmu_dir, native_fmu_dir) if version == 2 else (native_fmu3_dir, native_fmu3_dir / "native"))
    py, c = (_drive_navigator(d / f"{model}.fmu", model, NAV_EDGES[edges]) for d in twins)
    assert [s for s, _ in c] == [s for s, _ in py]
    assert all(same(a, b) for (_, a), (_, b) in zip(py, c))        # NaN sign bits included (row 35.1)
    if edges == "non-finite":
        assert [s for s, _ in c].count(2) == 3                  # the three steps with an infinite input
    if edges in ("huge-speed", "huge-angles", "huge-range"):
        assert all(s == 0 for s, _ in c)                        # finite values are taken
    check_row("35.1", None, "")



def _drive_learning(fmu, edges, inputs, params, n):
    """As _drive_navigator, the run stopped at a failed step (a core that raises: the Python FMU
    answers Discard, the native one Error): (rows, the failure's
    "step failed at ..." message up to its reason, or None)."""
    from fmpy.fmi1 import FMICallException
    from native_helpers import Instance

    inst = Instance(fmu, name="nav")
    outputs = inst.outputs()
    rows, failed = [], None
    try:
        inst.enter()
        inst.set(params)
        inst.set({k: v[0] for k, v in inputs.items()})
        inst.exit()
        rows.append((0, inst.get(outputs)))
        for k in range(1, n):
            inst.set({**{key: v[k] for key, v in inputs.items()}, **edges.get(k, {})})
            try:
                inst.step((k - 1) * 0.0225, 0.0225)
            except FMICallException as e:
                failed = next((m for m in inst.messages(3) if "step failed at" in m), None)
                rows.append((e.status, inst.get(outputs)))
                if failed:
                    failed = failed[:failed.index("): ") + 3]
                    break
                continue
            rows.append((0, inst.get(outputs)))
    finally:
        inst.close()
    return rows, failed


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("edges", list(NAV_EDGES), ids=list(NAV_EDGES))
def test_learning_navigator_at_the_edges_of_double_like_python(fmu_dir, native_fmu_dir, native_fmu3_dir, edges,
                                                               version):
    """The same edges fed to a Navigator that has learned the pool's two cylinders (from step 1500
    of pool-unmodeled-learn: two features, evidence in its buffer), 200 steps on (clusterings of
    the overflowed evidence included): both twins take and refuse the same steps with the same
    outputs, learned slots included, bit for bit; where the Python core raises (non-finite
    evidence clustered: IndexError in _components), the native twin fails the same step (Error,
    as every failed native step; the Python FMU's status: Discard, FMI 2 and 3)."""
    from test_native_learning import case_inputs

    nav, inputs = case_inputs("cylinders-1")
    k0, n = 1500, 1700
    shifted = {k0 + k: v for k, v in NAV_EDGES[edges].items()}
    twins = ((fmu_dir, native_fmu_dir) if version == 2 else (native_fmu3_dir, native_fmu3_dir / "native"))
    (py, py_failed), (c, c_failed) = (_drive_learning(d / "Navigator.fmu", shifted, inputs, nav, n) for d in twins)
    assert len(c) == len(py) and py_failed == c_failed
    statuses = [s for s, _ in c]
    if c_failed:
        assert statuses[-1] == 3 and py[-1][0] == 2
        statuses = statuses[:-1]
    assert statuses == [s for s, _ in py][:len(statuses)]
    assert all(same(a, b) for (_, a), (_, b) in zip(py, c))
    names = [v.name for v in read_model_description(str(twins[1] / "Navigator.fmu")).modelVariables
             if v.causality == "output"]
    assert c[k0 - 1][1][names.index("learned_count")] == 2          # learned before the edges
    if edges == "non-finite":
        assert statuses.count(2) == 3
    if edges in ("huge-speed", "huge-angles"):
        assert not c_failed and all(s == 0 for s in statuses)
