"""A simulation whose FMU instances outlive a run (:class:`ReusedSimulation`, what a sweep's worker
runs, :mod:`auvnav.cosim.workers`), and what it keeps between runs so that a native run costs
little more than its step loop:

* the instances: a completed run terminates them and keeps them, the next one resets them
  (``fmi2Reset`` / ``fmi3Reset``) instead of loading and instantiating again;
* the C step loop's arrays (:class:`~auvnav.cosim.steploop.Loop`): built once, and per run given
  the instances and their outputs and inputs at the start time (:meth:`~auvnav.cosim.hosts.CLoop.restart`);
* the models' declared checks (:func:`auvnav.cosim.checks.model_checks`): looked up once per task
  (:meth:`ReusedSimulation.refresh`: a changed ``host.py`` is seen by the next task), not per run;
* for a native FMI 2 component, the FMI calls of the initialization (reset, setupExperiment,
  enter/exitInitializationMode, the parameters, the values read back) as bare ctypes calls on the
  FMU's functions (:class:`RawFmi2Host`): the same calls with the same arguments in the same order
  as fmpy's ``FMU2Slave`` makes them, and the same refusals (``FMICallException`` for a status
  worse than fmi2Warning), without its per-call wrapping. The values read for an initialization
  check are read in one call per type where the previous run read the same variables (a read
  changes nothing in the instance; between exitInitializationMode and the step loop nothing else
  is called).

None of this changes a number: ``tests/test_workers.py`` checks that runs on a reused instance,
after runs with other parameters and seeds, equal those of a fresh process bit for bit.
"""

from __future__ import annotations

import ctypes
import struct
import time
from collections import OrderedDict

from fmpy.fmi1 import FMICallException

from . import checks as _checks
from .components import parameter_pairs
from .hosts import Fmi2Host
from .master import Simulation
from .values import TYPE_ALIAS, coerce

__all__ = ["ReusedSimulation", "RawFmi2Host", "LOOP_TIMES"]

#: step-loop timings kept per simulation
LOOP_TIMES = 10000

_U = ctypes.c_uint
_PU, _PD, _PI = ctypes.POINTER(ctypes.c_uint), ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
_ARRAY_TYPES = {"Real": (ctypes.c_double, _PD), "Integer": (ctypes.c_int, _PI), "Boolean": (ctypes.c_int, _PI)}
#: the bare FMI 2 functions :class:`RawFmi2Host` calls: name -> argument types (all return the status)
_FUNCTIONS = {
    "fmi2Reset": (ctypes.c_void_p,),
    "fmi2Terminate": (ctypes.c_void_p,),
    "fmi2SetupExperiment": (ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                            ctypes.c_double),
    "fmi2EnterInitializationMode": (ctypes.c_void_p,),
    "fmi2ExitInitializationMode": (ctypes.c_void_p,),
    "fmi2SetReal": (ctypes.c_void_p, _PU, ctypes.c_size_t, _PD),
    "fmi2SetInteger": (ctypes.c_void_p, _PU, ctypes.c_size_t, _PI),
    "fmi2SetBoolean": (ctypes.c_void_p, _PU, ctypes.c_size_t, _PI),
    "fmi2GetReal": (ctypes.c_void_p, _PU, ctypes.c_size_t, _PD),
    "fmi2GetInteger": (ctypes.c_void_p, _PU, ctypes.c_size_t, _PI),
    "fmi2GetBoolean": (ctypes.c_void_p, _PU, ctypes.c_size_t, _PI),
}
#: the parameters a run sets anew every time (a sweep's seeds): kept out of the prepared values' key
_PER_RUN = ("seed",)
_SETTERS = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean"}
_GETTERS = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean"}


def _read_type(v) -> str:
    """The getter :meth:`~auvnav.cosim.hosts.Fmi2Host.read` uses for variable ``v``."""
    return v.type if v.type in ("Real", "Boolean") else "Integer"


