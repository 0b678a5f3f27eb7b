"""Initialization as FMI 2.0 (4.2.4) and FMI 3.0 define it, on every FMU with every system's
parameter values.

The standard lets a host read outputs in Initialization Mode (libcosim and Ecos do, to pass them
on), so an output that follows from a parameter must show the parameter's consequence there:
each published output is ``initial="calculated"`` and an InitialUnknown whose dependencies are
the parameters (and, for the Smoother, the inputs its window starts from), and the slave builds
its core lazily on the first read after a parameter changed.

For every component of every system (FMI 2 and FMI 3 builds): instantiate, set the system's
parameters (before enterInitializationMode, or after it), enterInitializationMode, set every
input, get every output, exitInitializationMode, get them again: equal, and equal to what a
second instance that was never read before exitInitializationMode gives (the values the old,
exit-time setup produced, which the component and system tests hold to their references).
The native (C) twins (native_helpers.NATIVE_TWINS) go through the same sequence
and must give the Python FMUs' values bit for bit, in Initialization Mode and after it.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from auvnav.cosim import ssp
from auvnav.cosim.fmi import fmi2_callbacks

from native_helpers import NATIVE_MODELS

REPO = Path(__file__).resolve().parents[1]
SYSTEMS = sorted(d.name for d in (REPO / "systems").iterdir() if (d / "SystemStructure.ssd").is_file())


def _cases():
    out = []
    for name in SYSTEMS:
        system = ssp.read_system(REPO / "systems" / name)
        for comp, c in system.components.items():
            out.append(pytest.param(name, comp, Path(c.source).stem, id=f"{name}.{comp}"))
    return out


CASES = _cases()


@pytest.fixture(scope="module")
def extracted(fmu_dir, fmu3_dir, tmp_path_factory):
    root = tmp_path_factory.mktemp("init-unzip")
    cache = {}

    def get(model, version):
        key = (model, version)
        if key not in cache:
            path = (fmu_dir if version == 2 else fmu3_dir) / f"{model}.fmu"
            md = read_model_description(str(path))
            cache[key] = md, extract(str(path), unzipdir=str(root / f"{model}-{version}"))
        return cache[key]
    return get


def _typed(md):
    return {v.name: v for v in md.modelVariables}


class _Instance:
    """One FMU instance through fmpy's FMU2Slave / FMU3Slave, with a logger."""

    def __init__(self, md, unzip, version, name):
        self.version, self.md, self.vars = version, md, _typed(md)
        self.log = []
        if version == 2:
            self.cb = fmi2_callbacks(lambda *a: self.log.append(a))
            self.f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
            self.f.instantiate(callbacks=self.cb, loggingOn=True)
            self.f.setupExperiment(startTime=0.0)
        else:
            self.f = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
            self.f.instantiate(loggingOn=True, logMessage=lambda *a: self.log.append(a))

    def enter(self):
        if self.version == 2:
            self.f.enterInitializationMode()
        else:
            self.f.enterInitializationMode(startTime=0.0)

    def set(self, values: dict):
        for name, value in values.items():
            v = self.vars[name]
            t = v.type
            if t in ("Real", "Float64"):
                (self.f.setReal if self.version == 2 else self.f.setFloat64)([v.valueReference], [float(value)])
            elif t in ("Integer", "Int32"):
                (self.f.setInteger if self.version == 2 else self.f.setInt32)([v.valueReference], [int(value)])
            elif t == "Boolean":
                self.f.setBoolean([v.valueReference], [str(value).lower() in ("true", "1")])
            elif t == "String":
                self.f.setString([v.valueReference], [str(value)])

    def outputs(self) -> dict:
        outs = [v for v in self.md.modelVariables if v.causality == "output"]
        get = self.f.getReal if self.version == 2 else self.f.getFloat64
        return dict(zip((v.name for v in outs), get([v.valueReference for v in outs])))

    def free(self):
        self.f.terminate()
        self.f.freeInstance()


def _inputs(md) -> dict:
    """A distinct value for every Real input (not 0, not a start value)."""
    return {v.name: 1.25 + 0.5 * i for i, v in enumerate(v for v in md.modelVariables if v.causality == "input")}


