"""The plain-C floor of the native pool chain (benchmarks/c_chain, docs/benchmarks.md section 20):
the twins' own component code called directly, no FMI between the blocks, in every variant the
benchmark times, equal bit for bit to our master's run of the native FMUs at every step."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim import ssp
from auvnav.cosim.master import Simulation

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def floor_run():
    spec = importlib.util.spec_from_file_location("c_chain_run", REPO / "benchmarks" / "c_chain" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def pool(floor_run, fmu_dir, native_fmu_dir):
    """(system, parameters, (t0, stop, h), n, the master's six columns at every step)."""
    system = ssp.read_system(floor_run.POOL)
    sim = Simulation(system, build_dir=fmu_dir, echo_log=False, fmu_dirs=[native_fmu_dir], step_loop="auto")
    try:
        sim.load()
        result = sim.run()
    finally:
        sim.close()
    assert result.meta["step_loop"] == "c"
    t0, stop, h = system.default_experiment
    n = int(round((stop - t0) / h))
    expected = np.column_stack([np.asarray(result[c])[1:] for c in floor_run.COLUMNS])
    assert expected.shape == (n, 6) == (3200, 6)
    return floor_run.system_parameters(system), (t0, stop, h), n, expected


@pytest.fixture(scope="module")
def floor_dll(floor_run, native_fmu_dir, tmp_path_factory):
    return floor_run.build_floor(native_fmu_dir, tmp_path_factory.mktemp("c-chain"))


def _run(floor_run, dll, params, experiment, n, variant):
    t0, stop, h = experiment
    chain = floor_run.FloorChain(dll, params, t0, stop)
    try:
        return chain.run(variant, t0, h, n, 400)
    finally:
        chain.close()


@pytest.mark.parametrize("variant", ["direct", "indirect", "scanned", "instance", "wide"])
def test_floor_is_the_master_bit_for_bit(floor_run, floor_dll, pool, variant):
    params, experiment, n, expected = pool
    rows, walls = _run(floor_run, floor_dll, params, experiment, n, variant)
    assert len(walls) == 8                                  # 3200 steps in C calls of 400
    assert np.array_equal(rows.view(np.uint64), expected.view(np.uint64))
    floor_run.equal(rows, expected, variant)                # the benchmark's own check passes


def test_the_check_names_the_first_step_that_differs(floor_run, floor_dll, pool):
    """Where the check must act: another sonar seed gives another chain from step 2 on."""
    params, experiment, n, expected = pool
    other = {c: dict(p) for c, p in params.items()}
    other["sonar"]["seed"] = other["sonar"]["seed"] + 1
    rows, _ = _run(floor_run, floor_dll, other, experiment, n, "direct")
    with pytest.raises(SystemExit, match=r"^reseeded: step 2, navigator\.x = 3\.41761\d+, the master's native run "
                                         r"3\.42077\d+: not bit for bit$"):
        floor_run.equal(rows, expected, "reseeded")
