"""Avoidance where it must act: the exact distance to each surface, the safe-heading search, the
hold, learned features as obstacles; the harbour-patrol leg on its charted buoy, the pool loop
forced into a corner and into a turn along the top wall through the real FMUs (seed 1, equal to
the in-process closed loop bit for bit) and over seeds 1-3 in the in-process loop (slow); the
shipped missions untouched."""

import math

import numpy as np
import pytest

from auvnav.avoidance import SafeHeadingAvoidance
from auvnav.clearance import distance, surfaces
from auvnav.closed_loop import ClosedLoopChain
from auvnav.cosim import ssp
from auvnav.cosim.master import simulate_system
from auvnav.environment import Circle, Environment, Line, Rectangle, Segment
from auvnav.guidance import Guidance

from test_guidance import H, fly

SYSTEMS = __import__("pathlib").Path(__file__).resolve().parents[1] / "systems"
CORNER = {"guidance.path": 0, "guidance.waypoints": 4, "guidance.repeat": True, "guidance.wp[1].x": 3.0,
          "guidance.wp[1].y": 3.0, "guidance.wp[2].x": 1.0, "guidance.wp[2].y": 11.0, "guidance.wp[3].x": 9.0,
          "guidance.wp[3].y": 9.0, "guidance.wp[4].x": 9.0, "guidance.wp[4].y": 3.0, "guidance.safety_distance": 2.0}
CASES = {   # system, overrides, the whole mission [s]
    "buoy": ("harbour-patrol", {"guidance.wp[1].x": 5.0, "guidance.wp[2].x": 5.0}, 1800.0),
    "corner": ("pool-survey", CORNER, 600.0),
    # the loop's corner 0.5 ft from the top wall: its planned turn runs along the wall, inside the
    # safety distance (the avoidance keeps the vehicle off the arc; it may hold there, briefly)
    "top-wall": ("pool-survey", {**CORNER, "guidance.wp[2].x": 3.0, "guidance.wp[2].y": 11.5}, 600.0),
}
MAY_HOLD = ("top-wall",)


def parameters(system, seed, over):
    s = ssp.read_system(SYSTEMS / system)
    p = {c: {k: v for k, (_, v) in q.items()} for c, q in s.parameters.items()}
    for comp in p.values():
        if "seed" in comp:
            comp["seed"] = seed
    for key, value in over.items():
        comp, name = key.split(".", 1)
        p[comp][name] = value
    return p


# ------------------------------------------------------------------ exact distances
def test_distance_to_each_primitive_is_exact_with_the_direction_away_from_it():
    rng = np.random.default_rng(3)
    prims = [Line(1.0, 1.0, -36.0), Segment(20.0, 0.0, 20.0, 16.0), Circle(5.0, 10.0, 0.2), Rectangle(0, 0, 12, 12)]
    for p in prims:
        for x, y in rng.uniform(-2.0, 22.0, (200, 2)):
            d, nx, ny = distance(p, x, y)
            # brute force: the nearest of many points on the surface
            if isinstance(p, Line):
                t = np.linspace(-60, 60, 240001)
                sx, sy = t, 36.0 - t
            elif isinstance(p, Segment):
                sx, sy = np.full(160001, 20.0), np.linspace(0.0, 16.0, 160001)
            elif isinstance(p, Circle):
                a = np.linspace(0.0, 2 * math.pi, 200001)
                sx, sy = 5.0 + 0.2 * np.cos(a), 10.0 + 0.2 * np.sin(a)
            else:
                t = np.linspace(0.0, 12.0, 120001)
                sx = np.concatenate([t, np.full_like(t, 12.0), t, np.zeros_like(t)])
                sy = np.concatenate([np.zeros_like(t), t, np.full_like(t, 12.0), t])
            k = np.argmin(np.hypot(sx - x, sy - y))
            assert d == pytest.approx(np.hypot(sx[k] - x, sy[k] - y), abs=2e-4)
            assert math.hypot(nx, ny) == pytest.approx(1.0)
            assert (x - d * nx, y - d * ny) == pytest.approx((sx[k], sy[k]), abs=2e-3)   # back onto the surface
    # the pool's corner: two walls, each at its own distance (the product's estimate reads 0.71 ft)
    walls = surfaces(Environment([Rectangle(0, 0, 12, 12)]))
    assert [lab for lab, _ in walls] == ["map[1] bottom (y = y1)", "map[1] right (x = x2)", "map[1] top (y = y2)",
                                         "map[1] left (x = x1)"]
    assert sorted(distance(w, 1.0, 1.0)[0] for _, w in walls) == pytest.approx([1.0, 1.0, 11.0, 11.0])


