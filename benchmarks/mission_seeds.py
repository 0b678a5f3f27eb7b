"""Figures of merit of the closed-loop missions over many seeds, guided on the estimate against
guided on the true position, side by side (the tables of systems/<mission>/README.md).

    python benchmarks/mission_seeds.py [--seeds 20] [--build-dir build] [pool-survey harbour-patrol open-transit]

Each seed runs the mission and its ``-truth`` variant through the real FMUs in our master
(Gauss-Seidel, the SSD's stop time) with every component's seed set. Per mission and guide:
mean, min and max over the seeds of the cross-track error of the actual track on the legs
after the first scan (RMS and max), the navigation error after the first scan (RMS and max),
the minimum clearance, the mission time (first lap) and the laps flown; collisions are counted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from common import REPO, machine, system_parameters

from auvnav.cosim.build import ensure_fmus
from auvnav.cosim.hardexit import hard_exit
from auvnav.cosim.master import CosimError, simulate_system
from auvnav.guidance import build_path
from auvnav.metrics import mission_figures

FIGURES = (("cross_track_rms", "cross-track RMS on legs (ft)"), ("cross_track_max", "cross-track max on legs (ft)"),
           ("navigation_rms", "navigation RMS (ft)"), ("navigation_max", "navigation max (ft)"),
           ("min_clearance", "minimum clearance (ft)"), ("mission_time", "mission time, first lap (s)"),
           ("path_completed", "laps"))


def one(system: str, seed: int, build: Path) -> dict:
    folder = REPO / "systems" / system
    path = build_path(system_parameters(folder)["guidance"])
    try:
        r = simulate_system(folder, build_dir=build, seed=seed, echo_log=False)
        hit = None
    except CosimError as e:
        if e.result is None or e.kind != "stopped":         # a collision stops the run: figures up to it
            raise
        r, hit = e.result, str(e)
    f = mission_figures(r["time"], path, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"],
                        r["guidance.element"], r["guidance.on_leg"], r["guidance.progress"], r["sonar.clearance"])
    f["collision"] = hit
    f["wall"] = r.meta.get("wall_time", float("nan"))
    return f


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("missions", nargs="*", default=["pool-survey", "harbour-patrol", "open-transit"])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    args = ap.parse_args()
    build = Path(args.build_dir)
    ensure_fmus(build)
    print(f"machine: {machine()}")
    for mission in args.missions:
        rows = {"estimate": [], "truth": []}
        t0 = time.perf_counter()
        for seed in range(1, args.seeds + 1):
            for guide, system in (("estimate", mission), ("truth", f"{mission}-truth")):
                f = one(system, seed, build)
                rows[guide].append(f)
                if f["collision"]:
                    print(f"  {system} seed {seed}: {f['collision']}", flush=True)
        print(f"\n{mission}: {args.seeds} seeds ({time.perf_counter() - t0:.0f} s)")
        print("| figure (mean, min .. max over the seeds) | guided on the estimate | guided on the truth |")
        print("|---|---|---|")
        for key, label in FIGURES:
            cells = []
            for guide in ("estimate", "truth"):
                v = np.array([f[key] for f in rows[guide]], dtype=float)
                fmt = "{:.1f}" if key == "mission_time" else "{:.2f}" if key == "path_completed" else "{:.3f}"
                cells.append(f"{fmt.format(np.nanmean(v))} ({fmt.format(np.nanmin(v))} .. {fmt.format(np.nanmax(v))})")
            print(f"| {label} | {cells[0]} | {cells[1]} |")
        for guide in ("estimate", "truth"):
            n = sum(1 for f in rows[guide] if f["collision"])
            ratio = [f["cross_track_rms"] / (1.5 * f["navigation_rms"] + 0.1) for f in rows[guide]]
            print(f"| collisions, guided on the {guide} | {n} of {args.seeds} | cross-track RMS / (1.5 nav RMS + 0.1 ft): "
                  f"max {max(ratio):.2f} |")
        sys.stdout.flush()
    hard_exit(0)


if __name__ == "__main__":
    main()
