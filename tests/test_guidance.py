"""The guidance's parts in-process, on the noise-free vehicle model (Eq. 2.1-2.3): path geometry
and turning radius, the sliding-mode heading autopilot's step response, line-of-sight following,
potential-field avoidance, the clearance monitor and the mission figures of merit."""

import math

import numpy as np
import pytest

from auvnav.angles import ssa
from auvnav.autopilot import SlidingModeHeading, SpeedLoop
from auvnav.avoidance import PotentialAvoidance
from auvnav.collision import ClearanceMonitor, distance, surface_name
from auvnav.environment import Environment, Line, Rectangle
from auvnav.guidance import DEFAULTS, Guidance, build_path
from auvnav.metrics import cross_track_error, mission_figures, track_distance
from auvnav.path import Leg, Turn, cruise_speed, lawnmower, polyline, turning_radius
from auvnav.environment import POOL
from auvnav.sonar import surface_casters
from auvnav.vehicle import VehicleModel, VehicleParameters

H = 0.0225


def fly(guidance, x, y, theta, seconds, v=0.328, record=()):
    """The noise-free vehicle flown by ``guidance`` on its true position (the master's order:
    the vehicle flies the step with the command of its start, then the guidance commands)."""
    m = VehicleModel(VehicleParameters(), x, y, v, theta)
    guidance.start(m.x, m.y, m.theta, m.v)
    rows = []
    for k in range(int(round(seconds / H))):
        m.step(H, guidance.rpm_command, guidance.rudder_command)
        guidance.step(H, m.x, m.y, m.theta, m.v)
        rows.append((m.x, m.y, m.theta, m.v, guidance.rudder_command, guidance.cross_track,
                     *(getattr(guidance, r) for r in record)))
    return np.array(rows)


# ------------------------------------------------------------------ path
def test_turning_radius_is_that_of_the_steady_turn_of_the_model():
    v = cruise_speed(100.0, 0.5084, 0.001667)
    assert v == pytest.approx(0.3279, abs=1e-4)
    radius = turning_radius(v, 1.0, 1.0, 20.0)            # r = 20 deg/s = 0.349 rad/s
    assert radius == pytest.approx(v / math.radians(20.0))
    m = VehicleModel(VehicleParameters(), 0.0, 0.0, v, 0.0)
    pts = []
    for k in range(int(60 / H)):
        m.step(H, 100.0, 20.0)
        if k * H > 20:                                      # after the rate and speed transients
            pts.append((m.x, m.y))
    pts = np.array(pts)
    # least-squares circle through the steady part of the track
    A = np.column_stack([2 * pts[:, 0], 2 * pts[:, 1], np.ones(len(pts))])
    cx, cy, c = np.linalg.lstsq(A, (pts ** 2).sum(axis=1), rcond=None)[0]
    assert math.sqrt(c + cx * cx + cy * cy) == pytest.approx(radius, rel=2e-3)


def _check_tangent_chain(path):
    for a, b in zip(path.elements, path.elements[1:] + (path.elements[:1] if path.closed else ())):
        ax, ay = a.end
        bx, by = b.point(0.0)
        assert math.hypot(ax - bx, ay - by) < 1e-9
        ha = a.locate(ax, ay)[2]
        hb = b.locate(bx, by)[2]
        assert abs(ssa(ha - hb)) < 1e-6


def test_lawnmower_is_a_closed_chain_of_tangent_legs_and_turns():
    radius = turning_radius(0.328, 1.0, 1.0, 20.0)
    p = lawnmower(3.0, 3.0, 0.0, 7.0, 2.2, 4, radius, closed=True)
    _check_tangent_chain(p)
    assert isinstance(p.elements[0], Leg) and p.elements[0].heading == 0.0 and p.elements[0].y1 == 3.0
    turns = [e for e in p.elements if isinstance(e, Turn)]
    assert len(turns) == 8 and all(t.radius == radius for t in turns)
    x0, x1, y0, y1 = p.bounds()
    assert (x0, x1) == pytest.approx((3.0 - 1.1, 10.0), abs=1e-3)   # return leg half a spacing behind the start
    assert (y0, y1) == pytest.approx((3.0, 3.0 + 3 * 2.2), abs=1e-3)
    legs = sum(e.length for e in p.elements if isinstance(e, Leg))
    assert p.length == pytest.approx(legs + sum(t.length for t in turns))