# ------------------------------------------------------------------ the safe heading
def test_a_heading_at_a_wall_is_replaced_by_one_that_keeps_the_safety_distance():
    wall = Environment([Line(1.0, 0.0, -10.0)])
    av = SafeHeadingAvoidance(wall, 2.0, 30.0, radius=0.63, lag=0.33)
    assert av.keep == pytest.approx(2.4)                # the constraints keep 1.2 x the safety distance
    # 2.5 ft from the wall, heading 20 deg off head-on: 0.1 ft outside 2.4 ft, and the left turn
    # out (radius 0.63 ft) carries the vehicle 0.41 ft closer first: judged where that turn ends,
    # it is inside, and the heading must point out at sin(30 deg) x min(1, -2 m / 2.4)
    h = av.adjust(7.5, 0.0, 20.0, 20.0)
    assert av.acting and not av.holding and 90.0 < h < 100.0
    m = 2.5 - 2.4 - 0.63 * (math.sin(math.radians(h)) - math.sin(math.radians(20.0)))
    assert -math.cos(math.radians(h)) == pytest.approx(0.5 * min(1.0, -2.0 * m / 2.4), abs=2e-3)   # on the bound
    # 1.2 ft from the wall, 1.2 ft inside 2.4 ft: it heads out at sin(30 deg)
    h = av.adjust(8.8, 0.0, 90.0, 90.0)
    assert -math.cos(math.radians(h)) == pytest.approx(0.5, abs=1e-3) and 90.0 < h < 180.0
    # far from every surface and no path to check: the desired heading stands
    assert av.adjust(1.0, 0.0, 0.0, 0.0) == 0.0 and not av.acting


def test_a_turn_along_a_wall_is_judged_where_it_ends():
    """The pool's top-wall case: 2.6 ft below a wall (outside the 2.4 ft kept), heading 60 deg up
    at it and turning left; line of sight wants 170 deg, a left turn of 110 deg that passes
    straight at the wall (heading 90) and ends 0.6 ft higher: the avoidance looks ahead by that
    turn, refuses it and turns the vehicle right, away from the wall, to a heading that is safe
    where its own turn ends."""
    av = SafeHeadingAvoidance(Environment([Line(0.0, 1.0, -12.0)]), 2.0, 30.0, radius=0.63, lag=0.33)
    h = av.adjust(5.0, 9.4, 170.0, 60.0)
    assert av.acting and not av.holding
    assert -180.0 < h - 60.0 < -90.0                  # a right turn, past parallel (0 deg) and away
    hv, a = math.radians(60.0), math.radians(h)
    dy = -0.63 * (math.cos(hv) - math.cos(a))          # the right turn's arc: y on from 9.4 ft
    assert 12.0 - (9.4 + dy) > 2.4 and math.sin(a) < 0.0


