"""The native (C) FMUs one by one, FMI 2.0 and FMI 3.0, against their Python twins.

* Each native FMU with its recorded inputs (fmus/<Model>/<Model>_in.csv) against the same
  <Model>_ref.csv as the Python FMU: bit for bit (so also within the 1e-12 of the Python test);
  a twin without a reference file of its own (the SlidingObserver, the EkfNavigator: the
  Navigator's recorded inputs) against its Python FMU's run, bit for bit.
* Each native FMU against the Python FMU for the parameters of every system that uses it (all
  weightings and modes of the navigator, circles, lines, segments, currents, turns): bit for bit
  on every output at every step; the navigator's table mode to 1e-12 (its table is computed with
  libm's exp/tanh, the Python one with numpy's SIMD ones).
* The model description is the Python FMU's but for generationTool, GUID, needsExecutionTool and
  the sources; `fmpy validate` is clean; no libpython in the library's dependencies; the GUID is
  reproducible and follows the sources; the FMU rebuilds from its sources/ with the readme's command.
* Initialization Mode: outputs read after the parameters are set equal those after
  exitInitializationMode. Out-of-range parameters end exitInitializationMode with Error and a
  logged reason (also with logging off), and every later doStep is refused with the reason.
* The communication step as the Python FMUs take it (``sample_period``): the Vehicle at odd steps
  (the remainder carried) bit for bit the Python FMU; the Sonar, Navigator and Smoother at their
  period (also set to 0.045 s, and within 1 ns of it) bit for bit, any other step refused with
  the Python FMU's reason and fmi2Error / fmi3Error, logged with logging off too.
* A NaN input holds the navigator's estimate with a warning, as the Python FMU does; an infinite
  heading refuses the step with Discard as the Python FMU does; FMU state get/set/serialize, the
  Vehicle's tick state included.
"""

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from lxml import etree

from auvnav.cosim import references
from auvnav.cosim.build import validate_fmus
from auvnav.cosim.native import build_native_fmus
from auvnav.cosim.paths import FMUS_DIR

from native_helpers import (NATIVE_MODELS, NATIVE_TWINS, Instance, component_parameters, has_reference,
                            recorded_inputs, run_component, same, systems_of)

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
MODELS = list(NATIVE_MODELS)
# the models fed recorded pool inputs (native_helpers.NATIVE_TWINS); the Playback has no inputs:
# its reference is its log (tests/test_native_playback.py)
RECORDED = [m for m in MODELS if m in NATIVE_TWINS]
SYSTEMS = systems_of()
STEP = references.STEP


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def dirs(request, fmu_dir, native_fmu_dir, native_fmu3_dir):
    """(python FMU folder, native FMU folder) of one FMI version."""
    if request.param == 2:
        return fmu_dir, native_fmu_dir
    return native_fmu3_dir, native_fmu3_dir / "native"


def _recorded(model):
    return recorded_inputs(model)


def _outputs(model, fmu_folder):
    """The outputs the reference file has, else every output of the model's FMU in fmu_folder."""
    if has_reference(model):
        return list(references.OUTPUTS[model])
    md = read_model_description(str(fmu_folder / f"{model}.fmu"))
    return [v.name for v in md.modelVariables if v.causality == "output"]


def _reference(model, py, inputs, outputs):
    """The reference outputs: <Model>_ref.csv, else the Python twin's run on the same inputs."""
    if has_reference(model):
        return references.read_csv(FMUS_DIR / model / f"{model}_ref.csv")
    return run_component(py / f"{model}.fmu", {}, inputs, outputs)[0]


# ------------------------------------------------------------------ against the references
@pytest.mark.parametrize("model", RECORDED)
def test_native_fmu_matches_reference(dirs, model):
    py, nat = dirs
    inputs = _recorded(model)
    outputs = _outputs(model, nat)
    got, _, log = run_component(nat / f"{model}.fmu", {}, inputs, outputs)
    stored = _reference(model, py, inputs, outputs)
    live = references.reference_outputs(model, inputs) if has_reference(model) else stored
    for name in outputs:
        assert np.max(np.abs(got[name] - stored[name])) <= 1e-12, f"{model}.{name} vs {model}_ref.csv"
        assert same(got[name], live[name]), f"{model}.{name}: not bit for bit the core's"
    assert not [m for s, c, m in log if s >= 1], log


def _inputs_for(model, n=801):
    """Recorded pool inputs (the first n rows) for a model; the vehicle takes scheduled commands;
    none for a model without inputs (the Playback)."""
    if model not in RECORDED:
        return {}
    return {k: v[:n] for k, v in _recorded(model).items()}


@pytest.mark.parametrize("system", SYSTEMS)
def test_native_equals_python_fmu_for_each_system(dirs, system):
    py, nat = dirs
    for comp, (model, params) in component_parameters(system).items():
        inputs = _inputs_for(model)
        if model == "Navigator" and int(params.get("mode", 0)) == 1:
            inputs["acceleration"] = np.sin(np.arange(801) * 0.01) * 0.05
            inputs["acceleration_lateral"] = np.cos(np.arange(801) * 0.013) * 0.02
        outputs = [v for v in Instance(py / f"{model}.fmu").outputs()]
        step = float(params.get("sample_period", STEP))        # pool-data steps at 0.045 s
        a, _, _ = run_component(py / f"{model}.fmu", params, inputs, outputs, step=step, steps=801)
        b, init, log = run_component(nat / f"{model}.fmu", params, inputs, outputs, step=step, steps=801)
        assert len(b[outputs[0]]) == 801
        for o in outputs:
            assert same(a[o], b[o]), (f"{system}: {comp}.{o} differs, max {np.nanmax(np.abs(a[o] - b[o])):.3g} "
                                      f"from step {int(np.argmax(a[o] != b[o]))}")
            # Initialization Mode already shows the initialized outputs
            assert same(init[o], b[o][0]), f"{system}: {comp}.{o} in Initialization Mode {init[o]} != {b[o][0]}"


