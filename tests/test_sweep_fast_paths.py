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


def _same(a: float, b: float) -> bool:
    import math

    return a == b or (math.isnan(a) and math.isnan(b))


def test_the_c_figures_fsum_is_math_fsum_bit_for_bit_overflow_and_nan_included():
    """cfigures.fsum_squares (the C figures' RMS sums: error-free extraction, else CPython's own
    partials) against math.fsum of the squares: values over many binades, rounding ties,
    subnormals, NaN and inf, and sums past the largest float (OverflowError, as fsum)."""
    import math

    from auvnav.cosim import cfigures

    if not cfigures.available():
        pytest.skip("no C compiler: the figures stay in numpy")

    def outcome(f, v):
        try:
            return "ok", f(v)
        except OverflowError:
            return "overflow", None

    rng = np.random.default_rng(3)
    seen = set()
    for trial in range(4000):
        n = int(rng.integers(0, 3000)) if trial % 10 else int(rng.integers(0, 5))
        kind = trial % 7
        if kind == 0:
            v = rng.random(n)
        elif kind == 1:
            v = rng.random(n) ** 8 * 10.0 ** float(rng.integers(-150, 150))
        elif kind == 2:
            v = np.exp(rng.normal(size=n) * 20)
        elif kind == 3:
            v = rng.integers(0, 10, n) / 8.0                                    # exact halves: ties
        elif kind == 4:
            v = rng.random(n) * rng.choice([1e-310, 1e-160, 1e150, 1e154, 1.0], n)
        elif kind == 5:
            v = np.full(n, 2.0 ** 511) * rng.random(n) * rng.choice([1.0, 2.0, 4.0], n)   # sums past 1.8e308
        else:
            v = rng.random(n)
            if n:
                v[rng.integers(0, n, 3)] = rng.choice([np.nan, np.inf, -np.inf, 1e200], 3)
        with np.errstate(over="ignore"):
            want = outcome(lambda x: math.fsum((x * x).tolist()), v)
        got = outcome(cfigures.fsum_squares, v)
        seen.add(want[0])
        assert want[0] == got[0] and (want[0] != "ok" or _same(want[1], got[1])), (trial, want, got)
    assert seen == {"ok", "overflow"}


def test_the_c_navigation_figures_equal_the_metrics_bit_for_bit():
    """cfigures.nav_figures (start, final, RMS after 1 and 2 scans, the largest after 1 scan, the
    convergence and settling times) against auvnav.metrics.summary on error series built to put
    the running median's windows on the threshold (odd and even windows, ties of the two middle
    values), NaN and inf estimates, one and two samples."""
    from auvnav import metrics as m
    from auvnav.cosim import cfigures
    from auvnav.cosim.runrow import _window

    if not cfigures.available():
        pytest.skip("no C compiler: the figures stay in numpy")
    rng = np.random.default_rng(4)
    near = [0.1, 0.2, m.THRESHOLD, 0.4, 0.5, np.nextafter(m.THRESHOLD, 0), np.nextafter(m.THRESHOLD, 1)]
    for trial in range(600):
        n = int(rng.integers(1, 600)) if trial % 20 else int(rng.integers(1, 3))
        t = np.arange(n) * rng.choice([0.0225, 0.1, 0.25, 1 / 3, 0.5])
        xt, yt = np.cumsum(rng.normal(size=(2, n)), axis=1)
        e = rng.choice(near, size=n) if trial % 2 else np.abs(rng.normal(m.THRESHOLD, 0.05, size=n))
        angle = rng.random(n) * 2 * np.pi
        xe, ye = xt + e * np.cos(angle), yt + e * np.sin(angle)
        if trial % 5 == 0 and n > 2:
            xe[rng.integers(0, n)] = rng.choice([np.nan, np.inf])
        if trial % 7 == 0:
            xe, ye = xt + e, yt.copy()                                        # errors exactly e
        want = m.summary(t, xt, yt, xe, ye)
        got = cfigures.nav_figures(t, xt, yt, xe, ye, _window(t), m.SCAN - 1e-9, 2 * m.SCAN - 1e-9, m.THRESHOLD)
        assert np.array_equal(got.pop("error"), m.position_error(t, xt, yt, xe, ye), equal_nan=True), trial
        for name in cfigures.NAV:
            assert _same(got[name], want[name]), (trial, name, got[name], want[name])


def test_the_c_aligned_rms_equals_the_metrics_bit_for_bit():
    """cfigures.aligned_rms (np.interp of the track at the smoother's t_ref, in C) against
    rms_after(aligned_error(...)): t_ref before the start, after t, on a sample time, NaN, the
    track with NaN and inf in it, one-sample runs; a time column that does not increase: None."""
    from auvnav import metrics as m
    from auvnav.cosim import cfigures

    if not cfigures.available():
        pytest.skip("no C compiler: the figures stay in numpy")
    rng = np.random.default_rng(5)
    for trial in range(500):
        n = int(rng.integers(2, 500))
        t = np.arange(n) * rng.choice([0.0225, 0.1, 1 / 3]) + rng.choice([0.0, 5.0])
        xt, yt = np.cumsum(rng.normal(size=(2, n)), axis=1)
        xs, ys = xt + rng.normal(size=n) * 0.1, yt + rng.normal(size=n) * 0.1
        t_ref = t - rng.choice([0.0, 0.5, 4.5, 100.0], size=n) + rng.normal(size=n) * (trial % 3 == 0)
        if trial % 4 == 0:
            t_ref[rng.integers(0, n, 3)] = t[rng.integers(0, n, 3)]          # on a sample time
        if trial % 5 == 0:
            t_ref[rng.integers(0, n)] = np.nan
        if trial % 7 == 0:
            xt[rng.integers(0, n)] = rng.choice([np.nan, np.inf])
        want = m.rms_after(t, m.aligned_error(t, xt, yt, xs, ys, t_ref), m.SCAN)
        got = cfigures.aligned_rms(t, xt, yt, xs, ys, t_ref, m.SCAN - 1e-9)
        assert _same(got, want), (trial, got, want)
    t = np.array([0.0, 1.0, 1.0, 2.0])
    assert cfigures.aligned_rms(t, t, t, t, t, t, 0.0) is None


def test_result_rows_keeping_some_columns_equal_the_whole_result_s():
    """ResultRows(names, keep=...) (a sweep worker's sink) against ResultRows of every column:
    records one by one and blocks mixed, in order; the kept columns only; no record at all."""
    from auvnav.cosim.results import ResultRows

    names = ["a.x", "a.y", "b.z", "c.w"]
    rng = np.random.default_rng(6)
    whole, kept = ResultRows(names), ResultRows(names, keep=("a.y", "c.w", "d.none"))
    for sink in (whole, kept):
        sink.append((0.0, [1.0, 2.0], [3.0], [4.0]))
    for k in range(3):
        times, block = np.arange(5) + 5.0 * k + 1, rng.normal(size=(5, 4))
        record = (20.0 + k, list(rng.normal(size=2)), [rng.normal()], [rng.normal()])
        for sink in (whole, kept):
            sink.append_block(times, block)
            sink.append(record)
    a, b = whole.close({"m": 1}), kept.close({"m": 1})
    assert len(a) == len(b) == len(kept) == 19 and list(b.columns) == ["a.y", "c.w"] and b.meta == {"m": 1}
    assert np.array_equal(a.time, b.time) and all(np.array_equal(a[n], b[n]) for n in b.columns)
    empty = ResultRows(names, keep=("b.z",)).close({})
    assert len(empty) == 0 and list(empty.columns) == ["b.z"]
