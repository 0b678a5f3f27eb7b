"""The master's one abort path: whatever ends a run early (Ctrl-C in the step loop, a component
refusing its parameters), the instances are freed, the reason is in the partial Result's metadata,
and the CosimError carries every communication point recorded before it."""

from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim import master, ssp
from auvnav.cosim.master import CosimError, Simulation, simulate_system
from auvnav.cosim.results import ResultRows

POOL = Path(__file__).resolve().parents[1] / "systems" / "pool"


class InterruptingRows(ResultRows):
    """Ctrl-C arriving while the 41st communication point is recorded."""

    def __init__(self, names):
        super().__init__(names)
        keep = self.append

        def append(record):
            if len(self.records) == 40:
                raise KeyboardInterrupt
            keep(record)

        self.append = append


def test_interrupt_in_the_step_loop_frees_and_keeps_the_rows(fmu_dir, monkeypatch):
    good = simulate_system(POOL, build_dir=fmu_dir, stop_time=2.0, echo_log=False)
    monkeypatch.setattr(master, "ResultRows", InterruptingRows)
    sim = Simulation(ssp.read_system(POOL), build_dir=fmu_dir, echo_log=False)
    try:
        sim.load()
        with pytest.raises(CosimError) as info:
            sim.run(stop_time=2.0)
        assert all(c.slave is None for c in sim.components)
    finally:
        sim.close()
    msg = "interrupted at t = 0.8775 s; results keep the 40 communication points before it"
    assert str(info.value) == msg
    r = info.value.result
    assert r.meta["error"] == msg and r.meta["system"] == "pool" and len(r) == 40
    assert np.array_equal(r.time, good.time[:40]) and list(r.columns) == list(good.columns)
    assert all(np.array_equal(r[n], good[n][:40]) for n in good.columns)


def test_initialization_failure_goes_the_same_way(fmu_dir):
    with pytest.raises(CosimError) as info:
        simulate_system(POOL, build_dir=fmu_dir, echo_log=False, parameters={"navigator.lambda": 0})
    msg = str(info.value)
    assert msg.startswith("navigator: initialization failed: ") and "lambda must be > 0" in msg
    assert info.value.result.meta["error"] == msg and len(info.value.result) == 0
    with pytest.raises(CosimError, match=r"^smoother\.window: expected an Integer value, got 'wide'") as info:
        simulate_system(POOL, build_dir=fmu_dir, echo_log=False, parameters={"smoother.window": "wide"})
    assert info.value.result.meta["error"] == str(info.value)
