"""Map learning for the LMS navigator: uncharted surfaces learned from the returns the map cannot
explain (thesis Ch. VI.C, "real-time updating of the environment map"; Ch. III.D.1's uncharted
obstacles; a learned marker is a navigation reference as the charted one of Fig. 3.10-3.11).

Per ping with a return (range rho along the inertial bearing b, from the dead-reckoned position o
of the ping, estimated border point s_hat = o + rho [cos b, sin b], Eq. 2.8-2.11):

1. The chart. The gate is g(rho) = ``gate`` + ``gate_range`` rho (the range noise is
   proportional to the range). A border point within g of a charted surface, by the chart's own
   first-order distance |z| / |grad z| (z = B / lambda = 2 atanh V, |grad z| = 2 |grad V| /
   (1 - V^2), from the V and grad V the LMS update computes anyway), is *explained by the chart*.
2. Prediction, for the others: rho_M = the range along the beam to the charted map (a ray cast
   against its primitives), rho_L = the range to the first learned feature. A return within g of
   rho_L (rho_L < rho_M) is *explained by that feature*: it supports it (count + 1, its point
   refines the fit every ``REFIT_EVERY`` points) and, if the beam meets the feature centrally
   (within half the radius of a circle's centre line, the middle 70 % of a segment), the
   navigator corrects on it (below). A beam that crosses a learned feature centrally and comes
   back longer than rho_L + g is a miss; ``retire`` misses in a row retire the feature once they
   span two sightings, the first and the latest more than half a scan apart (one sweep of the beam
   past a feature learned a little off its place passes beside the true object on many pings in
   a row; a return that supports the feature ends the run). No return at all is not a miss: the
   feature may be nearer than the sonar's minimum range.
3. A return is *unexplained* when rho < rho_M - g (or no charted surface is predicted) and s_hat
   is farther than g from every charted surface and every learned feature; its border point and
   viewpoint o go into a ring buffer of ``buffer`` points (older than ``memory`` scans: dropped),
   from the ``warmup``-th scan on (before it the estimate has not converged), or earlier once
   the chart says the estimate has settled: over the latest ``SETTLE_WINDOW`` returns the mean
   of (d / sigma)^2 (d the chart distance of step 1, ``SETTLE_CAP`` for a return the chart does
   not explain) is <= ``SETTLE_CHI2`` and their surface normals span both axes (the smaller
   eigenvalue of their mean n n^T >= ``SETTLE_SPAN``). So the first scan's evidence is kept
   once the estimate has converged (about 2 s in the pool, Ch. III), not only after it.
4. Every ``CLUSTER_EVERY`` pings with new evidence the buffer is clustered (single linkage,
   ``link``). A cluster is promoted when it has >= ``min_points`` points from >= ``min_scans``
   sightings (a sighting ends after half a scan, ``scan_pings`` / 2 pings, without a point) seen
   over >= ``spread`` deg of viewpoint bearings. It becomes
   - a circle (cylinder, buoy): Kasa's algebraic fit  x^2 + y^2 = A x + B y + C, then a geometric
     Gauss-Newton refinement of e_i = |p_i - c| - r with Huber weights (k = 1.345 sigma, sigma
     the residuals' MAD scale; each residual weighted by 1 / sigma_i^2, with the point's expected
     noise sigma_i^2 = (0.03 ft)^2 + (``gate_range`` / 3 rho_i)^2) and one more residual
     (r - r0) / s0, the radius prior ``RADIUS_PRIOR`` (features.py: the six-inch cylinders and
     buoys of Ch. III-IV; a short arc fixes the centre's direction, not the radius). Accepted if
     1.4826 median |e_i| / sigma_i <= ``fit_tol``, the centre lies beyond the points as seen from
     the viewpoints by at most r + ``gate``, and the circle is *plausible*
     (features.plausible_circle: 0 < r <= ``radius_max``, centre sigma <= ``SIGMA_MAX``, the
     points' centroid within r + ``CENTROID_SLACK`` of the centre, the points over >= ``ARC_MIN``
     of arc about it; a refit that is not plausible keeps the feature as it was; a refit starts
     from the circle's values if they were fitted on at least half its kept points, else afresh
     from Kasa's fit, Feature.refit). A cluster whose fit is a blob (its centre among the points, not beyond them: range noise comparable to the
     radius) gets the centre of the points pushed r0 on along their beams instead;
   - else a wall segment: total least squares line (the principal axis of the points), extent
     the points' projections, accepted if the scale of e_i / sigma_i <= ``fit_tol`` and it is at
     least 4 ``link`` long (a shorter cluster is a small object's, left to a later circle fit).
   Uncertainty: the fit's covariance s^2 (J^T W J)^-1; sigma = sqrt of the largest eigenvalue of
   the centre's 2 x 2 block (circle), sqrt(s^2 / n + var(angle) (L / 2)^2) (segment).
   A feature within g(0) of a charted surface is not learned; one overlapping a learned feature of
   its kind merges into it (points pooled, refitted).

Correction on a learned feature (no retuning of lambda or mu). A learned circle is a marker as a
charted one is (Fig. 3.9-3.11): it enters the product map as a factor,

    B' = B prod_f P_f,   P_f = ((x - a)^2 + (y - b)^2 - r^2) / s2_f,   V' = F(B' / lambda)

and every return the chart or a circle explains is corrected by -mu V' grad V' (.) w (Eq. 2.11),
w the navigator's weighting (with surface weighting, a return off the learned circle takes a
circle's [1, 1] / sqrt 2). Unnormalized (s2 = 1), the factor would multiply every charted
wall's slope by its value there (tens of ft^2: the charted pool-unmodeled at lambda 50 diverges),
so s2_f is the mean of |(x - a)^2 + (y - b)^2 - r^2| over the latest ``TIPS`` border points the
chart explains (step 1; computed once ``K_WINDOW`` are in, again when the circle is refitted):
over the returns that set the navigator's corrections the factor averages 1, and lambda and mu
stay the chart's. What the factor buys is mostly not its own returns (at the buoy of the harbour
the product's slope is small) but the shape it gives the walls' potential, weaker near the
marker and stronger away from it, as the charted map has it: the charted harbour (lambda 20000,
its buoy a factor) navigates as well with the buoy left out of the true world. A learned wall
segment enters *locally* (an unbounded line's factor would cut the map beyond its ends):

    V_f = F(k d),   c = -mu V_f dV_f/dd n = -mu F(k d) F'(k d) k n        (w = [1, 1])

d the border point's signed normal distance, n the segment's normal; k the slope |grad (B /
lambda)| of the charted map at its own surfaces, measured on the pings the chart explains (step
1: k_n = 2 |grad V| / (1 - V^2)), averaged as k <- k + (k_n - k) / min(n, ``K_WINDOW``). A learned
circle corrects the same way, d = rho - rho_L along the beam (n the beam's direction), until its
s2 is known. A return off the chart gets no correction (observe answers ``OFF_CHART``): one a
learned feature explains off-centre, and, after the warmup, one kept as evidence (the chart's
correction of a return off an uncharted object near a wall, Fig. 3.8, is an erroneous one). A
return the chart explains is first tried against the learned circles the beam meets; one with a
smaller range residual than the chart's distance takes it. Nothing learned: every ping gets the
product map's correction exactly as without learning.
"""

