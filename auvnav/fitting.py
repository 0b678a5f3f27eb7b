"""Robust fits and clustering for map learning (auvnav/mapping.py): Kasa's algebraic circle with
outlier trimming, a Huber-weighted Gauss-Newton geometric circle fit, a total least squares
segment, single-linkage clusters (thesis Ch. VI.C; the equations in auvnav/mapping.py)."""

from __future__ import annotations

import math

import numpy as np

from .angles import wrap_2pi

HUBER = 1.345
#: the circle fit stops when a Gauss-Newton step moves no parameter more than this (ft): the
#: IRLS converges linearly (steps shrink about 4x per iteration), and 1e-4 ft is far below the
#: fit's own uncertainty (0.01-0.1 ft)
STEP_TOL = 1e-4


def _floats(v) -> list:
    return v.tolist() if isinstance(v, np.ndarray) else [float(a) for a in v]


def _median(v) -> float:
    s = sorted(v)
    n = len(s)
    m = n // 2
    return s[m] if n % 2 else 0.5 * (s[m - 1] + s[m])


def _robust_scale(e) -> float:
    """1.4826 x the median absolute deviation (plain loops: these fits run on tens of points,
    where a numpy call costs more than its arithmetic, and a C twin ports them as they are)."""
    e = _floats(e)
    m = _median(e)
    return 1.4826 * _median([abs(a - m) for a in e])


def _inv3(m):
    """Inverse of a symmetric-or-not 3 x 3 matrix (nested floats) by its adjugate, as nested
    tuples; None if singular."""
    (a, b, c), (d, e, f), (g, h, i) = [[float(v) for v in row] for row in m]
    co = ((e * i - f * h), -(d * i - f * g), (d * h - e * g))
    det = a * co[0] + b * co[1] + c * co[2]
    if det == 0.0 or not math.isfinite(det):
        return None
    r = 1.0 / det
    return ((co[0] * r, -(b * i - c * h) * r, (b * f - c * e) * r),
            (co[1] * r, (a * i - c * g) * r, -(a * f - c * d) * r),
            (co[2] * r, -(a * h - b * g) * r, (a * e - b * d) * r))


def _mul3(m, v):
    (a, b, c), (d, e, f), (g, h, i) = m
    x, y, z = v
    return a * x + b * y + c * z, d * x + e * y + f * z, g * x + h * y + i * z


def _sym2_eig(sxx, sxy, syy):
    """(largest eigenvalue, its unit eigenvector) of the symmetric 2 x 2 [[sxx, sxy], [sxy, syy]]."""
    half = 0.5 * (sxx - syy)
    root = math.hypot(half, sxy)
    lam = 0.5 * (sxx + syy) + root
    if root == 0.0:
        return lam, (1.0, 0.0)
    vx, vy = (sxy, lam - sxx) if abs(sxy) > 0.0 else ((1.0, 0.0) if sxx >= syy else (0.0, 1.0))
    n = math.hypot(vx, vy)
    return lam, (vx / n, vy / n)


def _kasa(x, y, prior, rounds: int = 3):
    """Kasa's algebraic circle x^2 + y^2 = A x + B y + C (weighted least squares), refitted
    ``rounds`` times without the points whose geometric residual is beyond 3 robust scales (so a
    few far outliers do not pull the start of the geometric refinement away): (cx, cy, r) or None."""
    n = len(x)
    keep = [True] * n
    out = None
    for _ in range(rounds + 1):
        if sum(keep) < 3:
            break
        sxx = sxy = sx = syy = sy = s1 = bx = by = b1 = 0.0
        for k in range(n):
            if keep[k]:
                xk, yk, w = x[k], y[k], prior[k]
                z = w * (xk * xk + yk * yk)
                sxx += w * xk * xk
                sxy += w * xk * yk
                sx += w * xk
                syy += w * yk * yk
                sy += w * yk
                s1 += w
                bx += z * xk
                by += z * yk
                b1 += z
        inv = _inv3(((sxx, sxy, sx), (sxy, syy, sy), (sx, sy, s1)))
        if inv is None:
            break
        sol = _mul3(inv, (bx, by, b1))
        cx, cy = 0.5 * sol[0], 0.5 * sol[1]
        r2 = sol[2] + cx * cx + cy * cy
        if not (math.isfinite(r2) and r2 > 0.0):
            break
        out = (cx, cy, math.sqrt(r2))
        e = [math.hypot(x[k] - cx, y[k] - cy) - out[2] for k in range(n)]
        kept = [e[k] for k in range(n) if keep[k]]
        med = _median(kept)
        lim = 3.0 * max(_robust_scale(kept), 1e-3)
        new = [abs(v - med) <= lim for v in e]
        if new == keep:
            break
        keep = new
    return out