def _same(a: dict, b: dict) -> list[str]:
    return [f"{k}: {a[k]!r} != {b[k]!r}" for k in a
            if not (a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])))]


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("when", ["before", "after"])
@pytest.mark.parametrize("system, component, model", CASES)
def test_outputs_read_in_initialization_mode_equal_those_after_it(system, component, model, when, version,
                                                                   extracted):
    md, unzip = extracted(model, version)
    params = {k: v for k, (_, v) in ssp.read_system(REPO / "systems" / system).parameters.get(component, {}).items()}
    inputs = _inputs(md)

    a = _Instance(md, unzip, version, f"{component}_a")
    if when == "before":
        a.set(params)                      # Instantiated: parameters before enterInitializationMode
    a.enter()
    if when == "after":
        a.set(params)
    a.set(inputs)
    in_init = a.outputs()
    a.f.exitInitializationMode()
    after = a.outputs()
    a.free()

    b = _Instance(md, unzip, version, f"{component}_b")   # never read before exitInitializationMode
    b.enter()
    b.set(params)
    b.set(inputs)
    b.f.exitInitializationMode()
    plain = b.outputs()
    b.free()

    assert not _same(in_init, after), f"{system}.{component} ({model}): Initialization Mode vs after: {_same(in_init, after)}"
    assert not _same(after, plain), f"{system}.{component} ({model}): read early vs not: {_same(after, plain)}"
    errors = [m for m in a.log + b.log if m[1] >= 3]     # (instance or environment, status, ...)
    assert not errors, errors


NATIVE = NATIVE_MODELS


NATIVE_CASES = [c for c in CASES if c.values[2] in NATIVE]     # the learning navigators included


@pytest.fixture(scope="module")
def extracted_native(native_fmu_dir, native_fmu3_dir, tmp_path_factory):
    root = tmp_path_factory.mktemp("init-unzip-native")
    cache = {}

    def get(model, version):
        key = (model, version)
        if key not in cache:
            path = (native_fmu_dir if version == 2 else native_fmu3_dir / "native") / f"{model}.fmu"
            md = read_model_description(str(path))
            cache[key] = md, extract(str(path), unzipdir=str(root / f"{model}-{version}"))
        return cache[key]
    return get


def _sequence(md, unzip, version, name, params, inputs, when):
    """The standard's sequence: (outputs read in Initialization Mode, outputs after exit, log)."""
    a = _Instance(md, unzip, version, name)
    try:
        if when == "before":
            a.set(params)
        a.enter()
        if when == "after":
            a.set(params)
        a.set(inputs)
        in_init = a.outputs()
        a.f.exitInitializationMode()
        return in_init, a.outputs(), a.log
    finally:
        a.free()


def _bits(a: dict, b: dict) -> list[str]:
    return [f"{k}: {a[k]!r} != {b[k]!r}" for k in a
            if math.copysign(1.0, a[k]) != math.copysign(1.0, b[k]) or not (a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]))]


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("when", ["before", "after"])
@pytest.mark.parametrize("system, component, model", NATIVE_CASES)
def test_native_fmus_give_the_python_fmus_outputs_in_initialization_mode(system, component, model, when, version,
                                                                         extracted, extracted_native):
    """The native (C) twin through the same sequence: in Initialization Mode and after it, every
    output bit for bit what the Python FMU gives (the Navigator's border point holding its first
    value, the Smoother's window from x_in, y_in as last set before exit), no Error logged."""
    params = {k: v for k, (_, v) in ssp.read_system(REPO / "systems" / system).parameters.get(component, {}).items()}
    md, unzip = extracted(model, version)
    inputs = _inputs(md)
    py_init, py_after, _ = _sequence(md, unzip, version, component, params, inputs, when)
    nmd, nunzip = extracted_native(model, version)
    c_init, c_after, log = _sequence(nmd, nunzip, version, component, params, inputs, when)
    assert not _bits(py_init, c_init), f"{system}.{component}: Initialization Mode: {_bits(py_init, c_init)}"
    assert not _bits(py_after, c_after), f"{system}.{component}: after exit: {_bits(py_after, c_after)}"
    assert not _bits(c_init, c_after)
    errors = [m for m in log if m[1] >= 3]
    assert not errors, errors


