"""Navigator FMU: the LMS estimator on the potential-function map (Eq. 2.11-2.15, App. C.C).

A thin slave over :class:`auvnav.navigator.LmsNavigator`. The modeled map is eight primitive
slots ``map[i].kind/a/b/c/d`` set from the SSP. A NaN on any input holds the estimate for that
step and logs a warning (a missing measurement); an infinite input refuses the step (Discard,
the reason logged) and keeps the state (a broken value no hold makes right).

Variants (parameters): ``mode`` 0 velocity measured (Eq. 2.11), 1 acceleration measured
(Eq. 2.12, App. C.B case 2: inputs ``acceleration``/``acceleration_lateral``, gain ``mu2``,
initial velocity estimate ``vx0``/``vy0``); the sensor-less mode of App. C.C is mode 0 with
speed and heading unconnected. ``weighting`` 0 plain, 1 wall orientation, 2 surface orientation
(App. C.D). ``table`` true: V and grad V pre-computed on a grid (``table_step``,
``table_margin``) and interpolated bilinearly. ``switch_ping`` > 0: App. C.C's gain schedule,
``lambda_late`` / ``mu_late`` after that many pings. ``learn_map`` true: the navigator learns the
surfaces its map leaves out (:mod:`auvnav.mapping`, parameters ``learn_*``) and publishes them in
``learned_count`` and the slots ``learned[i].kind/a/b/c/d/sigma/count`` (i = 1..8, kinds 2 wall
segment (a, b)-(c, d), 3 circle centre (a, b) radius c; 0 empty).
"""


from auvnav_slave import AuvnavSlave, declare_environment, declare_navigation_inputs, held, declare_sample_period

from _auvnav_core.mapping import PARAMETERS as LEARN_PARAMETERS, SLOTS as LEARN_SLOTS
from _auvnav_core.navigator import DEFAULTS, LmsNavigator

D = DEFAULTS
#: the learned-feature outputs, in the order of LmsNavigator.learned_slots
LEARNED_OUTPUTS = ("learned_count",) + tuple(f"learned[{i}].{f}" for i in range(1, LEARN_SLOTS + 1)
                                             for f in ("kind", "a", "b", "c", "d", "sigma", "count"))