# maps with every kind of surface the EKF treats apart, for the recorded inputs (the 12 x 12 ft
# pool): the pool's walls (segments) with a line across a corner, a wall segment and buoys (point
# targets), two of them on the walls the beam meets; and a map of one wall segment, the line x = 12
# and a buoy, where most returns hit nothing modeled (the tip's distance to the nearest surface)
_EKF_MAP = {"map[2].kind": 1, "map[2].a": 1.0, "map[2].b": 1.0, "map[2].c": -22.0,
            "map[3].kind": 2, "map[3].a": 4.0, "map[3].b": 9.0, "map[3].c": 8.0, "map[3].d": 9.0,
            "map[4].kind": 3, "map[4].a": 12.0, "map[4].b": 6.0, "map[4].c": 0.5,
            "map[5].kind": 3, "map[5].a": 6.0, "map[5].b": 0.0, "map[5].c": 0.4,
            "map[6].kind": 3, "map[6].a": 2.5, "map[6].b": 6.0, "map[6].c": 0.25}
_EKF_OPEN = {"map[1].kind": 2, "map[1].a": 0.0, "map[1].b": 0.0, "map[1].c": 12.0, "map[1].d": 0.0,
             "map[2].kind": 1, "map[2].a": 1.0, "map[2].b": 0.0, "map[2].c": -12.0,
             "map[3].kind": 3, "map[3].a": 0.0, "map[3].b": 12.0, "map[3].c": 0.5}
#: parameters beyond the systems' that take a twin down the other paths of its core
VARIANTS = [
    ("SlidingObserver", {"wall_source": 1, "dead_reckoning": 0}),
    ("SlidingObserver", {"wall_source": 1, "x0": 3.5, "y0": 2.5}),
    ("SlidingObserver", {"dead_reckoning": 0, "k1": 0.5, "k2": 0.0}),
    ("SlidingObserver", {"map[1].kind": 1, "map[1].a": 0.0, "map[1].b": 1.0, "map[1].c": -12.0,
                         "map[2].kind": 2, "map[2].a": 12.0, "map[2].b": -5.0, "map[2].c": 12.0, "map[2].d": 20.0}),
    ("EkfNavigator", {"tip_fallback": False}),
    ("EkfNavigator", {"bearing_frame": 1}),
    ("EkfNavigator", {"gate": 1.0, "velocity_walk": 0.0, "position_walk": 0.0}),
    ("EkfNavigator", _EKF_MAP),
    ("EkfNavigator", {**_EKF_MAP, "gate": 25.0, "tip_fallback": False, "sigma_p0": 3.0}),
    ("EkfNavigator", _EKF_OPEN),
    ("EkfNavigator", {**_EKF_OPEN, "gate": 100.0, "bearing_frame": 1}),
]


@pytest.mark.parametrize("model,params", VARIANTS, ids=[f"{m}-{i}" for i, (m, _) in enumerate(VARIANTS)])
def test_native_equals_python_fmu_off_the_systems_paths(dirs, model, params):
    py, nat = dirs
    inputs = _inputs_for(model)
    outputs = Instance(py / f"{model}.fmu").outputs()
    a, _, log_py = run_component(py / f"{model}.fmu", params, inputs, outputs)
    b, _, log_c = run_component(nat / f"{model}.fmu", params, inputs, outputs)
    for o in outputs:
        assert same(a[o], b[o]), (f"{model} {params}: {o} differs, max {np.nanmax(np.abs(a[o] - b[o])):.3g} "
                                  f"from step {int(np.argmax(a[o] != b[o]))}")
    assert [m for s, c, m in log_py if s >= 1] == [m for s, c, m in log_c if s >= 1] == []


def test_navigator_table_mode_agrees_with_python(dirs):
    py, nat = dirs
    params = {"table": True, "table_step": 0.1}
    inputs = _inputs_for("Navigator", 801)
    outputs = ["x", "y", "border_x", "border_y", "correction"]
    a, _, _ = run_component(py / "Navigator.fmu", params, inputs, outputs)
    b, _, _ = run_component(nat / "Navigator.fmu", params, inputs, outputs)
    c, _, _ = run_component(nat / "Navigator.fmu", {}, inputs, outputs)
    for o in outputs:
        assert np.max(np.abs(a[o] - b[o])) <= 1e-12, o
    # and the table is really used: bilinear interpolation is not the analytic potential
    assert np.max(np.abs(b["x"] - c["x"])) > 1e-6


VEHICLE_STEPS = [(0.0225, 0.03), (0.0225, 0.09), (0.0225, 0.01), (0.0225, 0.0225 + 1e-13), (0.045, 0.0225),
                 (0.03, 0.0225)]