from __future__ import annotations

import math
from array import array

import numpy as np

from .environment import KIND_CIRCLE, KIND_EMPTY, Environment
from .features import (INF, SLOTS, Feature, _chart_casters, chart_distance, chart_ray, point_sigma)
from .fitting import fit_circle, fit_segment
from .learned import K_WINDOW, TIPS, circle_factors, local_correction
from .promotion import cluster, merge

__all__ = ["MapLearner", "Feature", "PARAMETERS", "DEFAULTS", "SLOTS", "EMPTY_SLOTS", "fit_circle", "fit_segment",
           "chart_ray", "chart_distance", "point_sigma"]

_sqrt, _atanh = math.sqrt, math.atanh
#: observe's answer for a return off the chart that no learned feature corrects on: no correction
OFF_CHART = -2
#: cluster the evidence at most this often (pings)
CLUSTER_EVERY = 40
#: refit a feature after this many new supporting points
REFIT_EVERY = 32
#: the estimate has settled when the running mean, over this many returns the chart explains, ...
SETTLE_WINDOW = 100
#: ... of their squared chart distance in units of the range noise is at most this
SETTLE_CHI2 = 4.0
#: (the value a return the chart does not explain counts as: 4 sigma)
SETTLE_CAP = 16.0
#: ... and the smaller eigenvalue of the mean n n^T of their surface normals is at least this
SETTLE_SPAN = 0.1

