"""The Dask client of a sweep or tune, its local cluster's temporary folder and its signals (used by
:mod:`auvnav.cosim.sweep` and :mod:`auvnav.cosim.tune`; the progress bar is
:mod:`auvnav.cosim.progress`).

Whoever makes a cluster owns it and closes it, the way Dask's users write it::

    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        run_sweep("systems/pool", seeds=range(1, 11), client=client, ...)

The sweep only registers its :class:`~auvnav.cosim.workers.SystemsPlugin` on the client's
workers and never closes a client it was given. Without one, :func:`sweep_client` makes one in
the same way (:func:`local_client`: a LocalCluster of ``workers`` processes, one thread each;
``scheduler``: a Client of an existing cluster) and closes it when the sweep ends.

Temporary folders. A local cluster gets one folder of its own, ``auvnav-sweep-*`` in the temporary
folder (TMPDIR): Dask's ``dask-scratch-space`` goes there (``local_directory``) and it is every
worker process's TMPDIR, so the folders a worker extracts its FMUs to (``auvnav-worker-*``,
``auvnav-run-*``) go there too. When the cluster closes (at the end, on an error, on SIGINT or
SIGTERM) the folder goes, with whatever a worker killed mid-run left in it. A TMPDIR whose path
pythonfmu cannot take in a resource URI (a non-ASCII letter, ``%``, ``#``: see
:func:`auvnav.cosim.master.extraction_root`) still holds the folder; the workers reach it through
a symlink of plain letters in the first usable plain temporary folder (/tmp), removed with it.
The workers of an existing cluster (``--scheduler``) are not ours: they keep their loaded systems
(and folders) for the next sweep until they exit.
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import threading
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

__all__ = ["Scratch", "local_client", "scheduler_client", "sweep_client", "prepare_workers", "interrupt_on", "warm_up"]

class Scratch:
    """The temporary folder of one local cluster (see the module docstring): ``path``, in TMPDIR,
    and ``worker_tmp``, the path the workers take as their TMPDIR (``path`` itself, or a symlink
    of plain letters to it)."""

    def __init__(self):
        from .master import extraction_root

        root = extraction_root()            # CosimError when no temporary folder can be used
        self.path = Path(tempfile.mkdtemp(prefix="auvnav-sweep-"))
        self.link: Path | None = None
        if os.path.abspath(root) != os.path.abspath(self.path.parent):
            for _ in range(100):
                link = Path(root) / f"auvnav-sweep-{os.getpid()}-{time.time_ns()}"
                try:
                    os.symlink(self.path, link, target_is_directory=True)
                except FileExistsError:
                    continue
                self.link = link
                break
        self.worker_tmp = str(self.link or self.path)

    def remove(self) -> None:
        if self.link is not None:
            try:
                os.unlink(self.link)
            except OSError:
                pass
        shutil.rmtree(self.path, ignore_errors=True)


def warm_up(tmp: str | None = None) -> int:
    """In a worker: its temporary folder (``tmp``: the cluster's :class:`Scratch`), the imports
    a task needs (fmpy, numpy, the master) and the C code of the figures and of the step loop
    loaded, compiled if need be (:mod:`auvnav.cosim.nearest`, :mod:`auvnav.cosim.cfigures`,
    :mod:`auvnav.cosim.steploop`: part of the start, not of the first task); its pid."""
    if tmp:
        os.environ["TMPDIR"] = tmp
        tempfile.tempdir = tmp
    from . import cfigures, master, nearest, steploop, workers  # noqa: F401
    from .. import metrics  # noqa: F401
    nearest.available()
    cfigures.available()
    steploop.available()
    return os.getpid()


def prepare_workers(client, tmp: str | None = None) -> int:
    """Register :class:`~auvnav.cosim.workers.SystemsPlugin` on the client's workers (kept where
    it already is) and warm them up (:func:`warm_up`); the number of workers."""
    from .workers import PLUGIN_NAME, SystemsPlugin

    client.register_plugin(SystemsPlugin(), name=PLUGIN_NAME)
    try:
        client.run(warm_up, tmp)      # imports in every worker: part of the start, not of the runs
    except Exception:  # noqa: BLE001 - a worker that cannot import fails its tasks visibly later
        pass
    return len(client.scheduler_info().get("workers", {}))


@contextmanager
def _sigint_ignored():
    """SIGINT ignored while worker processes start (they inherit it): Ctrl-C reaches the whole
    process group, and only the sweep itself should answer it (by closing the cluster), not
    every worker with its own traceback."""
    main = threading.current_thread() is threading.main_thread()
    saved = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        if main:
            signal.signal(signal.SIGINT, saved)


@contextmanager
def local_client(workers: int):
    """``with local_client(2) as client``: a LocalCluster of ``workers`` processes, one thread
    each, in a :class:`Scratch` folder of its own, its workers prepared (:func:`prepare_workers`);
    on exit the client and the cluster close quietly (:func:`_quiet_close`) and the folder goes."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    scratch = Scratch()
    levels = None
    try:
        # no dashboard; the scheduler's HTTP server (health, metrics) on a free port, not 8787, which
        # another cluster on the machine may hold. The scheduler and the nannies (in this process)
        # make their dask-scratch-space from the configuration, the workers from local_directory.
        with _sigint_ignored(), dask.config.set({"temporary-directory": str(scratch.path)}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                                   silence_logs=logging.ERROR, local_directory=str(scratch.path),
                                   env={"TMPDIR": scratch.worker_tmp})
        with cluster, Client(cluster) as client:
            prepare_workers(client, scratch.worker_tmp)
            try:
                yield client
            finally:
                levels = _quiet_close(client)
    finally:
        _restore(levels)
        scratch.remove()


