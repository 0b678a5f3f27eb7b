"""The sweep figures' cheap parts against what run_summary computes: the nearest-point query
(auvnav/cosim/nearest.py) against scipy's k-d tree, which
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


def test_the_sweeps_exact_sum_is_math_fsum_bit_for_bit():
    """runrow._exact_sum (the sweep's RMS sums) against math.fsum (auvnav.metrics.rms): values
    spread over many binades, ties, zeros, subnormals, near overflow; None (the caller then calls
    fsum) only where it needs more passes."""
    import math

    from auvnav.cosim.runrow import _exact_sum, _rms_after
    from auvnav.metrics import rms_after

    rng = np.random.default_rng(0)
    answered = 0
    for trial in range(6000):
        n = int(rng.integers(0, 4000)) if trial % 10 else int(rng.integers(0, 5))
        kind = trial % 6
        if kind == 0:
            v = rng.random(n)
        elif kind == 1:
            v = rng.random(n) ** 8 * 10.0 ** float(rng.integers(-30, 30))
        elif kind == 2:
            v = np.exp(rng.normal(size=n) * 20)
        elif kind == 3:
            v = (rng.integers(0, 10, n) / 8.0) ** 2                     # exact halves: rounding ties
        elif kind == 4:
            v = rng.random(n) * rng.choice([1e-310, 1e-160, 1e150, 1e300, 1.0], n)
        else:
            v = np.full(n, 2.0 ** 1023) * rng.random(n) + np.nextafter(0, 1)
        got = _exact_sum(v)
        if got is not None:
            answered += 1
            assert got == math.fsum(v.tolist()), trial
    assert answered > 3000
    t = np.arange(3000) * 0.0225
    for e in (rng.random(3000), np.r_[rng.random(2999), np.nan], np.r_[rng.random(2999), 1e200], np.zeros(3000),
              rng.random(3000) * 1e-170):
        for t0 in (9.0, 18.0, 1e9):
            a, b = _rms_after(t, e, t0), rms_after(t, e, t0)
            assert a == b or (math.isnan(a) and math.isnan(b))


def test_the_nonfinite_block_check_finds_the_row_the_row_check_finds():
    """The C loop's chunk check for a NaN or inf (one sum of the block first) against the check
    row by row: a NaN, an inf, -inf and inf in one row, finite values whose sum overflows (no
    stop), and a clean block."""
    from auvnav.cosim import checks

    names = [["a.x", "a.y"], ["b.z"]]
    layout = checks.RowLayout([2, 1], [1, 0])
    check = checks.nonfinite_check(names)
    rng = np.random.default_rng(2)
    for row, col, value in ((None, None, None), (5, 0, np.nan), (0, 2, np.inf), (99, 1, -np.inf), (40, 0, 1e308)):
        rows = rng.normal(size=(100, 4))
        if row is not None:
            rows[row, col] = value
            if value == 1e308:
                rows[row, 1] = 1e308                             # finite, but the sum overflows
            rows[row + 1 if row < 99 else 0, 3] = np.nan         # an input: never a stop
        times = np.arange(100) * 0.1
        by_row = next(((i, m) for i in range(100) if (m := check(times[i], *layout.split(rows[i]))) is not None), None)
        assert check.block(times, rows, layout) == by_row
        if value is not None and value != 1e308:
            assert by_row[0] == row and "diverged:" in by_row[1]
        else:
            assert by_row is None
