"""Sweep workers that need no checkout and no shared file system, and load each FMU once.

The client packs the system and its FMUs into one .ssp archive in memory (:func:`ship`: the
bytes, their SHA-256 and, for a system without a vehicle that has a ``truth.csv`` beside its SSD
such as pool-data, the recorded truth track) and hands it to Dask once per worker
(``client.scatter(shipped, broadcast=True)``); every task then carries only the small reference.
A worker needs ``pip install auvnav`` (or the exported requirements.txt) and nothing else.

In each worker process (:func:`run_batch`, called by a task with one run or several):

* the first task of a system writes the archive to a folder of the worker's temporary directory,
  reads it and extracts and loads its FMUs once (:class:`ReusedSimulation`, kept by the
  archive's digest in the worker's :class:`SystemCache`, which the sweep's
  :class:`SystemsPlugin` gives every worker and closes when the worker stops; at most
  :data:`CACHE_SIZE` systems per worker, the oldest idle one closed first). A worker with several threads runs one such simulation per thread at a time (the
  instances are never shared between two runs at once);
* every later run of that system reuses the loaded instances: after a completed run each instance
  is terminated and kept, and the next run starts with ``fmi2Reset`` (FMI 3: ``fmi3Reset``), then
  the usual setupExperiment, enterInitializationMode, parameters, exitInitializationMode. For
  pythonfmu, ``fmi2Reset`` builds a fresh Python object of the slave class (the class the
  instance was created with; ``PySlaveInstance::Reset`` calls ``initialize``), so a reused
  instance starts from the same state as a new one: every variable at its start value and no
  core object. A run that fails frees its instances; the next run instantiates anew.
  ``tests/test_workers.py`` checks that runs on a reused instance, after runs with other
  parameters and seeds, equal those of a fresh process bit for bit.
* Instantiating again instead (what :func:`auvnav.cosim.master.simulate_system` does) would also
  give the same numbers, but each fmi2Instantiate of a pythonfmu FMU inserts its resources folder
  into ``sys.path`` again: 4 entries a run, 4000 after 1000 pool runs, and every import that
  misses the module cache walks them all.

Native FMUs (``auvnav sweep --native``: the C twins, shipped in the same kind of archive) go the
same way: reset by their own ``fmi2Reset``, and every run steps in the master's C step loop
(:mod:`auvnav.cosim.steploop`). What a run sets up that does not change from run to run (the C
loop's arrays, the models' declared checks, the prepared parameter arrays, an initialization
check's verdict on the same values, the initialization's FMI calls bound once) is kept by the
loaded system's :class:`~auvnav.cosim.reuse.ReusedSimulation`.

A worker refuses a second, different build of an FMU it has already loaded (same model
identifier, other GUID): pythonfmu's slave modules are cached by name in ``sys.modules``, so the
new build would silently run the old build's code (the row is ``failed`` with the message; restart
the workers, ``client.restart()``, to run the new build).
"""

from __future__ import annotations

import hashlib
import io
import os
import shutil
import tempfile
import threading
import weakref
import zipfile
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from . import ssp
from .master import CosimError
from .reuse import LOOP_TIMES, ReusedSimulation
from .runrow import run_one

__all__ = ["ShippedSystem", "ship", "run_shipped", "run_batch", "ReusedSimulation", "SystemCache", "SystemsPlugin",
           "PLUGIN_NAME", "worker_cache", "loaded_systems", "CACHE_SIZE", "TRUTH_FILE", "LOOP_TIMES"]

#: systems kept loaded per worker process
CACHE_SIZE = 4
#: the recorded truth track of a system without a vehicle (columns time, x, y[, theta])
TRUTH_FILE = "truth.csv"


@dataclass(frozen=True)
class ShippedSystem:
    """A system as the client sends it to the workers: the .ssp archive with its FMUs."""

    name: str
    data: bytes                       # the .ssp archive
    digest: str                       # SHA-256 of data
    truth: tuple | None = None        # (time, x, y) of a recorded truth track, or None

    @property
    def size(self) -> int:
        return len(self.data)


