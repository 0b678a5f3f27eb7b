"""FMI 3.0 base class of the auvnav slaves (pythonfmu3): the declaration API of ``auvnav_slave.py``.

``auvnav build --fmi-version 3`` builds the SAME slave scripts ``fmus/<Model>/auvnav_<model>.py``
with pythonfmu3. It stages each script as ``auvnav_<model>_fmi3.py`` (a module name of its own, so
an FMI 2 and an FMI 3 build of one model can run in one process without the ``sys.modules``
clash) and rewrites exactly two things in that staged copy (:func:`auvnav.cosim.build.fmi3_script`):

* ``from auvnav_slave import ...`` -> ``from auvnav_slave3 import ...; from auvnav_slave3 import
  Fmi3Slave`` (same line, so line numbers in tracebacks stay those of the source), and
* ``class X(AuvnavSlave):`` -> ``class X(AuvnavSlave, Fmi3Slave):`` (pythonfmu3's builder and its
  C++ loader find the slave class with a regex that needs ``Fmi3Slave`` written in the class line;
  the MRO is unchanged since AuvnavSlave already derives from Fmi3Slave).

This module is bundled as ``resources/auvnav_slave3.py``. It offers what ``auvnav_slave.py``
offers (:meth:`AuvnavSlave.real` / ``integer`` / ``boolean``, ``parameter_values``, ``values``,
``meta``, ``setup``/``step``/``internal_state``/``restore_internal_state``, ``info``/``warn``/
``error``, ``failed``, :func:`attr_name`, :func:`declare_environment`) with the same behaviour, in
FMI 3.0 terms:

* Real -> ``Float64``, Integer -> ``Int32``, Boolean -> ``Boolean``; ``meta[name]["type"]`` keeps
  the declaration type (Real/Integer/Boolean), ``meta[name]["fmi_type"]`` has the FMI 3 one.
* A ``time`` variable (causality independent, Float64, unit s) is registered first: fmpy refuses
  an FMI 3 FMU without exactly one independent variable (FMI-NOTES). It is held in
  ``self._fmi3_time`` (the attribute ``time`` stays free for slaves).
* A failing :meth:`setup` or :meth:`step` is logged with fmi3Error status and makes every
  ``fmi3DoStep`` return fmi3Discard (pythonfmu3 maps ``do_step`` returning False to Discard),
  sticky and part of the FMU state, as in FMI 2.
* FMU state (``--handle-state --serialize-state``): the same pickled snapshot
  ``{"auvnav_state": base64(pickle(...))}``; pythonfmu3 serializes it with ``json`` too. The
  ``time`` variable is part of the snapshot.
* Fast ``get_float64``/``set_float64`` for the lists of references a master asks every step.
"""

from __future__ import annotations

import base64
import operator
import os
import pickle
import sys
from abc import abstractmethod
from typing import Any

from pythonfmu3 import Boolean, Fmi3Slave, Float64, Int32
from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability

__all__ = ["AuvnavSlave", "Fmi3Slave", "attr_name", "declare_environment", "CAUSALITIES", "SLOTS",
           "KINDS"]

from auvnav_slave_common import (  # noqa: F401  (re-exported for the slaves)
    CAUSALITIES, KINDS, SLOTS, _STATE_KEY, _STATE_VERSION, _VARIABILITIES, _LOADED_FINGERPRINTS,
    _describe, _fingerprint, _fingerprint_tree, attr_name, declare_environment, register_fingerprint,
)

_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
TIME_ATTR = "_fmi3_time"

