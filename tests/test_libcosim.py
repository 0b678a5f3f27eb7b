"""Our .ssp files in a second, independent engine: libcosim (libcosimpy, the OSP C++ master).

* The pool .ssp in libcosim and in our master in Jacobi mode: every navigator and vehicle output
  equal to 1e-9 at every one of the 3201 communication points, and every input from step 1 on
  (angles compared modulo 360 deg). Row 0 of the inputs differs by design, see docs/engines.md:
  libcosim's observer shows the inputs as set during initialization mode (the upstream start
  values), our master the inputs set from the upstream outputs after their exitInitializationMode.
  The stepping itself is the same: the first doStep sees the initialized outputs in both.
* Every system of systems/ runs to its end in libcosim without error.

libcosim runs in one child process for all systems (auvnav.cosim.engines.run_libcosim_isolated):
it unloads the FMUs' pythonfmu libraries and calls in from its own threads, which the test
session's own pythonfmu FMUs should not share.
"""

from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim import ssp
from auvnav.cosim.engines import run_libcosim_isolated
from auvnav.cosim.master import simulate_system

pytestmark = pytest.mark.slow             # an engine in a child process: every system of systems/

REPO = Path(__file__).resolve().parents[1]
SYSTEMS = sorted(d.name for d in (REPO / "systems").iterdir() if (d / "SystemStructure.ssd").is_file())
TOL = 1e-9



@pytest.fixture(scope="module")
def packed(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp")
    return {name: ssp.pack_system(REPO / "systems" / name, [fmu_dir], out / f"{name}.ssp") for name in SYSTEMS}


@pytest.fixture(scope="module")
def libcosim_runs(packed):
    """Every system in libcosim, in one child process (see run_libcosim_isolated); the pool
    with every Real connector recorded at every step, the others recording nothing."""
    return run_libcosim_isolated({name: (path, {"record": name == "pool"}) for name, path in packed.items()})


@pytest.fixture(scope="module")
def pool_runs(packed, fmu_dir, libcosim_runs):
    lc = libcosim_runs["pool"]
    assert not isinstance(lc, str), lc
    ours = simulate_system(packed["pool"], build_dir=fmu_dir, algorithm="jacobi", echo_log=False)
    return lc, ours


def _angle_aware(d):
    return np.minimum(d, np.abs(d - 360.0))


def _outputs(system_path, components):
    system = ssp.read_system(system_path)
    return [f"{c}.{n}" for c in components for n, conn in system.components[c].connectors.items()
            if conn.kind == "output" and conn.type == "Real"]


def test_pool_navigator_and_vehicle_outputs_equal_libcosim(pool_runs, packed):
    lc, ours = pool_runs
    assert len(lc) == len(ours) == 3201
    assert np.max(np.abs(lc.time - ours.time)) < 1e-9          # same communication points
    outputs = _outputs(packed["pool"], ("navigator", "vehicle"))
    assert all(c in lc.columns and c in ours.columns for c in outputs)
    names = {c.split(".", 1)[1] for c in outputs}
    assert {"navigator.x", "navigator.y", "vehicle.x", "vehicle.y", "vehicle.theta"} <= set(outputs), outputs
    assert {"border_x", "border_y", "correction"} <= names
    for c in outputs:
        d = np.abs(lc[c] - ours[c])
        assert d.max() <= TOL, f"{c}: max |libcosim - ours| = {d.max():.3g} at step {int(d.argmax())}"
    # the runs are not trivially equal: the estimate moves and converges
    assert np.ptp(ours["navigator.x"]) > 0.5 and np.ptp(ours["vehicle.x"]) > 1.0


def test_pool_every_connector_equals_libcosim_from_step_one(pool_runs):
    lc, ours = pool_runs
    common = [c for c in ours.columns if c in lc.columns]
    assert len(common) == len(ours.columns)       # libcosim recorded every connector we record
    for c in common:
        d = _angle_aware(np.abs(lc[c][1:] - ours[c][1:]))  # sonar bearings wrap at +-180 deg
        assert d.max() <= TOL, f"{c}: max difference {d.max():.3g} at step {int(d.argmax()) + 1}"


def test_pool_row_zero_inputs_are_the_initialization_values(pool_runs):
    """libcosim shows the inputs it set in initialization mode (upstream start values, 0.328 ft/s
    nominal speed and 0 deg heading); we show the initialized outputs the first step uses."""
    lc, ours = pool_runs
    assert ours["navigator.speed"][0] == ours["vehicle.speed_measured"][0]
    assert lc["navigator.speed"][1] == pytest.approx(ours["vehicle.speed_measured"][0], abs=TOL)
    # same first step: the estimate after step 1 is equal, so both stepped with the same input
    assert lc["navigator.x"][1] == pytest.approx(ours["navigator.x"][1], abs=TOL)


@pytest.mark.parametrize("system", [s for s in SYSTEMS if s != "pool"])
def test_system_runs_to_its_end_in_libcosim(packed, libcosim_runs, system):
    stop = ssp.read_system(packed[system]).default_experiment[1]
    r = libcosim_runs[system]
    assert not isinstance(r, str), f"{system}: {r}"
    assert r.meta["end_time"] == pytest.approx(stop if stop is not None else 72.0)