def test_waypoint_loop_rounds_every_corner():
    p = polyline([(2.5, 5), (2.5, 15), (8, 15), (8, 5)], 0.94, closed=True)
    _check_tangent_chain(p)
    assert [type(e).__name__ for e in p.elements] == ["Leg", "Turn"] * 4
    assert all(e.sweep == pytest.approx(-90.0) for e in p.elements if isinstance(e, Turn))   # clockwise


@pytest.mark.parametrize("change, message", [
    ({"survey_spacing": 1.5}, "survey spacing 1.5 ft is less than twice the turning radius 0.940 ft"),
    ({"survey_legs": 3}, "a repeating survey needs an even number of legs"),
    ({"turn_rudder": 35.0}, "turn_rudder must be in (0, rudder_limit = 30] deg, got 35.0"),
    ({"path": 0, "waypoints": 9}, "waypoints must be a whole number in 2..8, got 9"),
    ({"path": 0, "wp[2].x": 3.0, "wp[2].y": 3.0}, "path points 1 and 2 coincide at (3.0, 3.0)"),
    ({"path": 0, "wp[2].x": 3.5}, "path leg 1-2 (0.5 ft) is too short for turns of radius 0.94 ft"),
    ({"cruise_speed": 2.0}, "cruise_speed 2 ft/s needs 610 rpm, more than rpm_max 300"),
    ({"sm_phi": 0.0}, "sm_phi must be > 0, got 0.0"),
])
def test_bad_guidance_parameters_are_named(change, message):
    with pytest.raises(ValueError) as e:
        Guidance.from_parameters(change)
    assert message in str(e.value)


# ------------------------------------------------------------------ autopilot
def test_sliding_mode_autopilot_90_deg_heading_step():
    """Noise-free model, autopilot defaults (lambda 1/s, eta 30 deg/s^2, phi 10 deg/s): the rudder
    saturates at 30 deg while the heading error is large, the vehicle reaches the sliding surface
    and the heading settles without overshoot and without chattering."""
    m = VehicleModel(VehicleParameters(), 0.0, 0.0, 0.328, 0.0)
    ap = SlidingModeHeading(1.0, 1.0, DEFAULTS["sm_lambda"], DEFAULTS["sm_eta"], DEFAULTS["sm_phi"], 30.0)
    rudder = ap.command(m.theta, 90.0)
    assert rudder > 29.99                                 # at the limit (tanh(-9) = -0.99999997)
    theta, rud, rates = [], [], []
    for _ in range(int(30 / H)):
        m.step(H, 100.0, rudder)
        ap.propagate(H, rudder)
        rates.append(ap.rate - m.r)
        rudder = ap.command(m.theta, 90.0)
        theta.append(m.theta)
        rud.append(rudder)
    theta, rud, t = np.array(theta), np.array(rud), H * np.arange(1, len(theta) + 1)
    assert np.max(np.abs(rates)) < 1e-9                  # the rate observer is the vehicle's own rate
    assert np.max(np.abs(rud)) <= 30.0 and np.count_nonzero(rud > 29.99) > 40   # at the limit for > 1 s
    overshoot = theta.max() - 90.0
    assert overshoot < 0.05                                  # measured 0 (monotone)
    outside = np.nonzero(np.abs(theta - 90.0) > 1.8)[0]      # 2 % band
    settling = t[outside[-1] + 1]
    assert 4.0 < settling < 7.0                               # measured 5.8 s (30 deg/s at most: >= 3 s)
    late = t > 15.0
    assert np.max(np.abs(theta[late] - 90.0)) < 0.01
    assert np.max(np.abs(np.diff(rud[late]))) < 1e-3         # no chattering once on the surface