def test_native_inputs_set_late_in_initialization_mode_count(extracted, extracted_native):
    """The Smoother's window starts full of x_in, y_in as last set before exitInitializationMode,
    also when they change after a read; the Navigator's border point reads its first value
    (not x0, y0) in Initialization Mode and after, in both twins."""
    for model, first, second, outputs in (("Smoother", {"x_in": 2.0, "y_in": 3.0}, {"x_in": 7.5, "y_in": -1.25},
                                           ("x", "y")),
                                          ("Navigator", {"x0": 8.0, "y0": 6.0}, {"x0": 9.0, "y0": 1.5},
                                           ("x", "y", "border_x", "border_y"))):
        got = []
        for get in (extracted, extracted_native):
            md, unzip = get(model, 2)
            a = _Instance(md, unzip, 2, model.lower())
            a.enter()
            a.set(first)
            early = a.outputs()
            a.set(second)
            late = a.outputs()
            a.f.exitInitializationMode()
            got.append((early, late, a.outputs()))
            a.free()
        assert got[0] == got[1], model
        early, late, after = got[1]
        assert late == after and early != late
        if model == "Smoother":
            assert (after["x"], after["y"]) == (7.5, -1.25)
        else:
            assert (after["x"], after["y"]) == (9.0, 1.5) and after["border_x"] == early["border_x"] != 9.0


def _mine(fmu_dir):
    return sorted(p.stem for p in fmu_dir.glob("*.fmu"))


#: the Guidance's learned features (learned_count, learned[1..8].kind/a/b/c/d) are setup inputs too:
#: the first command avoids what the navigator has learned by then
LEARNED_INPUTS = {"learned_count"} | {f"learned[{i}].{f}" for i in range(1, 9) for f in ("kind", "a", "b", "c", "d")}
SETUP_INPUTS = {"Smoother": {"x_in", "y_in"}, "Sonar": {"x", "y"},
                "Guidance": {"x", "y", "heading", "speed"} | LEARNED_INPUTS}


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_parameter_dependent_outputs_are_initial_unknowns(version, fmu_dir, fmu3_dir):
    """Every output is calculated and an InitialUnknown whose dependencies are exactly the
    parameters and the inputs the core is built from (the Smoother's x_in, y_in fill its window;
    the Sonar's x, y give the vehicle's first clearance; the Guidance's first command follows
    from all its inputs, the learned features included): the knowns FMI 2.0 2.2.8 / FMI 3.0 allow there."""
    folder = fmu_dir if version == 2 else fmu3_dir
    models = _mine(folder)
    assert {"Navigator", "Vehicle", "Smoother", "Sonar"} <= set(models)
    for model in models:
        md = read_model_description(str(folder / f"{model}.fmu"))
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        assert outputs and all(v.initial == "calculated" and v.start is None for v in outputs), model
        unknowns = {u.variable.name: u for u in md.initialUnknowns}
        assert set(unknowns) == {v.name for v in outputs}, model
        params = {v.name for v in md.modelVariables if v.causality == "parameter"}
        extra = SETUP_INPUTS.get(model, set())
        for name, u in unknowns.items():
            assert {d.name for d in u.dependencies} == params | extra, (model, name)


def test_navigator_start_estimate_in_initialization_mode(extracted):
    """The issue as a host met it: x0 = 8 set, then x read in Initialization Mode is 8, not the
    declared 3.5 (FMI 2)."""
    md, unzip = extracted("Navigator", 2)
    a = _Instance(md, unzip, 2, "nav")
    a.set({"x0": 8.0, "y0": 6.0})
    a.enter()
    assert (a.outputs()["x"], a.outputs()["y"]) == (8.0, 6.0)
    a.set({"x0": 9.0})
    assert a.outputs()["x"] == 9.0
    a.f.exitInitializationMode()
    assert a.outputs()["x"] == 9.0
    a.free()


def test_every_system_component_is_covered():
    models = {c.values[2] for c in CASES}
    assert {"Vehicle", "Sonar", "Navigator", "Smoother", "Playback", "SlidingObserver", "EkfNavigator",
            "Guidance"} <= models
    assert len(CASES) >= 3 * len(SYSTEMS)
