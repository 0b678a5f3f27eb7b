"""Guidance: fly a mission on the navigator's estimate (the closed loop the thesis recommends,
Ch. VI.C: a sliding-mode controller combined with the environment potential function).

Per step, from the guided position (the estimate, or the true position for comparison), the
compass heading and the measured speed:

1. the path (:mod:`auvnav.path`: waypoints or a lawnmower survey, turns of the vehicle's turning
   radius) and line-of-sight following (:mod:`auvnav.los`) give a desired heading and the
   path's turn rate;
2. obstacle avoidance (:class:`auvnav.avoidance.SafeHeadingAvoidance`) replaces that heading by
   the nearest safe one where the path ahead or the vehicle comes within the safety distance of a
   charted surface (the map) or a learned one (the navigator's, inputs ``learned[i]``), on the
   exact distance to each surface; where no heading is safe the guidance holds (rpm 0,
   ``holding``);
3. the sliding-mode heading autopilot (:mod:`auvnav.autopilot`, Healey and Lienard 1993) gives the
   rudder, limited to +-rudder_limit; the speed loop gives the rpm. With ``ramp_turns`` the path's
   turns are entered along the rate channel's response (:class:`auvnav.autopilot.TurnEntry`, Eq.
   2.3): a planned turn needs only its ``turn_rudder``, and turn_rudder plus the reaching term's
   most, a2 sm_eta / (sm_lambda |b2|), must stay within rudder_limit (refused otherwise). The
   avoidance judges its turns on the radius at min(rudder_limit, a2 sm_eta / (sm_lambda |b2|)),
   the most rudder the law holds off a planned turn, turn_rudder more with ``ramp_turns``, whose
   turns it begins one time constant's way, v / a2, on along the vehicle's heading (they are
   entered along the rate response, Eq. 2.3).

``start`` computes the command for the initial inputs; ``step`` first advances the autopilot's
rate observer and the speed integral over the step just flown with the command held (what the
vehicle applied), then computes the command for the new inputs. After an open path's last
element the mission is complete: rudder and rpm 0.
"""

from __future__ import annotations

import math

from .angles import ssa
from .autopilot import SlidingModeHeading, SpeedLoop, TurnEntry
from .avoidance import SafeHeadingAvoidance
from .environment import POOL, Environment, slot_defaults
from .mission import check_mission
from .los import LineOfSight
from .path import Path, cruise_rpm, lawnmower, polyline, turning_radius

PATH_WAYPOINTS = 0
PATH_SURVEY = 1
#: waypoint slots wp[i].x, wp[i].y, i = 1..WAYPOINTS
WAYPOINTS = 8
#: ramp_turns: within one lookahead of the path and this [deg] of the commanded heading (the line of
#: sight's largest correction there, atan(1)) the vehicle follows the path's turns; any other turn
#: is one to the commanded heading (:meth:`auvnav.autopilot.TurnEntry.turn_to`)
ON_PATH_HEADING = 45.0
#: learned-feature input slots learned[i].kind/a/b/c/d, i = 1..LEARNED (the navigator's outputs)
LEARNED = 8