def test_heading_into_a_corner_inside_the_safety_distance_stops_turns_out_and_resumes():
    """1.5 ft from both walls of the pool's top-left corner (safety distance 2 ft), heading into
    it: every turn out sweeps a heading that closes faster on one wall, so the guidance holds
    (rpm 0) and turns the vehicle out at rest (the rate channel of Eq. 2.3 turns it without way),
    then resumes the survey once it points out of the corner."""
    g = Guidance.from_parameters({"safety_distance": 2.0})
    g.start(1.5, 10.5, 135.0, 0.328)
    assert g.holding == 1.0 and g.rpm_command == 0.0
    u = (math.cos(math.radians(g.heading_command)), math.sin(math.radians(g.heading_command)))
    assert u[0] >= 0.25 - 1e-9 and -u[1] >= 0.25 - 1e-9      # heads out from both walls: sin 30 deg x 0.5 / 1
    rows = fly(Guidance.from_parameters({"safety_distance": 2.0}), 1.5, 10.5, 135.0, 120.0,
               record=("holding", "rpm_command"))
    held = rows[:, 6] > 0.0
    free = int(np.argmin(held))
    assert held[:free].all() and not held[free:].any() and 5.0 < free * H < 12.0    # measured 8.5 s
    walls = np.minimum.reduce([rows[:, 0], 12 - rows[:, 0], rows[:, 1], 12 - rows[:, 1]])
    assert walls.min() > 1.0                   # coasting to a stop from 1.5 ft: measured 1.01 ft
    assert walls[free:].min() >= 1.0 and rows[-1, 7] > 90.0


def test_no_safe_heading_between_a_buoy_and_a_wall_holds_with_rpm_0():
    """0.7 ft from the bottom wall and 0.7 ft from a buoy above: heading out from the one closes
    on the other; the guidance holds (rpm 0, holding 1) and does not fly into either."""
    q = {"map[2].kind": 3, "map[2].a": 3.0, "map[2].b": 1.6, "map[2].c": 0.2}
    g = Guidance.from_parameters(q)
    g.start(3.0, 0.7, 0.0, 0.328)
    assert g.holding == 1.0 and g.rpm_command == 0.0 and g.avoidance.nearest == "map[1] bottom (y = y1)"
    rows = fly(Guidance.from_parameters(q), 3.0, 0.7, 0.0, 30.0, record=("holding", "rpm_command"))
    assert rows[:, 6].min() == 1.0 and rows[:, 7].max() == 0.0
    assert 0.55 < rows[:, 1].min() and rows[:, 1].max() < 0.85 and np.hypot(rows[:, 0] - 3, rows[:, 1] - 1.6).min() > 0.75
    assert rows[-1, 3] < 0.02                                  # stopped
    free = Guidance.from_parameters({})
    free.start(3.0, 0.7, 0.0, 0.328)
    assert free.holding == 0.0 and free.rpm_command > 90.0     # without the buoy there is a way out


def test_learned_features_are_avoided_as_charted_ones():
    """A buoy on the first survey leg that only the navigator has learned (learned[1], kind 3):
    the vehicle keeps 0.8 x the safety distance from it; with learned_count 0 it flies through."""
    q = {"safety_distance": 1.0, "repeat": False}
    buoy = [(3, 6.0, 3.0, 0.25, 0.0)] + [(0, 0.0, 0.0, 0.0, 0.0)] * 7

    def flight(count):
        g = Guidance.from_parameters(q)
        g.set_learned(count, buoy)
        return fly(g, 3.0, 3.0, 0.0, 60.0)

    seen, blind = flight(1), flight(0)

    def rim(r):
        return (np.hypot(r[:, 0] - 6.0, r[:, 1] - 3.0) - 0.25).min()

    assert rim(seen) >= 0.8 and rim(blind) < 0.05
    g = Guidance.from_parameters(q)
    g.set_learned(1, buoy)
    st = g.get_state()
    h = Guidance.from_parameters(q)
    h.set_state(st)
    assert h.avoidance.learned == g.avoidance.learned and len(h.avoidance.learned) == 1