def ship(system, build_dir=None) -> ShippedSystem:
    """Pack a system (folder, .ssd or .ssp) and the FMUs of its components (found next to the SSD
    or in ``build_dir``) into a :class:`ShippedSystem`. Raises :class:`CosimError` naming what
    is missing."""
    path = Path(system)
    try:
        if path.is_file() and path.suffix.lower() != ".ssd":
            system_obj = ssp.read_system(path)
            name, folder = system_obj.name, None
            try:                        # an .ssp with its FMUs inside goes as it is
                for comp in system_obj.components:
                    ssp.resolve_fmu(system_obj, comp)
                data = path.read_bytes()
            except ssp.SspError:        # else repacked with the FMUs of build_dir
                with tempfile.TemporaryDirectory(prefix="auvnav-ship-") as tmp:
                    with zipfile.ZipFile(path) as zf:
                        zf.extractall(Path(tmp) / "system")
                    out = ssp.pack_system(Path(tmp) / "system", [build_dir] if build_dir else [],
                                          Path(tmp) / f"{name}.ssp")
                    data = out.read_bytes()
        else:
            folder = path if path.is_dir() else path.parent
            name = ssp.read_system(folder).name
            with tempfile.TemporaryDirectory(prefix="auvnav-ship-") as tmp:
                out = ssp.pack_system(folder, [build_dir] if build_dir else [], Path(tmp) / f"{name}.ssp")
                data = out.read_bytes()
    except ssp.SspError as e:
        raise CosimError(str(e)) from None
    truth = None
    if folder is not None and (folder / TRUTH_FILE).is_file():
        truth = _read_truth(folder / TRUTH_FILE)
    elif folder is None:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            if TRUTH_FILE in zf.namelist():
                with tempfile.TemporaryDirectory(prefix="auvnav-ship-") as tmp:
                    zf.extract(TRUTH_FILE, tmp)
                    truth = _read_truth(Path(tmp) / TRUTH_FILE)
    return ShippedSystem(name, data, hashlib.sha256(data).hexdigest(), truth)


def _read_truth(path: Path) -> tuple:
    from ..columns import read_columns

    cols = read_columns(path)
    missing = [c for c in ("time", "x", "y") if c not in cols]
    if missing:
        raise CosimError(f"{path}: truth track without column(s) {', '.join(missing)}")
    return tuple(tuple(float(v) for v in cols[c]) for c in ("time", "x", "y"))


# --------------------------------------------------------------------------- reuse
class _Loaded:
    """A system loaded in this process: its folder, and its simulations (one per thread that runs
    it at the same time; a worker with one thread has one)."""

    def __init__(self, folder: Path, system: ssp.System, truth: tuple | None, sim: ReusedSimulation, lock):
        self.folder, self.system, self.truth = folder, system, truth
        self.sims = [sim]
        self.idle = [sim]
        self._lock = lock

    @property
    def sim(self) -> ReusedSimulation:
        return self.sims[0]

    @property
    def busy(self) -> bool:
        return len(self.idle) < len(self.sims)

    def acquire(self) -> ReusedSimulation:
        with self._lock:
            if self.idle:
                return self.idle.pop()
        sim = ReusedSimulation(self.system, build_dir=None, echo_log=False)
        sim.load()
        with self._lock:
            self.sims.append(sim)
        return sim

    def release(self, sim: ReusedSimulation) -> None:
        with self._lock:
            self.idle.append(sim)

    def close(self) -> None:
        for sim in self.sims:
            sim.dispose()
        shutil.rmtree(self.folder, ignore_errors=True)


#: model identifier -> GUID of every FMU loaded in this process: pythonfmu caches slave modules by
#: name in ``sys.modules``, so a process runs one build of an FMU, whichever cache loaded it
_PROCESS_GUIDS: dict[str, str] = {}
_GUIDS_LOCK = threading.Lock()


