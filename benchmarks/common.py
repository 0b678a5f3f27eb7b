"""Helpers shared by the benchmark scripts: a system's parameters, the in-process navigation
chain with either navigator, the machine description, interleaved timing."""

from __future__ import annotations

import platform
import statistics
import subprocess
import sys
import time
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
