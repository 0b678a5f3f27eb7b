"""Run our packed systems (.ssp) in other co-simulation engines: libcosim, Ecos and fmpy.ssp.

Used by tests/test_engines.py and described in docs/engines.md. All return a
:class:`~auvnav.cosim.results.Result` with the columns our master writes (``component.variable``)
so runs can be compared row by row.

* :func:`run_libcosim`: libcosimpy (the Open Simulation Platform's C++ master, fixed-step Jacobi).
  ``CosimExecution.from_ssp_file`` reads the .ssp as it is: its ParameterBindings and the OSP
  FixedStepAlgorithm annotation (the step size); the stop time is the SSD's DefaultExperiment
  stopTime, which libcosim does not read itself. A time-series observer records every Real
  output and input at every step (row k = time k * step, integer nanoseconds in libcosim).
* :func:`run_ecos`: ecospy (Ecos, the SSP co-simulation engine of pythonfmu's author, fixed-step
  Jacobi). ``EcosSimulation(ssp_path=..., step_size=...)`` reads the .ssp as it is; it applies
  one named parameter set, and only when ``init`` is given its name: every .ssv of our systems
  is named after its system, so ``init(0.0, parameter_set=<system name>)`` applies them all.
  ``step(n)`` steps n times (``step_until`` drops the last step when the accumulated time falls
  short of the end, as it does for 36 s and 54 s runs at 0.0225 s). Row k = after k steps; an
  input read after step k already holds the value Ecos transferred for step k + 1, so input
  columns are shifted one row to show the inputs of the step that ends at t_k (as ours).
* :func:`run_isolated`: either of the two C++ engines for several systems in one child process.
* :func:`run_fmpy_ssp`: ``fmpy.ssp.simulation.simulate_ssp`` (also ``fmpy.ssp.simulate``), which ignores DefaultExperiment and
  ParameterBindings, so the stop time, step size and parameters are passed explicitly here.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from . import ssp
from .results import Result

__all__ = ["run_libcosim", "run_libcosim_isolated", "run_ecos", "ecos_missing", "run_isolated",
           "run_fmpy_ssp", "LibcosimError", "EcosError", "EngineError", "NS", "ENGINES"]

NS = 1_000_000_000  # libcosim's time unit is the nanosecond


class EngineError(RuntimeError):
    """An engine could not load or finish a system."""


class LibcosimError(EngineError):
    """libcosim could not load or finish a system."""


class EcosError(EngineError):
    """Ecos could not load or finish a system (or is not installed)."""


def ecos_missing() -> str | None:
    """Why ecospy cannot run here (not installed, or Debian's libtbb12 missing), else None."""
    try:
        import ecospy  # noqa: F401
    except ImportError as e:
        return f"ecospy is not installed ({e}): pip install ecospy"
    except OSError as e:
        if "tbb" in str(e):
            return f"ecospy needs Debian's libtbb12 (apt-get install libtbb12): {e}"
        return f"ecospy cannot load its library: {e}"
    return None


def run_ecos(ssp_path, *, stop_time: float | None = None, record: bool = True,
             parameter_set: str | None = None, until: bool = False, log_level: str = "warn") -> Result:
    """Run a packed system in Ecos and return every Real connector of the SSD at every step.

    ``parameter_set`` defaults to the SSD's system name (our .ssv files all carry it);
    ``stop_time`` to the SSD's DefaultExperiment stopTime; the step size is the OSP
    FixedStepAlgorithm annotation (Ecos's own reader ignores it: it is passed in). ``record=False``
    steps with one ``step(n)`` and records nothing; ``until=True`` (with ``record=False``) uses
    ``step_until(stop)`` instead, to see what it does. ``result.meta`` has ``wall_time`` (the
    stepping), ``setup_time`` (loading and init), ``end_time`` (Ecos's time at the end) and
    ``steps``. Raises :class:`EcosError`.
    """
    missing = ecos_missing()
    if missing:
        raise EcosError(missing)
    from ecospy import EcosLib, EcosSimulation

    ssp_path = Path(ssp_path)
    system = ssp.read_system(ssp_path)
    _, de_stop, de_step = system.default_experiment
    if de_step is None:
        raise EcosError(f"{ssp_path}: no OSP FixedStepAlgorithm annotation: no step size")
    h = float(de_step)
    stop = float(stop_time if stop_time is not None else (de_stop if de_stop is not None else 72.0))
    n_steps = int(round(stop / h))
    pset = parameter_set if parameter_set is not None else system.name
    EcosLib.set_log_level(log_level)
    t0 = time.perf_counter()
    try:
        sim = EcosSimulation(ssp_path=str(ssp_path), step_size=h)
    except Exception as e:
        raise EcosError(f"{ssp_path}: Ecos could not load the system: {e}") from None
    try:
        if sim.init(0.0, parameter_set=pset) is False:
            raise EcosError(f"{ssp_path}: Ecos init failed: {EcosLib.get_last_error()}")
        setup = time.perf_counter() - t0
        ids = [(f"{c}.{n}", f"{c}::{n}") for c, comp in system.components.items()
               for n, conn in comp.connectors.items() if conn.type == "Real"]
        get = sim.get_real
        rows = []
        t1 = time.perf_counter()
        if record:
            rows.append([get(i) for _, i in ids])
            for _ in range(n_steps):
                sim.step(1)
                rows.append([get(i) for _, i in ids])
        elif until:
            sim.step_until(stop)
        else:
            sim.step(n_steps)
        wall = time.perf_counter() - t1
        end = sim.get_time()
        steps = int(round(end / h))
        sim.terminate()
    finally:
        sim.free()
    if not until and abs(end - n_steps * h) > 1e-6:
        raise EcosError(f"{ssp_path}: Ecos stopped at t = {end:g} s (expected {n_steps * h:g} s)")
    data = np.array(rows, dtype=float) if rows else np.empty((0, len(ids)))
    columns = {}
    if record:
        inputs = {f"{c}.{n}" for c, comp in system.components.items()
                  for n, conn in comp.connectors.items() if conn.kind == "input"}
        for j, (key, _) in enumerate(ids):
            col = data[:, j]
            if key in inputs and len(col) > 1:
                # read after a step, an input already holds what Ecos transferred for the NEXT
                # step: label it with the step that uses it (row k: the inputs of the step that
                # ends at t_k, as our master and libcosim's observer record them)
                col = np.concatenate([col[:1], col[:-1]])
            columns[key] = col
    times = np.arange(len(rows)) * h
    meta = {"system": system.name, "engine": "ecos", "algorithm": "jacobi", "step_size": h,
            "stop_time": n_steps * h, "wall_time": wall, "setup_time": setup, "end_time": end,
            "steps": steps, "parameter_set": pset}
    return Result(times, columns, meta)


def run_libcosim(ssp_path, *, stop_time: float | None = None, record: bool = True,
                 inputs: bool = True, log_level: str = "WARNING") -> Result:
    """Run a packed system in libcosim and return every Real output (and input) at every step.

    ``stop_time`` defaults to the SSD's DefaultExperiment stopTime. ``record=False`` records
    nothing (for a pure timing or "runs to the end" check). ``result.meta`` has ``wall_time``
    (the ``simulate_until`` call), ``setup_time`` (loading the .ssp) and ``end_time`` (what
    libcosim reports as its current time at the end). Raises :class:`LibcosimError`.
    """
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    ssp_path = Path(ssp_path)
    system = ssp.read_system(ssp_path)
    _, de_stop, de_step = system.default_experiment
    stop = float(stop_time if stop_time is not None else (de_stop if de_stop is not None else 72.0))
    if de_step is None:
        raise LibcosimError(f"{ssp_path}: no OSP FixedStepAlgorithm annotation: libcosim needs a step size")
    step_ns = int(round(float(de_step) * NS))
    n_steps = int(round(stop * NS / step_ns))      # as our master and run_ecos: the nearest whole step
    log_output_level(getattr(CosimLogLevel, log_level))

    t0 = time.perf_counter()
    try:
        ex = CosimExecution.from_ssp_file(str(ssp_path))
    except AssertionError as e:
        raise LibcosimError(f"{ssp_path}: libcosim could not load the system: {e}") from None
    watched: list[tuple[str, int, int]] = []
    obs = None
    if record:
        obs = CosimObserver.create_time_series(buffer_size=n_steps + 2)
        ex.add_observer(obs)
        causalities = [CosimVariableCausality.OUTPUT.value]
        if inputs:
            causalities.append(CosimVariableCausality.INPUT.value)
        for info in ex.slave_infos():
            name, index = info.name.decode(), info.index
            for causality in causalities:
                for v in ex.slave_variables(index):
                    if v.causality == causality and v.type == CosimVariableType.REAL.value:
                        obs.start_time_series(index, v.reference, CosimVariableType.REAL)
                        watched.append((f"{name}.{v.name.decode()}", index, v.reference))
    setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    ok = ex.simulate_until(n_steps * step_ns)
    wall = time.perf_counter() - t1
    end_ns = ex.status().current_time
    if not ok or end_ns != n_steps * step_ns:
        raise LibcosimError(f"{ssp_path}: libcosim stopped at t = {end_ns / NS:g} s "
                            f"(expected {n_steps * step_ns / NS:g} s)")
    columns: dict[str, np.ndarray] = {}
    times = np.arange(n_steps + 1) * step_ns / NS
    for key, index, ref in watched:
        # libcosimpy trims its sample arrays by counting step numbers equal to 0, which also
        # drops a real sample of step 0: fetch step 0 alone, then steps 1..n.
        tp0, st0, v0 = obs.time_series_real_samples(index, ref, 0, 2)
        tp, st, v = obs.time_series_real_samples(index, ref, 1, n_steps)
        steps = np.array(st0[:1] + list(st))
        if len(steps) != n_steps + 1 or not np.array_equal(steps, np.arange(n_steps + 1)):
            raise LibcosimError(f"{ssp_path}: libcosim's observer returned {len(steps)} samples of "
                                f"{key}, expected steps 0..{n_steps}")
        times = np.array(tp0[:1] + list(tp), dtype=float) / NS
        columns[key] = np.array(v0[:1] + list(v), dtype=float)
    meta = {"system": system.name, "engine": "libcosim", "algorithm": "jacobi",
            "step_size": step_ns / NS, "stop_time": n_steps * step_ns / NS, "wall_time": wall,
            "setup_time": setup, "end_time": end_ns / NS}
    return Result(times, columns, meta)


_ISOLATED = r"""
import os, pickle, sys, traceback
from auvnav.cosim import engines
run = engines.ENGINES[sys.argv[1]]
jobs = pickle.load(open(sys.argv[2], "rb"))
out = {}
for name, (path, kwargs) in jobs.items():
    try:
        out[name] = run(path, **kwargs)
    except Exception as e:
        out[name] = f"{type(e).__name__}: {e}"
with open(sys.argv[3], "wb") as f:
    pickle.dump(out, f)
from auvnav.cosim.hardexit import hard_exit
hard_exit(0)
"""


def run_isolated(engine: str, jobs: dict, timeout: float = 900) -> dict:
    """:func:`run_libcosim` (``engine="libcosim"``) or :func:`run_ecos` (``"ecos"``) for several
    systems in ONE child process.

    ``jobs``: ``{name: (ssp_path, kwargs)}``; returns ``{name: Result}`` or ``{name: "error
    message"}`` per job. Why a child process: both engines call the FMUs from their own threads
    and unload (dlclose) each FMU's pythonfmu library when the simulation is freed; a host process
    that goes on running pythonfmu FMUs afterwards (a test session) should not share that. The
    child ends with ``os._exit`` after writing its results (pythonfmu can abort in interpreter
    finalization).
    """
    import os
    import pickle
    import subprocess
    import sys
    import tempfile

    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    error = LibcosimError if engine == "libcosim" else EcosError
    with tempfile.TemporaryDirectory(prefix=f"auvnav-{engine}-") as tmp:
        job_file, out_file = os.path.join(tmp, "jobs.pkl"), os.path.join(tmp, "out.pkl")
        with open(job_file, "wb") as f:
            pickle.dump({k: (str(p), dict(kw)) for k, (p, kw) in jobs.items()}, f)
        proc = subprocess.run([sys.executable, "-c", _ISOLATED, engine, job_file, out_file],
                              capture_output=True, text=True, timeout=timeout)
        if not os.path.exists(out_file):
            tail = "\n".join(proc.stderr.strip().splitlines()[-20:])
            raise error(f"{engine} child process died (exit code {proc.returncode}):\n{tail}")
        with open(out_file, "rb") as f:
            return pickle.load(f)


def run_libcosim_isolated(jobs: dict, timeout: float = 900) -> dict:
    """:func:`run_isolated` with libcosim."""
    return run_isolated("libcosim", jobs, timeout)


def run_fmpy_ssp(ssp_path, *, stop_time: float | None = None, step_size: float | None = None,
                 parameters: dict | None = None) -> Result:
    """Run a packed system with ``fmpy.ssp.simulation.simulate_ssp`` (also ``fmpy.ssp.simulate``).

    fmpy.ssp reads neither the DefaultExperiment nor the ParameterBindings: the stop time and
    step size default to ours here, and ``parameters`` ({"component.variable": value}) go in as
    its ``parameter_set``. The returned time column is fmpy's own (stamped one step early, see
    docs/engines.md).
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    system = ssp.read_system(ssp_path)
    _, de_stop, de_step = system.default_experiment
    stop = float(stop_time if stop_time is not None else (de_stop or 72.0))
    h = float(step_size if step_size is not None else (de_step or 0.0225))
    pset = None
    if parameters:
        pset = ParameterSet(name="auvnav", parameters=[Parameter(name=k, value=v) for k, v in parameters.items()])
    t0 = time.perf_counter()
    res = simulate_ssp(str(ssp_path), stop_time=stop, step_size=h, parameter_set=pset)
    wall = time.perf_counter() - t0
    names = [n for n in res.dtype.names if n != "time"]
    return Result(np.asarray(res["time"], dtype=float), {n: np.asarray(res[n], dtype=float) for n in names},
                  {"system": system.name, "engine": "fmpy.ssp", "step_size": h, "stop_time": stop,
                   "wall_time": wall})


#: the engines :func:`run_isolated` runs in a child process
ENGINES = {"libcosim": run_libcosim, "ecos": run_ecos}
