"""Native sweeps against pythonfmu sweeps, side by side in one run, on systems/pool (72 s, 3200 steps).

    python benchmarks/sweep_native.py [--python-runs 40] [--native-runs 1000] [--cost-runs 400]
                                      [--tune-cells 100] [--tune-seeds 20] [--build-dir build]

1. ``run_sweep`` end to end on 2 workers, cluster start and packing included: ``--python-runs``
   runs on the pythonfmu FMUs, then ``--native-runs`` runs with ``native=True`` (the C twins, the
   C step loop, several runs per task). Runs per second of each and their ratio (target >= 25x);
   the native sweep's wall time (target <= 4 s for 1000 runs).
2. A sweep's cost per run against the run's own native step loop (target <= 1.5x): on a 1-worker
   LocalCluster the caller owns, ``--cost-runs`` native runs; the sweep's wall time (first
   submission to last row) / the sum of the step loops the worker reports (its
   ``SystemsPlugin``'s loaded system); and the same in CPU time (the runs' task-thread CPU, the
   ``cpu_time`` of runs.csv, / the step loops' CPU), which a loaded machine does not scale. Also
   in this process: one task's rows (``run_batch`` of 25 runs) against the same runs' step
   loops, which is the worker's share alone.
3. 2 workers against 1 (target >= 1.8x): native sweeps of ``--cost-runs`` runs on caller-owned
   LocalClusters of 1 and 2 workers (started before the clock), alternating, median of 3; with
   the CPU our workers' tasks got in each (task CPU seconds / wall) and the runs per task-CPU
   second, which tell the sweep's scaling from the machine's share: with the kernel's scheduler
   autogroup on, CPU goes fairly to each session first, and every process of a sweep is one.
4. A native tune of ``--tune-cells`` cells (navigator.lambda x navigator.mu) x ``--tune-seeds``
   seeds on 2 workers, end to end (target <= 30 s).

The machine's load average is printed before and after: every absolute figure scales with it; the
ratios of 1 and 3 are measured within one run, the sweeps alternating where it matters.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import statistics
import tempfile
import time
from pathlib import Path

from common import REPO, machine

from auvnav.cosim import workers
from auvnav.cosim.build import ensure_fmus
from auvnav.cosim.hardexit import hard_exit
from auvnav.cosim.native import ensure_native_fmus, native_dir
from auvnav.cosim.sweep import run_sweep
from auvnav.cosim.tune import expand_grid, run_tune

POOL = REPO / "systems" / "pool"


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def end_to_end(build: Path, n: int, native: bool) -> tuple[float, object]:
    with tempfile.TemporaryDirectory(prefix="auvnav-native-") as out:
        t0 = time.perf_counter()
        s = run_sweep(POOL, seeds=range(1, n + 1), workers=2, out_dir=out, build_dir=build, progress=False,
                      native=native)
        wall = time.perf_counter() - t0
    if s.n_failed:
        raise SystemExit(f"{s.n_failed} runs failed")
    return wall, s


def _cluster(n: int):
    from distributed import LocalCluster

    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                        scheduler_kwargs={"dashboard_address": ":0"}, silence_logs=logging.ERROR)


def cost_on_a_worker(build: Path, runs: int) -> tuple[float, float]:
    """Sweep wall / the worker's step loops, one worker of a caller-owned cluster; and the same in
    CPU time: the runs' task-thread CPU (``cpu_time`` of runs.csv) / the step loops' CPU."""
    from distributed import Client

    with _cluster(1) as cluster, Client(cluster) as client, tempfile.TemporaryDirectory() as out:
        run_sweep(POOL, seeds=[1], client=client, out_dir=out, build_dir=build, progress=False, native=True)
        s = run_sweep(POOL, seeds=range(1, runs + 1), client=client, out_dir=out, build_dir=build, progress=False,
                      native=True)
        loops = [t for v in client.run(workers.loaded_systems).values() for info in v for t in info["loop_times"]]
    loop = sum(w for w, _ in loops[-runs:])
    loop_cpu = sum(c for _, c in loops[-runs:])
    cpu = sum(r["cpu_time"] for r in s.rows)
    ratio, cpu_ratio = s.wall_time / loop, cpu / loop_cpu
    print(f"2. cost per run, 1-worker cluster, {runs} native runs ({s.meta['batch']} a task): sweep {s.wall_time:.2f} s "
          f"against {loop:.2f} s of step loops ({1e3 * loop / runs:.2f} ms a run): {ratio:.2f}x   (target <= 1.5x); "
          f"CPU: the runs {1e3 * cpu / runs:.2f} ms a run against their step loops' {1e3 * loop_cpu / runs:.2f} ms: "
          f"{cpu_ratio:.2f}x   [load {_load()}]")
    return ratio, cpu_ratio


def cost_in_process(build: Path, batch: int = 25, repeat: int = 8) -> tuple[float, float]:
    shipped = workers.ship(POOL, native_dir(build))
    cache = workers.SystemCache()
    workers.run_batch(shipped, [(0, {}, 1)], cache=cache)
    ratios, cpu_ratios = [], []
    for k in range(repeat):
        runs = [(0, {}, 2 + k * batch + i) for i in range(batch)]
        t0, c0 = time.perf_counter(), time.thread_time()
        workers.run_batch(shipped, runs, cache=cache)
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        loops = cache.info()[0]["loop_times"][-batch:]
        ratios.append(wall / sum(w for w, _ in loops))
        cpu_ratios.append(cpu / sum(c for _, c in loops))
    cache.close()
    r, rc = statistics.median(ratios), statistics.median(cpu_ratios)
    print(f"   in this process, one task of {batch} runs (run_batch) / its step loops: {r:.2f}x wall, {rc:.2f}x CPU "
          f"(median of {repeat})")
    return r, rc


def _autogroup() -> str:
    try:
        on = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return "unknown"
    return "on (CPU shared fairly between sessions first: all our processes are one session)" if on else "off"


def scaling(build: Path, runs: int, repeat: int = 3) -> tuple[float, float]:
    """2 workers / 1 worker in runs/s; and in runs per CPU second of the workers' tasks (the
    share of the cores each configuration got taken out)."""
    from distributed import Client

    tp = {1: [], 2: []}
    share = {1: [], 2: []}
    per_cpu = {1: [], 2: []}
    clusters = {n: _cluster(n) for n in (1, 2)}
    try:
        clients = {n: Client(c) for n, c in clusters.items()}
        with tempfile.TemporaryDirectory() as out:
            for n in (1, 2):                # the first load of every worker, off the clock
                run_sweep(POOL, seeds=[1, 2], client=clients[n], out_dir=out, build_dir=build, progress=False,
                          native=True)
            for n in [1, 2] * repeat:
                s = run_sweep(POOL, seeds=range(1, runs + 1), client=clients[n], out_dir=out, build_dir=build,
                              progress=False, native=True)
                cpu = sum(r["cpu_time"] for r in s.rows)
                tp[n].append(s.throughput)
                share[n].append(cpu / s.wall_time)
                per_cpu[n].append(len(s.rows) / cpu)
        for c in clients.values():
            c.close()
    finally:
        for c in clusters.values():
            c.close()
    t1, t2 = statistics.median(tp[1]), statistics.median(tp[2])
    s1, s2 = statistics.median(share[1]), statistics.median(share[2])
    p1, p2 = statistics.median(per_cpu[1]), statistics.median(per_cpu[2])
    print(f"3. {runs} native runs, median of {repeat} alternating: 1 worker {t1:.0f} runs/s, 2 workers {t2:.0f} runs/s: "
          f"{t2 / t1:.2f}x   (target >= 1.8x); the cores our workers' tasks got: {s1:.2f} with 1 worker, {s2:.2f} "
          f"with 2 ({s2 / s1:.2f}x); runs per task-CPU second {p1:.0f} and {p2:.0f} ({p2 / p1:.2f}x); "
          f"scheduler autogroup {_autogroup()}   [load {_load()}]")
    return t2 / t1, s2 / s1

def tune(build: Path, cells: int, seeds: int) -> float:
    side = int(math.isqrt(cells))
    grid = expand_grid([f"navigator.lambda=log:20:20000:{side}", f"navigator.mu=lin:1:10:{cells // side}"])
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        t = run_tune(POOL, seeds=range(1, seeds + 1), grid=grid, workers=2, out_dir=out, build_dir=build,
                     progress=False, native=True)
        wall = time.perf_counter() - t0
    n = len(t.cells)
    print(f"4. native tune of {n} cells x {seeds} seeds = {t.n_runs} runs on 2 workers, end to end: {wall:.1f} s "
          f"({t.n_failed} not ok)   (target <= 30 s)   [load {_load()}]")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python-runs", type=int, default=40)
    ap.add_argument("--native-runs", type=int, default=1000)
    ap.add_argument("--cost-runs", type=int, default=400)
    ap.add_argument("--tune-cells", type=int, default=100)
    ap.add_argument("--tune-seeds", type=int, default=20)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    args = ap.parse_args()
    build = Path(args.build_dir)
    ensure_fmus(build)
    ensure_native_fmus(build)
    print(f"machine: {machine()}; load average {_load()}")
    pw, ps = end_to_end(build, args.python_runs, native=False)
    nw, ns = end_to_end(build, args.native_runs, native=True)
    speed = (args.native_runs / nw) / (args.python_runs / pw)
    print(f"1. end to end on 2 workers, cluster start included: pythonfmu {args.python_runs} runs in {pw:.1f} s "
          f"({args.python_runs / pw:.2f} runs/s; start {ps.startup_time:.1f} s); native {args.native_runs} runs in "
          f"{nw:.2f} s ({args.native_runs / nw:.0f} runs/s; start {ns.startup_time:.1f} s, {ns.meta['batch']} runs a "
          f"task): {speed:.0f}x the runs/s   (targets >= 25x; 1000 runs <= 4 s)   [load {_load()}]")
    cost, cost_cpu = cost_on_a_worker(build, args.cost_runs)
    local, local_cpu = cost_in_process(build)
    sp, sp_share = scaling(build, args.cost_runs)
    tw = tune(build, args.tune_cells, args.tune_seeds) if args.tune_cells else math.nan
    print("summary                                        measured   target    measured/target")
    print(f"  native / pythonfmu runs/s, 2 workers          {speed:7.0f}x   >= 25x    {speed / 25:.2f}")
    print(f"  {args.native_runs} native runs end to end               {nw:7.2f} s  <= 4 s    {nw / 4:.2f}")
    print(f"  sweep per run / step loop (1 worker), wall    {cost:7.2f}x   <= 1.5x   {cost / 1.5:.2f}")
    print(f"  the same in CPU time                          {cost_cpu:7.2f}x   <= 1.5x   {cost_cpu / 1.5:.2f}"
          f"   (one task alone {local:.2f}x wall, {local_cpu:.2f}x CPU)")
    print(f"  2 / 1 workers                                 {sp:7.2f}x   >= 1.8x   {sp / 1.8:.2f}"
          f"   (the cores our workers got: {sp_share:.2f}x)")
    print(f"  tune {args.tune_cells} cells x {args.tune_seeds} seeds, 2 workers          {tw:7.1f} s  <= 30 s   {tw / 30:.2f}")
    print(f"load average at the end {_load()}")
    hard_exit(0)


if __name__ == "__main__":
    main()
