"""The C host of tests/chost/: compile it, write its plan from an SSP system, run it, read its CSV
(used by tests/test_chost.py and benchmarks/native.py).

The environment a non-Python host needs for pythonfmu FMUs (what :func:`python_host_env` sets, see
tests/chost/README.md): LD_PRELOAD of the libpython the FMUs were built for (the FMU's library is
not linked against it), PYTHONHOME = that Python's prefix (the embedded interpreter finds the
standard library there), PYTHONPATH = the site-packages that hold numpy (a venv's are not found
from the base prefix).
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description

from auvnav.columns import read_columns
from auvnav.cosim import ssp
from auvnav.cosim.native import find_cc, fmi_headers_dir

REPO = Path(__file__).resolve().parents[1]
CHOST_DIR = REPO / "tests" / "chost"
_TYPES = {"Real": "R", "Float64": "R", "Integer": "I", "Int32": "I", "Boolean": "B", "String": "S"}


def compile_host(out: Path, cc: str | None = None, extra_flags=()) -> Path:
    """Compile tests/chost/chost.c into ``out`` (C99, -ldl)."""
    cc = cc or find_cc()
    if not cc:
        raise RuntimeError("no C compiler")
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", *extra_flags, f"-I{fmi_headers_dir()}", "-o", str(out),
           str(CHOST_DIR / "chost.c"), "-ldl"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def write_plan(system_path, search_dirs, plan: Path, unzip_root: Path, *, seed: int | None = None,
               stop_time: float | None = None) -> list[str]:
    """The host's plan for a system (the FMUs resolved as our master resolves them, extracted
    under ``unzip_root``); returns the CSV's column names (as our master's results)."""
    system = ssp.read_system(system_path)
    order = ssp.topological_order(system)
    start, stop, step = system.default_experiment
    start = float(start or 0.0)
    stop = float(stop_time if stop_time is not None else (stop if stop is not None else 72.0))
    step = float(step)
    n = int(round((stop - start) / step))
    feeds = {(c.end_element, c.end_connector): (c.start_element, c.start_connector) for c in system.connections}
    lines = [f"start {start!r}", f"stop {stop!r}", f"step {step!r}", f"steps {n}"]
    outputs: dict[str, list[str]] = {}
    variables = {}
    blocks = {}
    for name in order:
        fmu = ssp.resolve_fmu(system, name, search_dirs=search_dirs)
        unzip = extract(str(fmu), unzipdir=str(unzip_root / name))
        md = read_model_description(unzip)
        if not md.fmiVersion.startswith("2"):
            raise ValueError(f"{name}: the C host runs FMI 2.0 FMUs, {fmu} is {md.fmiVersion}")
        mi = md.coSimulation.modelIdentifier
        lib = Path(unzip) / "binaries" / "linux64" / f"{mi}.so"
        if any(ch.isspace() for ch in str(lib)):
            raise ValueError(f"{lib}: the C host's plan is split at white space; extract the FMUs to a folder "
                             f"without any (unzip_root {unzip_root})")
        vars_ = {v.name: v for v in md.modelVariables}
        variables[name] = vars_
        block = [f"component {name} {lib} {Path(unzip, 'resources').as_uri()} {md.guid}"]
        params = {k: v for k, (_, v) in system.parameters.get(name, {}).items()}
        if seed is not None and "seed" in vars_:
            params["seed"] = seed
        for var, value in params.items():
            v = vars_[var]
            t = _TYPES[v.type]
            if t == "S":
                if "\n" in str(value) or "\r" in str(value):
                    raise ValueError(f"{name}.{var}: the C host's plan takes one-line String values")
                block.append(f"param S {v.valueReference} {value}")
                continue
            if t == "B":
                value = 1 if str(value).strip().lower() in ("true", "1") or value is True else 0
            block.append(f"param {t} {v.valueReference} {float(value)!r}")
        outputs[name] = [c for c in system.components[name].connectors if vars_[c].causality == "output"]
        for c in outputs[name]:
            block.append(f"output {vars_[c].valueReference} {name}.{c}")
        blocks[name] = block
    columns = [f"{n_}.{c}" for n_ in order for c in outputs[n_]]
    in_columns = []
    for name in order:
        for conn in system.components[name].connectors:
            v = variables[name][conn]
            src = feeds.get((name, conn))
            if v.causality != "input" or src is None:
                continue
            blocks[name].append(f"input {v.valueReference} {order.index(src[0])} {outputs[src[0]].index(src[1])} "
                                f"{name}.{conn}")
            in_columns.append(f"{name}.{conn}")
    for name in order:
        lines += blocks[name]
    plan.write_text("\n".join(lines) + "\n")
    return columns + in_columns


def python_host_env(base: dict | None = None) -> dict:
    """The environment a non-Python host needs to run pythonfmu FMUs of this Python."""
    env = dict(base if base is not None else {"PATH": "/usr/bin:/bin"})
    libdir = sysconfig.get_config_var("LIBDIR")
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    env["LD_PRELOAD"] = str(Path(libdir) / soname)
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p.endswith("site-packages"))
    return env


def run_host(host: Path, plan: Path, out_csv: Path, env: dict, *args, timeout=600) -> subprocess.CompletedProcess:
    return subprocess.run([str(host), str(plan), str(out_csv), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """The host's results.csv (the repository's column CSV format)."""
    return read_columns(path)


def stderr_value(proc, key: str) -> str | None:
    for line in proc.stderr.splitlines():
        if line.startswith(key + " "):
            return line[len(key) + 1:].strip()
    return None


def needs_python(plan: Path) -> bool:
    """True when a plan's FMUs include one that runs Python (pythonfmu): the host then needs
    :func:`python_host_env` and the ``--exit _exit`` end."""
    for line in plan.read_text().splitlines():
        if line.startswith("component "):
            lib = Path(line.split()[2])
            md = read_model_description(str(lib.parents[2]))
            if "pythonfmu" in (md.generationTool or "").lower():
                return True
    return False


def run_system(host: Path, system_path, search_dirs, work: Path, *args, base_env: dict | None = None,
               stop_time: float | None = None):
    """One system in the C host: ``(columns as read_csv gives them, the process, the host's own
    loop seconds, wall seconds of extracting the FMUs and running the host)``; the environment is
    the bare ``base_env`` for native FMUs and :func:`python_host_env` of it when a pythonfmu FMU
    takes part. Raises RuntimeError with the host's stderr when it fails."""
    import time

    base_env = dict(base_env if base_env is not None else {"PATH": "/usr/bin:/bin"})
    name = Path(system_path).name
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    plan = work / f"{name}.plan"
    write_plan(system_path, search_dirs, plan, work / f"{name}-fmus", stop_time=stop_time)
    python = needs_python(plan)
    env = python_host_env(base_env) if python else base_env
    out = work / f"{name}.csv"
    proc = run_host(host, plan, out, env, *args, *(("--exit", "_exit") if python else ()))
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"C host, {name}: exit status {proc.returncode}: {proc.stderr[-2000:]}")
    return read_csv(out), proc, float(stderr_value(proc, "loop_seconds")), wall