# ------------------------------------------------------------------ closed loop, real FMUs
def test_a_ramped_turn_is_judged_on_its_arc_begun_one_time_constant_on():
    """A turn entered along the rate response (``ramp_turns``) flies its arc L = v / a2 later
    (Eq. 2.3: the heading lags the arc by r / a2): near the pool's top-left corner, heading 117 deg,
    a right turn of 131 deg to -14 deg passes the top wall's normal and ends 0.91 ft higher, inside
    the 2.4 ft kept; judged there it heads out enough (sin 30 deg x 0.33 < sin 14 deg). Begun L on,
    it ends 0.29 ft higher still and must head out more: the avoidance turns further."""
    world = Environment([Line(0.0, 1.0, -12.0), Line(1.0, 0.0, 0.0)])
    hv, y, r, lag = 117.0, 9.08, 0.64, 0.328
    at_once = SafeHeadingAvoidance(world, 2.0, 30.0, radius=r, lag=lag)
    assert at_once.adjust(2.9, y, -14.0, hv) == -14.0 and not at_once.acting
    ramped = SafeHeadingAvoidance(world, 2.0, 30.0, radius=r, lag=lag, entry=lag)
    h = ramped.adjust(2.9, y, -14.0, hv)
    assert ramped.acting and not ramped.holding and h < -14.0

    def shortfall(heading):                       # the top wall where the turn, begun L on, ends
        a, b = math.radians(hv), math.radians(heading)
        m = 12.0 - y - 2.4 - (-r * (math.cos(a) - math.cos(b)) + lag * math.sin(a))
        return 0.5 * min(1.0, -2.0 * m / 2.4) + math.sin(b)
    assert shortfall(-14.0) > 1e-3 and shortfall(h) <= 1e-6


def test_the_top_wall_first_approach_keeps_its_margin_with_ramped_turns():
    """Seed 8 of the top-wall case, ramp_turns as shipped: the first approach to the wall (45 s)
    kept 1.591 ft when the avoidance judged a ramped turn's arc as begun at once; begun one time
    constant on it keeps 0.8 x the 2 ft safety distance (benchmarks/avoidance_seeds.py)."""
    system, over, _ = CASES["top-wall"]
    p = parameters(system, 8, over)
    assert p["guidance"]["ramp_turns"]
    ch = ClosedLoopChain(p)
    r = ch.run(60.0)
    assert ch.collision is None
    assert r["sonar.clearance"].min() >= 0.8 * p["guidance"]["safety_distance"]


@pytest.mark.parametrize("case", ["buoy", "corner", "top-wall"])
def test_avoidance_holds_the_safety_distance_through_the_fmus(fmu_dir, case):
    """Seed 1, 120 s (the buoy passed twice, the corner once) in our master: the clearance to the
    true world never below 0.8 x the safety distance, and the run equal bit for bit to the
    in-process closed loop that the slow test runs over seeds 1-3."""
    system, over, _ = CASES[case]
    r = simulate_system(SYSTEMS / system, build_dir=fmu_dir, stop_time=120.0, seed=1, echo_log=False, parameters=over)
    ds = parameters(system, 1, over)["guidance"]["safety_distance"]
    assert r["sonar.clearance"].min() >= 0.8 * ds
    assert r["guidance.holding"].max() == 0.0 or case in MAY_HOLD
    ref = ClosedLoopChain(parameters(system, 1, over)).run(120.0)
    for c in ("vehicle.x", "vehicle.y", "guidance.rudder_command", "guidance.surface_distance", "guidance.holding"):
        assert np.array_equal(r[c], ref[c]), c


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("case", ["buoy", "corner", "top-wall"])
def test_avoidance_holds_the_safety_distance_over_the_whole_mission(case, seed):
    """The whole mission (harbour-patrol 1800 s, pool-survey 600 s), seeds 1-3: min clearance
    >= 0.8 x the safety distance, no collision, no hold (benchmarks/avoidance_seeds.py: 20 seeds)."""
    system, over, stop = CASES[case]
    p = parameters(system, seed, over)
    ch = ClosedLoopChain(p)
    r = ch.run(stop)
    assert ch.collision is None and r["time"][-1] == pytest.approx(stop, abs=0.01)
    assert r["sonar.clearance"].min() >= 0.8 * p["guidance"]["safety_distance"]
    assert r["guidance.holding"].max() == 0.0 or case in MAY_HOLD
