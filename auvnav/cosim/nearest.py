"""Exact nearest-point distances to a track, for the smoothed track distance of a sweep's figures
(:func:`auvnav.cosim.runrow.sweep_figures`): the same numbers as scipy's k-d tree
(:func:`auvnav.metrics.track_distance`) bit for bit, at a fraction of its cost per query.

:class:`TrackGrid` buckets a track's points in a uniform grid of square cells (about one point a
cell over the track's bounding box) and answers each query in C (``nearest.c``): the cells are
searched ring by ring around the query until the next ring cannot hold a nearer point, and the
squared distance is computed as the k-d tree computes it (``dx * dx + dy * dy``, no fused
multiply-add), so the minimum is the same float. A query far outside the grid, or every query
when the C code cannot be compiled (no C compiler), goes to :func:`auvnav.metrics._nearest_into`. Compiled on first use
with the system's C compiler into the user's cache folder (cached by the source's digest), as the
master's C step loop is (:mod:`auvnav.cosim.cshared`).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from .paths import COSIM_DIR

SOURCE = COSIM_DIR / "nearest.c"
#: a query farther than this many cells outside the grid is judged without the grid
REACH = 4.0

_lib = None
_error: str | None = None
_D = ctypes.POINTER(ctypes.c_double)


def _load():
    global _lib, _error
    if _lib is not None or _error is not None:
        return _lib
    from . import cshared

    dll = cshared.load(SOURCE, "nearest", ["-std=c99", "-O2", "-ffp-contract=off"], libs=["-lm"])
    if dll is None:
        _error = cshared.why_not("nearest")
        return None
    f = dll.an_nearest_d2
    f.restype = None
    f.argtypes = [_D, _D, ctypes.POINTER(ctypes.c_int64), ctypes.c_int64, ctypes.c_int64, ctypes.c_double,
                  ctypes.c_double, ctypes.c_double, ctypes.c_double, _D, _D, ctypes.c_int64, _D]
    _lib = dll
    return _lib


def available() -> bool:
    """True when the C query is compiled (or can be)."""
    return _load() is not None


class TrackGrid:
    """The finite points (x, y) of a track in a grid; :meth:`distances` of query points to the
    nearest of them, equal to ``cKDTree(points).query(queries)[0]`` bit for bit."""

    def __init__(self, x, y):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        self.n = len(x)
        self._tree = None
        self._x, self._y = x, y
        if not self.n or _load() is None:
            self.grid = None
            return
        x0, y0 = float(x.min()), float(y.min())
        w, h = float(x.max()) - x0, float(y.max()) - y0
        s = max(math.sqrt(w * h / self.n), max(w, h) / self.n)     # at most about 3 n cells
        if not (s > 0 and math.isfinite(s)):
            s = 1.0
        nx = int((w / s)) + 1
        ny = int((h / s)) + 1
        cx = np.minimum(np.floor((x - x0) / s).astype(np.int64), nx - 1)
        cy = np.minimum(np.floor((y - y0) / s).astype(np.int64), ny - 1)
        cell = cy * nx + cx
        order = np.argsort(cell, kind="stable")
        self.px, self.py = np.ascontiguousarray(x[order]), np.ascontiguousarray(y[order])
        self.start = np.ascontiguousarray(np.searchsorted(cell[order], np.arange(nx * ny + 1)), dtype=np.int64)
        self.grid = (nx, ny, x0, y0, s)

    def _exact(self, qx, qy) -> np.ndarray:
        """The distances without the grid: :func:`auvnav.metrics._nearest_into` (numpy for a
        short run, scipy's k-d tree beyond it; the same numbers)."""
        from ..metrics import _nearest_into

        d = np.full(len(qx), np.nan)
        _nearest_into(d, np.arange(len(qx)), self._x, self._y, qx, qy)
        return d

    def distances(self, qx, qy) -> np.ndarray:
        """The distance of each (finite) query point to the nearest point of the track."""
        qx, qy = np.ascontiguousarray(qx, dtype=float), np.ascontiguousarray(qy, dtype=float)
        if self.grid is None:
            return self._exact(qx, qy)
        nx, ny, x0, y0, s = self.grid
        d2 = np.empty(len(qx))
        _lib.an_nearest_d2(self.px.ctypes.data_as(_D), self.py.ctypes.data_as(_D),
                           self.start.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), nx, ny, x0, y0, s, REACH,
                           qx.ctypes.data_as(_D), qy.ctypes.data_as(_D), len(qx), d2.ctypes.data_as(_D))
        far = d2 < 0.0
        d = np.sqrt(np.where(far, 0.0, d2))
        if far.any():
            d[far] = self._exact(qx[far], qy[far])
        return d


def nearest_into(out, q, xt, yt, xe, ye) -> None:
    """:func:`auvnav.metrics._nearest_into` (out[q] = distance from (xe, ye)[q] to the nearest
    finite point of (xt, yt)) by :class:`TrackGrid`: the k-d tree's distances bit for bit, built
    and queried in a fraction of its time."""
    keep = np.isfinite(xt) & np.isfinite(yt)
    xt, yt = xt[keep], yt[keep]
    q = q[np.isfinite(xe[q]) & np.isfinite(ye[q])]
    if len(xt) and len(q):
        out[q] = TrackGrid(xt, yt).distances(xe[q], ye[q])
