"""Systems with the native (C) FMUs: every system made of models with a C twin (the Vehicle,
Sonar, Navigator, Smoother, SlidingObserver, EkfNavigator, Guidance: native_helpers.NATIVE_TWINS) equals
its all-Python run on every column, bit for bit (so also within 1e-12):

* in our master, Gauss-Seidel and Jacobi, all native and mixed with pythonfmu FMUs;
* in libcosim and Ecos, from .ssp archives packed with the native FMUs: equal to our all-Python
  Jacobi run bit for bit, row 0 included;
* an .ssd whose sources name resources/native/<Model>.fmu runs the native FMUs, folder or packed;
* the CLI: `auvnav build --native` (FMI 2 and 3) and `auvnav run pool --native`.
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from auvnav.cli import main as cli_main
from auvnav.cosim import ssp
from auvnav.cosim.engines import ecos_missing, run_isolated
from auvnav.cosim.master import CosimError, Simulation, simulate_system
from auvnav.cosim.native import GENERATION_TOOL, find_cc
from auvnav.cosim.results import Result

from native_helpers import NATIVE_MODELS, SYSTEMS, same, systems_of

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
NATIVE_SYSTEMS = systems_of()


def _all_equal(a, b, where):
    assert list(a.columns) == list(b.columns), where
    assert same(a.time, b.time), where
    for c in a.columns:
        d = np.nanmax(np.abs(a[c] - b[c]))
        assert d <= 1e-12 and same(a[c], b[c]), f"{where}: {c} differs by {d:.3g} from step {int(np.argmax(a[c] != b[c]))}"


@pytest.fixture(scope="module")
def python_runs(fmu_dir):
    """Our master's all-Python runs of every native-only system, both algorithms."""
    return {(s, alg): simulate_system(SYSTEMS / s, build_dir=fmu_dir, algorithm=alg, echo_log=False)
            for s in NATIVE_SYSTEMS for alg in ("gauss-seidel", "jacobi")}


def test_every_system_of_twins_is_covered():
    assert len(NATIVE_SYSTEMS) >= 13 and "pool" in NATIVE_SYSTEMS and "harbour" in NATIVE_SYSTEMS
    assert {"sliding-1d", "sliding-pool", "pool-ekf", "open-ekf"} <= set(NATIVE_SYSTEMS)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("system", NATIVE_SYSTEMS)
def test_native_system_in_our_master_equals_python(python_runs, fmu_dir, native_fmu_dir, system, algorithm):
    got = simulate_system(SYSTEMS / system, build_dir=fmu_dir, algorithm=algorithm, echo_log=False,
                          fmu_dirs=[native_fmu_dir])
    assert got.meta["step_loop"] == "c"                 # every component native: the C step loop
    _all_equal(got, python_runs[(system, algorithm)], f"{system} ({algorithm})")


@pytest.mark.parametrize("native", [("Vehicle", "Sonar"), ("Navigator", "Smoother"), ("Sonar", "Smoother")])
def test_mixed_native_and_python_fmus(python_runs, fmu_dir, native_fmu_dir, tmp_path, native):
    for model in native:
        shutil.copy(native_fmu_dir / f"{model}.fmu", tmp_path)
    for alg in ("gauss-seidel", "jacobi"):
        got = simulate_system(SYSTEMS / "harbour", build_dir=fmu_dir, algorithm=alg, echo_log=False, fmu_dirs=[tmp_path])
        _all_equal(got, python_runs[("harbour", alg)], f"harbour {native} native ({alg})")


def test_native_seeds_follow_the_python_ones(fmu_dir, native_fmu_dir):
    for seed in (2, 3):
        a = simulate_system(SYSTEMS / "pool", build_dir=fmu_dir, seed=seed, echo_log=False)
        b = simulate_system(SYSTEMS / "pool", build_dir=fmu_dir, seed=seed, echo_log=False, fmu_dirs=[native_fmu_dir])
        _all_equal(a, b, f"pool seed {seed}")


