"""Navigator FMU: the LMS estimator on the potential-function map (Eq. 2.11-2.15, MAINSQ.m).

A thin slave over :class:`auvnav.navigator.LmsNavigator`. The modeled map is eight primitive
slots ``map[i].kind/a/b/c/d`` set from the SSP. A NaN on any input holds the estimate for that
step and logs a warning.
"""

import math

from auvnav_slave import AuvnavSlave, declare_environment

from _auvnav_core.navigator import DEFAULTS, LmsNavigator

D = DEFAULTS


class Navigator(AuvnavSlave):
    """Position estimate from sonar, compass and velocimeter."""

    author = "auvnav"
    description = "LMS navigator: gradient descent on V^2 of the potential-function map at the sonar tip (thesis Eq. 2.11-2.15)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = "parameter"
        declare_environment(self, "map", D, "modeled map (the potential function)")
        self.real("lambda", D["lambda"], causality=P, unit="1", min=0.0, description="Width of the attractive region, V = F(B / lambda) (Eq. 2.5); > 0")
        self.real("mu", D["mu"], causality=P, unit="1/s", min=0.0, description="Correction gain (Eq. 2.11); >= 0")
        self.integer("weighting", D["weighting"], min=0, max=1, description="Correction weight: 0 plain [1, 1] (MAINOPEN), 1 wall orientation [sin a, cos a] (MAINSQ)")
        self.real("x0", D["x0"], causality=P, unit="ft", description="Initial estimate, x")
        self.real("y0", D["y0"], causality=P, unit="ft", description="Initial estimate, y")
        I = "input"
        self.real("range", 0.0, causality=I, unit="ft", description="Sonar range; 0 = no return")
        self.real("bearing", 0.0, causality=I, unit="deg", description="Sonar bearing, body axes")
        self.real("speed", 0.0, causality=I, unit="ft/s", description="Measured speed (velocimeter)")
        self.real("heading", 0.0, causality=I, unit="deg", description="Measured heading (compass)")
        O = "output"
        self.real("x", D["x0"], causality=O, unit="ft", description="Estimated x position")
        self.real("y", D["y0"], causality=O, unit="ft", description="Estimated y position")
        self.real("border_x", D["x0"], causality=O, unit="ft", description="Estimated border point (tip of the sonar vector), x; valid when range > 0")
        self.real("border_y", D["y0"], causality=O, unit="ft", description="Estimated border point (tip of the sonar vector), y; valid when range > 0")
        self.real("correction", 0.0, causality=O, unit="ft/s", min=0.0, description="Magnitude of the latest correction mu V grad V")
        self.navigator = None
        self._nan_warnings = 0

    def setup(self):
        self.navigator = LmsNavigator.from_parameters(self.parameter_values())
        self._publish()

    def step(self, t, h):
        inputs = (self.range, self.bearing, self.speed, self.heading)
        if any(math.isnan(v) for v in inputs):
            self._nan_warnings += 1
            if self._nan_warnings <= 10 or self._nan_warnings % 1000 == 0:
                names = [n for n, v in zip(("range", "bearing", "speed", "heading"), inputs) if math.isnan(v)]
                self.warn(f"t = {t:.4f} s: NaN input {', '.join(names)}; estimate held (warning {self._nan_warnings})")
            return
        self.navigator.update(self.range, self.bearing, self.speed, self.heading, h)
        self._publish()

    def _publish(self):
        n = self.navigator
        self.x, self.y, self.correction = n.x, n.y, n.correction
        if not math.isnan(n.tip_x):
            self.border_x, self.border_y = n.tip_x, n.tip_y

    def internal_state(self):
        return self.navigator.get_state() if self.navigator else None

    def restore_internal_state(self, state):
        if state is not None:
            self.navigator.set_state(state)