class RawFmi2Host(Fmi2Host):
    """:class:`~auvnav.cosim.hosts.Fmi2Host` whose initialization calls go straight to the FMU's
    functions (bound once per instance: the library fmpy loaded for it), for the runs of a
    :class:`ReusedSimulation`. Strings (and anything else) go through fmpy as before."""

    def __init__(self, name: str, unzip_dir: str, model_description):
        super().__init__(name, unzip_dir, model_description)
        self._bound = None              # the slave the functions below are bound to
        self._f: dict = {}

    # -- the bare functions -------------------------------------------------------------------
    def _fn(self, name: str):
        if self._bound is not self.slave:
            lib = self.slave.dll
            self._f = {n: ctypes.CFUNCTYPE(ctypes.c_int, *args)(ctypes.cast(getattr(lib, n), ctypes.c_void_p).value)
                       for n, args in _FUNCTIONS.items()}
            self._bound = self.slave
        return self._f[name]

    def _call(self, name: str, *args) -> int:
        status = self._fn(name)(self.slave.component, *args)
        if status > 1:                  # fmpy's FMU2Slave: worse than fmi2Warning raises
            raise FMICallException(function=name, status=status)
        return status

    def _array_call(self, name: str, vtype: str, vrs, values=None):
        ctype = _ARRAY_TYPES[vtype][0]
        vr = (_U * len(vrs))(*vrs)
        buf = (ctype * len(vrs))(*values) if values is not None else (ctype * len(vrs))()
        self._call(name, vr, len(vrs), buf)
        return buf

    # -- the calls of a run -------------------------------------------------------------------
    def reset(self) -> None:
        self._call("fmi2Reset")

    def terminate(self) -> None:
        self._call("fmi2Terminate")

    def setup_experiment(self, t0: float, t_end: float) -> None:
        self._call("fmi2SetupExperiment", 0, 0.0, t0, 1, t_end)

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode")

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode")

    def _set_groups(self, groups: dict) -> None:
        for vt in ("Real", "Integer", "Boolean"):
            variables, values = groups[vt]
            if variables:
                self._array_call(_SETTERS[vt], vt, [v.valueReference for v in variables], values)
        variables, values = groups["String"]
        if variables:
            self.slave.setString([v.valueReference for v in variables], values)

    def set_reals(self, vrs, values) -> None:
        self._array_call("fmi2SetReal", "Real", vrs, values)

    def get_reals(self, vrs) -> list:
        return list(self._array_call("fmi2GetReal", "Real", vrs))

    def prepared_parameters(self, pairs) -> "_Prepared":
        """``(variable, value)`` pairs (checked, in their types) as the arrays
        :meth:`set_prepared` sets: what :meth:`set_parameters` would set, in the same calls."""
        groups = {"Real": ([], []), "Integer": ([], []), "Boolean": ([], []), "String": ([], [])}
        for v, value in pairs:
            vt = TYPE_ALIAS.get(v.type, v.type)
            group = groups["Integer" if vt == "Enumeration" else vt]
            group[0].append(v)
            group[1].append(value)
        arrays = [(_SETTERS[vt], vt, (_U * len(vs))(*[v.valueReference for v in vs]),
                   (_ARRAY_TYPES[vt][0] * len(vs))(*values),
                   [(i, v.name) for i, v in enumerate(vs) if v.name in _PER_RUN])
                  for vt, (vs, values) in groups.items() if vt != "String" and vs]
        return _Prepared(arrays, groups["String"])

    def set_prepared(self, prepared: "_Prepared", changes: dict) -> None:
        """Set what :meth:`prepared_parameters` prepared, with the values of ``changes`` (those
        of :data:`_PER_RUN`, variable name -> value in its type) in place of the prepared ones."""
        for name, vt, vrs, values, per_run in prepared.arrays:
            for i, var in per_run:
                if var in changes:
                    values[i] = changes[var]
            self._call(name, vrs, len(vrs), values)
        variables, values = prepared.strings
        if variables:
            self.slave.setString([v.valueReference for v in variables], values)

    def read(self, v):
        """The value the instance holds for ``v``, as fmpy's getter gives it."""
        vt = _read_type(v)
        return self._array_call(_GETTERS[vt], vt, [v.valueReference])[0]

    def read_raw(self, vtype: str, vr_array, n: int) -> bytes:
        """The values of ``n`` variables of one getter's type (``vr_array`` their value
        references as a ctypes array), as the bytes the FMU wrote."""
        buf = (_ARRAY_TYPES[vtype][0] * n)()
        self._call(_GETTERS[vtype], vr_array, n, buf)
        return bytes(buf)