#: learning parameters: name -> (default, unit, min, max, description)
PARAMETERS = {
    "gate": (0.3, "ft", 0.0, 10.0, "Fixed part of the gate g = gate + gate_range * range: a return within g of a "
             "predicted surface is explained by it"),
    "gate_range": (0.07, "1", 0.0, 1.0, "Range-proportional part of the gate (3 x the sonar's 2.25 % range noise)"),
    "buffer": (256, None, 16, 4096, "Evidence buffer: how many unexplained border points are kept"),
    "memory": (4, None, 1, 1000, "Evidence older than this many scans is dropped"),
    "link": (0.5, "ft", 0.01, 10.0, "Clustering: points closer than this are in one cluster"),
    "min_points": (8, None, 3, 4096, "Points a cluster needs to become a feature"),
    "min_scans": (2, None, 1, 100, "Sightings a cluster needs (a sighting ends after half a scan without a point)"),
    "spread": (10.0, "deg", 0.0, 360.0, "Spread of viewpoint bearings a cluster needs"),
    "scan_pings": (400, None, 1, 100000, "Pings per sonar scan (0.9 deg per ping: 400)"),
    "radius_max": (1.5, "ft", 0.01, 100.0, "Largest radius learned as a circle; beyond it the cluster is fitted as a wall segment"),
    "fit_tol": (2.0, "1", 0.1, 100.0, "Largest robust scale of an accepted fit's residuals, in units of the points' "
                "expected noise (sqrt(0.03^2 + (gate_range / 3 x range)^2) ft)"),
    "warmup": (1, None, 0, 1000, "Scans after which evidence is kept at the latest (earlier once the chart's "
               "returns say the estimate has settled): the estimate converges within about one scan (Ch. III), and "
               "evidence registered by an unconverged estimate would be learned off its place"),
    "retire": (20, None, 1, 100000, "Misses in a row (beam crosses the feature centrally, return long) that retire "
               "it, once they span two sightings (more than half a scan) without a supporting return"),
}
DEFAULTS = {k: v[0] for k, v in PARAMETERS.items()}
SLOT_FIELDS = ("kind", "a", "b", "c", "d", "sigma", "count")


EMPTY_SLOTS = (0,) + (KIND_EMPTY, 0.0, 0.0, 0.0, 0.0, 0.0, 0) * SLOTS


def _circle_table(features) -> list:
    """(a, b, r, r^2, r / 2, None) per learned circle, (0, 0, 0, 0, 0, the feature) per segment, in
    the features' order: MapLearner.observe's test of the returns the chart explains."""
    return [(f.a, f.b, f.c, f.c * f.c, 0.5 * f.c, None) if f.kind == KIND_CIRCLE else (0.0, 0.0, 0.0, 0.0, 0.0, f)
            for f in features]


