"""Figures of merit of a run: position error of an estimate against the actual track; for a run
on recorded pings without a track (pool-data, Fig. 3.3, 3.4), how the estimated border points
cluster on the pool's walls; for the closed-loop missions, cross-track error against the planned
path, clearance, mission time and path completed. Every figure is linear (or n log n) in the
number of steps. Sums of squares are exact, then rounded once (``math.fsum``), so the figures do
not depend on the order of the samples: :mod:`auvnav.online` computes the same figures as a run
goes, in memory bounded by their windows, bit for bit equal to these."""

from __future__ import annotations

import math

import numpy as np


def position_error(t, x_true, y_true, x_est, y_est):
    """|p_hat - p| at every sample."""
    return np.hypot(np.asarray(x_est) - np.asarray(x_true), np.asarray(y_est) - np.asarray(y_true))


def rms(values) -> float:
    """sqrt(sum(v^2) / n), the sum exact and rounded once (``math.fsum``; NaN for no values)."""
    v = np.asarray(values, dtype=float).ravel()
    if not v.size:
        return float("nan")
    try:
        total = math.fsum((v * v).tolist())
    except OverflowError:             # finite squares whose sum passes the largest float
        total = math.inf
    return math.sqrt(total / v.size)


def rms_after(t, error, t0: float) -> float:
    """RMS of the error over t >= t0 (NaN when no sample is that late)."""
    t = np.asarray(t)
    return rms(np.asarray(error)[t >= t0 - 1e-9])


def convergence_time(t, error, threshold: float) -> float:
    """The first time after which the error stays at or below threshold (NaN if it never does;
    a NaN error is above every threshold)."""
    t = np.asarray(t)
    above = np.nonzero(~(np.asarray(error) <= threshold))[0]      # NaN is never converged
    if above.size == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return float("nan")
    return float(t[above[-1] + 1])


#: time window [s] of :func:`track_distance` in the run summary: every estimated point is judged
#: against the actual track flown within at least this long either side of it, so a long mission
#: that flies the same path many times costs the same per step (a run shorter than twice the
#: window is judged against its whole track)
TRACK_WINDOW = 120.0


def track_distance(x_true, y_true, x_est, y_est, *, t_true=None, t_est=None, window: float | None = None):
    """For each estimated point, the distance to the nearest point of the actual track: how a
    lagging smoothed track is judged (it lags by about 4.5 s, App. D), independent of the time
    alignment. Exact (the brute-force minimum: :func:`_nearest`, or scipy's k-d tree for many
    points); NaN for an estimated point that is not finite.

    With ``window`` [s] (and the times ``t_true``, ``t_est`` of both, increasing), the estimate is
    cut into blocks of ``window`` from the first estimated time and each block is judged against
    the track flown from one window before it to one window after it: every track point within
    ``window`` of an estimated point is a candidate, so on a path flown again and again each point
    is judged against the laps flown near its own time, not against whichever lap passed closest
    (and each search stays small)."""
    xt, yt = np.asarray(x_true, dtype=float), np.asarray(y_true, dtype=float)
    xe, ye = np.asarray(x_est, dtype=float), np.asarray(y_est, dtype=float)
    out = np.full(len(xe), np.nan)
    if window is None:
        _nearest_into(out, np.arange(len(xe)), xt, yt, xe, ye)
        return out
    if t_true is None or t_est is None or not window > 0.0:
        raise ValueError("track_distance: a window needs t_true, t_est and window > 0")
    tt, te = np.asarray(t_true, dtype=float), np.asarray(t_est, dtype=float)
    if len(te) == 0:
        return out
    start = te[0]
    block = np.floor((te - start) / window).astype(int)
    for b in range(int(block[-1]) + 1):
        q = np.nonzero(block == b)[0]
        if not len(q):
            continue
        lo, hi = np.searchsorted(tt, [start + (b - 1) * window, start + (b + 2) * window])
        _nearest_into(out, q, xt[lo:hi], yt[lo:hi], xe, ye)
    return out


