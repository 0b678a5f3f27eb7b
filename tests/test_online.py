"""The figures of merit computed as a run goes (auvnav.online) equal the batch figures of the whole
run (auvnav.metrics.run_summary) bit for bit, however the rows come in blocks: over real runs of
several systems (navigation, a closed-loop mission, the smoothed track over several 120-s
windows, the time-aligned smoothed error on a recorded t_ref) and over made-up errors that
exercise the edges (NaN, spikes, blocks of one row)."""

import math
import random

import numpy as np
import pytest

from auvnav.cosim import ssp
from auvnav.cosim.master import simulate_system
from auvnav.cosim.paths import SYSTEMS_DIR
from auvnav.commands import run_parameters
from auvnav.cosim.results import Result, Thinned
from auvnav.metrics import FIGURES, MISSION_FIGURES, run_summary
from auvnav.online import ExactSum, OnlineFigures

H = 0.0225
N = 400         # the Smoother's default window


def with_t_ref(r: Result, n: int = N) -> Result:
    """The run with a ``smoother.t_ref`` column: the centre of the Smoother's causal window of the
    last n samples (of the samples so far while it fills)."""
    t = r.time
    k = np.arange(len(t))
    t_ref = np.where(k >= n - 1, t - (n - 1) / 2 * H, (t[0] + t) / 2)
    return Result(t, {**r.columns, "smoother.t_ref": t_ref}, r.meta)


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])) for k in a)


def online(r: Result, params, sizes) -> tuple[dict, OnlineFigures]:
    names = list(r.columns)
    data = np.column_stack([r.time] + [r[n] for n in names])
    o = OnlineFigures(names, params)
    i = 0
    for size in sizes:
        if i >= len(data):
            break
        o.update(data[i:i + size])
        i += size
    o.update(data[i:])
    return o.figures(), o


def _blocks(seed):
    rng = random.Random(seed)
    return [rng.choice([1, 2, 7, 999, 1000, 4096]) for _ in range(100_000)]


@pytest.mark.parametrize("system, stop, extra", [
    ("pool", 300.0, {"vehicle.turn1_stop": 1e9}),
    pytest.param("pool-survey", 300.0, {}, marks=pytest.mark.slow),
    pytest.param("harbour", 260.0, {}, marks=pytest.mark.slow)])
def test_online_figures_equal_the_batch_figures_bit_for_bit(fmu_dir, system, stop, extra):
    path = SYSTEMS_DIR / system
    r = with_t_ref(simulate_system(path, build_dir=fmu_dir, stop_time=stop, echo_log=False, parameters=extra))
    params = run_parameters(ssp.read_system(path), extra)
    ref = run_summary(r, params)
    assert set(FIGURES) <= set(ref) and all(math.isfinite(ref[k]) for k in ("rms_after_2_scans",
                                                                               "smoothed_track_distance_rms",
                                                                               "smoothed_aligned_rms"))
    if system == "pool-survey":
        assert set(MISSION_FIGURES) <= set(ref) and math.isfinite(ref["mission_cross_track_rms"])
        # the strict settling time is the mission's (measured 1.755 s): with its turns inside the
        # rudder budget the survey's error never leaves the 0.3 ft band after the first scan (at 30
        # deg of rudder in its turns it ended above it, and settling_time was NaN: "never")
        assert ref["settling_time"] == ref["mission_settling_time"] < 9.0 and ref["mission_unsettled"] == 0.0
    for sizes in ([1000] * 10_000, [4096] * 10_000, _blocks(1), _blocks(2)):
        got, o = online(r, params, sizes)
        assert same(got, ref), {k: (ref[k], got[k]) for k in ref if not same({k: ref[k]}, {k: got[k]})}
    # aligned at t_ref the smoothed estimate is about as good as the raw one (measured 1.1-1.35x on
    # pool and pool-survey, 0.96x on the harbour, where the track distance says 0.37x: it hides
    # what the lag costs); at the same instant (no alignment) it is 1.40-1.42 ft off
    assert ref["smoothed_aligned_rms"] <= 1.5 * ref["rms_after_1_scan"]
    assert ref["smoothed_track_distance_rms"] < ref["smoothed_aligned_rms"]
    lag0 = run_summary(Result(r.time, {**r.columns, "smoother.t_ref": r.time}, r.meta), params)
    assert lag0["smoothed_aligned_rms"] > 5 * ref["smoothed_aligned_rms"]
    # without the column the figure is NaN (online and batch)
    plain = Result(r.time, {k: v for k, v in r.columns.items() if k != "smoother.t_ref"}, r.meta)
    got, _ = online(plain, params, [1000] * 10_000)
    assert math.isnan(run_summary(plain, params)["smoothed_aligned_rms"]) and math.isnan(got["smoothed_aligned_rms"])


