"""Complete model descriptions (FMI 2 and FMI 3) and the FMI 3.0 build of every FMU.

* Every FMU of fmus/ as built by ``auvnav build`` (FMI 2) and ``auvnav build --fmi-version 3``:
  ``fmpy validate`` clean; every variable with a description; every Real/Float64 with a unit that
  UnitDefinitions declares with the right SI exponents and factor; min/max as the slave declared
  them; a DefaultExperiment; every output in ModelStructure with dependencies="".
* FMI 3: the pool system with FMI 3 FMUs gives the FMI 2 results to 1e-12 (seeds 1, 2, 3), fmpy's
  own simulate_fmu runs an FMI 3 FMU, and the CLI puts FMI 3 FMUs into <out>/fmi3/.
"""

import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from auvnav.cosim.build import UNITS, discover_slaves, fmu_dir as fmu_folder, validate_fmus
from auvnav.cosim.master import simulate_system

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
POOL = REPO / "systems" / "pool"
MODELS = sorted(discover_slaves())
DEG, RPM, FT = math.pi / 180, 2 * math.pi / 60, 0.3048
#: the units the issue names, as SI: (exponents, factor)
EXPECTED_UNITS = {"ft": ({"m": 1}, FT), "ft/s": ({"m": 1, "s": -1}, FT), "deg": ({"rad": 1}, DEG),
                  "deg/s": ({"rad": 1, "s": -1}, DEG), "rpm": ({"rad": 1, "s": -1}, RPM), "s": ({"s": 1}, 1.0)}


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def built(request, fmu_dir, fmu3_dir):
    return request.param, (fmu_dir if request.param == 2 else fmu3_dir)


def _md(path):
    with zipfile.ZipFile(path) as z:
        return etree.fromstring(z.read("modelDescription.xml"))


def _variables(root, version):
    if version == 2:
        return [(sv.get("name"), sv.get("causality"), sv.get("description"), sv[0].tag, sv[0], i)
                for i, sv in enumerate(root.find("ModelVariables").findall("ScalarVariable"), start=1)]
    return [(v.get("name"), v.get("causality"), v.get("description"), v.tag, v, int(v.get("valueReference")))
            for v in root.find("ModelVariables") if isinstance(v.tag, str)]


def test_unit_table_has_the_thesis_units_in_si():
    for unit, (exps, factor) in EXPECTED_UNITS.items():
        got = dict(UNITS[unit])
        assert got.pop("factor", 1.0) == pytest.approx(factor, rel=1e-15), unit
        assert got == exps, unit


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validate_is_clean(built, model):
    version, folder = built
    assert validate_fmus({model: folder / f"{model}.fmu"}) == {model: []}


@pytest.mark.parametrize("model", MODELS)
def test_model_description_is_complete(built, model):
    version, folder = built
    root = _md(folder / f"{model}.fmu")
    assert root.get("fmiVersion") == ("2.0" if version == 2 else "3.0")
    assert root.get("description")
    de = root.find("DefaultExperiment")
    assert de is not None and float(de.get("stopTime")) > 0 and float(de.get("stepSize")) > 0
    units = {}
    for u in root.find("UnitDefinitions").findall("Unit"):
        base = dict(u.find("BaseUnit").attrib)
        factor = float(base.pop("factor", 1.0))
        units[u.get("name")] = ({k: int(v) for k, v in base.items() if k != "offset"}, factor)
    for name, (exps, factor) in EXPECTED_UNITS.items():
        if name in units:
            assert units[name][0] == exps and units[name][1] == pytest.approx(factor, rel=1e-15), name
    variables = _variables(root, version)
    reals = ("Real",) if version == 2 else ("Float64",)
    outputs = []
    for name, causality, description, tag, el, index in variables:
        assert description, f"{model}.{name}: no description"
        if tag in reals:
            assert el.get("unit") in units, f"{model}.{name}: unit {el.get('unit')!r} not in UnitDefinitions"
            table = UNITS[el.get("unit")]
            exps = {k: int(v) for k, v in table.items() if k not in ("factor", "offset")}
            assert units[el.get("unit")][0] == exps, f"{model}.{name}: SI exponents of {el.get('unit')}"
            assert units[el.get("unit")][1] == pytest.approx(table.get("factor", 1.0), rel=1e-15), name
        lo, hi, start = el.get("min"), el.get("max"), el.get("start")
        if lo is not None and hi is not None:
            assert float(lo) <= float(hi), f"{model}.{name}"
        if start is not None and tag not in ("Boolean",):
            if lo is not None:
                assert float(start) >= float(lo), f"{model}.{name}: start below min"
            if hi is not None:
                assert float(start) <= float(hi), f"{model}.{name}: start above max"
        if causality == "output":
            outputs.append(index)
    assert outputs, f"{model} has no outputs"
    structure = root.find("ModelStructure")
    if version == 2:
        listed = {int(u.get("index")): u.get("dependencies") for u in structure.find("Outputs").findall("Unknown")}
    else:
        listed = {int(u.get("valueReference")): u.get("dependencies") for u in structure.findall("Output")}
    assert listed == {i: "" for i in outputs}, f"{model}: outputs with direct feedthrough or missing"


