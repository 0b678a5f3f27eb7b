"""Navigator FMU: the LMS estimator on the potential-function map (Eq. 2.11-2.15, MAINSQ.m).

A thin slave over :class:`auvnav.navigator.LmsNavigator`. The modeled map is eight primitive
slots ``map[i].kind/a/b/c/d`` set from the SSP. A NaN on any input holds the estimate for that
step and logs a warning.

Variants (parameters): ``mode`` 0 velocity measured (Eq. 2.11), 1 acceleration measured
(Eq. 2.12, CONVTEST.m case 2: inputs ``acceleration``/``acceleration_lateral``, gain ``mu2``,
initial velocity estimate ``vx0``/``vy0``); the sensor-less mode of WITHDATA.m is mode 0 with
speed and heading unconnected. ``weighting`` 0 plain, 1 wall orientation, 2 surface orientation
(MODELSIM.m). ``table`` true: V and grad V pre-computed on a grid (``table_step``,
``table_margin``) and interpolated bilinearly. ``switch_ping`` > 0: WITHDATA.m's gain schedule,
``lambda_late`` / ``mu_late`` after that many pings.
"""

from auvnav_slave import AuvnavSlave, declare_environment, declare_navigation_inputs, held, declare_sample_period

from _auvnav_core.navigator import DEFAULTS, LmsNavigator

D = DEFAULTS


class Navigator(AuvnavSlave):
    """Position estimate from sonar, compass and velocimeter."""

    author = "auvnav"
    description = "LMS navigator: gradient descent on V^2 of the potential-function map at the sonar tip (thesis Eq. 2.11-2.15)"
    core_class = LmsNavigator
    publish = {"x": "x", "y": "y", "correction": "correction", "vx": "vx", "vy": "vy",
               "border_x": held("tip_x"), "border_y": held("tip_y")}
    hold_on_nan = True
    step_rule = "refuse"     # one ping per step: the gains are per ping (sample_period)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = "parameter"
        declare_environment(self, "map", D, "modeled map (the potential function)")
        self.real("lambda", D["lambda"], causality=P, unit="1", min=0.0, description="Width of the attractive region, V = F(B / lambda) (Eq. 2.5); > 0")
        self.real("mu", D["mu"], causality=P, unit="1/s", min=0.0, description="Correction gain (Eq. 2.11); >= 0")
        self.integer("weighting", D["weighting"], min=0, max=2, description="Correction weight: 0 plain [1, 1] (MAINOPEN), 1 wall orientation from consecutive tips [sin a, cos a] (MAINSQ), 2 orientation of the nearest modeled surface (MODELSIM)")
        self.integer("mode", D["mode"], min=0, max=1, description="0 velocity measured (Eq. 2.11), 1 acceleration measured (Eq. 2.12, CONVTEST.m case 2)")
        self.real("mu2", D["mu2"], causality=P, unit="1/s2", min=0.0, description="Velocity-rate correction gain of mode 1 (Eq. 2.12); >= 0")
        self.real("vx0", D["vx0"], causality=P, unit="ft/s", description="Initial velocity estimate, x (mode 1)")
        self.real("vy0", D["vy0"], causality=P, unit="ft/s", description="Initial velocity estimate, y (mode 1)")
        self.boolean("table", D["table"], description="Look V and grad V up in a pre-computed grid with bilinear interpolation (MODELSIM.m) instead of evaluating them")
        self.real("table_step", D["table_step"], causality=P, unit="ft", min=0.0, description="Grid step of the table; > 0")
        self.real("table_margin", D["table_margin"], causality=P, unit="ft", min=0.0, description="How far the table reaches beyond the map's surfaces, crossings and the initial estimate; outside it V is evaluated")
        self.integer("bearing_frame", D["bearing_frame"], min=0, max=1, description="Frame of the bearing input: 0 body axes, turned into inertial axes with the compass heading (Eq. 2.8-2.10); 1 inertial axes, used as it is (a sonar with bearing_frame 1, the listings' SONAR*.m)")
        self.integer("switch_ping", D["switch_ping"], min=0, description="Gain schedule (WITHDATA.m): the first switch_ping pings use lambda and mu, later ones lambda_late and mu_late; 0 = no schedule")
        self.real("lambda_late", D["lambda_late"], causality=P, unit="1", min=0.0, description="lambda after switch_ping pings (WITHDATA.m: 4000); > 0")
        self.real("mu_late", D["mu_late"], causality=P, unit="1/s", min=0.0, description="mu after switch_ping pings (WITHDATA.m: 400); >= 0")
        self.real("x0", D["x0"], causality=P, unit="ft", description="Initial estimate, x")
        self.real("y0", D["y0"], causality=P, unit="ft", description="Initial estimate, y")
        declare_sample_period(self, "the time between the pings it is fed, one per communication step")
        I = "input"
        declare_navigation_inputs(self)
        self.real("acceleration", 0.0, causality=I, unit="ft/s2", description="Measured surge acceleration, body x (mode 1)")
        self.real("acceleration_lateral", 0.0, causality=I, unit="ft/s2", description="Measured sway acceleration, body y (mode 1)")
        O = "output"
        self.real("x", D["x0"], causality=O, unit="ft", description="Estimated x position")
        self.real("y", D["y0"], causality=O, unit="ft", description="Estimated y position")
        self.real("border_x", D["x0"], causality=O, unit="ft", description="Estimated border point (tip of the sonar vector), x; valid when range > 0")
        self.real("border_y", D["y0"], causality=O, unit="ft", description="Estimated border point (tip of the sonar vector), y; valid when range > 0")
        self.real("correction", 0.0, causality=O, unit="ft/s", min=0.0, description="Magnitude of the latest correction mu V grad V")
        self.real("vx", D["vx0"], causality=O, unit="ft/s", description="Velocity used to dead-reckon: the measured one (mode 0) or the estimate (mode 1), x")
        self.real("vy", D["vy0"], causality=O, unit="ft/s", description="Velocity used to dead-reckon: the measured one (mode 0) or the estimate (mode 1), y")

    def advance(self, t, h):
        self.core.update(self.range, self.bearing, self.speed, self.heading, h,
                         self.acceleration, self.acceleration_lateral)