class Guidance:
    """The guidance block; the latest command and diagnostics are attributes (see ``OUTPUTS``)."""

    OUTPUTS = ("rudder_command", "rpm_command", "heading_command", "cross_track", "element", "on_leg",
               "progress", "surface_distance", "avoidance", "rate_estimate", "complete", "holding")

    def __init__(self, path: Path, los: LineOfSight, autopilot: SlidingModeHeading, speed_loop: SpeedLoop,
                 avoidance: SafeHeadingAvoidance, speed: float, entry: TurnEntry | None = None):
        self.path, self.los, self.autopilot = path, los, autopilot
        self.speed_loop, self.avoidance = speed_loop, avoidance
        self.entry = entry
        self.speed = float(speed)
        self.rudder_command = 0.0
        self.rpm_command = 0.0
        self.heading_command = 0.0

    def start(self, x: float, y: float, heading: float, speed: float) -> None:
        """The command for the initial inputs (nothing has been flown yet)."""
        self._command(x, y, heading, speed)

    def step(self, h: float, x: float, y: float, heading: float, speed: float) -> None:
        """The step of h [s] with the previous command is over; command for the new inputs."""
        self.autopilot.propagate(h, self.rudder_command)
        if self.entry is not None:
            self.entry.propagate(self.autopilot._coef)
        if not (self.los.complete or self.avoidance.holding):
            self.speed_loop.integrate(h, self.speed, speed)
        self._command(x, y, heading, speed)

    def set_learned(self, count, slots) -> None:
        """The navigator's learned features: the first ``count`` of ``slots`` [(kind, a, b, c, d)]."""
        n = max(0, min(int(count), len(slots)))
        self.avoidance.set_learned(slots[:n])

    def hold(self, h: float) -> None:
        """The step of h [s] is over but its inputs are unusable (NaN): keep the command."""
        self.autopilot.propagate(h, self.rudder_command)
        if self.entry is not None:
            self.entry.propagate(self.autopilot._coef)
        self.rate_estimate = self.autopilot.rate

    def _command(self, x: float, y: float, heading: float, speed: float) -> None:
        los = self.los
        wanted = los.update(x, y)
        if los.complete:
            self.heading_command = heading
            self.rudder_command = 0.0
            self.rpm_command = 0.0
            self.avoidance.measure(x, y)
            self.avoidance.weight = 0.0
            self._diagnostics()
            return
        e = los.path.elements[los.element]
        along = min(max(los.along, 0.0), e.length)
        lap = los.path.offsets[los.element] + along
        rate, rate_dot, entry, on_path = los.rate, 0.0, self.entry, False
        if entry is not None and abs(los.cross_track) < los.lookahead:
            lead, r_d, r_dot = entry.update(los.element, along)   # the path's turns, along the rate response
            if abs(ssa(wanted + lead - heading)) < ON_PATH_HEADING:
                on_path = True
                wanted += lead
                rate, rate_dot = r_d, r_dot
        safe = self.avoidance.adjust(x, y, wanted, heading, lap, los.cross_track)
        if entry is not None and not (on_path and safe == wanted):
            rate, rate_dot = entry.turn_to(ssa(safe - heading))     # any other turn, the same way
        elif safe != wanted:
            rate = 0.0
        self.heading_command = heading + ssa(safe - heading)
        self.rudder_command = self.autopilot.command(heading, safe, rate, rate_dot)
        rpm = self.speed_loop.command(self.speed, speed)
        self.rpm_command = 0.0 if self.avoidance.holding else rpm
        self._diagnostics()

    # -- outputs -----------------------------------------------------------------------------
    def _diagnostics(self) -> None:
        los, v = self.los, self.avoidance
        self.cross_track = los.cross_track
        self.element = float(los.element)
        self.on_leg = 1.0 if los.on_leg() else 0.0
        self.progress = los.progress
        self.surface_distance = v.distance
        self.avoidance_weight = v.weight
        self.rate_estimate = self.autopilot.rate
        self.complete = 1.0 if los.complete else 0.0
        self.holding = 1.0 if v.holding else 0.0

    def outputs(self) -> dict:
        """The FMU's outputs by name."""
        return {"rudder_command": self.rudder_command, "rpm_command": self.rpm_command,
                "heading_command": self.heading_command, "cross_track": self.cross_track,
                "element": self.element, "on_leg": self.on_leg, "progress": self.progress,
                "surface_distance": self.surface_distance, "avoidance": self.avoidance_weight,
                "rate_estimate": self.rate_estimate, "complete": self.complete,
                "holding": self.holding}

    # -- state -------------------------------------------------------------------------------
    def get_state(self) -> dict:
        a, s, v = self.autopilot, self.speed_loop, self.avoidance
        return {"los": self.los.get_state(), "los_out": (self.los.heading, self.los.rate, self.los.cross_track,
                                                        self.los.along),
                "rate": a.rate, "sigma": a.sigma,
                "entry": None if self.entry is None else (self.entry.rate, self.entry.ahead), "speed": (s.integral, s.saturated),
                "avoid": (v.distance, v.weight, v.side, v.holding, v.acting, v.nearest, v._learned_key, v._held,
                          v._side_of),
                "command": (self.rudder_command, self.rpm_command, self.heading_command)}

    def set_state(self, st: dict) -> None:
        self.los.set_state(st["los"])
        self.los.heading, self.los.rate, self.los.cross_track, self.los.along = st["los_out"]
        self.autopilot.rate, self.autopilot.sigma = st["rate"], st["sigma"]
        if self.entry is not None:
            self.entry.rate, self.entry.ahead = st["entry"]
        self.speed_loop.integral, self.speed_loop.saturated = st["speed"]
        v = self.avoidance
        v.distance, v.weight, v.side, v.holding, v.acting, v.nearest, key, v._held, v._side_of = st["avoid"]
        v._learned_key = None
        v.set_learned(key or ())
        self.rudder_command, self.rpm_command, self.heading_command = st["command"]
        self._diagnostics()

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_parameters(cls, p: dict) -> "Guidance":
        """From the Guidance FMU's parameter names (docs/interfaces.md); missing names take DEFAULTS.
        ValueError names the parameter that is out of range."""
        q = {**DEFAULTS, **p}
        path_radius(q)                       # checks cruise_speed, turn_rudder, rudder_limit, a2 first
        speed = float(q["cruise_speed"])
        if not (math.isfinite(q["b1"]) and q["b1"] > 0.0 and math.isfinite(q["a1"]) and q["a1"] > 0.0):
            raise ValueError(f"a1 and b1 must be > 0, got {q['a1']!r}, {q['b1']!r}")
        if cruise_rpm(speed, q["a1"], q["b1"]) > q["rpm_max"]:
            raise ValueError(f"cruise_speed {speed:g} ft/s needs {cruise_rpm(speed, q['a1'], q['b1']):.0f} rpm, "
                             f"more than rpm_max {q['rpm_max']:g}")
        path = build_path(q)
        los = LineOfSight(path, float(q["lookahead"]), float(q["cruise_speed"]))
        autopilot = SlidingModeHeading(q["a2"], q["b2"], q["sm_lambda"], q["sm_eta"], q["sm_phi"],
                                       q["rudder_limit"], q["r0"])
        entry = None
        if _flag(q["ramp_turns"], "ramp_turns"):
            check_budget(q, autopilot.reaching_rudder)
            entry = TurnEntry(path, q["a2"], speed, q["b2"] * q["turn_rudder"] / q["a2"])
        speed_loop = SpeedLoop(q["a1"], q["b1"], q["speed_kp"], q["speed_ki"], q["rpm_max"])
        world = Environment.from_parameters(q, "map")
        ds = float(q["safety_distance"])
        if ds > 0.0:
            check_mission(q, path, world, ds)
        # the avoidance's turns: off a planned turn the law holds at most a2 eta / (lambda |b2|),
        # turns entered along the rate response (ramp_turns) turn_rudder more
        held = autopilot.reaching_rudder + (float(q["turn_rudder"]) if entry is not None else 0.0)
        radius = turning_radius(speed, q["a2"], q["b2"], min(q["rudder_limit"], held))
        avoidance = SafeHeadingAvoidance(world, ds, float(q["avoid_angle"]), path=path, radius=radius,
                                         lag=speed / q["a2"], lookahead=float(q["lookahead"]),
                                         entry=speed / q["a2"] if entry is not None else 0.0)
        return cls(path, los, autopilot, speed_loop, avoidance, q["cruise_speed"], entry)


