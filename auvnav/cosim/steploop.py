"""The master's step loop in C (steploop.c) for systems whose every FMU is native.

A Python step loop costs a few microseconds per FMU and step in ctypes calls and list handling,
which is most of a native pool's time (the native FMUs' own work is a fraction of a microsecond).
:func:`run` does the same calls in the same order from C: the results are bit for bit those of
the Python loop. Compiled on first use with the system's C compiler into the user's cache folder
(:mod:`auvnav.cosim.cshared`, cached by the source's digest); without a compiler :func:`available`
is False and the master keeps its Python loop.
"""

from __future__ import annotations

import ctypes

import numpy as np

from .paths import COSIM_DIR

SOURCE = COSIM_DIR / "steploop.c"
CALLS = {1: "fmi2SetReal", 2: "fmi2DoStep", 3: "fmi2GetReal"}
CALLS3 = {1: "fmi3SetFloat64", 2: "fmi3DoStep", 3: "fmi3GetFloat64"}
#: steps per call into C, so progress and Ctrl-C are seen between chunks
CHUNK = 4096

_lib = None
_error: str | None = None


class _Component(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("fmi3", ctypes.c_int),
                ("set_real", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("get_real", ctypes.c_void_p),
                ("n_in", ctypes.c_int), ("n_out", ctypes.c_int),
                ("in_vr", ctypes.POINTER(ctypes.c_uint)), ("out_vr", ctypes.POINTER(ctypes.c_uint)),
                ("src_component", ctypes.POINTER(ctypes.c_int)), ("src_output", ctypes.POINTER(ctypes.c_int)),
                ("inp", ctypes.POINTER(ctypes.c_double)), ("out", ctypes.POINTER(ctypes.c_double)),
                ("prev", ctypes.POINTER(ctypes.c_double))]


def _load():
    global _lib, _error
    if _lib is not None or _error is not None:
        return _lib
    from . import cshared

    dll = cshared.load(SOURCE, "steploop", ["-std=c99", "-O2"])
    if dll is None:
        _error = cshared.why_not("steploop")
        return None
    f = dll.an_step_loop
    f.restype = ctypes.c_long
    f.argtypes = [ctypes.POINTER(_Component), ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_long,
                  ctypes.c_long, ctypes.c_int, ctypes.POINTER(ctypes.c_double), ctypes.c_int,
                  ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]
    _lib = dll
    return _lib


def available() -> bool:
    """True when the C loop is compiled (or can be)."""
    return _load() is not None


def _functions(dll, fmi3: bool) -> list:
    """The addresses of the set, doStep and get functions of an FMU's library."""
    prefix = "fmi3" if fmi3 else "fmi2"
    names = ("SetFloat64", "DoStep", "GetFloat64") if fmi3 else ("SetReal", "DoStep", "GetReal")
    return [ctypes.cast(getattr(dll, prefix + n), ctypes.c_void_p).value for n in names]


class Loop:
    """The C loop over loaded components: ``(instance pointer, fmi3, dll, in_vrs, sources, out_vrs,
    initial outputs, initial inputs)`` each, ``sources`` the (component, output index) per input."""

    def __init__(self, components):
        if _load() is None:
            raise RuntimeError(f"the C step loop is not available: {_error}")
        self.n = len(components)
        self.array = (_Component * self.n)()
        self._keep = []
        self._dlls = []
        self.width = 0
        self.fmi3 = []
        for k, (inst, fmi3, dll, in_vrs, sources, out_vrs, outs, ins) in enumerate(components):
            funcs = _functions(dll, fmi3)
            self._dlls.append(dll)
            arrays = [(ctypes.c_uint * max(len(in_vrs), 1))(*in_vrs), (ctypes.c_uint * max(len(out_vrs), 1))(*out_vrs),
                      (ctypes.c_int * max(len(sources), 1))(*[s[0] for s in sources]),
                      (ctypes.c_int * max(len(sources), 1))(*[s[1] for s in sources]),
                      (ctypes.c_double * max(len(in_vrs), 1))(*ins),
                      (ctypes.c_double * max(len(out_vrs), 1))(*outs),
                      (ctypes.c_double * max(len(out_vrs), 1))()]
            self._keep.append(arrays)
            c = self.array[k]
            c.instance = inst
            c.fmi3 = int(bool(fmi3))
            c.set_real, c.do_step, c.get_real = funcs
            c.n_in, c.n_out = len(in_vrs), len(out_vrs)
            c.in_vr, c.out_vr, c.src_component, c.src_output, c.inp, c.out, c.prev = (
                ctypes.cast(a, ctypes.POINTER(t)) for a, t in zip(
                    arrays, (ctypes.c_uint, ctypes.c_uint, ctypes.c_int, ctypes.c_int, ctypes.c_double,
                             ctypes.c_double, ctypes.c_double)))
            self.width += len(in_vrs) + len(out_vrs)
            self.fmi3.append(bool(fmi3))

    def restart(self, handles, outs, ins) -> None:
        """The same loop for another run of the same components: per component its ``(instance
        pointer, fmi3, dll)`` (a reset instance keeps them; one instantiated anew may not) and its
        outputs and inputs at the start time, as many as the loop was built with."""
        for k, ((inst, fmi3, dll), o, i) in enumerate(zip(handles, outs, ins, strict=True)):
            c = self.array[k]
            if len(o) != c.n_out or len(i) != c.n_in or bool(fmi3) != self.fmi3[k]:
                raise ValueError(f"component {k}: built with {c.n_out} outputs and {c.n_in} inputs, "
                                 f"restarted with {len(o)} and {len(i)}")
            c.instance = inst
            if dll is not self._dlls[k]:
                c.set_real, c.do_step, c.get_real = _functions(dll, fmi3)
                self._dlls[k] = dll
            arrays = self._keep[k]
            arrays[5][:len(o)] = o
            arrays[4][:len(i)] = i

    def run(self, t0: float, h: float, k0: int, n_steps: int, jacobi: bool):
        """Steps k0 .. k0 + n_steps - 1: ``(rows, failure)``, rows an array (steps done, width),
        failure None or (component index, FMI call name)."""
        rows = np.empty((n_steps, self.width))
        fail_c, fail_call = ctypes.c_int(), ctypes.c_int()
        done = _lib.an_step_loop(self.array, self.n, t0, h, k0, n_steps, int(jacobi),
                                 rows.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.width,
                                 ctypes.byref(fail_c), ctypes.byref(fail_call))
        failure = None
        if fail_c.value >= 0:
            names = CALLS3 if self.fmi3[fail_c.value] else CALLS
            failure = (fail_c.value, names[fail_call.value])
        return rows[:done], failure
