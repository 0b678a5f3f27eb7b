"""Pool co-simulation against the same core classes in-process, side by side in one run.

    python benchmarks/pool_overhead.py [--repeat 5]

Prints the wall time of each (median of the repeats, the two interleaved so that machine load
hits both alike), their ratio, and the FMI overhead per FMU per macro step:
(co-simulation - in-process) / (FMUs x steps). Targets (issue 2): ratio <= 3, overhead <= 15 us.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from auvnav.cosim import ssp  # noqa: E402
from auvnav.cosim.build import ensure_fmus  # noqa: E402
from auvnav.cosim.master import Simulation  # noqa: E402
from auvnav.pipeline import NavigationChain  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    args = ap.parse_args()

    ensure_fmus(Path(args.build_dir))
    system = ssp.read_system(REPO / "systems" / "pool")
    params = {c: {k: v for k, (_, v) in p.items()} for c, p in system.parameters.items()}
    stop, step = system.default_experiment[1], system.default_experiment[2]
    n_steps = int(round(stop / step))
    n_fmus = len(system.components)

    cosim, inproc, loop_only = [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        chain = NavigationChain(params)
        chain.run(stop, step)
        inproc.append(time.perf_counter() - t0)

        sim = Simulation(system, build_dir=args.build_dir, echo_log=False)
        t0 = time.perf_counter()
        sim.load()
        result = sim.run()
        cosim.append(time.perf_counter() - t0)
        loop_only.append(result.meta["wall_time"])
        sim.close()

    c, i, l = statistics.median(cosim), statistics.median(inproc), statistics.median(loop_only)
    print(f"machine: {platform.machine()} {platform.python_implementation()} {platform.python_version()}")
    print(f"pool: {stop:g} s at {step:g} s = {n_steps} macro steps, {n_fmus} FMUs, median of {args.repeat}")
    print(f"  in-process (core classes, no FMI)     {i * 1e3:8.1f} ms   {i / n_steps * 1e6:6.2f} us/step")
    print(f"  co-simulation step loop               {l * 1e3:8.1f} ms   {l / n_steps * 1e6:6.2f} us/step")
    print(f"  co-simulation incl. load + init       {c * 1e3:8.1f} ms")
    print(f"  ratio co-simulation loop / in-process {l / i:8.2f}x     (targets: issue 2 <= 3x, issue 5 <= 2x)")
    print(f"  FMI overhead per FMU per macro step   {(l - i) / (n_fmus * n_steps) * 1e6:8.2f} us   (targets: issue 2 <= 15 us, issue 5 <= 10 us)")


if __name__ == "__main__":
    main()