def check_budget(q: dict, reaching: float) -> None:
    """The rudder budget of turns entered along the rate response (``ramp_turns``): a planned turn's
    feedforward turn_rudder plus the reaching term's most, ``reaching`` = a2 sm_eta / (sm_lambda
    |b2|) deg, within rudder_limit, so the rudder never sits at its limit. ValueError says why not."""
    turn, limit = float(q["turn_rudder"]), float(q["rudder_limit"])
    if turn + reaching > limit:
        raise ValueError(f"ramp_turns: turn_rudder {turn:g} deg + the reaching term's {reaching:g} deg "
                         f"(a2 sm_eta / (sm_lambda |b2|)) = {turn + reaching:g} deg exceed rudder_limit {limit:g} deg: "
                         f"the turns would reach the rudder limit (lower sm_eta or turn_rudder; a path whose turns need "
                         f"more turn_rudder than rudder_limit - {reaching:g} deg cannot be flown inside the budget)")


def path_radius(q: dict) -> float:
    """The turning radius the path is planned with, from the parameters (:func:`turning_radius`)."""
    q = {**DEFAULTS, **q}
    speed, turn, limit = float(q["cruise_speed"]), float(q["turn_rudder"]), float(q["rudder_limit"])
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"cruise_speed must be > 0, got {speed!r}")
    if not (math.isfinite(limit) and limit > 0.0):
        raise ValueError(f"rudder_limit must be > 0, got {limit!r}")
    if not (0.0 < turn <= limit):
        raise ValueError(f"turn_rudder must be in (0, rudder_limit = {limit:g}] deg, got {turn!r}")
    if not (math.isfinite(q["a2"]) and q["a2"] > 0.0):
        raise ValueError(f"a2 must be > 0, got {q['a2']!r}")
    return turning_radius(speed, q["a2"], q["b2"], turn)


