"""The LMS-against-EKF verdict at tuned parameters, nominal and under model mismatch.

    python benchmarks/navigator_verdict.py [--seeds 20] [--first-seed 11] [--repeat 9]

Both navigators at their tuned parameters (docs/tuning.md and docs/benchmarks.md: ``auvnav tune``
over seeds 1-10), measured on other seeds (default 11-30), beside the values each system pins
(the thesis's lambda / mu, the EKF's defaults). Scenarios:

* nominal: pool, open (the EKF's noise model is the simulation's own);
* model mismatch: the current of open-current (Ch. IV.B.1: neither navigator models it), the
  unmodeled cylinders of pool-unmodeled (returns off surfaces in neither map), reverberation
  (pool with the sonar's false returns inside the walls 8 %, multipath beyond them 4 %, dropouts
  8 % per ping: the rates of pool-data's log), and a compass bias (pool with a constant 2-deg
  compass error, four times the compass's white noise; neither navigator models a bias).

Under mismatch each navigator is run twice: with the parameters tuned on its nominal scenario
(pool or open: a navigator tuned for conditions that are not the ones it meets), and with the
parameters tuned on the mismatch scenario itself (what a user who knew of the mismatch would do).

Error: RMS position error after two scans (t >= 18 s) of navigator.x/y against vehicle.x/y,
mean (std) over the seeds, in-process with the core classes (bit-identical to the co-simulation:
tests/test_pool_system.py, tests/test_ekf.py). Cost: mean time per update over a recorded run
of the scenario (seed ``--first-seed``), both navigators at the parameters tuned on the scenario,
median of ``--repeat`` interleaved rounds (benchmarks/navigator_cost.py's method). Verdict as
navigator_cost.py: the thesis's claim ("comparable to a Kalman filter at a fraction of the
computation") holds on a scenario if the LMS's error is within 1.5x of the EKF's at one fifth of
its cost or less.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from common import SYSTEMS, chain, machine, median, system_parameters

from auvnav.cosim import ssp
from auvnav.ekf import EkfNavigator
from auvnav.metrics import position_error, rms_after
from auvnav.navigator import LmsNavigator

STEP = 0.0225

#: tuned on the nominal scenarios (docs/tuning.md; seeds 1-10, objective rms_after_2_scans)
TUNED_LMS = {"pool": {"lambda": 500.0, "mu": 5.0}, "open": {"lambda": 44.7, "mu": 2.24}}
TUNED_EKF = {"pool": {"velocity_walk": 0.224, "position_walk": 0.000173},
             "open": {"velocity_walk": 0.447, "position_walk": 0.0001}}

REVERB = {"p_false_in": 0.08, "p_false_out": 0.04, "p_dropout": 0.08}
#: label -> (LMS system, EKF system of the noise settings, nominal scenario, overrides,
#: (LMS, EKF) parameters tuned on this scenario itself; docs/benchmarks.md gives the commands)
SCENARIOS = {
    "pool": ("pool", "pool-ekf", "pool", {}, (TUNED_LMS["pool"], TUNED_EKF["pool"])),
    "open": ("open", "open-ekf", "open", {}, (TUNED_LMS["open"], TUNED_EKF["open"])),
    "open-current: current": ("open-current", "open-ekf", "open", {},
                              ({"lambda": 50.0, "mu": 5.0}, {"velocity_walk": 10.0, "position_walk": 0.0316})),
    "pool-unmodeled: cylinders": ("pool-unmodeled", "pool-ekf", "pool", {},
                                  ({"lambda": 200.0, "mu": 1.0}, {"velocity_walk": 0.224, "position_walk": 0.0001})),
    "pool: reverberation": ("pool", "pool-ekf", "pool", {"sonar": REVERB},
                            ({"lambda": 100.0, "mu": 0.316}, {"velocity_walk": 0.224, "position_walk": 0.0003})),
    "pool: compass bias 2 deg": ("pool", "pool-ekf", "pool", {"vehicle": {"heading_bias": 2.0}},
                                 ({"lambda": 50.0, "mu": 0.2}, {"velocity_walk": 0.02, "position_walk": 0.00949})),
}


def _params(lms_system: str, seed: int | None, overrides: dict) -> dict:
    p = system_parameters(SYSTEMS / lms_system, seed)
    for comp, values in overrides.items():
        p.setdefault(comp, {}).update(values)
    return p


def navigator_parameters(lms_system: str, ekf_system: str, lms_values: dict | None, ekf_values: dict | None):
    """{"LMS": ..., "EKF": ...}: the LMS system's navigator (its map, initial estimate, weighting)
    with ``lms_values`` (lambda, mu) over the pinned ones; the EKF with the same map and initial
    estimate and the noise settings of ``ekf_system`` with ``ekf_values`` over them."""
    lms = dict(system_parameters(SYSTEMS / lms_system)["navigator"])
    lms.update(lms_values or {})
    ekf = {k: v for k, v in system_parameters(SYSTEMS / ekf_system)["navigator"].items() if not k.startswith("map[")}
    ekf.update({k: v for k, v in lms.items() if k.startswith("map[") or k in ("x0", "y0")})
    ekf.update(ekf_values or {})
    return {"LMS": lms, "EKF": ekf}


VARIANTS = ("pinned", "tuned nominal", "tuned here")


def errors(lms_system, ekf_system, nominal, overrides, here, seeds) -> dict[str, list[float]]:
    stop = ssp.read_system(SYSTEMS / lms_system).default_experiment[1]
    values = {"pinned": (None, None), "tuned nominal": (TUNED_LMS[nominal], TUNED_EKF[nominal]), "tuned here": here}
    out = {}
    for variant in VARIANTS:
        navs = navigator_parameters(lms_system, ekf_system, *values[variant])
        for kind, nav_p in navs.items():
            key = f"{kind} {variant}"
            if variant == "tuned here" and values["tuned here"] == values["tuned nominal"]:
                out[key] = out[f"{kind} tuned nominal"]
                continue
            vals = []
            for seed in seeds:
                r = chain(_params(lms_system, seed, overrides), kind.lower(), nav_p).run(stop)
                e = position_error(r["time"], r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
                vals.append(rms_after(r["time"], e, 18.0))
            out[key] = vals
    return out


def costs(lms_system, ekf_system, overrides, here, seed, repeat) -> dict[str, float]:
    stop = ssp.read_system(SYSTEMS / lms_system).default_experiment[1]
    r = chain(_params(lms_system, seed, overrides), "lms").run(stop)
    inputs = list(zip(r["sonar.range"][1:].tolist(), r["sonar.bearing"][1:].tolist(),
                      r["vehicle.speed_measured"][1:].tolist(), r["vehicle.heading_measured"][1:].tolist()))
    navs = navigator_parameters(lms_system, ekf_system, *here)
    makers = {"LMS": lambda: LmsNavigator.from_parameters(navs["LMS"]),
              "EKF": lambda: EkfNavigator.from_parameters(navs["EKF"])}
    times = {k: [] for k in makers}
    names = list(makers)
    for k in range(repeat):
        for n in names[k % 2:] + names[:k % 2]:
            nav = makers[n]()
            update = nav.update
            t0 = time.perf_counter()
            for rng, b, v, h in inputs:
                update(rng, b, v, h, STEP)
            times[n].append((time.perf_counter() - t0) / len(inputs))
    return {n: median(t) for n, t in times.items()}


def _claim(ratio: float, c_ratio: float) -> str:
    if ratio <= 1.5 and c_ratio <= 0.2:
        return "HOLDS"
    why = [w for w, bad in (("error", ratio > 1.5), ("cost", c_ratio > 0.2)) if bad]
    return f"does not hold ({' and '.join(why)})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=11)
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(f"machine: {machine()}")
    print(f"tuned on the nominal scenarios (auvnav tune, seeds 1-10): LMS {TUNED_LMS}; EKF {TUNED_EKF}")
    print(f"RMS position error after 2 scans [ft], seeds {seeds.start}-{seeds.stop - 1}: mean (std)")
    cols = [f"{k} {v}" for k in ("LMS", "EKF") for v in VARIANTS]
    print(f"  {'scenario':27s} " + " ".join(f"{c:>17s}" for c in cols))
    verdicts = []
    for label, (lms_sys, ekf_sys, nominal, overrides, here) in SCENARIOS.items():
        err = errors(lms_sys, ekf_sys, nominal, overrides, here, seeds)
        print(f"  {label:27s} " + " ".join(f"{np.mean(err[c]):8.4f} ({np.std(err[c], ddof=1):6.4f})" for c in cols))
        sys.stdout.flush()
        cost = costs(lms_sys, ekf_sys, overrides, here, args.first_seed, args.repeat)
        verdicts.append((label, err, cost))
    print(f"cost per update [us] at the parameters tuned on the scenario, median of {args.repeat} rounds; verdict: "
          "LMS within 1.5x of the EKF's error at <= 1/5 of its cost")
    print(f"  {'scenario':27s} {'LMS us':>7s} {'EKF us':>7s} {'cost':>6s}  {'error LMS/EKF, both tuned nominal':>34s}"
          f"  {'error LMS/EKF, both tuned here':>31s}")
    for label, err, cost in verdicts:
        c_ratio = cost["LMS"] / cost["EKF"]
        r_nom = float(np.mean(err["LMS tuned nominal"]) / np.mean(err["EKF tuned nominal"]))
        r_here = float(np.mean(err["LMS tuned here"]) / np.mean(err["EKF tuned here"]))
        print(f"  {label:27s} {cost['LMS'] * 1e6:7.2f} {cost['EKF'] * 1e6:7.2f} {c_ratio:6.3f}  "
              f"{r_nom:6.2f}x {_claim(r_nom, c_ratio):>26s}  {r_here:6.2f}x {_claim(r_here, c_ratio):>23s}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
