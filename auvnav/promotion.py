"""Evidence to learned features (auvnav.mapping, steps 4-5 of its docstring): the evidence buffer
clustered by single linkage, a cluster that qualifies promoted to a circle (cylinder, buoy) or a
wall segment, and overlapping features merged. Functions over a :class:`~auvnav.mapping.MapLearner`."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .environment import KIND_CIRCLE, KIND_SEGMENT
from .features import (FEATURE_POINTS, RADIUS_PRIOR, SLOTS, Feature, _centre_sigma, chart_distance, plausible_circle,
                       point_sigma)
from .fitting import _circular_spread, _components, _median, _sightings, fit_circle, fit_segment

if TYPE_CHECKING:
    from .mapping import MapLearner


def _np_median(v) -> float:
    """float(np.median(v)) of a small array, as a sorted list's middle (the same value: the middle
    element, or the two middle ones' sum halved; np.median itself on a NaN)."""
    values = v.tolist()
    if any(a != a for a in values):
        return float(np.median(v))
    return _median(values)


def _beam_centre(p, ranges, sig):
    """(cx, cy, r0, sigma): a circle of the prior's radius r0 whose centre is the weighted mean of
    the points pushed r0 on along their beams, c = sum w_i (p_i + r0 u_i) / sum w_i, w_i = 1 /
    sigma_i^2; sigma its standard error. For a cluster whose range noise is comparable to its
    radius (a small cylinder seen from afar): its geometric fit is a blob's centre, among the
    points, not beyond them."""
    r0 = RADIUS_PRIOR[0]
    w = 1.0 / (sig * sig)
    ux, uy = (p[:, 0] - p[:, 2]) / ranges, (p[:, 1] - p[:, 3]) / ranges
    qx, qy = p[:, 0] + r0 * ux, p[:, 1] + r0 * uy
    sw = float(w.sum())
    cx, cy = float((w * qx).sum()) / sw, float((w * qy).sum()) / sw
    s2 = float((w * ((qx - cx) ** 2 + (qy - cy) ** 2)).sum()) / max(len(w) - 1, 1) / 2.0
    return cx, cy, r0, math.sqrt(s2 / sw)


def _fit_cluster(learner: "MapLearner", p, ping: int) -> Feature | None:
    """A cluster (rows x, y, viewpoint x, y, ping) as a learned circle, else a wall segment, else
    None (module docstring, step 4)."""
    x, y = p[:, 0], p[:, 1]
    ranges = np.hypot(x - p[:, 2], y - p[:, 3])
    noise = learner.gate_range / 3.0
    first = int(p[:, 4].min())
    sig = np.array(point_sigma(ranges, noise))
    fit = fit_circle(x, y, sigma=sig, radius_prior=RADIUS_PRIOR)
    if fit is not None:
        cx, cy, r, scale, cov = fit
        sigma = _centre_sigma(cov)
        # the centre lies beyond the points as seen from the viewpoints (a convex surface), by
        # about its radius (not far behind them)
        beyond = _np_median(np.hypot(cx - p[:, 2], cy - p[:, 3]) - ranges)
        # the residuals in units of each point's noise, about zero (a fit the radius prior bends
        # off the points has residuals of one sign, which their spread about the median hides)
        scale = 1.4826 * _np_median(np.abs(np.hypot(x - cx, y - cy) - r) / sig)
        if beyond <= 0.0:
            cx, cy, r, sigma = _beam_centre(p, ranges, sig)
            scale, beyond = 0.0, r
        if (scale <= learner.fit_tol and 0.0 < beyond <= r + learner.gate
                and plausible_circle(x, y, cx, cy, r, sigma, learner.radius_max)
                and chart_distance(learner.casters, cx, cy) > r + learner.gate):
            return Feature(KIND_CIRCLE, (cx, cy, r, 0.0), sigma, x, y, ranges, noise, first, ping)
    seg = fit_segment(x, y, sig)
    if seg is None or seg[4] > learner.fit_tol:
        return None
    x1, y1, x2, y2 = seg[:4]
    if math.hypot(x2 - x1, y2 - y1) < 4.0 * learner.link:
        return None       # a small object's: wait for its circle
    ends = ((x1, y1), (x2, y2), (0.5 * (x1 + x2), 0.5 * (y1 + y2)))
    if min(chart_distance(learner.casters, a, b) for a, b in ends) <= learner.gate:
        return None
    return Feature(KIND_SEGMENT, seg[:4], seg[5], x, y, ranges, noise, first, ping)


def cluster(learner: "MapLearner", ping: int) -> None:
    """Cluster the recent evidence and promote the clusters that qualify (module docstring)."""
    tried, learner.tried = learner.tried, ping
    learner.last_cluster = ping
    learner.new_evidence = 0
    old = (learner.ev_ping >= 0) & (learner.ev_ping < ping - learner.memory * learner.scan_pings)
    learner.ev_ping[old] = -1
    idx = np.flatnonzero(learner.ev_ping >= 0)
    if len(idx) < learner.min_points:
        return
    pts = learner.ev[idx]
    labels = _components(pts[:, 0], pts[:, 1], learner.link)
    changed = False
    sizes = np.bincount(labels)
    for label in np.flatnonzero(sizes >= learner.min_points).tolist():
        members = np.flatnonzero(labels == label)
        if pts[members, 4].max() <= tried:
            continue            # no point since it was last tried
        p = pts[members]
        if _sightings(p[:, 4], learner.scan_pings) < learner.min_scans:
            continue
        cx, cy = float(p[:, 0].mean()), float(p[:, 1].mean())
        if _circular_spread(np.arctan2(p[:, 3] - cy, p[:, 2] - cx)) < learner.spread:
            continue
        if len(learner.features) >= SLOTS:
            break
        feature = _fit_cluster(learner, p, ping)
        if feature is None:
            continue
        learner.ev_ping[idx[members]] = -1
        learner.features.append(feature)
        changed = True
    if changed:
        merge(learner)
        learner._publish()


def merge(learner: "MapLearner") -> None:
    """Merge learned features that overlap (points pooled, refitted); the older one stays."""
    i = 0
    while i < len(learner.features):
        f = learner.features[i]
        j = i + 1
        while j < len(learner.features):
            g = learner.features[j]
            if f.overlaps(g, learner.link):
                f.px = (f.px + g.px)[-FEATURE_POINTS:]
                f.py = (f.py + g.py)[-FEATURE_POINTS:]
                f.pr = (f.pr + g.pr)[-FEATURE_POINTS:]
                f.count += g.count
                f.first_ping = min(f.first_ping, g.first_ping)
                del learner.features[j]
                f.refit(learner.radius_max)
            else:
                j += 1
        i += 1
    learner._publish()
