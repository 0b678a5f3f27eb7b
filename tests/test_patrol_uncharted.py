"""The closed-loop patrol whose path runs through the harbour's uncharted buoy
(systems/harbour-patrol-uncharted; thesis Ch. III.D.1, Ch. VI.C) through the real FMUs in our
master: the navigator learns the buoy (learn_map), the guidance takes the learned features as
inputs and keeps its safety distance from the true buoy; with learning off, on the same path, the
vehicle hits it."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from reliability import check_row, cli

from auvnav.cosim import ssp
from auvnav.cosim.master import CosimError, simulate_system

REPO = Path(__file__).resolve().parents[1]
SYSTEM = REPO / "systems" / "harbour-patrol-uncharted"
BUOY = (5.0, 10.0, 0.2)                     # the true world's world[4] circle
LEARNED_IN = ["learned_count"] + [f"learned[{i}].{f}" for i in range(1, 9) for f in ("kind", "a", "b", "c", "d")]
STOP = 200.0                                # the buoy is passed at about 49-61 s and again at 122-128 s


def buoy_clearance(r):
    return np.hypot(r["vehicle.x"] - BUOY[0], r["vehicle.y"] - BUOY[1]) - BUOY[2]


def test_the_system_charts_no_buoy_learns_and_feeds_the_guidance():
    s = ssp.read_system(SYSTEM)
    world = s.parameters["sonar"]
    assert [world[f"world[4].{f}"][1] for f in ("kind", "a", "b", "c")] == [3, *BUOY]     # in the true world
    for comp in ("navigator", "guidance"):                                            # on neither chart
        p = s.parameters[comp]
        assert [p[f"map[{i}].kind"][1] for i in (1, 2, 3)] == [1, 1, 1] and "map[4].kind" not in p
    nav = s.parameters["navigator"]
    assert nav["learn_map"][1] is True and nav["lambda"][1] == 100.0 and nav["mu"][1] == 10.0
    g = s.parameters["guidance"]
    assert g["wp[3].x"][1] == g["wp[4].x"][1] == BUOY[0] and g["safety_distance"][1] == 1.0   # a leg through it
    feeds = {(c.end_element, c.end_connector): (c.start_element, c.start_connector) for c in s.connections}
    assert all(feeds[("guidance", n)] == ("navigator", n) for n in LEARNED_IN)
    for n in LEARNED_IN:
        assert s.components["guidance"].connectors[n].unit == s.components["navigator"].connectors[n].unit
    assert ssp.topological_order(s) == ["vehicle", "sonar", "navigator", "guidance", "smoother"]
    assert s.default_experiment[1] == 1800.0 and s.parameters["vehicle"]["use_schedule"][1] is False


@pytest.fixture(scope="module")
def learning(fmu_dir):
    return simulate_system(SYSTEM, build_dir=fmu_dir, stop_time=STOP, seed=1, echo_log=False)


@pytest.mark.slow
def test_the_learned_buoy_matches_the_true_one(learning):
    """Seed 1: one circle learned, near the true buoy; its centre error is the estimate's bias
    where the vehicle saw it (systems/harbour-uncharted/README.md), its radius within 0.1 ft (at
    200 s: centre 0.17 ft, radius +0.092 ft off; over seeds 1-6 in-process 0.016-0.17 ft and
    -0.004..+0.092 ft, with the circle a factor of the product map; with the former local
    correction 0.10-0.17 ft and +0.003..+0.042 ft)."""
    r = learning
    assert r.time[-1] == pytest.approx(STOP, abs=0.01)                # no collision stopped it
    assert r["navigator.learned_count"][-1] == 1.0 and r["navigator.learned[1].kind"][-1] == 3.0
    a, b, c, sigma = (r[f"navigator.learned[1].{f}"][-1] for f in ("a", "b", "c", "sigma"))
    assert np.hypot(a - BUOY[0], b - BUOY[1]) <= 0.25
    assert abs(c - BUOY[2]) <= 0.1 and 0.0 < sigma <= 0.1
    first = r.time[np.argmax(r["navigator.learned_count"] > 0)]
    assert first < r.time[np.argmax(buoy_clearance(r) < 1.5)]        # learned before the vehicle comes near it


@pytest.mark.slow
def test_the_guidance_avoids_the_learned_buoy_at_the_safety_distance(learning):
    r = learning
    for n in LEARNED_IN:            # Gauss-Seidel: the guidance sees the navigator's outputs of the same step
        assert np.array_equal(r[f"guidance.{n}"][1:], r[f"navigator.{n}"][1:]), n
    assert r["guidance.learned_count"].max() == 1.0
    d = buoy_clearance(r)
    assert d.min() >= 0.8 * 1.0                                         # 0.8 x the safety distance
    assert r["sonar.clearance"].min() >= 0.8 * 1.0
    # it acted: the leg x = 5 ft runs through the buoy's centre, and the vehicle, closest to the buoy,
    # is off it to the side (the avoidance keeps it outside the safety distance: weight 0); never held
    k = int(np.argmin(d))
    assert abs(r["vehicle.x"][k] - BUOY[0]) > 0.6 and r["guidance.holding"].max() == 0.0
    near = (d < 1.5).astype(int)
    # and the vehicle did pass the buoy, twice (in and out again; a third approach begins at 194 s)
    assert np.count_nonzero(np.diff(near) == -1) == 2


@pytest.mark.slow
def test_without_learning_the_same_path_hits_the_buoy(fmu_dir, learning):
    """The capability acts: blind to the buoy (learn_map false), the vehicle flies its third leg
    into it and the run stops at the hit."""
    with pytest.raises(CosimError) as e:
        simulate_system(SYSTEM, build_dir=fmu_dir, stop_time=STOP, seed=1, echo_log=False,
                        parameters={"navigator.learn_map": False})
    assert re.match(r"vehicle hit world\[4\] circle at \(5, 10\), r = 0\.2 at t = 5\d\.\d{4} s; ", str(e.value))
    blind = e.value.result
    assert blind["navigator.learned_count"].max() == 0.0 and blind["guidance.avoidance"].max() == 0.0
    assert buoy_clearance(blind).min() < 0.0 < 0.8 <= buoy_clearance(learning).min()


def test_a_learned_buoy_missed_by_one_sweep_is_not_retired(fmu_dir, tmp_path, capsys):
    """Seed 4: the buoy is first learned a little off its place and too large (centre 0.77 ft
    off, r 0.79 ft, at 23.9 s), so one sweep of the beam at 33 s passes beside the true buoy on
    20 pings in a row while the learned circle predicts a return: that retired it (learn_retire
    20), the guidance lost it and the vehicle hit the buoy at 55.0 s. Misses now retire a
    feature only when they span two sightings without support in between: the buoy is kept,
    refitted toward the true one (at 60 s its centre 0.13 ft off, r +0.03 ft; at 200 s
    0.04 ft, +0.01 ft), and avoided."""
    out = tmp_path / "run"
    code, stdout, err = cli(capsys, "run", SYSTEM, "--build-dir", fmu_dir, "--out", out, "--no-plots",
                            "--seed", 4, "--stop-time", 60)
    check_row("23.1", code, err, stdout)
    r = pd.read_csv(out / "results.csv")
    count = r["navigator.learned_count"].to_numpy()
    first = int(np.argmax(count > 0))
    assert 0 < first and r["time"][first] < 25.0 and np.all(count[first:] == 1.0)    # learned, never retired
    a, b, c = (r[f"navigator.learned[1].{f}"].to_numpy()[-1] for f in "abc")
    assert np.hypot(a - BUOY[0], b - BUOY[1]) <= 0.3 and abs(c - BUOY[2]) <= 0.15    # at 60 s: 0.13 ft, +0.03 ft
    assert buoy_clearance(r).min() >= 0.8
