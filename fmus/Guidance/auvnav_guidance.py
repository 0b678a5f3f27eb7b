"""Guidance FMU: path, line-of-sight following, sliding-mode heading autopilot, speed loop and
obstacle avoidance on the modeled map (the closed loop of thesis Ch. VI.C).

A thin slave over :class:`auvnav.guidance.Guidance`. Inputs: the guided position (the
navigator's or smoother's estimate, or the vehicle's true position, by the wiring), the compass
heading and the measured speed; outputs ``rudder_command`` and ``rpm_command`` for the Vehicle's
command inputs (use_schedule false). The path is eight waypoint slots ``wp[i].x/y`` (``path`` 0)
or a lawnmower survey (``path`` 1); the modeled map for avoidance is eight slots
``map[i].kind/a/b/c/d`` like the Navigator's, and the navigator's learned features come in as
inputs ``learned_count`` and ``learned[i].kind/a/b/c/d`` (i = 1..8; start values empty). The
avoidance is a safe-heading search on the exact distance to each surface
(:class:`auvnav.avoidance.SafeHeadingAvoidance`); where no heading keeps the safety distance the
guidance holds (rpm 0, output ``holding`` 1) and logs a warning, and logs when it resumes. A
mission it cannot fly (:mod:`auvnav.mission`: a waypoint outside the pool or inside a circle, a
path out of the pool or through a wall, a pool narrower than twice the safety distance) is
refused at exitInitializationMode with the reason.

Outputs are computed in doStep from the inputs set before it (no direct feedthrough in the step
loop). The first command follows from the parameters and the first inputs: the inputs are setup
inputs (the core is built from them, lazily in Initialization Mode) and dependencies of the
initial unknowns, so a host that reads the outputs there (libcosim, Ecos) passes on the command
the first step applies. One command per ``sample_period``: the autopilot's rate observer assumes
the vehicle applied each command over one period, so any other communication step is refused. A
NaN on any input holds the command for that step (the rate observer still advances) and logs a
warning; an infinite input refuses the step (Discard, the reason logged) and keeps the state.
"""

from auvnav_slave import AuvnavSlave, declare_environment, declare_sample_period

from _auvnav_core.guidance import DEFAULTS, LEARNED, WAYPOINTS, Guidance as GuidanceCore

D = DEFAULTS
#: start values of the inputs: the pool scenario's start (3, 3) ft, heading 0, 0.328 ft/s
INPUT_START = {"x": 3.0, "y": 3.0, "heading": 0.0, "speed": 0.328}
#: output -> the core's attribute (Guidance.OUTPUTS)
PUBLISH = {name: ("avoidance_weight" if name == "avoidance" else name) for name in GuidanceCore.OUTPUTS}


