"""Bad input gets a clear error naming the file, element or variable, a non-zero exit status and
no traceback; nothing already computed is lost."""

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim import references
from auvnav.cosim.drive import drive_fmu
from auvnav.cosim.master import CosimError, simulate_system
from auvnav.cosim.results import Result

REPO = Path(__file__).resolve().parents[1]
POOL = REPO / "systems" / "pool"


@pytest.fixture
def run_system(cli):
    """``auvnav run SYSTEM --build-dir FMU_DIR --out TMP/out --no-plots EXTRA...`` in this process
    (the conftest ``cli``; an escaping exception fails the test)."""
    def run(system, fmu_dir, tmp_path, *extra):
        p = cli("run", system, "--build-dir", fmu_dir, "--out", tmp_path / "out", "--no-plots", *extra)
        assert "Traceback" not in p.stderr and "Traceback" not in p.stdout, p.stderr
        return p
    return run


@pytest.fixture
def pool_copy(tmp_path):
    dst = tmp_path / "pool"
    shutil.copytree(POOL, dst)
    return dst


def edit(path: Path, old: str, new: str):
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))


def test_schema_invalid_ssd_names_file_and_line(pool_copy, fmu_dir, tmp_path, run_system):
    ssd = pool_copy / "SystemStructure.ssd"
    text = ssd.read_text()
    m = re.search(r'endConnector="[^"]+"', text)
    line = text[:m.start()].count("\n") + 1
    ssd.write_text(text[:m.start()] + text[m.end():])
    p = run_system(pool_copy, fmu_dir, tmp_path)
    assert p.returncode != 0
    assert f"SystemStructure.ssd:{line}:" in p.stderr and "endConnector" in p.stderr


def test_malformed_xml_names_file_and_line(pool_copy, fmu_dir, tmp_path, run_system):
    ssv = pool_copy / "navigator.ssv"
    lines = ssv.read_text().splitlines()
    lines.insert(3, "<ssv:Parameter name='broken'")
    ssv.write_text("\n".join(lines) + "\n")
    p = run_system(pool_copy, fmu_dir, tmp_path)
    assert p.returncode != 0
    assert "navigator.ssv:" in p.stderr and "well-formed" in p.stderr


def test_unknown_component_in_connection(pool_copy, fmu_dir, tmp_path, run_system):
    edit(pool_copy / "SystemStructure.ssd", 'endElement="smoother"', 'endElement="smoothr"')
    p = run_system(pool_copy, fmu_dir, tmp_path)
    assert p.returncode != 0 and "smoothr" in p.stderr and "navigator" in p.stderr


def test_connector_the_fmu_does_not_have(pool_copy, fmu_dir, tmp_path, run_system):
    ssd = pool_copy / "SystemStructure.ssd"
    edit(ssd, 'name="correction"', 'name="corection"')
    p = run_system(pool_copy, fmu_dir, tmp_path)
    assert p.returncode != 0
    assert "navigator" in p.stderr and "corection" in p.stderr and "Navigator.fmu" in p.stderr
    assert "correction" in p.stderr  # the suggestion


def test_missing_fmu(pool_copy, fmu_dir, tmp_path, run_system):
    edit(pool_copy / "SystemStructure.ssd", 'source="resources/Sonar.fmu"', 'source="resources/Sonr.fmu"')
    p = run_system(pool_copy, fmu_dir, tmp_path)          # the session's build has no Sonr.fmu either
    assert p.returncode != 0 and "sonar" in p.stderr and "Sonr.fmu" in p.stderr and "auvnav build" in p.stderr


@pytest.mark.parametrize("setting,expected", [
    ("navigator.lambda=0", "lambda must be > 0"),
    # below the declared min (modelDescription.xml): refused before the core sees it, as the native FMUs do
    ("navigator.lambda=-3", "parameter lambda = -3.0 is below its minimum 0.0 (modelDescription.xml)"),
    ("navigator.mu=-1", "parameter mu = -1.0 is below its minimum 0.0 (modelDescription.xml)"),
    ("vehicle.a1=0", "a1 must be > 0"),
    ("navigator.map[1].kind=9", "parameter map[1].kind = 9 is above its maximum 4 (modelDescription.xml)"),
    ("sonar.seed=-4", "parameter seed = -4 is below its minimum 0 (modelDescription.xml)"),
])
def test_out_of_range_parameters_are_refused_at_initialization(setting, expected, fmu_dir, tmp_path, run_system):
    p = run_system(POOL, fmu_dir, tmp_path, "--set", setting)
    assert p.returncode != 0
    component = setting.split(".")[0]
    assert f"{component}: initialization failed" in p.stderr and expected in p.stderr


def test_unknown_parameter_suggests_the_right_name(fmu_dir, tmp_path, run_system):
    p = run_system(POOL, fmu_dir, tmp_path, "--set", "navigator.lamda=3")
    assert p.returncode != 0 and "lamda" in p.stderr and "did you mean lambda" in p.stderr
    p = run_system(POOL, fmu_dir, tmp_path, "--set", "navigatr.mu=3")
    assert p.returncode != 0 and "unknown component 'navigatr'" in p.stderr


def test_nan_inputs_hold_the_estimate_and_warn(fmu_dir):
    inputs = references.read_csv(REPO / "fmus" / "Navigator" / "Navigator_in.csv")
    inputs.pop("time")
    bad = {k: v.copy() for k, v in inputs.items()}
    bad["speed"][100:110] = math.nan
    bad["range"][200] = math.nan
    log = []
    got = drive_fmu(fmu_dir / "Navigator.fmu", bad, outputs=["x", "y"], log=log)
    # held: rows 100..109 equal row 99, row 200 equals row 199
    assert np.all(got["x"][100:110] == got["x"][99]) and np.all(got["y"][100:110] == got["y"][99])
    assert got["x"][200] == got["x"][199]
    assert np.all(np.isfinite(got["x"])) and got["x"][111] != got["x"][99]
    warnings = [m for status, cat, m in log if status == 1 and "NaN input" in m]
    # the first ten are logged, then one in a thousand (a NaN source must not flood the log)
    assert len(warnings) == 10 and "NaN input speed" in warnings[0] and "t = 2.2275 s" in warnings[0]


def test_fmu_failing_mid_run_keeps_results(pool_copy, fmu_dir, faulty_fmu, tmp_path, run_system):
    (pool_copy / "resources").mkdir()
    shutil.copy(faulty_fmu, pool_copy / "resources" / "Faulty.fmu")
    edit(pool_copy / "SystemStructure.ssd", 'source="resources/Smoother.fmu"', 'source="resources/Faulty.fmu"')
    p = run_system(pool_copy, fmu_dir, tmp_path)
    assert p.returncode == 1
    assert "smoother: fmi2DoStep failed at t = 1.0125 s" in p.stderr and "injected failure" in p.stderr
    result = Result.read_csv(tmp_path / "out" / "results.csv")
    assert len(result) == 46 and result.time[-1] == pytest.approx(1.0125)
    # the rows kept are the real run's rows: same as an undisturbed run
    good = simulate_system(POOL, build_dir=fmu_dir, stop_time=1.0125, echo_log=False)
    assert np.array_equal(result["navigator.x"], good["navigator.x"])
    # and in-process, the exception carries the same partial result
    with pytest.raises(CosimError) as info:
        simulate_system(pool_copy, build_dir=fmu_dir, echo_log=False)
    assert len(info.value.result) == 46
