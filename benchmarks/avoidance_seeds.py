"""Avoidance over many seeds where it must act: minimum clearance and collisions, for no
avoidance, the former potential avoidance (|B| / |grad B| of the map's product, Eq. 2.4-2.6) and
the safe-heading avoidance on the exact distance to each surface, side by side.

    python benchmarks/avoidance_seeds.py [--seeds 20] [--first-seed 4] [--per-seed] [case ...]
                                         [--variants none potential safe-heading]

Cases (the planned path runs into or past a charted surface):

* ``buoy``: harbour-patrol with its first leg on the charted buoy (wp[1].x = wp[2].x = 5 ft,
  safety distance 1 ft), the whole 1800 s;
* ``corner``: pool-survey's vehicle on a loop whose corner wp[2] = (1, 11) ft is 1 ft from the
  pool's top-left corner (safety distance 2 ft), 600 s;
* ``top-wall``: the same loop with wp[2] = (3, 11.5) ft, 0.5 ft from the top wall, 600 s;
* ``shipped``: pool-survey (600 s) and harbour-patrol (1800 s) as shipped: the share of steps
  in which the avoidance changed the heading (0: their paths keep the safety distance).

Each run is the in-process closed loop (:class:`auvnav.closed_loop.ClosedLoopChain`, equal bit
for bit to our master's Gauss-Seidel run of the real FMUs, tests/test_closed_loop.py) guided on
the navigator's estimate, every component's seed set. Per case and avoidance: the minimum true
clearance (the sonar's, vehicle to the true world) as mean, min .. max over the seeds, the
seeds with clearance below 0.8 x the safety distance, collisions, seeds that held (where no
heading keeps the safety distance the Guidance holds: rpm 0, ``holding`` 1, logged), the share
of the steps it held; with ``--per-seed`` also one line per seed. Seeds 1-3 were used while the
avoidance was developed, so the default is the 20 seeds 4-23.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from common import REPO, machine, system_parameters

from auvnav.avoidance import PotentialAvoidance
from auvnav.closed_loop import ClosedLoopChain

CORNER = {"guidance.path": 0, "guidance.waypoints": 4, "guidance.repeat": True, "guidance.wp[1].x": 3.0,
          "guidance.wp[1].y": 3.0, "guidance.wp[2].x": 1.0, "guidance.wp[2].y": 11.0, "guidance.wp[3].x": 9.0,
          "guidance.wp[3].y": 9.0, "guidance.wp[4].x": 9.0, "guidance.wp[4].y": 3.0, "guidance.safety_distance": 2.0}
CASES = {
    "buoy": ("harbour-patrol", {"guidance.wp[1].x": 5.0, "guidance.wp[2].x": 5.0}, 1800.0),
    "corner": ("pool-survey", CORNER, 600.0),
    "top-wall": ("pool-survey", {**CORNER, "guidance.wp[2].x": 3.0, "guidance.wp[2].y": 11.5}, 600.0),
}
SHIPPED = {"pool-survey": 600.0, "harbour-patrol": 1800.0}
VARIANTS = ("none", "potential", "safe-heading")


class _Potential(PotentialAvoidance):
    """The former avoidance with the safe-heading avoidance's interface (never holds)."""

    holding = acting = False
    nearest = ""

    def measure(self, x, y):
        self.distance = self.surface(x, y)[0]
        return []

    def adjust(self, x, y, heading, vehicle_heading, progress=0.0, cross_track=0.0):
        return super().adjust(x, y, heading, vehicle_heading)


class _Counting(ClosedLoopChain):
    """The closed loop counting the steps in which the avoidance changed the heading."""

    acting = 0

    def _row(self):
        self.acting += bool(getattr(self.guidance.avoidance, "acting", False))
        return super()._row()


def parameters(system: str, seed: int, over: dict) -> dict:
    p = system_parameters(REPO / "systems" / system, seed)
    for key, value in over.items():
        comp, name = key.split(".", 1)
        p[comp][name] = value
    return p