class _Prepared:
    """A component's parameter values as prepared arrays (:meth:`RawFmi2Host.prepared_parameters`)."""

    __slots__ = ("arrays", "strings")

    def __init__(self, arrays, strings):
        self.arrays, self.strings = arrays, strings


#: prepared parameter sets kept per component
PREPARED_KEPT = 64


#: value types whose repr is exact (a float's repr gives back its bits, -0.0 and 1 / 1.0 / True apart)
_EXACT_REPR = frozenset((str, int, float, bool))


def _values_key(values: dict):
    """The component's values, exactly (their names and order, each value's type and, for a
    float, its bits: the repr of plain str, int, float and bool values), but those of
    :data:`_PER_RUN`; None for values of any other type (not kept)."""
    if not all(type(v) in _EXACT_REPR for v in values.values()):
        return None
    per_run = [var for var in _PER_RUN if var in values]
    return repr({**values, **dict.fromkeys(per_run)}) if per_run else repr(values)


class _Recorded:
    """What an initialization check read in one run and said: the check, the step, the variables
    read by getter type (value references as ctypes arrays, the values' bytes) and its message."""

    def __init__(self, check, step: float, host: RawFmi2Host, variables: list, message):
        self.check = check
        self.step = struct.pack("<d", step)
        self.message = message
        self.groups = []
        by_type: dict[str, list] = {}
        for v in variables:
            by_type.setdefault(_read_type(v), []).append(v.valueReference)
        for vt, vrs in by_type.items():
            array = (_U * len(vrs))(*vrs)
            self.groups.append((vt, array, len(vrs), host.read_raw(vt, array, len(vrs))))

    def holds(self, step: float, host: RawFmi2Host) -> bool:
        """Whether the instance holds, bit for bit, every value the check read then (and the step
        is the same): a check is a function of what it reads and the step, so it says the same."""
        if struct.pack("<d", step) != self.step:
            return False
        try:
            return all(host.read_raw(vt, array, n) == values for vt, array, n, values in self.groups)
        except FMICallException:
            return False


def _memo_check(check, c, memo: dict):
    """``check`` (an initialization check, ``check(component, read, step)``) for component ``c``
    that says again what it said before when the instance holds the same values it read then
    (:class:`_Recorded`, kept in ``memo`` by component), one read call per type in place of a read
    per value and the check's own work; any other run calls the check and records what it read."""

    def memo_check(component: str, read, step: float):
        kept = memo.get(component)
        if kept is not None and kept.check is check and kept.holds(step, c.host):
            return kept.message
        variables, clean = [], [True]

        def recording(name):
            try:
                value = read(name)
            except KeyError:                    # no such variable: the same every run
                raise
            except BaseException:
                clean[0] = False                # a failed read: nothing recorded
                raise
            variables.append(c.variables[name])
            return value

        memo.pop(component, None)
        message = check(component, recording, step)
        if clean[0]:
            memo[component] = _Recorded(check, step, c.host, variables, message)
        return message

    return memo_check


