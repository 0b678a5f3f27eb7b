"""How the navigator corrects on a learned feature (auvnav.mapping's docstring, "Correction on a
learned feature"): a learned circle as a normalized factor of the product map, a learned segment
(or a circle before its normalization is known) by the local law. Functions over a
:class:`~auvnav.mapping.MapLearner`."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .environment import KIND_CIRCLE

if TYPE_CHECKING:
    from .mapping import MapLearner

#: window of the running mean of the chart's slope k
K_WINDOW = 200
#: the border points the chart explains kept for a learned circle's normalization (four scans of pings or more)
TIPS = 1600


def circle_factors(learner: "MapLearner") -> list:
    """[(a, b, r^2, s2)] of the learned circles as factors of the product map (module
    docstring): P_f = ((x - a)^2 + (y - b)^2 - r^2) / s2, s2 the mean |(x - a)^2 + (y - b)^2 - r^2|
    over the latest ``TIPS`` border points the chart explains (so the factor averages 1 there: no
    retuning of lambda). Computed once ``K_WINDOW`` are in, again when the circle is refitted;
    a circle refitted beyond ``radius_max`` (or to a non-finite centre) is left out."""
    stamp = (learner._fver, len(learner.features))      # the version and the count (a list grown by hand)
    if stamp == learner._fstamp:
        return learner._factors[1]
    key = tuple((f.a, f.b, f.c) for f in learner.features if f.kind == KIND_CIRCLE)
    cached = learner._factors
    if cached is not None and cached[0] == key:
        learner._fstamp = stamp
        learner._fsv, learner._fsn = stamp
        return cached[1]
    if learner.tips_n < K_WINDOW:
        return []
    out = []
    old = {} if cached is None else {k[:3]: k for k in cached[1]}
    tips = None
    for a, b, r in key:
        if not (0.0 < r <= learner.radius_max and math.isfinite(a) and math.isfinite(b)):
            continue            # a refit outside what the learning accepts as a circle is no marker
        r2 = r * r
        prev = old.get((a, b, r2))
        if prev is not None:
            out.append(prev)
            continue
        if tips is None:
            full = learner.tips_n >= TIPS
            tips = (np.frombuffer(learner.tips_x), np.frombuffer(learner.tips_y))   # the rings' doubles, no copy
            if not full:
                tips = (tips[0][1:learner.tips_n + 1], tips[1][1:learner.tips_n + 1])
        # summed in order (cumsum adds one by one, as sum() of Python floats does)
        s2 = float(np.cumsum(np.abs((tips[0] - a) ** 2 + (tips[1] - b) ** 2 - r2))[-1]) / len(tips[0])
        if s2 > 0.0:
            out.append((a, b, r2, s2))
    learner._factors = (key, out)
    learner._fstamp = stamp
    learner._fsv, learner._fsn = stamp
    return out


def local_correction(learner: "MapLearner", j: int, x, y, mu: float):
    """(cx, cy): -mu F(k d) F'(k d) k n on learned feature j at the border point (x, y) of the
    latest :meth:`observe`: the local law of a learned segment, and of a circle until
    :meth:`factors` has its normalization (module docstring)."""
    if learner.k <= 0.0:
        return 0.0, 0.0
    f = learner.features[j]
    if f.kind == KIND_CIRCLE:
        d, nx, ny = learner._beam      # along the beam: d = rho - rho_L, n = the beam direction
    else:
        d, nx, ny = f.signed_distance(x, y)
    k = learner.k
    val = math.tanh(0.5 * k * d)
    s = -mu * val * 0.5 * (1.0 - val * val) * k
    return s * nx, s * ny
