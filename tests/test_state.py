"""FMU state: fmi2GetFMUstate / fmi2SetFMUstate and serialization restore ALL internal state.

For every FMU of fmus/ (driven by its recorded inputs ``fmus/<Model>/<Model>_in.csv``, or, for an
FMU without them, by the inputs its component sees in the first system of systems/ that uses it):
save the state at t1, run to t2, restore, run to t2 again -> identical outputs; and the state
serialized at t1, deserialized into a FRESH instance, run to t2 -> identical outputs. Between t1
and t2 the hidden state matters (random generators, the smoother's window, the navigator's
history), so a state that kept only the FMI variables would fail.

The pool system as a whole, through fmpy's low-level API: a hand-written Gauss-Seidel loop over the
four FMUs (checked equal to our master), all four states saved at t1 and restored after t2.
"""

import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from auvnav.cosim import references, ssp
from auvnav.cosim.build import discover_slaves
from auvnav.cosim.master import simulate_system

REPO = Path(__file__).resolve().parents[1]
MODELS = sorted(discover_slaves())
H = 0.0225
K1, K2 = 300, 700         # t1 = 6.75 s, t2 = 15.75 s: inside and past the first scan (9 s)


def _system_inputs(model, fmu_dir):
    """The inputs of the first component built from ``model`` in systems/*, from a short run."""
    for folder in sorted((REPO / "systems").iterdir()):
        if not (folder / "SystemStructure.ssd").is_file():
            continue
        system = ssp.read_system(folder)
        for name, comp in system.components.items():
            if Path(comp.source).stem == model:
                r = simulate_system(folder, build_dir=fmu_dir, stop_time=K2 * H + 1e-9, echo_log=False)
                cols = {c.split(".", 1)[1]: r[c] for c in r.columns if c.startswith(name + ".")
                        and comp.connectors[c.split(".", 1)[1]].kind == "input"}
                return cols
    return {}


def _inputs(model, fmu_dir):
    path = REPO / "fmus" / model / f"{model}_in.csv"
    if path.is_file():
        inputs = references.read_csv(path)
        inputs.pop("time")
        return inputs
    return _system_inputs(model, fmu_dir)


class Instance:
    """One FMU instance through fmpy's FMU2Slave, initialized with its default parameters."""

    def __init__(self, fmu, name, inputs):
        self.md = read_model_description(str(fmu))
        self.dir = tempfile.mkdtemp(prefix="auvnav-state-")
        unzip = extract(str(fmu), unzipdir=self.dir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.in_names = [n for n in inputs if n in self.vars and self.vars[n].causality == "input"]
        self.in_vr = [self.vars[n].valueReference for n in self.in_names]
        self.out_vr = [v.valueReference for v in self.md.modelVariables
                       if v.causality == "output" and v.type == "Real"]
        self.inputs = np.column_stack([inputs[n] for n in self.in_names]) if self.in_names else None
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if self.in_names:
            self.fmu.setReal(self.in_vr, self.inputs[0].tolist())
        self.fmu.exitInitializationMode()

    def run(self, k_from, k_to):
        out = []
        for k in range(k_from, k_to):
            if self.in_names:
                self.fmu.setReal(self.in_vr, self.inputs[min(k + 1, len(self.inputs) - 1)].tolist())
            self.fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            out.append(self.fmu.getReal(self.out_vr))
        return np.array(out)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.mark.parametrize("model", MODELS)
def test_state_roundtrip_restores_everything(fmu_dir, model):
    md = read_model_description(str(fmu_dir / f"{model}.fmu"))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    inputs = _inputs(model, fmu_dir)
    a = Instance(fmu_dir / f"{model}.fmu", f"{model.lower()}_a", inputs)
    b = Instance(fmu_dir / f"{model}.fmu", f"{model.lower()}_b", inputs)
    try:
        a.run(0, K1)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        first = a.run(K1, K2)
        a.fmu.setFMUstate(state)
        again = a.run(K1, K2)
        np.testing.assert_array_equal(again, first, err_msg=f"{model}: get/set FMU state")

        # a fresh instance, still at t = 0, takes the serialized state of t1
        b_state = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(b_state)
        fresh = b.run(K1, K2)
        np.testing.assert_array_equal(fresh, first, err_msg=f"{model}: serialized FMU state")
        a.fmu.freeFMUstate(state)
        b.fmu.freeFMUstate(b_state)
        assert len(first) == K2 - K1 and np.all(np.isfinite(first) | np.isnan(first))
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("model", [m for m in ("Vehicle", "Sonar", "Smoother", "Navigator") if m in MODELS])
def test_hidden_state_matters(fmu_dir, model):
    """Control: a fresh instance that only gets the FMI variables of t1 (no internal state)
    diverges, so the round trip above really restores the random generator / window / history."""
    inputs = _inputs(model, fmu_dir)
    a = Instance(fmu_dir / f"{model}.fmu", f"{model.lower()}_c", inputs)
    b = Instance(fmu_dir / f"{model}.fmu", f"{model.lower()}_d", inputs)
    try:
        a.run(0, K1)
        first = a.run(K1, K2)
        # b: the same inputs from t1 on, but the internal state of t = 0 (fresh window, generator
        # at its start, no history); what a state of the FMI variables alone would amount to
        second = b.run(K1, K2)
        assert not np.array_equal(first, second), f"{model}: no hidden state between t1 and t2?"
    finally:
        a.close()
        b.close()


def _pool_loop(system, fmu_dir, names):
    comps = {}
    order = ssp.topological_order(system)
    for n in order:
        fmu = fmu_dir / Path(system.components[n].source).name
        md = read_model_description(str(fmu))
        d = tempfile.mkdtemp(prefix="auvnav-state-pool-")
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), unzipdir=d),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=n)
        comps[n] = (s, {v.name: v for v in md.modelVariables}, d)
    return order, comps