class Guidance(AuvnavSlave):
    """Rudder and rpm commands that fly a path on the guided position."""

    author = "auvnav"
    description = ("Guidance: waypoint or lawnmower path, line-of-sight following, sliding-mode heading autopilot "
                   "(Healey and Lienard 1993), speed loop, safe-heading obstacle avoidance on the exact distance to each "
                   "charted and learned surface (thesis Ch. VI.C)")
    core_class = GuidanceCore
    publish = PUBLISH
    # the first command follows from the first inputs (the learned features' too)
    setup_inputs = ("x", "y", "heading", "speed", "learned_count",
                    *(f"learned[{i}].{f}" for i in range(1, LEARNED + 1) for f in ("kind", "a", "b", "c", "d")))
    step_rule = "refuse"     # one command per period: the rate observer assumes each was applied
    nan_held = "command"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = "parameter"
        self.integer("path", D["path"], min=0, max=1, description="Path: 0 waypoints wp[1..waypoints], 1 lawnmower survey (survey_*)")
        self.boolean("repeat", D["repeat"], description="Fly the path again when it is done (waypoints: back from the last to the first; survey: a return leg half a spacing behind the start side, needs an even number of legs); false: rudder and rpm 0 once done")
        self.integer("waypoints", D["waypoints"], min=2, max=WAYPOINTS, description=f"Number of waypoints used, 2..{WAYPOINTS} (path 0)")
        for i in range(1, WAYPOINTS + 1):
            self.real(f"wp[{i}].x", D[f"wp[{i}].x"], causality=P, unit="ft", description=f"Waypoint {i}, x (a corner: the path turns inside it)")
            self.real(f"wp[{i}].y", D[f"wp[{i}].y"], causality=P, unit="ft", description=f"Waypoint {i}, y")
        self.real("survey_x0", D["survey_x0"], causality=P, unit="ft", description="Survey: start of the first leg, x")
        self.real("survey_y0", D["survey_y0"], causality=P, unit="ft", description="Survey: start of the first leg, y")
        self.real("survey_heading", D["survey_heading"], causality=P, unit="deg", description="Survey: heading of the first leg, from the x-axis counter-clockwise")
        self.real("survey_length", D["survey_length"], causality=P, unit="ft", min=0.0, description="Survey: leg length; > 0")
        self.real("survey_spacing", D["survey_spacing"], causality=P, unit="ft", min=0.0, description="Survey: distance between legs, the next leg to the left of the first; >= 2 turning radii")
        self.integer("survey_legs", D["survey_legs"], min=1, description="Survey: number of legs (even when repeat is true)")
        self.real("cruise_speed", D["cruise_speed"], causality=P, unit="ft/s", min=0.0, description="Commanded speed through the water; > 0")
        self.real("turn_rudder", D["turn_rudder"], causality=P, unit="deg", min=0.0, max=90.0, description="Rudder the path's turns are planned with: turning radius v a2 / (b2 turn_rudder) (Eq. 2.3); in (0, rudder_limit]")
        self.real("rudder_limit", D["rudder_limit"], causality=P, unit="deg", min=0.0, max=90.0, description="Largest rudder command, +- (the vehicle's rudder limit)")
        self.real("rpm_max", D["rpm_max"], causality=P, unit="rpm", min=0.0, description="Largest rpm command")
        self.real("a1", D["a1"], causality=P, unit="1/s", min=0.0, description="Vehicle model: speed channel pole (Eq. 2.3), for the rpm feedforward")
        self.real("b1", D["b1"], causality=P, unit="ft/s2/rpm", min=0.0, description="Vehicle model: speed channel gain (Eq. 2.3)")
        self.real("a2", D["a2"], causality=P, unit="1/s", min=0.0, description="Vehicle model: heading-rate channel pole (Eq. 2.3), for the autopilot and the turning radius")
        self.real("b2", D["b2"], causality=P, unit="1/s2", description="Vehicle model: heading-rate channel gain per degree of rudder (Eq. 2.3); != 0")
        self.real("r0", D["r0"], causality=P, unit="deg/s", description="Heading rate at the start (initial value of the autopilot's rate observer)")
        self.real("lookahead", D["lookahead"], causality=P, unit="ft", min=0.0, description="Line-of-sight lookahead distance Delta: psi_d = psi_path - atan(e / Delta); > 0")
        self.real("sm_lambda", D["sm_lambda"], causality=P, unit="1/s", min=0.0, description="Sliding surface sigma = r~ + sm_lambda theta~: heading error decay rate on the surface; > 0")
        self.real("sm_eta", D["sm_eta"], causality=P, unit="deg/s2", min=0.0, description="Reaching gain: sigma' = -sm_eta tanh(sigma / sm_phi); > 0")
        self.real("sm_phi", D["sm_phi"], causality=P, unit="deg/s", min=0.0, description="Boundary layer thickness of the tanh (against rudder chattering); > 0")
        self.boolean("ramp_turns", D["ramp_turns"], description="Enter the path's turns along the rate channel's response (Eq. 2.3): the desired rate ramps from v / a2 ft before each turn, its r_d' and heading lead fed forward, so a planned turn needs only turn_rudder; refused unless turn_rudder + a2 sm_eta / (sm_lambda |b2|) <= rudder_limit (the rudder then never reaches its limit). false: the path's rate from the turn's start, as before")
        self.real("speed_kp", D["speed_kp"], causality=P, unit="1", min=0.0, description="Speed loop proportional gain: rpm = rpm0 (1 + (speed_kp e + speed_ki int e) / cruise_speed), e = cruise_speed - speed, rpm0 the steady-state rpm (Eq. 2.3)")
        self.real("speed_ki", D["speed_ki"], causality=P, unit="1/s", min=0.0, description="Speed loop integral gain (see speed_kp)")
        declare_environment(self, "map", D, "modeled map (obstacle avoidance on its potential)")
        self.real("safety_distance", D["safety_distance"], causality=P, unit="ft", min=0.0, description="Distance to keep from every charted (map) and learned surface, on the exact distance to each: the heading is replaced by the nearest safe one where the path ahead or the vehicle comes within it; no safe heading: hold (rpm 0, holding). > 0 also refuses an infeasible mission at initialization (a waypoint outside the pool or inside a circle, a path out of the pool or through a wall, a pool narrower than twice it); 0 = no avoidance, no checks")
        self.real("avoid_angle", D["avoid_angle"], causality=P, unit="deg", min=0.0, max=90.0, description="Angle away from a surface the heading must keep on the surface itself (required from half the safety distance in, growing from 0 at the safety distance)")
        declare_sample_period(self, "the controller's sample time, one command per communication step (the autopilot's rate observer advances one period with each command)")
        I = "input"
        self.real("x", INPUT_START["x"], causality=I, unit="ft", description="Guided position x: the estimate (navigator or smoother) or the true position")
        self.real("y", INPUT_START["y"], causality=I, unit="ft", description="Guided position y")
        self.real("heading", INPUT_START["heading"], causality=I, unit="deg", description="Measured heading (compass)")
        self.real("speed", INPUT_START["speed"], causality=I, unit="ft/s", description="Measured speed through the water (velocimeter)")
        self.real("learned_count", 0.0, causality=I, unit="1", min=0.0, max=float(LEARNED), description=f"Number of learned features in learned[1..{LEARNED}] (the navigator's map learning), a whole number as a Real (the masters couple Real connectors); 0 = none")
        for i in range(1, LEARNED + 1):
            self.real(f"learned[{i}].kind", 0.0, causality=I, unit="1", min=0.0, max=4.0, description=f"Learned feature {i}: kind, a whole number as a Real (0 empty, 2 wall segment, 3 circle; others are ignored), avoided as a charted surface")
            for f, meaning in (("a", "x1 / cx"), ("b", "y1 / cy"), ("c", "x2 / radius"), ("d", "y2")):
                self.real(f"learned[{i}].{f}", 0.0, causality=I, unit="ft", description=f"Learned feature {i}: coefficient {f} ({meaning})")
        O = "output"
        self.real("rudder_command", 0.0, causality=O, unit="deg", description="Rudder command for the Vehicle, + left, within +-rudder_limit")
        self.real("rpm_command", 0.0, causality=O, unit="rpm", min=0.0, description="Motor speed command for the Vehicle")
        self.real("heading_command", 0.0, causality=O, unit="deg", description="Heading the autopilot steers to: line of sight, or the safe heading the avoidance puts in its place (on the branch of the measured heading)")
        self.real("cross_track", 0.0, causality=O, unit="ft", description="Cross-track error of the guided position from the current path element, + left of it")
        self.real("element", 0.0, causality=O, unit="1", description="Index of the path element being flown (0, 1, ...; legs and turns alternate)")
        self.real("on_leg", 0.0, causality=O, unit="1", description="1 while the element is a straight leg, 0 in a turn")
        self.real("progress", 0.0, causality=O, unit="ft", description="Distance flown along the path, laps included")
        self.real("surface_distance", 0.0, causality=O, unit="ft", description="Exact distance from the guided position to the nearest charted or learned surface")
        self.real("avoidance", 0.0, causality=O, unit="1", min=0.0, max=1.0, description="Avoidance weight 1 - d / safety_distance inside the safety distance, else 0")
        self.real("rate_estimate", 0.0, causality=O, unit="deg/s", description="Heading rate of the autopilot's observer (the rate channel of Eq. 2.3 driven by the rudder command)")
        self.real("complete", 0.0, causality=O, unit="1", min=0.0, max=1.0, description="1 once a path without repeat is done")
        self.real("holding", 0.0, causality=O, unit="1", min=0.0, max=1.0, description="1 while no heading keeps the safety distance: the guidance holds (rpm 0, the heading turned to the least unsafe one) and logs it")

    def make_core(self):
        core = GuidanceCore.from_parameters(self.parameter_values())
        core.set_learned(self.learned_count, self._learned())
        core.start(self.x, self.y, self.heading, self.speed)
        self._held_since = None
        self._note_hold(core, None)
        return core

    def _note_hold(self, core, t):
        """Log the start and the end of a hold (no safe heading); t None: at initialization."""
        v = core.avoidance
        since = self._held_since
        when = "at initialization" if t is None else f"t = {t:.4f} s"
        if v.holding and since is None:
            self._held_since = "initialization" if t is None else f"t = {t:.4f} s"
            self.warn(f"{when}: no heading keeps the safety distance {v.safety_distance:g} ft at ({self.x:.2f}, "
                      f"{self.y:.2f}) ft ({v.distance:.2f} ft from {v.nearest}); holding: rpm 0 until one does")
        elif not v.holding and since is not None:
            self._held_since = None
            self.info(f"{when}: a safe heading again after holding since {since}; mission resumed")

    def _learned(self):
        d = self.__dict__
        return [tuple(d[f"learned_{i}__{f}"] for f in ("kind", "a", "b", "c", "d")) for i in range(1, LEARNED + 1)]

    def advance(self, t, h):
        core = self.core
        if self.nan_inputs(t):
            core.hold(h)
            return
        core.set_learned(self.learned_count, self._learned())
        core.step(h, self.x, self.y, self.heading, self.speed)
        if not hasattr(self, "_held_since"):
            self._held_since = None            # a core restored from an FMU state
        self._note_hold(core, t + h)