class SystemCache:
    """The systems one worker has loaded (digest -> loaded system, oldest first, at most ``size``).
    A Dask worker holds one in its :class:`SystemsPlugin`; :meth:`close` frees every instance and
    removes the folders. The GUIDs of the FMUs loaded are checked against :data:`_PROCESS_GUIDS`,
    which is the process's, as pythonfmu's module cache is."""

    def __init__(self, size: int = CACHE_SIZE):
        self.size = size
        self.loaded: "OrderedDict[str, _Loaded]" = OrderedDict()
        self.guids = _PROCESS_GUIDS
        self.lock = threading.RLock()

    def load(self, shipped: ShippedSystem) -> _Loaded:
        """``shipped`` loaded in this process (once: later calls give the same copy)."""
        with self.lock:
            loaded = self.loaded.get(shipped.digest)
            if loaded is not None:
                self.loaded.move_to_end(shipped.digest)
                return loaded
            loaded = self._load(shipped)
            self.loaded[shipped.digest] = loaded
            idle = [k for k, v in self.loaded.items() if not v.busy]
            for key in idle[: max(0, len(self.loaded) - self.size)]:
                self.loaded.pop(key).close()
            return loaded

    def _load(self, shipped: ShippedSystem) -> _Loaded:
        folder = Path(tempfile.mkdtemp(prefix=f"auvnav-worker-{shipped.name}-"))
        try:
            archive = folder / f"{shipped.name}.ssp"
            archive.write_bytes(shipped.data)
            system = ssp.read_system(archive)
            sim = ReusedSimulation(system, build_dir=None, echo_log=False)
            sim.load()
        except ssp.SspError as e:
            shutil.rmtree(folder, ignore_errors=True)
            raise CosimError(str(e)) from None
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        from .native import GENERATION_TOOL

        for c in sim.components:
            if c.model_description.generationTool == GENERATION_TOOL:
                continue                # a shared library of its own: no module cache to collide in
            ident = c.model_description.coSimulation.modelIdentifier
            guid = c.model_description.guid
            with _GUIDS_LOCK:
                known = self.guids.setdefault(ident, guid)
            if known != guid:
                sim.dispose()
                shutil.rmtree(folder, ignore_errors=True)
                raise CosimError(f"component '{c.name}': this worker (pid {os.getpid()}) has already loaded another "
                                 f"build of {ident}.fmu (GUID {known}, now {guid}); a process runs one build of "
                                 "an FMU (pythonfmu caches slave modules by name): restart the workers "
                                 "(client.restart()) to run the new build")
        loaded = _Loaded(folder, system, shipped.truth, sim, self.lock)
        weakref.finalize(loaded, shutil.rmtree, str(folder), True)
        return loaded

    def info(self) -> list[dict]:
        """Per loaded system its name, digest, runs, instance resets, folder and the (wall, CPU)
        times of its latest step loops (for the benchmarks: a run's cost against the step loop
        alone), summed over its simulations."""
        with self.lock:
            return [{"name": v.system.name, "digest": k, "runs": sum(m.runs for m in v.sims),
                     "resets": sum(m.resets for m in v.sims), "simulations": len(v.sims), "folder": str(v.folder),
                     "loop_times": [t for m in v.sims for t in m.loop_times]} for k, v in self.loaded.items()]

    def close(self) -> None:
        with self.lock:
            while self.loaded:
                self.loaded.popitem(last=False)[1].close()


#: the name the sweep registers :class:`SystemsPlugin` under on every worker
PLUGIN_NAME = "auvnav-systems"


class SystemsPlugin(WorkerPlugin):
    """A worker's :class:`SystemCache` (``plugin.cache``), made when the plugin is set up on the
    worker and closed when the worker stops. Idempotent: registering it again (the next sweep on
    an existing cluster) keeps the systems the workers have loaded."""

    idempotent = True

    def __init__(self):
        self.cache: SystemCache | None = None

    def setup(self, worker) -> None:
        self.cache = SystemCache()

    def teardown(self, worker) -> None:
        if self.cache is not None:
            self.cache.close()


def worker_cache() -> SystemCache | None:
    """The :class:`SystemCache` of the Dask worker this runs in (None outside a worker, or on a
    worker without the plugin)."""
    try:
        from distributed import get_worker

        plugin = get_worker().plugins.get(PLUGIN_NAME)
    except ValueError:                  # not in a worker
        return None
    return getattr(plugin, "cache", None)


