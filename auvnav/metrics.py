"""Figures of merit of a run: position error of an estimate against the actual track, and, for a
run on recorded pings without a track (pool-data, Fig. 3.3, 3.4), how the estimated border points
cluster on the pool's walls."""

from __future__ import annotations

import numpy as np


def position_error(t, x_true, y_true, x_est, y_est):
    """|p_hat - p| at every sample."""
    return np.hypot(np.asarray(x_est) - np.asarray(x_true), np.asarray(y_est) - np.asarray(y_true))


def rms_after(t, error, t0: float) -> float:
    """RMS of the error over t >= t0 (NaN when no sample is that late)."""
    t = np.asarray(t)
    e = np.asarray(error)[t >= t0 - 1e-9]
    return float(np.sqrt(np.mean(e * e))) if e.size else float("nan")


def convergence_time(t, error, threshold: float) -> float:
    """The first time after which the error stays at or below threshold (NaN if it never does)."""
    t = np.asarray(t)
    above = np.nonzero(np.asarray(error) > threshold)[0]
    if above.size == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return float("nan")
    return float(t[above[-1] + 1])


def track_distance(x_true, y_true, x_est, y_est):
    """For each estimated point, the distance to the nearest point of the actual track: how a
    lagging smoothed track is judged (it lags by about 4.5 s, App. D), independent of the time alignment."""
    xt, yt = np.asarray(x_true), np.asarray(y_true)
    xe, ye = np.asarray(x_est), np.asarray(y_est)
    out = np.empty(len(xe))
    for i in range(0, len(xe), 512):
        dx = xe[i:i + 512, None] - xt[None, :]
        dy = ye[i:i + 512, None] - yt[None, :]
        out[i:i + 512] = np.sqrt((dx * dx + dy * dy).min(axis=1))
    return out


def summary(t, x_true, y_true, x_est, y_est, scan: float = 9.0, correction=None) -> dict:
    """Start error, RMS after the first scan and after two, final error, the largest error after
    the first scan, and the convergence and settling times of :func:`figures_of_merit`."""
    t = np.asarray(t)
    e = position_error(t, x_true, y_true, x_est, y_est)
    late = t >= scan - 1e-9
    out = {
        "start_error": float(e[0]),
        "rms_after_1_scan": rms_after(t, e, scan),
        "rms_after_2_scans": rms_after(t, e, 2 * scan),
        "final_error": float(e[-1]),
        "max_after_1_scan": float(np.max(e[late])) if np.any(late) else float("nan"),
    }
    fm = figures_of_merit(t, x_true, y_true, x_est, y_est, correction)
    out.update({k: fm[k] for k in ("convergence_time", "settling_time", "first_correction")})
    return out


def run_summary(result) -> dict:
    """:func:`summary` of a run's ``navigator.x/y`` against ``vehicle.x/y`` (with
    ``navigator.correction`` if recorded) and, with a smoother, ``smoothed_track_distance_rms``: the
    RMS distance of ``smoother.x/y`` to the actual track after the first scan. ``result`` maps
    column names to arrays (a results file's ``component.variable`` columns and ``time``); {} for
    a run without a vehicle and a navigator."""
    if not all(c in result for c in ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y")):
        return {}
    t = result["time"]
    out = summary(t, result["vehicle.x"], result["vehicle.y"], result["navigator.x"], result["navigator.y"],
                  correction=result["navigator.correction"] if "navigator.correction" in result else None)
    if "smoother.x" in result:
        d = track_distance(result["vehicle.x"], result["vehicle.y"], result["smoother.x"], result["smoother.y"])
        out["smoothed_track_distance_rms"] = rms_after(t, d, SCAN)
    return out


SCAN = 9.0          # one 360-deg sonar scan [s]
THRESHOLD = 0.3     # convergence threshold [ft]


def figures_of_merit(t, x_true, y_true, x_est, y_est, correction=None, threshold: float = THRESHOLD) -> dict:
    """RMS error after two scans and from 5 s on, the convergence time (the first time after
    which the error stays at or below ``threshold``, :func:`auvnav.metrics.convergence_time`), the
    settling time (the same on the error's trailing 1-s running median, which ignores single-ping spikes
    such as an unmodeled cylinder's returns) and the time of the first correction."""
    t = np.asarray(t)
    e = position_error(t, x_true, y_true, x_est, y_est)
    n = max(1, int(round(1.0 / (t[1] - t[0])))) if len(t) > 1 else 1
    padded = np.concatenate([np.full(n - 1, e[0]), e])       # trailing window: the median of the last second
    median = np.median(np.lib.stride_tricks.sliding_window_view(padded, n), axis=1)
    out = {"rms_after_2_scans": rms_after(t, e, 2 * SCAN), "rms_from_5s": rms_after(t, e, 5.0),
           "convergence_time": convergence_time(t, e, threshold), "settling_time": convergence_time(t, median, threshold),
           "first_correction": float("nan")}
    if correction is not None:
        c = np.asarray(correction)
        if np.any(c > 0):
            out["first_correction"] = float(t[np.argmax(c > 0)])
    return out


def wall_distance(x, y, x1: float, y1: float, x2: float, y2: float):
    """Distance of points (floats or numpy arrays) to the nearest wall line of the rectangle
    (x1, y1)-(x2, y2): how close estimated border points cluster on a pool's walls."""
    return np.minimum.reduce([np.abs(np.asarray(x, dtype=float) - x1), np.abs(np.asarray(x, dtype=float) - x2),
                              np.abs(np.asarray(y, dtype=float) - y1), np.abs(np.asarray(y, dtype=float) - y2)])


def estimate_walls(bx, by, bin_width: float = 0.1):
    """The pool's walls as the border points show them, with no map: the densest bin of the border
    points' x below and above their median (left, right wall) and the same for y (bottom, top).
    Returns (left, bottom, right, top) [ft]."""
    bx = np.asarray(bx, dtype=float)
    by = np.asarray(by, dtype=float)

    def mode(v):
        v = v[np.isfinite(v)]
        edges = np.arange(v.min(), v.max() + 2 * bin_width, bin_width)
        counts, edges = np.histogram(v, edges)
        i = int(np.argmax(counts))
        return 0.5 * (edges[i] + edges[i + 1])

    mx, my = np.median(bx), np.median(by)
    return mode(bx[bx < mx]), mode(by[by < my]), mode(bx[bx >= mx]), mode(by[by >= my])