@contextmanager
def scheduler_client(address: str):
    """``with scheduler_client("tcp://host:8786") as client``: a Client of an existing cluster (its
    workers prepared), closed on exit; the cluster is not ours and stays. ValueError naming the
    address when it cannot connect."""
    from distributed import Client

    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as e:
        raise ValueError(f"--scheduler {address}: cannot connect ({e})") from None
    with client:
        prepare_workers(client)
        yield client


def sweep_client(client=None, scheduler: str | None = None, workers: int | None = None):
    """The context of a sweep's client: ``client`` itself (the caller's, prepared, not closed),
    else :func:`scheduler_client` of ``scheduler``, else :func:`local_client` of ``workers``."""
    if client is not None:
        prepare_workers(client)
        return nullcontext(client)
    if scheduler:
        return scheduler_client(scheduler)
    return local_client(workers)


def interrupt_on(received: list, deferred: dict | None = None) -> dict:
    """SIGINT and SIGTERM raise KeyboardInterrupt in the main thread (noting the signal in
    ``received``), so a SIGTERM also ends a sweep through its interrupt path (rows kept, summary
    written, cluster closed). While ``deferred["on"]`` is true the signal is only noted: the code
    checks ``received`` at its own safe points (between two submissions: an interrupt inside
    Dask's submit would leave it half done and logging). The previous handlers, to restore; {}
    off the main thread."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    def handler(signum, frame):
        if not received:
            received.append(signum)
            if not (deferred or {}).get("on"):
                raise KeyboardInterrupt

    return {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}


_SHUTDOWN_LOGGERS = ("distributed", "tornado", "asyncio")


def _silence_logs() -> None:
    """In a worker or nanny process: nothing more from Dask's loggers (it is shutting down)."""
    import logging

    for name in _SHUTDOWN_LOGGERS:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _quiet_close(client) -> list:
    """Silence Dask's loggers for the shutdown, here and in the workers and nannies of a cluster
    the sweep started (they write to the same terminal): what Dask logs while it cancels running
    tasks and stops its workers (tracebacks of the cancelled tasks, "removing worker" warnings,
    a worker's "failed to communicate with scheduler during heartbeat" when the scheduler goes
    first) is not the user's business after an interrupt. The loggers' levels, to restore."""
    import logging

    loggers = [logging.getLogger(n) for n in _SHUTDOWN_LOGGERS]
    levels = [(lg, lg.level) for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    for nanny in (False, True):
        try:
            client.run(_silence_logs, nanny=nanny, on_error="ignore")
        except Exception:  # noqa: BLE001 - a worker already gone: nothing to silence
            pass
    return levels


def _restore(levels) -> None:
    for lg, level in levels or ():
        lg.setLevel(level)
