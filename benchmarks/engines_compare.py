"""Our co-simulation runner against libcosim and fmpy.ssp on the same packed pool .ssp, side by side.

    python benchmarks/engines_compare.py [--repeat 5] [--build-dir build] [--system pool]

Each round runs every engine once, the order rotating from round to round (so machine load hits
all alike); the figures are medians over the rounds. All three run the four FMUs of one build
for the pool's 72 s at 0.0225 s (3200 macro steps) and record every output:

* ours: ``auvnav.cosim.master.simulate_system`` on the .ssp, Jacobi (like the other two) and
  Gauss-Seidel (our default);
* libcosim: ``CosimExecution.from_ssp_file`` + a time-series observer on every Real variable,
  ``simulate_until`` (auvnav.cosim.engines.run_libcosim);
* fmpy.ssp: ``fmpy.ssp.simulation.simulate_ssp`` with the pool's parameters as its parameter set
  (it ignores the SSD's ParameterBindings).

"total" is load + initialization + run (what a user waits for); "loop" is the stepping alone
where the engine lets us time it (fmpy.ssp does not). Targets: ours >= 3x faster
than libcosim and >= 1.5x faster than fmpy.ssp.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from common import REPO, machine, median, system_parameters

from auvnav.cosim import ssp
from auvnav.cosim.build import ensure_fmus
from auvnav.cosim.engines import run_fmpy_ssp, run_libcosim
from auvnav.cosim.hardexit import hard_exit
from auvnav.cosim.master import simulate_system


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--system", default="pool")
    args = ap.parse_args()

    build = Path(args.build_dir)
    ensure_fmus(build)
    folder = REPO / "systems" / args.system
    tmp = Path(tempfile.mkdtemp(prefix="auvnav-bench-"))
    packed = ssp.pack_system(folder, [build], tmp / f"{args.system}.ssp")
    system = ssp.read_system(packed)
    stop, step = system.default_experiment[1], system.default_experiment[2]
    n_steps = int(round(stop / step))
    flat = {f"{c}.{k}": v for c, p in system_parameters(system).items() for k, v in p.items()}

    def ours(algorithm):
        def run():
            t0 = time.perf_counter()
            r = simulate_system(packed, build_dir=None, algorithm=algorithm, echo_log=False)
            return time.perf_counter() - t0, r.meta["wall_time"]
        return run

    def libcosim():
        t0 = time.perf_counter()
        r = run_libcosim(packed)
        return time.perf_counter() - t0, r.meta["wall_time"]

    def fmpy_ssp():
        t0 = time.perf_counter()
        run_fmpy_ssp(packed, parameters=flat)
        return time.perf_counter() - t0, None

    engines = {"ours (jacobi)": ours("jacobi"), "ours (gauss-seidel)": ours("gauss-seidel"),
               "libcosim": libcosim, "fmpy.ssp": fmpy_ssp}
    for f in engines.values():      # warm-up: imports, first dlopen
        f()
    names = list(engines)
    total = {n: [] for n in names}
    loop = {n: [] for n in names}
    for k in range(args.repeat):
        for n in names[k % len(names):] + names[:k % len(names)]:
            t, l = engines[n]()
            total[n].append(t)
            if l is not None:
                loop[n].append(l)

    print(f"machine: {machine()}")
    print(f"system: {args.system} ({packed.name}), {stop:g} s at {step:g} s = {n_steps} macro steps, "
          f"{len(system.components)} FMUs; median of {args.repeat} interleaved rounds")
    print(f"  {'engine':22s} {'total [ms]':>11s} {'loop [ms]':>10s} {'us/step':>8s}")
    for n in names:
        t = median(total[n])
        l = median(loop[n]) if loop[n] else float("nan")
        print(f"  {n:22s} {t * 1e3:11.1f} {l * 1e3:10.1f} {t / n_steps * 1e6:8.1f}")
    o = median(total["ours (jacobi)"])
    lc, fs = median(total["libcosim"]), median(total["fmpy.ssp"])
    print(f"  ours (jacobi) vs libcosim   {lc / o:6.2f}x faster (total)   "
          f"{median(loop['libcosim']) / median(loop['ours (jacobi)']):6.2f}x (loop)   target >= 3x")
    print(f"  ours (jacobi) vs fmpy.ssp   {fs / o:6.2f}x faster (total)                  target >= 1.5x")
    hard_exit(0)    # pythonfmu may abort at interpreter exit (auvnav.cosim.hardexit)


if __name__ == "__main__":
    main()
