"""The figures of merit of :mod:`auvnav.metrics` computed as a run goes, in memory bounded by
their windows, not by the run: fed one block of rows at a time (:class:`OnlineFigures`, what
``auvnav run`` hangs on its results stream), they equal :func:`auvnav.metrics.run_summary` of the
whole run bit for bit, however the rows are cut into blocks.

* RMS figures: the exact sum of the squares (:class:`ExactSum`, a Python integer), rounded once
  at the end as ``math.fsum`` rounds, so the order of the samples does not matter;
* largest and smallest values, first times, the last value: running;
* the convergence time: the time after the latest sample above the threshold;
* the settling time: the same on the trailing 1-s running median, from the last second of the
  error kept between blocks (``np.median`` of the same windows);
* the smoothed track distance (:func:`auvnav.metrics.track_distance` within
  :data:`~auvnav.metrics.TRACK_WINDOW`): each 120-s block of estimates judged, once the track has
  passed one window beyond it, against the track from one window before it, so three windows of
  the track are kept (about 16,000 rows at 0.0225 s); the nearest points from a grid of the
  track searched in C (:class:`auvnav.cosim.nearest.TrackGrid`, the k-d tree's distances bit for
  bit);
* the time-aligned smoothed error (:func:`auvnav.metrics.aligned_error`): the track kept back to
  the earliest time an estimate may still refer to: the smallest ``t_ref`` of the last block, or
  the latest time less the largest lag seen (a ``t_ref`` earlier than that would be NaN, never
  wrong; the Smoother's never is);
* the mission figures (:func:`auvnav.metrics.mission_figures`): per sample, with the same sums;
  when the navigation settled (:func:`auvnav.metrics.hold_time`): the start of the latest run of
  samples within the threshold, until it has held for a scan.
"""

from __future__ import annotations

import math

import numpy as np

from . import metrics as m

#: the scale of :class:`ExactSum`'s integer: every float64 times 2**1126 is an integer
_SCALE = 1126


class ExactSum:
    """The sum of float64 values, exactly: a Python integer in units of 2**-1126 (and the sum of
    the non-finite values apart); :meth:`value` rounds it once to the nearest float, which is
    what ``math.fsum`` of the same values gives. ``n`` counts the values."""

    def __init__(self):
        self.acc = 0
        self.special = 0.0           # the sum of the infinite and NaN values (0.0 while none)
        self.n = 0

    def add(self, values) -> None:
        v = np.asarray(values, dtype=float).ravel()
        self.n += v.size
        finite = np.isfinite(v)
        if not finite.all():
            self.special = self.special + float(np.sum(v[~finite]))
            v = v[finite]
        mant, ex = np.frexp(v)                         # v = mant * 2**ex, 0.5 <= |mant| < 1
        ints = (mant * 2.0 ** 53).astype(np.int64)     # exact: 53 bits
        shift = ex.astype(np.int64) + (_SCALE - 53)    # v * 2**1126 = ints * 2**shift, shift >= 0
        order = np.argsort(shift, kind="stable")
        shift, ints = shift[order], ints[order]
        cuts = np.flatnonzero(np.diff(shift)) + 1
        for s, part in zip(shift[np.r_[0, cuts]] if len(shift) else (), np.split(ints, cuts)):
            self.acc += sum(part.tolist()) << int(s)

    def value(self) -> float:
        if self.special != 0.0 or self.special != self.special:
            return self.special
        try:
            return self.acc / (1 << _SCALE)            # int / int: correctly rounded
        except OverflowError:
            return math.inf if self.acc > 0 else -math.inf


class RunningRms:
    """:func:`auvnav.metrics.rms` of every value added."""

    def __init__(self):
        self.sum = ExactSum()

    def add(self, values) -> None:
        v = np.asarray(values, dtype=float)
        self.sum.add(v * v)

    def value(self) -> float:
        return math.sqrt(self.sum.value() / self.sum.n) if self.sum.n else float("nan")


class Extreme:
    """np.max (``np.maximum``) or np.min of every value added: NaN once any is NaN, NaN for none."""

    def __init__(self, fn=np.maximum):
        self.fn, self.v = fn, None

    def add(self, values) -> None:
        values = np.asarray(values, dtype=float)
        if values.size:
            r = self.fn.reduce(values)
            self.v = r if self.v is None else self.fn(self.v, r)

    def value(self) -> float:
        return float("nan") if self.v is None else float(self.v)