def test_physical_limits_are_declared(fmu_dir, fmu3_dir):
    """min/max that the slaves declare reach both descriptions (spot checks on known limits)."""
    for folder, version in ((fmu_dir, 2), (fmu3_dir, 3)):
        by_name = {v[0]: v[4] for v in _variables(_md(folder / "Smoother.fmu"), version)}
        assert by_name["window"].get("min") == "1"
        by_name = {v[0]: v[4] for v in _variables(_md(folder / "Navigator.fmu"), version)}
        assert float(by_name["correction"].get("min")) == 0.0
        assert by_name["map[1].kind"].get("min") == "0" and by_name["map[1].kind"].get("max") == "4"


def test_fmi3_fmus_have_one_independent_time_variable(fmu3_dir):
    for model in MODELS:
        independent = [v for v in _variables(_md(fmu3_dir / f"{model}.fmu"), 3) if v[1] == "independent"]
        assert [(v[0], v[4].get("unit")) for v in independent] == [("time", "s")], model


@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow), pytest.param(3, marks=pytest.mark.slow)])
def test_pool_with_fmi3_fmus_equals_fmi2(pool_runs, fmu3_dir, seed):
    r2 = pool_runs[seed]
    r3 = simulate_system(POOL, build_dir=fmu3_dir.parent, fmi_version=3, seed=seed, echo_log=False)
    assert set(r3.meta["fmi_versions"].values()) == {3} and set(r2.meta["fmi_versions"].values()) == {2}
    assert len(r2) == len(r3) == 3201 and list(r2.columns) == list(r3.columns)
    for name in r2.columns:
        d = np.abs(r2[name] - r3[name])
        assert np.nanmax(d) <= 1e-12, f"{name}: FMI 3 differs from FMI 2 by {np.nanmax(d):.3g}"
    assert np.ptp(r3["navigator.x"]) > 0.5


def test_pool_fmi3_jacobi_equals_fmi2_jacobi(pool_jacobi, fmu3_dir):
    r2 = pool_jacobi
    r3 = simulate_system(POOL, build_dir=fmu3_dir.parent, fmi_version=3, algorithm="jacobi", echo_log=False)
    for name in r2.columns:
        assert np.nanmax(np.abs(r2[name] - r3[name])) <= 1e-12, name


def test_fmpy_simulates_an_fmi3_fmu(fmu3_dir):
    from fmpy import simulate_fmu

    r = simulate_fmu(str(fmu3_dir / "Vehicle.fmu"), stop_time=9.0, output_interval=0.0225, output=["x", "y"])
    assert len(r) == 401
    assert np.hypot(r["x"][-1] - r["x"][0], r["y"][-1] - r["y"][0]) > 0.5   # the vehicle moved


def test_fmi3_failure_is_reported_like_fmi2(fmu3_dir):
    from auvnav.cosim.master import CosimError

    with pytest.raises(CosimError, match=r"^smoother: initialization failed: .*window"):
        simulate_system(POOL, build_dir=fmu3_dir.parent, fmi_version=3, parameters={"smoother.window": 0},
                        stop_time=1.0, echo_log=False)


def test_cli_build_fmi3_goes_to_its_own_folder(fmu3_dir, cli, tmp_path):
    out = fmu3_dir.parent                     # `auvnav build --fmi-version 3 --out OUT` (the fixture)
    assert sorted(p.stem for p in (out / "fmi3").glob("*.fmu")) == MODELS
    assert not list(out.glob("*.fmu"))
    assert (out / "fmi3" / "pool.ssp").is_file()
    assert fmu_folder(out, 3) == out / "fmi3"
    assert _md(out / "fmi3" / "Navigator.fmu").get("fmiVersion") == "3.0"

    # `auvnav run --fmi-version 3` takes the FMUs of <build>/fmi3 (up to date: no rebuild)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "fmi3").glob("*.fmu")}
    proc = cli("run", POOL, "--fmi-version", "3", "--build-dir", out, "--stop-time", "9", "--no-plots",
               "--out", tmp_path / "o", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / "fmi3").glob("*.fmu")} == before
    import json

    meta = json.loads((tmp_path / "o" / "results.json").read_text())
    assert set(meta["fmi_versions"].values()) == {3}