def test_online_figures_at_the_edges():
    """NaN errors, a late spike, a run of one row, of two, a NaN t_ref and one later than t."""
    rng = np.random.default_rng(5)
    n = 30_000
    t = np.arange(n) * H
    xt, yt = 5 + 3 * np.cos(t / 20), 5 + 3 * np.sin(t / 20)
    xe, ye = xt + rng.normal(0, 0.1, n), yt + rng.normal(0, 0.1, n)
    xe[12_000:12_050] = np.nan                          # the estimate NaN for a while
    xe[-3] += 40.0                                      # a late spike
    t_ref = t - 4.4775
    t_ref[100] = np.nan
    t_ref[200] = t[200] + 1.0                           # later than t: NaN
    cols = {"vehicle.x": xt, "vehicle.y": yt, "navigator.x": xe, "navigator.y": ye,
            "navigator.correction": (t > 3.3).astype(float), "smoother.x": xe, "smoother.y": ye,
            "smoother.t_ref": t_ref}
    for rows in (1, 2, 89, 12_100, n):
        r = Result(t[:rows], {k: v[:rows] for k, v in cols.items()}, {})
        ref = run_summary(r)
        for sizes in ([1] * 3000 + [1000] * n, [1000] * n, _blocks(rows)):
            got, _ = online(r, None, sizes)
            assert same(got, ref), (rows, ref, got)


def test_exact_sum_is_math_fsum():
    rng = np.random.default_rng(3)
    parts = [rng.normal(0, 1, 5000) * 10.0 ** rng.integers(-300, 300, 5000), np.array([5e-324, -5e-324, 1e300, 3e-310,
             -1e300, 1.0, 1e-16, 1e-16]), rng.normal(0, 1e-3, 777), np.zeros(3)]
    s = ExactSum()
    for p in parts:
        s.add(p)
    allv = np.concatenate(parts)
    assert s.value() == math.fsum(allv.tolist()) and s.n == len(allv)
    s.add([math.inf])
    assert s.value() == math.inf
    s.add([math.nan])
    assert math.isnan(s.value())


def test_thinned_rows_keep_every_kth_row_and_the_last():
    data = np.arange(10_007, dtype=float)[:, None] * [1.0, -1.0]
    th = Thinned(2, limit=1000)
    for i in range(0, len(data), 333):
        th.add(data[i:i + 333])
    rows = th.rows()
    assert th.stride == 16 and np.array_equal(rows[:-1, 0], np.arange(0, 10_007, 16)) and rows[-1, 0] == 10_006
    assert np.array_equal(rows[:, 1], -rows[:, 0])
    small = Thinned(2, limit=1000)
    small.add(data[:1000])
    assert small.stride == 1 and np.array_equal(small.rows(), data[:1000])


def test_hold_time_online_equals_batch():
    """When the mission's navigation settled (the values <= threshold for a scan) and the share
    above after it, over series with excursions of every length, in blocks of any size."""
    from auvnav.metrics import hold_time
    from auvnav.online import Hold

    rng = np.random.default_rng(11)
    for case in range(40):
        n = int(rng.integers(1, 3000))
        t = np.arange(n) * H
        v = np.where(rng.random(n) < rng.choice([0.0, 0.001, 0.01, 0.2]), 1.0, 0.1)
        v[: int(rng.integers(0, n))] = 1.0 if case % 3 == 0 else v[0]
        if case % 5 == 0:
            v[rng.integers(0, n)] = np.nan
        settled = hold_time(t, v, 0.3, 9.0)
        after = v[t >= settled] if settled == settled else np.empty(0)
        share = 100.0 * np.count_nonzero(~(after <= 0.3)) / len(after) if len(after) else float("nan")
        for size in (1, 7, 400, 5000):
            h = Hold(0.3, 9.0)
            for i in range(0, n, size):
                h.add(t[i:i + size], v[i:i + size])
            got = h.value()
            assert same({"s": got[0], "u": got[1]}, {"s": settled, "u": share}), (case, size, got, settled, share)
