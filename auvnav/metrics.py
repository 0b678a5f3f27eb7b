"""Figures of merit of a run: position error of an estimate against the actual track and, for
the closed-loop missions, cross-track error against the planned path, clearance, mission time
and path completed. Every figure is linear (or n log n) in the number of steps."""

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
    lagging smoothed track is judged (Appendix D), independent of the time alignment. A k-d tree
    over the track (scipy's cKDTree): O(n log n) for n points, so long missions stay cheap."""
    from scipy.spatial import cKDTree

    xt, yt = np.asarray(x_true, dtype=float), np.asarray(y_true, dtype=float)
    xe, ye = np.asarray(x_est, dtype=float), np.asarray(y_est, dtype=float)
    track = np.column_stack([xt, yt])
    track = track[np.all(np.isfinite(track), axis=1)]
    out = np.full(len(xe), np.nan)
    points = np.column_stack([xe, ye])
    ok = np.all(np.isfinite(points), axis=1)
    if len(track) and np.any(ok):
        out[ok] = cKDTree(track).query(points[ok])[0]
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


def cross_track_error(path, x, y, element):
    """Signed cross-track error [ft] of the points (x, y) from the path element each was flown
    on (``element``: the guidance's element index per sample; + left of the path). ``path`` is an
    :class:`auvnav.path.Path`."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    k = np.asarray(element, dtype=float)
    out = np.full(len(x), np.nan)
    valid = np.isfinite(k)
    idx = np.where(valid, k, -1).astype(int)
    for j, e in enumerate(path.elements):
        m = idx == j
        if not np.any(m):
            continue
        if hasattr(e, "radius"):
            rho = np.hypot(x[m] - e.cx, y[m] - e.cy)
            out[m] = e.direction * (e.radius - rho)
        else:
            ux, uy = (e.x2 - e.x1) / e.length, (e.y2 - e.y1) / e.length
            out[m] = ux * (y[m] - e.y1) - uy * (x[m] - e.x1)
    return out


def mission_figures(t, path, x_true, y_true, x_est, y_est, element, on_leg, progress, clearance=None,
                    scan: float = SCAN) -> dict:
    """Figures of merit of a closed-loop mission: cross-track error of the actual track against
    the planned path on the straight legs after the first scan (RMS, max), navigation error after
    the first scan (RMS, max), minimum clearance from the true world, mission time (when the path
    was first completed: the first lap of a repeating path; NaN if never) and path completed
    (distance flown along the path over its length: laps)."""
    t = np.asarray(t, dtype=float)
    late = t >= scan - 1e-9
    ct = cross_track_error(path, x_true, y_true, element)
    legs = late & (np.asarray(on_leg) > 0.5) & np.isfinite(ct)
    e = position_error(t, x_true, y_true, x_est, y_est)
    prog = np.asarray(progress, dtype=float)
    done = np.nonzero(prog >= path.length * (1.0 - 1e-9))[0]
    out = {
        "cross_track_rms": float(np.sqrt(np.mean(ct[legs] ** 2))) if np.any(legs) else float("nan"),
        "cross_track_max": float(np.max(np.abs(ct[legs]))) if np.any(legs) else float("nan"),
        "navigation_rms": rms_after(t, e, scan),
        "navigation_max": float(np.max(e[late])) if np.any(late) else float("nan"),
        "mission_time": float(t[done[0]]) if done.size else float("nan"),
        "path_completed": float(prog[-1] / path.length) if len(prog) else 0.0,
        "path_length": float(path.length),
        "min_clearance": float("nan"),
    }
    if clearance is not None:
        c = np.asarray(clearance, dtype=float)
        out["min_clearance"] = float(np.min(c)) if len(c) else float("nan")
    return out