def test_speed_loop_holds_the_cruise_speed():
    m = VehicleModel(VehicleParameters(), 0.0, 0.0, 0.1, 0.0)
    loop = SpeedLoop(0.5084, 0.001667, DEFAULTS["speed_kp"], DEFAULTS["speed_ki"], 300.0)
    for _ in range(int(40 / H)):
        rpm = loop.command(0.328, m.v)
        m.step(H, rpm, 0.0)
        loop.integrate(H, 0.328, m.v)
    assert m.v == pytest.approx(0.328, abs=1e-4)
    assert 0.0 <= rpm <= 300.0


# ------------------------------------------------------------------ line of sight
def test_line_of_sight_on_the_true_position_converges_to_a_straight_leg():
    """A 40 ft leg along x; the vehicle starts 2 ft to its left heading 30 deg away from it."""
    g = Guidance.from_parameters({"path": 0, "waypoints": 2, "repeat": False, "wp[1].x": 0.0, "wp[1].y": 0.0,
                                  "wp[2].x": 40.0, "wp[2].y": 0.0, "map[1].kind": 0})
    rows = fly(g, 0.0, 2.0, 30.0, 60.0)
    t = H * np.arange(1, len(rows) + 1)
    e = rows[:, 5]
    assert e[0] > 1.9 and abs(e[-1]) < 1e-3
    assert np.min(e) > -0.05                         # no overshoot to the other side worth the name
    assert np.all(np.abs(e[t > 30]) < 0.01)
    assert np.max(np.abs(ssa(rows[t > 30, 2]))) < 0.5   # heading along the leg
    assert np.max(np.abs(rows[:, 4])) <= 30.0


def test_open_path_completes_and_stops_the_vehicle():
    g = Guidance.from_parameters({"path": 0, "waypoints": 2, "repeat": False, "wp[1].x": 0.0, "wp[1].y": 0.0,
                                  "wp[2].x": 5.0, "wp[2].y": 0.0, "map[1].kind": 0})
    rows = fly(g, 0.0, 0.0, 0.0, 40.0, record=("complete", "rpm_command", "progress"))
    t = H * np.arange(1, len(rows) + 1)
    done = np.nonzero(rows[:, 6] == 1.0)[0]
    assert done.size and 14.0 < t[done[0]] < 17.0            # 5 ft at 0.328 ft/s = 15.2 s
    assert np.all(rows[done[0]:, 7] == 0.0) and np.all(rows[done[0]:, 4] == 0.0)
    assert rows[done[0], 8] == pytest.approx(5.0)


def test_turns_are_flown_with_the_planned_rudder():
    """On the survey's turns the rudder settles near the planned 20 deg (the path is flyable)."""
    g = Guidance.from_parameters({"map[1].kind": 0})
    rows = fly(g, 3.0, 3.0, 0.0, 130.0, record=("on_leg",))
    turning = rows[:, 6] == 0.0
    assert np.median(np.abs(rows[turning, 4])) == pytest.approx(20.0, abs=3.0)
    assert np.max(np.abs(rows[:, 5][int(10 / H):])) < 0.2   # within 0.2 ft of the path after the start