def run(system: str, seed: int, over: dict, stop: float, variant: str) -> dict:
    ds = float(parameters(system, seed, over)["guidance"]["safety_distance"])
    if variant == "none":
        over = {**over, "guidance.safety_distance": 0.0}
    ch = _Counting(parameters(system, seed, over))
    g = ch.guidance
    if variant == "potential":
        g.avoidance = _Potential(g.avoidance.environment, g.avoidance.safety_distance, g.avoidance.avoid_angle)
        ch.guidance.start(*ch._guided(), ch.auv.heading_measured, ch.auv.speed_measured)
    r = ch.run(stop)
    c = r["sonar.clearance"]
    hold = r["guidance.holding"] > 0.0
    return {"seed": seed, "min": float(c.min()), "at": float(r["time"][int(np.argmin(c))]), "safety": ds,
            "hit": ch.collision is not None, "held": bool(hold.any()), "held_share": float(hold.mean()),
            "acting": ch.acting / len(c), "end": float(r["time"][-1])}


def per_seed(case: str, variant: str, rows: list[dict], ds: float) -> None:
    """One line per seed: minimum clearance (when), against 0.8 x the safety distance."""
    for f in rows:
        verdict = "COLLISION" if f["hit"] else "below 0.8 x safety" if f["min"] < 0.8 * ds else "ok"
        print(f"  {case} {variant} seed {f['seed']}: min clearance {f['min']:.3f} ft at {f['at']:.1f} s "
              f"(0.8 x safety {0.8 * ds:.2f} ft) {verdict}; held {100.0 * f['held_share']:.2f} % of the steps",
              flush=True)


def cell(values, fmt="{:.3f}") -> str:
    v = np.array(values, dtype=float)
    return f"{fmt.format(v.mean())} ({fmt.format(v.min())} .. {fmt.format(v.max())})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=[*CASES, "shipped"])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=4, help="seeds 1-3 were used while the avoidance was developed")
    ap.add_argument("--per-seed", action="store_true", help="also one line per seed")
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    args = ap.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(f"machine: {machine()}")
    print(f"seeds {seeds.start}-{seeds.stop - 1}")
    for case in args.cases:
        t0 = time.perf_counter()
        if case == "shipped":
            print(f"\nshipped missions, {args.seeds} seeds")
            print("| mission | minimum clearance (ft) | steps in which the avoidance changed the heading |")
            print("|---|---|---|")
            for system, stop in SHIPPED.items():
                rows = [run(system, s, {}, stop, "safe-heading") for s in seeds]
                print(f"| {system} | {cell([f['min'] for f in rows])} | "
                      f"{cell([100.0 * f['acting'] for f in rows], '{:.2f}')} % |", flush=True)
            continue
        system, over, stop = CASES[case]
        ds = float(parameters(system, 1, over)["guidance"]["safety_distance"])
        res = {}
        for v in args.variants:
            res[v] = []
            for seed in seeds:
                res[v].append(run(system, seed, over, stop, v))
                if args.per_seed:
                    per_seed(case, v, res[v][-1:], ds)
        print(f"\n{case}: {system}, {stop:g} s, safety distance {ds:g} ft, {args.seeds} seeds "
              f"({time.perf_counter() - t0:.0f} s)")
        print("| avoidance | minimum clearance (ft) | seeds below 0.8 x safety | collisions | seeds that held |"
              " steps held | steps changed |")
        print("|---|---|---|---|---|---|---|")
        for v in args.variants:
            rows = res[v]
            below = sum(f["min"] < 0.8 * ds for f in rows)
            print(f"| {v} | {cell([f['min'] for f in rows])} | {below} of {len(rows)} | "
                  f"{sum(f['hit'] for f in rows)} | {sum(f['held'] for f in rows)} | "
                  f"{cell([100.0 * f['held_share'] for f in rows], '{:.2f}')} % | "
                  f"{cell([100.0 * f['acting'] for f in rows], '{:.1f}')} % |", flush=True)
        print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
