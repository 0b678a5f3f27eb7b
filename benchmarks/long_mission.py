"""Long missions: the 3600 s pool-survey against the 600 s one, and the closed loop's cost per
step against the open-loop pool's.

    python benchmarks/long_mission.py [--repeat 1] [--build-dir build] [--long 3600] [--short 600]

Each run is ``auvnav run <system> --stop-time T --no-plots`` in a fresh interpreter (co-simulation,
results.csv, the run summary with every figure of merit), so its peak resident memory is its own
(``os.wait4``'s ru_maxrss of the child). Per run: the process's wall time, the master's step loop
(``wall_time`` in results.json) and the peak RSS. Targets: wall time of the long mission within
1.1x of the ratio of the stop times (6x: cost linear in the number of steps), peak RSS at most
1.3x. A run that stops early (a collision) is reported as such. The per-step cost compares the
loop of pool-survey (5 FMUs: vehicle, sonar, navigator, guidance, smoother) with the pool's
(4 FMUs, 72 s). Several ``--repeat`` rounds interleave the runs; medians are printed.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import REPO, machine

from auvnav.cosim.build import ensure_fmus


def run(system: str, stop: float, build: Path, out: Path) -> dict:
    """One ``auvnav run`` in a child process: wall time, loop time, peak RSS, steps, status."""
    cmd = [sys.executable, "-m", "auvnav", "run", system, "--stop-time", repr(stop), "--no-plots",
           "--build-dir", str(build), "--out", str(out)]
    t0 = time.perf_counter()
    with open(out.with_suffix(".log"), "w") as log:
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    meta = {}
    try:
        meta = json.loads((out / "results.json").read_text())
    except (OSError, ValueError):
        pass
    code = os.waitstatus_to_exitcode(status)
    return {"wall": wall, "loop": meta.get("wall_time", float("nan")), "rss_mb": usage.ru_maxrss / 1024.0,
            "code": code, "stop": meta.get("error") if code else None,
            "steps": round((meta.get("stop_time", stop) - meta.get("start_time", 0.0)) / 0.0225)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--long", type=float, default=3600.0)
    ap.add_argument("--short", type=float, default=600.0)
    args = ap.parse_args()
    build = Path(args.build_dir)
    ensure_fmus(build)
    print(f"machine: {machine()}")
    print(f"load average at start: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    cases = {"short": ("pool-survey", args.short), "long": ("pool-survey", args.long), "pool": ("pool", 72.0)}
    results = {k: [] for k in cases}
    with tempfile.TemporaryDirectory(prefix="auvnav-bench-") as tmp:
        for k in range(args.repeat):
            names = list(cases)
            for name in names[k % 3:] + names[:k % 3]:
                system, stop = cases[name]
                r = run(system, stop, build, Path(tmp) / f"{name}-{k}")
                results[name].append(r)
                print(f"  round {k + 1}: {system:12s} {stop:7g} s  wall {r['wall']:8.2f} s  loop {r['loop']:8.2f} s  "
                      f"peak RSS {r['rss_mb']:7.1f} MB  exit {r['code']}" + (f"  ({r['stop']})" if r["stop"] else ""),
                      flush=True)
    med = {n: {q: statistics.median(r[q] for r in rs) for q in ("wall", "loop", "rss_mb")} for n, rs in results.items()}
    s, lg, pool = med["short"], med["long"], med["pool"]
    ideal = args.long / args.short
    print()
    print(f"| | pool-survey {args.short:g} s | pool-survey {args.long:g} s | ratio | target |")
    print("|---|---|---|---|---|")
    print(f"| process wall time | {s['wall']:.2f} s | {lg['wall']:.2f} s | {lg['wall'] / s['wall']:.2f}x | "
          f"<= {1.1 * ideal:.1f}x (1.1 x {ideal:g}): {'met' if lg['wall'] / s['wall'] <= 1.1 * ideal else 'not met'} |")
    print(f"| step loop (master) | {s['loop']:.2f} s | {lg['loop']:.2f} s | {lg['loop'] / s['loop']:.2f}x | "
          f"<= {1.1 * ideal:.1f}x: {'met' if lg['loop'] / s['loop'] <= 1.1 * ideal else 'not met'} |")
    print(f"| peak RSS | {s['rss_mb']:.1f} MB | {lg['rss_mb']:.1f} MB | {lg['rss_mb'] / s['rss_mb']:.2f}x | "
          f"<= 1.3x: {'met' if lg['rss_mb'] / s['rss_mb'] <= 1.3 else 'not met'} |")
    per_cl = s["loop"] / results["short"][0]["steps"] * 1e6
    per_ol = pool["loop"] / results["pool"][0]["steps"] * 1e6
    print()
    print(f"| per macro step (loop) | pool, open loop (4 FMUs, 72 s) | pool-survey, closed loop (5 FMUs, {args.short:g} s) | ratio |")
    print("|---|---|---|---|")
    print(f"| | {per_ol:.1f} us | {per_cl:.1f} us | {per_cl / per_ol:.2f}x |")
    print(f"load average at the end: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
