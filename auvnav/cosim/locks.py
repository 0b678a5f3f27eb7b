"""Folder locks: one run at a time writes an output folder, one build at a time a build folder.

A lock is an advisory ``flock`` on a file in the folder (``.auvnav-run.lock``,
``.auvnav-build.lock``) that holds the owner's pid and what it is doing. The kernel drops the
lock when its process ends, however it ends (kill -9 included): a lock is never stale, and the
file left behind means nothing by itself. Within one thread the locks are re-entrant (a CLI run
that holds its --out folder may call the library, which takes it again); another thread of the
same process opens the file again and so waits (or is refused) like another process.

* :func:`output_lock`: a second run into the same --out folder is **refused** at once, with a
  message naming the holder's pid; waiting would let a run overwrite results the user has not
  looked at yet.
* :func:`build_lock`: a second build (or ``ensure_fmus``) on the same build folder **waits** for
  the first and then finds the FMUs built: two concurrent runs on one build folder both succeed.
  ``locked_build_folder`` wraps a function whose first argument (or ``out_dir``) is the folder.

Where ``flock`` does not exist (not POSIX) the locks are no-ops.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import os
import threading
import time
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

RUN_LOCK = ".auvnav-run.lock"
BUILD_LOCK = ".auvnav-build.lock"


class LockError(OSError):
    """A folder another process holds (the message names its pid), or one that cannot be locked."""


_held: dict[tuple, list] = {}    # (real path of the lock file, thread) -> [fd, count]
_guard = threading.Lock()


def _holder(path: Path) -> str:
    try:
        text = path.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        text = ""
    return text or "pid unknown"


@contextlib.contextmanager
def folder_lock(folder, name: str, what: str, *, wait: bool, refusal: str = ""):
    """Hold an exclusive lock on ``folder/name`` (the folder is made if missing). ``wait``: block
    until it is free; else raise :class:`LockError` with ``refusal`` (``{holder}`` in it becomes
    the holder's pid and task)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise LockError(f"{folder}: cannot create or write the folder (a file of that name is in the way)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise LockError(f"{folder}: cannot create or write the folder ({e.strerror or e})") from None
    path = folder / name
    key = (os.path.realpath(path), threading.get_ident())
    with _guard:
        if key in _held:
            _held[key][1] += 1
            reentered = True
        else:
            reentered = False
    if reentered:
        try:
            yield path
        finally:
            with _guard:
                _held[key][1] -= 1
        return
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise LockError(f"{folder}: cannot create or write the folder ({e.strerror or e})") from None
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                raise LockError(f"{folder} " + (refusal or "is in use ({holder})").format(holder=_holder(path))) \
                    from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}, {what} since {time.strftime('%Y-%m-%d %H:%M:%S')}".encode())
        with _guard:
            _held[key] = [fd, 1]
        try:
            yield path
        finally:
            with _guard:
                _held.pop(key, None)
    finally:
        os.close(fd)           # releases the flock


def output_lock(folder, what: str = "auvnav run"):
    """The lock of an output folder; refused (LockError) while another process holds it."""
    return folder_lock(folder, RUN_LOCK, what, wait=False,
                       refusal="is in use by another auvnav run ({holder}): wait for it to finish or choose "
                               "another --out folder")


def build_lock(folder):
    """The lock of a build folder; waits while another process builds into it."""
    return folder_lock(folder, BUILD_LOCK, "building FMUs", wait=True)


def locked_build_folder(func):
    """Run ``func`` holding :func:`build_lock` on its build folder (first argument or ``out_dir``)."""
    sig = inspect.signature(func)

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        bound = sig.bind_partial(*args, **kwargs)
        bound.apply_defaults()
        with build_lock(bound.arguments["out_dir"]):
            return func(*args, **kwargs)

    return wrapper
