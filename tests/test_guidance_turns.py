"""Turns entered along the rate channel's response (``ramp_turns``, Eq. 2.3) and the rudder budget:
on the noise-free vehicle model a planned turn needs its turn_rudder only, the budget is refused
at initialization when it does not fit, and the avoidance judges its turns on the rudder the law
actually holds."""

import math

import numpy as np
import pytest

from auvnav.autopilot import TurnEntry
from auvnav.guidance import Guidance, build_path
from auvnav.path import Turn, lawnmower, turning_radius

from test_guidance import H, fly

#: pool-survey's parameter set: the 2.2 ft spacing needs turn_rudder >= 17.1 deg at 0.328 ft/s
POOL = {"turn_rudder": 17.2, "sm_eta": 12.0, "sm_phi": 4.0, "map[1].kind": 0}


def test_path_ahead_sums_the_sweep_within_the_distance_round_a_closed_path():
    p = lawnmower(3.0, 3.0, 0.0, 7.0, 2.2, 4, 1.0, closed=True)
    leg, turn = p.elements[0], p.elements[1]
    assert isinstance(turn, Turn)
    # 0.5 ft before the first turn, 1 ft ahead: 0.5 ft of the turn (1 ft radius), ending on it
    turned, k = p.ahead(0, leg.length - 0.5, 1.0)
    assert k == 1 and turned == pytest.approx(math.degrees(0.5) * turn.direction, rel=1e-12)
    # from the last element round to the first: the closed path goes on
    last = len(p) - 1
    turned, k = p.ahead(last, p.elements[last].length, 0.5)
    assert k == 0 and turned == 0.0
    open_path = lawnmower(3.0, 3.0, 0.0, 7.0, 2.2, 2, 1.0)
    assert open_path.ahead(len(open_path) - 1, open_path.elements[-1].length - 0.1, 1.0)[1] == -1


def test_turn_entry_leads_by_nothing_on_a_leg_and_on_the_arc():
    """lead = psi_path(s + L) - psi_path(s) - r_d / a2: 0 on a leg far from a turn (r_d 0) and on
    the arc once r_d is the path's rate (the response has caught up); feedforward a2 r_ahead / b2
    = turn_rudder on the arc."""
    p = build_path(POOL)
    e = TurnEntry(p, 1.0, 0.328, 17.2)
    lead, rate, rate_dot = e.update(0, 1.0)
    assert (lead, rate, rate_dot) == (0.0, 0.0, 0.0)
    k = next(i for i, el in enumerate(p.elements) if isinstance(el, Turn))
    r_p = p.elements[k].direction * math.degrees(0.328 / p.elements[k].radius)
    e.rate = r_p
    lead, rate, rate_dot = e.update(k, 0.1)
    assert abs(lead) < 1e-12 and abs(rate_dot) < 1e-12
    assert abs(1.0 * e.ahead / 1.0) == pytest.approx(17.2, rel=1e-12)


def test_a_planned_turn_needs_only_its_turn_rudder():
    """The survey flown on the true position: entered along the rate response the turns take at
    most turn_rudder + 1.3 deg (measured 18.3 deg) and the track keeps within 0.045 ft of the path
    (measured 0.039 ft, the entry's second-order offset; RMS 0.017 ft); the same gains with the
    path's rate stepped in at the turn (ramp_turns false) put the rudder at turn_rudder + sm_eta
    (29.2 deg) in every turn, the vehicle 0.070 ft off the path (RMS 0.031 ft)."""
    ramped = fly(Guidance.from_parameters({**POOL, "ramp_turns": True}), 3.0, 3.0, 0.0, 130.0, record=("on_leg",))
    stepped = fly(Guidance.from_parameters(POOL), 3.0, 3.0, 0.0, 130.0, record=("on_leg",))
    settled = slice(int(10 / H), None)
    assert np.max(np.abs(ramped[:, 4])) < 17.2 + 1.3
    assert np.max(np.abs(stepped[:, 4])) > 29.0
    assert np.max(np.abs(ramped[settled, 5])) < 0.045 < 0.06 < np.max(np.abs(stepped[settled, 5]))
    turning = ramped[:, 6] == 0.0
    assert np.median(np.abs(ramped[turning, 4])) == pytest.approx(17.2, abs=1.0)