@pytest.fixture(scope="module")
def native_packed(fmu_dir, native_fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp-native")
    return {s: ssp.pack_system(SYSTEMS / s, [native_fmu_dir, fmu_dir], out / f"{s}-native.ssp")
            for s in NATIVE_SYSTEMS}


@pytest.fixture(scope="module")
def engine_runs(native_packed):
    """Every native-only system, packed with the native FMUs, in libcosim and in Ecos (one child
    process per engine, see run_isolated); an engine that is missing maps to the reason."""
    runs = {}
    try:
        import libcosimpy  # noqa: F401
        runs["libcosim"] = run_isolated("libcosim", {s: (p, {}) for s, p in native_packed.items()})
    except ImportError:
        runs["libcosim"] = "libcosimpy is not installed"
    reason = ecos_missing()
    runs["ecos"] = reason or run_isolated("ecos", {s: (p, {}) for s, p in native_packed.items()})
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
@pytest.mark.parametrize("system", NATIVE_SYSTEMS)
def test_native_system_in_other_engines(engine_runs, python_runs, system, engine):
    """libcosim and Ecos with the native FMUs equal our master's all-Python Jacobi run bit for bit
    on every column and every row, row 0 included (both read the outputs in Initialization Mode;
    libcosim's steps, differences of nanosecond time points, are one sample_period to within
    1e-14 s, which the refusing FMUs take as one period), as they do with the pythonfmu FMUs
    (tests/test_engines.py)."""
    if isinstance(engine_runs[engine], str):
        pytest.skip(engine_runs[engine])
    r = engine_runs[engine][system]
    assert not isinstance(r, str), r
    ours = python_runs[(system, "jacobi")]
    assert len(r) == len(ours) and np.max(np.abs(r.time - ours.time)) < 1e-9
    for c in ours.columns:
        assert same(r[c], ours[c]), (f"{engine}, {system}: {c}: max |{engine} - ours| = "
                                     f"{np.nanmax(np.abs(r[c] - ours[c])):.3g} from row {int(np.argmax(r[c] != ours[c]))}")


POOL_MODELS = sorted({Path(c.source).stem for c in ssp.read_system(SYSTEMS / "pool").components.values()})


def _native_ssd_copy(dst: Path) -> Path:
    shutil.copytree(SYSTEMS / "pool", dst)
    ssd = dst / "SystemStructure.ssd"
    text = ssd.read_text()
    for model in POOL_MODELS:
        text = text.replace(f'source="resources/{model}.fmu"', f'source="resources/native/{model}.fmu"')
    ssd.write_text(text)
    return dst


def test_an_ssd_can_name_the_native_fmus(python_runs, fmu_dir, native_fmu_dir, tmp_path):
    folder = _native_ssd_copy(tmp_path / "pool-native")
    sim = Simulation(ssp.read_system(folder), build_dir=fmu_dir, echo_log=False)
    try:
        sim.load()
        assert [c.model_description.generationTool for c in sim.components] == [GENERATION_TOOL] * 4
        result = sim.run()
    finally:
        sim.close()
    _all_equal(result, python_runs[("pool", "gauss-seidel")], "pool .ssd naming native FMUs")
    packed = ssp.pack_system(folder, [fmu_dir], tmp_path / "pool-native.ssp")
    import zipfile
    with zipfile.ZipFile(packed) as z:
        assert {f"resources/native/{m}.fmu" for m in POOL_MODELS} <= set(z.namelist())
    _all_equal(simulate_system(packed, echo_log=False), python_runs[("pool", "gauss-seidel")], "packed")


def test_cli_build_native_and_run_native(python_runs, tmp_path, capsys):
    if not find_cc():
        pytest.skip("no C compiler")
    build = tmp_path / "build"
    assert cli_main(["build", "--native", "--out", str(build)]) == 0
    out = capsys.readouterr().out
    for model in NATIVE_MODELS:
        assert (build / "native" / f"{model}.fmu").is_file() and f"built {build / 'native' / model}.fmu" in out
    assert (build / "native" / "pool.ssp").is_file() and (build / "native" / "pool-ekf.ssp").is_file()
    assert cli_main(["run", "pool", "--native", "--build-dir", str(build), "--out", str(tmp_path / "out"),
                     "--no-plots"]) == 0
    assert "native FMUs" in capsys.readouterr().out
    result = Result.read_csv(tmp_path / "out" / "results.csv")
    assert result.meta["step_loop"] == "c"
    _all_equal(result, python_runs[("pool", "gauss-seidel")], "CLI run")
    # the C step loop writes the text the Python loop writes: the same file, byte for byte (the
    # C loop's chunks of 4096 steps published in blocks of 1000 as the Python loop's), and the
    # same figures, computed as the rows went by
    assert cli_main(["run", "pool", "--build-dir", str(build), "--out", str(tmp_path / "py"), "--no-plots"]) == 0
    capsys.readouterr()
    assert (tmp_path / "out" / "results.csv").read_bytes() == (tmp_path / "py" / "results.csv").read_bytes()
    jn, jp = (json.loads((tmp_path / d / "results.json").read_text()) for d in ("out", "py"))
    assert jp["step_loop"] == "python" and jn["csv_sha256"] == jp["csv_sha256"]
    fn, fp = jn["figures"], jp["figures"]
    assert list(fn) == list(fp) and all(fn[k] == fp[k] or (fn[k] != fn[k] and fp[k] != fp[k]) for k in fn)
    assert cli_main(["run", str(build / "native" / "pool.ssp"), "--native", "--build-dir", str(build),
                     "--no-plots", "--out", str(tmp_path / "o2")]) == 2
    assert "--native takes the FMUs of a system folder" in capsys.readouterr().err


def test_cli_build_native_fmi3(tmp_path, capsys):
    if not find_cc():
        pytest.skip("no C compiler")
    build = tmp_path / "build"
    assert cli_main(["build", "--native", "--fmi-version", "3", "--out", str(build)]) == 0
    for model in NATIVE_MODELS:
        assert (build / "fmi3" / "native" / f"{model}.fmu").is_file()
    a = simulate_system(SYSTEMS / "pool", build_dir=build, fmi_version=3, echo_log=False, stop_time=9.0)
    b = simulate_system(SYSTEMS / "pool", build_dir=build, fmi_version=3, echo_log=False, stop_time=9.0,
                        fmu_dirs=[build / "fmi3" / "native"])
    assert b.meta["step_loop"] == "c"
    _all_equal(a, b, "pool FMI 3 native vs Python")


def _run_loop(system, fmu_dir, native_fmu_dir, step_loop, **kw):
    sim = Simulation(ssp.read_system(SYSTEMS / system), build_dir=fmu_dir, echo_log=False, fmu_dirs=[native_fmu_dir],
                     step_loop=step_loop)
    try:
        sim.load()
        return sim.run(**kw)
    finally:
        sim.close()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_c_step_loop_equals_the_python_loop(fmu_dir, native_fmu_dir, algorithm):
    """All-native systems step in C (auvnav.cosim.steploop); the results are the Python loop's."""
    c = _run_loop("open-current", fmu_dir, native_fmu_dir, "auto", algorithm=algorithm)
    py = _run_loop("open-current", fmu_dir, native_fmu_dir, "python", algorithm=algorithm)
    assert c.meta["step_loop"] == "c" and py.meta["step_loop"] == "python"
    _all_equal(c, py, f"C loop vs Python loop ({algorithm})")


def test_c_step_loop_reports_a_failing_step_as_the_python_loop(fmu_dir, native_fmu_dir):
    """A vehicle whose heading overflows to inf gives the sonar an infinite input theta, which
    refuses its step (an infinite input, native and Python twins alike): the same message and the
    same partial results from either loop, and the same failure as with the pythonfmu FMUs."""
    bad = {"vehicle.r0": 1.7e308, "vehicle.a2": 1e-300}
    errors = {}
    for loop in ("auto", "python"):
        with pytest.raises(CosimError) as e:
            _run_loop("pool", fmu_dir, native_fmu_dir, loop, parameters=bad)
        errors[loop] = e.value
    assert str(errors["auto"]) == str(errors["python"])
    assert "sonar: fmi2DoStep failed" in str(errors["auto"]) and "infinite input theta = inf" in str(errors["auto"])
    a, b = errors["auto"].result, errors["python"].result
    assert 10 < len(a) < 3201 and a.meta["step_loop"] == "c"
    _all_equal(a, b, "partial results")
    with pytest.raises(CosimError) as e:
        simulate_system(SYSTEMS / "pool", build_dir=fmu_dir, parameters=bad, echo_log=False)
    assert "sonar: fmi2DoStep failed" in str(e.value) and "infinite input theta = inf" in str(e.value)
    assert len(e.value.result) == len(a)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_native_pool_past_72_s_stops_at_the_wall_as_the_python_fmus(fmu_dir, native_fmu_dir, algorithm):
    """The native Sonar's clearance (the port of auvnav.collision) and the collision check on the
    C loop's chunks: the same stop, message and rows as the pythonfmu FMUs, the hit included."""
    errors = {}
    for loop, dirs in (("c", [native_fmu_dir]), ("python", [])):
        with pytest.raises(CosimError) as e:
            if dirs:
                _run_loop("pool", fmu_dir, native_fmu_dir, "auto", stop_time=600.0, algorithm=algorithm)
            else:
                simulate_system(SYSTEMS / "pool", build_dir=fmu_dir, stop_time=600.0, algorithm=algorithm,
                                echo_log=False)
        errors[loop] = e.value
    c, py = errors["c"], errors["python"]
    assert str(c) == str(py) and str(c).startswith("vehicle hit world[1] rectangle, right wall x = 12 at t = 99.")
    assert c.kind == py.kind == "stopped" and c.result.meta["step_loop"] == "c"
    _all_equal(c.result, py.result, f"the run up to the wall ({algorithm})")
    assert c.result["sonar.clearance"][-1] < 0.0 <= c.result["sonar.clearance"][-2]


def test_c_step_loop_chunks_feed_the_row_sink(fmu_dir, native_fmu_dir, monkeypatch):
    """The C loop returns to Python after every chunk, which goes to the sink in one append_block:
    with chunks of 7 steps the same results; a Ctrl-C arriving while a chunk is handed over
    ends the run with the results of the chunks before it (the Python loop's message)."""
    from auvnav.cosim import master, steploop
    from auvnav.cosim.results import ResultRows

    whole = _run_loop("pool", fmu_dir, native_fmu_dir, "auto", stop_time=3.0)
    monkeypatch.setattr(steploop, "CHUNK", 7)
    blocks = []

    class CountingRows(ResultRows):
        def append_block(self, times, block):
            blocks.append(len(times))
            if len(self) > 60:
                raise KeyboardInterrupt
            super().append_block(times, block)

    chunked = _run_loop("pool", fmu_dir, native_fmu_dir, "auto", stop_time=2.0)
    assert chunked.meta["step_loop"] == "c"
    _all_equal(chunked, _head(whole, len(chunked)), "chunks of 7 steps")
    monkeypatch.setattr(master, "ResultRows", CountingRows)
    with pytest.raises(CosimError) as info:
        _run_loop("pool", fmu_dir, native_fmu_dir, "auto", stop_time=3.0)
    r = info.value.result
    # row 0 and nine chunks of 7 recorded; the tenth (steps 63 to 69, from t = 63 h) is lost
    assert str(info.value) == "interrupted at t = 1.4175 s; results keep the 64 communication points before it"
    assert len(r) == 64 and blocks == [7] * 10
    assert r.meta["step_loop"] == "c" and r.meta["error"] == str(info.value)
    _all_equal(r, _head(whole, 64), "partial")


def _head(result, n):
    return Result(result.time[:n], {c: v[:n] for c, v in result.columns.items()}, {})