def test_fmi3_script_rewrites_only_the_import_and_class_lines():
    from auvnav.cosim.build import BuildError, fmi3_script

    src = ('"""doc"""\n\nimport math\n\nfrom auvnav_slave import AuvnavSlave, declare_environment\n\n'
           'from _auvnav_core.smoother import Smoother as Core\n\n\nclass Smoother(AuvnavSlave):\n    pass\n')
    out = fmi3_script(src)
    lines, new = src.splitlines(), out.splitlines()
    assert len(new) == len(lines)                                   # line numbers kept
    changed = [(a, b) for a, b in zip(lines, new) if a != b]
    assert changed == [
        ("from auvnav_slave import AuvnavSlave, declare_environment",
         "from auvnav_slave3 import AuvnavSlave, declare_environment; from auvnav_slave3 import Fmi3Slave"),
        ("class Smoother(AuvnavSlave):", "class Smoother(AuvnavSlave, Fmi3Slave):"),
    ]
    multi = "from auvnav_slave import (\n    AuvnavSlave,\n)\n\nclass A(AuvnavSlave):\n    pass\n"
    assert "(\n    AuvnavSlave,\n); from auvnav_slave3 import Fmi3Slave" in fmi3_script(multi)
    with pytest.raises(BuildError, match="from auvnav_slave import"):
        fmi3_script("class A(object):\n    pass\n")
    with pytest.raises(BuildError, match="class X"):
        fmi3_script("from auvnav_slave import AuvnavSlave\n")


def test_every_slave_script_has_the_lines_the_fmi3_build_rewrites():
    from auvnav.cosim.build import fmi3_script

    for model, script in discover_slaves().items():
        fmi3_script(script.read_text(encoding="utf-8"), model)


def test_system_mixing_fmi2_and_fmi3_fmus(fmu_dir, fmu3_dir, pool_runs, tmp_path):
    """An FMU next to the SSD wins over the build folder: an FMI 3 navigator among FMI 2 FMUs."""
    import shutil

    pool = tmp_path / "pool"
    shutil.copytree(POOL, pool)
    (pool / "resources").mkdir()
    shutil.copy(fmu3_dir / "Navigator.fmu", pool / "resources" / "Navigator.fmu")
    mixed = simulate_system(pool, build_dir=fmu_dir, seed=2, echo_log=False)
    assert mixed.meta["fmi_versions"] == {"vehicle": 2, "sonar": 2, "navigator": 3, "smoother": 2}
    ref = pool_runs[2]
    for name in ref.columns:
        assert np.array_equal(ref[name], mixed[name], equal_nan=True), name


@pytest.mark.parametrize("model", MODELS)
def test_fmi3_state_roundtrip(fmu3_dir, model, tmp_path):
    """fmi3GetFMUState / SetFMUState / Serialize into a fresh instance restore everything."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    fmu = fmu3_dir / f"{model}.fmu"
    md = read_model_description(str(fmu))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    out_vr = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
    in_vr = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Float64"]
    rng = np.random.default_rng(7)
    inputs = rng.uniform(0.5, 5.0, size=(700, len(in_vr)))   # same arbitrary inputs for every run

    def instance(name):
        s = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu), unzipdir=str(tmp_path / name)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate()
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        return s

    def run(s, k0, k1):
        rows = []
        for k in range(k0, k1):
            if in_vr:
                s.setFloat64(in_vr, inputs[k].tolist())
            s.doStep(k * 0.0225, 0.0225)
            rows.append(s.getFloat64(out_vr))
        return np.array(rows)

    a, b = instance("a"), instance("b")
    try:
        run(a, 0, 300)
        state = a.getFMUState()
        blob = a.serializeFMUState(state)
        first = run(a, 300, 700)
        a.setFMUState(state)
        np.testing.assert_array_equal(run(a, 300, 700), first)
        b.setFMUState(b.deserializeFMUState(blob))
        np.testing.assert_array_equal(run(b, 300, 700), first)
    finally:
        for s in (a, b):
            s.terminate()
            s.freeInstance()
