"""Cost of one navigator update and RMS error of LMS against the EKF: the thesis's claim, measured.

    python benchmarks/navigator_cost.py [--repeat 7] [--seeds 20]

Cost: each navigator (LMS analytic, LMS table lookup, EKF) is fed the same recorded inputs
(range, bearing, speed, heading of every 0.0225 s step of a run of the scenario, seed 1) and
timed over the whole recording; the figure is the mean time per update (every step is one
update; a step without a sonar return is cheaper), median over ``--repeat`` interleaved rounds.
Set-up (building the table) is not timed. Maps: pool (one rectangle, systems/pool), harbour
(lines y = 0, x = 20, x + y = 36 and a buoy r 0.2 at (5, 10), systems/harbour) and open (two
buoys, systems/open).

Error: RMS position error after two scans (t >= 18 s) of navigator.x/y against vehicle.x/y over
seeds 1..``--seeds`` on pool (LMS: systems/pool; EKF: systems/pool-ekf) and open (systems/open,
systems/open-ekf), run in-process with the core classes (bit-identical to the co-simulation:
tests/test_pool_system.py, tests/test_ekf.py).

Verdict: the thesis's claim holds on a scenario if LMS's error is within 1.5x of the
EKF's at one fifth of its cost or less.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from common import SYSTEMS, chain, machine, median, system_parameters

from auvnav.ekf import EkfNavigator
from auvnav.metrics import position_error, rms_after
from auvnav.navigator import LmsNavigator

STEP = 0.0225


def recorded_inputs(system_name: str, seed: int = 1):
    """(range, bearing, speed, heading) of every step of the LMS system's run."""
    from auvnav.cosim import ssp
    system = ssp.read_system(SYSTEMS / system_name)
    r = chain(system_parameters(system, seed), "lms").run(system.default_experiment[1])
    return list(zip(r["sonar.range"][1:].tolist(), r["sonar.bearing"][1:].tolist(),
                    r["vehicle.speed_measured"][1:].tolist(), r["vehicle.heading_measured"][1:].tolist()))


def ekf_parameters(lms_system: str, ekf_system: str | None = None) -> dict:
    """The EKF's navigator parameters: the -ekf system's if there is one, else the LMS system's
    map and initial estimate with the sonar's range noise."""
    if ekf_system and (SYSTEMS / ekf_system).is_dir():
        return system_parameters(SYSTEMS / ekf_system)["navigator"]
    p = system_parameters(SYSTEMS / lms_system)
    nav = {k: v for k, v in p["navigator"].items() if k.startswith("map[") or k in ("x0", "y0")}
    nav["range_noise"] = p["sonar"].get("range_noise", 0.0225)
    return nav


def navigators(lms_system: str, ekf_system: str | None):
    lms_p = system_parameters(SYSTEMS / lms_system)["navigator"]
    out = {"LMS analytic": lambda: LmsNavigator.from_parameters({**lms_p, "table": False})}
    try:
        LmsNavigator.from_parameters({**lms_p, "table": True})
        out["LMS table"] = lambda: LmsNavigator.from_parameters({**lms_p, "table": True})
    except KeyError:            # a navigator without the table option
        pass
    ekf_p = ekf_parameters(lms_system, ekf_system)
    out["EKF"] = lambda: EkfNavigator.from_parameters(ekf_p)
    return out


def time_updates(make, inputs, repeat_index) -> float:
    nav = make()
    update = nav.update
    t0 = time.perf_counter()
    for rng, b, v, h in inputs:
        update(rng, b, v, h, STEP)
    return (time.perf_counter() - t0) / len(inputs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    print(f"machine: {machine()}")

    maps = {"pool": ("pool", "pool-ekf"), "harbour": ("harbour", None), "open": ("open", "open-ekf")}
    cost: dict[tuple[str, str], float] = {}
    best: dict[tuple[str, str], float] = {}
    print(f"cost of one navigator update [us], mean over a run's steps, median of {args.repeat} interleaved rounds")
    header_done = False
    for map_name, (lms_sys, ekf_sys) in maps.items():
        inputs = recorded_inputs(lms_sys)
        returns = sum(1 for i in inputs if i[0] > 0)
        navs = navigators(lms_sys, ekf_sys)
        if not header_done:
            print(f"  {'map':8s} " + " ".join(f"{n:>13s}" for n in navs) + "   steps  returns")
            if "LMS table" not in navs:
                print("  (no LMS table lookup: this navigator has no 'table' parameter)")
            header_done = True
        times = {n: [] for n in navs}
        names = list(navs)
        for k in range(args.repeat):
            for n in names[k % len(names):] + names[:k % len(names)]:
                times[n].append(time_updates(navs[n], inputs, k))
        for n in names:
            cost[map_name, n] = median(times[n])
            best[map_name, n] = min(times[n])
        print(f"  {map_name:8s} " + " ".join(f"{cost[map_name, n] * 1e6:13.2f}" for n in names)
              + f"   {len(inputs):5d}  {returns:7d}")
        print(f"  {'  (min)':8s} " + " ".join(f"{best[map_name, n] * 1e6:13.2f}" for n in names))

    print(f"RMS position error after 2 scans [ft], seeds 1..{args.seeds}: mean (std) [min, max]")
    seeds = range(1, args.seeds + 1)
    err: dict[tuple[str, str], list[float]] = {}
    for scen, (lms_sys, ekf_sys) in (("pool", ("pool", "pool-ekf")), ("open", ("open", "open-ekf"))):
        from auvnav.cosim import ssp
        stop = ssp.read_system(SYSTEMS / lms_sys).default_experiment[1]
        lms_nav = system_parameters(SYSTEMS / lms_sys)["navigator"]
        variants = {"LMS analytic": ("lms", {**lms_nav, "table": False}),
                    "LMS table": ("lms", {**lms_nav, "table": True}),
                    "EKF": ("ekf", ekf_parameters(lms_sys, ekf_sys))}
        if ("pool", "LMS table") not in cost:
            variants.pop("LMS table")
        for name, (kind, nav_p) in variants.items():
            vals = []
            for seed in seeds:
                r = chain(system_parameters(SYSTEMS / lms_sys, seed), kind, nav_p).run(stop)
                e = position_error(r["time"], r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
                vals.append(rms_after(r["time"], e, 18.0))
            err[scen, name] = vals
            print(f"  {scen:5s} {name:13s} {np.mean(vals):.4f} ({np.std(vals, ddof=1):.4f}) "
                  f"[{min(vals):.4f}, {max(vals):.4f}]")

    print("verdict: LMS within 1.5x of the EKF's error at <= 1/5 of its cost (thesis claim)")
    for scen in ("pool", "open"):
        e_ekf = float(np.mean(err[scen, "EKF"]))
        for name in [n for n in ("LMS analytic", "LMS table") if (scen, n) in err]:
            e_lms = float(np.mean(err[scen, name]))
            c_ratio = cost[scen, name] / cost[scen, "EKF"]
            c_min = best[scen, name] / best[scen, "EKF"]
            holds = e_lms / e_ekf <= 1.5 and c_ratio <= 0.2
            print(f"  {scen:5s} {name:13s} error ratio LMS/EKF {e_lms / e_ekf:5.2f}x (<= 1.5x: "
                  f"{'yes' if e_lms / e_ekf <= 1.5 else 'no'}), cost ratio LMS/EKF {c_ratio:5.3f} "
                  f"(<= 0.2: {'yes' if c_ratio <= 0.2 else 'no'}; of the minima {c_min:5.3f}) -> claim "
                  f"{'HOLDS' if holds else 'DOES NOT HOLD'}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
