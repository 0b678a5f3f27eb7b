"""Figures of merit of the closed-loop missions over many seeds, guided on the estimate against
guided on the true position, side by side (the tables of systems/<mission>/README.md).

    python benchmarks/mission_seeds.py [--seeds 20] [--first-seed 1] [--in-process] [--build-dir build]
                                       [pool-survey harbour-patrol open-transit]

Each seed runs the mission and its ``-truth`` variant through the real FMUs in our master
(Gauss-Seidel, the SSD's stop time) with every component's seed set, or with ``--in-process``
in the in-process closed loop (:class:`auvnav.closed_loop.ClosedLoopChain`, equal bit for bit to
that run, tests/test_closed_loop.py). Per mission and guide: mean, min and max over the seeds of
the cross-track error of the actual track on the legs after the first scan (RMS and max), the
navigation error after the first scan (RMS and max), the minimum clearance, the mission time
(first lap), the laps flown, the share of the steps with the rudder command at the Guidance's
``rudder_limit`` and the largest |rudder command|; collisions are counted.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from common import REPO, machine, system_parameters

from auvnav.closed_loop import ClosedLoopChain
from auvnav.cosim import ssp
from auvnav.cosim.build import ensure_fmus
from auvnav.cosim.hardexit import hard_exit
from auvnav.cosim.master import CosimError, simulate_system
from auvnav.guidance import build_path
from auvnav.metrics import mission_figures

FIGURES = (("cross_track_rms", "cross-track RMS on legs (ft)"), ("cross_track_max", "cross-track max on legs (ft)"),
           ("navigation_rms", "navigation RMS (ft)"), ("navigation_max", "navigation max (ft)"),
           ("min_clearance", "minimum clearance after the first scan (ft)"),
           ("start_clearance", "minimum clearance in the first scan (ft)"), ("mission_time", "mission time, first lap (s)"),
           ("path_completed", "laps"), ("rudder_at_limit", "steps with the rudder at its limit (%)"),
           ("rudder_max", "largest |rudder command| (deg)"))


def one(system: str, seed: int, build: Path, in_process: bool = False) -> dict:
    folder = REPO / "systems" / system
    guidance = system_parameters(folder)["guidance"]
    path = build_path(guidance)
    if in_process:
        ch = ClosedLoopChain(system_parameters(folder, seed), guide="vehicle" if system.endswith("-truth") else "navigator")
        r = ch.run(ssp.read_system(folder).default_experiment[1])
        hit = None if ch.collision is None else f"collision at {ch.collision[0]:.2f} s ({ch.collision[1]})"
    else:
        try:
            r = simulate_system(folder, build_dir=build, seed=seed, echo_log=False)
            hit = None
        except CosimError as e:
            if e.result is None or e.kind != "stopped":     # a collision stops the run: figures up to it
                raise
            r, hit = e.result, str(e)
    f = mission_figures(r["time"], path, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"],
                        r["guidance.element"], r["guidance.on_leg"], r["guidance.progress"], r["sonar.clearance"])
    rudder = np.abs(np.asarray(r["guidance.rudder_command"], dtype=float))
    limit = float(guidance.get("rudder_limit", 30.0))
    f["rudder_at_limit"] = 100.0 * float(np.count_nonzero(rudder >= limit * (1.0 - 1e-9))) / len(rudder)
    f["rudder_max"] = float(rudder.max())
    f["collision"] = hit
    f["wall"] = getattr(r, "meta", {}).get("wall_time", float("nan"))
    return f


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("missions", nargs="*", default=["pool-survey", "harbour-patrol", "open-transit"])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--in-process", action="store_true", help="the in-process closed loop instead of the FMUs")
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--dump", help="also append every seed's figures to this file, one JSON line each (to merge runs split by seeds)")
    args = ap.parse_args()
    build = Path(args.build_dir)
    if not args.in_process:
        ensure_fmus(build)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(f"machine: {machine()}")
    print(f"seeds {seeds.start}-{seeds.stop - 1}, {'in-process closed loop' if args.in_process else 'real FMUs'}")
    for mission in args.missions:
        rows = {"estimate": [], "truth": []}
        t0 = time.perf_counter()
        for seed in seeds:
            for guide, system in (("estimate", mission), ("truth", f"{mission}-truth")):
                f = one(system, seed, build, args.in_process)
                rows[guide].append(f)
                if args.dump:                                   # seed by seed: a stopped run keeps its seeds
                    with open(args.dump, "a") as out:
                        out.write(json.dumps({"mission": mission, "guide": guide, "seed": seed, **f}) + "\n")
                if f["collision"]:
                    print(f"  {system} seed {seed}: {f['collision']}", flush=True)
        print(f"\n{mission}: {args.seeds} seeds ({time.perf_counter() - t0:.0f} s)")
        print("| figure (mean, min .. max over the seeds) | guided on the estimate | guided on the truth |")
        print("|---|---|---|")
        for key, label in FIGURES:
            cells = []
            for guide in ("estimate", "truth"):
                v = np.array([f[key] for f in rows[guide]], dtype=float)
                fmt = "{:.1f}" if key == "mission_time" else "{:.2f}" if key in ("path_completed", "rudder_max",
                                                                                   "rudder_at_limit") else "{:.3f}"
                cells.append(f"{fmt.format(np.nanmean(v))} ({fmt.format(np.nanmin(v))} .. {fmt.format(np.nanmax(v))})")
            print(f"| {label} | {cells[0]} | {cells[1]} |")
        for guide in ("estimate", "truth"):
            n = sum(1 for f in rows[guide] if f["collision"])
            ratio = [f["cross_track_rms"] / (1.5 * f["navigation_rms"] + 0.1) for f in rows[guide]]
            print(f"| collisions, guided on the {guide} | {n} of {args.seeds} | cross-track RMS / (1.5 nav RMS + 0.1 ft): "
                  f"max {max(ratio):.2f} |")
        print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
        sys.stdout.flush()
    hard_exit(0)


if __name__ == "__main__":
    main()
