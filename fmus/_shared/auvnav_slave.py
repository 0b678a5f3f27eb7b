"""Base class of every auvnav FMU slave (bundled into each FMU as ``resources/auvnav_slave.py``).

A slave script ``fmus/<Model>/auvnav_<model>.py`` subclasses :class:`AuvnavSlave`, declares its
variables in ``__init__`` with :meth:`AuvnavSlave.real` / :meth:`~AuvnavSlave.integer` /
:meth:`~AuvnavSlave.boolean`, builds its core objects in :meth:`~AuvnavSlave.setup` and advances
them in :meth:`~AuvnavSlave.step`::

    from auvnav_slave import AuvnavSlave
    from _auvnav_core.smoother import Smoother as Core

    class Smoother(AuvnavSlave):
        "Moving-average smoother of the navigator's estimate (Appendix D, FILTXY.m)."
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.integer("window", 400, description="samples averaged", min=1)
            self.real("x_in", 0.0, causality="input", unit="ft", description="raw x")
            self.real("x", 0.0, causality="output", unit="ft", description="smoothed x")
        def setup(self):
            self.core = Core(window=self.window)      # ValueError names the parameter
        def step(self, t, h):
            self.x = self.core.update(self.x_in)
        def internal_state(self):
            return self.core                          # pickled right away by the base
        def restore_internal_state(self, obj):
            self.core = obj

Variable -> attribute rule (:func:`attr_name`): every character of the FMI name that is not an
ASCII letter, digit or underscore becomes ``_``; a leading digit gets a ``_`` prefix, a Python
keyword a ``_`` suffix. So ``world[1].kind`` is ``self.world_1__kind``, ``x`` is ``self.x`` and
``lambda`` is ``self.lambda_``. :meth:`AuvnavSlave.parameter_values` gives the parameters by FMI
name, and :func:`declare_environment` declares the 8 world/map slots of docs/interfaces.md. The attribute must not exist
before the variable is declared (``ValueError`` otherwise: protects pythonfmu's own attributes such
as ``description`` or ``vars`` and catches two names that map to one attribute).

Declared metadata goes to ``self.meta`` (name -> dict with type, causality, variability, initial,
start, unit, min, max, description, attr, value_reference); ``auvnav build`` uses it to write
units, min/max and ModelStructure into modelDescription.xml (pythonfmu writes none of these).
Unit ``"1"`` means dimensionless by declaration; ``None`` means "no unit".

Error handling, as measured with pythonfmu 0.7.0 and fmpy 0.3.32 (see the build report):

* A Python exception escaping any slave method is turned by pythonfmu's C++ wrapper into
  ``fmi2Fatal`` (the wrapper also releases its reference to the Python instance). fmi2Error cannot
  be produced from Python at all: ``do_step`` returning ``False`` gives ``fmi2Discard``, and the
  return value of ``exit_initialization_mode`` is ignored (always ``fmi2OK``).
* So the base never lets an exception escape ``exit_initialization_mode`` / ``do_step``: it logs
  the error through :meth:`error` (status fmi2Error, category ``logStatusError``, message with the
  instance name, the exception and where it was raised) and:

  - ``exit_initialization_mode``: a failing :meth:`setup` is logged during
    ``fmi2ExitInitializationMode`` (which still returns fmi2OK, pythonfmu cannot do otherwise); the
    instance is marked failed and every later ``fmi2DoStep`` logs the failure again and returns
    ``fmi2Discard``, so no host can run on with a half-built slave.
  - ``do_step``: an exception in :meth:`step` is logged (message includes the time) and
    ``fmi2DoStep`` returns ``fmi2Discard``; the failure is sticky (also part of the FMU state).

* Messages reach the host only if it instantiated with ``loggingOn=True`` (fmpy:
  ``FMU2Slave.instantiate(callbacks=..., loggingOn=True)`` or ``simulate_fmu(...,
  debug_logging=True, logger=...)``); with ``loggingOn=False`` pythonfmu drops every message,
  its own fatal ones included. Hosts treat the message as a printf format (fmpy does: a bare
  ``%s`` segfaults it), so :meth:`warn` / :meth:`error` / :meth:`info` escape ``%`` as ``%%``.

FMU state (``--handle-state --serialize-state``): pythonfmu keeps the object returned by
``_get_fmu_state`` as the fmi2FMUstate and serializes it with ``json``. The base returns
``{"auvnav_state": base64(pickle((values of all registered variables, failure flag,
self.internal_state())))}``: pickled at get time, so the state is a snapshot even if
``internal_state`` returns live objects, and it is JSON-safe for pythonfmu's serializer;
:meth:`restore_internal_state` gets a fresh unpickled copy on every ``fmi2SetFMUstate``.

Keep module top level free of side effects: pythonfmu imports the script at build time and, at
instantiation, its C++ loader executes the script text a second time to find the class (the
class whose MRO has ``Fmi2Slave`` deepest is taken, so the subclass wins over this base).
"""