# ------------------------------------------------------------------ avoidance
def test_avoidance_distance_and_direction_from_the_potential():
    wall = PotentialAvoidance(Environment([Line(1.0, 0.0, -10.0)]), 2.0)
    d, nx, ny = wall.surface(8.5, 3.0)
    assert d == pytest.approx(1.5) and (nx, ny) == pytest.approx((-1.0, 0.0))   # exact for a line
    pool = PotentialAvoidance(Environment([Rectangle(0, 0, 12, 12)]), 1.0)
    d, nx, ny = pool.surface(6.0, 0.5)
    assert d == pytest.approx(0.5, rel=0.05) and ny > 0.99                     # the bottom wall, pointing in
    d_corner = pool.surface(1.0, 1.0)[0]
    assert 0.6 < d_corner < 1.0                                                  # conservative in a corner
    # heading straight at the wall inside the safety distance: bent to run along or away from it
    h = wall.adjust(9.0, 0.0, 0.0)
    assert wall.weight == pytest.approx(0.5) and abs(h) > 60.0
    assert wall.adjust(5.0, 0.0, 0.0) == 0.0 and wall.weight == 0.0           # outside: unchanged


def test_avoidance_keeps_the_vehicle_off_a_wall_across_its_path():
    """Waypoints up to 0.5 ft before a wall x = 10 (in the map): with a 2 ft safety distance the
    vehicle keeps at least 0.8 x 2 ft from it, on the exact distance; without avoidance it drives
    through. A leg through the wall is refused (the mission cannot be flown)."""
    base = {"path": 0, "waypoints": 2, "repeat": False, "wp[1].x": 0.0, "wp[1].y": 0.0, "wp[2].x": 9.5,
            "wp[2].y": 0.0, "map[1].kind": 1, "map[1].a": 1.0, "map[1].b": 0.0, "map[1].c": -10.0}
    rows = fly(Guidance.from_parameters({**base, "safety_distance": 2.0}), 0.0, 0.0, 0.0, 300.0,
               record=("surface_distance", "holding"))
    assert 10.0 - rows[:, 0].max() >= 0.8 * 2.0                # measured 1.96 ft from the wall
    assert np.allclose(rows[:, 6], 10.0 - rows[:, 0])          # the exact distance to the line
    assert rows[:, 7].max() == 0.0                             # a safe heading always exists
    # it stays by the end of the path, turning round on the free side
    assert np.max(np.abs(rows[:, 1])) < 6.0
    blind = fly(Guidance.from_parameters({**base, "wp[2].x": 20.0, "safety_distance": 0.0}), 0.0, 0.0, 0.0, 80.0)
    assert blind[:, 0].max() > 15.0
    with pytest.raises(ValueError) as e:
        Guidance.from_parameters({**base, "wp[2].x": 20.0, "safety_distance": 2.0})
    assert str(e.value) == ("the leg wp[1]-wp[2] (0, 0)-(20, 0) ft crosses map[1], the wall x = 10: the path runs "
                            "through a wall")


# ------------------------------------------------------------------ clearance and collisions
def test_clearance_monitor_sees_a_crossing_even_in_one_long_step():
    mon = ClearanceMonitor(surface_casters(POOL))
    mon.start(11.0, 6.0)
    assert mon.clearance == pytest.approx(1.0) and mon.surface == 11 and not mon.hit   # right wall
    mon.update(11.9, 6.0)
    assert mon.clearance == pytest.approx(0.1) and not mon.hit
    mon.update(13.0, 6.0)                          # jumps across the wall x = 12 in one step
    assert mon.hit and mon.surface == 11 and mon.clearance == pytest.approx(-1.0)
    mon.update(11.0, 6.0)                          # stays negative once hit
    assert mon.clearance < 0.0
    still = ClearanceMonitor(surface_casters(POOL))
    still.start(0.0, 0.0)                          # at rest in a corner (an FMU's default inputs)
    still.update(0.0, 0.0)
    assert still.clearance == 0.0 and not still.hit
    touch = ClearanceMonitor(surface_casters(POOL))
    touch.start(6.0, 1.0)
    touch.update(6.0, 0.0)                         # exactly onto the bottom wall: a touch counts
    assert touch.hit and touch.surface == 14 and touch.clearance < 0.0


