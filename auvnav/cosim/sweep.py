"""Monte Carlo sweeps on Dask: every combination of a parameter grid x every seed, each run in a
worker process.

    from distributed import Client, LocalCluster
    from auvnav.cosim.sweep import parse_grid, run_sweep

    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        sweep = run_sweep("systems/pool", seeds=range(1, 5), grid=parse_grid(["navigator.mu=2,5"]),
                          client=client, out_dir="out/sweep", build_dir="build")

The caller owns its cluster; without ``client`` the sweep makes a LocalCluster of ``workers``
processes (one thread each) or connects to ``scheduler``, and closes what it made
(:mod:`auvnav.cosim.cluster`). Workers are separate processes: each loads the FMUs itself, so the
pythonfmu module cache of one process never sees two builds, and the GIL that pythonfmu takes on
every FMI call is never shared. The FMUs are built once, before the sweep, into the build folder;
the client packs the system with them into one .ssp and ships its bytes to every worker, which
extracts and loads it once and reuses the loaded FMUs for all its runs
(:mod:`auvnav.cosim.workers`): a worker needs ``pip install auvnav``, no checkout, no shared folder.

``native=True`` (``auvnav sweep --native``) ships the native (C) twins instead: every run goes
through the master's C step loop, the instances reset by their ``fmi2Reset``, and the runs, a few
milliseconds each, go several to a Dask task (:func:`batch_size`; the last round in smaller
ones, :func:`batches`). The rows are those of the
Python FMUs to the last bit (the numbers; a failed run's message is in the native FMU's words).
The bar and runs.csv still go run by run as each task's rows arrive; an interrupt keeps every
row that arrived (a task still running, at most :data:`NATIVE_BATCH` runs, is cancelled).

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
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

from .cluster import interrupt_on, sweep_client
from .progress import SweepProgress
from .runrow import METRICS, STATUS_DIVERGED, STATUS_FAILED, STATUS_OK, failed_row, run_one

__all__ = ["SweepError", "METRICS", "parse_grid", "combinations", "run_one", "run_sweep", "summarize",
           "Sweep", "read_runs", "batch_size", "batches", "native_system", "STATUS_OK", "STATUS_FAILED", "STATUS_DIVERGED"]

#: summarized over the seeds of a combination
SUMMARY_FIELDS = ("rms_after_2_scans", "settling_time", "convergence_time", "wall_time")
#: most runs one native task takes (native runs are milliseconds: one task each would be mostly Dask)
NATIVE_BATCH = 25
#: tasks per worker a native sweep aims at, at least (the last ones balance the workers)
TASKS_PER_WORKER = 8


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
    """(mean, sample standard deviation, min, max) of the values that are not NaN (statistics'
    fmean and stdev: exactly rounded); NaN for a statistic the values cannot give."""
    vals = [v for v in values if not math.isnan(v)]
    if not vals:
        return (math.nan,) * 4
    if len(vals) < 2:
        std = math.nan
    elif all(math.isfinite(v) for v in vals):
        std = statistics.stdev(vals)
    else:                       # statistics' exact sums take finite values only
        std = math.nan
    return statistics.fmean(vals), std, min(vals), max(vals)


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


def batch_size(n_runs: int, n_workers: int, native: bool) -> int:
    """Runs per Dask task: 1 for Python FMUs (a run is a tenth of a second or more); for native
    FMUs (a run of the pool is a few milliseconds, a Dask task costs about as much) enough that
    Dask's share is small, at most :data:`NATIVE_BATCH`, and at least :data:`TASKS_PER_WORKER`
    tasks per worker so that the workers end together."""
    if not native:
        return 1
    return max(1, min(NATIVE_BATCH, math.ceil(n_runs / (max(1, n_workers) * TASKS_PER_WORKER))))


def batches(tasks: list, size: int, n_workers: int) -> list[list]:
    """The tasks in batches of ``size``, the last round of them (``n_workers`` batches' worth of
    runs) in batches of a quarter of that: the workers then end within a small task of each
    other instead of one of them idling while the other runs a whole last batch."""
    size = max(1, size)
    tail = n_workers * size if n_workers > 1 and size >= 4 and len(tasks) > 2 * n_workers * size else 0
    head = len(tasks) - tail
    out = [tasks[i:min(i + size, head)] for i in range(0, head, size)]
    small = max(1, size // 4)
    return out + [tasks[i:i + small] for i in range(head, len(tasks), small)]


def native_system(system: str, build: str | None) -> str:
    """The folder of the native FMUs for ``system`` (built or brought up to date from ``build``'s
    Python FMUs, :func:`auvnav.cosim.native.ensure_native_fmus`); :class:`SweepError` naming the
    components without a native twin, or a packed .ssp (it runs the FMUs inside it)."""
    from . import ssp
    from .native import NativeBuildError, ensure_native_fmus, native_dir, native_models

    if Path(system).suffix.lower() == ".ssp":
        raise SweepError(f"{system}: --native takes the FMUs of a system folder; a packed .ssp runs the FMUs "
                         "inside it (pack one with native FMUs: auvnav build --native)")
    sys_obj = ssp.read_system(system)
    have = set(native_models())
    missing = [f"{name} ({Path(c.source).stem})" for name, c in sys_obj.components.items()
               if Path(c.source).stem not in have]
    if missing:
        raise SweepError(f"--native: {sys_obj.name}: {', '.join(missing)} ha{'s' if len(missing) == 1 else 've'} "
                         f"no native (C) twin; native twins exist for {', '.join(sorted(have))}: "
                         "run without --native")
    try:
        ensure_native_fmus(build)
    except NativeBuildError as e:
        raise SweepError(f"--native: {e}") from None
    return str(native_dir(build))


def _check_seeds(grid, seeds, max_runs) -> tuple[dict, list[int]]:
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
    return grid, seeds


def _ship(system, build_dir, grid, native: bool):
    """(system path, build folder, the ShippedSystem): the grid checked against the FMUs, the
    system packed with its FMUs (the native ones with ``native``)."""
    from . import grid as _grid
    from . import ssp
    from .master import CosimError
    from .workers import ship

    system = str(Path(system).resolve())
    build = str(Path(build_dir).resolve()) if build_dir else None
    try:
        _grid.check_variables(ssp.read_system(system), grid, build)
        shipped = ship(system, native_system(system, build) if native else build)
    except (ValueError, CosimError, ssp.SspError) as e:
        raise SweepError(str(e)) from None
    return system, build, shipped


def run_sweep(system, *, seeds: Iterable[int], grid: Mapping[str, Sequence] | None = None,
              workers: int | None = None, scheduler: str | None = None, client=None, out_dir="out/sweep",
              build_dir="build", stop_time: float | None = None, progress: bool | None = None,
              on_row: Callable[[dict], None] | None = None, on_submitted: Callable[[], None] | None = None,
              max_runs: int | None = None, native: bool = False, batch: int | None = None) -> Sweep:
    """Run every combination of ``grid`` x every seed on Dask and write runs.csv / summary.csv.

    ``client``: a Dask client of the caller's cluster (the caller owns it: the sweep does not
    close it); else ``scheduler``, the address of an existing cluster ("tcp://host:8786"); else a
    LocalCluster of ``workers`` processes (default: the number of CPUs) started and closed by the
    sweep (:func:`auvnav.cosim.cluster.sweep_client`). ``system`` is a folder, .ssd or .ssp,
    ``build_dir`` where the FMUs are (build them first: :func:`auvnav.cosim.build.ensure_fmus`);
    the client packs both into one .ssp in memory and sends it to every worker once, which loads
    it once and reuses its FMUs across its runs (:mod:`auvnav.cosim.workers`): the workers need
    no checkout and no shared folder, and ``on_submitted`` (called once every run is submitted)
    may delete the build folder. ``native``: the native (C) FMUs instead (built from the build
    folder's when missing or stale; :func:`native_system` refuses a system with a component that
    has none), every run in the C step loop, ``batch`` runs per task (default
    :func:`batch_size`). ``progress``: a progress bar on stderr (default on;
    :class:`auvnav.cosim.progress.SweepProgress`). Before anything else the grid's size is
    checked against ``max_runs`` (default :data:`auvnav.cosim.grid.MAX_RUNS`) and its variables
    and values against the FMUs (:mod:`auvnav.cosim.grid`): :class:`SweepError`. On
    KeyboardInterrupt (SIGINT, SIGTERM) the rows finished so far stay in runs.csv, summary.csv
    is written from them, and the returned :class:`Sweep` has ``interrupted`` set. ``on_row``
    is called with each row as it completes. A local cluster's temporary folders are removed
    when it closes (:mod:`auvnav.cosim.cluster`).
    """
    grid, seeds = _check_seeds(grid, seeds, max_runs)
    system, build, shipped = _ship(system, build_dir, grid, native)
    if client is None and not scheduler and int(workers or os.cpu_count() or 1) < 1:
        raise SweepError(f"--workers must be >= 1, got {workers}")
    keys = list(grid)
    tasks = [(ci, combo, seed) for ci, combo in enumerate(combinations(grid)) for seed in seeds]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs_csv, summary_csv = out / "runs.csv", out / "summary.csv"
    rows: list[dict] = []
    received: list[int] = []
    t_start = time.perf_counter()
    try:
        with sweep_client(client, scheduler, int(workers or os.cpu_count() or 1)) as cl:
            n_workers = len(cl.scheduler_info().get("workers", {}))
            startup = time.perf_counter() - t_start
            size = batch or batch_size(len(tasks), n_workers, native)
            interrupted, wall = _run_tasks(cl, shipped, tasks, size, n_workers, stop_time, runs_csv, keys, rows,
                                           received, progress, on_row, on_submitted)
    except ValueError as e:                 # no scheduler at that address
        raise SweepError(str(e)) from None
    rows.sort(key=lambda r: (int(r["combination"]), int(r["seed"])))
    _write_csv(runs_csv, _columns(keys), rows)
    s_columns, summary = summarize(rows, keys)
    _write_csv(summary_csv, s_columns, summary)
    return Sweep(grid, seeds, rows, summary, runs_csv, summary_csv, n_workers, wall, startup, interrupted,
                 {"system": system, "build_dir": build, "stop_time": stop_time, "scheduler": scheduler,
                  "native": native, "batch": size},
                 received[0] if received else (signal.SIGINT if interrupted else None))


def _run_tasks(client, shipped, tasks, size, n_workers, stop_time, runs_csv, keys, rows, received, progress,
               on_row, on_submitted) -> tuple[bool, float]:
    """Run the tasks in batches of ``size`` (:func:`batches`), each row into ``rows``, runs.csv (as it comes), the
    bar and ``on_row``; (interrupted, wall time from the first submission)."""
    writer = _RowWriter(runs_csv, _columns(keys))
    bar = SweepProgress(len(tasks), enabled=True if progress is None else progress)
    deferred = {"on": True}

    def take(row):
        rows.append(row)
        writer.write(row)
        bar.update(row["status"] != STATUS_OK)
        if on_row is not None:
            on_row(row)

    t0 = time.perf_counter()
    saved = interrupt_on(received, deferred)
    try:
        interrupted = _submit_and_collect(client, shipped, batches(tasks, size, n_workers), stop_time, received,
                                          deferred, on_submitted, take)
    finally:
        wall = time.perf_counter() - t0
        bar.close()
        writer.close()
        for sig, handler in saved.items():
            signal.signal(sig, handler)
    return interrupted, wall


def _lost_rows(batch, e) -> list[dict]:
    """The rows of a task that gave none (its worker died): failed, with the cause."""
    rows = []
    for ci, combo, seed in batch:
        row = failed_row(ci, combo, seed, f"task failed: {type(e).__name__}: {e}")
        row.update(wall_time=math.nan, cpu_time=math.nan, worker="")
        rows.append(row)
    return rows


def _submit_and_collect(client, shipped, batches, stop_time, received, deferred, on_submitted, take) -> bool:
    """Submit every batch, then hand each row to ``take`` as its batch completes; True when
    interrupted. A signal during the submission is only noted (``deferred``) and acted on
    between two submissions, so it never lands inside Dask's own code."""
    from distributed import as_completed

    from .workers import run_batch

    futures: dict = {}                  # future -> its batch
    try:
        ref = client.scatter(shipped, broadcast=True, hash=False)   # the .ssp once per worker
        for batch in batches:
            if received:
                raise KeyboardInterrupt
            ci, _, seed = batch[0]
            fut = client.submit(run_batch, ref, batch, stop_time, pure=False,
                                key=f"auvnav-run-{ci}-{seed}-{len(batch)}-{os.getpid()}-{time.time_ns()}")
            futures[fut] = batch
        deferred["on"] = False
        if received:
            raise KeyboardInterrupt
        if on_submitted is not None:
            on_submitted()
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as e:  # noqa: BLE001 - a worker that died: still rows
                rows = _lost_rows(futures[fut], e)
            for row in rows:
                take(row)
    except KeyboardInterrupt:
        deferred["on"] = True           # a second signal during the shutdown is only noted
        try:
            client.cancel(list(futures))
        except Exception:  # noqa: BLE001 - a client already closing
            pass
        return True
    return False