from __future__ import annotations

import base64
import operator
import os
import pickle
import sys
from abc import abstractmethod
from typing import Any

from pythonfmu import Boolean, Fmi2Slave, Integer, Real
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

__all__ = ["AuvnavSlave", "attr_name", "declare_environment", "CAUSALITIES", "SLOTS", "KINDS"]

from auvnav_slave_common import (  # noqa: F401  (re-exported for the slaves)
    CAUSALITIES, KINDS, SLOTS, _STATE_KEY, _STATE_VERSION, _VARIABILITIES, _LOADED_FINGERPRINTS,
    _describe, _fingerprint, _fingerprint_tree, attr_name, declare_environment, register_fingerprint,
)

class AuvnavSlave(Fmi2Slave):
    """Base of the auvnav slaves: declared variables with metadata, setup/step hooks, error
    logging that never kills the instance, and FMU state that includes hidden state.

    See the module docstring for the measured pythonfmu behaviour behind these choices.
    Subclasses implement :meth:`step` and usually :meth:`setup`, :meth:`internal_state` and
    :meth:`restore_internal_state`.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.meta: dict[str, dict[str, Any]] = {}
        self._real_cache: dict[tuple, tuple] = {}
        self._attr_by_vr: dict[int, str] = {}
        self._failure: str | None = None
        if self.description is None and getattr(type(self), "description", None) is None:
            doc = (type(self).__doc__ or "").strip()
            if doc:
                self.description = " ".join(doc.split("\n\n")[0].split())
        self._check_shadowing()

    # ------------------------------------------------------------------ declaring variables
    def real(self, name: str, start: float, *, causality: str, description: str,
             unit: str | None = None, min: float | None = None, max: float | None = None,
             variability: str | None = None) -> str:
        """Declare a Real variable held in ``self.<attr_name(name)>`` (set to ``start``).

        ``causality``: "parameter" (default variability "fixed", initial "exact"), "input"
        ("continuous") or "output" ("continuous", initial "exact" with the start value).
        ``unit`` is a unit name of ``auvnav build``'s table ("ft", "deg", "1", ...).
        Returns the attribute name.
        """
        return self._declare("Real", Real, float, name, float(start), causality, description,
                             unit, min, max, variability)

    def integer(self, name: str, start: int, *, causality: str = "parameter", description: str,
                min: int | None = None, max: int | None = None) -> str:
        """Declare an Integer variable (parameter by default; inputs/outputs are discrete)."""
        if isinstance(start, bool) or int(start) != start:
            raise ValueError(f"Integer variable {name!r}: start {start!r} is not an integer")
        return self._declare("Integer", Integer, int, name, int(start), causality, description,
                             None, min, max, None)

    def boolean(self, name: str, start: bool, *, causality: str = "parameter",
                description: str) -> str:
        """Declare a Boolean variable (parameter by default; inputs/outputs are discrete)."""
        return self._declare("Boolean", Boolean, bool, name, bool(start), causality, description,
                             None, None, None, None)

    def parameter_values(self) -> dict[str, Any]:
        """Current values of all declared parameters, by FMI name (``{"world[1].kind": 4, ...}``)."""
        return {name: getattr(self, m["attr"]) for name, m in self.meta.items()
                if m["causality"] == "parameter"}

    def values(self, causality: str | None = None) -> dict[str, Any]:
        """Current values of the declared variables (of one causality if given), by FMI name."""
        return {name: getattr(self, m["attr"]) for name, m in self.meta.items()
                if causality is None or m["causality"] == causality}

    def _declare(self, type_name, var_class, convert, name, start, causality, description,
                 unit, min_, max_, variability):
        if name in self.meta:
            raise ValueError(f"variable {name!r} declared twice")
        if causality not in CAUSALITIES:
            raise ValueError(f"variable {name!r}: causality {causality!r} is not one of {CAUSALITIES}")
        if not description:
            raise ValueError(f"variable {name!r}: a description is required")
        allowed = _VARIABILITIES[(type_name, causality)]
        if variability is None:
            variability = allowed[0]
        elif variability not in allowed:
            raise ValueError(f"variable {name!r}: variability {variability!r} is not allowed for a "
                             f"{type_name} {causality} (allowed: {', '.join(allowed)})")
        if min_ is not None and max_ is not None and min_ > max_:
            raise ValueError(f"variable {name!r}: min {min_} > max {max_}")
        if min_ is not None and start < min_:
            raise ValueError(f"variable {name!r}: start {start} < min {min_}")
        if max_ is not None and start > max_:
            raise ValueError(f"variable {name!r}: start {start} > max {max_}")
        attr = attr_name(name)
        if hasattr(self, attr):
            raise ValueError(f"variable {name!r} maps to attribute self.{attr}, which already "
                             f"exists (rename the variable or the attribute)")
        initial = None if causality == "input" else "exact"
        setattr(self, attr, start)

        def getter(_attr=attr):
            return getattr(self, _attr)

        def setter(value, _attr=attr, _convert=convert):
            setattr(self, _attr, _convert(value))

        var = var_class(
            name,
            start=start,
            causality=Fmi2Causality[causality],
            description=description,
            variability=Fmi2Variability[variability],
            initial=None if initial is None else Fmi2Initial[initial],
            getter=getter,
            setter=setter,
        )
        self.register_variable(var)
        self._attr_by_vr[var.value_reference] = attr
        self.meta[name] = {
            "type": type_name,
            "causality": causality,
            "variability": variability,
            "initial": initial,
            "start": start,
            "unit": unit,
            "min": min_,
            "max": max_,
            "description": description,
            "attr": attr,
            "value_reference": var.value_reference,
        }
        return attr

    # ------------------------------------------------------------------ fast Real access
    # pythonfmu's get_real/set_real look every value reference up, type-check it and call a
    # getter closure per variable. A co-simulation master asks for the same list of references
    # every step, so cache, per list, the attribute names (type-checked once) and read them with
    # one operator.attrgetter / write them with one dict update. Same values, same errors for
    # a reference that is not a Real.
    def _real_attrs(self, vrs) -> tuple:
        key = tuple(vrs)
        attrs = self._real_cache.get(key)
        if attrs is None:
            names = []
            for vr in key:
                var = self.vars.get(vr)
                if not isinstance(var, Real):
                    raise TypeError(f"Variable with valueReference={vr} is not of type Real!")
                names.append(self._attr_by_vr[vr])
            getter = operator.attrgetter(*names) if names else (lambda obj: ())
            attrs = (tuple(names), getter, len(names) == 1)
            self._real_cache[key] = attrs
        return attrs

    def get_real(self, vrs):
        names, getter, single = self._real_attrs(vrs)
        return [getter(self)] if single else list(getter(self))

    def set_real(self, vrs, values):
        names, _, _ = self._real_attrs(vrs)
        self.__dict__.update(zip(names, map(float, values)))

    # ------------------------------------------------------------------ logging
    def info(self, msg: str) -> None:
        """Log ``msg`` with fmi2OK status (category logAll)."""
        self.log(str(msg).replace("%", "%%"), Fmi2Status.ok, "logAll")

    def warn(self, msg: str) -> None:
        """Log ``msg`` with fmi2Warning status, category logStatusWarning."""
        self.log(str(msg).replace("%", "%%"), Fmi2Status.warning, "logStatusWarning")

    def error(self, msg: str) -> None:
        """Log ``msg`` with fmi2Error status, category logStatusError."""
        self.log(str(msg).replace("%", "%%"), Fmi2Status.error, "logStatusError")

    # ------------------------------------------------------------------ subclass hooks
    def setup(self) -> None:
        """Build the core objects from the parameters (called at exitInitializationMode).

        Raise ``ValueError`` naming the parameter for out-of-range values.
        """

    @abstractmethod
    def step(self, t: float, h: float) -> bool | None:
        """Advance from ``t`` to ``t + h`` and set the outputs (return ``False`` to discard)."""

    def internal_state(self) -> Any:
        """Hidden state (core objects, RNG state, buffers) for fmi2GetFMUstate; must be picklable."""
        return None

    def restore_internal_state(self, obj: Any) -> None:
        """Restore what :meth:`internal_state` returned (a fresh unpickled copy)."""

    @property
    def failed(self) -> str | None:
        """The logged failure message once setup or a step failed, else ``None``."""
        return self._failure

    # ------------------------------------------------------------------ FMI calls
    def exit_initialization_mode(self):
        try:
            self.setup()
        except Exception as exc:  # never let it escape: that is fmi2Fatal in pythonfmu
            self._failure = (f"{self.instance_name}: setup failed at exitInitializationMode: "
                             f"{_describe(exc)}")
            self.error(self._failure)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failure is not None:
            self.error(f"{self.instance_name}: doStep at t={current_time:.9g} refused after an "
                       f"earlier failure: {self._failure}")
            return False
        try:
            result = self.step(current_time, step_size)
        except Exception as exc:
            self._failure = (f"{self.instance_name}: step failed at t={current_time:.9g} "
                             f"(h={step_size:.9g}): {_describe(exc)}")
            self.error(self._failure)
            return False
        return result is not False

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self) -> dict[str, Any]:
        values = {var.name: var.getter() for var in self.vars.values()}
        blob = pickle.dumps((_STATE_VERSION, values, self._failure, self.internal_state()),
                            protocol=pickle.HIGHEST_PROTOCOL)
        return {_STATE_KEY: base64.b64encode(blob).decode("ascii")}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        version, values, failure, internal = pickle.loads(base64.b64decode(state[_STATE_KEY]))
        if version != _STATE_VERSION:
            raise ValueError(f"FMU state version {version} is not {_STATE_VERSION}")
        by_name = {var.name: var for var in self.vars.values()}
        for name, value in values.items():
            var = by_name.get(name)
            if var is not None and var.setter is not None:
                var.setter(value)
        self._failure = failure
        self.restore_internal_state(internal)

    # ------------------------------------------------------------------ module cache check
    def _check_shadowing(self) -> None:
        """Warn when this FMU runs another build's ``_auvnav_core`` / ``auvnav_slave``.

        All FMUs in one process share one ``sys.modules``: the first FMU loaded provides
        ``_auvnav_core`` and ``auvnav_slave`` for all. Harmless for FMUs of one build (identical
        copies), wrong when builds differ: compare this FMU's copies with the fingerprints taken
        when the modules were loaded (the first FMU's folder may be gone by now).
        """
        if not self.resources or not os.path.isdir(self.resources):
            return
        own = {"auvnav_slave": _fingerprint([os.path.join(self.resources, "auvnav_slave.py")]),
               "_auvnav_core": _fingerprint_tree(os.path.join(self.resources, "_auvnav_core"))}
        for modname, fp in own.items():
            loaded = _LOADED_FINGERPRINTS.get(modname)
            if fp is not None and loaded is not None and fp != loaded[0]:
                self.warn(f"{self.instance_name}: module {modname} was loaded from {loaded[1]} "
                          f"(another FMU) and differs from this FMU's copy in {self.resources}: "
                          f"two different builds share one process, so results may be wrong")



register_fingerprint('auvnav_slave', __file__)
