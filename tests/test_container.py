"""The pool system as ONE FMU (fmpy's container FMU, auvnav.cosim.container), run under fmpy.

The container's master (fmpy 0.3.32, measured here) is fixed-step Jacobi: every step it calls
doStep on every component, then copies every connection. The copy for the first step happens in
exitInitializationMode BEFORE the components leave initialization mode, so the first step's
inputs are the outputs as read in Initialization Mode; our components give their initialized
values there (initial="calculated", set up on the first read), so the container equals our
runner's Jacobi run. ``_init_mode_jacobi`` is that scheme written out with fmpy; the container
equals it and our runner's Jacobi run to 1e-12.
"""

import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from auvnav.cli import main as cli_main
from auvnav.cosim import ssp
from auvnav.cosim.container import build_container
from auvnav.cosim.master import simulate_system
from auvnav.cosim.paths import SYSTEMS_DIR

POOL = SYSTEMS_DIR / "pool"
H = 0.0225
RECORDED = ["vehicle.x", "vehicle.y", "vehicle.theta", "navigator.x", "navigator.y",
            "smoother.x", "smoother.y", "sonar.range", "sonar.bearing"]


@pytest.fixture(scope="module")
def pool_container(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("container") / "pool_container.fmu"
    # ensure=False: never rebuild the session's FMUs (other tests have them loaded)
    return build_container(POOL, out, build_dir=fmu_dir, ensure=False)


@pytest.fixture(scope="module")
def container_run(pool_container):
    return simulate_fmu(str(pool_container), stop_time=72, output_interval=H, output=RECORDED)


def _init_mode_jacobi(system, fmu_dir, names, n_steps):
    """Jacobi as the container couples: connections copied in initialization mode (before any
    component's exitInitializationMode), then doStep all, copy all, every step."""
    order = ssp.topological_order(system)
    comps = {}
    for n in order:
        path = ssp.resolve_fmu(system, n, [fmu_dir])
        md = read_model_description(str(path))
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=n)
        s.instantiate()
        variables = {v.name: v.valueReference for v in md.modelVariables}
        for var, (vtype, value) in system.parameters.get(n, {}).items():
            {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[vtype]([variables[var]], [value])
        comps[n] = (s, variables)
    for n in order:
        comps[n][0].setupExperiment(startTime=0.0)
        comps[n][0].enterInitializationMode()

    def couple():
        for c in system.connections:
            (src, sv), (dst, dv) = comps[c.start_element], comps[c.end_element]
            dst.setReal([dv[c.end_connector]], src.getReal([sv[c.start_connector]]))

    def sample():
        return [comps[c][0].getReal([comps[c][1][v]])[0] for c, v in (name.split(".", 1) for name in names)]

    couple()
    for n in order:
        comps[n][0].exitInitializationMode()
    rows = [sample()]
    for k in range(n_steps):
        for n in order:
            comps[n][0].doStep(k * H, H)
        couple()
        rows.append(sample())
    for s, _ in comps.values():
        s.terminate()
        s.freeInstance()
    return np.array(rows)


def test_container_is_valid_and_exposes_the_system(pool_container):
    assert validate_fmu(str(pool_container)) == []
    md = read_model_description(str(pool_container))
    assert md.fmiVersion.startswith("3.")
    by_name = {v.name: v for v in md.modelVariables}
    system = ssp.read_system(POOL)
    # every output connector of the SSD is an output of the container, with its unit
    for comp_name, comp in system.components.items():
        for conn in comp.connectors.values():
            if conn.kind == "output":
                v = by_name[f"{comp_name}.{conn.name}"]
                assert v.causality == "output" and v.unit == conn.unit, v.name
    # the SSP's parameter bindings are the parameters' start values
    assert system.parameters
    for comp_name, params in system.parameters.items():
        for var, (vtype, value) in params.items():
            v = by_name[f"{comp_name}.{var}"]
            assert v.causality == "parameter", v.name
            start = v.start
            if vtype == "Real":
                assert float(start) == float(value), v.name
            elif vtype == "Integer":
                assert int(start) == int(value), v.name
            else:
                assert str(start).lower() in (("true", "1") if value else ("false", "0")), v.name
    # the unconnected inputs stay reachable
    assert by_name["vehicle.rudder_command"].causality == "input"
    # the container master's configuration: Float64 connections (fmpy's writer would say "Real")
    import json
    import zipfile
    with zipfile.ZipFile(pool_container) as zf:
        conf = json.loads(zf.read("resources/container.json"))
    assert {c["variableType"] for c in conf["connections"]} == {"Float64"}
    assert len(conf["connections"]) == len(system.connections)


def test_container_matches_the_runner(pool_container, container_run, fmu_dir):
    r = container_run
    assert len(r) == 3201 and abs(r["time"][-1] - 72.0) < 1e-9
    jac = simulate_system(POOL, build_dir=fmu_dir, algorithm="jacobi", echo_log=False)
    assert np.array_equal(jac.time, r["time"])
    diff = {n: float(np.max(np.abs(jac[n] - r[n]))) for n in RECORDED}
    print("\ncontainer vs simulate_system(jacobi), max |difference|:")
    for n, d in diff.items():
        print(f"  {n:16s} {d:.3g}")
    # the first step sees the initialized outputs, read in Initialization Mode: identical
    for n in RECORDED:
        assert diff[n] <= 1e-12, n

    # against the matching master mode (Jacobi, first coupling in initialization mode): equal
    system = ssp.read_system(POOL)
    ref = _init_mode_jacobi(system, fmu_dir, RECORDED, 3200)
    print("container vs Jacobi with the container's initialization, max |difference|:")
    for i, n in enumerate(RECORDED):
        d = float(np.max(np.abs(ref[:, i] - r[n])))
        print(f"  {n:16s} {d:.3g}")
        assert d <= 1e-12, n
    # and the navigation works inside the container
    err = np.hypot(r["navigator.x"] - r["vehicle.x"], r["navigator.y"] - r["vehicle.y"])
    assert np.sqrt(np.mean(err[r["time"] >= 9.0] ** 2)) < 0.2


def test_container_bindings_and_overrides_reach_the_components(tmp_path, fmu_dir):
    """A changed .ssv changes the container's start value and the run; start_values override it."""
    sys_dir = tmp_path / "pool-moved"
    shutil.copytree(POOL, sys_dir)
    ssv = sys_dir / "vehicle.ssv"
    text = ssv.read_text()
    assert '<ssv:Parameter name="x0"><ssv:Real value="3" unit="ft"/>' in text
    ssv.write_text(text.replace('<ssv:Parameter name="x0"><ssv:Real value="3" unit="ft"/>',
                                '<ssv:Parameter name="x0"><ssv:Real value="4.25" unit="ft"/>'))
    fmu = build_container(sys_dir, tmp_path / "moved.fmu", build_dir=fmu_dir, ensure=False)
    md = read_model_description(str(fmu))
    assert float({v.name: v for v in md.modelVariables}["vehicle.x0"].start) == 4.25
    r = simulate_fmu(str(fmu), stop_time=0.45, output_interval=H, output=["vehicle.x", "sonar.range"])
    assert r["vehicle.x"][0] == 4.25
    r2 = simulate_fmu(str(fmu), stop_time=0.45, output_interval=H, output=["vehicle.x"],
                      start_values={"vehicle.x0": 5.5})
    assert r2["vehicle.x"][0] == 5.5
    # the sonar sees the moved vehicle: the returns off the right wall (x = 12) are 1.25 ft shorter,
    # from the first step on (the container couples in initialization mode, where the vehicle's x
    # already follows x0)
    base = simulate_fmu(str(fmu), stop_time=0.45, output_interval=H, output=["sonar.range"],
                        start_values={"vehicle.x0": 3.0})
    for k in (1, 2):
        assert abs((base["sonar.range"][k] - r["sonar.range"][k]) - 1.25) < 0.1, k


def test_container_cli(fmu_dir, tmp_path, capsys):
    build = tmp_path / "build"                # a copy: the CLI may rebuild it if sources changed
    shutil.copytree(fmu_dir, build)
    assert cli_main(["container", "pool", "--build-dir", str(build)]) == 0
    assert f"wrote {build / 'pool_container.fmu'}" in capsys.readouterr().out
    assert validate_fmu(str(build / "pool_container.fmu")) == []


def test_container_errors_name_the_problem(tmp_path, fmu_dir):
    with pytest.raises(ssp.SspError, match="no such file or folder"):
        build_container(tmp_path / "nowhere", tmp_path / "x.fmu", build_dir=fmu_dir, ensure=False)
    empty = tmp_path / "empty-build"
    empty.mkdir()
    with pytest.raises(ssp.SspError, match="Vehicle.fmu"):
        build_container(POOL, tmp_path / "x.fmu", build_dir=empty, ensure=False)
