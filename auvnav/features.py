"""Learned features and the chart's ray cast for map learning (auvnav/mapping.py, whose docstring
gives the equations; thesis Ch. VI.C): the chart as flat tuples, the range along a beam to it and
the distance to it, and a learned circle or wall segment with its kept points and refit."""

from __future__ import annotations

import math

import numpy as np

from .environment import KIND_CIRCLE, KIND_SEGMENT, Circle, Environment, Line, Rectangle, Segment, ray_circle
from .fitting import _circular_spread, _sym2_eig, fit_circle, fit_segment

INF = math.inf
#: points kept per learned feature for its refits
FEATURE_POINTS = 160
#: the most features learned at once: the output slots of the learned map (auvnav.mapping)
SLOTS = 8
#: the circle fit's radius prior (r0, s0) ft: the six-inch cylinders and buoys of Ch. III-IV
RADIUS_PRIOR = (0.3, 0.15)
#: plausibility of a learned circle: its centre's sigma at most this (ft) ...
SIGMA_MAX = 0.25
#: ... its points' centroid at most r + this from its centre (ft) ...
CENTROID_SLACK = 0.3
#: ... and its points spread over at least this arc about its centre (rad)
ARC_MIN = math.radians(30.0)

def _chart_casters(environment: Environment):
    """The chart as flat tuples for a fast ray cast and distance: ('l', a, b, c, n), ('s', x1, y1,
    ex, ey, length^2), ('c', cx, cy, r)."""
    out = []
    for p in environment.primitives:
        parts = p.walls() if isinstance(p, Rectangle) else (p,)
        for q in parts:
            if isinstance(q, Line):
                out.append(("l", q.a, q.b, q.c, math.hypot(q.a, q.b)))
            elif isinstance(q, Segment):
                ex, ey = q.x2 - q.x1, q.y2 - q.y1
                out.append(("s", q.x1, q.y1, ex, ey, ex * ex + ey * ey))
            elif isinstance(q, Circle):
                out.append(("c", q.cx, q.cy, q.r))
    return tuple(out)


def _ray_segment(ox, oy, dx, dy, x1, y1, ex, ey):
    den = dx * ey - dy * ex
    if den == 0.0:
        return INF, 0.0
    wx, wy = x1 - ox, y1 - oy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    return (t, u) if (t > 0.0 and 0.0 <= u <= 1.0) else (INF, u)


def chart_ray(casters, ox, oy, dx, dy) -> float:
    """Range along the unit direction (dx, dy) to the first charted surface (inf if none); the
    segment case of :func:`_ray_segment` inlined (it runs on every ping)."""
    best = INF
    for c in casters:
        kind = c[0]
        if kind == "s":
            ex, ey = c[3], c[4]
            den = dx * ey - dy * ex
            if den == 0.0:
                continue
            wx, wy = c[1] - ox, c[2] - oy
            t = (wx * ey - wy * ex) / den
            if 0.0 < t < best:
                u = (wx * dy - wy * dx) / den
                if 0.0 <= u <= 1.0:
                    best = t
            continue
        if kind == "l":
            den = c[1] * dx + c[2] * dy
            t = -(c[1] * ox + c[2] * oy + c[3]) / den if den != 0.0 else INF
            if t <= 0.0:
                t = INF
        else:
            t = ray_circle(ox, oy, dx, dy, c[1], c[2], c[3])
        if t < best:
            best = t
    return best


def _segment_distance(x, y, x1, y1, ex, ey, l2):
    u = ((x - x1) * ex + (y - y1) * ey) / l2
    u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
    return math.hypot(x - x1 - u * ex, y - y1 - u * ey)


def chart_distance(casters, x, y) -> float:
    """Distance from (x, y) to the nearest charted surface."""
    best = INF
    for c in casters:
        if c[0] == "s":
            d = _segment_distance(x, y, c[1], c[2], c[3], c[4], c[5])
        elif c[0] == "l":
            d = abs(c[1] * x + c[2] * y + c[3]) / c[4]
        else:
            d = abs(math.hypot(x - c[1], y - c[2]) - c[3])
        if d < best:
            best = d
    return best