class Convergence:
    """:func:`auvnav.metrics.convergence_time`: the time after the latest sample that is not
    <= threshold (the first time if there is none, NaN if it is the last)."""

    def __init__(self, threshold: float):
        self.threshold = threshold
        self.t = None            # the answer so far
        self.pending = False     # the latest sample was above: the answer is the next sample's time

    def add(self, t, values) -> None:
        if not len(t):
            return
        if self.t is None and not self.pending:
            self.t = float(t[0])
        above = np.nonzero(~(np.asarray(values) <= self.threshold))[0]
        if above.size:
            j = above[-1]
            self.pending = j == len(t) - 1
            self.t = None if self.pending else float(t[j + 1])
        elif self.pending:
            self.pending, self.t = False, float(t[0])

    def value(self) -> float:
        return float("nan") if self.t is None else self.t


class Hold:
    """:func:`auvnav.metrics.hold_time` (the first time from which the values stay <= threshold
    for ``hold`` s, or to the end) and the share of the samples from it on that are above."""

    def __init__(self, threshold: float, hold: float):
        self.threshold, self.hold = threshold, hold
        self.cand = None             # the start of the current run of samples <= threshold
        self.since = 0               # samples since cand
        self.settled = None
        self.after = self.above = 0  # samples from the settling time on, and of them above

    def add(self, t, values) -> None:
        t, values = np.asarray(t, dtype=float), np.asarray(values)
        up = ~(values <= self.threshold)
        if self.settled is not None:
            self.after += len(t)
            self.above += int(np.count_nonzero(up))
            return
        pos = 0
        for a in np.nonzero(up)[0]:
            if self.cand is None and pos < a:
                self.cand, self.since = float(t[pos]), 0
            if self.cand is not None:
                self.since += a - pos
                if t[a] - self.cand >= self.hold - 1e-9:     # held long enough: settled at cand
                    self.settled = self.cand
                    self.after = self.since + len(t) - a
                    self.above = int(np.count_nonzero(up[a:]))
                    return
            self.cand, pos = None, a + 1
        if pos < len(t):
            if self.cand is None:
                self.cand, self.since = float(t[pos]), 0
            self.since += len(t) - pos

    def value(self) -> tuple[float, float]:
        settled = self.settled if self.settled is not None else self.cand
        if settled is None:
            return float("nan"), float("nan")
        after, above = (self.after, self.above) if self.settled is not None else (self.since, 0)
        return settled, 100.0 * above / after if after else float("nan")


class RunningMedian:
    """The error's trailing running median of :func:`auvnav.metrics.figures_of_merit` (n samples,
    n from the first step; before the start the first value repeated), block by block: the
    medians of each block go to ``sink(t, medians)``."""

    def __init__(self, sink):
        self.sink = sink
        self.n = None
        self.tail = None           # the last n - 1 values
        self.held = None           # the first sample, until the second tells the step

    def add(self, t, e) -> None:
        t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
        if self.n is None:
            if self.held is not None:
                t, e = np.r_[self.held[0], t], np.r_[self.held[1], e]
                self.held = None
            if len(t) < 2:
                self.held = (t, e) if len(t) else None
                return
            self._begin(t, e)
        self._medians(t, e)

    def _begin(self, t, e) -> None:
        self.n = max(1, int(round(1.0 / (t[1] - t[0]))))
        self.tail = np.full(self.n - 1, e[0])

    def _medians(self, t, e) -> None:
        ext = np.concatenate([self.tail, e])
        windows = np.lib.stride_tricks.sliding_window_view(ext, self.n)
        med = np.empty(len(windows))
        for i in range(0, len(windows), 8192):
            med[i:i + 8192] = np.median(windows[i:i + 8192], axis=1)
        self.tail = ext[len(ext) - (self.n - 1):].copy() if self.n > 1 else ext[:0]
        self.sink(t, med)

    def finish(self) -> None:
        if self.n is None and self.held is not None:     # one sample: a window of 1
            t, e = self.held
            self.held, self.n, self.tail = None, 1, np.empty(0)
            self._medians(t, e)


