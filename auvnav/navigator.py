"""The LMS navigator: gradient descent on V^2 at the tip of the sonar vector (Eq. 2.11-2.15,
MAINSQ.m, MAINOPEN.m).

Each ping, with measured speed v_m and heading theta_m::

    pdot  = v_m [cos theta_m, sin theta_m]
    s_hat = p_hat[n-1] + pdot Ts + T s            (estimated tip of the sonar vector)
    c     = -mu V(s_hat) grad V(s_hat) (.) w       (correction)
    p_hat[n] = p_hat[n-1] + Ts (pdot + c)

T s turns the sonar vector (range, bearing in body axes) into inertial axes with theta_m. The
weight w is [1, 1] (MAINOPEN, ``WEIGHT_PLAIN``) or, in the pool (MAINSQ, ``WEIGHT_WALL``),
[sin a, cos a] with a = atan(|dy| / |dx|) between consecutive tips: the wall's orientation, so a
vertical wall corrects x only and a horizontal wall y only. The first return has no previous
tip and makes no correction. A ping with no return (range 0) only dead-reckons.
"""

from __future__ import annotations

import math

from .environment import Environment
from .potential import Potential
from .sonar import POOL, slot_defaults, slots_from_parameters

WEIGHT_PLAIN = 0
WEIGHT_WALL = 1
WEIGHTINGS = (WEIGHT_PLAIN, WEIGHT_WALL)


class LmsNavigator:
    """Position estimate from sonar returns, compass and velocimeter."""

    def __init__(self, potential: Potential, mu: float, weighting: int = WEIGHT_WALL, x0: float = 0.0, y0: float = 0.0):
        if not (math.isfinite(mu) and mu >= 0.0):
            raise ValueError(f"mu must be >= 0, got {mu!r}")
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be 0 (plain) or 1 (wall orientation), got {weighting!r}")
        for name, value in (("x0", x0), ("y0", y0)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        self.potential = potential
        self.mu = float(mu)
        self.weighting = weighting
        self.x, self.y = float(x0), float(y0)
        self.tip_x = self.tip_y = math.nan     # latest estimated border point
        self._prev_tip = None
        self.correction = 0.0                  # |c| of the latest update [ft/s]

    def update(self, rng: float, bearing_deg: float, speed: float, heading_deg: float, dt: float) -> None:
        """One ping: dead-reckon on (speed, heading) and correct toward V = 0 at the sonar tip."""
        h = math.radians(heading_deg)
        vx = speed * math.cos(h)
        vy = speed * math.sin(h)
        cx = cy = 0.0
        if rng > 0.0:
            b = h + math.radians(bearing_deg)
            tx = self.x + vx * dt + rng * math.cos(b)
            ty = self.y + vy * dt + rng * math.sin(b)
            self.tip_x, self.tip_y = tx, ty
            if self.weighting == WEIGHT_WALL:
                prev = self._prev_tip
                self._prev_tip = (tx, ty)
                if prev is None:
                    wx = wy = 0.0
                else:
                    a = math.atan2(abs(ty - prev[1]), abs(tx - prev[0]))
                    wx, wy = math.sin(a), math.cos(a)
            else:
                wx = wy = 1.0
            v, gx, gy = self.potential.value_and_gradient(tx, ty)
            k = -self.mu * v
            cx = k * gx * wx
            cy = k * gy * wy
        self.correction = math.hypot(cx, cy)
        self.x += dt * (vx + cx)
        self.y += dt * (vy + cy)

    def get_state(self) -> dict:
        return {"x": self.x, "y": self.y, "tip": (self.tip_x, self.tip_y), "prev": self._prev_tip, "c": self.correction}

    def set_state(self, state: dict) -> None:
        self.x, self.y = state["x"], state["y"]
        self.tip_x, self.tip_y = state["tip"]
        self._prev_tip = None if state["prev"] is None else tuple(state["prev"])
        self.correction = state["c"]


    @classmethod
    def from_parameters(cls, p: dict) -> "LmsNavigator":
        """From the Navigator FMU's parameter names (docs/interfaces.md); missing names take DEFAULTS."""
        q = {**DEFAULTS, **p}
        env = Environment.from_slots(slots_from_parameters(q, "map"), "map")
        return cls(Potential(env, q["lambda"]), q["mu"], int(q["weighting"]), q["x0"], q["y0"])


#: Defaults of the Navigator FMU's parameters: the pool map and MAINSQ.m's recommended values.
DEFAULTS = {**slot_defaults("map", POOL), "lambda": 50.0, "mu": 5.0, "weighting": WEIGHT_WALL, "x0": 3.5, "y0": 2.5}
