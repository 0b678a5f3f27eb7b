"""Checks on a sweep's or tune's grid before anything is spent on it: its size against a limit,
an estimate of its time, and every swept or held variable against its FMU.

* :func:`check_size`: the number of runs (cells x seeds; for a tune with ``--refine K`` the
  refinement's K^d cells too) is counted from the lengths of the value lists, before any
  combination is made, and refused past :data:`MAX_RUNS` unless ``--max-runs`` raises the limit.
* :func:`estimate`: cells x seeds x the time of one run, from the number of steps and FMUs of the
  system and the cost of a step measured on this machine (:data:`LOAD_TIME`,
  :data:`COMPONENT_STEP_TIME`: the pool's sweep throughput on one worker, docs/benchmarks.md
  "Sweep throughput on 1 and 2 workers": 0.196 s a 72 s run, 3200 steps of 4 FMUs).
* :func:`check_variables`: every ``component.variable`` of the grid is a parameter or input of
  its FMU, and every value converts to its type, the same messages (and did-you-mean) as a run's
  (:mod:`auvnav.cosim.master`), before the cluster starts.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Mapping, Sequence

__all__ = ["MAX_RUNS", "count_runs", "check_size", "estimate", "check_variables"]

#: runs (cells x seeds) a sweep or tune takes without --max-runs
MAX_RUNS = 10_000
#: a run's fixed cost in a worker [s]: loading and initializing the FMUs
LOAD_TIME = 0.058
#: the cost of one FMU's step in a worker [s] (pythonfmu; the native twins are faster)
COMPONENT_STEP_TIME = 10.8e-6


def count_runs(grid: Mapping[str, Sequence], n_seeds: int) -> int:
    """cells x seeds, from the lengths of the value lists (no combination is made)."""
    return math.prod(len(v) for v in grid.values()) * int(n_seeds)


def check_size(n_runs: int, max_runs: int | None, what: str) -> None:
    """ValueError past the limit; ``what`` says how the runs were counted."""
    limit = MAX_RUNS if max_runs is None else int(max_runs)
    if n_runs > limit:
        raise ValueError(f"{what} = {n_runs} runs is more than the limit of {limit} runs: "
                         f"narrow the grid, or pass --max-runs {n_runs} to run them all")


def _fmt_time(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s" if seconds >= 10 else f"{seconds:.2g} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def estimate(system, n_runs: int, workers: int | None, stop_time: float | None = None) -> str:
    """'~0.2 s a run on an idle core (3200 steps of 4 FMUs), ~1 s on 2 workers' for ``n_runs`` runs of ``system``
    (an :class:`auvnav.cosim.ssp.System`); 'time a run: unknown ...' when it declares no step."""
    t0, t_end, step = system.default_experiment
    t_end = stop_time if stop_time is not None else t_end
    if not step or t_end is None or not step > 0:
        return "time a run: unknown (the system declares no step)"
    steps = max(1, int(round((t_end - t0) / step)))
    n_fmus = len(system.components)
    per_run = LOAD_TIME + steps * n_fmus * COMPONENT_STEP_TIME
    total = per_run * n_runs / max(1, int(workers or 1))
    where = f"on {workers} worker{'s' if workers != 1 else ''}" if workers else "of worker time (the cluster's)"
    return (f"~{per_run:.2g} s a run on an idle core ({steps} steps of {n_fmus} FMUs), ~{_fmt_time(total)} {where}")


def check_variables(system, grid: Mapping[str, Sequence], build_dir=None) -> None:
    """ValueError for the first ``component.variable`` of ``grid`` that its FMU does not have (with
    a did-you-mean), that is not a parameter or input, or a value that does not convert to its
    type. A component whose FMU cannot be found is left to the run (it reports it by name)."""
    from fmpy import read_model_description

    from . import ssp
    from .master import CosimError, _coerce

    by_comp: dict[str, list[str]] = {}
    for key in grid:
        by_comp.setdefault(key.partition(".")[0], []).append(key)
    for comp, keys in by_comp.items():
        try:
            fmu = Path(ssp.resolve_fmu(system, comp, [build_dir] if build_dir else []))
            md = read_model_description(str(fmu))
        except Exception:  # noqa: BLE001 - the run names a missing or broken FMU itself
            continue
        variables = {v.name: v for v in md.modelVariables}
        for key in keys:
            var = key.partition(".")[2]
            v = variables.get(var)
            if v is None:
                close = difflib.get_close_matches(var, variables, n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
                raise ValueError(f"{key}: {fmu.name} has no variable '{var}'{hint}")
            if v.causality not in ("parameter", "input"):
                raise ValueError(f"{key}: is an {v.causality}, only parameters and inputs can be set")
            for value in grid[key]:
                try:
                    x = _coerce(value, v.type, key)
                except CosimError as e:
                    raise ValueError(str(e)) from None
                if v.type in ("Real", "Float64", "Float32") and not math.isfinite(x):
                    raise ValueError(f"{key}: expected a finite number, got {value!r}")
