"""The LMS navigator: gradient descent on V^2 at the tip of the sonar vector (Eq. 2.11-2.15,
App. C.B to C.D).

Each ping, with measured speed v_m and heading theta_m (``MODE_VELOCITY``, Eq. 2.11)::

    s_hat = p_hat[n-1] + v_m [cos theta_m, sin theta_m] Ts + T s     (tip of the sonar vector)
    p_hat[n] = p_hat[n-1] + Ts (v_m [cos theta_m, sin theta_m] - mu V(s_hat) grad V(s_hat) (.) w)

``MODE_ACCELERATION`` (Eq. 2.12) adds a velocity estimate driven by the measured acceleration;
the weight w is ``WEIGHT_PLAIN`` [1, 1], ``WEIGHT_WALL`` (the wall's orientation from
consecutive tips) or ``WEIGHT_SURFACE`` (the nearest modeled surface's); the potential may be
analytic or a table (:class:`auvnav.potential.TablePotential`); ``switch_ping`` > 0 switches to
the late gains (App. C.C's gain schedule). The equations and how we read the listings (the
acceleration mode's tip, the sensor-less mode, the surface weighting): fmus/Navigator/README.md.
"""

from __future__ import annotations

import math

from .environment import KIND_CIRCLE, POOL, Circle, Environment, Line, Rectangle, Segment, slot_defaults
from .frames import bearing_frame
from .mapping import DEFAULTS as LEARN_DEFAULTS, EMPTY_SLOTS, OFF_CHART, MapLearner
from .potential import Potential, TablePotential

WEIGHT_PLAIN = 0
WEIGHT_WALL = 1
WEIGHT_SURFACE = 2
WEIGHTINGS = (WEIGHT_PLAIN, WEIGHT_WALL, WEIGHT_SURFACE)

MODE_VELOCITY = 0
MODE_ACCELERATION = 1
MODES = (MODE_VELOCITY, MODE_ACCELERATION)

_QUARTER = math.sin(math.pi / 4)
_exp, _tanh = math.exp, math.tanh
#: the NaN the arithmetic makes (inf - inf: the default NaN, negative on x86-64), the wall weights
#: of a NaN tip: math.atan2's NaN is math.nan, of the other sign, and which of two NaNs of different
#: sign k * gx * wx keeps is not fixed in CPython 3.11 (the specialized float multiplication, from
#: the ninth call on, keeps the left operand's, the generic one the right operand's), so the sign of
#: an overflowed estimate depended on how many pings the process had run
_ARITHMETIC_NAN = math.inf - math.inf


def _line_distance_and_weight(a: float, b: float, c: float, x: float, y: float):
    """Distance from (x, y) to a x + b y + c = 0 and the weight [sin o, cos o] of its orientation o:
    the line's direction (-b, a) makes o = atan(|a| / |b|), so w = [|a|, |b|] / |(a, b)|."""
    n = math.hypot(a, b)
    return abs(a * x + b * y + c) / n, abs(a) / n, abs(b) / n


def surface_weights(environment: Environment):
    """A function (x, y) -> (wx, wy): the WEIGHT_SURFACE weight of the modeled surface nearest to
    (x, y) (fmus/Navigator/README.md: how we read App. C.D)."""
    lines = []      # (a, b, c) of every straight surface
    circles = []
    for p in environment.primitives:
        if isinstance(p, Line):
            lines.append((p.a, p.b, p.c))
        elif isinstance(p, Segment):
            nx, ny = p.normal
            lines.append((nx, ny, -(nx * p.x1 + ny * p.y1)))
        elif isinstance(p, Rectangle):
            lines.extend(((1.0, 0.0, -p.x1), (1.0, 0.0, -p.x2), (0.0, 1.0, -p.y1), (0.0, 1.0, -p.y2)))
        elif isinstance(p, Circle):
            circles.append((p.cx, p.cy, p.r))

    def weights(x: float, y: float):
        best, wx, wy = math.inf, 1.0, 1.0
        for a, b, c in lines:
            d, sx, sy = _line_distance_and_weight(a, b, c, x, y)
            if d < best:
                best, wx, wy = d, sx, sy
        for cx, cy, r in circles:
            d = abs(math.hypot(x - cx, y - cy) - r)
            if d < best:
                best, wx, wy = d, _QUARTER, _QUARTER
        return wx, wy

    return weights