def _circle_residuals(x, y, cx, cy, r):
    """The geometric residuals e = |p - c| - r and their Jacobian rows d e / d (cx, cy) (d e / d r = -1)."""
    e, j1, j2 = [], [], []
    hypot, e_add, j1_add, j2_add = math.hypot, e.append, j1.append, j2.append
    for xk, yk in zip(x, y):
        ux, uy = xk - cx, yk - cy
        rho = hypot(ux, uy)
        if rho < 1e-12:
            rho = 1e-12
        e_add(rho - r)
        j1_add(-ux / rho)
        j2_add(-uy / rho)
    return e, j1, j2


def _circle_normal(e, j1, j2, w, wr=0.0, er=0.0):
    """J^T W J (3 x 3) and J^T W e; wr, er: the radius prior's weight and residual r - r0."""
    a11 = a12 = a13 = a22 = a23 = a33 = g1 = g2 = g3 = 0.0
    for p, q, ek, wk in zip(j1, j2, e, w):
        wp, wq = wk * p, wk * q
        a11 += wp * p
        a12 += wp * q
        a13 -= wp
        a22 += wq * q
        a23 -= wq
        a33 += wk
        g1 += wp * ek
        g2 += wq * ek
        g3 -= wk * ek
    a33 += wr
    g3 += wr * er
    return ((a11, a12, a13), (a12, a22, a23), (a13, a23, a33)), (g1, g2, g3)


def _irls_normal(x, y, root, prior, cx, cy, r, wr, er):
    """One IRLS iteration's J^T W J and J^T W e (:func:`_circle_normal`) with the Huber weights
    w = min(1, lim / |e_n|) prior, e_n = e sqrt(prior), lim = ``HUBER`` max(robust scale of e_n,
    1e-3), the residuals and the normal equations as :func:`_circle_residuals`,
    :func:`_robust_scale` and :func:`_circle_normal` compute them (the same operations in the same
    order): (A, g, e_n, lim)."""
    e, j1, j2, en = [], [], [], []
    hypot, e_add, j1_add, j2_add, en_add = math.hypot, e.append, j1.append, j2.append, en.append
    for xk, yk, rk in zip(x, y, root):
        ux, uy = xk - cx, yk - cy
        rho = hypot(ux, uy)
        if rho < 1e-12:
            rho = 1e-12
        ek = rho - r
        e_add(ek)
        j1_add(-ux / rho)
        j2_add(-uy / rho)
        en_add(ek * rk)
    m = _median(en)
    lim = HUBER * max(1.4826 * _median([abs(a - m) for a in en]), 1e-3)
    # aa > lim >= 1e-3 where it divides (or NaN): max(aa, 1e-300) is aa
    w = [(1.0 if (aa := abs(enk)) <= lim else lim / aa) * pk for enk, pk in zip(en, prior)]
    a, g = _circle_normal(e, j1, j2, w, wr, er)
    return a, g, en, lim