def test_surfaces_are_named_as_the_world_slots_describe_them():
    slots = [(4, 0, 0, 12, 12), (3, 5, 10, 0.2, 0), (1, 1, 1, -36, 0), (2, 20, 0, 20, 16)]
    assert surface_name(11, slots) == "world[1] rectangle, right wall x = 12"
    assert surface_name(14, slots) == "world[1] rectangle, bottom wall y = 0"
    assert surface_name(20, slots) == "world[2] circle at (5, 10), r = 0.2"
    assert surface_name(30, slots) == "world[3] line x + y = 36"
    assert surface_name(40, slots) == "world[4] segment (20, 0)-(20, 16)"
    assert distance(Rectangle(0, 0, 12, 12), 3.0, 5.0) == pytest.approx(3.0)


# ------------------------------------------------------------------ metrics
def test_track_distance_equals_the_brute_force_minimum():
    rng = np.random.default_rng(4)
    xt, yt = rng.uniform(0, 12, 3000), rng.uniform(0, 12, 3000)
    xe, ye = rng.uniform(0, 12, 500), rng.uniform(0, 12, 500)
    brute = np.sqrt(((xe[:, None] - xt[None, :]) ** 2 + (ye[:, None] - yt[None, :]) ** 2).min(axis=1))
    assert np.array_equal(track_distance(xt, yt, xe, ye), brute)


def test_track_distance_in_a_time_window_is_the_brute_force_minimum_over_the_window():
    """Blocks of the window from the first estimated time, each against the track from one window
    before to one window after it; a run shorter than two windows sees its whole track."""
    rng = np.random.default_rng(5)
    t = np.arange(4000) * 0.1                               # 400 s, windows of 50 s: 8 blocks
    xt, yt = rng.uniform(0, 12, len(t)), rng.uniform(0, 12, len(t))
    xe, ye = rng.uniform(0, 12, len(t)), rng.uniform(0, 12, len(t))
    xe[7] = np.nan
    got = track_distance(xt, yt, xe, ye, t_true=t, t_est=t, window=50.0)
    want = np.full(len(t), np.nan)
    for i in range(len(t)):
        if i == 7:
            continue
        b = np.floor(t[i] / 50.0)
        m = (t >= (b - 1) * 50.0) & (t < (b + 2) * 50.0)
        want[i] = np.sqrt(((xe[i] - xt[m]) ** 2 + (ye[i] - yt[m]) ** 2).min())
    assert np.array_equal(got, want, equal_nan=True)
    short = slice(0, 999)                                   # 99.8 s < 2 windows
    assert np.array_equal(track_distance(xt[short], yt[short], xe[short], ye[short], t_true=t[short],
                                         t_est=t[short], window=50.0),
                          track_distance(xt[short], yt[short], xe[short], ye[short]), equal_nan=True)
    with pytest.raises(ValueError, match="window needs t_true, t_est"):
        track_distance(xt, yt, xe, ye, window=50.0)


def test_cross_track_error_and_mission_figures():
    path = build_path({})
    g = Guidance.from_parameters({"map[1].kind": 0})
    rows = fly(g, 3.0, 3.0, 0.0, 130.0, record=("element", "on_leg", "progress"))
    x, y, el = rows[:, 0], rows[:, 1], rows[:, 6]
    ct = cross_track_error(path, x, y, el)
    one = [path.elements[int(k)].locate(a, b)[1] for a, b, k in zip(x[::97], y[::97], el[::97])]
    assert np.allclose(ct[::97], one, atol=1e-12)
    t = H * np.arange(1, len(rows) + 1)
    f = mission_figures(t, path, x, y, x + 0.1, y, el, rows[:, 7], rows[:, 8], clearance=np.full(len(t), 1.5))
    assert f["navigation_rms"] == pytest.approx(0.1)
    assert f["min_clearance"] == 1.5
    assert 0.0 < f["cross_track_rms"] < 0.05 and f["cross_track_max"] < 0.2
    assert f["mission_time"] == pytest.approx(path.length / 0.328, rel=0.03)   # one lap at cruise speed
    assert f["path_completed"] == pytest.approx(rows[-1, 8] / path.length)
