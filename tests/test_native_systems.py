"""Systems with the native (C) FMUs: every system made of the Vehicle, Sonar, Navigator and
Smoother equals its all-Python run on every column, bit for bit (so also within 1e-12):

* in our master, Gauss-Seidel and Jacobi, all four native and mixed with pythonfmu FMUs;
* in libcosim, from .ssp archives packed with the native FMUs: equal to the same system with the
  pythonfmu FMUs in libcosim bit for bit, except where the pythonfmu FMUs are wrong in
  Initialization Mode; equal to our all-Python Jacobi run to 1e-9 (libcosim's own step sizes,
  see the test), row 0 exactly;
* an .ssd whose sources name resources/native/<Model>.fmu runs the native FMUs, folder or packed;
* the CLI: `auvnav build --native` (FMI 2 and 3) and `auvnav run pool --native`.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim import ssp
from auvnav.cosim.engines import run_libcosim_isolated
from auvnav.cosim.master import CosimError, Simulation, simulate_system
from auvnav.cosim.native import GENERATION_TOOL, find_cc
from auvnav.cosim.results import Result

from native_helpers import NATIVE_MODELS, SYSTEMS, same, systems_of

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


def test_every_four_component_system_is_covered():
    assert len(NATIVE_SYSTEMS) >= 9 and "pool" in NATIVE_SYSTEMS and "harbour" in NATIVE_SYSTEMS


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("system", NATIVE_SYSTEMS)
def test_native_system_in_our_master_equals_python(python_runs, fmu_dir, native_fmu_dir, system, algorithm):
    got = simulate_system(SYSTEMS / system, build_dir=fmu_dir, algorithm=algorithm, echo_log=False,
                          fmu_dirs=[native_fmu_dir])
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
def libcosim_runs(fmu_dir, native_fmu_dir, tmp_path_factory):
    """Every native-only system in libcosim twice, packed with the native and with the pythonfmu
    FMUs (one child process, see run_libcosim_isolated)."""
    pytest.importorskip("libcosimpy")
    out = tmp_path_factory.mktemp("ssp-native")
    jobs = {}
    for s in NATIVE_SYSTEMS:
        jobs[(s, "native")] = (ssp.pack_system(SYSTEMS / s, [native_fmu_dir, fmu_dir], out / f"{s}-native.ssp"), {})
        jobs[(s, "python")] = (ssp.pack_system(SYSTEMS / s, [fmu_dir], out / f"{s}-python.ssp"), {})
    runs = run_libcosim_isolated({f"{s}|{kind}": job for (s, kind), job in jobs.items()})
    return {tuple(k.split("|")): v for k, v in runs.items()}


def _angle_aware(d):
    return np.minimum(d, np.abs(d - 360.0))


@pytest.mark.parametrize("system", NATIVE_SYSTEMS)
def test_native_system_in_libcosim(libcosim_runs, python_runs, system):
    """In libcosim the native FMUs give the pythonfmu FMUs' numbers bit for bit, except where the
    pythonfmu FMUs are wrong: the inputs libcosim reads in Initialization Mode (row 0: the Python
    FMUs still show their start values there) and the smoother of the systems whose estimate does
    not start at the outputs' start values (it is filled with them; the native smoother with the
    navigator's real x0, y0). Against our master's all-Python Jacobi run they agree on every row
    of every column, row 0 exactly and the rest to 1e-9 (2e-11 in the pool, 6e-10 in open water):
    libcosim steps with the differences of its nanosecond time points converted to seconds, which
    differ from 0.0225 s in the last bits (the pythonfmu FMUs see the same), so heads and ranges
    drift by ulps."""
    nat, py = libcosim_runs[(system, "native")], libcosim_runs[(system, "python")]
    assert not isinstance(nat, str) and not isinstance(py, str), (nat, py)
    ours = python_runs[(system, "jacobi")]
    assert len(nat) == len(py) == len(ours) and np.max(np.abs(nat.time - ours.time)) < 1e-9
    python_init_flaw = not (same(py["smoother.x"][1:], nat["smoother.x"][1:])
                            and same(py["smoother.y"][1:], nat["smoother.y"][1:]))
    for c in ours.columns:
        if not (python_init_flaw and c.startswith("smoother.")):
            assert same(nat[c][1:], py[c][1:]), f"{system}: {c}: native and pythonfmu differ in libcosim"
        assert same(nat[c][:1], ours[c][:1]), f"{system}: {c}: row 0 {nat[c][0]!r} != ours {ours[c][0]!r}"
        d = _angle_aware(np.abs(nat[c] - ours[c]))
        assert np.nanmax(d) <= 1e-9, f"{system}: {c} libcosim - ours = {np.nanmax(d):.3g} at {int(np.nanargmax(d))}"
    if system in ("harbour", "open", "convergence-1d"):
        assert python_init_flaw            # the pythonfmu smoother is off there (its start values), the native is not


def _native_ssd_copy(dst: Path) -> Path:
    shutil.copytree(SYSTEMS / "pool", dst)
    ssd = dst / "SystemStructure.ssd"
    text = ssd.read_text()
    for model in NATIVE_MODELS:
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
        assert {f"resources/native/{m}.fmu" for m in NATIVE_MODELS} <= set(z.namelist())
    _all_equal(simulate_system(packed, echo_log=False), python_runs[("pool", "gauss-seidel")], "packed")


def _cli(*args, cwd):
    p = subprocess.run([sys.executable, "-m", "auvnav", *map(str, args)], capture_output=True, text=True, cwd=cwd,
                       timeout=900)
    assert "Traceback" not in p.stderr, p.stderr
    return p


def test_cli_build_native_and_run_native(python_runs, tmp_path):
    if not find_cc():
        pytest.skip("no C compiler")
    build = tmp_path / "build"
    p = _cli("build", "--native", "--out", build, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    for model in NATIVE_MODELS:
        assert (build / "native" / f"{model}.fmu").is_file() and f"built {build / 'native' / model}.fmu" in p.stdout
    assert (build / "native" / "pool.ssp").is_file() and (build / "native" / "pool-ekf.ssp").is_file()
    p = _cli("run", "pool", "--native", "--build-dir", build, "--out", tmp_path / "out", "--no-plots", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "native FMUs" in p.stdout
    _all_equal(Result.read_csv(tmp_path / "out" / "results.csv"), python_runs[("pool", "gauss-seidel")], "CLI run")
    p = _cli("run", build / "native" / "pool.ssp", "--native", "--build-dir", build, "--no-plots",
             "--out", tmp_path / "o2", cwd=tmp_path)
    assert p.returncode == 2 and "--native takes the FMUs of a system folder" in p.stderr


def test_cli_build_native_fmi3(tmp_path):
    if not find_cc():
        pytest.skip("no C compiler")
    build = tmp_path / "build"
    p = _cli("build", "--native", "--fmi-version", "3", "--out", build, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    for model in NATIVE_MODELS:
        assert (build / "fmi3" / "native" / f"{model}.fmu").is_file()
    a = simulate_system(SYSTEMS / "pool", build_dir=build, fmi_version=3, echo_log=False, stop_time=9.0)
    b = simulate_system(SYSTEMS / "pool", build_dir=build, fmi_version=3, echo_log=False, stop_time=9.0,
                        fmu_dirs=[build / "fmi3" / "native"])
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
    """A vehicle whose heading overflows to inf makes the sonar's beam angle inf, which fails its
    step (math.cos of inf, as the Python core): the same message and the same partial results from
    either loop, and the same failure as with the pythonfmu FMUs."""
    bad = {"vehicle.r0": 1.7e308, "vehicle.a2": 1e-300}
    errors = {}
    for loop in ("auto", "python"):
        with pytest.raises(CosimError) as e:
            _run_loop("pool", fmu_dir, native_fmu_dir, loop, parameters=bad)
        errors[loop] = e.value
    assert str(errors["auto"]) == str(errors["python"])
    assert "sonar: fmi2DoStep failed" in str(errors["auto"]) and "math domain error" in str(errors["auto"])
    a, b = errors["auto"].result, errors["python"].result
    assert 10 < len(a) < 3201 and a.meta["step_loop"] == "c"
    _all_equal(a, b, "partial results")
    with pytest.raises(CosimError) as e:
        simulate_system(SYSTEMS / "pool", build_dir=fmu_dir, parameters=bad, echo_log=False)
    assert "sonar: fmi2DoStep failed" in str(e.value) and "ValueError: math domain error" in str(e.value)
    assert len(e.value.result) == len(a)