def fit_circle(x, y, start=None, iterations: int = 12, sigma=None, radius_prior=None):
    """(cx, cy, r, scale, cov 3x3) or None: Kasa's algebraic fit (or ``start``), then Gauss-Newton
    on the geometric residuals |p - c| - r with Huber weights (IRLS); ``sigma``: each point's
    noise (ft), the residuals are weighted by 1 / sigma^2. ``radius_prior`` (r0, s0): one more
    residual (r - r0) / s0, a Gaussian prior on the radius (a short arc fixes the centre's
    direction well and the radius badly). Plain loops (see _robust_scale)."""
    x, y = _floats(x), _floats(y)
    n = len(x)
    if n < 3:
        return None
    prior = [1.0] * n if sigma is None else [1.0 / (s * s) for s in _floats(sigma)]
    mean = sum(prior) / n
    prior = [p / mean for p in prior]
    # the prior's weight in the points' normalised units (1 / s0^2 against their mean 1 / sigma^2)
    r0, wr = (0.0, 0.0) if radius_prior is None else (radius_prior[0], 1.0 / (radius_prior[1] ** 2 * mean))
    root = [math.sqrt(p) for p in prior]
    if start is None:
        start = _kasa(x, y, prior)
        if start is None:
            return None
    cx, cy, r = (float(v) for v in start)
    w = [1.0] * n
    en = lim = None
    for _ in range(iterations):
        a, g, en, lim = _irls_normal(x, y, root, prior, cx, cy, r, wr, r - r0)
        inv = _inv3(a)
        if inv is None:
            return None
        step = _mul3(inv, g)
        cx, cy, r = cx - step[0], cy - step[1], r - step[2]
        if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(r)):
            return None
        if max(abs(step[0]), abs(step[1]), abs(step[2])) < STEP_TOL:
            break
    if en is not None:      # the Huber weights of the last iteration
        w = [(1.0 if abs(a) <= lim else lim / max(abs(a), 1e-300)) * b for a, b in zip(en, prior)]
    e, j1, j2 = _circle_residuals(x, y, cx, cy, r)
    s2 = sum(w[k] * e[k] * e[k] for k in range(n)) / max(n - 3, 1)
    a, _ = _circle_normal(e, j1, j2, w, wr, r - r0)
    inv = _inv3(a)
    if inv is None:
        return None
    cov = np.array(inv) * s2
    return cx, cy, abs(r), _robust_scale([e[k] * root[k] for k in range(n)]), cov


def fit_segment(x, y, noise=None):
    """(x1, y1, x2, y2, scale, sigma) or None: total least squares line and the points' extent;
    scale is the robust scale of the normal residuals over ``noise`` (each point's noise, ft)."""
    x, y = _floats(x), _floats(y)
    n = len(x)
    if n < 2:
        return None
    mx, my = sum(x) / n, sum(y) / n
    dx = [v - mx for v in x]
    dy = [v - my for v in y]
    sxx = sum(a * a for a in dx) / n
    sxy = sum(a * b for a, b in zip(dx, dy)) / n
    syy = sum(b * b for b in dy) / n
    _, (tx, ty) = _sym2_eig(sxx, sxy, syy)     # the principal axis
    t = [a * tx + b * ty for a, b in zip(dx, dy)]
    e = [-a * ty + b * tx for a, b in zip(dx, dy)]
    t0, t1 = min(t), max(t)
    if t1 - t0 <= 0.0:
        return None
    s2 = sum(v * v for v in e) / max(n - 2, 1)
    tm = sum(t) / n
    var_angle = s2 / max(sum((v - tm) ** 2 for v in t), 1e-12)
    sigma = math.sqrt(s2 / n + var_angle * (0.5 * (t1 - t0)) ** 2)
    en = e if noise is None else [a / b for a, b in zip(e, _floats(noise))]
    return (mx + t0 * tx, my + t0 * ty, mx + t1 * tx, my + t1 * ty, _robust_scale(en), sigma)


def _circular_spread(angles) -> float:
    """The smallest arc (rad) that holds every angle."""
    a = np.sort(wrap_2pi(np.asarray(angles, dtype=float)))
    if len(a) < 2:
        return 0.0
    gaps = np.diff(np.concatenate((a, [a[0] + 2.0 * math.pi])))
    return float(2.0 * math.pi - gaps.max())


def _sightings(pings, scan_pings: int) -> int:
    p = np.sort(pings)
    return 1 + int(np.count_nonzero(np.diff(p) > scan_pings // 2))


def _components(x, y, link: float):
    """Labels 0..L-1 of the single-linkage clusters of the points (distance <= link): minimum-label
    propagation over the neighbour matrix with pointer jumping to the root (numpy, no Python loop
    per point); every component ends labelled by its smallest index, so the labels do not depend
    on how fast they propagate."""
    n = len(x)
    near = (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2 <= link * link
    labels = np.arange(n)
    while True:
        new = np.where(near, labels[None, :], n).min(axis=1)
        while True:             # jump to the root: a chain of k labels takes log k rounds, not k
            root = new[new]
            if np.array_equal(root, new):
                break
            new = root
        if np.array_equal(new, labels):
            break
        labels = new
    return np.unique(labels, return_inverse=True)[1]
