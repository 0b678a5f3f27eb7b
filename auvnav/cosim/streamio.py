"""The file work of :class:`~auvnav.cosim.results.ResultStream`: whole writes, the catch-up copy
from one side file to the other, and the thread the stream's text, digest and publications can
run in beside the step loop.

:class:`Worker` runs one callable on every item handed to :meth:`Worker.put`, in order, in a
thread of its own. The C formatter, the SHA-256 and the writes release the GIL, so on a second
core they run while the C step loop (which releases it too) computes the next chunk. At most
``depth`` items wait: a producer faster than the writing blocks instead of piling chunks up in
memory; a producer with ``meanwhile`` does part of the work itself instead of waiting (the
stream formats a chunk in the step loop's thread while the writer catches up: the text of a
value does not depend on who makes it). An exception in the thread stops the work; the next :meth:`Worker.put` or
:meth:`Worker.join` raises it in the caller's thread (an OSError as it was: a disk that filled up
reaches the master's abort path as a sink that cannot write).
"""

from __future__ import annotations

import os
import queue
import threading

#: bytes per piece of the catch-up copy when ``os.copy_file_range`` is not there
COPY_PIECE = 1 << 20


def write_all(fd: int, data) -> None:
    """Write all of ``data`` (bytes or a buffer) at ``fd``'s position."""
    view = memoryview(data).cast("B")
    while len(view):
        n = os.write(fd, view)
        view = view[n:]


def copy_range(src: int, dst: int, offset: int, count: int) -> None:
    """Append ``count`` bytes of ``src`` from ``offset`` at ``dst``'s position: in the kernel
    (``os.copy_file_range``) where the system offers it, else by reads and writes."""
    fast = getattr(os, "copy_file_range", None)
    while count > 0 and fast is not None:
        try:
            n = fast(src, dst, count, offset)
        except OSError:             # EXDEV, ENOSYS, EINVAL, EOPNOTSUPP: a file system without it
            break
        if n <= 0:
            break
        offset += n
        count -= n
    while count > 0:
        data = os.pread(src, min(count, COPY_PIECE), offset)
        if not data:
            raise OSError(f"the side file ended {count} bytes short of what was written to it")
        write_all(dst, data)
        offset += len(data)
        count -= len(data)


class Worker:
    """``work(item)`` for every item :meth:`put`, in order, in a thread (see the module)."""

    def __init__(self, work, depth: int = 2, name: str = "auvnav-results"):
        self._work = work
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._slots = threading.Semaphore(depth)
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            try:
                if self.error is None:
                    self._work(item)
            except BaseException as e:      # handed to the caller's thread by put() or join()
                self.error = e
            finally:
                self._slots.release()

    def _raise(self) -> None:
        if self.error is not None:     # sticky: nothing more is written after a failure
            raise self.error

    def put(self, item, meanwhile=None) -> None:
        """Hand ``item`` over (waiting while ``depth`` items wait); the thread's error, if any.
        ``meanwhile``: when all ``depth`` are taken, hand over ``meanwhile(item)`` instead,
        computed here while the thread catches up (work taken off the thread, not waited for)."""
        self._raise()
        if not self._slots.acquire(blocking=False):
            if meanwhile is not None:
                item = meanwhile(item)
            self._slots.acquire()
        self._queue.put(item)

    def join(self) -> None:
        """Wait until every item is done and end the thread; then its error, if any."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        self._raise()