class ReusedSimulation(Simulation):
    """A :class:`~auvnav.cosim.master.Simulation` whose FMU instances outlive a run (module
    docstring): a completed run terminates them and keeps them, the next run resets them instead
    of loading and instantiating again. :meth:`dispose` frees them for good."""

    def __init__(self, system, **kw):
        super().__init__(system, **kw)
        self._kept: dict[str, object] = {}
        self.runs = 0
        self.resets = 0
        #: (wall, CPU) time [s] of each run's step loop, the latest LOOP_TIMES runs
        self.loop_times: list[tuple[float, float]] = []
        self._declarations: dict | None = None
        self._loop = None               # the C step loop, once built
        self._loop_native: bool | None = None
        self._memo: dict = {}           # component -> what its initialization check read and said
        self._prepared: dict = {}       # component -> values key -> its prepared parameters

    def load(self, record=()) -> None:
        super().load(record)
        for c in self.components:         # native FMI 2 FMUs: the initialization's bare calls
            if type(c.host) is Fmi2Host and _native(c.host):
                c.host = RawFmi2Host(c.host.name, c.host.unzip_dir, c.host.model_description)

    def refresh(self) -> None:
        """Look the models' declared checks up again (once per task: a changed ``host.py`` is seen
        by the next task, at one ``stat`` a model)."""
        self._declarations = None

    def _model_checks(self) -> dict:
        if self._declarations is None:
            self._declarations = {m: _checks.model_checks(m)
                                  for m in {c.model_description.modelName for c in self.components}}
        return self._declarations

    def _step_checks(self, out_names: list, flag, values: dict) -> list:
        return _checks.step_checks(self.system, out_names,
                                   {c.name: c.model_description.modelName for c in self.components}, flag,
                                   parameters=values, declarations=self._model_checks())

    def _set_parameters(self, c, values: dict) -> None:
        """:meth:`~auvnav.cosim.master.Simulation._set_parameters` from the arrays prepared when
        the component last had these values (the seed apart: checked, :func:`coerce`, and set in
        its place); the values are checked (:func:`parameter_pairs`) only when new."""
        host = c.host
        key = _values_key(values) if isinstance(host, RawFmi2Host) else None
        if key is None:
            super()._set_parameters(c, values)
            return
        kept = self._prepared.setdefault(c.name, OrderedDict())
        prepared = kept.get(key)
        if prepared is None:
            prepared = kept[key] = host.prepared_parameters(parameter_pairs(c, values))
            while len(kept) > PREPARED_KEPT:
                kept.popitem(last=False)
        else:
            kept.move_to_end(key)
        changes = {var: coerce(values[var], c.variables[var].type, f"{c.name}.{var}")
                   for var in _PER_RUN if var in values}
        host.set_prepared(prepared, changes)

    def _initialization_check(self, c):
        check = self._model_checks()[c.model_description.modelName].initialization
        if check is None or not isinstance(c.host, RawFmi2Host):
            return check
        return _memo_check(check, c, self._memo)

    def _c_loop(self, outs: list, ins: list):
        if self._loop_native is False:
            return None
        if self._loop is None:
            self._loop = super()._c_loop(outs, ins)
            self._loop_native = self._loop is not None
            return self._loop
        self._loop.restart(self.components, outs, ins)
        return self._loop

    def _timed(self, loop, *args, **kw):
        c0, t0 = time.thread_time(), time.perf_counter()
        try:
            return loop(*args, **kw)
        finally:
            self.loop_times.append((time.perf_counter() - t0, time.thread_time() - c0))
            del self.loop_times[:-LOOP_TIMES]

    def _step_loop(self, *args, **kw):
        return self._timed(super()._step_loop, *args, **kw)

    def _c_step_loop(self, *args, **kw):
        return self._timed(super()._c_step_loop, *args, **kw)

    def _instantiate(self, c, callbacks) -> None:
        kept = self._kept.pop(c.name, None)
        if kept is None:
            super()._instantiate(c, callbacks)
            return
        c.slave = kept
        try:
            c.host.reset()                      # raises on a status worse than fmi2Warning
        except Exception:  # noqa: BLE001 - an instance that cannot reset is replaced
            _free_quietly(kept)
            c.slave = None
            super()._instantiate(c, callbacks)
            return
        self.resets += 1

    def _release(self, c, terminate: bool) -> None:
        if not terminate:                       # a run that failed: free, instantiate anew next time
            super()._release(c, terminate)
            return
        try:
            if isinstance(c.host, RawFmi2Host):
                c.host.terminate()
            else:
                c.slave.terminate()
            self._kept[c.name] = c.slave
        except Exception:  # noqa: BLE001 - an instance that cannot terminate is not kept
            _free_quietly(c.slave)
        c.slave = None

    def run(self, **kw):
        self.logger.by_instance.clear()         # messages of this run only
        self.runs += 1
        return super().run(**kw)

    def dispose(self) -> None:
        for slave in self._kept.values():
            _free_quietly(slave)
        self._kept.clear()
        self.close()


def _native(host) -> bool:
    from .native import GENERATION_TOOL

    return (host.model_description.generationTool or "") == GENERATION_TOOL


def _free_quietly(slave) -> None:
    try:
        slave.freeInstance()
    except Exception:  # noqa: BLE001
        pass
