"""One run of a sweep as its row of runs.csv (:func:`run_one`), and the figures of merit of a run
computed cheaply enough to cost less than a native run's step loop (:func:`sweep_figures`).

Both :mod:`auvnav.cosim.sweep` (the client) and :mod:`auvnav.cosim.workers` (the worker
processes) use this module; neither imports the other.

:func:`sweep_figures` equals :func:`auvnav.metrics.run_summary` (the figures of
:data:`auvnav.metrics.FIGURES`) bit for bit, by the same operations on the same values, with
savings that change no number:

* for a run shorter than the track distance's window (the pool's 72 s) whose late smoothed
  estimates are finite, every figure in one call into C (:mod:`auvnav.cosim.cfigures`): the
  position error by the C library's ``hypot`` (``np.hypot``'s), the RMS sums exact and rounded
  once as ``math.fsum`` rounds, the track at the smoother's ``t_ref`` as ``np.interp`` gives it;
  any other run (or no C compiler) by the numpy functions of this module:
* the settling time (the convergence time of the error's trailing 1-s running median) needs, per
  window, only whether its median is above the threshold. That follows from how many of the
  window's values are above it (a running count); only a window with exactly half its values
  above (its two middle values either side of the threshold) needs its median itself, computed
  by ``np.median`` as :func:`auvnav.metrics.running_median` computes it (in C: the mean of the
  largest value at or below the threshold and the smallest above it, the same float);
* the smoothed track distance's nearest points (:func:`auvnav.metrics.track_distance`, a k-d
  tree's query) come from a grid of the track's points searched in C
  (:class:`auvnav.cosim.nearest.TrackGrid`: the k-d tree's distances bit for bit, a sixth of its
  cost), kept per track block, looked up by a few of its values and compared whole: the runs of
  a sweep that fly the same track (a deterministic vehicle: every seed of a grid cell) build
  each grid once; and only the estimates the figure takes (after the first scan) are looked up;
* the RMS figures' exact sums (``math.fsum`` in :func:`auvnav.metrics.rms`) by a few exact
  vectorized passes (:func:`_exact_sum`), the same float, fsum itself where they cannot tell.
"""

from __future__ import annotations

import math
import os
import socket
import time
from collections import OrderedDict

import numpy as np

from .. import metrics as m
from ..metrics import FIGURES

__all__ = ["METRICS", "STATUS_OK", "STATUS_FAILED", "STATUS_DIVERGED", "run_one", "sweep_figures", "failed_row",
           "one_line"]

#: the figures of merit of a run, in runs.csv order: those of ``auvnav run``, by the same names
METRICS = tuple(FIGURES)
STATUS_OK, STATUS_FAILED, STATUS_DIVERGED = "ok", "failed", "diverged"
#: the columns a run must record to be measured
NAVIGATION = ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y")
#: every column :func:`sweep_figures` reads (a sweep's worker keeps only these of a run)
FIGURE_COLUMNS = (*NAVIGATION, "smoother.x", "smoother.y", "smoother.t_ref")


