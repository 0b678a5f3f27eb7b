"""The host side of FMI logging and memory: one set-up for the master, the test bench and the tests.

:func:`fmi2_callbacks` gives the ``fmi2CallbackFunctions`` of FMI 2 instances: fmpy's calloc/free
and a logger that hands every message, decoded, to a Python function
``log(instance_name, status, category, message)``. FMI 2 log messages are printf formats (a
literal ``%`` is sent as ``%%``); C varargs do not reach Python through ctypes, so fmpy's native
proxy formats them first. That proxy keeps ONE logger for the whole process (the last one registered),
so every struct made here registers the same module-level dispatcher and carries its own key in
``componentEnvironment``, which the FMU hands back with each message: two runs in one process
never swap their messages, and a message for a struct that is gone goes to stderr instead of a
freed function. :func:`fmi3_log_message` is the FMI 3 counterpart (FMI 3 messages are plain
strings and carry no instance name). :class:`FmuLog` collects both per instance.
"""

from __future__ import annotations

import ctypes
import itertools
import sys
import weakref
from collections.abc import Callable

from fmpy import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

#: names of the FMI status codes 0..5 (fmi2OK .. fmi2Pending; FMI 3 has the first five)
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

#: log(instance_name, status, category, message)
LogFunction = Callable[[str, int, str, str], None]

_structs: dict[int, weakref.ref] = {}   # componentEnvironment key -> the struct (its ``log`` on it)
_keys = itertools.count(1)


def _decode(b) -> str:
    return b.decode("utf-8", "replace") if b else ""


def status_name(status: int) -> str:
    return STATUS[status] if 0 <= status < len(STATUS) else str(status)


def _dispatch(env, instance_name, status, category, message):
    ref = _structs.get(env or 0)
    cb = ref() if ref is not None else None
    if cb is None:  # not one of ours (fmpy's default callbacks) or already collected
        print(f"[{status_name(status)}] {_decode(instance_name)}: {_decode(message)}", file=sys.stderr)
        return
    cb.log(_decode(instance_name) or "?", status, _decode(category), _decode(message))


_DISPATCH = fmi2CallbackLoggerTYPE(_dispatch)   # lives as long as the module: the proxy may call it any time
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)

try:
    from fmpy.logging import addLoggerProxy as _add_logger_proxy
except Exception:  # no native proxy for this platform: messages arrive unformatted (%% stays %%)
    _add_logger_proxy = None


def fmi2_callbacks(log: LogFunction) -> fmi2CallbackFunctions:
    """fmi2CallbackFunctions whose logger calls ``log(instance_name, status, category, message)``.

    Pass it to ``FMU2Slave.instantiate(callbacks=...)`` and keep it alive as long as the instances
    made with it (fmpy's FMU2Slave keeps a reference). ``log`` is dropped when the struct is.
    """
    key = next(_keys)
    cb = fmi2CallbackFunctions()
    cb.logger = _DISPATCH
    cb.allocateMemory = _ALLOCATE
    cb.freeMemory = _FREE
    cb.componentEnvironment = ctypes.c_void_p(key)
    cb.log = log
    _structs[key] = weakref.ref(cb)
    weakref.finalize(cb, _structs.pop, key, None)
    if _add_logger_proxy is not None:
        _add_logger_proxy(ctypes.byref(cb))
    return cb


def fmi3_log_message(log: LogFunction, instance_name: str):
    """The Python log function of one FMI 3 instance, for ``FMU3Slave.instantiate(logMessage=...)``
    (fmpy wraps it in an fmi3LogMessageCallback and keeps that as long as the slave)."""

    def log_message(env, status, category, message):
        log(instance_name, status, _decode(category), _decode(message))

    return log_message


class FmuLog:
    """The log messages of a run's instances: ``by_instance[name]`` lists (status, category,
    message); warnings and worse also go to stderr when ``echo``."""

    def __init__(self, echo: bool = True):
        self.by_instance: dict[str, list] = {}
        self.echo = echo

    def add(self, instance_name: str, status: int, category: str, message: str) -> None:
        self.by_instance.setdefault(instance_name, []).append((status, category, message))
        if self.echo and status >= 1:
            print(f"{status_name(status)}: {instance_name}: {message}", file=sys.stderr)

    def fmi2_callbacks(self) -> fmi2CallbackFunctions:
        """Callbacks for FMI 2 instances (see :func:`fmi2_callbacks`); make them just before
        instantiating, as another host in the process may since have taken fmpy's proxy."""
        return fmi2_callbacks(self.add)

    def fmi3(self, instance_name: str):
        """The log function for one FMI 3 instance (see :func:`fmi3_log_message`)."""
        return fmi3_log_message(self.add, instance_name)