def loaded_systems(dask_worker=None, cache: SystemCache | None = None) -> list[dict]:
    """:meth:`SystemCache.info` of ``cache``, or of the worker's (``client.run(loaded_systems)``)."""
    if cache is None and dask_worker is not None:
        cache = getattr(dask_worker.plugins.get(PLUGIN_NAME), "cache", None)
    return cache.info() if cache is not None else []


_IGNORED = ("build_dir", "echo_log", "fmi_version")


def figure_rows(names):
    """The master's record sink of a sweep run: :class:`~auvnav.cosim.results.ResultRows` keeping
    only the columns the figures of merit read (:data:`auvnav.cosim.runrow.FIGURE_COLUMNS`),
    each as one contiguous array, so the C step loop's chunks (every output and input of every
    component) are not kept whole and a Result of every column is never built."""
    from .results import ResultRows
    from .runrow import FIGURE_COLUMNS

    return ResultRows(names, keep=FIGURE_COLUMNS)


def _runner(loaded: _Loaded, figures_only: bool = False):
    """A stand-in for :func:`auvnav.cosim.master.simulate_system` that runs a worker's loaded
    copy of a system (its ``system`` and ``build_dir`` arguments are not used); ``figures_only``:
    its Result holds only the columns the figures read (:func:`figure_rows`)."""

    def simulate(_system=None, **kw):
        run_kw = {k: v for k, v in kw.items() if k not in _IGNORED}
        if figures_only:
            run_kw.setdefault("sink", figure_rows)
        sim = loaded.acquire()
        try:
            result = sim.run(**run_kw)
        finally:
            loaded.release(sim)
        if loaded.truth is not None and "vehicle.x" not in result:
            _add_truth(result, loaded.truth)
        return result

    return simulate


def _add_truth(result, truth) -> None:
    """A recorded truth track as the result's ``vehicle.x``/``vehicle.y`` (interpolated at the
    communication points), so the figures of merit compare the estimate with it."""
    import numpy as np

    t, x, y = (np.asarray(v, dtype=float) for v in truth)
    result.columns["vehicle.x"] = np.interp(result.time, t, x)
    result.columns["vehicle.y"] = np.interp(result.time, t, y)


def run_batch(shipped: ShippedSystem, runs, stop_time: float | None = None,
              cache: SystemCache | None = None) -> list[dict]:
    """Sweep runs in a worker on its loaded copy of ``shipped``: ``runs`` a list of (combination,
    parameters, seed), their rows of :func:`auvnav.cosim.runrow.run_one` in that order (the first
    row's wall time includes loading the system on a worker's first task). ``cache``: where the
    loaded systems are kept (default: the worker's :class:`SystemsPlugin`; outside a worker, a
    cache of this call only)."""
    own = None
    if cache is None:
        cache = worker_cache()
        if cache is None:
            cache = own = SystemCache()
    try:
        rows = []
        refreshed = set()
        for combination, parameters, seed in runs:
            try:
                loaded = cache.load(shipped)
            except Exception as e:  # noqa: BLE001 - the load failed: every run says why
                rows.append(_load_failure(shipped, combination, parameters, seed, e))
                continue
            if id(loaded) not in refreshed:     # the models' declarations looked up once a task
                refreshed.add(id(loaded))
                for sim in loaded.sims:
                    sim.refresh()
            rows.append(run_one(shipped.name, None, parameters, seed, stop_time, combination,
                                runner=_runner(loaded, figures_only=True)))
        return rows
    finally:
        if own is not None:
            own.close()


def _load_failure(shipped, combination, parameters, seed, e) -> dict:
    def fail(*_a, **_k):
        raise e
    return run_one(shipped.name, None, parameters, seed, None, combination, runner=fail)


def run_shipped(shipped: ShippedSystem, parameters: dict, seed: int, stop_time: float | None = None,
                combination: int = 0, cache: SystemCache | None = None) -> dict:
    """One sweep run in a worker: :func:`run_batch` of one run."""
    return run_batch(shipped, [(combination, parameters, seed)], stop_time, cache)[0]