class Navigator(AuvnavSlave):
    """Position estimate from sonar, compass and velocimeter."""

    author = "auvnav"
    description = "LMS navigator: gradient descent on V^2 of the potential-function map at the sonar tip (thesis Eq. 2.11-2.15)"
    core_class = LmsNavigator
    publish = {"x": "x", "y": "y", "correction": "correction", "vx": "vx", "vy": "vy",
               "border_x": held("tip_x"), "border_y": held("tip_y")}
    # the learned[i] outputs are published by _publish_learned, only when they change (57 values)
    hold_on_nan = True
    also_calculated = LEARNED_OUTPUTS   # published by _publish_learned, from the core like the others
    step_rule = "refuse"     # one ping per step: the gains are per ping (sample_period)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = "parameter"
        declare_environment(self, "map", D, "modeled map (the potential function)")
        self.real("lambda", D["lambda"], causality=P, unit="1", min=0.0, description="Width of the attractive region, V = F(B / lambda) (Eq. 2.5); > 0")
        self.real("mu", D["mu"], causality=P, unit="1/s", min=0.0, description="Correction gain (Eq. 2.11); >= 0")
        self.integer("weighting", D["weighting"], min=0, max=2, description="Correction weight: 0 plain [1, 1] (App. C.D, open water), 1 wall orientation from consecutive tips [sin a, cos a] (App. C.C), 2 orientation of the nearest modeled surface (App. C.D)")
        self.integer("mode", D["mode"], min=0, max=1, description="0 velocity measured (Eq. 2.11), 1 acceleration measured (Eq. 2.12, App. C.B case 2)")
        self.real("mu2", D["mu2"], causality=P, unit="1/s2", min=0.0, description="Velocity-rate correction gain of mode 1 (Eq. 2.12); >= 0")
        self.real("vx0", D["vx0"], causality=P, unit="ft/s", description="Initial velocity estimate, x (mode 1)")
        self.real("vy0", D["vy0"], causality=P, unit="ft/s", description="Initial velocity estimate, y (mode 1)")
        self.boolean("table", D["table"], description="Look V and grad V up in a pre-computed grid with bilinear interpolation (App. C.D) instead of evaluating them")
        self.real("table_step", D["table_step"], causality=P, unit="ft", min=0.0, description="Grid step of the table; > 0")
        self.real("table_margin", D["table_margin"], causality=P, unit="ft", min=0.0, description="How far the table reaches beyond the map's surfaces, crossings and the initial estimate; outside it V is evaluated")
        self.integer("bearing_frame", D["bearing_frame"], min=0, max=1, description="Frame of the bearing input: 0 body axes, turned into inertial axes with the compass heading (Eq. 2.8-2.10); 1 inertial axes, used as it is (a sonar with bearing_frame 1, the sonar listings of App. C)")
        self.integer("switch_ping", D["switch_ping"], min=0, description="Gain schedule (App. C.C): the first switch_ping pings use lambda and mu, later ones lambda_late and mu_late; 0 = no schedule")
        self.real("lambda_late", D["lambda_late"], causality=P, unit="1", min=0.0, description="lambda after switch_ping pings (App. C.C: 4000); > 0")
        self.real("mu_late", D["mu_late"], causality=P, unit="1/s", min=0.0, description="mu after switch_ping pings (App. C.C: 400); >= 0")
        self.real("x0", D["x0"], causality=P, unit="ft", description="Initial estimate, x")
        self.real("y0", D["y0"], causality=P, unit="ft", description="Initial estimate, y")
        self.boolean("learn_map", D["learn_map"], description="Learn the surfaces the map leaves out (circles, wall segments) from the returns it cannot explain, and correct on them without retuning lambda or mu (auvnav.mapping; thesis Ch. VI.C)")
        for name, (_, unit, lo, hi, text) in LEARN_PARAMETERS.items():
            if isinstance(D[f"learn_{name}"], int):
                self.integer(f"learn_{name}", D[f"learn_{name}"], min=lo, max=hi, description=f"Map learning: {text}")
            else:
                self.real(f"learn_{name}", D[f"learn_{name}"], causality=P, unit=unit, min=lo, max=hi,
                          description=f"Map learning: {text}")
        declare_sample_period(self, "the time between the pings it is fed, one per communication step")
        I = "input"
        declare_navigation_inputs(self)
        self.real("acceleration", 0.0, causality=I, unit="ft/s2", description="Measured surge acceleration, body x (mode 1)")
        self.real("acceleration_lateral", 0.0, causality=I, unit="ft/s2", description="Measured sway acceleration, body y (mode 1)")
        O = "output"
        self._learned_last = None
        self.real("x", D["x0"], causality=O, unit="ft", description="Estimated x position")
        self.real("y", D["y0"], causality=O, unit="ft", description="Estimated y position")
        self.real("border_x", D["x0"], causality=O, unit="ft", description="Estimated border point (tip of the sonar vector), x; valid when range > 0")
        self.real("border_y", D["y0"], causality=O, unit="ft", description="Estimated border point (tip of the sonar vector), y; valid when range > 0")
        self.real("correction", 0.0, causality=O, unit="ft/s", min=0.0, description="Magnitude of the latest correction mu V grad V")
        self.real("vx", D["vx0"], causality=O, unit="ft/s", description="Velocity used to dead-reckon: the measured one (mode 0) or the estimate (mode 1), x")
        self.real("vy", D["vy0"], causality=O, unit="ft/s", description="Velocity used to dead-reckon: the measured one (mode 0) or the estimate (mode 1), y")
        # kind and counts are Real (unit 1, whole numbers), as the Sonar's surface code: the master couples Real connectors only
        self.real("learned_count", 0.0, causality=O, unit="1", min=0.0, max=float(LEARN_SLOTS), description="Number of learned features (learn_map), in learned[1..learned_count]; a whole number")
        for i in range(1, LEARN_SLOTS + 1):
            p = f"learned[{i}]"
            self.real(f"{p}.kind", 0.0, causality=O, unit="1", min=0.0, max=4.0, description=f"Learned feature {i}: kind (0 empty, 2 wall segment, 3 circle), as the map slots' kind")
            for f, meaning in (("a", "x1 / cx"), ("b", "y1 / cy"), ("c", "x2 / radius"), ("d", "y2")):
                self.real(f"{p}.{f}", 0.0, causality=O, unit="ft", description=f"Learned feature {i}: coefficient {f} ({meaning})")
            self.real(f"{p}.sigma", 0.0, causality=O, unit="ft", min=0.0, description=f"Learned feature {i}: position uncertainty (1 sigma of the fit)")
            self.real(f"{p}.count", 0.0, causality=O, unit="1", min=0.0, description=f"Learned feature {i}: returns supporting it; a whole number")
        self._learned_attrs = [self.meta[name]["attr"] for name in LEARNED_OUTPUTS]

    def advance(self, t, h):
        core = self.core
        core.update(self.range, self.bearing, self.speed, self.heading, h,
                    self.acceleration, self.acceleration_lateral)
        if core.learner is not None and core.learned_slots is not self._learned_last:
            self._publish_learned(core)

    def publish_outputs(self):
        super().publish_outputs()
        if self.core is not None:
            self._publish_learned(self.core)

    def _publish_learned(self, core):
        """learned_count and the learned[i] slots from the core (LmsNavigator.learned_slots)."""
        slots = self._learned_last = core.learned_slots
        d = self.__dict__
        for attr, value in zip(self._learned_attrs, slots):
            d[attr] = float(value)