def _nearest_into(out, q, xt, yt, xe, ye) -> None:
    """out[q] = distance from (xe, ye)[q] to the nearest finite point of (xt, yt)."""
    keep = np.isfinite(xt) & np.isfinite(yt)
    xt, yt = xt[keep], yt[keep]
    q = q[np.isfinite(xe[q]) & np.isfinite(ye[q])]
    if len(xt) and len(q):
        if len(xt) * len(q) <= NUMPY_PAIRS:
            out[q] = _nearest(xt, yt, xe[q], ye[q])
        else:
            # scipy's k-d tree: n log n for n points, the same numbers. Imported here, not at the
            # top: no FMU reaches this module, so the core an FMU bundles needs numpy only (its
            # requirements.txt says so), and a short run does not pay scipy's import
            from scipy.spatial import cKDTree
            out[q] = cKDTree(np.column_stack([xt, yt])).query(np.column_stack([xe[q], ye[q]]))[0]


#: up to this many (track point, estimated point) pairs :func:`_nearest` (numpy) judges a block,
#: beyond it scipy's k-d tree (faster on a long mission's blocks, the same numbers): a run of up
#: to about 4000 rows (the pool's 3201) does not import scipy
NUMPY_PAIRS = 1 << 24


#: track points of the first, coarse pass of :func:`_nearest`; pairs per chunk of its second
_COARSE = 256
_PAIRS = 1 << 21


