"""The closed loop (vehicle -> sonar -> navigator -> guidance -> vehicle) in libcosim, the second
engine, against our master's Jacobi run: every output equal to 1e-9 at every communication
point and every input from step 1 on (row 0 of the inputs differs by design, see
tests/test_libcosim.py).

libcosim reads the outputs in Initialization Mode and passes them on before exitInitializationMode
(the Guidance's outputs are computed there from its parameters and inputs). Outputs that are
declared initial="exact" are read at their start value there, not at the value their parameters
give; the Vehicle's measured heading and speed at t = 0 carry the first noise sample, and its
pose and the navigator's initial estimate come from parameters. Until those outputs are
initial="calculated" and computed in Initialization Mode, libcosim's guidance computes its first
command from the start values, and the runs part by about 1e-3. So:

* pool-survey with the vehicle's instruments noise-free (its pose and the navigator's initial
  estimate are the FMUs' start values): equal to 1e-9 now, over 60 s;
* the six closed-loop systems as they are, over 30 s: expected to fail (strict) while the
  Vehicle's speed_measured is declared initial="exact"; the marker goes when that changes.

Why not longer: libcosim keeps time in integer nanoseconds and hands doStep the difference of
two of them converted to seconds, t_(k+1) - t_k, which differs from 0.0225 s in the last bit at
most steps (from the third on: 0.0675 - 0.045 = 0.022500000000000006), so the vehicle's exact
discretization differs in the last bit from there, and a closed loop amplifies it. Measured with
outputs computed in Initialization Mode: pool-survey and harbour-patrol stay within 1e-10 over
60 s (6e-9 over pool-survey's 600 s, 1.4e-9 over harbour-patrol's 1800 s); open-transit, where
the estimate jumps at each buoy return, reaches 1e-9 at about 41 s and 7e-8 at 59 s, and its
track parts from ours later on (a beam that grazes a buoy returns in one run and not the other).
"""

import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from auvnav.cosim import ssp
from auvnav.cosim.engines import run_libcosim_isolated
from auvnav.cosim.master import simulate_system

REPO = Path(__file__).resolve().parents[1]
CLOSED = ("pool-survey", "harbour-patrol", "open-transit",
          "pool-survey-truth", "harbour-patrol-truth", "open-transit-truth")
STOP = 2666 * 0.0225          # 59.985 s: a whole number of steps for both (libcosim floors)
TOL = 1e-9
ANGLES = ("head", "bearing")


def _quiet_vehicle(folder: Path) -> None:
    """The vehicle's compass and velocimeter without noise (parameters added to vehicle.ssv)."""
    ssv = folder / "vehicle.ssv"
    text = ssv.read_text()
    extra = ('    <ssv:Parameter name="speed_noise"><ssv:Real value="0"/></ssv:Parameter>\n'
             '    <ssv:Parameter name="heading_noise"><ssv:Real value="0"/></ssv:Parameter>\n')
    ssv.write_text(text.replace("  </ssv:Parameters>", extra + "  </ssv:Parameters>"))


@pytest.fixture(scope="module")
def packed(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("closed-ssp")
    quiet = out / "pool-survey-quiet"
    shutil.copytree(REPO / "systems" / "pool-survey", quiet)
    _quiet_vehicle(quiet)
    systems = {name: REPO / "systems" / name for name in CLOSED}
    systems["pool-survey-quiet"] = quiet
    return {name: ssp.pack_system(folder, [fmu_dir], out / f"{name}.ssp") for name, folder in systems.items()}


SHORT = 1333 * 0.0225         # 29.9925 s


@pytest.fixture(scope="module")
def libcosim_runs(packed):
    return run_libcosim_isolated({name: (path, {"stop_time": STOP if name == "pool-survey-quiet" else SHORT})
                                  for name, path in packed.items()})


def _compare(lc, ours, stop=STOP):
    """(worst difference, column, row) over every output (all rows) and input (from row 1)."""
    assert len(lc) == len(ours) == round(stop / 0.0225) + 1
    assert np.max(np.abs(lc.time - ours.time)) < 1e-9
    worst = (0.0, "", 0)
    for c in ours.columns:
        assert c in lc.columns, c
        d = np.abs(lc[c] - ours[c])
        if c.split(".", 1)[1] in ANGLES:
            d = np.minimum(d, np.abs(d - 360.0))
        first = 0 if c in ours.meta.get("_outputs", ()) else 1
        k = int(np.argmax(d[first:])) + first
        if d[k] > worst[0]:
            worst = (float(d[k]), c, k)
    return worst


def _outputs(system_path):
    s = ssp.read_system(system_path)
    return {f"{c}.{n}" for c, comp in s.components.items() for n, conn in comp.connectors.items()
            if conn.kind == "output"}


def test_closed_loop_in_libcosim_equals_our_jacobi_run(packed, libcosim_runs, fmu_dir):
    lc = libcosim_runs["pool-survey-quiet"]
    assert not isinstance(lc, str), lc
    ours = simulate_system(packed["pool-survey-quiet"], build_dir=None, algorithm="jacobi", stop_time=STOP,
                           echo_log=False)
    ours.meta["_outputs"] = _outputs(packed["pool-survey-quiet"])
    worst, column, row = _compare(lc, ours)
    assert worst <= TOL, f"{column}: max |libcosim - ours| = {worst:.3g} at row {row}"
    # the loop is closed in libcosim: the vehicle flies the guidance's commands, which steer
    assert np.array_equal(lc["vehicle.rudder_command"][2:], lc["guidance.rudder_command"][1:-1])
    assert np.ptp(lc["guidance.rudder_command"]) > 20.0 and np.ptp(lc["vehicle.y"]) > 2.0
    assert lc["guidance.cross_track"][0] == pytest.approx(ours["guidance.cross_track"][0], abs=TOL)


@pytest.mark.parametrize("name", CLOSED)
def test_closed_loop_systems_in_libcosim_equal_our_jacobi_run(packed, libcosim_runs, fmu_dir, name, request):
    md = read_model_description(str(fmu_dir / "Vehicle.fmu"))
    initial = {v.name: v.initial for v in md.modelVariables}
    if initial.get("speed_measured") != "calculated":
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            "libcosim reads the Vehicle's measured heading and speed (and its pose, the navigator's estimate) "
            "at their start values in Initialization Mode until they are initial='calculated'")))
    lc = libcosim_runs[name]
    assert not isinstance(lc, str), lc
    ours = simulate_system(packed[name], build_dir=None, algorithm="jacobi", stop_time=SHORT, echo_log=False)
    ours.meta["_outputs"] = _outputs(packed[name])
    worst, column, row = _compare(lc, ours, SHORT)
    assert worst <= TOL, f"{column}: max |libcosim - ours| = {worst:.3g} at row {row}"


@pytest.mark.slow
def test_closed_loop_systems_run_to_their_end_in_libcosim(packed):
    jobs = {name: (packed[name], {"record": False}) for name in CLOSED}
    runs = run_libcosim_isolated(jobs, timeout=3600)
    for name in CLOSED:
        r = runs[name]
        assert not isinstance(r, str), f"{name}: {r}"
        stop = ssp.read_system(packed[name]).default_experiment[1]
        steps = round(stop * 1e9) // 22_500_000          # libcosim floors: 600 s is 26 666 steps
        assert r.meta["end_time"] == pytest.approx(steps * 0.0225)
