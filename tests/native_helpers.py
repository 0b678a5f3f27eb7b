"""Helpers of the native-FMU tests: one FMU instance driven call by call through fmpy (FMI 2 or
FMI 3, the same methods), its log kept, and a system's parameters per component."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy import calloc, free
from fmpy.fmi3 import FMU3Slave

from auvnav.cosim import ssp

REPO = Path(__file__).resolve().parents[1]
SYSTEMS = REPO / "systems"
#: The models with a C twin (fmus/<Model>/native/), one line each: the model whose recorded pool
#: inputs (fmus/<Model>/<Model>_in.csv) the tests feed it, its own or a model with the same inputs.
NATIVE_TWINS = {
    "EkfNavigator": "Navigator",
    "Guidance": "Guidance",
    "Navigator": "Navigator",
    "SlidingObserver": "Navigator",
    "Smoother": "Smoother",
    "Sonar": "Sonar",
    "Vehicle": "Vehicle",
}
#: every model with a C twin: those above and the Playback, which has no inputs (its reference is
#: its ping log, tests/test_native_playback.py)
NATIVE_MODELS = tuple(NATIVE_TWINS) + ("Playback",)
#: the sonar's surface code the SlidingObserver reads with wall_source = 1 (not among the recorded
#: inputs): the pool's four walls, halves (round to even), a code of no wall and no return
SURFACE_CODES = (11.0, 12.4, 12.5, 13.5, 14.0, 15.0, 0.0)


def recorded_inputs(model: str) -> dict:
    """Input name -> the recorded pool inputs (18 s) the tests feed a model's twins."""
    from auvnav.cosim import references

    inputs = references.read_csv(REPO / "fmus" / NATIVE_TWINS[model] / f"{NATIVE_TWINS[model]}_in.csv")
    inputs.pop("time")
    if model == "SlidingObserver":
        n = len(inputs["range"])
        inputs["surface"] = np.array([SURFACE_CODES[(k // 37) % len(SURFACE_CODES)] for k in range(n)])
    return inputs


def has_reference(model: str) -> bool:
    """Whether fmus/<Model>/<Model>_ref.csv holds the model's reference outputs (auvnav.cosim.references)."""
    return (REPO / "fmus" / model / f"{model}_ref.csv").is_file()


def systems_of(models=NATIVE_MODELS) -> list[str]:
    """The systems of systems/ whose every component is one of ``models`` (those that learn their
    map included: the native Navigator learns as the Python one does)."""
    out = []
    for d in sorted(SYSTEMS.iterdir()):
        if not (d / "SystemStructure.ssd").is_file():
            continue
        system = ssp.read_system(d)
        if all(Path(c.source).stem in models for c in system.components.values()):
            out.append(d.name)
    return out


def learning_systems(models=NATIVE_MODELS) -> list[str]:
    """The systems of :func:`systems_of` whose navigator learns its map (learn_map = true)."""
    return [s for s in systems_of(models)
            if any(v[1] is True for p in ssp.read_system(SYSTEMS / s).parameters.values()
                   for k, v in p.items() if k == "learn_map")]


def component_parameters(system_name: str) -> dict[str, tuple[str, dict]]:
    """component -> (model, {parameter: value}) of a system folder."""
    system = ssp.read_system(SYSTEMS / system_name)
    return {name: (Path(c.source).stem, {k: v for k, (_, v) in system.parameters.get(name, {}).items()})
            for name, c in system.components.items()}


class Instance:
    """One instance of an FMU, FMI 2 or FMI 3, with ``set``/``get`` by variable name and the
    log as (status, category, message); fmpy raises FMICallException on Error statuses."""

    def __init__(self, fmu, name="instance", logging_on=True, unzip_dir=None, reuse_unzipped=False):
        self.path = Path(fmu)
        self.md = read_model_description(str(fmu))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self._tmp = None
        if unzip_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="auvnav-native-test-")
            unzip_dir = self._tmp.name
        if reuse_unzipped and (Path(unzip_dir) / "modelDescription.xml").is_file():
            self.unzip_dir = str(unzip_dir)          # extracted by an earlier instance of this test
        else:
            self.unzip_dir = extract(str(fmu), unzipdir=str(unzip_dir))
        self.log: list[tuple[int, str, str]] = []
        mi = self.md.coSimulation.modelIdentifier
        if self.fmi3:
            self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir, modelIdentifier=mi,
                                   instanceName=name)
            self.slave.instantiate(loggingOn=logging_on, logMessage=self._log3)
        else:
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir, modelIdentifier=mi,
                                   instanceName=name)
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(self._log2)
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks = cb
            self.slave.instantiate(callbacks=cb, loggingOn=logging_on)

    def _log2(self, env, name, status, category, message):
        self.log.append((status, (category or b"").decode(), (message or b"").decode().replace("%%", "%")))

    def _log3(self, env, status, category, message):
        self.log.append((status, (category or b"").decode(), (message or b"").decode().replace("%%", "%")))

    def messages(self, min_status=0) -> list[str]:
        return [m for s, c, m in self.log if s >= min_status]

    # -- values
    def set(self, values: dict) -> None:
        s = self.slave
        by = {"Real": ([], []), "Integer": ([], []), "Boolean": ([], []), "String": ([], [])}
        for name, value in values.items():
            v = self.vars[name]
            t = {"Float64": "Real", "Int32": "Integer"}.get(v.type, v.type)
            by[t][0].append(v.valueReference)
            by[t][1].append(float(value) if t == "Real" else (int(value) if t == "Integer" else
                            (str(value) if t == "String" else bool(value))))
        if self.fmi3:
            if by["Real"][0]:
                s.setFloat64(*by["Real"])
            if by["Integer"][0]:
                s.setInt32(*by["Integer"])
            if by["Boolean"][0]:
                s.setBoolean(*by["Boolean"])
            if by["String"][0]:
                s.setString(*by["String"])
        else:
            if by["Real"][0]:
                s.setReal(*by["Real"])
            if by["Integer"][0]:
                s.setInteger(*by["Integer"])
            if by["Boolean"][0]:
                s.setBoolean(*by["Boolean"])
            if by["String"][0]:
                s.setString(*by["String"])

    def get(self, names) -> list[float]:
        vrs = [self.vars[n].valueReference for n in names]
        return list(self.slave.getFloat64(vrs) if self.fmi3 else self.slave.getReal(vrs))

    def outputs(self) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    # -- modes
    def enter(self, start=0.0):
        if self.fmi3:
            self.slave.enterInitializationMode(startTime=start)
        else:
            self.slave.setupExperiment(startTime=start)
            self.slave.enterInitializationMode()

    def exit(self):
        self.slave.exitInitializationMode()

    def step(self, t, h):
        return self.slave.doStep(t, h) if self.fmi3 else self.slave.doStep(currentCommunicationPoint=t,
                                                                         communicationStepSize=h)

    def close(self):
        try:
            self.slave.freeInstance()
        except Exception:
            pass
        if self._tmp is not None:
            self._tmp.cleanup()


def run_component(fmu, parameters: dict, inputs: dict, outputs, step=0.0225, name="instance", logging_on=True,
                  steps=1):
    """Drive one FMU as our master's Gauss-Seidel mode does (input row 0 in Initialization Mode,
    row k + 1 before the step from t_k; without inputs ``steps`` rows); returns (outputs as an array per name, the values read in
    Initialization Mode after the parameters and inputs were set, the instance's log)."""
    inst = Instance(fmu, name=name, logging_on=logging_on)
    try:
        n = len(next(iter(inputs.values()))) if inputs else steps
        inst.enter()
        inst.set(parameters)
        if inputs:
            inst.set({k: v[0] for k, v in inputs.items()})
        in_init = inst.get(outputs)
        inst.exit()
        rows = [inst.get(outputs)]
        for k in range(n - 1):
            if inputs:
                inst.set({key: v[k + 1] for key, v in inputs.items()})
            inst.step(k * step, step)
            rows.append(inst.get(outputs))
        data = np.array(rows)
        return {o: data[:, i] for i, o in enumerate(outputs)}, dict(zip(outputs, in_init)), inst.log
    finally:
        inst.close()


def same(a, b) -> bool:
    """Equal bit for bit (NaN where the other has NaN)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))
