"""Rows kept for drawing in memory bounded by a row limit, however long the run (the plots of
`auvnav run`, the online figures' series)."""

from __future__ import annotations

import numpy as np


class Thinned:
    """Rows (arrays of ``width`` floats) kept for drawing in memory bounded by ``limit`` rows:
    every row while there are at most ``limit``, then every 2nd, 4th, 8th... (the stride doubles
    whenever the rows kept would pass ``limit``: the rows kept are those whose index is a
    multiple of the stride, which depends only on how many rows came), and always the last row.
    ``limit`` None keeps every row. Columns are contiguous (Fortran order)."""

    def __init__(self, width: int, limit: int | None = None):
        if limit is not None and limit < 2:
            raise ValueError(f"Thinned: limit must be >= 2 rows, got {limit}")
        self.width, self.limit = int(width), limit
        self.stride = 1
        self.n = 0                        # rows seen
        self._k = 0                       # rows kept
        self._data = np.empty((0, self.width), order="F")
        self._last: np.ndarray | None = None

    def add(self, block) -> None:
        """Rows ``block`` (m, width), in order."""
        block = np.asarray(block, dtype=float)
        if not len(block):
            return
        sel = block[(-self.n) % self.stride::self.stride]
        end = self._k + len(sel)
        if end > len(self._data):         # grow geometrically (never from a stop time), to limit + 1024 rows
            size = max(2 * len(self._data), end, 1024)
            if self.limit is not None and size >= self.limit:
                size = max(self.limit + 1024, end)          # the last growth: every long run ends the same
            grown = np.empty((size, self.width), order="F")
            grown[:self._k] = self._data[:self._k]
            self._data = grown
        self._data[self._k:end] = sel
        self._k = end
        self.n += len(block)
        self._last = block[-1].copy()
        while self.limit is not None and self._k > self.limit:
            half = (self._k + 1) // 2
            for j in range(self.width):   # column by column: a temporary of half a column, not of them all
                col = self._data[:, j]
                col[:half] = col[0:self._k:2]
            self._k, self.stride = half, 2 * self.stride

    def rows(self) -> np.ndarray:
        """The rows kept, in order, the last row included (a view: each column contiguous)."""
        k = self._k
        if self.n and (self.n - 1) % self.stride:
            if k == len(self._data):
                grown = np.empty((k + 1, self.width), order="F")
                grown[:k] = self._data[:k]
                self._data = grown
            self._data[k] = self._last
            k += 1
        return self._data[:k]