class TrackDistance:
    """:func:`auvnav.metrics.track_distance` with a window (the estimate and the track on the
    same time column), block by block: the distances go to ``sink(t, d)`` as each block of
    ``window`` of estimates is judged (once the track has passed one window beyond it, or at
    :meth:`finish`), in order. Keeps the rows from one window before the oldest block not judged."""

    def __init__(self, window: float, sink, nearest_into=None):
        self.window, self.sink = window, sink
        self.nearest_into = m._nearest_into if nearest_into is None else nearest_into
        self.start = None
        self.b = 0                                   # the oldest block not judged
        self.rows = np.empty((0, 5))                 # t, x_true, y_true, x_est, y_est

    def add(self, t, xt, yt, xe, ye) -> None:
        if not len(t):
            return
        if self.start is None:
            self.start = t[0]
        self.rows = np.concatenate([self.rows, np.column_stack([t, xt, yt, xe, ye])])
        while self.rows[-1, 0] >= self.start + (self.b + 2) * self.window:
            self._judge(self.b)

    def _judge(self, b: int) -> None:
        r, w, start = self.rows, self.window, self.start
        block = np.floor((r[:, 0] - start) / w).astype(int)
        q = np.nonzero(block == b)[0]
        if len(q):
            lo, hi = np.searchsorted(r[:, 0], [start + (b - 1) * w, start + (b + 2) * w])
            d = np.full(len(r), np.nan)
            self.nearest_into(d, q, r[lo:hi, 1], r[lo:hi, 2], r[:, 3], r[:, 4])
            self.sink(r[q, 0], d[q])
        self.b = b + 1
        keep = np.searchsorted(r[:, 0], start + (self.b - 1) * w)
        self.rows = r[keep:]

    def finish(self) -> None:
        while self.start is not None and len(self.rows):
            block = np.floor((self.rows[-1, 0] - self.start) / self.window)
            if self.b > block:
                break
            self._judge(self.b)


class AlignedError:
    """:func:`auvnav.metrics.aligned_error` block by block (the estimate's ``t_ref`` at most its
    own time): the errors go to ``sink(t, d)``. The track is kept back to the earliest time an
    estimate may still refer to (module docstring)."""

    def __init__(self, sink):
        self.sink = sink
        self.track = np.empty((0, 3))                # t, x_true, y_true
        self.trimmed = False
        self.lag = 0.0                               # the largest t - t_ref seen

    def add(self, t, xt, yt, xe, ye, t_ref) -> None:
        if not len(t):
            return
        tr = self.track = np.concatenate([self.track, np.column_stack([t, xt, yt])])
        px, py = np.interp(t_ref, tr[:, 0], tr[:, 1]), np.interp(t_ref, tr[:, 0], tr[:, 2])
        d = np.hypot(np.asarray(xe) - px, np.asarray(ye) - py)
        d[~(t_ref <= t)] = np.nan
        if self.trimmed:
            d[t_ref < tr[0, 0]] = np.nan             # earlier than the track kept: never a wrong number
        self.sink(t, d)
        ok = np.isfinite(t_ref) & (t_ref <= t)
        if ok.any():
            self.lag = max(self.lag, float(np.max(t[ok] - t_ref[ok])))
            keep_from = min(float(np.min(t_ref[ok])), float(t[-1]) - self.lag)
            j = max(int(np.searchsorted(tr[:, 0], keep_from, side="right")) - 1, 0)
            if j:
                self.track, self.trimmed = tr[j:], True


class _Figures:
    """start, final, the RMS after 1 and 2 scans and from 5 s, the largest after 1 scan,
    convergence and settling of one position error (:func:`auvnav.metrics.summary`)."""

    def __init__(self, threshold: float = m.THRESHOLD):
        self.start = self.final = None
        self.rms = {"rms_after_1_scan": (m.SCAN, RunningRms()), "rms_after_2_scans": (2 * m.SCAN, RunningRms()),
                    "rms_from_5s": (5.0, RunningRms())}
        self.max1 = Extreme()
        self.conv, self.settle = Convergence(threshold), Convergence(threshold)
        self.hold = Hold(threshold, m.SCAN)          # the mission's settling (mission_figures)
        self.median = RunningMedian(self._median)

    def _median(self, t, med) -> None:
        self.settle.add(t, med)
        self.hold.add(t, med)

    def add(self, t, e) -> None:
        if not len(t):
            return
        if self.start is None:
            self.start = float(e[0])
        self.final = float(e[-1])
        for t0, r in self.rms.values():
            r.add(e[t >= t0 - 1e-9])
        self.max1.add(e[t >= m.SCAN - 1e-9])
        self.conv.add(t, e)
        self.median.add(t, e)

    def figures(self) -> dict:
        self.median.finish()
        nan = float("nan")
        out = {name: r.value() for name, (_, r) in self.rms.items()}
        out.update(start_error=nan if self.start is None else self.start,
                   final_error=nan if self.final is None else self.final, max_after_1_scan=self.max1.value(),
                   convergence_time=self.conv.value(), settling_time=self.settle.value())
        return out


