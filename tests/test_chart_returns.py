"""auvnav.chart_returns: the returns off one true surface and whether the navigator corrected
them on its chart, watched without changing the run (thesis Fig. 3.8's near cylinder)."""

import numpy as np
import pytest

from auvnav.chart_returns import chart_corrections_run, watch_chart_corrections
from auvnav.pipeline import NavigationChain

from test_mapping import params

H = 0.0225


@pytest.mark.parametrize("learn", [False, True])
def test_watching_the_returns_leaves_the_run_bit_for_bit(learn):
    """The watched run's every column equals the unwatched run's bit for bit, and so does the
    RMS x error after 18 s; the watch sees the cylinder (world[2], code 20) on returns at ping
    times; without learning every return after two scans is corrected on the chart (the
    thesis's erroneous correction), with learning most of them no longer are."""
    plain = NavigationChain(params("pool-unmodeled-near-learn", 1, learn_map=learn)).run(72.0)
    ch = NavigationChain(params("pool-unmodeled-near-learn", 1, learn_map=learn))
    seen = watch_chart_corrections(ch, 20)
    watched = ch.run(72.0)
    assert all(np.array_equal(plain[k].view(np.uint64), watched[k].view(np.uint64)) for k in plain)
    rms, seen2, _ = chart_corrections_run(NavigationChain(params("pool-unmodeled-near-learn", 1, learn_map=learn)), 20)
    m = plain["time"] >= 18.0
    assert rms == float(np.sqrt(np.mean((plain["navigator.x"][m] - plain["vehicle.x"][m]) ** 2)))
    assert seen2 == seen and len(seen) > 40
    assert all(0.0 < t <= 72.0 and abs(t / H - round(t / H)) < 1e-6 for t, _ in seen)
    late = [c for t, c in seen if t >= 18.0]
    if learn:
        assert sum(late) < len(late) / 2, (sum(late), len(late))
    else:
        assert all(late)
