"""The figures of merit of a sweep's run in C (``figures.c``): one pass each over the recorded
columns instead of a few dozen numpy calls, the same numbers as :func:`auvnav.metrics.run_summary`
bit for bit (the position error by the C library's ``hypot``, as ``np.hypot``; the RMS sums exact
and rounded once by CPython's own ``math.fsum`` algorithm; the settling time from a running count,
the tie windows' medians as ``np.median`` takes them). Compiled on first use with the system's C
compiler into the user's cache folder (:mod:`auvnav.cosim.cshared`); without one :func:`available`
is False and :mod:`auvnav.cosim.runrow` keeps its numpy path. A status the C code does not answer
(more partial sums than it keeps) also goes back to that path.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from .paths import COSIM_DIR

SOURCE = COSIM_DIR / "figures.c"
#: the nearest-point query figures.c includes (auvnav.cosim.nearest)
NEAREST = COSIM_DIR / "nearest.c"
_D = ctypes.POINTER(ctypes.c_double)
_OK = 0

_lib = None
_error: str | None = None


def _load():
    global _lib, _error
    if _lib is not None or _error is not None:
        return _lib
    from . import cshared

    dll = cshared.load(SOURCE, "figures", ["-std=c99", "-O2", "-ffp-contract=off"], extra_sources=[NEAREST],
                       libs=["-lm"])
    if dll is None:
        _error = cshared.why_not("figures")
        return None
    f = dll.an_nav_figures
    f.restype = ctypes.c_int
    f.argtypes = [_D, _D, _D, _D, _D, ctypes.c_int64, ctypes.c_int64, ctypes.c_double, ctypes.c_double,
                  ctypes.c_double, _D, ctypes.c_void_p, _D]
    f = dll.an_sweep_figures
    f.restype = ctypes.c_int
    f.argtypes = [_D] * 8 + [ctypes.c_int64, ctypes.c_int64, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                             _D, _D, ctypes.POINTER(ctypes.c_int64), ctypes.c_int64, ctypes.c_int64, ctypes.c_double,
                             ctypes.c_double, ctypes.c_double, ctypes.c_double, _D, ctypes.c_void_p, _D]
    f = dll.an_rms_after
    f.restype = ctypes.c_int
    f.argtypes = [_D, _D, ctypes.c_double, ctypes.c_int64, _D]
    f = dll.an_aligned_rms
    f.restype = ctypes.c_int
    f.argtypes = [_D, _D, _D, _D, _D, _D, ctypes.c_int64, ctypes.c_double, _D]
    f = dll.an_fsum_squares
    f.restype = ctypes.c_int
    f.argtypes = [_D, _D, ctypes.c_double, ctypes.c_int64, _D, ctypes.POINTER(ctypes.c_int64)]
    _lib = dll
    return _lib


def available() -> bool:
    """True when the C figures are compiled (or can be)."""
    return _load() is not None


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_D)


def _column(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


#: the order of an_nav_figures' out
NAV = ("start_error", "rms_after_1_scan", "rms_after_2_scans", "final_error", "max_after_1_scan",
       "convergence_time", "settling_time")


def nav_figures(t, xt, yt, xe, ye, window: int, late1: float, late2: float, threshold: float) -> dict | None:
    """The figures of :data:`NAV` of the position error (``late1``/``late2`` the first times of the
    RMS after 1 and 2 scans, as ``t >= late``; ``window`` samples of the running median); None
    when the C code cannot answer (the caller computes them in numpy). Also gives the error itself
    under ``"error"`` (for the caller's other figures)."""
    lib = _load()
    n = len(t)
    if lib is None or n < 1:
        return None
    cols = [_column(c) for c in (t, xt, yt, xe, ye)]
    if any(len(c) != n for c in cols):
        return None
    e = np.empty(n)
    flags = np.empty(n, dtype=np.uint8)
    out = (ctypes.c_double * len(NAV))()
    status = lib.an_nav_figures(*(_ptr(c) for c in cols), n, int(window), float(late1), float(late2),
                                float(threshold), _ptr(e), flags.ctypes.data, out)
    if status != _OK:
        return None
    fig = dict(zip(NAV, out))
    fig["error"] = e
    return fig


#: the order of an_sweep_figures' out
SWEEP = (*NAV, "smoothed_track_distance_rms", "smoothed_aligned_rms")


def sweep_figures(t, xt, yt, xe, ye, xs, ys, t_ref, window: int, late1: float, late2: float, threshold: float,
                  grid) -> dict | None:
    """The figures of :data:`SWEEP` in one call: those of :func:`nav_figures`, the smoothed track
    distance's RMS from ``late1`` on by ``grid`` (a :class:`~auvnav.cosim.nearest.TrackGrid` of
    the whole track, or None for a track without a finite point; the caller makes sure the run is
    shorter than the figure's window and every late smoothed estimate finite), the time-aligned
    smoothed RMS; ``xs`` None: no smoother (both NaN), ``t_ref`` None: the latter NaN. None when
    the C code cannot answer (the caller computes them in numpy)."""
    lib = _load()
    n = len(t)
    if lib is None or n < 2 or (grid is not None and grid.grid is None):
        return None
    cols = [_column(c) if c is not None else None for c in (t, xt, yt, xe, ye, xs, ys, t_ref)]
    if any(c is not None and len(c) != n for c in cols) or (cols[5] is None) != (cols[6] is None):
        return None
    if grid is not None:
        nx, ny, x0, y0, s = grid.grid
        cells = (_ptr(grid.px), _ptr(grid.py), grid.start.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)))
    else:
        nx = ny = 0
        x0 = y0 = s = 0.0
        cells = (None, None, None)
    from .nearest import REACH

    work = np.empty(2 * n)
    flags = np.empty(n, dtype=np.uint8)
    out = (ctypes.c_double * len(SWEEP))()
    status = lib.an_sweep_figures(*(_ptr(c) if c is not None else None for c in cols), n, int(window), float(late1),
                                  float(late2), float(threshold), *cells, nx, ny, x0, y0, s, REACH, _ptr(work),
                                  flags.ctypes.data, out)
    return dict(zip(SWEEP, out)) if status == _OK else None


