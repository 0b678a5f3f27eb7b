"""EkfNavigator FMU: an extended Kalman filter on the sonar range along the beam, a drop-in for
the LMS Navigator (same inputs, outputs and ``map[i].*`` parameters; see auvnav/ekf.py).

A thin slave over :class:`auvnav.ekf.EkfNavigator`. A NaN on any input holds the estimate for
that step and logs a warning (as the Navigator does); an infinite input refuses the step (Discard,
the reason logged) and keeps the state. The filter is deterministic: no seed.
"""

from auvnav_slave import AuvnavSlave, declare_environment, declare_navigation_inputs, held, declare_sample_period

from _auvnav_core.ekf import DEFAULTS, EkfNavigator as Core

D = DEFAULTS


class EkfNavigator(AuvnavSlave):
    """Position estimate from sonar, compass and velocimeter by an extended Kalman filter."""

    author = "auvnav"
    description = ("EKF navigator: state position and velocity, sonar range along the beam ray-cast "
                   "against the map, Joseph-form updates, chi-square gating (baseline for the LMS navigator)")
    core_class = Core
    publish = {"x": "x", "y": "y", "correction": "correction", "position_sigma": "position_sigma",
               "rejected": "rejected", "border_x": held("tip_x"), "border_y": held("tip_y")}
    hold_on_nan = True
    step_rule = "refuse"     # one ping per step (sample_period)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = "parameter"
        declare_environment(self, "map", D, "modeled map (ray-cast for the predicted range)")
        self.real("x0", D["x0"], causality=P, unit="ft", description="Initial estimate, x")
        self.real("y0", D["y0"], causality=P, unit="ft", description="Initial estimate, y")
        self.real("sigma_p0", D["sigma_p0"], causality=P, unit="ft", min=0.0, description="Initial position standard deviation, each axis; > 0")
        self.real("sigma_v0", D["sigma_v0"], causality=P, unit="ft/s", min=0.0, description="Initial velocity standard deviation, each axis (the velocity starts at 0); > 0")
        self.real("velocity_walk", D["velocity_walk"], causality=P, unit="ft/s", min=0.0, description="Process noise: velocity random walk, std of the velocity change over 1 s (white acceleration, ft/s per sqrt(s)); >= 0")
        self.real("position_walk", D["position_walk"], causality=P, unit="ft", min=0.0, description="Process noise: position random walk, std of the unexplained drift over 1 s (ft per sqrt(s)); >= 0")
        self.real("range_noise", D["range_noise"], causality=P, unit="1", min=0.0, description="Relative sonar range noise sigma, rho (1 + sigma n) (2.25 % pool and harbour, 1 % open water); > 0")
        self.real("bearing_noise", D["bearing_noise"], causality=P, unit="deg", min=0.0, description="Sonar bearing noise sigma; >= 0")
        self.real("heading_noise", D["heading_noise"], causality=P, unit="deg", min=0.0, description="Compass noise sigma; >= 0")
        self.real("speed_noise", D["speed_noise"], causality=P, unit="1", min=0.0, description="Relative velocimeter noise sigma, v (1 + sigma n); >= 0")
        self.real("gate", D["gate"], causality=P, unit="1", min=0.0, description="Innovation gate: returns with nu^2 / S above it (chi-square, 1 dof; 9 = 3 sigma) are rejected; > 0")
        self.integer("bearing_frame", D["bearing_frame"], min=0, max=1, description="Frame of the bearing input: 0 body axes, turned with the compass heading (Eq. 2.8-2.10); 1 inertial axes, used as it is (a sonar with bearing_frame 1); then the beam angle's variance is the bearing noise's alone")
        self.boolean("tip_fallback", D["tip_fallback"], description="For returns the map does not predict along the beam, measure the sonar tip's distance to the nearest modeled surface instead of rejecting them")
        declare_sample_period(self, "the time between the pings it is fed, one per communication step")
        declare_navigation_inputs(self)
        O = "output"
        self.real("x", D["x0"], causality=O, unit="ft", description="Estimated x position")
        self.real("y", D["y0"], causality=O, unit="ft", description="Estimated y position")
        self.real("border_x", D["x0"], causality=O, unit="ft", description="Estimated border point (predicted position + sonar vector), x; valid when range > 0")
        self.real("border_y", D["y0"], causality=O, unit="ft", description="Estimated border point (predicted position + sonar vector), y; valid when range > 0")
        self.real("correction", 0.0, causality=O, unit="ft/s", min=0.0, description="Magnitude of the latest range update's position change divided by the step")
        self.real("position_sigma", 0.0, causality=O, unit="ft", min=0.0, description="Filter's position standard deviation, sqrt(P_xx + P_yy)")
        self.real("rejected", 0.0, causality=O, unit="1", min=0.0, description="Returns rejected so far (gated out, or no modeled surface along the beam)")

    def advance(self, t, h):
        self.core.update(self.range, self.bearing, self.speed, self.heading, h)
