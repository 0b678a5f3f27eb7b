"""Ending a process with ``os._exit`` once its output is flushed: the one place that does it.

Why ``_exit``: pythonfmu 0.7's shared library corrupts the heap while the interpreter finalizes
(its destructor ``finalizePythonInterpreter`` touches the static PyState that ``exit()`` already
destroyed; valgrind shows it), so a process that has loaded one of its numpy-using FMUs dies with
SIGABRT ("corrupted double-linked list", exit 134) in some runs, *after* all its work is written.
``os._exit`` ends the process before finalization can abort it. It also skips the ``atexit``
handlers and the flushing of buffered streams, which is why the streams are flushed first: a child
process (an engine's isolated run, a benchmark's child, a test's host) must end with what it
printed delivered and nothing of its parent's ``atexit`` run.

Used by the console entry point (:func:`auvnav.cli.entry`), the engines' isolated child
(:func:`auvnav.cosim.engines.run_isolated`), ``python -m auvnav.cosim.fmudocs``, the test session's
end (``tests/conftest.py``) and the benchmarks. A child script that must not import auvnav (a host
showing an FMU runs without it, or one started with ``python -I -S``) appends
:func:`script_tail`, the same ending as source text. The FMU slaves never end their host's process.
"""

from __future__ import annotations

import os
import sys
from typing import NoReturn


def hard_exit(code: int = 0) -> NoReturn:
    """Flush stdout and stderr, then end the process with ``os._exit(code)``: no interpreter
    finalization (where pythonfmu can abort), no ``atexit`` handlers."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def script_tail(code: str = "0") -> str:
    """:func:`hard_exit` as Python source to append to a child script that must not import auvnav;
    ``code`` is the source of the exit status (``"0"``, or a variable of the script)."""
    return f"\nimport os as _os, sys as _sys\n_sys.stdout.flush(); _sys.stderr.flush(); _os._exit({code})\n"