def rms_after(t, values, tmin: float) -> float | None:
    """:func:`auvnav.metrics.rms_after` of ``values`` over ``t >= tmin`` (``tmin`` already less
    the 1e-9 the metric subtracts); None when the C code cannot answer."""
    lib = _load()
    if lib is None:
        return None
    t, v = _column(t), _column(values)
    if len(t) != len(v):
        return None
    out = ctypes.c_double()
    if lib.an_rms_after(_ptr(v), _ptr(t), float(tmin), len(v), ctypes.byref(out)) != _OK:
        return None
    return out.value


def aligned_rms(t, xt, yt, xe, ye, t_ref, tmin: float) -> float | None:
    """The RMS over ``t >= tmin`` of :func:`auvnav.metrics.aligned_error` (``rms_after`` of it);
    None when the C code cannot answer (a time column that does not increase strictly)."""
    lib = _load()
    n = len(t)
    if lib is None:
        return None
    cols = [_column(c) for c in (t, xt, yt, xe, ye, t_ref)]
    if any(len(c) != n for c in cols):
        return None
    out = ctypes.c_double()
    if lib.an_aligned_rms(*(_ptr(c) for c in cols), n, float(tmin), ctypes.byref(out)) != _OK:
        return None
    return out.value


def fsum_squares(values) -> float | None:
    """``math.fsum`` of the squares of ``values`` (None: the C code cannot answer; OverflowError
    where ``math.fsum`` raises it, ValueError for -inf + inf)."""
    lib = _load()
    if lib is None:
        return None
    v = _column(values)
    total, count = ctypes.c_double(), ctypes.c_int64()
    status = lib.an_fsum_squares(_ptr(v), None, 0.0, len(v), ctypes.byref(total), ctypes.byref(count))
    if status == 1:
        raise OverflowError("intermediate overflow in fsum")
    if status == 2:
        raise ValueError("-inf + inf in fsum")
    return total.value if status == _OK else None


def rms(values) -> float | None:
    """:func:`auvnav.metrics.rms` of ``values`` (inf where the exact sum passes the largest float,
    NaN for none); None when the C code cannot answer."""
    try:
        total = fsum_squares(values)
    except OverflowError:
        return float("inf")
    except ValueError:
        return None
    if total is None:
        return None
    n = len(values)
    return math.sqrt(total / n) if n else float("nan")
