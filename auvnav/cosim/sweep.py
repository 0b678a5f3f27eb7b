"""Monte Carlo sweeps on Dask: every combination of a parameter grid x every seed, one
:func:`auvnav.cosim.master.simulate_system` run per task, each in a worker process.

    from auvnav.cosim.sweep import parse_grid, run_sweep
    sweep = run_sweep("systems/pool", seeds=range(1, 5), grid=parse_grid(["navigator.mu=2,5"]),
                      workers=2, out_dir="out/sweep", build_dir="build")

Workers are separate processes (a ``distributed.LocalCluster`` with ``processes=True`` and one
thread per worker, or an existing cluster given by its scheduler address): each loads the FMUs
itself, so the pythonfmu module cache of one process never sees two builds, and the GIL that
pythonfmu takes on every FMI call is never shared. The FMUs are built once, before the sweep, into
the build folder; the client packs the system with them into one .ssp and ships its bytes to every
worker, which extracts and loads it once and reuses the loaded FMUs for all its runs
(:mod:`auvnav.cosim.workers`): a worker needs ``pip install auvnav``, no checkout, no shared folder.

Outputs (in ``out_dir``):

* ``runs.csv``: one row per run, appended and flushed as each run completes (an interrupted sweep
  keeps what finished), rewritten sorted by (combination, seed) at the end: ``combination``, the
  grid's parameters, ``seed``, ``status`` (ok / failed / diverged: stopped by a NaN or a runaway
  estimate, :mod:`auvnav.cosim.checks`), the figures of merit of ``auvnav run`` by the same names
  (:data:`auvnav.metrics.FIGURES`, defined in the README: ``start_error``, ``rms_after_1_scan``,
  ``rms_after_2_scans``, ``final_error``, ``max_after_1_scan``, ``convergence_time`` (strict),
  ``settling_time`` (on the 1-s running median), ``smoothed_track_distance_rms``), ``wall_time``
  [s] (the whole task: load, initialization, the run), ``cpu_time`` [s] (the task thread's CPU
  time: wall_time much larger means a busy machine), ``message`` (the failure, one line),
  ``worker`` (host:pid).
* ``summary.csv``: per combination, ``n_runs``, ``n_ok``, ``n_failed`` (diverged included),
  ``n_diverged``, ``n_converged`` (ok runs with a convergence time) and mean / std (sample,
  n - 1) / min / max over the successful seeds of ``rms_after_2_scans``, ``settling_time``,
  ``convergence_time`` and ``wall_time``.
* ``error_vs_<component.variable>.png``: plots of the error against each swept parameter
  (:mod:`auvnav.viz.sweep`), written by the ``auvnav sweep`` command.

A failing run (an initialization failure such as ``navigator.lambda=0``, an FMU failing mid-run)
is a row with status ``failed`` and the master's message; the sweep goes on.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import signal
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

from ..metrics import FIGURES
from .cluster import Progress, close_cluster, interrupt_on, start_cluster, warm_up

__all__ = ["SweepError", "METRICS", "parse_grid", "combinations", "run_one", "run_sweep", "summarize",
           "Sweep", "read_runs"]

#: the figures of merit of a run, in runs.csv order: those of ``auvnav run``, by the same names
METRICS = tuple(FIGURES)
#: summarized over the seeds of a combination
SUMMARY_FIELDS = ("rms_after_2_scans", "settling_time", "convergence_time", "wall_time")
STATUS_OK, STATUS_FAILED, STATUS_DIVERGED = "ok", "failed", "diverged"


class SweepError(Exception):
    """A sweep that cannot start (a bad grid, no such system, no scheduler)."""


# --------------------------------------------------------------------------- the grid
def parse_grid(items: Iterable[str] | None) -> dict[str, list[str]]:
    """["component.variable=v1,v2,...", ...] -> {"component.variable": ["v1", "v2", ...]}.

    Values stay strings (the master converts them to the variable's type and reports a bad one
    by name). A variable given twice or an empty value is a :class:`SweepError`.
    """
    grid: dict[str, list[str]] = {}
    for item in items or []:
        key, sep, values = item.partition("=")
        key = key.strip()
        comp, dot, var = key.partition(".")
        if not sep or not dot or not comp or not var:
            raise SweepError(f"--grid {item}: expected component.variable=v1,v2,...")
        vals = [v.strip() for v in values.split(",")]
        if not values.strip() or any(v == "" for v in vals):
            raise SweepError(f"--grid {item}: empty value in the list")
        if key in grid:
            raise SweepError(f"--grid {key} given twice")
        if len(set(vals)) != len(vals):
            raise SweepError(f"--grid {item}: a value is repeated")
        grid[key] = vals
    return grid


def combinations(grid: Mapping[str, Sequence]) -> list[dict]:
    """Every combination of the grid (the first variable varies slowest); [{}] for no grid."""
    keys = list(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


def _one_line(text: str, limit: int = 500) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- one run
def run_one(system: str, build_dir: str | None, parameters: dict, seed: int,
            stop_time: float | None = None, combination: int = 0, runner=None) -> dict:
    """One run, as a sweep task does it in its worker: ``simulate_system`` (or ``runner``, which
    takes the same arguments: a worker's loaded copy, :mod:`auvnav.cosim.workers`) and the figures
    of merit. Never raises for a failing run: the row has status ``failed`` and the message. The
    run draws no progress bar of its own (a worker's stderr is the sweep's terminal, where the
    sweep's own bar is)."""
    from .master import simulate_system
    from ..metrics import run_summary

    simulate = runner or simulate_system

    row = {"combination": combination, **parameters, "seed": int(seed)}
    t0 = time.perf_counter()
    c0 = time.thread_time()
    try:
        result = simulate(system, build_dir=build_dir, seed=int(seed), parameters=dict(parameters),
                          stop_time=stop_time, echo_log=False, progress=False)
        missing = [c for c in ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y") if c not in result]
        if missing:
            raise ValueError(f"the system records no {', '.join(missing)}: nothing to measure the error on")
        fig = run_summary(result)
        row.update({"status": STATUS_OK, **{m: fig[m] for m in METRICS}, "message": ""})
    except Exception as e:  # noqa: BLE001 - every failure becomes a row
        status = STATUS_DIVERGED if getattr(e, "kind", None) == "diverged" and _is_cosim(e) else STATUS_FAILED
        row.update({"status": status, **{m: math.nan for m in METRICS},
                    "message": _one_line(f"{type(e).__name__}: {e}" if not _is_cosim(e) else str(e))})
    row["wall_time"] = time.perf_counter() - t0
    row["cpu_time"] = time.thread_time() - c0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def _is_cosim(e: Exception) -> bool:
    from .master import CosimError
    return isinstance(e, CosimError)


# --------------------------------------------------------------------------- CSV
def _columns(grid_keys: Sequence[str]) -> list[str]:
    return ["combination", *grid_keys, "seed", "status", *METRICS, "wall_time", "cpu_time", "message", "worker"]


def _fmt(value) -> str:
    if isinstance(value, float):
        return repr(value)         # full precision, "nan" for NaN
    return str(value)


class _RowWriter:
    """runs.csv, appended and flushed row by row."""

    def __init__(self, path: Path, columns: list[str]):
        self.path = path
        self.columns = columns
        path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(path, "w", newline="", encoding="utf-8")
        self._w = csv.writer(self._fh)
        self._w.writerow(columns)
        self._fh.flush()

    def write(self, row: dict) -> None:
        self._w.writerow([_fmt(row.get(c, "")) for c in self.columns])
        self._fh.flush()            # in the file once the run is done (an fsync would cost more)

    def close(self) -> None:
        self._fh.close()


def _write_csv(path: Path, columns: list[str], rows: list[dict]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in rows:
            w.writerow([_fmt(row.get(c, "")) for c in columns])
    os.replace(tmp, path)


def read_runs(path) -> list[dict]:
    """runs.csv back as dicts (metrics and wall time as floats, seed and combination as ints)."""
    out = []
    with open(path, newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            for k in (*METRICS, "wall_time", "cpu_time"):
                row[k] = float(row[k])
            row["seed"], row["combination"] = int(row["seed"]), int(row["combination"])
            out.append(row)
    return out


# --------------------------------------------------------------------------- summary
def _stats(values: list[float]) -> tuple[float, float, float, float]:
    vals = [v for v in values if not math.isnan(v)]
    if not vals:
        return (math.nan,) * 4
    n = len(vals)
    mean = math.fsum(vals) / n
    std = math.sqrt(math.fsum((v - mean) ** 2 for v in vals) / (n - 1)) if n > 1 else math.nan
    return mean, std, min(vals), max(vals)


def summarize(rows: list[dict], grid_keys: Sequence[str]) -> tuple[list[str], list[dict]]:
    """Per combination: counts and mean / std (n - 1) / min / max over its successful seeds of
    the RMS error after two scans, the convergence time and the wall time. NaN values (a run
    that never converged) are left out of their statistic; ``n_converged`` counts the rest."""
    columns = ["combination", *grid_keys, "n_runs", "n_ok", "n_failed", "n_diverged", "n_converged"]
    for f in SUMMARY_FIELDS:
        columns += [f"{f}_{s}" for s in ("mean", "std", "min", "max")]
    by_combo: dict[int, list[dict]] = {}
    for r in rows:
        by_combo.setdefault(int(r["combination"]), []).append(r)
    out = []
    for combo in sorted(by_combo):
        rs = by_combo[combo]
        ok = [r for r in rs if r["status"] == STATUS_OK]
        s = {"combination": combo, **{k: rs[0][k] for k in grid_keys},
             "n_runs": len(rs), "n_ok": len(ok), "n_failed": len(rs) - len(ok),
             "n_diverged": sum(1 for r in rs if r["status"] == STATUS_DIVERGED),
             "n_converged": sum(1 for r in ok if not math.isnan(float(r["convergence_time"])))}
        for f in SUMMARY_FIELDS:
            stats = _stats([float(r.get(f, math.nan)) for r in ok])
            s.update({f"{f}_{name}": v for name, v in zip(("mean", "std", "min", "max"), stats)})
        out.append(s)
    return columns, out


# --------------------------------------------------------------------------- the sweep
@dataclass
class Sweep:
    """What a sweep did: the rows (sorted), the summary, where they are, and its timings."""

    grid: dict
    seeds: list[int]
    rows: list[dict]
    summary: list[dict]
    runs_csv: Path
    summary_csv: Path
    workers: int | None
    wall_time: float               # submit to last result [s]
    startup_time: float            # cluster start (or connection) and the workers' imports [s]
    interrupted: bool = False
    meta: dict = field(default_factory=dict)
    signal: int | None = None      # the signal that interrupted it (SIGINT, SIGTERM)

    @property
    def n_failed(self) -> int:
        """Runs that did not end ok (failed or diverged)."""
        return sum(1 for r in self.rows if r["status"] != STATUS_OK)

    @property
    def n_diverged(self) -> int:
        return sum(1 for r in self.rows if r["status"] == STATUS_DIVERGED)

    @property
    def throughput(self) -> float:
        """Runs per second of wall time (submit to last result, cluster start excluded)."""
        return len(self.rows) / self.wall_time if self.wall_time > 0 else math.nan


def run_sweep(system, *, seeds: Iterable[int], grid: Mapping[str, Sequence] | None = None,
              workers: int | None = None, scheduler: str | None = None, out_dir="out/sweep",
              build_dir="build", stop_time: float | None = None, progress: bool | None = None,
              on_row: Callable[[dict], None] | None = None,
              on_submitted: Callable[[], None] | None = None, max_runs: int | None = None) -> Sweep:
    """Run every combination of ``grid`` x every seed on Dask and write runs.csv / summary.csv.

    ``workers``: size of the LocalCluster started for the sweep (default: the number of CPUs);
    ``scheduler``: address of an existing cluster instead ("tcp://host:8786"). ``system`` is a
    folder, .ssd or .ssp, ``build_dir`` where the FMUs are (build them first:
    :func:`auvnav.cosim.build.ensure_fmus`); the client packs both into one .ssp in memory and
    sends it to every worker once, which loads it once and reuses its FMUs across its runs
    (:mod:`auvnav.cosim.workers`): the workers need no checkout and no shared folder, and
    ``on_submitted`` (called once every run is submitted) may delete the build folder. ``progress``: a progress
    bar on stderr (default on; see :class:`auvnav.cosim.cluster.Progress`). Before anything
    else the grid's size is checked against ``max_runs`` (default
    :data:`auvnav.cosim.grid.MAX_RUNS`) and its variables and values against the FMUs
    (:mod:`auvnav.cosim.grid`): :class:`SweepError`. On KeyboardInterrupt (SIGINT, SIGTERM) the
    rows finished so far stay in runs.csv, summary.csv is written from them, and the returned
    :class:`Sweep` has ``interrupted`` set. ``on_row`` is called with each row as it completes.
    A local cluster's temporary folders are removed when it closes (:mod:`auvnav.cosim.cluster`).
    """
    from distributed import Client

    from . import grid as _grid

    grid = dict(grid or {})
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise SweepError("no seeds: give --seeds N >= 1")
    if len(set(seeds)) != len(seeds):
        raise SweepError("a seed is repeated")
    n_runs = _grid.count_runs(grid, len(seeds))
    try:
        _grid.check_size(n_runs, max_runs, f"{n_runs // len(seeds)} combination(s) x {len(seeds)} seed(s)")
    except ValueError as e:
        raise SweepError(str(e)) from None
    system = str(Path(system).resolve())
    build = str(Path(build_dir).resolve()) if build_dir else None
    from . import ssp
    from .master import CosimError
    from .workers import ship
    try:
        _grid.check_variables(ssp.read_system(system), grid, build)
        shipped = ship(system, build)
    except (ValueError, CosimError, ssp.SspError) as e:
        raise SweepError(str(e)) from None
    combos = combinations(grid)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    keys = list(grid)
    columns = _columns(keys)
    runs_csv, summary_csv = out / "runs.csv", out / "summary.csv"
    tasks = [(ci, combo, seed) for ci, combo in enumerate(combos) for seed in seeds]

    t_start = time.perf_counter()
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise SweepError(f"--scheduler {scheduler}: cannot connect ({e})") from None
        n_workers = len(client.scheduler_info().get("workers", {}))
        try:
            client.run(warm_up)          # imports in every worker: part of the start, not of the runs
        except Exception:  # noqa: BLE001 - a worker that cannot import fails its tasks visibly later
            pass
    else:
        n_workers = int(workers or os.cpu_count() or 1)
        if n_workers < 1:
            raise SweepError(f"--workers must be >= 1, got {n_workers}")
        cluster, client = start_cluster(n_workers)
    startup = time.perf_counter() - t_start
    writer = _RowWriter(runs_csv, columns)
    rows: list[dict] = []
    received: list[int] = []
    deferred = {"on": True}
    bar = Progress(len(tasks), enabled=True if progress is None else progress)
    t0 = time.perf_counter()
    saved = interrupt_on(received, deferred)
    try:
        interrupted = _submit_and_collect(client, shipped, tasks, stop_time, received, deferred, on_submitted,
                                          lambda row: (rows.append(row), writer.write(row),
                                                       bar.update(row["status"] != STATUS_OK),
                                                       on_row(row) if on_row is not None else None))
    finally:
        wall = time.perf_counter() - t0
        bar.close()
        writer.close()
        close_cluster(client, cluster)
        for sig, handler in saved.items():
            signal.signal(sig, handler)

    rows.sort(key=lambda r: (int(r["combination"]), int(r["seed"])))
    _write_csv(runs_csv, columns, rows)
    s_columns, summary = summarize(rows, keys)
    _write_csv(summary_csv, s_columns, summary)
    return Sweep(grid, seeds, rows, summary, runs_csv, summary_csv, n_workers, wall, startup, interrupted,
                 {"system": system, "build_dir": build, "stop_time": stop_time, "scheduler": scheduler},
                 received[0] if received else (signal.SIGINT if interrupted else None))


def _submit_and_collect(client, shipped, tasks, stop_time, received, deferred, on_submitted, take) -> bool:
    """Submit every task, then hand each row to ``take`` as it completes; True when interrupted.
    A signal during the submission is only noted (``deferred``) and acted on between two
    submissions, so it never lands inside Dask's own code."""
    from distributed import as_completed

    from .workers import run_shipped

    futures: list = []
    try:
        ref = client.scatter(shipped, broadcast=True, hash=False)   # the .ssp once per worker
        for ci, combo, seed in tasks:
            if received:
                raise KeyboardInterrupt
            futures.append(client.submit(run_shipped, ref, combo, seed, stop_time, ci, pure=False,
                                         key=f"auvnav-run-{ci}-{seed}-{os.getpid()}-{time.time_ns()}"))
        deferred["on"] = False
        if received:
            raise KeyboardInterrupt
        if on_submitted is not None:
            on_submitted()
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except Exception as e:  # noqa: BLE001 - a worker that died: still a row
                ci, combo, seed = tasks[index[fut.key]]
                row = {"combination": ci, **combo, "seed": seed, "status": STATUS_FAILED,
                       **{m: math.nan for m in METRICS}, "wall_time": math.nan, "cpu_time": math.nan,
                       "worker": "",
                       "message": _one_line(f"task failed: {type(e).__name__}: {e}")}
            take(row)
    except KeyboardInterrupt:
        deferred["on"] = True           # a second signal during the shutdown is only noted
        try:
            client.cancel(futures)
        except Exception:  # noqa: BLE001 - a client already closing
            pass
        return True
    return False
