"""Map learning in C: the native Navigator's learning against its plain LMS update, and the
learning systems all native against their pythonfmu runs, side by side in one run.

    python benchmarks/native_learning.py [--repeat 3] [--build-dir build]

1. Per navigator update, inside the FMU: the C host (tests/chost, --profile) times the
   Navigator's fmi2SetReal + fmi2DoStep + fmi2GetReal per macro step, every FMU native and no
   Python in the process, each learning system as it is (learn_map = true) and the same system
   with learn_map = false (the plain LMS update on the same inputs: the vehicle and sonar do not
   depend on the navigator in the open-loop systems; in the closed-loop patrol and field the
   track differs a little); the difference is what the learning costs per update.
2. The learning systems in our master (Gauss-Seidel), the step loop's wall time: the native FMUs
   (the C step loop) against the pythonfmu FMUs, the results bit for bit the same
   (tests/test_native_learning.py).

Each figure the median over the rounds; the variants of a system run one after the other in
each round, so load hits both alike. The load average is printed before and after.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

from common import REPO, machine, median

sys.path.insert(0, str(REPO / "tests"))

import chost_tools as ct  # noqa: E402

from auvnav.cosim import ssp  # noqa: E402
from auvnav.cosim.build import ensure_fmus  # noqa: E402
from auvnav.cosim.fieldsystem import write_field  # noqa: E402
from auvnav.cosim.master import Simulation  # noqa: E402
from auvnav.cosim.native import ensure_native_fmus, native_dir  # noqa: E402
from auvnav.obstacle_field import generate  # noqa: E402

SYSTEMS = ("pool-unmodeled-learn", "pool-unmodeled-near-learn", "harbour-uncharted", "harbour-patrol-uncharted")
NO_PYTHON = {"PATH": "/usr/bin:/bin"}


def _learning_off(folder: Path, out: Path) -> Path:
    """A copy of a system folder with the navigator's learn_map = false."""
    shutil.copytree(folder, out)
    for ssv in out.glob("*.ssv"):
        text = ssv.read_text()
        new = re.sub(r'(name="learn_map"><ssv:Boolean value=")true(")', r"\1false\2", text)
        if new != text:
            ssv.write_text(new)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    args = ap.parse_args()

    build = Path(args.build_dir)
    ensure_fmus(build)
    ensure_native_fmus(build, 2)
    nat = native_dir(build, 2)
    tmp = Path(tempfile.mkdtemp(prefix="auvnav-bench-native-learning-"))
    folders = {s: REPO / "systems" / s for s in SYSTEMS}
    folders["obstacle field 12"] = write_field(generate(12), tmp / "field-12")
    load0 = os.getloadavg()
    host = ct.compile_host(tmp / "chost")

    # 1. the C host: the navigator's time per macro step, learning on and off
    per_update: dict[str, dict[str, list[float]]] = {}
    steps: dict[str, int] = {}
    for name, folder in folders.items():
        off = _learning_off(folder, tmp / f"{folder.name}-off")
        plans = {}
        for key, f in (("on", folder), ("off", off)):
            plan = tmp / f"{folder.name}-{key}.plan"
            ct.write_plan(f, [nat, build], plan, tmp / f"{folder.name}-{key}-fmus")
            plans[key] = plan
        steps[name] = int(next(line.split()[1] for line in plans["on"].read_text().splitlines()
                               if line.startswith("steps ")))
        per_update[name] = {"on": [], "off": []}
        for _ in range(args.repeat):
            for key, plan in plans.items():
                p = ct.run_host(host, plan, tmp / f"{folder.name}-{key}.csv", NO_PYTHON, "--profile", "--exit", "_exit")
                if p.returncode != 0:
                    raise SystemExit(f"C host failed ({name}, learning {key}): {p.stderr[-2000:]}")
                sec = next(float(line.split()[2]) for line in p.stderr.splitlines()
                           if line.startswith("fmu_seconds navigator "))
                per_update[name][key].append(sec / steps[name])

    # 2. our master: native (C step loop) against pythonfmu
    loops: dict[str, dict[str, list[float]]] = {}
    for name, folder in folders.items():
        system = ssp.read_system(folder)
        loops[name] = {"native": [], "pythonfmu": []}
        for _ in range(args.repeat):
            for key, dirs in (("native", [nat]), ("pythonfmu", [])):
                sim = Simulation(system, build_dir=build, echo_log=False, fmu_dirs=dirs)
                try:
                    sim.load()
                    r = sim.run()
                    if key == "native" and r.meta["step_loop"] != "c":
                        raise SystemExit(f"{name}: the native run did not take the C step loop")
                    loops[name][key].append(r.meta["wall_time"])
                finally:
                    sim.close()
    load1 = os.getloadavg()

    print(f"machine: {machine()}")
    print(f"load average (1, 5, 15 min): before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; median of {args.repeat} rounds")
    print()
    print("1. the native Navigator per update (C host --profile: set inputs + doStep + get outputs)")
    print(f"   {'system':<28} {'steps':>6} {'LMS only':>10} {'learning':>10} {'ratio':>7} {'learning adds':>14}")
    for name in folders:
        off, on = (median(per_update[name][k]) * 1e6 for k in ("off", "on"))
        print(f"   {name:<28} {steps[name]:>6} {off:7.3f} us {on:7.3f} us {on / off:6.1f}x {on - off:10.3f} us")
    print()
    print("2. our master (Gauss-Seidel), the step loop's wall time")
    print(f"   {'system':<28} {'native (C loop)':>16} {'pythonfmu':>11} {'ratio':>7}")
    for name in folders:
        a, b = (median(loops[name][k]) for k in ("native", "pythonfmu"))
        print(f"   {name:<28} {a:13.3f} s {b:9.2f} s {b / a:6.1f}x")


if __name__ == "__main__":
    main()
