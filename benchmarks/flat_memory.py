"""Flat memory for runs of any length: the peak RSS of ``auvnav run pool-survey`` for a long
mission against a short one, without plots and with them, side by side with their ratios.

    python benchmarks/flat_memory.py [--build-dir build] [--short 600] [--long 7200] [--repeat 1]

Each run is ``auvnav run pool-survey --stop-time T [--no-plots]`` in a fresh interpreter
(co-simulation, results.csv streamed, the figures of merit computed as the run goes, and the
plots drawn from at most ``PLOT_ROWS`` rows), so its peak resident memory is its own
(``os.wait4``'s ru_maxrss of the child). Target: the long mission's peak RSS within 1.1x the
short one's, with and without plots. Also printed: what the figures cost per step against the
run (wall time of the process) and the rows the plots were drawn from (every k-th row).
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

from auvnav.commands.build_run import PLOT_ROWS
from auvnav.cosim.build import ensure_fmus

TARGET = 1.1


def run(stop: float, plots: bool, build: Path, out: Path) -> dict:
    """One ``auvnav run pool-survey`` in a child process: wall time, peak RSS, rows, exit."""
    cmd = [sys.executable, "-m", "auvnav", "run", "pool-survey", "--stop-time", repr(stop), "--build-dir", str(build),
           "--out", str(out), *(() if plots else ("--no-plots",))]
    t0 = time.perf_counter()
    with open(out.with_suffix(".log"), "w") as log:
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    try:
        meta = json.loads((out / "results.json").read_text())
    except (OSError, ValueError):
        meta = {}
    return {"wall": wall, "loop": meta.get("wall_time", float("nan")), "rss_mb": usage.ru_maxrss / 1024.0,
            "code": os.waitstatus_to_exitcode(status), "rows": meta.get("rows", 0),
            "pngs": len(list(out.glob("*.png")))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--short", type=float, default=600.0)
    ap.add_argument("--long", type=float, default=7200.0)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    build = Path(args.build_dir)
    ensure_fmus(build)
    print(f"machine: {machine()}")
    print(f"load average at start: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    cases = [(plots, stop) for plots in (False, True) for stop in (args.short, args.long)]
    res = {c: [] for c in cases}
    with tempfile.TemporaryDirectory(prefix="auvnav-bench-") as tmp:
        for k in range(args.repeat):
            for i, (plots, stop) in enumerate(cases[k % 4:] + cases[:k % 4]):
                r = run(stop, plots, build, Path(tmp) / f"{int(plots)}-{stop:g}-{k}")
                res[(plots, stop)].append(r)
                print(f"  round {k + 1}: pool-survey {stop:7g} s {'plots   ' if plots else 'no plots'}  "
                      f"wall {r['wall']:7.2f} s  loop {r['loop']:7.2f} s  rows {r['rows']:7d}  "
                      f"peak RSS {r['rss_mb']:7.1f} MB  pngs {r['pngs']}  exit {r['code']}", flush=True)
    med = {c: {q: statistics.median(r[q] for r in rs) for q in ("wall", "rss_mb")} for c, rs in res.items()}
    print()
    print(f"| peak RSS | pool-survey {args.short:g} s | pool-survey {args.long:g} s | ratio | target |")
    print("|---|---|---|---|---|")
    for plots in (False, True):
        s, lg = med[(plots, args.short)], med[(plots, args.long)]
        ratio = lg["rss_mb"] / s["rss_mb"]
        print(f"| {'with plots' if plots else '--no-plots'} | {s['rss_mb']:.1f} MB | {lg['rss_mb']:.1f} MB | "
              f"{ratio:.3f}x | <= {TARGET}x: {'met' if ratio <= TARGET else 'not met'} |")
    print()
    print(f"| process wall time | pool-survey {args.short:g} s | pool-survey {args.long:g} s | ratio |")
    print("|---|---|---|---|")
    for plots in (False, True):
        s, lg = med[(plots, args.short)], med[(plots, args.long)]
        print(f"| {'with plots' if plots else '--no-plots'} | {s['wall']:.2f} s | {lg['wall']:.2f} s | "
              f"{lg['wall'] / s['wall']:.2f}x |")
    for stop in (args.short, args.long):
        rows = res[(True, stop)][0]["rows"]
        stride = 1
        while -(-rows // stride) > PLOT_ROWS:
            stride *= 2
        print(f"plots of the {stop:g} s mission drawn from every {stride}th of its {rows} rows (and its last; "
              f"at most {PLOT_ROWS} rows kept)")
    print(f"load average at the end: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