def test_turns_back_to_the_path_stay_inside_the_budget():
    """Off the path (2 ft left of a leg, heading 90 deg away from it) the turn back is entered the
    same way: turn_rudder + the reaching term at most, never the 30 deg limit."""
    g = Guidance.from_parameters({"path": 0, "waypoints": 2, "repeat": False, "wp[1].x": 0.0, "wp[1].y": 0.0,
                                  "wp[2].x": 40.0, "wp[2].y": 0.0, **POOL, "ramp_turns": True})
    rows = fly(g, 0.0, 2.0, 90.0, 60.0)
    assert 25.0 < np.max(np.abs(rows[:, 4])) <= 17.2 + 12.0
    assert abs(rows[-1, 5]) < 1e-3


@pytest.mark.parametrize("change, message", [
    ({"ramp_turns": True}, "ramp_turns: turn_rudder 20 deg + the reaching term's 30 deg (a2 sm_eta / (sm_lambda |b2|)) "
                           "= 50 deg exceed rudder_limit 30 deg: the turns would reach the rudder limit"),
    ({"ramp_turns": True, "turn_rudder": 15.0, "sm_eta": 12.0},
     "survey spacing 2.2 ft is less than twice the turning radius 1.253 ft"),
    ({"ramp_turns": "yes"}, "ramp_turns must be true or false, got 'yes'"),
])
def test_turns_outside_the_budget_are_refused_with_the_reason(change, message):
    with pytest.raises(ValueError) as e:
        Guidance.from_parameters(change)
    assert message in str(e.value)


def test_the_avoidance_turns_on_the_rudder_the_law_holds():
    """Off a planned turn the law holds a2 sm_eta / (sm_lambda |b2|) of rudder: the avoidance's
    radius is the steady turn's at min(rudder_limit, that), with ramp_turns turn_rudder more."""
    assert Guidance.from_parameters({}).avoidance.radius == turning_radius(0.328, 1.0, 1.0, 30.0)
    assert Guidance.from_parameters(POOL).avoidance.radius == turning_radius(0.328, 1.0, 1.0, 12.0)
    g = Guidance.from_parameters({**POOL, "ramp_turns": True})
    assert g.avoidance.radius == turning_radius(0.328, 1.0, 1.0, 12.0 + 17.2)
    g = Guidance.from_parameters({**POOL, "sm_lambda": 2.0, "a2": 1.0})
    assert g.avoidance.radius == turning_radius(0.328, 1.0, 1.0, 6.0)


def test_the_turn_entry_is_part_of_the_state():
    """get_state / set_state carry r_d and its target: a restored guidance commands as the original."""
    from auvnav.vehicle import VehicleModel, VehicleParameters
    g = Guidance.from_parameters({**POOL, "ramp_turns": True})
    m = VehicleModel(VehicleParameters(), 3.0, 3.0, 0.328, 0.0)
    g.start(m.x, m.y, m.theta, m.v)
    for _ in range(int(24.0 / H)):                  # into the first turn
        m.step(H, g.rpm_command, g.rudder_command)
        g.step(H, m.x, m.y, m.theta, m.v)
    assert g.entry.rate != 0.0
    saved, x = g.get_state(), (m.x, m.y, m.theta, m.v)
    runs = []
    for _ in range(2):
        g.set_state(saved)
        m = VehicleModel(VehicleParameters(), x[0], x[1], x[3], x[2])
        out = []
        for _ in range(200):
            m.step(H, g.rpm_command, g.rudder_command)
            g.step(H, m.x, m.y, m.theta, m.v)
            out.append(g.rudder_command)
        runs.append(out)
    assert runs[0] == runs[1]