@pytest.mark.parametrize("period, step", VEHICLE_STEPS, ids=[f"P{p:g}-h{h:.13g}" for p, h in VEHICLE_STEPS])
def test_vehicle_substeps_like_python(dirs, period, step):
    """Any communication step: whole periods inside each doStep, the remainder carried, the
    outputs after the last whole period; bit for bit the Python FMU's, whatever the step."""
    py, nat = dirs
    inputs = {k: v[:400] for k, v in _recorded("Vehicle").items()}
    outputs = list(references.OUTPUTS["Vehicle"])
    params = {"sample_period": period}
    a, ia, _ = run_component(py / "Vehicle.fmu", params, inputs, outputs, step=step)
    b, ib, log = run_component(nat / "Vehicle.fmu", params, inputs, outputs, step=step)
    for o in outputs:
        assert same(a[o], b[o]), (o, f"max {np.nanmax(np.abs(a[o] - b[o])):.3g}")
        assert same(ia[o], ib[o]), o
    assert not [m for s, c, m in log if s >= 1], log
    assert np.ptp(b["x"]) > 0.1


REFUSING = ["EkfNavigator", "Guidance", "Navigator", "SlidingObserver", "Smoother", "Sonar"]


@pytest.mark.parametrize("model", REFUSING)
def test_refusing_fmus_take_one_period_like_python(dirs, model):
    """sample_period set to the step (0.045 s): the same numbers as the Python FMU; a step within
    1 ns of the period is one period (the nominal one goes to the component: bit for bit the
    run at exactly the period)."""
    py, nat = dirs
    inputs = {k: v[::2][:300] for k, v in _recorded(model).items()}
    outputs = _outputs(model, nat)
    params = {"sample_period": 2 * STEP}
    a, _, _ = run_component(py / f"{model}.fmu", params, inputs, outputs, step=2 * STEP)
    b, _, log = run_component(nat / f"{model}.fmu", params, inputs, outputs, step=2 * STEP)
    assert all(same(a[o], b[o]) for o in outputs), model
    assert not [m for s, c, m in log if s >= 2], log
    exact, _, _ = run_component(nat / f"{model}.fmu", {}, inputs, outputs)
    off, _, _ = run_component(nat / f"{model}.fmu", {}, inputs, outputs, step=STEP + 3e-14)
    assert all(same(exact[o], off[o]) for o in outputs), model


def _refused(fmu, step, logging_on=True):
    """Initialize, then one doStep of ``step``: (status it raised with, the Error messages, the
    status of the next doStep, its Error message)."""
    inst = Instance(fmu, name="comp", logging_on=logging_on)
    try:
        inst.enter()
        inst.exit()
        with pytest.raises(FMICallException) as e:
            inst.step(0.0, step)
        first = [m for s, c, m in inst.log if s == 3 and c == "logStatusError"]
        n = len(inst.log)
        try:
            inst.step(0.0, STEP)
            again = (0, None)
        except FMICallException as e2:
            again = (e2.status, " ".join(m for s, c, m in inst.log[n:] if s >= 3))
        return e.value.status, first, again
    finally:
        inst.close()


@pytest.mark.parametrize("logging_on", [True, False], ids=["logging-on", "logging-off"])
@pytest.mark.parametrize("model", REFUSING)
def test_refusing_fmus_refuse_another_step_like_python(dirs, model, logging_on):
    """canHandleVariableCommunicationStepSize="false": a doStep of 0.03 s is refused with the
    Python FMU's reason (naming sample_period) and sticks; the native FMU logs it whatever loggingOn
    says and returns fmi2Error / fmi3Error (pythonfmu can only return fmi2Fatal from Python). The
    Python FMI 2 FMU logs it with logging on only (pythonfmu's rule), the same status either way."""
    py, nat = dirs
    status_py, msg_py, _ = _refused(py / f"{model}.fmu", 0.03, logging_on)
    status_c, msg_c, (again, why) = _refused(nat / f"{model}.fmu", 0.03, logging_on)
    fmi3 = "fmi3" in str(nat)
    assert status_py == (3 if fmi3 else 4) and status_c == 3
    expected = (f"comp: doStep at t=0 with communication step 0.03 s refused: {model} takes one sample every "
                f"sample_period = 0.0225 s (canHandleVariableCommunicationStepSize = false); step the system at "
                f"0.0225 s, or set sample_period to the step")
    assert msg_c == [expected]
    if logging_on or fmi3:
        assert msg_py[-1] == expected
    else:
        assert msg_py == []
    assert again == 3 and "doStep at t=0 with communication step 0.03 s refused" in why


