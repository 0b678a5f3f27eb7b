"""The local Dask cluster of a sweep or tune, its temporary folder, its signals and its progress bar
(used by :mod:`auvnav.cosim.sweep` and :mod:`auvnav.cosim.tune`).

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

import math
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["Progress", "Scratch", "start_cluster", "close_cluster", "interrupt_on", "warm_up"]

#: clear from the cursor to the end of the line (ANSI / VT100 "erase in line")
CLEAR_EOL = "\x1b[K"


class Progress:
    """Progress on stderr: on a terminal a one-line bar [#####.....] done/total, failed, elapsed,
    eta, redrawn in place (carriage return, the text, clear to the end of the line: a shorter line
    leaves nothing of a longer one); elsewhere (a log file, CI) a plain line at every tenth of the runs."""

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._next_line = 0
        self.t0 = time.perf_counter()
        self._draw()

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += bool(failed)
        self._draw()

    def _text(self) -> str:
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done) if self.done else math.nan
        eta_s = f", eta {eta:.0f} s" if self.done and self.done < self.total else ""
        return (f"{self.done}/{self.total} runs{f', {self.failed} failed' if self.failed else ''}, "
                f"{el:.1f} s{eta_s}")

    def _draw(self) -> None:
        if not self.enabled:
            return
        if self.tty:
            width = 30
            filled = int(width * self.done / self.total) if self.total else width
            self.stream.write(f"\r  [{'#' * filled}{'.' * (width - filled)}] {self._text()}{CLEAR_EOL}")
        elif self.done >= self._next_line or self.done == self.total:
            self.stream.write(f"  {self._text()}\n")
            self._next_line = self.done + max(1, self.total // 10)
        else:
            return
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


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
    """In a worker: its temporary folder (``tmp``: the cluster's :class:`Scratch`) and the imports
    a task needs (fmpy, numpy, the master); its pid."""
    if tmp:
        os.environ["TMPDIR"] = tmp
        tempfile.tempdir = tmp
    from . import master, workers  # noqa: F401
    from .. import metrics  # noqa: F401
    return os.getpid()


def start_cluster(workers: int):
    """(cluster, client) of a LocalCluster of ``workers`` processes, one thread each, in a
    :class:`Scratch` folder of its own (``cluster.auvnav_scratch``), its workers warmed up."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    # no dashboard; the scheduler's HTTP server (health, metrics) on a free port, not 8787, which
    # another cluster on the machine may hold. The worker processes start with SIGINT ignored
    # (inherited): Ctrl-C reaches the whole process group, and only the sweep itself should
    # answer it (by closing the cluster), not every worker with its own traceback.
    scratch = Scratch()
    main = threading.current_thread() is threading.main_thread()
    saved = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        # the scheduler and the nannies (in this process) make their dask-scratch-space from the
        # configuration, the workers from local_directory: all in the scratch folder
        with dask.config.set({"temporary-directory": str(scratch.path)}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                                   silence_logs=logging.ERROR, local_directory=str(scratch.path),
                                   env={"TMPDIR": scratch.worker_tmp})
    except BaseException:
        scratch.remove()
        raise
    finally:
        if main:
            signal.signal(signal.SIGINT, saved)
    cluster.auvnav_scratch = scratch
    client = Client(cluster)
    try:
        client.run(warm_up, scratch.worker_tmp)
    except Exception:  # noqa: BLE001 - a worker that cannot import fails its tasks visibly later
        pass
    return cluster, client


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


def close_cluster(client, cluster) -> None:
    """Close the client and the cluster, then remove the cluster's :class:`Scratch` folder; what
    Dask logs while it cancels running tasks and stops its workers (tracebacks of the cancelled
    tasks, "removing worker" warnings, a worker's "failed to communicate with scheduler during
    heartbeat" when the scheduler goes first) is not the user's business after an interrupt, so
    its loggers are silenced for the shutdown: here, and in the worker and nanny processes of a
    cluster the sweep started (they write to the same terminal)."""
    import logging

    loggers = [logging.getLogger(n) for n in _SHUTDOWN_LOGGERS]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        if cluster is not None and client is not None:
            for nanny in (False, True):
                try:
                    client.run(_silence_logs, nanny=nanny, on_error="ignore")
                except Exception:  # noqa: BLE001 - a worker already gone: nothing to silence
                    pass
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    except Exception:  # noqa: BLE001 - shutting down after an interrupt
        pass
    finally:
        scratch = getattr(cluster, "auvnav_scratch", None)
        if scratch is not None:
            scratch.remove()
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)