class AuvnavSlave(Fmi3Slave):
    """FMI 3.0 twin of ``auvnav_slave.AuvnavSlave`` (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.meta: dict[str, dict[str, Any]] = {}
        self._real_cache: dict[tuple, tuple] = {}
        self._attr_by_vr: dict[int, str] = {}
        self._failure: str | None = None
        cls_description = getattr(type(self), "description", None)
        if cls_description is not None and self.description is None:
            self.description = cls_description
        if self.description is None:
            doc = (type(self).__doc__ or "").strip()
            if doc:
                self.description = " ".join(doc.split("\n\n")[0].split())
        for key in ("author", "license", "version", "copyright"):
            value = getattr(type(self), key, None)
            if isinstance(value, str) and getattr(self, key, None) is None:
                setattr(self, key, value)
        setattr(self, TIME_ATTR, 0.0)
        self.register_variable(Float64(
            "time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous,
            description="Simulation time", unit="s",
            getter=lambda: getattr(self, TIME_ATTR), setter=None))
        self._check_shadowing()

    # ------------------------------------------------------------------ declaring variables
    def real(self, name: str, start: float, *, causality: str, description: str,
             unit: str | None = None, min: float | None = None, max: float | None = None,
             variability: str | None = None) -> str:
        """Declare a Real (FMI 3 Float64) variable held in ``self.<attr_name(name)>``."""
        return self._declare("Real", float, name, float(start), causality, description,
                             unit, min, max, variability)

    def integer(self, name: str, start: int, *, causality: str = "parameter", description: str,
                min: int | None = None, max: int | None = None) -> str:
        """Declare an Integer (FMI 3 Int32) variable (parameter by default)."""
        if isinstance(start, bool) or int(start) != start:
            raise ValueError(f"Integer variable {name!r}: start {start!r} is not an integer")
        return self._declare("Integer", int, name, int(start), causality, description,
                             None, min, max, None)

    def boolean(self, name: str, start: bool, *, causality: str = "parameter",
                description: str) -> str:
        """Declare a Boolean variable (parameter by default)."""
        return self._declare("Boolean", bool, name, bool(start), causality, description,
                             None, None, None, None)

    def parameter_values(self) -> dict[str, Any]:
        """Current values of all declared parameters, by FMI name."""
        return {name: getattr(self, m["attr"]) for name, m in self.meta.items()
                if m["causality"] == "parameter"}

    def values(self, causality: str | None = None) -> dict[str, Any]:
        """Current values of the declared variables (of one causality if given), by FMI name."""
        return {name: getattr(self, m["attr"]) for name, m in self.meta.items()
                if causality is None or m["causality"] == causality}

    def _declare(self, type_name, convert, name, start, causality, description,
                 unit, min_, max_, variability):
        if name in self.meta or name == "time":
            raise ValueError(f"variable {name!r} declared twice"
                             + (" (FMI 3 reserves 'time' for the independent variable)"
                                if name == "time" else ""))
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

        kwargs = dict(
            start=start,
            causality=Fmi3Causality[causality],
            description=description,
            variability=Fmi3Variability[variability],
            initial=None if initial is None else Fmi3Initial[initial],
            getter=getter,
            setter=setter,
        )
        if type_name == "Real":
            var = Float64(name, unit=unit, **kwargs)
        elif type_name == "Integer":
            var = Int32(name, **kwargs)
        else:
            var = Boolean(name, **kwargs)
        self.register_variable(var, nested=False)
        self._attr_by_vr[var.value_reference] = attr
        self.meta[name] = {
            "type": type_name,
            "fmi_type": _FMI3_TYPES[type_name],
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

    # ------------------------------------------------------------------ fast Float64 access
    def _real_attrs(self, vrs) -> tuple:
        key = tuple(vrs)
        attrs = self._real_cache.get(key)
        if attrs is None:
            names = []
            for vr in key:
                var = self.vars.get(vr)
                if not isinstance(var, Float64) or vr not in self._attr_by_vr and \
                        var.name != "time":
                    raise TypeError(f"Variable with valueReference={vr} is not of type Float64!")
                names.append(self._attr_by_vr.get(vr, TIME_ATTR))
            getter = operator.attrgetter(*names) if names else (lambda obj: ())
            attrs = (tuple(names), getter, len(names) == 1)
            self._real_cache[key] = attrs
        return attrs

    def get_float64(self, vrs):
        names, getter, single = self._real_attrs(vrs)
        return [getter(self)] if single else list(getter(self))

    def set_float64(self, vrs, values):
        names, _, _ = self._real_attrs(vrs)
        if TIME_ATTR in names:
            raise TypeError("the independent variable 'time' cannot be set")
        self.__dict__.update(zip(names, map(float, values)))

    # ------------------------------------------------------------------ logging
    def info(self, msg: str) -> None:
        """Log ``msg`` with fmi3OK status (category logAll)."""
        self.log(str(msg).replace("%", "%%"), Fmi3Status.ok, "logAll")

    def warn(self, msg: str) -> None:
        """Log ``msg`` with fmi3Warning status, category logStatusWarning."""
        self.log(str(msg).replace("%", "%%"), Fmi3Status.warning, "logStatusWarning")

    def error(self, msg: str) -> None:
        """Log ``msg`` with fmi3Error status, category logStatusError."""
        self.log(str(msg).replace("%", "%%"), Fmi3Status.error, "logStatusError")

    # ------------------------------------------------------------------ subclass hooks
    def setup(self) -> None:
        """Build the core objects from the parameters (called at exitInitializationMode)."""

    @abstractmethod
    def step(self, t: float, h: float) -> bool | None:
        """Advance from ``t`` to ``t + h`` and set the outputs (return ``False`` to discard)."""

    def internal_state(self) -> Any:
        """Hidden state (core objects, RNG state, buffers) for fmi3GetFMUState; must be picklable."""
        return None

    def restore_internal_state(self, obj: Any) -> None:
        """Restore what :meth:`internal_state` returned (a fresh unpickled copy)."""

    @property
    def failed(self) -> str | None:
        """The logged failure message once setup or a step failed, else ``None``."""
        return self._failure

    # ------------------------------------------------------------------ FMI calls
    def enter_initialization_mode(self):
        setattr(self, TIME_ATTR, 0.0)

    def exit_initialization_mode(self):
        try:
            self.setup()
        except Exception as exc:  # never let it escape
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
        setattr(self, TIME_ATTR, current_time + step_size)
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
            if name == "time":
                setattr(self, TIME_ATTR, float(value))
                continue
            var = by_name.get(name)
            if var is not None and var.setter is not None:
                var.setter(value)
        self._failure = failure
        self.restore_internal_state(internal)

    # ------------------------------------------------------------------ module cache check
    def _check_shadowing(self) -> None:
        """Warn when this FMU runs another build's ``_auvnav_core`` / ``auvnav_slave3``
        (see auvnav_slave.AuvnavSlave._check_shadowing)."""
        if not self.resources or not os.path.isdir(self.resources):
            return
        own = {"auvnav_slave3": _fingerprint([os.path.join(self.resources, "auvnav_slave3.py")]),
               "_auvnav_core": _fingerprint_tree(os.path.join(self.resources, "_auvnav_core"))}
        for modname, fp in own.items():
            loaded = _LOADED_FINGERPRINTS.get(modname)
            if fp is not None and loaded is not None and fp != loaded[0]:
                self.warn(f"{self.instance_name}: module {modname} was loaded from {loaded[1]} "
                          f"(another FMU) and differs from this FMU's copy in {self.resources}: "
                          f"two different builds share one process, so results may be wrong")



register_fingerprint('auvnav_slave3', __file__)
