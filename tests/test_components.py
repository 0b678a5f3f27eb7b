"""Each FMU alone, driven through fmpy with its recorded inputs (fmus/<Model>/<Model>_in.csv),
against the core classes in-process and against the stored reference (<Model>_ref.csv)."""

import numpy as np
import pytest

from auvnav.cosim import references
from auvnav.cosim.drive import drive_fmu
from auvnav.cosim.paths import FMUS_DIR

MODELS = list(references.INPUTS)


@pytest.mark.parametrize("model", MODELS)
def test_fmu_matches_in_process_class_and_reference(model, fmu_dir):
    inputs = references.read_csv(FMUS_DIR / model / f"{model}_in.csv")
    inputs.pop("time")
    got = drive_fmu(fmu_dir / f"{model}.fmu", inputs, step=references.STEP,
                    outputs=list(references.OUTPUTS[model]))
    live = references.reference_outputs(model, inputs)
    stored = references.read_csv(FMUS_DIR / model / f"{model}_ref.csv")
    for name in references.OUTPUTS[model]:
        assert np.max(np.abs(got[name] - live[name])) <= 1e-12, f"{model}.{name}: FMU vs in-process"
        assert np.max(np.abs(got[name] - stored[name])) <= 1e-12, (
            f"{model}.{name}: FMU vs {model}_ref.csv (regenerate with python -m auvnav.cosim.references "
            "only after an intended change)")


def test_recorded_inputs_are_the_pool_scenario():
    """The stored inputs are what the in-process chain feeds each block (guards stale recordings)."""
    for model in MODELS:
        stored = references.read_csv(FMUS_DIR / model / f"{model}_in.csv")
        fresh = references.recorded_inputs(model)
        for name, values in fresh.items():
            assert np.array_equal(stored[name], values), f"{model}_in.csv column {name} is stale"


def test_reference_outputs_are_not_trivial():
    nav = references.read_csv(FMUS_DIR / "Navigator" / "Navigator_ref.csv")
    veh = references.read_csv(FMUS_DIR / "Vehicle" / "Vehicle_ref.csv")
    err = np.hypot(nav["x"] - veh["x"], nav["y"] - veh["y"])
    assert err[0] > 0.7 and np.sqrt(np.mean(err[nav["time"] >= 9.0] ** 2)) < 0.2
    assert np.ptp(veh["theta"]) > 30.0          # the first turn (from 12 s, 7.5 deg/s) is in the recording