def _nearest(xt, yt, xq, yq):
    """For each (xq, yq), sqrt(min over the track of dx*dx + dy*dy): the exact nearest distance
    (what a k-d tree gives, bit for bit) in numpy. A coarse pass over every k-th track point
    bounds each distance by u; the nearest point lies within |dx| <= u, so the second pass takes
    only the track points of that slab (the track sorted by x): a few hundred pairs a point on a
    track that crosses itself, not the whole track. Saves a short run importing scipy (0.2-0.4 s)."""
    k = max(1, len(xt) // _COARSE)
    sx, sy = xt[::k], yt[::k]
    u = np.empty(len(xq))
    for a in range(0, len(xq), max(1, _PAIRS // len(sx))):
        dx = xq[a:a + _PAIRS // len(sx), None] - sx
        dy = yq[a:a + _PAIRS // len(sx), None] - sy
        u[a:a + len(dx)] = np.sqrt((dx * dx + dy * dy).min(axis=1))
    u = u * (1.0 + 1e-6) + 1e-300        # wider than the rounding of the slab's bounds
    order = np.argsort(xt, kind="stable")
    xs, ys = xt[order], yt[order]
    lo = np.searchsorted(xs, xq - u, side="left")
    hi = np.searchsorted(xs, xq + u, side="right")
    n = hi - lo
    out = np.empty(len(xq))
    ends = np.cumsum(n)
    a = 0
    while a < len(xq):
        b = max(a + 1, int(np.searchsorted(ends, ends[a] - n[a] + _PAIRS, side="right")))
        counts = n[a:b]
        idx = np.repeat(lo[a:b] - np.cumsum(counts) + counts, counts) + np.arange(int(counts.sum()))
        who = np.repeat(np.arange(b - a), counts)
        dx = xs[idx] - xq[a:b][who]
        dy = ys[idx] - yq[a:b][who]
        starts = np.cumsum(counts) - counts
        out[a:b] = np.sqrt(np.minimum.reduceat(dx * dx + dy * dy, starts))
        a = b
    return out


def aligned_error(t, x_true, y_true, x_est, y_est, t_ref):
    """|p_hat(t) - p(t_ref(t))| at every sample: an estimate that describes the vehicle at the
    time ``t_ref`` (the Smoother's causal average describes the centre of its window, about 4.5 s
    ago, App. D) against the actual track linearly interpolated at that time (held at its first
    point before the start). NaN where t_ref is NaN or later than t (the track is not known yet
    there; an online figure could not have it)."""
    t, t_ref = np.asarray(t, dtype=float), np.asarray(t_ref, dtype=float)
    px = np.interp(t_ref, t, np.asarray(x_true, dtype=float))
    py = np.interp(t_ref, t, np.asarray(y_true, dtype=float))
    d = np.hypot(np.asarray(x_est, dtype=float) - px, np.asarray(y_est, dtype=float) - py)
    d[~(t_ref <= t)] = np.nan
    return d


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


def run_summary(result, params: dict | None = None) -> dict:
    """The figures of merit (:data:`FIGURES`, by name) of a run's ``navigator.x/y`` against
    ``vehicle.x/y`` (with ``navigator.correction`` if recorded); ``smoothed_track_distance_rms``,
    the RMS distance of ``smoother.x/y`` to the actual track (:func:`track_distance` within
    :data:`TRACK_WINDOW`) after the first scan, is NaN without a smoother, and
    ``smoothed_aligned_rms`` (:func:`aligned_error` at the smoother's ``t_ref``) NaN without a
    recorded ``smoother.t_ref``. For a closed-loop
    mission (a recorded ``guidance.element``) given the run's parameters ``params`` (component ->
    {variable: value}, the guidance's give its path), also :data:`MISSION_FIGURES`
    (:func:`mission_summary`). ``result`` maps column names to arrays (a results file's
    ``component.variable`` columns and ``time``); {} for a run without a vehicle and a navigator."""
    if not all(c in result for c in ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y")):
        return {}
    t = result["time"]
    out = summary(t, result["vehicle.x"], result["vehicle.y"], result["navigator.x"], result["navigator.y"],
                  correction=result["navigator.correction"] if "navigator.correction" in result else None)
    out["smoothed_track_distance_rms"] = float("nan")
    if "smoother.x" in result:
        d = track_distance(result["vehicle.x"], result["vehicle.y"], result["smoother.x"], result["smoother.y"],
                           t_true=t, t_est=t, window=TRACK_WINDOW)
        out["smoothed_track_distance_rms"] = rms_after(t, d, SCAN)
    out["smoothed_aligned_rms"] = float("nan")
    if "smoother.x" in result and "smoother.t_ref" in result:
        d = aligned_error(t, result["vehicle.x"], result["vehicle.y"], result["smoother.x"], result["smoother.y"],
                          result["smoother.t_ref"])
        out["smoothed_aligned_rms"] = rms_after(t, d, SCAN)
    fig = {name: float(out[name]) for name in FIGURES}
    if "guidance.element" in result and params is not None and "guidance" in params:
        fig.update(mission_summary(result, params["guidance"]))
    return fig


def mission_summary(result, guidance_params: dict) -> dict:
    """:data:`MISSION_FIGURES` of a closed-loop run (:func:`mission_figures`, by name): the actual
    track (``vehicle.x/y``) against the path the guidance's parameters plan, the estimate
    ``navigator.x/y``, the element, leg flag and progress the guidance recorded and the sonar's
    ``clearance`` if recorded."""
    from .guidance import build_path

    path = build_path(guidance_params)
    f = mission_figures(result["time"], path, result["vehicle.x"], result["vehicle.y"], result["navigator.x"],
                        result["navigator.y"], result["guidance.element"], result["guidance.on_leg"],
                        result["guidance.progress"],
                        result["sonar.clearance"] if "sonar.clearance" in result else None)
    return {name: float(f[name.removeprefix("mission_")] if name != "mission_time" else f["mission_time"])
            for name in MISSION_FIGURES}


SCAN = 9.0          # one 360-deg sonar scan [s]
THRESHOLD = 0.3     # convergence threshold [ft]


def running_median(t, e):
    """The trailing 1-s running median of ``e`` (n = round(1 s / step) samples; before the start
    the first value repeated)."""
    t, e = np.asarray(t), np.asarray(e, dtype=float)
    n = max(1, int(round(1.0 / (t[1] - t[0])))) if len(t) > 1 else 1
    padded = np.concatenate([np.full(n - 1, e[0]), e])       # trailing window: the median of the last second
    windows = np.lib.stride_tricks.sliding_window_view(padded, n)
    median = np.empty(len(windows))
    for i in range(0, len(windows), 8192):     # in chunks: np.median copies its windows (n values a step)
        median[i:i + 8192] = np.median(windows[i:i + 8192], axis=1)
    return median


def hold_time(t, values, threshold: float, hold: float) -> float:
    """The first time from which ``values`` stay <= threshold for ``hold`` seconds (every sample
    in [t_s, t_s + hold) is; or to the end of a shorter run); NaN if never (NaN is above)."""
    t = np.asarray(t, dtype=float)
    above = np.nonzero(~(np.asarray(values) <= threshold))[0]
    starts = np.r_[0, above + 1]
    starts = starts[starts < len(t)]
    k = np.searchsorted(above, starts)                  # the next sample above after each start
    last = np.minimum(k, len(above) - 1)
    ok = (k == len(above)) if not len(above) else (k == len(above)) | (t[above[last]] - t[starts] >= hold - 1e-9)
    hit = np.nonzero(ok)[0]
    return float(t[starts[hit[0]]]) if hit.size else float("nan")


def figures_of_merit(t, x_true, y_true, x_est, y_est, correction=None, threshold: float = THRESHOLD) -> dict:
    """RMS error after two scans and from 5 s on, the convergence time (the first time after
    which the error stays at or below ``threshold``, :func:`auvnav.metrics.convergence_time`), the
    settling time (the same on the error's trailing 1-s running median, which ignores single-ping spikes
    such as an unmodeled cylinder's returns) and the time of the first correction."""
    t = np.asarray(t)
    e = position_error(t, x_true, y_true, x_est, y_est)
    median = running_median(t, e)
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
    """Figures of merit of a closed-loop mission, of the mission after the first scan (``scan``),
    not of its start: cross-track error of the actual track against the planned path on the
    straight legs (RMS, max), navigation error (RMS, max), when the navigation settled (the error's
    1-s running median <= 0.3 ft for a whole scan, :func:`hold_time`) and the share of the time
    after that it spent above, the minimum clearance from the true world (and apart from it the
    minimum during the first scan, where a mission starts), mission time (when the path was first
    completed: the first lap of a repeating path; NaN if never) and path completed (distance
    flown along the path over its length: laps)."""
    t = np.asarray(t, dtype=float)
    late = t >= scan - 1e-9
    ct = cross_track_error(path, x_true, y_true, element)
    legs = late & (np.asarray(on_leg) > 0.5) & np.isfinite(ct)
    e = position_error(t, x_true, y_true, x_est, y_est)
    med = running_median(t, e) if len(t) else np.empty(0)
    settled = hold_time(t, med, THRESHOLD, scan)
    after = med[t >= settled] if settled == settled else np.empty(0)
    prog = np.asarray(progress, dtype=float)
    done = np.nonzero(prog >= path.length * (1.0 - 1e-9))[0]
    out = {
        "cross_track_rms": rms(ct[legs]),
        "cross_track_max": float(np.max(np.abs(ct[legs]))) if np.any(legs) else float("nan"),
        "navigation_rms": rms_after(t, e, scan),
        "navigation_max": float(np.max(e[late])) if np.any(late) else float("nan"),
        "settling_time": settled,
        "unsettled": 100.0 * float(np.count_nonzero(~(after <= THRESHOLD))) / len(after) if len(after) else float("nan"),
        "mission_time": float(t[done[0]]) if done.size else float("nan"),
        "path_completed": float(prog[-1] / path.length) if len(prog) else 0.0,
        "path_length": float(path.length),
        "min_clearance": float("nan"),
        "start_clearance": float("nan"),
    }
    if clearance is not None:
        c = np.asarray(clearance, dtype=float)
        out["min_clearance"] = float(np.min(c[late])) if np.any(late) else float("nan")
        out["start_clearance"] = float(np.min(c[~late])) if np.any(~late) else float("nan")
    return out


#: The figures of merit of a navigation run, by name: (label, unit, definition). ``auvnav run``
#: prints them by label with the name, results.json holds them under "figures", and the sweep's
#: runs.csv (and summary.csv) has a column per name; docs/figures.md defines them from this table.
FIGURES = {
    "start_error": ("start error", "ft", "the position error |p_hat - p| at the start"),
    "rms_after_1_scan": ("RMS error after 1 scan", "ft",
                         "RMS of the position error from the end of the first sonar scan on, t >= 9 s"),
    "rms_after_2_scans": ("RMS error after 2 scans", "ft", "RMS of the position error over t >= 18 s"),
    "final_error": ("final error", "ft", "the position error at the last recorded step"),
    "max_after_1_scan": ("largest error after 1 scan", "ft", "the largest position error over t >= 9 s"),
    "convergence_time": ("convergence time", "s",
                         "the first time from which the position error stays <= 0.3 ft to the end (strict: one "
                         "late spike moves it; never if the error ends above, or is NaN)"),
    "settling_time": ("settling time", "s",
                      "the convergence time of the error's trailing 1-s running median (single-ping spikes such "
                      "as an unmodeled cylinder's returns do not move it)"),
    "smoothed_track_distance_rms": ("smoothed, RMS to the track", "ft",
                                    "RMS over t >= 9 s of the distance from each smoothed point to the nearest "
                                    "point of the actual track (not time-aligned: the smoother describes the "
                                    "vehicle about 4.5 s ago, and the nearest point of the track hides that lag; "
                                    "in runs over 240 s the track flown within 120 s of the point); systems with "
                                    "a smoother"),
    "smoothed_aligned_rms": ("smoothed, RMS time-aligned", "ft",
                             "RMS over t >= 9 s of the distance from smoothed(t) to p(t_ref), the smoothed estimate against the "
                             "actual position at the time it describes (the smoother's t_ref, the centre of its "
                             "window, p linearly interpolated on the track); systems whose smoother records "
                             "t_ref"),
}


#: the columns :func:`run_summary` (and the CLI's "guided on" line) reads: a library run that only
#: needs its summary can keep these in memory and stream the rest
#: (``ResultStream(keep=SUMMARY_COLUMNS)``; ``auvnav run`` computes the figures as the run goes,
#: :mod:`auvnav.online`, and keeps no rows without plots)
SUMMARY_COLUMNS = ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y", "navigator.correction", "smoother.x",
                   "smoother.y", "smoother.t_ref", "guidance.x", "guidance.element", "guidance.on_leg", "guidance.progress",
                   "sonar.clearance")


#: The figures of merit of a closed-loop mission (a ``guidance`` component), by name: (label,
#: unit, definition), as :data:`FIGURES`; ``auvnav run`` prints and writes them after those.
MISSION_FIGURES = {
    "mission_cross_track_rms": ("cross-track RMS on the legs", "ft",
                                "RMS over t >= 9 s, on the straight legs, of the actual track's signed distance "
                                "from the planned path element the guidance was flying"),
    "mission_cross_track_max": ("cross-track max on the legs", "ft", "the largest of those distances, unsigned"),
    "mission_navigation_rms": ("navigation RMS", "ft",
                               "RMS over t >= 9 s of the navigator's position error (the estimate the mission "
                               "can be guided on)"),
    "mission_navigation_max": ("navigation max", "ft", "the largest navigator position error over t >= 9 s"),
    "mission_settling_time": ("navigation settled", "s",
                              "the first time from which the navigator's position error (its trailing 1-s running "
                              "median) stays <= 0.3 ft for a whole scan, 9 s (or to the end of a shorter run): "
                              "when the mission's navigation settled; a later excursion does not move it, unlike "
                              "settling_time; never if it never held"),
    "mission_unsettled": ("above 0.3 ft after settled", "%",
                          "the share of the samples after mission_settling_time whose 1-s running median error "
                          "is above 0.3 ft (the excursions that move settling_time)"),
    "mission_min_clearance": ("minimum clearance", "ft",
                              "the smallest distance from the vehicle to the true world over t >= 9 s, the mission "
                              "after the first scan (the Sonar's clearance; nan when not recorded)"),
    "mission_start_clearance": ("clearance in the first scan", "ft",
                                "the smallest distance to the true world over t < 9 s, where the vehicle starts "
                                "(nan when not recorded)"),
    "mission_time": ("mission time", "s",
                     "when the path was first completed (a repeating path: its first lap); never if it was not"),
    "mission_path_completed": ("path completed", "laps",
                               "distance flown along the path over its length (laps of a repeating path)"),
    "mission_path_length": ("path length", "ft", "the planned path's length (one lap)"),
}