def test_pool_system_state_roundtrip(fmu_dir):
    system = ssp.read_system(REPO / "systems" / "pool")
    order, comps = _pool_loop(system, fmu_dir, None)
    feeds = [(c.end_element, c.end_connector, c.start_element, c.start_connector) for c in system.connections]
    recorded = [(n, v) for n in order for v, conn in system.components[n].connectors.items() if conn.kind == "output"]
    vr = {(n, v): comps[n][1][v].valueReference for n in order for v in comps[n][1]}
    values = {}

    def read_outputs(n):
        names = [v for c, v in recorded if c == n]
        for v, x in zip(names, comps[n][0].getReal([vr[(n, v)] for v in names])):
            values[(n, v)] = x

    def set_inputs(n):
        ins = [(e_c, s_el, s_c) for e_el, e_c, s_el, s_c in feeds if e_el == n]
        if ins:
            comps[n][0].setReal([vr[(n, e_c)] for e_c, _, _ in ins], [values[(s_el, s_c)] for _, s_el, s_c in ins])

    try:
        for n in order:
            s, variables, _ = comps[n]
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            for var, (vtype, value) in system.parameters.get(n, {}).items():
                ref = [variables[var].valueReference]
                {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[variables[var].type](ref, [value])
            set_inputs(n)
            s.exitInitializationMode()
            read_outputs(n)

        def run(k_from, k_to):
            rows = []
            for k in range(k_from, k_to):
                for n in order:
                    set_inputs(n)
                    comps[n][0].doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
                    read_outputs(n)
                rows.append([values[key] for key in recorded])
            return np.array(rows)

        head = run(0, K1)
        states = {n: comps[n][0].getFMUstate() for n in order}
        saved = dict(values)
        first = run(K1, 3200)
        for n in order:
            comps[n][0].setFMUstate(states[n])
        values.clear()
        values.update(saved)
        again = run(K1, 3200)
        np.testing.assert_array_equal(again, first)

        # the hand-written loop is our master's Gauss-Seidel run
        ref = simulate_system(REPO / "systems" / "pool", build_dir=fmu_dir, echo_log=False)
        whole = np.vstack([head, first])
        for i, (n, v) in enumerate(recorded):
            np.testing.assert_array_equal(whole[:, i], ref[f"{n}.{v}"][1:], err_msg=f"{n}.{v}")
    finally:
        for s, _, d in comps.values():
            try:
                s.terminate()
                s.freeInstance()
            except Exception:
                pass
            shutil.rmtree(d, ignore_errors=True)
