"""The map learning's fits in C (fmus/Navigator/native/learn_*.h) against the Python ones
(auvnav/fitting.py, features.py, promotion.py), on the calls a real run makes: the Python learner
runs pool-unmodeled-learn, harbour-uncharted (its quay off the chart: wall segments) and the
obstacle field of seed 4, every call of the fits recorded (tests/test_native_fitting.py), and each
call is timed again in Python and in C.

    python benchmarks/native_fitting.py            # best of 5 rounds
    python benchmarks/native_fitting.py --rounds 9

Prints per kind of call (fit_circle from Kasa's start as a cluster's fit, fit_circle from the
feature's values as a refit, _fit_cluster, _components of the evidence buffer, fit_segment): the
calls, their points, the time per call in Python, in C called through ctypes, in C in a loop
(the cost inside the native Navigator), and the ratios. The C is built with the FMUs' flags
(-O2 -ffp-contract=off). Every C result is checked equal to the Python's first.
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common import REPO, machine

sys.path.insert(0, str(REPO / "tests"))
import test_native_fitting as t  # noqa: E402

from auvnav import fitting, promotion  # noqa: E402


def best(fn, reps: int, rounds: int) -> float:
    """The best over rounds of the mean time of one of ``reps`` calls (s)."""
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        times.append((time.perf_counter() - t0) / reps)
    return min(times)


def c_loop(fn, reps: int, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn(reps)
        times.append((time.perf_counter() - t0) / reps)
    return min(times)


def circle_calls(probe, calls, rounds):
    py = c_via = c_in = 0.0
    points = []
    for args, kw in calls:
        x, y = args
        start, it, sigma, rp = kw.get("start"), kw.get("iterations", 12), kw.get("sigma"), kw.get("radius_prior")
        t.check_fit_circle(probe, x, y, start, it, sigma, rp)
        xa, ya, sa, sg, ra = (probe.arr(v) for v in (x, y, start, sigma, rp))
        out = np.zeros(13)
        ptrs = [probe.ptr(v) for v in (xa, ya, sa)] + [it, probe.ptr(sg), probe.ptr(ra), probe.ptr(out)]
        reps = max(20, 20000 // len(x))
        py += best(lambda: fitting.fit_circle(x, y, start=start, iterations=it, sigma=sigma, radius_prior=rp),
                   max(5, reps // 20), rounds)
        c_via += best(lambda: probe.fit_circle(x, y, start, it, sigma, rp), reps, rounds)
        c_in += c_loop(lambda r: probe.dll.fp_repeat_fit_circle(r, len(x), *ptrs), reps * 10, rounds)
        points.append(len(x))
    n = len(calls)
    return n, points, py / n, c_via / n, c_in / n


def cluster_calls(probe, calls, rounds):
    py = c_in = 0.0
    points = []
    for learner, p, ping in calls:
        t.check_fit_cluster(probe, learner, p, ping)
        kind, coef = probe.chart(learner._test_slots)
        params = probe.arr((learner.gate, learner.gate_range, learner.link, learner.radius_max, learner.fit_tol))
        pa, state = probe.arr(p), np.zeros(probe.size)
        args = [probe.ptr(params), probe.ptr(kind, t.I), probe.ptr(coef), len(p), probe.ptr(pa), ping,
                probe.ptr(state)]
        py += best(lambda: promotion._fit_cluster(learner, p, ping), 20, rounds)
        c_in += c_loop(lambda r: probe.dll.fp_repeat_fit_cluster(r, *args), 2000, rounds)
        points.append(len(p))
    n = len(calls)
    return n, points, py / n, None, c_in / n


def component_calls(probe, calls, rounds):
    py = c_in = 0.0
    points = []
    for args, _ in calls:
        x, y, link = args
        t.check_components(probe, x, y, link)
        xa, ya = probe.arr(x), probe.arr(y)
        labels, count = np.zeros(len(x), dtype=np.int32), ctypes.c_int()
        py += best(lambda: fitting._components(x, y, link), 20, rounds)
        c_in += c_loop(lambda r: probe.dll.fp_repeat_components(r, len(x), probe.ptr(xa), probe.ptr(ya), link,
                                                                probe.ptr(labels, t.I), ctypes.byref(count)),
                       200, rounds)
        points.append(len(x))
    n = len(calls)
    return n, points, py / n, None, c_in / n


def segment_calls(probe, calls, rounds):
    py = c_via = 0.0
    points = []
    for args, kw in calls:
        t.check_fit_segment(probe, *args, **kw)
        py += best(lambda: fitting.fit_segment(*args, **kw), 50, rounds)
        c_via += best(lambda: probe.fit_segment(*args, **kw), 500, rounds)
        points.append(len(args[0]))
    n = len(calls)
    return n, points, py / n, c_via / n, None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="native-fitting-"))
    probe = t.Probe(t.compile_probe(tmp / "fitprobe.so"))
    dll, L, C = probe.dll, ctypes.c_long, ctypes.c_int
    dll.fp_repeat_fit_circle.argtypes = [L, C, t.D, t.D, t.D, C, t.D, t.D, t.D]
    dll.fp_repeat_fit_cluster.argtypes = [L, t.D, t.I, t.D, C, t.D, ctypes.c_longlong, t.D]
    dll.fp_repeat_components.argtypes = [L, C, t.D, t.D, ctypes.c_double, t.I, t.I]
    rec: dict[str, list] = {}
    for case, seed in (("pool-unmodeled-learn", 1), ("harbour-uncharted-quay", 1), ("field", 4)):
        for k, v in t.record_run(case, seed, tmp).items():
            rec.setdefault(k, []).extend(v)
    kasa = [c for c in rec["fit_circle"] if c[1].get("start") is None]
    refit = [c for c in rec["fit_circle"] if c[1].get("start") is not None]
    print(f"# map learning's fits, C against Python ({machine()})")
    print(f"# {'call':<26} {'calls':>5} {'points':>9} {'Python us':>10} {'C ctypes us':>12} {'C loop us':>10} "
          f"{'Py/C ctypes':>11} {'Py/C loop':>10}")
    rows = [("fit_circle (cluster, Kasa)", circle_calls(probe, kasa, a.rounds)),
            ("fit_circle (refit, start)", circle_calls(probe, refit, a.rounds)),
            ("_fit_cluster", cluster_calls(probe, rec["_fit_cluster"], a.rounds)),
            ("_components", component_calls(probe, rec["_components"][:40], a.rounds)),
            ("fit_segment", segment_calls(probe, rec["fit_segment"][:40], a.rounds))]
    for name, (n, pts, py, via, loop) in rows:
        span = f"{min(pts)}-{max(pts)}"
        via_s = "-" if via is None else f"{via * 1e6:.1f}"
        loop_s = "-" if loop is None else f"{loop * 1e6:.1f}"
        print(f"  {name:<26} {n:>5} {span:>9} {py * 1e6:>10.1f} {via_s:>12} {loop_s:>10} "
              f"{('-' if via is None else f'{py / via:.1f}x'):>11} {('-' if loop is None else f'{py / loop:.1f}x'):>10}")
    print(f"# median points of a refit: {statistics.median(len(c[0][0]) for c in refit) if refit else '-'}; "
          "every C result equal to the Python's bit for bit")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
