"""The navigation chain run in-process, without FMUs: vehicle -> sonar -> navigator -> smoother
(Fig. 1.2), stepped in the same order and with the same semantics as the co-simulation master's
Gauss-Seidel mode, so the two give the same numbers. The reference for the benchmarks and for
the co-simulation's regression tests. Parameters are FMU-style dicts, component -> {variable:
value}, with the components named as in the systems: vehicle, sonar, navigator, smoother.
"""

from __future__ import annotations


import numpy as np

from .environment import Environment
from .navigator import DEFAULTS as NAVIGATOR_DEFAULTS, LmsNavigator
from .smoother import TrackSmoother
from .sonar import DEFAULTS as SONAR_DEFAULTS, ScanningSonar
from .vehicle import Auv

COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.v", "vehicle.theta", "vehicle.r",
           "vehicle.speed_measured", "vehicle.heading_measured",
           "sonar.range", "sonar.bearing", "navigator.x", "navigator.y",
           "navigator.border_x", "navigator.border_y", "smoother.x", "smoother.y")


def environments(params: dict) -> tuple[Environment | None, Environment | None]:
    """(true world, modeled map) of a run: the sonar's ``world[i]`` and the navigator's ``map[i]``
    slots over their FMUs' defaults; None for slots that do not describe an environment."""

    def env(component, prefix, defaults):
        try:
            return Environment.from_parameters({**defaults, **params.get(component, {})}, prefix)
        except ValueError:
            return None

    return env("sonar", "world", SONAR_DEFAULTS), env("navigator", "map", NAVIGATOR_DEFAULTS)


class NavigationChain:
    """The four blocks, built from FMU-style parameter dicts (component -> name -> value)."""

    def __init__(self, parameters: dict | None = None):
        parameters = parameters or {}
        self.auv = Auv.from_parameters(parameters.get("vehicle", {}))
        self.sonar = ScanningSonar.from_parameters(parameters.get("sonar", {}))
        self.navigator = LmsNavigator.from_parameters(parameters.get("navigator", {}))
        window = int(parameters.get("smoother", {}).get("window", 400))
        self.smoother = TrackSmoother(window, self.navigator.x, self.navigator.y)

    def run(self, stop_time: float, step: float = 0.0225) -> dict[str, np.ndarray]:
        """Step to stop_time; one row per communication point, t = k step."""
        n = int(round(stop_time / step))
        out = np.empty((n + 1, len(COLUMNS)))
        auv, model, sonar, nav, smo = self.auv, self.auv.model, self.sonar, self.navigator, self.smoother
        out[0] = self._row()
        for k in range(n):
            t = k * step
            auv.step(t, step)
            sonar.step(model.x, model.y, model.theta, step)
            nav.update(sonar.range, sonar.bearing, auv.speed_measured, auv.heading_measured, step)
            smo.update(nav.x, nav.y)
            out[k + 1] = (model.x, model.y, model.v, model.theta, model.r, auv.speed_measured,
                          auv.heading_measured, sonar.range, sonar.bearing, nav.x, nav.y,
                          nav.tip_x, nav.tip_y, smo.x, smo.y)
        result = {"time": np.arange(n + 1) * step}
        result.update({c: out[:, i] for i, c in enumerate(COLUMNS)})
        return result

    def _row(self):
        m, a, s, nv, sm = self.auv.model, self.auv, self.sonar, self.navigator, self.smoother
        return (m.x, m.y, m.v, m.theta, m.r, a.speed_measured, a.heading_measured, s.range, s.bearing,
                nv.x, nv.y, nv.tip_x, nv.tip_y, sm.x, sm.y)