def one_line(text: str, limit: int = 500) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- figures
def _median_above(t, e, threshold: float) -> np.ndarray:
    """Per sample, whether the trailing running median of :func:`auvnav.metrics.running_median`
    is not <= threshold (above, or NaN), without computing the medians that need not be."""
    n = max(1, int(round(1.0 / (t[1] - t[0])))) if len(t) > 1 else 1
    padded = np.concatenate([np.full(n - 1, e[0]), e])
    nan = np.isnan(padded)
    over = padded > threshold
    c_over = np.concatenate([[0], np.cumsum(over)])
    c_nan = np.concatenate([[0], np.cumsum(nan)])
    k = c_over[n:] - c_over[:-n]                  # values above the threshold, per window
    k_nan = c_nan[n:] - c_nan[:-n]
    if n % 2:
        above = k >= (n + 1) // 2
    else:
        above = k >= n // 2 + 1
        tie = np.nonzero((k == n // 2) & (k_nan == 0))[0]
        if tie.size:
            windows = np.lib.stride_tricks.sliding_window_view(padded, n)[tie]
            above[tie] = ~(np.median(windows, axis=1) <= threshold)
    return above | (k_nan > 0)


def _convergence(t, above) -> float:
    """:func:`auvnav.metrics.convergence_time` from the samples above the threshold."""
    idx = np.nonzero(above)[0]
    if idx.size == 0:
        return float(t[0])
    if idx[-1] == len(t) - 1:
        return float("nan")
    return float(t[idx[-1] + 1])


def _exact_sum(v: np.ndarray, rounds: int = 8):
    """``math.fsum`` of finite values (the exact sum, rounded once), or None when it would take
    more than ``rounds`` passes: each pass splits every value at a power of two ``sigma`` large
    enough that the high parts add up exactly in any order (sigma >= (n + 2) max|v|, the
    error-free extraction of Rump, Ogita and Oishi's accurate summation), and keeps the low
    parts; once they are all 0, ``fsum`` of the few exact pass sums is the fsum of the values."""
    n_bits = math.ceil(math.log2(v.size + 2))
    parts = []
    for _ in range(rounds):
        top = float(np.max(np.abs(v))) if v.size else 0.0
        if top == 0.0:
            return math.fsum(parts)
        e = math.frexp(top)[1]                    # top < 2**e
        if e + n_bits > 1000 or e < -900:          # near overflow or deep in the subnormals
            return None
        sigma = math.ldexp(1.0, e + n_bits)
        high = (sigma + v) - sigma
        v = v - high
        parts.append(float(np.sum(high)))
    return None


def _rms_after(t, values, t0: float) -> float:
    """:func:`auvnav.metrics.rms_after`, bit for bit, its exact sum by :func:`_exact_sum` where it
    can (finite values), else the same call."""
    v = np.asarray(values, dtype=float)[np.asarray(t) >= t0 - 1e-9]
    if not v.size:
        return float("nan")
    sq = v * v
    if np.isfinite(sq).all():
        total = _exact_sum(sq)
        if total is not None:
            return math.sqrt(total / v.size)
    return m.rms(v)


#: recent tracks of this process: (length, first, middle and last points) -> [(x, y, grid), ...]
_TREES: "OrderedDict[tuple, list]" = OrderedDict()
_TREES_KEPT = 16


def _tree(xt, yt):
    """The :class:`~auvnav.cosim.nearest.TrackGrid` of a track block's finite points, kept by the
    block's values bit for bit (looked up by a few of them, then compared whole: a few
    microseconds where a digest of the block took tens); None for no finite point."""
    from .nearest import TrackGrid

    keep = np.isfinite(xt) & np.isfinite(yt)
    if not keep.all():
        xt, yt = xt[keep], yt[keep]
    if not len(xt):
        return None
    xt, yt = np.ascontiguousarray(xt, dtype=float), np.ascontiguousarray(yt, dtype=float)
    mid = len(xt) // 2
    key = (len(xt), *(float(a[i]).hex() for a in (xt, yt) for i in (0, mid, -1)))
    bits = xt.view(np.int64), yt.view(np.int64)
    kept = _TREES.get(key)
    for x, y, tree in kept or ():
        if np.array_equal(x, bits[0]) and np.array_equal(y, bits[1]):
            try:
                _TREES.move_to_end(key)
            except KeyError:        # another thread of the worker dropped it meanwhile
                pass
            return tree
    tree = TrackGrid(xt.copy(), yt.copy())
    entry = (bits[0].copy(), bits[1].copy(), tree)
    if kept is None:
        _TREES[key] = [entry]
        while len(_TREES) > _TREES_KEPT:
            try:
                _TREES.popitem(last=False)
            except KeyError:
                break
    else:
        kept[:] = [entry, *kept[:3]]
    return tree


def _track_distance(tt, xt, yt, xe, ye, window: float, t_from: float = -math.inf):
    """:func:`auvnav.metrics.track_distance` with ``t_est = t_true = tt`` and a window, at the
    estimates from ``t_from`` on (NaN before: the figure does not use them)."""
    out = np.full(len(xe), np.nan)
    if not len(tt):
        return out
    start = tt[0]
    block = np.floor((tt - start) / window).astype(int)
    for b in range(int(block[-1]) + 1):
        q = np.nonzero(block == b)[0]
        if not len(q):
            continue
        lo, hi = np.searchsorted(tt, [start + (b - 1) * window, start + (b + 2) * window])
        q = q[np.isfinite(xe[q]) & np.isfinite(ye[q]) & (tt[q] >= t_from)]
        if not len(q):
            continue
        tree = _tree(xt[lo:hi], yt[lo:hi])
        if tree is not None:
            out[q] = tree.distances(xe[q], ye[q])
    return out


def _track_rms(t, xt, yt, xs, ys) -> float:
    """The smoothed track distance's RMS after the first scan (:func:`_track_distance`, then
    :func:`_rms_late`); a run shorter than the window with finite smoothed estimates (the whole
    track judges every estimate) without the blocks."""
    from . import cfigures

    t_from = m.SCAN - 1e-9
    if len(t) and int(np.floor((t[-1] - t[0]) / m.TRACK_WINDOW)) == 0:
        late = int(np.searchsorted(t, t_from, side="left"))        # t increases: t >= t_from from here
        qx, qy = xs[late:], ys[late:]
        if np.isfinite(qx).all() and np.isfinite(qy).all():
            tree = _tree(xt, yt)
            if tree is None or not len(qx):
                return float("nan")
            value = cfigures.rms(tree.distances(qx, qy))
            if value is not None:
                return value
    return _rms_late(t, _track_distance(t, xt, yt, xs, ys, m.TRACK_WINDOW, t_from))


def _aligned_rms(t, xt, yt, xs, ys, t_ref) -> float:
    """The RMS of :func:`auvnav.metrics.aligned_error` after the first scan, in C where it can."""
    from . import cfigures

    value = cfigures.aligned_rms(t, xt, yt, xs, ys, t_ref, m.SCAN - 1e-9)
    return _rms_late(t, m.aligned_error(t, xt, yt, xs, ys, t_ref)) if value is None else value


def _window(t) -> int:
    """The running median's samples (:func:`auvnav.metrics.running_median`)."""
    return max(1, int(round(1.0 / (t[1] - t[0])))) if len(t) > 1 else 1


def _navigation_figures(t, xt, yt, xe, ye) -> tuple[dict, np.ndarray]:
    """The figures of the position error (:func:`auvnav.metrics.summary`'s) and the error: in C
    (:mod:`auvnav.cosim.cfigures`) where it can, else by the numpy functions of this module."""
    from . import cfigures

    if len(t):
        fig = cfigures.nav_figures(t, xt, yt, xe, ye, _window(t), m.SCAN - 1e-9, 2 * m.SCAN - 1e-9, m.THRESHOLD)
        if fig is not None:
            return fig, fig.pop("error")
    e = m.position_error(t, xt, yt, xe, ye)
    late = t >= m.SCAN - 1e-9
    return {"start_error": float(e[0]), "rms_after_1_scan": _rms_after(t, e, m.SCAN),
            "rms_after_2_scans": _rms_after(t, e, 2 * m.SCAN), "final_error": float(e[-1]),
            "max_after_1_scan": float(np.max(e[late])) if np.any(late) else float("nan"),
            "convergence_time": _convergence(t, ~(e <= m.THRESHOLD)),
            "settling_time": _convergence(t, _median_above(t, e, m.THRESHOLD))}, e


def _rms_late(t, values) -> float:
    """:func:`_rms_after` from the end of the first scan, in C where it can."""
    from . import cfigures

    value = cfigures.rms_after(t, values, m.SCAN - 1e-9)
    return _rms_after(t, values, m.SCAN) if value is None else value


def _in_one_call(result, t, xt, yt, xe, ye) -> dict | None:
    """Every figure in one call into C (:func:`auvnav.cosim.cfigures.sweep_figures`) for a run
    shorter than the track distance's window whose late smoothed estimates are all finite (the
    whole track judges each); None otherwise, or when the C code cannot answer."""
    from . import cfigures

    xs = ys = t_ref = grid = None
    if "smoother.x" in result:
        if not len(t) or int(np.floor((t[-1] - t[0]) / m.TRACK_WINDOW)) != 0:
            return None
        xs, ys = np.asarray(result["smoother.x"], dtype=float), np.asarray(result["smoother.y"], dtype=float)
        late = int(np.searchsorted(t, m.SCAN - 1e-9, side="left"))     # t increases: t >= SCAN from here
        if not (np.isfinite(xs[late:]).all() and np.isfinite(ys[late:]).all()):
            return None
        grid = _tree(xt, yt)
        if "smoother.t_ref" in result:
            t_ref = np.asarray(result["smoother.t_ref"], dtype=float)
    return cfigures.sweep_figures(t, xt, yt, xe, ye, xs, ys, t_ref, _window(t), m.SCAN - 1e-9, 2 * m.SCAN - 1e-9,
                                  m.THRESHOLD, grid)


def sweep_figures(result) -> dict:
    """:func:`auvnav.metrics.run_summary` of ``result`` (no mission figures), bit for bit, cheaper
    (see the module docstring); {} for a run without a vehicle and a navigator."""
    if not all(c in result for c in NAVIGATION):
        return {}
    t = np.asarray(result["time"], dtype=float)
    xt, yt = np.asarray(result["vehicle.x"], dtype=float), np.asarray(result["vehicle.y"], dtype=float)
    xe, ye = np.asarray(result["navigator.x"], dtype=float), np.asarray(result["navigator.y"], dtype=float)
    fig = _in_one_call(result, t, xt, yt, xe, ye)
    if fig is not None:
        return {name: float(fig[name]) for name in FIGURES}
    out, _ = _navigation_figures(t, xt, yt, xe, ye)
    out["smoothed_track_distance_rms"] = out["smoothed_aligned_rms"] = float("nan")
    if "smoother.x" in result:
        xs, ys = np.asarray(result["smoother.x"], dtype=float), np.asarray(result["smoother.y"], dtype=float)
        out["smoothed_track_distance_rms"] = _track_rms(t, xt, yt, xs, ys)
        if "smoother.t_ref" in result:
            out["smoothed_aligned_rms"] = _aligned_rms(t, xt, yt, xs, ys, result["smoother.t_ref"])
    return {name: float(out[name]) for name in FIGURES}


# --------------------------------------------------------------------------- one run
def failed_row(combination: int, parameters: dict, seed: int, message: str, status: str = STATUS_FAILED) -> dict:
    """The row of a run that gave no figures."""
    return {"combination": combination, **parameters, "seed": int(seed), "status": status,
            **{k: math.nan for k in METRICS}, "message": one_line(message)}


def run_one(system: str, build_dir: str | None, parameters: dict, seed: int,
            stop_time: float | None = None, combination: int = 0, runner=None) -> dict:
    """One run, as a sweep task does it in its worker: ``simulate_system`` (or ``runner``, which
    takes the same arguments: a worker's loaded copy, :mod:`auvnav.cosim.workers`) and the figures
    of merit (:func:`sweep_figures`). Never raises for a failing run: the row has status
    ``failed`` and the message. The run draws no progress bar of its own (a worker's stderr is
    the sweep's terminal, where the sweep's own bar is)."""
    from .master import CosimError, simulate_system

    simulate = runner or simulate_system
    t0 = time.perf_counter()
    c0 = time.thread_time()
    try:
        result = simulate(system, build_dir=build_dir, seed=int(seed), parameters=dict(parameters),
                          stop_time=stop_time, echo_log=False, progress=False)
        missing = [c for c in NAVIGATION if c not in result]
        if missing:
            raise ValueError(f"the system records no {', '.join(missing)}: nothing to measure the error on")
        fig = sweep_figures(result)
        row = {"combination": combination, **parameters, "seed": int(seed), "status": STATUS_OK,
               **{k: fig[k] for k in METRICS}, "message": ""}
    except Exception as e:  # noqa: BLE001 - every failure becomes a row
        cosim = isinstance(e, CosimError)
        status = STATUS_DIVERGED if cosim and getattr(e, "kind", None) == "diverged" else STATUS_FAILED
        row = failed_row(combination, parameters, seed, str(e) if cosim else f"{type(e).__name__}: {e}", status)
    row["wall_time"] = time.perf_counter() - t0
    row["cpu_time"] = time.thread_time() - c0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row
