"""The closed loop all-native: pool-survey (600 s, the Guidance's C twin included) against the
pythonfmu FMUs, side by side in one run.

    python benchmarks/guidance_native.py [--repeat 3] [--build-dir build]

pool-survey (600 s at 0.0225 s: 26667 macro steps, 5 FMUs), each figure the median over the
rounds, the variants interleaved round by round:

1. Our master (Gauss-Seidel), the step loop's wall time and the whole run (load, initialization,
   results): the native FMUs (all native: the C step loop, auvnav.cosim.steploop) against the
   pythonfmu FMUs (the master's Python loop). Target: the all-native run >= 20x faster.
2. Inside the FMUs: the C host (tests/chost --profile) times each FMU's fmi2SetReal + fmi2DoStep
   + fmi2GetReal per macro step, native and pythonfmu: the Guidance's per-step cost.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from common import REPO, interleaved, machine, master_run, median, native_setup

sys.path.insert(0, str(REPO / "tests"))

import chost_tools as ct  # noqa: E402


SURVEY = REPO / "systems" / "pool-survey"
NO_PYTHON = {"PATH": "/usr/bin:/bin"}


def main() -> None:
    setup = native_setup(__doc__, SURVEY, 3)
    args, build, nat, system = setup.args, setup.build, setup.native, setup.system
    stop, step, n = setup.stop, setup.step, setup.n_steps
    loops: dict[str, list[float]] = {"native": [], "pythonfmu": []}
    whole: dict[str, list[float]] = {"native": [], "pythonfmu": []}
    loop_kind: dict[str, str] = {}

    def master(key, dirs):
        def run():
            t0 = time.perf_counter()
            res = master_run(system, build, dirs)
            loops[key].append(res.meta["wall_time"])
            loop_kind[key] = res.meta.get("step_loop", "?")
            whole[key].append(time.perf_counter() - t0)
        return run

    interleaved({"native": master("native", [nat]), "pythonfmu": master("pythonfmu", [])}, args.repeat)

    tmp = Path(tempfile.mkdtemp(prefix="auvnav-bench-guidance-"))
    host = ct.compile_host(tmp / "chost")
    plans = {"native": ct.write_plan(SURVEY, [nat, build], tmp / "native.plan", tmp / "native-fmus"),
             "pythonfmu": ct.write_plan(SURVEY, [build], tmp / "python.plan", tmp / "python-fmus")}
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

    us = 1e6 / n
    print(f"machine: {machine()}")
    print(f"pool-survey: {stop:g} s at {step:g} s = {n} macro steps, {len(system.components)} FMUs, median of "
          f"{args.repeat} interleaved rounds")
    print()
    print("1. our master (Gauss-Seidel)        step loop   per macro step   whole run")
    for key in loops:
        print(f"   {key:<10} ({loop_kind[key]} loop)       {median(loops[key]):8.2f} s   {median(loops[key]) * us:9.1f} us"
              f"   {median(whole[key]):8.2f} s")
    ratio = median(loops["pythonfmu"]) / median(loops["native"])
    ratio_whole = median(whole["pythonfmu"]) / median(whole["native"])
    print(f"   pythonfmu / native: step loop {ratio:.1f}x, whole run {ratio_whole:.1f}x   (target >= 20x: "
          f"{'met' if ratio >= 20 else 'not met'})")
    print()
    print("2. inside each FMU (C host --profile), per macro step: set inputs + doStep + get outputs")
    print(f"   {'component':<12} {'native':>12} {'pythonfmu':>12} {'ratio':>8}")
    for comp in system.components:
        a, b = median(host_fmu["native"][comp]) * us, median(host_fmu["pythonfmu"][comp]) * us
        print(f"   {comp:<12} {a:9.3f} us {b:9.1f} us {b / a:7.0f}x")
    print(f"   C host step loop: native {median(host_loop['native']) * us:.2f} us, pythonfmu "
          f"{median(host_loop['pythonfmu']) * us:.1f} us per macro step "
          f"({median(host_loop['pythonfmu']) / median(host_loop['native']):.0f}x)")


if __name__ == "__main__":
    main()