class _Mission:
    """:func:`auvnav.metrics.mission_figures` block by block (the navigation figures from
    :class:`_Figures`)."""

    def __init__(self, path, clearance: bool):
        self.path = path
        self.ct_rms, self.ct_max = RunningRms(), Extreme()
        self.mission_time = None
        self.progress = None
        self.clearance = Extreme(np.minimum) if clearance else None
        self.start_clearance = Extreme(np.minimum) if clearance else None

    def add(self, t, xt, yt, element, on_leg, progress, clearance=None) -> None:
        ct = m.cross_track_error(self.path, xt, yt, element)
        legs = (t >= m.SCAN - 1e-9) & (np.asarray(on_leg) > 0.5) & np.isfinite(ct)
        self.ct_rms.add(ct[legs])
        self.ct_max.add(np.abs(ct[legs]))
        done = np.nonzero(progress >= self.path.length * (1.0 - 1e-9))[0]
        if self.mission_time is None and done.size:
            self.mission_time = float(t[done[0]])
        if len(progress):
            self.progress = float(progress[-1])
        if self.clearance is not None:
            late = t >= m.SCAN - 1e-9
            self.clearance.add(clearance[late])
            self.start_clearance.add(clearance[~late])

    def figures(self, nav: dict, hold: Hold) -> dict:
        nan = float("nan")
        settled, unsettled = hold.value()
        f = {"settling_time": settled, "unsettled": unsettled,
             "start_clearance": nan if self.clearance is None else self.start_clearance.value(),"cross_track_rms": self.ct_rms.value(), "cross_track_max": self.ct_max.value(),
             "navigation_rms": nav["rms_after_1_scan"], "navigation_max": nav["max_after_1_scan"],
             "mission_time": nan if self.mission_time is None else self.mission_time,
             "path_completed": 0.0 if self.progress is None else float(self.progress / self.path.length),
             "path_length": float(self.path.length),
             "min_clearance": nan if self.clearance is None else self.clearance.value()}
        return {name: float(f[name.removeprefix("mission_")] if name != "mission_time" else f["mission_time"])
                for name in m.MISSION_FIGURES}


#: the name under which :meth:`OnlineFigures.series` gives the smoothed track distance per row
TRACK_DISTANCE = "smoother:track_distance"