def _flag(value, name: str = "repeat") -> bool:
    """A Boolean parameter, also as the text true/false/1/0 (a --set value)."""
    if isinstance(value, str):
        low = value.strip().lower()
        if low not in ("true", "false", "1", "0"):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return low in ("true", "1")
    return bool(value)


def build_path(q: dict) -> Path:
    """The planned path from the parameters: waypoints (``path`` 0) or a lawnmower survey (1)."""
    q = {**DEFAULTS, **q}
    radius = path_radius(q)
    closed = _flag(q["repeat"])
    kind = q["path"]
    if kind == PATH_SURVEY:
        return lawnmower(float(q["survey_x0"]), float(q["survey_y0"]), float(q["survey_heading"]),
                         float(q["survey_length"]), float(q["survey_spacing"]), q["survey_legs"], radius, closed)
    if kind == PATH_WAYPOINTS:
        n = q["waypoints"]
        if int(n) != n or not 2 <= n <= WAYPOINTS:
            raise ValueError(f"waypoints must be a whole number in 2..{WAYPOINTS}, got {n!r}")
        pts = []
        for i in range(1, int(n) + 1):
            x, y = float(q[f"wp[{i}].x"]), float(q[f"wp[{i}].y"])
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError(f"wp[{i}].x, wp[{i}].y must be finite, got ({x!r}, {y!r})")
            pts.append((x, y))
        return polyline(pts, radius, closed)
    raise ValueError(f"path must be 0 (waypoints) or 1 (lawnmower survey), got {kind!r}")


#: Defaults of the Guidance FMU's parameters: a repeating lawnmower over the 12 x 12 ft pool,
#: the vehicle model of Eq. 2.3, the pool as the map.
DEFAULTS = {
    "path": PATH_SURVEY, "repeat": True, "waypoints": 4,
    **{f"wp[{i}].{c}": 0.0 for i in range(1, WAYPOINTS + 1) for c in ("x", "y")},
    "wp[1].x": 3.0, "wp[1].y": 3.0, "wp[2].x": 9.0, "wp[2].y": 3.0,
    "wp[3].x": 9.0, "wp[3].y": 9.0, "wp[4].x": 3.0, "wp[4].y": 9.0,
    "survey_x0": 3.0, "survey_y0": 3.0, "survey_heading": 0.0, "survey_length": 7.0,
    "survey_spacing": 2.2, "survey_legs": 4,
    "cruise_speed": 0.328, "turn_rudder": 20.0, "rudder_limit": 30.0, "rpm_max": 300.0,
    "a1": 0.5084, "b1": 0.001667, "a2": 1.0, "b2": 1.0, "r0": 0.0,
    "lookahead": 1.0, "sm_lambda": 1.0, "sm_eta": 30.0, "sm_phi": 10.0,
    "speed_kp": 0.3, "speed_ki": 0.2, "ramp_turns": False,
    **slot_defaults("map", POOL), "safety_distance": 1.5, "avoid_angle": 30.0,
}