# ------------------------------------------------------------------ learned features

class Feature:
    """A learned circle (kind 3: centre (a, b), radius c) or wall segment (kind 2: (a, b)-(c, d))."""

    def __init__(self, kind: int, params, sigma: float, x, y, ranges, noise: float, first_ping: int, ping: int):
        self.kind = kind
        self.a, self.b, self.c, self.d = (float(v) for v in params)
        self.sigma = float(sigma)
        self.px = [float(v) for v in x[-FEATURE_POINTS:]]      # the kept points: a ring of FEATURE_POINTS
        self.py = [float(v) for v in y[-FEATURE_POINTS:]]
        self.pr = [float(v) for v in ranges[-FEATURE_POINTS:]]
        self.noise = float(noise)
        self.count = len(x)
        self.fitted = len(self.px)      # the kept points the values were fitted on (the latest fit's)
        self.misses = 0
        self.miss_first = -1            # the ping of the first miss in the current run of misses
        self.fresh = 0
        self.first_ping, self.learned_ping = int(first_ping), int(ping)
        self._cache()

    def _cache(self) -> None:
        if self.kind == KIND_SEGMENT:
            self.ex, self.ey = self.c - self.a, self.d - self.b
            self.l2 = self.ex * self.ex + self.ey * self.ey
            n = math.sqrt(self.l2)
            self.nx, self.ny = -self.ey / n, self.ex / n

    def ray(self, ox, oy, dx, dy):
        """(range along the beam, whether the beam crosses the feature centrally)."""
        if self.kind == KIND_CIRCLE:
            if math.hypot(ox - self.a, oy - self.b) <= self.c:
                return INF, False       # the viewpoint inside the learned circle predicts nothing
            t = ray_circle(ox, oy, dx, dy, self.a, self.b, self.c)
            if t == INF:
                return t, False
            off = abs((self.a - ox) * dy - (self.b - oy) * dx)
            return t, off < 0.5 * self.c
        t, u = _ray_segment(ox, oy, dx, dy, self.a, self.b, self.ex, self.ey)
        return t, 0.15 <= u <= 0.85

    def distance(self, x, y) -> float:
        if self.kind == KIND_CIRCLE:
            return abs(math.hypot(x - self.a, y - self.b) - self.c)
        return _segment_distance(x, y, self.a, self.b, self.ex, self.ey, self.l2)

    def signed_distance(self, x, y):
        """(d, nx, ny): signed distance to the surface and its unit gradient."""
        if self.kind == KIND_CIRCLE:
            ux, uy = x - self.a, y - self.b
            rho = math.hypot(ux, uy)
            if rho == 0.0:
                return -self.c, 0.0, 0.0
            return rho - self.c, ux / rho, uy / rho
        return self.nx * (x - self.a) + self.ny * (y - self.b), self.nx, self.ny

    def support(self, x, y, rng) -> None:
        self.count += 1
        self.misses = 0
        self.fresh += 1
        if len(self.px) < FEATURE_POINTS:
            self.px.append(x)
            self.py.append(y)
            self.pr.append(rng)
        else:
            k = self.count % FEATURE_POINTS
            self.px[k], self.py[k], self.pr[k] = x, y, rng

    def refit(self, radius_max: float = INF) -> bool:
        """Refit on the kept points; False if the fit fails or a circle's is not plausible
        (:func:`plausible_circle`): the feature keeps its values. A circle's fit starts from its
        values if they were fitted on at least half the kept points, else afresh (Kasa's start);
        the other start if that fit fails or is not plausible."""
        self.fresh = 0
        if self.kind == KIND_CIRCLE:
            sig = point_sigma(self.pr, self.noise)
            # from its values when they were fitted on half the kept points or more, else afresh
            # (Kasa) first: started at a circle fitted on a few far points, learned off its place,
            # the Huber-weighted fit settles near that start and weights down the newer points
            values = (self.a, self.b, self.c)
            for start in ((values, None) if 2 * self.fitted >= len(self.px) else (None, values)):
                fit = fit_circle(self.px, self.py, start=start, sigma=sig, radius_prior=RADIUS_PRIOR)
                if fit is None:
                    continue
                sigma = _centre_sigma(fit[4])
                if plausible_circle(self.px, self.py, fit[0], fit[1], fit[2], sigma, radius_max):
                    self.a, self.b, self.c = fit[:3]
                    self.sigma = sigma
                    self.fitted = len(self.px)
                    return True
            return False
        fit = fit_segment(self.px, self.py)
        if fit is None:
            return False
        self.a, self.b, self.c, self.d = fit[:4]
        self.sigma = fit[5]
        self.fitted = len(self.px)
        self._cache()
        return True

    def overlaps(self, other: "Feature", link: float) -> bool:
        if self.kind != other.kind:
            return False
        if self.kind == KIND_CIRCLE:
            return math.hypot(self.a - other.a, self.b - other.b) < self.c + other.c + link
        if abs(self.nx * other.ny - self.ny * other.nx) > math.sin(math.radians(15.0)):
            return False
        ends = ((other.a, other.b), (other.c, other.d), (0.5 * (other.a + other.c), 0.5 * (other.b + other.d)))
        return min(self.distance(x, y) for x, y in ends) < link

    def slots(self):
        return (self.kind, self.a, self.b, self.c, self.d if self.kind == KIND_SEGMENT else 0.0,
                self.sigma, self.count)

    def state(self):
        return (self.kind, self.a, self.b, self.c, self.d, self.sigma, list(self.px), list(self.py),
                list(self.pr), self.noise, self.count, self.misses, self.fresh, self.first_ping, self.learned_ping,
                self.miss_first, self.fitted)

    @classmethod
    def from_state(cls, s) -> "Feature":
        f = cls.__new__(cls)
        (f.kind, f.a, f.b, f.c, f.d, f.sigma, px, py, pr, f.noise, f.count, f.misses, f.fresh, f.first_ping,
         f.learned_ping, f.miss_first) = s[:16]
        f.px, f.py, f.pr = [float(v) for v in px], [float(v) for v in py], [float(v) for v in pr]
        f.fitted = int(s[16]) if len(s) > 16 else len(f.px)     # a state from before the field: as fitted on all
        f._cache()
        return f