def test_vehicle_fmu_state_keeps_the_ticks(dirs):
    """The FMU state holds (sample_period, ticks done, time of the first doStep): a run at an odd
    step (0.03 s, the remainder carried) restored in the middle goes on as it went."""
    _, nat = dirs
    inst = Instance(nat / "Vehicle.fmu")
    s = inst.slave
    outputs = list(references.OUTPUTS["Vehicle"])
    try:
        inst.enter()
        inst.exit()

        def run(k0, k1):
            rows = []
            for k in range(k0, k1):
                inst.step(0.5 + k * 0.03, 0.03)
                rows.append(inst.get(outputs))
            return np.array(rows)

        run(0, 101)
        state = s.getFMUState() if inst.fmi3 else s.getFMUstate()
        blob = s.serializeFMUState(state) if inst.fmi3 else s.serializeFMUstate(state)
        first = run(101, 300)
        (s.setFMUState if inst.fmi3 else s.setFMUstate)(s.deserializeFMUState(blob) if inst.fmi3
                                                        else s.deSerializeFMUstate(blob))
        second = run(101, 300)
        assert same(first, second)
    finally:
        inst.close()
    ref = Instance(nat / "Vehicle.fmu")
    try:
        ref.enter()
        ref.exit()
        fine = []
        for k in range(400):
            ref.step(0.5 + k * STEP, STEP)
            fine.append(ref.get(outputs))
    finally:
        ref.close()
    # after k + 1 steps of 0.03 s, floor(4 (k + 1) / 3) whole periods of 0.0225 s are done: the
    # outputs are the 0.0225 s run's after as many steps
    for k in range(101, 300):
        assert same(first[k - 101], fine[(k + 1) * 4 // 3 - 1]), k


# ------------------------------------------------------------------ the FMU files
def test_fmpy_validate_is_clean(dirs):
    _, nat = dirs
    problems = validate_fmus({m: nat / f"{m}.fmu" for m in MODELS})
    assert problems == {m: [] for m in MODELS}


def _compact(element) -> bytes:
    """An element without the white space between tags (the native description is pretty-printed:
    pythonfmu3 writes a String's <Start/> on its variable's line)."""
    parser = etree.XMLParser(remove_blank_text=True)
    return etree.tostring(etree.fromstring(etree.tostring(element), parser))


def _md(path):
    with zipfile.ZipFile(path) as z:
        return etree.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("model", MODELS)
def test_description_is_the_python_fmus(dirs, model):
    py, nat = dirs
    a, b = _md(py / f"{model}.fmu"), _md(nat / f"{model}.fmu")
    token = "instantiationToken" if a.get("fmiVersion") == "3.0" else "guid"
    for key in set(a.attrib) | set(b.attrib):
        if key in (token, "generationTool"):
            continue
        assert a.get(key) == b.get(key), key
    assert b.get("generationTool") == "auvnav native (C99)" and b.get(token) != a.get(token)
    ca, cb = a.find("CoSimulation"), b.find("CoSimulation")
    assert ca.get("needsExecutionTool") == "true" and cb.get("needsExecutionTool") is None
    assert {k: v for k, v in ca.attrib.items() if k != "needsExecutionTool"} == dict(cb.attrib)
    for tag in ("UnitDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables", "ModelStructure"):
        assert _compact(a.find(tag)) == _compact(b.find(tag)), tag
    if a.get("fmiVersion") == "2.0":
        assert [f.get("name") for f in cb.find("SourceFiles")] == ["fmu.c"]


@pytest.mark.parametrize("model", MODELS)
def test_library_needs_no_python(dirs, model, tmp_path):
    _, nat = dirs
    with zipfile.ZipFile(nat / f"{model}.fmu") as z:
        libs = [n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so")]
        assert len(libs) == 1
        lib = tmp_path / Path(libs[0]).name
        lib.write_bytes(z.read(libs[0]))
        names = z.namelist()
    assert "sources/fmu.c" in names and ("sources/buildDescription.xml" in names) == ("fmi3" in str(nat))
    if shutil.which("ldd"):
        deps = subprocess.run(["ldd", str(lib)], capture_output=True, text=True).stdout
        assert "libc" in deps and "python" not in deps.lower(), deps
    if shutil.which("nm"):
        undefined = subprocess.run(["nm", "-D", "--undefined-only", str(lib)], capture_output=True, text=True).stdout
        assert not re.search(r"\bPy|_Py", undefined), undefined
        exported = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True).stdout
        names = [line.split()[-1] for line in exported.splitlines() if line.strip()]
        assert names and all(n.startswith(("fmi2", "fmi3")) for n in names), names


def test_build_is_reproducible_and_the_guid_follows_the_sources(fmu_dir, native_fmu_dir, tmp_path):
    again = build_native_fmus(fmu_dir, 2, ["Smoother"], out_dir=tmp_path / "again", python_dir=fmu_dir)
    assert again["Smoother"].read_bytes() == (native_fmu_dir / "Smoother.fmu").read_bytes()
    src = tmp_path / "fmus"
    shutil.copytree(FMUS_DIR, src, ignore=shutil.ignore_patterns("*.png", "*.csv"))
    (src / "Smoother" / "native" / "smoother.c").write_text(
        (src / "Smoother" / "native" / "smoother.c").read_text() + "\n/* a changed source */\n")
    changed = build_native_fmus(fmu_dir, 2, ["Smoother"], out_dir=tmp_path / "changed", python_dir=fmu_dir,
                                fmus_dir=src)
    assert _md(changed["Smoother"]).get("guid") != _md(native_fmu_dir / "Smoother.fmu").get("guid")


def _readme_command(model):
    text = (FMUS_DIR / model / "native" / "README.md").read_text()
    m = re.search(r"^\s*(cc -std=c99 [^\n]*)$", text, re.MULTILINE)
    assert m, f"fmus/{model}/native/README.md has no rebuild command line starting 'cc -std=c99'"
    return m.group(1)


@pytest.mark.parametrize("model", RECORDED)
def test_rebuilds_from_its_sources_with_the_readme_command(fmu_dir, native_fmu_dir, model, tmp_path):
    """A user unzips the FMU, runs the readme's command in sources/ and swaps the binary in."""
    cmd = _readme_command(model)
    fmu = native_fmu_dir / f"{model}.fmu"
    work = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(work)
    old = work / "binaries" / "linux64" / f"{model}.so"
    old.unlink()
    subprocess.run(cmd.replace("<Model>", model), shell=True, cwd=work / "sources", check=True)
    shutil.move(str(work / "sources" / f"{model}.so"), old)
    rebuilt = tmp_path / f"{model}.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in sorted(work.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(work).as_posix())
    inputs = _recorded(model)
    outputs = _outputs(model, native_fmu_dir)
    got, _, _ = run_component(rebuilt, {}, inputs, outputs)
    stored = _reference(model, fmu_dir, inputs, outputs)
    assert all(same(got[o], stored[o]) for o in outputs)


# ------------------------------------------------------------------ initialization
def test_initialization_mode_outputs_follow_the_parameters(dirs):
    _, nat = dirs
    cases = {
        "Navigator": ({"x0": 8.0, "y0": 6.5, "vx0": 0.25, "vy0": -0.5}, {"x": 8.0, "y": 6.5, "vx": 0.25, "vy": -0.5}),
        "Vehicle": ({"x0": 5.0, "y0": 4.0, "theta0": 30.0, "v0": 0.5, "heading_noise": 0.0, "speed_noise": 0.0},
                    {"x": 5.0, "y": 4.0, "theta": 30.0, "v": 0.5, "speed_measured": 0.5, "heading_measured": 30.0}),
        "Sonar": ({"head_start": 370.0}, {"head": 10.0, "bearing": 10.0, "range": 0.0}),
        "Smoother": ({"x_in": 2.5, "y_in": 7.0}, {"x": 2.5, "y": 7.0}),
        "SlidingObserver": ({"x0": 8.0, "y0": 6.5, "vx0": 0.25, "vy0": -0.5},
                            {"x": 8.0, "y": 6.5, "vx": 0.25, "vy": -0.5}),
        "EkfNavigator": ({"x0": 8.0, "y0": 6.5, "sigma_p0": 2.0}, {"x": 8.0, "y": 6.5, "position_sigma": 8.0 ** 0.5}),
        "Playback": ({"time_offset": 0.1}, {"range": 13.009118430653247, "bearing": 3.426295700281976,
                                            "ping_time": 0.09}),
    }
    for model, (params, expected) in cases.items():
        inst = Instance(nat / f"{model}.fmu")
        try:
            inst.enter()
            before = dict(zip(expected, inst.get(list(expected))))
            inst.set(params)
            during = dict(zip(expected, inst.get(list(expected))))
            inst.exit()
            after = dict(zip(expected, inst.get(list(expected))))
        finally:
            inst.close()
        assert during == expected == after, (model, during, after)
        assert before != expected, model          # the start values are not the answer


BAD_PARAMETERS = [
    ("Vehicle", {"a1": 0.0}, "a1 must be > 0"),
    ("Vehicle", {"v0": -1.0}, "v0 = -1.0 is below its minimum 0.0"),
    ("Vehicle", {"turn1_rudder": 45.0}, "turn1_rudder = 45.0 is above its maximum 30.0"),
    ("Vehicle", {"seed": -3}, "seed = -3 is below its minimum 0"),
    ("Vehicle", {"x0": float("nan")}, "x0 is NaN"),
    ("Sonar", {"range_max": 0.5}, "range_min/range_max must satisfy"),
    ("Sonar", {"p_dropout": 1.5}, "p_dropout = 1.5 is above its maximum 1.0"),
    ("Sonar", {"p_dropout": 0.6, "p_false_in": 0.6}, "p_false_in + p_false_out + p_dropout must be <= 1"),
    ("Sonar", {"world[2].kind": 3, "world[2].c": 0.0}, "world[2].c (radius) must be > 0"),
    ("Sonar", {"world[1].kind": 7}, "world[1].kind = 7 is above its maximum 4"),
    ("Navigator", {"lambda": 0.0}, "lambda must be > 0"),
    ("Navigator", {"mu": -1.0}, "mu = -1.0 is below its minimum 0.0"),
    ("Navigator", {"weighting": 5}, "weighting = 5 is above its maximum 2"),
    ("Navigator", {"table": True, "table_step": 0.0}, "table_step must be > 0"),
    ("Navigator", {"map[1].kind": 1, "map[1].a": 0.0, "map[1].b": 0.0}, "map[1].a and map[1].b are both 0"),
    ("SlidingObserver", {"map[1].c": 1.0, "map[1].kind": 3},
     "map[1]: the sliding-mode observer needs axis-parallel walls (a rectangle, a line x = c or y = c, an "
     "axis-parallel segment), got Circle(cx=0.0, cy=0.0, r=1.0)"),
    ("SlidingObserver", {"k1": float("inf")}, "k1 must be >= 0, got inf"),
    ("SlidingObserver", {"map[1].kind": 0}, "map: no wall in the map (the sliding-mode observer needs at least one)"),
    ("EkfNavigator", {"sigma_p0": 0.0}, "sigma_p0 must be > 0 and finite, got 0.0"),
    ("EkfNavigator", {"x0": float("inf")}, "x0 must be finite, got inf"),
    ("EkfNavigator", {"map[1].kind": 0}, "map: the modeled map has no surfaces (every map[i].kind is 0)"),
    ("Smoother", {"window": 0}, "window = 0 is below its minimum 1"),
    ("Smoother", {"window": 20_000_000}, "window = 20000000 is too long: at most 16777216 samples"),
    ("Guidance", {"lookahead": 0.0}, "lookahead must be > 0, got 0.0"),
    ("Guidance", {"survey_legs": 3}, "a repeating survey needs an even number of legs"),
    ("Guidance", {"path": 0, "wp[2].x": 13.0},
     "wp[2] (13, 3) ft lies outside map[1], the pool (0..12 x 0..12 ft): the mission cannot be flown"),
    ("Guidance", {"avoid_angle": 95.0}, "avoid_angle = 95.0 is above its maximum 90.0"),
    ("Playback", {"time_offset": float("nan")}, "parameter time_offset is NaN: a number is expected"),
    ("Playback", {"time_offset": float("inf")}, "ValueError: time_offset must be finite, got inf"),
    ("Playback", {"log_path": "/nonexistent/log.csv"},
     "ValueError: ping log /nonexistent/log.csv: cannot read it: No such file or directory"),
]


@pytest.mark.parametrize("logging_on", [True, False], ids=["logging-on", "logging-off"])
@pytest.mark.parametrize("model,params,reason", BAD_PARAMETERS,
                         ids=[f"{m}-{next(iter(p))}" for m, p, _ in BAD_PARAMETERS])
def test_out_of_range_parameter_is_refused(dirs, model, params, reason, logging_on):
    _, nat = dirs
    inst = Instance(nat / f"{model}.fmu", name="comp", logging_on=logging_on)
    try:
        inst.enter()
        inst.set(params)
        with pytest.raises(FMICallException) as e:
            inst.exit()
        assert e.value.status == 3                               # Error
        errors = [(c, m) for s, c, m in inst.log if s == 3]
        assert errors and errors[-1][0] == "logStatusError"
        assert reason in errors[-1][1] and "exitInitializationMode" in errors[-1][1], errors
        with pytest.raises(FMICallException) as e:
            inst.step(0.0, STEP)
        assert e.value.status == 3 and reason in inst.log[-1][2]
    finally:
        inst.close()


# the new twins' refusals as the Python twins word it (also the order of the checks: the first
# refused slot of two is named)
SAME_REFUSALS = [(m, p) for m, p, _ in BAD_PARAMETERS if m in ("SlidingObserver", "EkfNavigator")] + [
    ("SlidingObserver", {"map[2].kind": 1, "map[2].a": 1.0, "map[2].b": 1.0, "map[3].kind": 1, "map[3].a": float("inf")}),
    ("SlidingObserver", {"map[2].kind": 2, "map[2].a": 1.0, "map[2].b": 1.0, "map[2].c": 2.0, "map[2].d": 3.0}),
    ("EkfNavigator", {"map[3].a": float("inf")}),
] + [("Guidance", p) for m, p, _ in BAD_PARAMETERS if m == "Guidance"] + [("Guidance", {"path": 0, **p}) for p in (
    # infeasible missions (auvnav/mission.py) and paths that cannot be planned (auvnav/path.py)
    {"map[2].kind": 3, "map[2].a": 9.0, "map[2].b": 9.0, "map[2].c": 0.5},
    {"map[2].kind": 2, "map[2].a": 6.0, "map[2].b": 1.0, "map[2].c": 6.0, "map[2].d": 5.0},
    {"map[2].kind": 1, "map[2].a": 1.0, "map[2].b": 1.0, "map[2].c": -15.0},
    {"wp[2].x": 3.0, "wp[2].y": 3.0},
    {"waypoints": 3, "wp[2].x": 9.0, "wp[3].x": 5.0, "wp[3].y": 3.0},
    {"wp[2].x": 4.0},
    {"wp[3].x": float("inf")},
)] + [("Guidance", p) for p in (
    {"safety_distance": 6.0}, {"safety_distance": float("inf")}, {"survey_length": 10.0},
    {"map[2].kind": 2, "map[2].a": 6.0, "map[2].b": 2.0, "map[2].c": 6.0, "map[2].d": 4.0},
    {"cruise_speed": 1.0}, {"b2": 0.0}, {"sm_eta": 0.0}, {"rpm_max": float("inf")}, {"survey_spacing": 1.0},
    {"turn_rudder": 40.0}, {"speed_kp": float("inf")}, {"a1": float("inf")},
    {"ramp_turns": True}, {"ramp_turns": True, "turn_rudder": 15.0, "sm_eta": 12.0},
    {"ramp_turns": True, "turn_rudder": 20.0, "sm_eta": 6.0, "sm_lambda": 0.5, "b2": -1.0},
)] + [("Navigator", {"learn_map": True, **p}) for p in (
    # the map learning's parameters (auvnav/mapping.py), and a bad map with learning on
    {"learn_buffer": 8}, {"learn_gate": float("nan")}, {"learn_spread": 400.0}, {"learn_min_points": 5000},
    {"learn_scan_pings": 0}, {"learn_link": 0.0}, {"map[1].kind": 3, "map[1].c": 0.0},
)]


def _setup_failure(fmu, params):
    inst = Instance(fmu, name="comp")
    try:
        inst.enter()
        inst.set(params)
        with pytest.raises(FMICallException):
            inst.exit()
        return [m for s, c, m in inst.log if s >= 3 and "setup failed" in m][-1]
    finally:
        inst.close()


@pytest.mark.parametrize("model,params", SAME_REFUSALS, ids=[f"{m}-{i}" for i, (m, _) in enumerate(SAME_REFUSALS)])
def test_refused_parameters_are_worded_as_the_python_twins(dirs, model, params):
    """The message of the core's ValueError, without Python's exception type and source line."""
    py, nat = dirs
    python = _setup_failure(py / f"{model}.fmu", params)
    native = _setup_failure(nat / f"{model}.fmu", params)
    assert re.sub(r" \(at [^()]*\)$", "", python.replace(": ValueError: ", ": ", 1)) == native


def test_fixed_parameter_cannot_be_set_after_initialization(native_fmu_dir):
    inst = Instance(native_fmu_dir / "Navigator.fmu", name="nav")
    try:
        inst.enter()
        inst.exit()
        with pytest.raises(FMICallException):
            inst.set({"mu": 1.0})
        assert "fixed parameter mu cannot be set" in inst.log[-1][2]
        inst.set({"range": 5.0})                                 # inputs can
        inst.step(0.0, STEP)
    finally:
        inst.close()


def _guidance_inputs(variant):
    """The recorded pool inputs with the navigator's learned features (a circle on the recorded
    track from step 100, a wall segment beside it from step 300, an ignored line and a radius-0
    circle beyond learned_count), NaN inputs, or both."""
    inputs = _inputs_for("Guidance")
    n = len(inputs["x"])
    if variant in ("learned", "both"):
        count = np.where(np.arange(n) >= 300, 2.0, np.where(np.arange(n) >= 100, 1.0, 0.0))
        count[600:] = 4.0
        inputs["learned_count"] = count
        for i, (kind, a, b, c, d) in enumerate([(3, 7.5, 3.4, 0.3, 0), (2, 5.0, 4.3, 9.0, 4.3),
                                                  (1, 1.0, 1.0, -20.0, 0), (3, 6.0, 6.0, 0.0, 0)], 1):
            for f, value in zip(("kind", "a", "b", "c", "d"), (kind, a, b, c, d)):
                inputs[f"learned[{i}].{f}"] = np.full(n, float(value))
    if variant in ("nan", "both"):
        for name, k in (("x", 150), ("x", 151), ("speed", 500), ("heading", 650)):
            inputs[name] = inputs[name].copy()
            inputs[name][k] = np.nan
    return inputs


#: Guidance parameters off the systems' paths: open waypoint missions (complete), a map with a
#: circle, a line and a segment near the recorded track, no avoidance, a tight safety distance
GUIDANCE_VARIANTS = [
    {},
    {"path": 0, "repeat": False, "waypoints": 3, "wp[1].x": 3.0, "wp[1].y": 2.5, "wp[2].x": 6.0, "wp[2].y": 3.0,
     "wp[3].x": 7.0, "wp[3].y": 5.0},
    {"map[2].kind": 3, "map[2].a": 8.0, "map[2].b": 3.9, "map[2].c": 0.4,
     "map[3].kind": 1, "map[3].a": 0.0, "map[3].b": 1.0, "map[3].c": -1.6,
     "map[4].kind": 2, "map[4].a": 9.5, "map[4].b": 5.0, "map[4].c": 9.5, "map[4].d": 7.0,
     "survey_y0": 2.6, "survey_legs": 2, "safety_distance": 0.8},
    {"safety_distance": 0.0},
    {"safety_distance": 0.5, "avoid_angle": 60.0, "survey_heading": 10.0, "survey_length": 6.0},
    # turns entered along the rate response, in the rudder budget: the path's and the avoidance's
    {"ramp_turns": True, "turn_rudder": 17.2, "sm_eta": 12.0, "sm_phi": 4.0},
    {"ramp_turns": True, "turn_rudder": 15.0, "sm_eta": 12.0, "sm_phi": 4.0, "survey_spacing": 2.6,
     "safety_distance": 0.5, "avoid_angle": 60.0, "survey_heading": 10.0, "survey_length": 6.0},
]


def _guidance_pair(dirs, variant, k):
    """The Python and the native Guidance on _guidance_inputs(variant) with GUIDANCE_VARIANTS[k]:
    every output bit for bit, the same warnings and hold messages; (native outputs, messages)."""
    py, nat = dirs
    params, inputs = GUIDANCE_VARIANTS[k], _guidance_inputs(variant)
    outputs = Instance(py / "Guidance.fmu").outputs()
    a, ia, log_py = run_component(py / "Guidance.fmu", params, inputs, outputs)
    b, ib, log_c = run_component(nat / "Guidance.fmu", params, inputs, outputs)
    for o in outputs:
        assert same(a[o], b[o]), (f"{params} {variant}: {o} differs, max {np.nanmax(np.abs(a[o] - b[o])):.3g} "
                                  f"from step {int(np.argmax(a[o].view(np.uint64) != b[o].view(np.uint64)))}")
        assert same(ia[o], ib[o]), o
    said_py = [(s, m) for s, c, m in log_py if s >= 1 or c == "logAll"]
    said_c = [(s, m) for s, c, m in log_c if s >= 1 or c == "logAll"]
    assert said_c == said_py
    return b, said_c


@pytest.mark.parametrize("variant", ["plain", "learned", "nan", "both"])
@pytest.mark.parametrize("k", range(len(GUIDANCE_VARIANTS)), ids=[f"params{k}" for k in range(len(GUIDANCE_VARIANTS))])
def test_native_guidance_equals_python_with_learned_features_and_nan(dirs, variant, k):
    """Learned features coming in, NaN inputs (the command held, the rate observer advancing) and
    the avoidance's holds: every output bit for bit, and the same warnings and hold messages."""
    _guidance_pair(dirs, variant, k)


def test_native_guidance_holds_and_resumes_as_python(dirs):
    """A learned circle on the recorded track: the guidance holds (rpm 0) and resumes, logged as
    the Python FMU logs it; a NaN holds the command while the rate observer advances."""
    b, said = _guidance_pair(dirs, "both", 4)
    assert b["holding"].max() == 1.0 and b["rpm_command"][b["holding"] == 1.0].max() == 0.0
    messages = [m for _, m in said]
    assert any(m.endswith("no heading keeps the safety distance 0.5 ft at (7.54, 3.11) ft (0.01 ft from learned[1]); "
                          "holding: rpm 0 until one does") for m in messages), messages
    assert any("a safe heading again after holding since t = " in m for m in messages), messages
    assert "t = 3.3525 s: NaN input x; command held (warning 1)" in messages
    # row 150 (x NaN): the command of row 149 held, the rate observer advanced over the step
    assert b["rudder_command"][150] == b["rudder_command"][149] and b["rate_estimate"][150] != b["rate_estimate"][149]


# ------------------------------------------------------------------ bad inputs
def test_nan_input_holds_the_estimate_like_python(fmu_dir, native_fmu_dir):
    inputs = _inputs_for("Navigator", 801)
    for k in (100, 101, 300):
        inputs["range"][k] = np.nan
    for k in range(400, 430):
        inputs["heading"][k] = np.nan
    outputs = ["x", "y", "border_x", "border_y", "correction", "vx", "vy"]
    a, _, log_py = run_component(fmu_dir / "Navigator.fmu", {}, inputs, outputs)
    b, _, log_c = run_component(native_fmu_dir / "Navigator.fmu", {}, inputs, outputs)
    for o in outputs:
        assert same(a[o], b[o]), o
    assert b["x"][101] == b["x"][99] and b["x"][102] != b["x"][101]   # held for the NaN steps only
    warn_py = [m for s, c, m in log_py if s == 1]
    warn_c = [m for s, c, m in log_c if s == 1]
    assert warn_c == warn_py and len(warn_c) == 10                # the first ten of 33
    assert warn_c[0] == "t = 2.2275 s: NaN input range; estimate held (warning 1)"


def test_infinite_heading_refuses_the_step_as_python_does(fmu_dir, native_fmu_dir):
    inputs = _inputs_for("Navigator", 20)
    inputs["heading"][10] = np.inf
    for fmu in (fmu_dir, native_fmu_dir):                       # both: Discard, before the core runs
        with pytest.raises(FMICallException) as e:
            run_component(fmu / "Navigator.fmu", {}, inputs, ["x"])
        assert e.value.status == 2


# ------------------------------------------------------------------ FMU state
@pytest.mark.parametrize("model", RECORDED)
def test_fmu_state_get_set_and_serialize(dirs, model):
    py, nat = dirs
    inputs = _recorded(model)
    outputs = _outputs(model, nat)
    inst = Instance(nat / f"{model}.fmu")
    s = inst.slave
    try:
        inst.enter()
        inst.set({k: v[0] for k, v in inputs.items()})
        inst.exit()

        def run(k0, k1):
            rows = []
            for k in range(k0, k1):
                inst.set({key: v[k + 1] for key, v in inputs.items()})
                inst.step(k * STEP, STEP)
                rows.append(inst.get(outputs))
            return np.array(rows)

        run(0, 200)
        state = s.getFMUState() if inst.fmi3 else s.getFMUstate()
        blob = s.serializeFMUState(state) if inst.fmi3 else s.serializeFMUstate(state)
        first = run(200, 500)
        (s.setFMUState if inst.fmi3 else s.setFMUstate)(state)
        second = run(200, 500)
        restored = s.deserializeFMUState(blob) if inst.fmi3 else s.deSerializeFMUstate(blob)
        (s.setFMUState if inst.fmi3 else s.setFMUstate)(restored)
        third = run(200, 500)
        assert same(first, second) and same(first, third)
        damaged = bytearray(blob)
        damaged[10] ^= 0xFF
        with pytest.raises(FMICallException):
            s.deserializeFMUState(bytes(damaged)) if inst.fmi3 else s.deSerializeFMUstate(bytes(damaged))
        with pytest.raises(FMICallException):
            s.deserializeFMUState(bytes(blob[:40])) if inst.fmi3 else s.deSerializeFMUstate(bytes(blob[:40]))
        (s.freeFMUState if inst.fmi3 else s.freeFMUstate)(state)
        stored = _reference(model, py, inputs, outputs)
        assert all(same(first[:, i], stored[o][201:501]) for i, o in enumerate(outputs))
    finally:
        inst.close()


def test_two_instances_in_one_process_are_independent(native_fmu_dir):
    inputs = {k: v[:400] for k, v in _recorded("Sonar").items()}
    alone1, _, _ = run_component(native_fmu_dir / "Sonar.fmu", {"seed": 1}, inputs, ["range", "bearing"])
    alone2, _, _ = run_component(native_fmu_dir / "Sonar.fmu", {"seed": 2}, inputs, ["range", "bearing"])
    a, b = Instance(native_fmu_dir / "Sonar.fmu", "a"), Instance(native_fmu_dir / "Sonar.fmu", "b")
    try:
        for inst, seed in ((a, 1), (b, 2)):
            inst.enter()
            inst.set({"seed": seed, **{k: v[0] for k, v in inputs.items()}})
            inst.exit()
        rows = {"a": [a.get(["range", "bearing"])], "b": [b.get(["range", "bearing"])]}
        for k in range(399):
            for key, inst in (("a", a), ("b", b)):
                inst.set({n: v[k + 1] for n, v in inputs.items()})
                inst.step(k * STEP, STEP)
                rows[key].append(inst.get(["range", "bearing"]))
    finally:
        a.close()
        b.close()
    assert same(np.array(rows["a"])[:, 1], alone1["bearing"]) and same(np.array(rows["b"])[:, 1], alone2["bearing"])
