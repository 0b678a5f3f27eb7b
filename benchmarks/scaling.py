"""How cost grows: co-simulation wall time against stop time, and sweep throughput on 1 and 2
Dask workers.

    python benchmarks/scaling.py [--repeat 3] [--runs 16] [--build-dir build]

Wall time: systems/pool co-simulated (Gauss-Seidel, the four FMUs) to stop times 18 .. 288 s,
each stop time once per round, the order rotating, median of ``--repeat`` rounds; "loop" is the
stepping alone, "total" adds loading and initialization. A least-squares line total = a + b T
gives the fixed cost a, the cost per simulated second b, and R^2 (expect linear: R^2 ~ 1).

Sweep: ``run_sweep`` of systems/pool over ``--runs`` seeds on a LocalCluster of 1 and of 2
worker processes (one thread each), alternating 1, 2, 1, 2, ...; throughput = runs / (first
submit to last result), the cluster start excluded (and printed). Target: 2 workers
>= 1.8x the throughput of 1 (the machine has 2 cores). Each task's CPU time over its wall time
("tasks got N % of a core") shows how much other load on the machine took; the speed-up scaled
by the two shares is what the same CPU share per task would have given.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from common import REPO, machine, median

from auvnav.cosim.build import ensure_fmus
from auvnav.cosim.hardexit import hard_exit
from auvnav.cosim.master import simulate_system
from auvnav.cosim.sweep import run_sweep

POOL = REPO / "systems" / "pool"
STOP_TIMES = (18.0, 36.0, 72.0, 144.0, 288.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--skip-wall", action="store_true")
    args = ap.parse_args()
    build = Path(args.build_dir)
    ensure_fmus(build)
    print(f"machine: {machine()}")

    if not args.skip_wall:
        wall_time_against_stop_time(build, args.repeat)
    if not args.skip_sweep:
        sweep_throughput(build, args.repeat, args.runs)
    hard_exit(0)


def wall_time_against_stop_time(build: Path, repeat: int) -> None:
    total = {T: [] for T in STOP_TIMES}
    loop = {T: [] for T in STOP_TIMES}
    simulate_system(POOL, build_dir=build, stop_time=1.0, echo_log=False)     # warm-up
    order = list(STOP_TIMES)
    for k in range(repeat):
        for T in order[k % len(order):] + order[:k % len(order)]:
            t0 = time.perf_counter()
            r = simulate_system(POOL, build_dir=build, stop_time=T, echo_log=False)
            total[T].append(time.perf_counter() - t0)
            loop[T].append(r.meta["wall_time"])
    Ts = np.array(STOP_TIMES)
    tot = np.array([median(total[T]) for T in STOP_TIMES])
    lp = np.array([median(loop[T]) for T in STOP_TIMES])
    b, a = np.polyfit(Ts, tot, 1)
    r2 = 1.0 - np.sum((tot - (a + b * Ts)) ** 2) / np.sum((tot - tot.mean()) ** 2)
    bl, al = np.polyfit(Ts, lp, 1)
    r2l = 1.0 - np.sum((lp - (al + bl * Ts)) ** 2) / np.sum((lp - lp.mean()) ** 2)
    print(f"pool co-simulation wall time against stop time (median of {repeat} interleaved rounds)")
    print(f"  {'stop [s]':>8s} {'steps':>6s} {'total [s]':>10s} {'loop [s]':>9s} {'loop us/step':>13s}")
    for T, t, l in zip(STOP_TIMES, tot, lp):
        n = int(round(T / 0.0225))
        print(f"  {T:8.0f} {n:6d} {t:10.3f} {l:9.3f} {l / n * 1e6:13.1f}")
    print(f"  fit total = {a:.3f} s + {b * 1e3:.2f} ms per simulated s (R^2 = {r2:.4f}); "
          f"loop = {al:.3f} s + {bl * 1e3:.2f} ms/s (R^2 = {r2l:.4f})")


def sweep_throughput(build: Path, repeat: int, runs: int) -> None:
    tp = {1: [], 2: []}
    starts = {1: [], 2: []}
    busy = {1: [], 2: []}
    seq = [1, 2] * repeat
    for w in seq:
        with tempfile.TemporaryDirectory(prefix="auvnav-sweep-bench-") as out:
            s = run_sweep(POOL, seeds=range(1, runs + 1), workers=w, out_dir=out, build_dir=build,
                          progress=False)
        if s.n_failed:
            raise SystemExit(f"sweep had {s.n_failed} failed runs")
        tp[w].append(s.throughput)
        starts[w].append(s.startup_time)
        busy[w].append(sum(r["cpu_time"] for r in s.rows) / sum(r["wall_time"] for r in s.rows))
    print(f"sweep throughput, systems/pool, {runs} runs of 72 s, median of {repeat} (alternating 1, 2 workers)")
    for w in (1, 2):
        print(f"  {w} worker{'s' if w > 1 else ' '}  {median(tp[w]):6.2f} runs/s  "
              f"({runs / median(tp[w]):5.2f} s for {runs} runs; cluster start {median(starts[w]):.2f} s; "
              f"tasks got {100 * median(busy[w]):.0f} % of a core)")
    sp = median(tp[2]) / median(tp[1])
    print(f"  speed-up 2 / 1 workers {sp:5.2f}x   (target >= 1.8x)")
    # the tasks' CPU share tells how much of the shortfall is other load on the machine
    print(f"  speed-up at equal CPU share per task (x {median(busy[1]):.2f} / {median(busy[2]):.2f}) "
          f"{sp * median(busy[1]) / median(busy[2]):5.2f}x")


if __name__ == "__main__":
    main()