class LmsNavigator:
    """Position estimate from sonar returns, compass and velocimeter (or accelerometer)."""

    def __init__(self, potential, mu: float, weighting: int = WEIGHT_WALL, x0: float = 0.0, y0: float = 0.0,
                 mode: int = MODE_VELOCITY, mu2: float = 10.0, vx0: float = 0.0, vy0: float = 0.0,
                 switch_ping: int = 0, potential_late=None, mu_late: float | None = None,
                 learner: MapLearner | None = None):
        if int(switch_ping) != switch_ping or switch_ping < 0:
            raise ValueError(f"switch_ping must be a whole number >= 0, got {switch_ping!r}")
        if switch_ping and (potential_late is None or mu_late is None):
            raise ValueError("switch_ping > 0 needs the late potential (lambda_late) and mu_late")
        for name, value in (("mu", mu), ("mu2", mu2)) + ((("mu_late", mu_late),) if switch_ping else ()):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be >= 0, got {value!r}")
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be 0 (plain), 1 (wall orientation) or 2 (surface orientation), got {weighting!r}")
        if mode not in MODES:
            raise ValueError(f"mode must be 0 (velocity measured) or 1 (acceleration measured), got {mode!r}")
        for name, value in (("x0", x0), ("y0", y0), ("vx0", vx0), ("vy0", vy0)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        self.potential = potential
        self.mu = float(mu)
        self.mu2 = float(mu2)
        self.weighting = weighting
        self.mode = mode
        self._surface_weights = surface_weights(potential.environment) if weighting == WEIGHT_SURFACE else None
        self.x, self.y = float(x0), float(y0)
        self.vx, self.vy = float(vx0), float(vy0)   # velocity estimate (mode 1) / measured velocity (mode 0)
        self.tip_x = self.tip_y = math.nan     # latest estimated border point
        self._prev_tip = None
        self.correction = 0.0                  # |c| of the latest update [ft/s]
        self.switch_ping = int(switch_ping)
        self._early = (potential, self.mu)
        self._late = (potential_late, float(mu_late)) if switch_ping else None
        self.pings = 0                         # updates so far
        self.learner = learner                 # map learning (auvnav.mapping), None: off
        self.inertial_bearing = False          # bearing_frame 1: the bearing is inertial (fmus/Navigator/README.md)

    def update(self, rng: float, bearing_deg: float, speed: float, heading_deg: float, dt: float,
               acceleration: float = 0.0, acceleration_lateral: float = 0.0) -> None:
        """One ping: dead-reckon (on the measured velocity, or the velocity estimate in mode 1) and
        correct toward V = 0 at the sonar tip."""
        self.pings += 1
        if self.pings == self.switch_ping + 1 and self._late is not None:
            self.potential, self.mu = self._late
        h = math.radians(heading_deg)
        ch, sh = math.cos(h), math.sin(h)
        if self.mode == MODE_VELOCITY:
            vx = speed * ch
            vy = speed * sh
        else:
            vx, vy = self.vx, self.vy
        cx = cy = 0.0
        if rng > 0.0:
            b = math.radians(bearing_deg) if self.inertial_bearing else h + math.radians(bearing_deg)
            cb, sb = math.cos(b), math.sin(b)
            ox, oy = self.x + vx * dt, self.y + vy * dt     # the ping's dead-reckoned viewpoint
            tx = ox + rng * cb
            ty = oy + rng * sb
            self.tip_x, self.tip_y = tx, ty
            if self.weighting == WEIGHT_WALL:
                prev = self._prev_tip
                self._prev_tip = (tx, ty)
                if prev is None:
                    wx = wy = 0.0
                else:
                    a = math.atan2(abs(ty - prev[1]), abs(tx - prev[0]))
                    if a != a:      # a NaN tip (an overflowed estimate): see _ARITHMETIC_NAN
                        wx = wy = _ARITHMETIC_NAN
                    else:
                        wx, wy = math.sin(a), math.cos(a)
            elif self.weighting == WEIGHT_SURFACE:
                wx, wy = self._surface_weights(tx, ty)
            else:
                wx = wy = 1.0
            learner = self.learner
            if learner is not None:
                cx, cy, c2x, c2y = self._learning(learner, b, rng, tx, ty, ox, oy, cb, sb, wx, wy)
            else:
                v, gx, gy = self.potential.value_and_gradient(tx, ty)
                if self.mode == MODE_ACCELERATION:
                    k2 = -self.mu2 * v
                    c2x, c2y = k2 * gx * wx, k2 * gy * wy
                k = -self.mu * v
                cx = k * gx * wx
                cy = k * gy * wy
        if self.mode == MODE_ACCELERATION:
            if rng <= 0.0:
                c2x = c2y = 0.0
            ax = acceleration * ch - acceleration_lateral * sh
            ay = acceleration * sh + acceleration_lateral * ch
            vx = self.vx = vx + dt * (ax + c2x)
            vy = self.vy = vy + dt * (ay + c2y)
        else:
            self.vx, self.vy = vx, vy
        self.correction = math.hypot(cx, cy)
        self.x += dt * (vx + cx)
        self.y += dt * (vy + cy)

    def _learning(self, learner, b, rng, tx, ty, ox, oy, cb, sb, wx: float, wy: float):
        """(cx, cy, c2x, c2y) of a ping with a return, map learning on: the chart's V and grad V at
        the tip (with learned features, B once for them and the product's: Potential's squash
        inlined, the same operations), the learner's observe, then the correction it calls for
        (auvnav.mapping): none off the chart; the product map's with learned circles (a ping a
        learned circle explains with the surface weights [sin 45 deg, sin 45 deg]); a learned
        segment's (or a circle's before its normalization) local correction; else the chart's."""
        pot = self.potential
        if learner.features and type(pot) is Potential:
            bb = pot.environment.describing(tx, ty)
            lam = pot.lam
            z = bb[0] / lam
            e = _exp(-abs(z))
            g = 2.0 * e / ((1.0 + e) * (1.0 + e)) / lam
            v, gx, gy = _tanh(0.5 * z), g * bb[1], g * bb[2]
        else:
            bb = None
            v, gx, gy = pot.value_and_gradient(tx, ty)
        j = learner.observe(self.pings, ox, oy, b, rng, tx, ty, v, gx, gy, cb, sb)
        if j == OFF_CHART:      # off the chart, nothing to correct on (auvnav.mapping)
            return 0.0, 0.0, 0.0, 0.0
        feats = learner.features
        if not feats:
            pass                # nothing learned: the chart's correction (no factors)
        elif j < 0 or feats[j].kind == KIND_CIRCLE:
            # learner.factors(), its stamp checked here first
            factors = (learner._factors[1] if learner._fsv == learner._fver and learner._fsn == len(feats)
                       else learner.factors())
            if factors:
                if j >= 0 and self.weighting == WEIGHT_SURFACE:
                    wx = wy = _QUARTER
                z, zx, zy = bb if bb is not None else pot.environment.describing(tx, ty)
                for fa, fb, r2, s2 in factors:      # the product rule
                    ex, ey = tx - fa, ty - fb
                    f = (ex * ex + ey * ey - r2) / s2
                    z2 = z * 2.0            # z * 2.0 * ex / s2 is (z * 2.0) * ex / s2: the same products
                    zx = zx * f + z2 * ex / s2
                    zy = zy * f + z2 * ey / s2
                    z = z * f
                lam = pot.lam
                z /= lam
                e = _exp(-abs(z))
                g = 2.0 * e / ((1.0 + e) * (1.0 + e)) / lam
                v, gx, gy = _tanh(0.5 * z), g * zx, g * zy
            elif j >= 0:
                return self._local(learner, j, tx, ty)
        else:
            return self._local(learner, j, tx, ty)
        k = -self.mu * v
        if self.mode == MODE_ACCELERATION:
            k2 = -self.mu2 * v
            return k * gx * wx, k * gy * wy, k2 * gx * wx, k2 * gy * wy
        return k * gx * wx, k * gy * wy, 0.0, 0.0

    def _local(self, learner, j: int, tx: float, ty: float):
        """(cx, cy, c2x, c2y): learned feature j's local correction (a segment's, or a circle's
        before its normalization is known: auvnav.mapping)."""
        cx, cy = learner.correction(j, tx, ty, self.mu)
        c2x, c2y = learner.correction(j, tx, ty, self.mu2) if self.mode == MODE_ACCELERATION else (0.0, 0.0)
        return cx, cy, c2x, c2y

    @property
    def learned_slots(self) -> tuple:
        """learned_count, then kind, a, b, c, d, sigma, count of learned slots 1..8 (auvnav.mapping)."""
        return EMPTY_SLOTS if self.learner is None else self.learner.slots

    def get_state(self) -> dict:
        state = {"x": self.x, "y": self.y, "v": (self.vx, self.vy), "tip": (self.tip_x, self.tip_y),
                 "prev": self._prev_tip, "c": self.correction, "pings": self.pings}
        if self.learner is not None:
            state["learn"] = self.learner.get_state()
        return state

    def set_state(self, state: dict) -> None:
        self.x, self.y = state["x"], state["y"]
        self.vx, self.vy = state["v"]
        self.tip_x, self.tip_y = state["tip"]
        self._prev_tip = None if state["prev"] is None else tuple(state["prev"])
        self.correction = state["c"]
        self.pings = int(state.get("pings", 0))
        if self.learner is not None and "learn" in state:
            self.learner.set_state(state["learn"])
        late = self._late is not None and self.pings > self.switch_ping
        self.potential, self.mu = self._late if late else self._early

    @classmethod
    def from_parameters(cls, p: dict) -> "LmsNavigator":
        """From the Navigator FMU's parameter names (docs/interfaces.md); missing names take DEFAULTS."""
        q = {**DEFAULTS, **p}
        env = Environment.from_parameters(q, "map")

        def potential_of(lam):
            pot = Potential(env, lam)
            if q["table"]:
                pot = TablePotential.for_map(pot, q["table_step"], q["table_margin"], points=((q["x0"], q["y0"]),))
            return pot

        switch = q["switch_ping"]
        if int(switch) != switch or switch < 0:
            raise ValueError(f"switch_ping must be a whole number >= 0, got {switch!r}")
        late = potential_of(q["lambda_late"]) if switch else None
        learner = None
        if q["learn_map"]:
            learner = MapLearner(env, **{k: q[f"learn_{k}"] for k in LEARN_DEFAULTS})
        nav = cls(potential_of(q["lambda"]), q["mu"], int(q["weighting"]), q["x0"], q["y0"], int(q["mode"]),
                  q["mu2"], q["vx0"], q["vy0"], int(switch), late, q["mu_late"] if switch else None, learner)
        nav.inertial_bearing = bearing_frame(q["bearing_frame"])
        return nav


#: Defaults of the Navigator FMU's parameters: the pool map and App. C.C's recommended values;
#: mu2 and the zero initial velocity estimate of App. C.B; App. C.D's 0.1 ft table step; no gain
#: schedule (App. C.C's late gains 4000 / 400, used only with switch_ping > 0).
DEFAULTS = {**slot_defaults("map", POOL), "lambda": 50.0, "mu": 5.0, "weighting": WEIGHT_WALL, "x0": 3.5, "y0": 2.5,
            "mode": MODE_VELOCITY, "mu2": 10.0, "vx0": 0.0, "vy0": 0.0,
            "table": False, "table_step": 0.1, "table_margin": 5.0,
            "switch_ping": 0, "lambda_late": 4000.0, "mu_late": 400.0, "bearing_frame": 0,
            "learn_map": False, **{f"learn_{k}": v for k, v in LEARN_DEFAULTS.items()}}