class MapLearner:
    """The evidence buffer, its clustering and the learned features (module docstring)."""

    def __init__(self, chart: Environment, **params):
        q = {**DEFAULTS, **params}
        for name, (_, _, lo, hi, _) in PARAMETERS.items():
            v = q[name]
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"learn_{name} must be in [{lo}, {hi}], got {v!r}")
            if isinstance(DEFAULTS[name], int) and int(v) != v:
                raise ValueError(f"learn_{name} must be a whole number, got {v!r}")
        self.gate, self.gate_range = float(q["gate"]), float(q["gate_range"])
        self.link, self.radius_max, self.fit_tol = float(q["link"]), float(q["radius_max"]), float(q["fit_tol"])
        self.spread = math.radians(float(q["spread"]))
        self.min_points, self.min_scans = int(q["min_points"]), int(q["min_scans"])
        self.scan_pings, self.memory, self.retire = int(q["scan_pings"]), int(q["memory"]), int(q["retire"])
        self.warmup = int(q["warmup"]) * self.scan_pings
        self.casters = _chart_casters(chart)
        n = int(q["buffer"])
        self.ev = np.zeros((n, 5))          # x, y, viewpoint x, viewpoint y, ping
        self.ev_ping = np.full(n, -1)       # -1: empty slot
        self.ev_next = 0
        self.new_evidence = 0
        self.last_cluster = 0
        self.tried = -1                     # the ping of the latest clustering
        self.features: list[Feature] = []
        self.k = 0.0                        # the chart's slope |grad B| / lambda at its surfaces
        self.k_n = 0
        # the latest border points the chart explains (a ring; arrays of doubles: numpy reads them without a copy)
        self.tips_x, self.tips_y = array("d", bytes(8 * TIPS)), array("d", bytes(8 * TIPS))
        self.tips_n = 0
        self._factors = None                # the learned circles' product factors, cached (factors())
        self._fver = 0                      # bumped whenever the features change (_publish)
        self._fstamp = None
        self._fsv = self._fsn = -1          # the stamp's two parts, for factors()' quick check
        self._circles, self._cver, self._cn = [], -1, 0     # observe's learned circles (_circle_table), at _fver
        self.settle, self.settle_n, self.settled = 0.0, 0, 0         # the estimate's settling: its ping, 0 not yet
        self.settle_nn = (0.0, 0.0, 0.0)
        self.retired = 0
        self._beam = (0.0, 0.0, 0.0)
        self._slots = EMPTY_SLOTS
        self._dirty = False

    # -------------------------------------------------------------- per ping
    def observe(self, ping: int, ox, oy, bearing, rng, tx, ty, v=0.0, gx=0.0, gy=0.0, dx=None, dy=None) -> int:
        """One ping with a return (module docstring, steps 1-4): the index of the learned feature
        that explains it and that the beam meets centrally (the navigator corrects on it), else
        -1. v, gx, gy: the chart's V and grad V at the border point; dx, dy: cos and sin of the
        bearing, if the caller has them.

        Fast path first: the chart's first-order distance |z| / |grad z| (z = B / lambda = 2 atanh V,
        |grad z| = 2 |grad V| / (1 - V^2)) within the gate: explained by the chart, |grad z| a
        sample of k; unless a learned circle the beam meets explains it better (Fig. 3.8: the
        object's return, not the wall's; a feature crossed centrally before the return is a miss)."""
        g = self.gate + self.gate_range * rng
        if dx is None:
            dx, dy = math.cos(bearing), math.sin(bearing)
        den = 1.0 - v * v
        if den > 1e-12:
            slope = 2.0 * _sqrt(gx * gx + gy * gy) / den
            zd = abs(2.0 * _atanh(v))
            if slope > 0.0 and zd <= g * slope:
                feats = self.features
                if feats:
                    if self._cver != self._fver or self._cn != len(feats):
                        self._circles, self._cver, self._cn = _circle_table(feats), self._fver, len(feats)
                    chart_d = zd / slope
                    for j, (a, b, r, r2, hr, seg) in enumerate(self._circles):
                        if seg is None:
                            wx = a - ox
                            wy = b - oy
                            tp = wx * dx + wy * dy
                            if tp <= 0.0:
                                continue
                            off = wx * dy - wy * dx
                            if off >= r or -off >= r:
                                continue
                            c = wx * wx + wy * wy - r2
                            if c <= 0.0:
                                continue        # the viewpoint inside the learned circle predicts nothing
                            t = rng - (tp - _sqrt(tp * tp - c))
                            if t <= g and -t <= g and t < chart_d and -t < chart_d:
                                return self._observe_unexplained(ping, ox, oy, dx, dy, rng, tx, ty, g)
                            central = off < hr and -off < hr
                        else:
                            t, central = seg.ray(ox, oy, dx, dy)
                        if central and rng > t + g:
                            self._miss(j, ping)
                            break
                if not self.settled:
                    self._settle(ping, (zd / slope) ** 2 / (0.0009 + (self.gate_range / 3.0 * rng) ** 2), gx, gy)
                n = self.k_n + 1
                self.k_n = self.tips_n = n
                k = self.k
                self.k = k + (slope - k) / (n if n < K_WINDOW else K_WINDOW)
                i = n % TIPS
                self.tips_x[i] = tx
                self.tips_y[i] = ty
                return -1
        if not self.settled:
            self._settle(ping, SETTLE_CAP, 0.0, 0.0)
        return self._observe_unexplained(ping, ox, oy, dx, dy, rng, tx, ty, g)

    def _observe_unexplained(self, ping, ox, oy, dx, dy, rng, tx, ty, g) -> int:
        """A return the chart's neighbourhood does not explain: a learned feature, a miss, evidence."""
        t_m = chart_ray(self.casters, ox, oy, dx, dy)
        best_t, best_j, central = INF, -1, False
        for j, f in enumerate(self.features):
            t, c = f.ray(ox, oy, dx, dy)
            if t < best_t:
                best_t, best_j, central = t, j, c
        explained = correct = -1
        if best_j >= 0 and best_t < t_m:
            if abs(rng - best_t) <= g:
                explained = best_j
                correct = best_j if central else OFF_CHART
                self._beam = (rng - best_t, dx, dy)
            elif rng > best_t + g and central:
                self._miss(best_j, ping)
        if explained < 0 and rng < t_m - g:
            near = [(f.distance(tx, ty), j) for j, f in enumerate(self.features)]
            d, j = min(near) if near else (INF, -1)
            if d <= g:
                explained, correct = j, OFF_CHART
            elif (self.settled or ping > self.warmup) and chart_distance(self.casters, tx, ty) > g:
                self._add_evidence(ping, tx, ty, ox, oy)
                correct = OFF_CHART
        if explained >= 0:
            f = self.features[explained]
            f.support(tx, ty, rng)
            self._dirty = True
            if f.fresh >= REFIT_EVERY:
                f.refit(self.radius_max)
                self._merge()
                if correct >= 0:
                    correct = self.features.index(f) if f in self.features else OFF_CHART
        if self.new_evidence and ping - self.last_cluster >= CLUSTER_EVERY:
            self.cluster(ping)
        return correct

    def _settle(self, ping: int, chi2: float, gx: float, gy: float) -> None:
        """One return's squared chart distance in units of its noise (sigma^2 = (0.03 ft)^2 +
        (gate_range / 3 x range)^2; ``SETTLE_CAP`` for a return the chart does not explain) and
        its surface normal n = grad V / |grad V| (none for that return) into running means over
        ``SETTLE_WINDOW`` returns. The estimate has settled, and evidence is kept from then on
        (before the warmup ends), when the mean chi2 is at most ``SETTLE_CHI2`` and the mean of
        n n^T has its smaller eigenvalue >= ``SETTLE_SPAN``: the chart's returns fix both
        directions of the position (one wall's returns say nothing about the other)."""
        n = self.settle_n + 1
        self.settle_n = n
        a = 1.0 / (n if n < SETTLE_WINDOW else SETTLE_WINDOW)
        g2 = gx * gx + gy * gy
        nxx, nxy = (gx * gx / g2, gx * gy / g2) if g2 > 0.0 else (0.0, 0.0)
        nyy = 1.0 - nxx if g2 > 0.0 else 0.0
        self.settle += (chi2 - self.settle) * a
        sxx, sxy, syy = self.settle_nn
        sxx, sxy, syy = sxx + (nxx - sxx) * a, sxy + (nxy - sxy) * a, syy + (nyy - syy) * a
        self.settle_nn = (sxx, sxy, syy)
        if n >= SETTLE_WINDOW and self.settle <= SETTLE_CHI2:
            small = 0.5 * (sxx + syy) - math.hypot(0.5 * (sxx - syy), sxy)
            if small >= SETTLE_SPAN:
                self.settled = ping

    def _miss(self, j: int, ping: int) -> None:
        """A miss on feature j. It retires the feature only after ``retire`` misses in a row that
        span two sightings (the first and the latest more than half a scan apart): the misses of
        one sweep of the beam past a feature learned a little off its place or too large (its
        beams pass beside the true object while others still hit it, and those support it and
        end the run) are not evidence that nothing is there; a whole scan without support is."""
        f = self.features[j]
        if f.misses == 0:
            f.miss_first = ping
        f.misses += 1
        if f.misses >= self.retire and ping - f.miss_first > self.scan_pings // 2:
            del self.features[j]
            self.retired += 1
            self._publish()

    def _add_evidence(self, ping, x, y, ox, oy) -> None:
        i = self.ev_next
        self.ev[i] = (x, y, ox, oy, ping)
        self.ev_ping[i] = ping
        self.ev_next = (i + 1) % len(self.ev_ping)
        self.new_evidence += 1

    def correction(self, j: int, x, y, mu: float):
        """(cx, cy): the local correction on learned feature j at the border point (x, y) of the
        latest :meth:`observe` (:func:`auvnav.learned.local_correction`)."""
        return local_correction(self, j, x, y, mu)

    def cluster(self, ping: int) -> None:
        """Cluster the recent evidence and promote the clusters that qualify (:func:`auvnav.promotion.cluster`)."""
        cluster(self, ping)

    def _merge(self) -> None:
        merge(self)

    def factors(self) -> list:
        """The learned circles as factors of the product map (:func:`auvnav.learned.circle_factors`;
        its stamp checked here first: nothing changed, the cached factors)."""
        if self._fsv == self._fver and self._fsn == len(self.features):
            return self._factors[1]
        return circle_factors(self)

    def _publish(self) -> None:
        self._dirty = True
        self._fver += 1

    @property
    def tips(self) -> list:
        """The ring of the latest border points the chart explains, as (x, y)."""
        return list(zip(self.tips_x, self.tips_y))

    @property
    def slots(self) -> tuple:
        """The output slots: (count, then kind, a, b, c, d, sigma, count per slot 1..8)."""
        if self._dirty:
            out = [min(len(self.features), SLOTS)]
            for f in self.features[:SLOTS]:
                out.extend(f.slots())
            out.extend((KIND_EMPTY, 0.0, 0.0, 0.0, 0.0, 0.0, 0) * (SLOTS - min(len(self.features), SLOTS)))
            self._slots = tuple(out)
            self._dirty = False
        return self._slots

    # -------------------------------------------------------------- FMU state
    def get_state(self) -> dict:
        return {"ev": self.ev.copy(), "ev_ping": self.ev_ping.copy(), "ev_next": self.ev_next,
                "new": self.new_evidence, "last": self.last_cluster, "tried": self.tried, "k": self.k, "k_n": self.k_n,
                "settle": (self.settle, self.settle_n, self.settled, *self.settle_nn),
                "retired": self.retired, "features": [f.state() for f in self.features],
                "tips": list(self.tips), "tips_n": self.tips_n}

    def set_state(self, s: dict) -> None:
        self.ev, self.ev_ping = np.array(s["ev"], dtype=float), np.array(s["ev_ping"])
        self.ev_next, self.new_evidence, self.last_cluster = int(s["ev_next"]), int(s["new"]), int(s["last"])
        self.tried = int(s["tried"])
        self.k, self.k_n, self.retired = float(s["k"]), int(s["k_n"]), int(s["retired"])
        settle = s.get("settle", (0.0, 0, 0, 0.0, 0.0, 0.0))
        self.settle, self.settle_n, self.settled = float(settle[0]), int(settle[1]), int(settle[2])
        self.settle_nn = tuple(float(v) for v in settle[3:6])
        self.features = [Feature.from_state(f) for f in s["features"]]
        if "tips" in s:
            self.tips_x = array("d", [float(t[0]) for t in s["tips"]])
            self.tips_y = array("d", [float(t[1]) for t in s["tips"]])
            self.tips_n = int(s["tips_n"])
        self._factors = self._fstamp = None
        self._fsv = self._fsn = -1
        self._cver = -1
        self._publish()