def plausible_circle(x, y, cx, cy, r, sigma, radius_max) -> bool:
    """A fitted circle that can be a cylinder seen from outside: 0 < r <= radius_max, the centre's
    sigma <= ``SIGMA_MAX``, the points' centroid within r + ``CENTROID_SLACK`` of the centre (the
    points are on its border, not on an arc of a far larger circle through a far centre), and the points spread
    over >= ``ARC_MIN`` about the centre (a shorter arc does not fix a radius)."""
    if not (0.0 < r <= radius_max and sigma <= SIGMA_MAX):
        return False
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if math.hypot(float(x.mean()) - cx, float(y.mean()) - cy) > r + CENTROID_SLACK:
        return False
    return _circular_spread(np.arctan2(y - cy, x - cx)) >= ARC_MIN


def point_sigma(ranges, noise: float):
    """Noise of border points at these ranges: 0.03 ft (bearing, estimate) and noise * range."""
    rs = ranges.tolist() if isinstance(ranges, np.ndarray) else ranges
    return [math.sqrt(0.03 ** 2 + (noise * r) ** 2) for r in rs]


def _centre_sigma(cov) -> float:
    c = np.asarray(cov)[:2, :2]
    lam, _ = _sym2_eig(float(c[0, 0]), 0.5 * float(c[0, 1] + c[1, 0]), float(c[1, 1]))
    return float(math.sqrt(max(lam, 0.0)))
