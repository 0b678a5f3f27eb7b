"""Helpers shared by the benchmark scripts: a system's parameters, the in-process navigation
chain with either navigator, the machine description, interleaved timing, and the native
benchmarks' preamble (the FMUs built, the system read: :func:`native_setup`) and master run."""

from __future__ import annotations

import argparse
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from auvnav.cosim import ssp  # noqa: E402
from auvnav.ekf import EkfNavigator  # noqa: E402
from auvnav.metrics import summary  # noqa: E402
from auvnav.navigator import LmsNavigator  # noqa: E402
from auvnav.pipeline import NavigationChain  # noqa: E402
from auvnav.smoother import TrackSmoother  # noqa: E402

SYSTEMS = REPO / "systems"


def system_parameters(system, seed: int | None = None) -> dict:
    """component -> {variable: value} of a system's parameter bindings, with every seed set."""
    if not isinstance(system, ssp.System):
        system = ssp.read_system(system)
    params = {c: {k: v for k, (_, v) in p.items()} for c, p in system.parameters.items()}
    if seed is not None:
        for comp in ("vehicle", "sonar"):
            params.setdefault(comp, {})["seed"] = int(seed)
    return params


def chain(params: dict, navigator: str = "lms", navigator_params: dict | None = None) -> NavigationChain:
    """The in-process chain (same numbers as the Gauss-Seidel co-simulation) with the LMS
    navigator or the EKF; ``navigator_params`` replaces the system's navigator parameters."""
    nav_p = navigator_params if navigator_params is not None else params.get("navigator", {})
    base = {k: v for k, v in params.items() if k != "navigator"}
    ch = NavigationChain(base)
    ch.navigator = (EkfNavigator if navigator == "ekf" else LmsNavigator).from_parameters(nav_p)
    window = int(params.get("smoother", {}).get("window", 400))
    ch.smoother = TrackSmoother(window, ch.navigator.x, ch.navigator.y)
    return ch


def run_summary(ch: NavigationChain, stop_time: float) -> dict:
    r = ch.run(stop_time)
    return summary(r["time"], r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])


def machine() -> str:
    """nproc, CPU model, Python, numpy (and the FMI tools) in one line."""
    import os

    import numpy as np
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        cpu = platform.processor() or "?"
    versions = []
    for mod in ("fmpy", "pythonfmu", "libcosimpy", "distributed"):
        try:
            from importlib.metadata import version
            versions.append(f"{mod} {version(mod)}")
        except Exception:  # noqa: BLE001
            pass
    return (f"nproc {os.cpu_count()}, {cpu}, {platform.system()} {platform.machine()}, "
            f"Python {platform.python_version()}, numpy {np.__version__}, " + ", ".join(versions))


def median(values) -> float:
    return statistics.median(values)


def interleaved(funcs: dict, repeat: int) -> dict[str, list[float]]:
    """Call each function once per round, rotating the order every round; wall times [s]."""
    names = list(funcs)
    out = {n: [] for n in names}
    for k in range(repeat):
        order = names[k % len(names):] + names[:k % len(names)]
        for n in order:
            t0 = time.perf_counter()
            funcs[n]()
            out[n].append(time.perf_counter() - t0)
    return out


def python_subprocess(code: str, *args: str, timeout: float = 600) -> str:
    """Run code in a fresh interpreter (own FMU module cache); its stdout."""
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout,
                       cwd=str(REPO))
    if p.returncode != 0:
        raise RuntimeError(f"subprocess failed ({p.returncode}): {p.stderr[-2000:]}")
    return p.stdout


@dataclass
class NativeSetup:
    """What :func:`native_setup` gives: the parsed arguments, the build folder (the Python FMUs),
    the native FMUs' folder, the system and its experiment (start, stop, step, macro steps)."""

    args: argparse.Namespace
    build: Path
    native: Path
    system: ssp.System
    t0: float
    stop: float
    step: float
    n_steps: int


def native_setup(doc: str, system_dir: Path, repeat: int, arguments=None) -> NativeSetup:
    """The preamble the native benchmarks share: ``--repeat`` (default ``repeat``) and
    ``--build-dir`` (default build/; ``arguments(parser)`` adds more), the Python FMUs and their C
    twins built or brought up to date there, and the system read."""
    from auvnav.cosim.build import ensure_fmus
    from auvnav.cosim.native import ensure_native_fmus, native_dir

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=repeat)
    if arguments is not None:
        arguments(ap)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    args = ap.parse_args()
    build = Path(args.build_dir)
    ensure_fmus(build)
    ensure_native_fmus(build, 2)
    system = ssp.read_system(system_dir)
    t0, stop, step = system.default_experiment
    return NativeSetup(args, build, native_dir(build, 2), system, t0, stop, step, int(round((stop - t0) / step)))


def master_run(system: ssp.System, build: Path, fmu_dirs=(), step_loop: str = "auto"):
    """One run of ``system`` by our master (load, run, close): its Result."""
    from auvnav.cosim.master import Simulation

    sim = Simulation(system, build_dir=build, echo_log=False, fmu_dirs=list(fmu_dirs), step_loop=step_loop)
    try:
        sim.load()
        return sim.run()
    finally:
        sim.close()
