"""Map learning (auvnav.mapping, the Navigator's learn_map) over 20 seeds not used for tuning.

    python benchmarks/map_learning.py              # seeds 101-120
    python benchmarks/map_learning.py --seeds 101-103
    python benchmarks/map_learning.py --only near  # pool-unmodeled-near only (also: pool-unmodeled,
                                                   # harbour, nothing (pool, open, pool-survey), cost)

Prints, side by side: per learned feature its centre and radius error against the true world and
its time to learn (first sight -> promotion, in scans of 9 s); false features (learned where the
true world has nothing uncharted) per hour; navigation RMS after two scans with learning off, on,
and with the same world charted; the cost of a navigator update with learning against without.
In-process chains (auvnav.pipeline / auvnav.closed_loop: the co-simulation's numbers).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from common import machine, system_parameters
from auvnav.chart_returns import chart_corrections_run
from auvnav.closed_loop import ClosedLoopChain
from auvnav.environment import Circle
from auvnav.metrics import summary
from auvnav.navigator import LmsNavigator
from auvnav.pipeline import NavigationChain

SCAN = 9.0
PING = 0.0225


def run(system: str, seed: int, learn: bool, stop: float = 72.0, navigator: dict | None = None, closed=False):
    p = system_parameters(f"{__import__('common').SYSTEMS}/{system}", seed)
    p["navigator"] = {**p.get("navigator", {}), **(navigator or {}), "learn_map": learn}
    ch = (ClosedLoopChain if closed else NavigationChain)(p)
    r = ch.run(stop)
    s = summary(r["time"], r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
    return s["rms_after_2_scans"], ch


def uncharted_circles(ch):
    """The true world's circles the navigator's map does not chart."""
    charted = {(c.cx, c.cy, c.r) for c in ch.navigator.potential.environment.primitives if isinstance(c, Circle)}
    return [c for c in ch.sonar.world.primitives if isinstance(c, Circle) and (c.cx, c.cy, c.r) not in charted]


def match(ch):
    """(per true uncharted circle: (centre error, radius error, time to learn [s]) or None, false features)."""
    learner = ch.navigator.learner
    feats = list(learner.features)
    out = []
    for c in uncharted_circles(ch):
        near = [f for f in feats if f.kind == 3 and math.hypot(f.a - c.cx, f.b - c.cy) < c.r + 1.0]
        if near:
            f = min(near, key=lambda f: math.hypot(f.a - c.cx, f.b - c.cy))
            feats.remove(f)
            out.append((math.hypot(f.a - c.cx, f.b - c.cy), f.c - c.r, (f.learned_ping - f.first_ping) * PING))
        else:
            out.append(None)
    return out, len(feats)


def learning_table(system, seeds, charted_system=None, charted_nav=None, stop=72.0):
    rows, off, on, charted, false = [], [], [], [], 0
    for seed in seeds:
        r_off, _ = run(system, seed, False, stop)
        r_on, ch = run(system, seed, True, stop)
        off.append(r_off)
        on.append(r_on)
        if charted_system or charted_nav:
            try:
                r_ch, _ = run(charted_system or system, seed, False, stop, charted_nav)
            except (ValueError, ArithmeticError) as e:
                r_ch = float("nan")
                print(f"  charted run refused, seed {seed}: {e}")
            charted.append(r_ch)
        m, f = match(ch)
        false += f
        rows.append((seed, m))
    return rows, off, on, charted, false


def perfect(system, seeds, stop=72.0):
    """RMS with the uncharted circles given to the navigator as learned features at their true
    place from the start (clustering off): what a perfectly learned feature buys with this
    correction law."""
    from auvnav.mapping import KIND_CIRCLE, Feature
    out = []
    for seed in seeds:
        p = system_parameters(f"{__import__('common').SYSTEMS}/{system}", seed)
        p["navigator"] = {**p["navigator"], "learn_map": True}
        ch = NavigationChain(p)
        learner = ch.navigator.learner
        for c in uncharted_circles(ch):
            learner.features.append(Feature(KIND_CIRCLE, (c.cx, c.cy, c.r, 0.0), 0.0, [c.cx + c.r], [c.cy], [1.0],
                                            learner.gate_range / 3.0, 0, 0))
        learner.cluster = lambda ping: None
        r = ch.run(stop)
        out.append(summary(r["time"], r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])["rms_after_2_scans"])
    return out


def print_features(name, rows):
    n_circ = len(rows[0][1])
    for k in range(n_circ):
        got = [m[k] for _, m in rows if m[k] is not None]
        ce = [g[0] for g in got]
        re = [g[1] for g in got]
        tl = [g[2] for g in got]
        in2 = sum(1 for t in tl if t <= 2 * SCAN)
        print(f"  {name} circle {k + 1}: learned on {len(got)}/{len(rows)} seeds, within 2 scans of first sight "
              f"on {in2}/{len(rows)}")
        if got:
            print(f"    centre error  median {statistics.median(ce):.3f} ft, max {max(ce):.3f} ft, "
                  f"<= 0.15 ft on {sum(c <= 0.15 for c in ce)}/{len(rows)}")
            print(f"    radius error  median {statistics.median(re):+.3f} ft, max |.| {max(abs(r) for r in re):.3f} ft, "
                  f"<= 0.1 ft on {sum(abs(r) <= 0.1 for r in re)}/{len(rows)}")
            print(f"    time to learn median {statistics.median(tl):.1f} s, max {max(tl):.1f} s")


def rms_line(label, off, on, charted=None):
    line = f"  RMS after 2 scans, mean: {label} learning off {np.mean(off):.4f} ft, on {np.mean(on):.4f} ft " \
           f"(on / off {np.mean(on) / np.mean(off):.3f})"
    if charted:
        c = np.nanmean(charted)
        line += (f", charted {c:.4f} ft (on / charted {np.mean(on) / c:.3f})" if c < 1.0 else
                 f", charted {c:.4f} ft (the charted map diverges)")
    print(line)


def cost(seed=101, repeats=9):
    """Mean CPU time (time.process_time: the machine is shared, and wall time counts the other
    processes' turns) of LmsNavigator.update on recorded pool-unmodeled inputs, learning off and
    on, interleaved; medians of the repeats, and the median of the per-repeat ratios."""
    p = system_parameters(f"{__import__('common').SYSTEMS}/pool-unmodeled", seed)
    r = NavigationChain(p).run(72.0)
    cols = ("sonar.range", "sonar.bearing", "vehicle.speed_measured", "vehicle.heading_measured")
    ins = list(zip(*(r[c][1:].tolist() for c in cols)))     # Python floats, as the FMU gets them
    times = {False: [], True: []}
    for _ in range(repeats):
        for learn in (False, True):
            nav = LmsNavigator.from_parameters({**p["navigator"], "learn_map": learn})
            t0 = time.process_time()
            for rng, b, v, h in ins:
                nav.update(rng, b, v, h, PING)
            times[learn].append((time.process_time() - t0) / len(ins))
    off, on = statistics.median(times[False]), statistics.median(times[True])
    ratio = statistics.median(b / a for a, b in zip(times[False], times[True]))
    print(f"  navigator update (pool-unmodeled, {len(ins)} pings, CPU time, median of {repeats}): learning off "
          f"{off * 1e6:.2f} us, on {on * 1e6:.2f} us; on / off {ratio:.2f} (median of the per-repeat ratios, "
          f"{min(b / a for a, b in zip(times[False], times[True])):.2f} .. "
          f"{max(b / a for a, b in zip(times[False], times[True])):.2f}), learning's own cost / LMS update "
          f"{(on - off) / off:.2f}")


def near_run(system, seed, learn):
    """(x error RMS over t >= 18 s, [(time, chart-corrected)] of the returns off world[2], the chain)."""
    p = system_parameters(f"{__import__('common').SYSTEMS}/{system}", seed)
    p["navigator"] = {**p["navigator"], "learn_map": learn}
    return chart_corrections_run(NavigationChain(p), surface=20)      # world[2], the cylinder


def near_table(seeds):
    """pool-unmodeled-near (Fig. 3.8's cylinder at (1, 3), 0.75 ft from the x = 0 wall) with
    learning off and on, against the far-cylinder case (pool-unmodeled) at the pinned lambda 50."""
    x = {}
    for system in ("pool-unmodeled-near", "pool-unmodeled"):
        for learn in (False, True):
            runs = [near_run(system, seed, learn) for seed in seeds]
            x[system, learn] = [r[0] for r in runs]
            if system == "pool-unmodeled-near":
                late = sum(1 for r in runs for t, c in r[1] if t >= 18.0)
                wrong = sum(1 for r in runs for t, c in r[1] if t >= 18.0 and c)
                line = f"  learning {'on ' if learn else 'off'}: returns off the (1, 3) cylinder after 18 s corrected on " \
                       f"the chart {wrong}/{late}"
                if learn:
                    after = wrong_after = 0
                    errs = []
                    for r in runs:
                        feats = [f for f in r[2].navigator.learner.features if f.kind == 3
                                 and math.hypot(f.a - 1.0, f.b - 3.0) < 1.25]
                        if not feats:
                            continue
                        f = min(feats, key=lambda f: math.hypot(f.a - 1.0, f.b - 3.0))
                        errs.append((math.hypot(f.a - 1.0, f.b - 3.0), f.c - 0.25, (f.learned_ping - f.first_ping) * PING))
                        after += sum(1 for t, c in r[1] if t > f.learned_ping * PING)
                        wrong_after += sum(1 for t, c in r[1] if t > f.learned_ping * PING and c)
                    line += f"; after the cylinder is learned {wrong_after}/{after}"
                    print(line)
                    print_features("pool-unmodeled-near", [(s, [e]) for s, e in zip(seeds, errs)]
                                   + [(s, [None]) for s in seeds[len(errs):]])
                else:
                    print(line)
    for learn in (False, True):
        near, far = np.array(x["pool-unmodeled-near", learn]), np.array(x["pool-unmodeled", learn])
        print(f"  x error RMS (t >= 18 s), learning {'on ' if learn else 'off'}: near {near.mean():.4f} ft, far "
              f"{far.mean():.4f} ft: near / far {near.mean() / far.mean():.3f} (per seed {min(near / far):.2f} .. "
              f"{max(near / far):.2f})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="101-120")
    ap.add_argument("--only", choices=("pool-unmodeled", "harbour", "near", "nothing", "cost"),
                    help="only this section")
    a = ap.parse_args()
    lo, _, hi = a.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))
    print(machine())
    print(f"seeds {seeds[0]}-{seeds[-1]}")

    def want(section):
        return a.only in (None, section)

    if want("pool-unmodeled"):
        pool_unmodeled(seeds)
    if want("harbour"):
        harbour(seeds)
    if want("near"):
        print("pool-unmodeled-near (Fig. 3.8's cylinder at (1, 3), 0.75 ft from the x = 0 wall; far: pool-unmodeled)")
        near_table(seeds)
    if want("nothing"):
        nothing(seeds)
    if want("cost"):
        print("cost")
        cost(seeds[0])


def pool_unmodeled(seeds):
    print("pool-unmodeled (two uncharted cylinders r 0.25 ft; charted: the cylinders in the map at lambda 50)")
    cyl = {f"map[{i}].{k}": v for i, (cx, cy) in ((2, (3.0, 3.0)), (3, (9.0, 9.0)))
           for k, v in (("kind", 3), ("a", cx), ("b", cy), ("c", 0.25), ("d", 0.0))}
    rows, off, on, charted, false = learning_table("pool-unmodeled", seeds, charted_nav=cyl)
    print_features("pool-unmodeled", rows)
    print(f"  false features: {false} in {len(seeds)} x 72 s")
    rms_line("pool-unmodeled", off, on, charted)
    print(f"  RMS with the cylinders as perfect learned features: {np.mean(perfect('pool-unmodeled', seeds)):.4f} ft")


def harbour(seeds):
    print("harbour-uncharted (the buoy r 0.2 ft off the chart; charted: systems/harbour)")
    rows, off, on, charted, false = learning_table("harbour-uncharted", seeds, charted_system="harbour")
    print_features("harbour-uncharted", rows)
    print(f"  false features: {false} in {len(seeds)} x 72 s")
    rms_line("harbour-uncharted", off, on, charted)
    print(f"  RMS with the buoy as a perfect learned feature: {np.mean(perfect('harbour-uncharted', seeds)):.4f} ft")


def nothing(seeds):
    for system, stop, closed in (("pool", 72.0, False), ("open", 600.0, False), ("pool-survey", 600.0, True)):
        off, on, false = [], [], 0
        for seed in seeds:
            off.append(run(system, seed, False, stop, closed=closed)[0])
            r_on, ch = run(system, seed, True, stop, closed=closed)
            on.append(r_on)
            false += len(ch.navigator.learner.features) + ch.navigator.learner.retired
        hours = len(seeds) * stop / 3600.0
        print(f"{system} ({len(seeds)} x {stop:.0f} s, nothing uncharted): false features {false} "
              f"({false / hours:.2f} per hour)")
        rms_line(system, off, on)


if __name__ == "__main__":
    main()