class OnlineFigures:
    """:func:`auvnav.metrics.run_summary` of a run fed as it goes: ``update(block)`` with each
    block of rows (rows, 1 + len(names)), the time first and the columns in the order of
    ``names`` (what :class:`auvnav.cosim.results.ResultStream` hands its observers);
    :meth:`figures` at the end (or whenever: the figures of the rows so far), equal to the batch
    figures of the same rows. ``params`` (component -> {variable: value}) give the guidance's
    path for the mission figures, as for run_summary. ``series_limit``: also keep the smoothed
    track distance per row for drawing, thinned as :class:`~auvnav.thinning.Thinned` thins
    the rows kept with the same limit (so the two line up), :meth:`series`. ``nearest_into``:
    the nearest-point query of the track distance, :func:`auvnav.metrics._nearest_into`'s
    signature and numbers (the master passes :func:`auvnav.cosim.nearest.nearest_into`, the
    same distances bit for bit in C)."""

    def __init__(self, names, params: dict | None = None, series_limit: int | None = None, nearest_into=None):
        from .thinning import Thinned

        self.names = list(names)
        self.col = {n: i + 1 for i, n in enumerate(self.names)}
        self.navigation = all(c in self.col for c in ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y"))
        self.rows = 0
        self.fig = _Figures()
        self.first_correction = None
        self.smoothed = "smoother.x" in self.col and "smoother.y" in self.col
        self.aligned = self.smoothed and "smoother.t_ref" in self.col
        self.track_rms, self.aligned_rms = RunningRms(), RunningRms()
        self._series = Thinned(1, series_limit) if self.smoothed and series_limit is not None else None
        self.track = TrackDistance(m.TRACK_WINDOW, self._track_distance, nearest_into) if self.smoothed else None
        self.align = AlignedError(self._aligned) if self.aligned else None
        self.mission, self._mission_error = None, None
        if self.navigation and "guidance.element" in self.col and params is not None and "guidance" in params:
            from .guidance import build_path

            try:
                self.mission = _Mission(build_path(params["guidance"]), "sonar.clearance" in self.col)
            except ValueError as e:          # raised where run_summary raises it: at the figures
                self._mission_error = e
        # the guidance's x against each candidate, this step's and the previous one's (_guided_on)
        self.guided = {c: [True, True] for c in ("vehicle.x", "navigator.x", "smoother.x") if c in self.col} \
            if "guidance.x" in self.col else None
        self._prev = None

    def _track_distance(self, t, d) -> None:
        self.track_rms.add(d[t >= m.SCAN - 1e-9])
        if self._series is not None:
            self._series.add(d[:, None])

    def _aligned(self, t, d) -> None:
        self.aligned_rms.add(d[t >= m.SCAN - 1e-9])

    def update(self, block) -> None:
        block = np.asarray(block, dtype=float)
        if not len(block):
            return
        self._guidance(block)
        self.rows += len(block)
        if not self.navigation:
            return
        c = self.col
        t, xt, yt = block[:, 0], block[:, c["vehicle.x"]], block[:, c["vehicle.y"]]
        e = m.position_error(t, xt, yt, block[:, c["navigator.x"]], block[:, c["navigator.y"]])
        self.fig.add(t, e)
        if "navigator.correction" in c and self.first_correction is None:
            hit = np.nonzero(block[:, c["navigator.correction"]] > 0)[0]
            if hit.size:
                self.first_correction = float(t[hit[0]])
        if self.smoothed:
            xs, ys = block[:, c["smoother.x"]], block[:, c["smoother.y"]]
            self.track.add(t, xt, yt, xs, ys)
            if self.aligned:
                self.align.add(t, xt, yt, xs, ys, block[:, c["smoother.t_ref"]])
        if self.mission is not None:
            self.mission.add(t, xt, yt, block[:, c["guidance.element"]], block[:, c["guidance.on_leg"]],
                             block[:, c["guidance.progress"]],
                             block[:, c["sonar.clearance"]] if "sonar.clearance" in c else None)

    def _guidance(self, block) -> None:
        """np.array_equal(g[1:], c[1:]) and np.array_equal(g[1:], c[:-1]), row by row."""
        if self.guided is None:
            return
        g = block[:, self.col["guidance.x"]]
        prev = self._prev
        for name, flags in self.guided.items():
            col = block[:, self.col[name]]
            before = np.r_[prev[name], col[:-1]] if prev is not None else col[:-1]
            now_g, now_c = (g, col) if prev is not None else (g[1:], col[1:])
            flags[0] = flags[0] and bool(np.all(now_g == now_c))
            flags[1] = flags[1] and bool(np.all(now_g == before))
        self._prev = {name: block[-1, self.col[name]] for name in self.guided}

    def guided_on(self) -> str:
        """Which position the guidance's x input follows, as the CLI's summary says it."""
        if self.guided is None:
            return "its x, y inputs"
        what = {"vehicle.x": "the true position", "navigator.x": "the estimate", "smoother.x": "the smoothed estimate"}
        for name, (same, previous) in self.guided.items():
            if same or previous:
                return what[name]
        return "its x, y inputs"

    def figures(self) -> dict:
        """The figures by name, as :func:`auvnav.metrics.run_summary` gives them ({} for a run
        without a vehicle and a navigator)."""
        if not self.navigation:
            return {}
        if self._mission_error is not None:
            raise self._mission_error
        if self.track is not None:
            self.track.finish()
        out = self.fig.figures()
        out["first_correction"] = float("nan") if self.first_correction is None else self.first_correction
        out["smoothed_track_distance_rms"] = self.track_rms.value() if self.smoothed else float("nan")
        out["smoothed_aligned_rms"] = self.aligned_rms.value() if self.aligned else float("nan")
        fig = {name: float(out[name]) for name in m.FIGURES}
        if self.mission is not None:
            fig.update(self.mission.figures(out, self.fig.hold))
        return fig

    def series(self) -> dict:
        """{TRACK_DISTANCE: the thinned smoothed track distance} once :meth:`figures` has run ({}
        without a smoother or a series_limit)."""
        return {TRACK_DISTANCE: self._series.rows()[:, 0]} if self._series is not None else {}
