"""The native (C) FMUs against the pythonfmu FMUs and the in-process chain, side by side in one run.

    python benchmarks/native.py [--repeat 7] [--build-dir build]

The pool (72 s at 0.0225 s: 3200 macro steps, 4 FMUs), each figure the median over the rounds,
the variants interleaved round by round (the order rotating) so machine load hits all alike:

1. Our master (Gauss-Seidel), the step loop's wall time: the native FMUs (the master steps them in
   C, auvnav.cosim.steploop), the native FMUs with the master's Python loop, the pythonfmu FMUs,
   and the in-process chain (auvnav.pipeline.NavigationChain, the same core classes without FMI).
   Per-FMU cost per macro step = loop time / (4 x 3200).
2. Inside the FMUs: the C host (tests/chost) times each FMU's fmi2SetReal + fmi2DoStep +
   fmi2GetReal (--profile), native and pythonfmu.
3. The same pool in libcosim (simulate_until, every variable observed) and in the C host, native
   and pythonfmu.

Targets: native per-FMU cost >= 10x lower than pythonfmu's; the native pool
co-simulation no slower than the in-process chain.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from common import REPO, interleaved, machine, master_run, median, native_setup, system_parameters

sys.path.insert(0, str(REPO / "tests"))

import chost_tools as ct  # noqa: E402

from auvnav.cosim import ssp  # noqa: E402
from auvnav.cosim.engines import run_libcosim_isolated  # noqa: E402
from auvnav.pipeline import NavigationChain  # noqa: E402

POOL = REPO / "systems" / "pool"
NO_PYTHON = {"PATH": "/usr/bin:/bin"}


def main() -> None:
    setup = native_setup(__doc__, POOL, 7)
    args, build, nat, system = setup.args, setup.build, setup.native, setup.system
    params = system_parameters(system)
    stop, step, n = setup.stop, setup.step, setup.n_steps
    n_fmus = len(system.components)
    loops: dict[str, list[float]] = {"native": [], "native, Python loop": [], "pythonfmu": [], "in-process chain": []}

    def master(key, dirs, step_loop):
        return lambda: loops[key].append(master_run(system, build, dirs, step_loop).meta["wall_time"])

    def in_process():
        import time
        t0 = time.perf_counter()
        NavigationChain(params).run(stop, step)
        loops["in-process chain"].append(time.perf_counter() - t0)

    interleaved({"native": master("native", [nat], "auto"),
                 "native, Python loop": master("native, Python loop", [nat], "python"),
                 "pythonfmu": master("pythonfmu", [], "auto"), "in-process chain": in_process}, args.repeat)

    # the C host and libcosim
    tmp = Path(tempfile.mkdtemp(prefix="auvnav-bench-native-"))
    host = ct.compile_host(tmp / "chost")
    plans = {"native": ct.write_plan(POOL, [nat, build], tmp / "native.plan", tmp / "native-fmus"),
             "pythonfmu": ct.write_plan(POOL, [build], tmp / "python.plan", tmp / "python-fmus")}
    host_loop = {k: [] for k in plans}
    host_fmu = {k: {c: [] for c in system.components} for k in plans}
    for _ in range(args.repeat):
        for key in plans:
            env = NO_PYTHON if key == "native" else ct.python_host_env(NO_PYTHON)
            p = ct.run_host(host, tmp / f"{'native' if key == 'native' else 'python'}.plan", tmp / f"{key}.csv", env,
                            "--profile", "--exit", "_exit")
            if p.returncode != 0:
                raise SystemExit(f"C host failed ({key}): {p.stderr[-2000:]}")
            host_loop[key].append(float(ct.stderr_value(p, "loop_seconds")))
            for line in p.stderr.splitlines():
                if line.startswith("fmu_seconds "):
                    _, comp, sec = line.split()
                    host_fmu[key][comp].append(float(sec))
    packed = {"native": ssp.pack_system(POOL, [nat, build], tmp / "pool-native.ssp"),
              "pythonfmu": ssp.pack_system(POOL, [build], tmp / "pool-python.ssp")}
    jobs = {f"{key}|{r}": (path, {}) for r in range(args.repeat) for key, path in packed.items()}
    lc = run_libcosim_isolated(jobs)
    lc_loop = {key: [lc[f"{key}|{r}"].meta["wall_time"] for r in range(args.repeat)] for key in packed}

    us = 1e6 / n
    print(f"machine: {machine()}")
    print(f"pool: {stop:g} s at {step:g} s = {n} macro steps, {n_fmus} FMUs, median of {args.repeat} interleaved rounds")
    print()
    print("1. our master (Gauss-Seidel), step loop      per macro step   per FMU per step")
    for key in loops:
        m = median(loops[key])
        per_fmu = "" if key == "in-process chain" else f"{m * us / n_fmus:10.2f} us"
        print(f"   {key:<38} {m * us:10.2f} us    {per_fmu}")
    native, python, chain = (median(loops[k]) for k in ("native", "pythonfmu", "in-process chain"))
    native_py = median(loops["native, Python loop"])
    print(f"   per-FMU cost, pythonfmu / native          {python / native:10.1f}x   (target >= 10x: "
          f"{'met' if python / native >= 10 else 'not met'}; with the Python loop {python / native_py:.1f}x)")
    print(f"   native pool / in-process chain            {native / chain:10.2f}x   (target <= 1x: "
          f"{'met' if native <= chain else 'not met'}; with the Python loop {native_py / chain:.2f}x)")
    print()
    print("2. inside each FMU (C host --profile), per macro step: set inputs + doStep + get outputs")
    print(f"   {'component':<12} {'native':>12} {'pythonfmu':>12} {'ratio':>8}")
    for comp in system.components:
        a, b = median(host_fmu["native"][comp]) * us, median(host_fmu["pythonfmu"][comp]) * us
        print(f"   {comp:<12} {a:9.3f} us {b:9.1f} us {b / a:7.0f}x")
    print()
    print("3. the same pool in other hosts, step loop per macro step")
    for key in packed:
        print(f"   libcosim, {key:<10} {median(lc_loop[key]) * us:10.2f} us")
    for key in plans:
        print(f"   C host, {key:<12} {median(host_loop[key]) * us:10.2f} us"
              + ("   (no Python in the process)" if key == "native" else "   (libpython preloaded)"))
    print(f"   libcosim pythonfmu / native {median(lc_loop['pythonfmu']) / median(lc_loop['native']):.1f}x, "
          f"C host pythonfmu / native {median(host_loop['pythonfmu']) / median(host_loop['native']):.0f}x")


if __name__ == "__main__":
    main()
