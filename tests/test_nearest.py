"""The sweep's nearest-point query (auvnav/cosim/nearest.py) against scipy's k-d tree, which
auvnav.metrics.track_distance uses: the same distances bit for bit, on tracks built to put
queries on ties, on one line, on one point, far outside the track and at every scale."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from auvnav.cosim import nearest


def _cases():
    rng = np.random.default_rng(1)
    for trial in range(300):
        n = int(rng.integers(1, 400))
        kind = trial % 6
        if kind == 0:
            p = rng.normal(size=(n, 2))
        elif kind == 1:
            p = np.round(rng.normal(size=(n, 2)) * 4) / 4                      # equal distances: ties
        elif kind == 2:
            p = np.column_stack([np.linspace(0, 1, n), np.zeros(n)])           # a line: a grid one cell high
        elif kind == 3:
            p = np.repeat(rng.normal(size=(1, 2)), n, axis=0)                  # one point n times
        elif kind == 4:
            p = np.column_stack([np.linspace(0, 1, n), rng.normal(size=n) * 1e-12])   # nearly a line
        else:                                                                  # a track, at any scale
            p = np.cumsum(rng.normal(size=(n, 2)) * 0.02, axis=0) * rng.choice([1e-6, 1.0, 1e6])
        q = p[rng.integers(0, n, 60)] + rng.normal(size=(60, 2)) * rng.choice([0.0, 1e-3, 0.1, 10.0, 1e3])
        q = np.concatenate([q, rng.normal(size=(20, 2)) * 100.0])
        if kind == 1:
            q = np.round(q * 8) / 8
        yield trial, p, q


def test_track_grid_distances_equal_the_k_d_tree_bit_for_bit():
    if not nearest.available():
        pytest.skip("no C compiler: the grid falls back to the k-d tree")
    for trial, p, q in _cases():
        grid = nearest.TrackGrid(p[:, 0], p[:, 1])
        assert grid.grid is not None and grid.start[-1] == len(p)
        nx, ny = grid.grid[:2]
        assert nx * ny <= 3 * len(p) + 3, trial                      # bounded, however thin the track
        assert np.array_equal(grid.distances(q[:, 0], q[:, 1]), cKDTree(p).query(q)[0]), trial


def test_track_grid_without_a_compiler_is_the_k_d_tree(monkeypatch):
    monkeypatch.setattr(nearest, "_lib", None)
    monkeypatch.setattr(nearest, "_error", "no C compiler")
    for trial, p, q in list(_cases())[:30]:
        grid = nearest.TrackGrid(p[:, 0], p[:, 1])
        assert grid.grid is None
        assert np.array_equal(grid.distances(q[:, 0], q[:, 1]), cKDTree(p).query(q)[0]), trial
