"""What the FMI 2 and FMI 3 slave bases share (bundled into each FMU as ``resources/auvnav_slave_common.py``).

``auvnav_slave.py`` (pythonfmu, FMI 2.0) and ``auvnav_slave3.py`` (pythonfmu3, FMI 3.0) differ only
in their FMI types and calls; the slave skeleton (core object from the parameters, published
outputs, FMU state), the variable-name rule, the allowed variabilities, error descriptions, the
``_auvnav_core`` path fix-up, the module fingerprints behind the "two builds in one process"
warning and :func:`declare_environment` live here once.

It also checks, when an FMU loads it, that the packages of the FMU's ``resources/requirements.txt``
(what the FMU imports and does not carry itself: numpy) are importable in the host's Python, so a
host without numpy gets that reason, with the fix, instead of a bare import error from deep inside
the core.
"""

from __future__ import annotations

import base64
import ctypes
import functools
import hashlib
import importlib.util
import keyword
import math
import operator
import os
import pickle
import re
import sys
import traceback
from typing import Any

__all__ = ["CAUSALITIES", "SLOTS", "KINDS", "SlaveBase", "attr_name", "declare_environment",
           "declare_navigation_inputs", "declare_sample_period", "held", "register_fingerprint",
           "SAMPLE_PERIOD", "STEP_TOLERANCE"]

CAUSALITIES = ("parameter", "input", "output")

#: allowed variabilities per (type, causality); the first one is the default
_VARIABILITIES = {
    ("Real", "parameter"): ("fixed", "tunable"),
    ("Real", "input"): ("continuous", "discrete"),
    ("Real", "output"): ("continuous", "discrete"),
    ("Integer", "parameter"): ("fixed", "tunable"),
    ("Integer", "input"): ("discrete",),
    ("Integer", "output"): ("discrete",),
    ("Boolean", "parameter"): ("fixed", "tunable"),
    ("Boolean", "input"): ("discrete",),
    ("Boolean", "output"): ("discrete",),
    ("String", "parameter"): ("fixed", "tunable"),
}

_STATE_KEY = "auvnav_state"
_STATE_VERSION = 2
#: the sonar's ping period of the thesis's runs [s]: the default ``sample_period``
SAMPLE_PERIOD = 0.0225
#: |h - sample_period| [s] a "refuse" slave still takes as one period (hosts that count time in
#: integer nanoseconds hand over h off by about 1e-14 s)
STEP_TOLERANCE = 1e-9
#: the methods pythonfmu's C++ wrappers (FMI 2 and FMI 3) call on a slave instance: an exception
#: escaping one is fmi2Fatal / fmi3Fatal (:func:`_fmi_call`)
FMI_METHODS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
               "terminate", "get_real", "set_real", "get_integer", "set_integer", "get_boolean",
               "set_boolean", "get_string", "set_string", "get_float64", "set_float64", "get_int32",
               "set_int32", "_get_fmu_state", "_set_fmu_state")
#: the mode names of the native glue's messages (fmus/_native/instance.c, an_mode_name)
MODE_NAMES = {"instantiated": "Instantiated", "initialization": "Initialization Mode",
              "stepping": "Step Mode", "terminated": "Terminated", "failed": "failed (after an error)"}


class Refused(RuntimeError):
    """A refused FMI call or parameter: its message is the whole reason, logged as it is (no
    exception type, no source line), word for word the native glue's."""


def _give_back_references(slave) -> None:
    """What pythonfmu's C++ wrapper takes from an instance whose call raised, given back.

    On an exception escaping a call, pythonfmu 0.7.0 (FMI 2) and pythonfmu3 0.3 (FMI 3) release
    their references to the instance, its class and its log queue (``cleanPyObject`` in
    ``handle_py_exception``), keep the pointers, and release them again in fmi2FreeInstance /
    fmi3FreeInstance: one release too many per raising call, which crashes the host within a few
    instances. One reference each per raising call balances the count exactly, so the instance is
    freed with the component (it used to be kept forever: 150 kB per Fatal instance)."""
    for obj in (slave, type(slave), slave.log_queue):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def _fmi_call(method):
    """``method`` as an FMI call of pythonfmu's wrapper: an exception that escapes it (a refusal,
    or anything unexpected) gives the wrapper's references back first (:func:`_give_back_references`),
    once per exception however many wrapped calls it passes through."""
    if getattr(method, "_auvnav_fmi_call", False):
        return method

    @functools.wraps(method)
    def call(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except BaseException as exc:
            _raising(self, exc)
            raise

    call._auvnav_fmi_call = True
    return call


def _raising(slave, exc: BaseException) -> None:
    """``exc`` leaves an FMI call of ``slave``: give the wrapper's references back, once per exception."""
    if getattr(slave, "_in_wrapper", False) and not getattr(exc, "_auvnav_given_back", False):
        _give_back_references(slave)
        try:
            exc._auvnav_given_back = True
        except AttributeError:      # an exception type without a __dict__: counted once per call
            pass
_CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def attr_name(name: str) -> str:
    """Python attribute that holds FMI variable ``name``.

    Every character that is not an ASCII letter, digit or underscore becomes ``_``; a leading digit
    gets a ``_`` prefix and a Python keyword a ``_`` suffix: ``"world[1].kind"`` ->
    ``"world_1__kind"``, ``"x"`` -> ``"x"``, ``"lambda"`` -> ``"lambda_"``.
    """
    attr = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not attr or attr[0].isdigit():
        attr = "_" + attr
    if keyword.iskeyword(attr):
        attr += "_"
    return attr


def _where(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    fs = frames[-1]
    return f" (at {os.path.basename(fs.filename)}:{fs.lineno} in {fs.name})"


def _describe(exc: BaseException) -> str:
    if isinstance(exc, Refused):
        return str(exc)
    return f"{type(exc).__name__}: {exc}{_where(exc)}"

def _fingerprint(files) -> str | None:
    h = hashlib.sha256()
    try:
        for f in sorted(files):
            with open(f, "rb") as fh:
                data = fh.read()
            h.update(f"{os.path.basename(f)}\0{len(data)}\0".encode())
            h.update(data)
    except OSError:
        return None
    return h.hexdigest()


def _fingerprint_tree(folder: str) -> str | None:
    try:
        names = [os.path.join(folder, n) for n in os.listdir(folder) if n.endswith(".py")]
    except OSError:
        return None
    return _fingerprint(names)


#: module name -> (fingerprint, folder) of the copy loaded in this process
_LOADED_FINGERPRINTS: dict[str, tuple[str, str]] = {}


class _CoreCopiesPath:
    """``_auvnav_core.__path__`` that follows ``sys.path``: the ``_auvnav_core`` folder of every
    ``sys.path`` entry that has one (newest FMU first: pythonfmu inserts each instance's
    resources/ at ``sys.path[0]``), then the original folder if it still exists.

    Why: the package is imported once per process, from the first FMU loaded, and a plain
    ``__path__`` keeps pointing there. Hosts that extract each FMU to a temporary folder and delete
    it afterwards (fmpy's ``simulate_fmu``) then break the next FMU's
    ``from _auvnav_core.sonar import ...`` with ModuleNotFoundError (measured).
    """

    def __init__(self, package: str, original):
        self._package = package
        self._original = list(original)

    def _dirs(self) -> list[str]:
        out: list[str] = []
        for entry in sys.path:
            if not isinstance(entry, (str, os.PathLike)):
                continue
            folder = os.path.join(os.fspath(entry) or ".", self._package)
            if folder not in out and os.path.isfile(os.path.join(folder, "__init__.py")):
                out.append(folder)
        out += [d for d in self._original if d not in out and os.path.isdir(d)]
        return out

    def __iter__(self):
        return iter(self._dirs())

    def __len__(self):
        return len(self._dirs())

    def __getitem__(self, index):
        return self._dirs()[index]

    def __contains__(self, item):
        return item in self._dirs()

    def __repr__(self):
        return f"_CoreCopiesPath({self._dirs()!r})"


def _install_core_path(package: str = "_auvnav_core") -> None:
    try:
        mod = __import__(package)
    except ImportError:
        return
    path = getattr(mod, "__path__", None)
    if path is not None and not isinstance(path, _CoreCopiesPath):
        original = list(path)
        if original:
            fp = _fingerprint_tree(original[0])
            if fp is not None:
                _LOADED_FINGERPRINTS[package] = (fp, original[0])
        mod.__path__ = _CoreCopiesPath(package, original)


_install_core_path()


def _requirement_names(path: str) -> list[str]:
    """Module names of the requirements in a requirements.txt (comments and versions dropped)."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError:
        return []
    names = []
    for line in lines:
        line = line.split("#", 1)[0].strip()
        if line:
            names.append(re.split(r"[<>=!~;\[ ]", line, maxsplit=1)[0].strip().replace("-", "_").lower())
    return names


def check_requirements(resources: str | None = None) -> None:
    """ImportError naming every package of ``resources/requirements.txt`` (default: the folder of
    this module, the FMU's resources/) that the running Python cannot import, with the fix; the
    same text goes to stderr, since a host that turned logging off never sees pythonfmu's message."""
    folder = resources or os.path.dirname(os.path.abspath(__file__))
    req = os.path.join(folder, "requirements.txt")
    missing = [n for n in _requirement_names(req) if importlib.util.find_spec(n) is None]
    if missing:
        v = sys.version_info
        msg = (f"auvnav FMU: {', '.join(missing)} {'is' if len(missing) == 1 else 'are'} not installed in the "
               f"Python that runs this FMU ({sys.executable or 'embedded'}, Python {v.major}.{v.minor}.{v.micro}); "
               f"the FMU runs in the host's own Python and needs {req}: install it there with "
               f"`pip install -r requirements.txt` or `pythonfmu deploy -f <this FMU>`")
        print(msg, file=sys.stderr, flush=True)
        raise ImportError(msg)


check_requirements()

#: slots of a world/map description (docs/interfaces.md)
SLOTS = 8
#: primitive kinds of a slot
KINDS = {0: "empty", 1: "line a x + b y + c = 0", 2: "wall segment (a, b)-(c, d)",
         3: "circle centre (a, b) radius c", 4: "rectangle (a, b)-(c, d)"}


def declare_environment(slave, prefix: str, defaults: dict | None = None,
                        what: str = "", slots: int = SLOTS) -> None:
    """Declare the slot parameters ``<prefix>[i].kind`` (Integer 0..4) and ``<prefix>[i].a..d``
    (Real, ft) for i = 1..``slots`` (docs/interfaces.md); starts from ``defaults`` by FMI name
    (missing: 0). ``what`` names the description, e.g. "true world (what the sonar sees)".

    The coefficients are declared in ft: they are coordinates or lengths for kinds 2-4; for a
    line (kind 1) a and b are direction coefficients and c is in ft.
    """
    defaults = defaults or {}
    head = f"{what}: " if what else ""
    kinds = ", ".join(f"{k} {v.split(' ')[0]}" for k, v in KINDS.items())
    for i in range(1, slots + 1):
        p = f"{prefix}[{i}]"
        slave.integer(f"{p}.kind", int(defaults.get(f"{p}.kind", 0)), min=0, max=max(KINDS),
                      description=f"{head}slot {i} primitive kind ({kinds})")
        for f, meaning in (("a", "x1 / cx / line a"), ("b", "y1 / cy / line b"),
                           ("c", "x2 / radius / line c"), ("d", "y2")):
            slave.real(f"{p}.{f}", float(defaults.get(f"{p}.{f}", 0.0)), causality="parameter",
                       unit="ft", description=f"{head}slot {i} coefficient {f} ({meaning})")


def declare_navigation_inputs(slave) -> None:
    """The inputs every navigator (LMS, sliding-mode, EKF) takes: sonar range and bearing,
    velocimeter speed, compass heading (docs/interfaces.md)."""
    slave.real("range", 0.0, causality="input", unit="ft", description="Sonar range; 0 = no return")
    slave.real("bearing", 0.0, causality="input", unit="deg", description="Sonar bearing, body axes")
    slave.real("speed", 0.0, causality="input", unit="ft/s", description="Measured speed (velocimeter)")
    slave.real("heading", 0.0, causality="input", unit="deg", description="Measured heading (compass)")


def declare_sample_period(slave, what: str = "one ping per communication step") -> None:
    """The fixed parameter ``sample_period`` [s] (default the sonar's 0.0225 s ping period) of a
    slave whose behaviour is tied to it (:attr:`SlaveBase.step_rule`); ``what`` says how."""
    rule = getattr(type(slave), "step_rule", None)
    if rule == "refuse":
        how = ("doStep refuses any other communication step size "
               "(canHandleVariableCommunicationStepSize = false)")
    elif rule == "substep":
        how = "a doStep of any size advances whole periods and carries the remainder to the next step"
    else:
        raise ValueError(f"{type(slave).__name__}: declare_sample_period needs step_rule 'refuse' or "
                         f"'substep', got {rule!r}")
    slave.real("sample_period", SAMPLE_PERIOD, causality="parameter", unit="s", min=0.0,
               description=f"Sample period: {what}; {how}; > 0")


class Held:
    """A :attr:`SlaveBase.publish` entry made by :func:`held`."""

    __slots__ = ("path",)

    def __init__(self, path: str):
        self.path = path

    def __repr__(self) -> str:
        return f"held({self.path!r})"


def held(path: str) -> Held:
    """A :attr:`SlaveBase.publish` entry: the core object's attribute ``path``, published only when
    it is not NaN, so the output holds its last value otherwise (the navigators' border point,
    NaN until the first return)."""
    return Held(path)


def register_fingerprint(module_name: str, path: str) -> None:
    """Record the fingerprint of a base module as loaded in this process (see _check_shadowing)."""
    fp = _fingerprint([os.path.abspath(path)])
    if fp is not None:
        _LOADED_FINGERPRINTS[module_name] = (fp, os.path.dirname(os.path.abspath(path)))


class SlaveBase:
    """The behaviour both bases share, mixed in before pythonfmu's Fmi2Slave / pythonfmu3's
    Fmi3Slave: declared variables with metadata, the slave skeleton, error logging that never
    kills the instance, FMU state with hidden state, cached Real access, the module cache check.

    The skeleton: a slave declares its variables in ``__init__``, names its core class in
    :attr:`core_class`, says which output shows which attribute of the core object in
    :attr:`publish` and advances the core object in :meth:`advance`. The base does the rest:

    * :meth:`setup`: ``self.core = self.make_core()``, by default
      ``core_class.from_parameters(self.parameter_values())``, then :meth:`publish_outputs`.
      Lazily, as FMI 2.0 (4.2.4) and FMI 3.0 let a host read outputs in Initialization Mode:
      setting a parameter (or one of :attr:`setup_inputs`) before exitInitializationMode marks
      the core stale, reading any variable while it is stale rebuilds it, and
      exitInitializationMode builds it if it is still stale. So every published output
      (``initial="calculated"``, listed in InitialUnknowns with the parameters and setup inputs
      as its dependencies) shows its initialized value whenever a host may read it. A failing
      setup ends exitInitializationMode with an exception (fmi2Fatal / fmi3Fatal: pythonfmu
      cannot return fmi2Error there), the reason logged with Error status first;
    * :meth:`step`: skip the step if :attr:`hold_on_nan` and a Real input is NaN
      (:meth:`nan_inputs`), else :meth:`advance` and :meth:`publish_outputs`;
    * :attr:`step_rule` with the ``sample_period`` parameter (:func:`declare_sample_period`):
      "refuse" takes only doSteps of one period (any other is refused: logged, then fmi2Fatal /
      fmi3Error), "substep" advances whole periods inside a doStep of any size and carries the
      remainder;
    * :meth:`internal_state` / :meth:`restore_internal_state`: the core object's
      ``get_state()`` / ``set_state(state)``.

    A slave without a core object (a test fixture) overrides :meth:`step` (and :meth:`setup`,
    :meth:`internal_state`, :meth:`restore_internal_state` as needed) instead.

    A version supplies ``_BASE_MODULE`` (its module name), ``_STATUS`` ({"ok", "warning",
    "error"} -> its status enum values) and :meth:`_make_variable`; it may override
    :meth:`_real_attr` (which references a cached Real read may use), :meth:`_after_step` and
    :meth:`_restore_value`.
    """

    _BASE_MODULE = "auvnav_slave"
    _STATUS: dict = {}
    #: the FMI version's call names per declared type, (get, set), and type names, as the native
    #: glue writes them in its messages; where the standard says variables are read from
    _CALLS: dict = {"Real": ("fmi2GetReal", "fmi2SetReal"), "Integer": ("fmi2GetInteger", "fmi2SetInteger"),
                    "Boolean": ("fmi2GetBoolean", "fmi2SetBoolean"), "String": ("fmi2GetString", "fmi2SetString")}
    _TYPE_NAMES: dict = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}
    _READ_FROM = "FMI 2.0 section 4.2.4"

    #: the core class: :meth:`make_core` calls ``core_class.from_parameters(parameter_values())``
    core_class: Any = None
    #: output name -> what it shows of the core object: an attribute name (dotted for a nested
    #: one, ``"model.x"``), :func:`held` of one (not published while NaN), or a function of the core
    #: object; a tuple of output names takes a function that returns a tuple of values
    publish: dict = {}
    #: skip a step whose Real inputs hold a NaN (the core object is not advanced, the outputs hold)
    hold_on_nan = False
    #: what a step with a NaN input holds, for the warning of :meth:`nan_inputs`
    nan_held = "estimate"
    #: inputs that :meth:`make_core` reads (the Smoother fills its window with them): set before
    #: exitInitializationMode they rebuild the core like a parameter, and they are dependencies
    #: of the initial unknowns
    setup_inputs: tuple = ()
    #: how doStep treats the ``sample_period`` parameter (:func:`declare_sample_period`): None (no
    #: such parameter, any step is right), "refuse" (canHandleVariableCommunicationStepSize false:
    #: only steps of one period, the nominal period handed to the core) or "substep" (whole
    #: periods inside any step, the remainder carried to the next)
    step_rule: str | None = None

    def __init_subclass__(cls, **kwargs):
        """Every FMI call a subclass defines becomes a :func:`_fmi_call`."""
        super().__init_subclass__(**kwargs)
        for name in FMI_METHODS:
            fn = cls.__dict__.get(name)
            if callable(fn):
                setattr(cls, name, _fmi_call(fn))

    def _init_common(self) -> None:
        self.meta: dict[str, dict[str, Any]] = {}
        self._real_cache: dict[tuple, tuple] = {}
        self._attr_by_vr: dict[int, str] = {}
        self._failure: str | None = None
        self._nan_check: tuple | None = None
        self.core: Any = None
        #: the start time of fmi2SetupExperiment (pythonfmu3 drops FMI 3's: 0 there)
        self._start_time = 0.0
        #: the mode, as the native glue's: "instantiated", "initialization"
        #: (enterInitializationMode), "stepping" (exitInitializationMode), "terminated", "failed"
        #: (a failed setup or step: :attr:`failed` says why); :data:`MODE_NAMES`
        self._phase = "instantiated"
        #: value reference -> (declared type, causality, variability, FMI name)
        self._vr_info: dict[int, tuple] = {}
        #: called by pythonfmu's C++ wrapper (a host), not by its builder or in-process
        self._in_wrapper = False
        self._inputs_finite = False          # inside a doStep whose Real inputs are all finite
        #: the core must be (re)built before a variable is read: a parameter or setup input changed
        self._stale = False
        self._setup_attrs: frozenset | None = None
        self._setup_error: str | None = None
        self._setup_ok = False               # the core was built since the last change
        self._period: float | None = None
        self._ticks = 0                      # whole periods done ("substep")
        self._t_first: float | None = None   # time of the first doStep
        cls = type(self)
        if cls.step is SlaveBase.step and cls.advance is SlaveBase.advance:
            raise TypeError(f"{cls.__name__} must implement advance(t, h) (or step(t, h))")
        if cls.step_rule not in (None, "refuse", "substep"):
            raise TypeError(f"{cls.__name__}.step_rule must be None, 'refuse' or 'substep', got {cls.step_rule!r}")

    def _describe_from_doc(self) -> None:
        """The model description from the class docstring's first paragraph, if none is set."""
        if self.description is None and getattr(type(self), "description", None) is None:
            doc = (type(self).__doc__ or "").strip()
            if doc:
                self.description = " ".join(doc.split("\n\n")[0].split())

    # ------------------------------------------------------------------ declaring variables
    def real(self, name: str, start: float, *, causality: str, description: str,
             unit: str | None = None, min: float | None = None, max: float | None = None,
             variability: str | None = None) -> str:
        """Declare a Real variable (FMI 3: Float64) held in ``self.<attr_name(name)>`` (set to
        ``start``).

        ``causality``: "parameter" (default variability "fixed", initial "exact"), "input"
        ("continuous") or "output" ("continuous", initial "exact" with the start value).
        ``unit`` is a unit name of ``auvnav build``'s table ("ft", "deg", "1", ...).
        Returns the attribute name.
        """
        return self._declare("Real", float, name, float(start), causality, description,
                             unit, min, max, variability)

    def integer(self, name: str, start: int, *, causality: str = "parameter", description: str,
                min: int | None = None, max: int | None = None) -> str:
        """Declare an Integer variable (FMI 3: Int32; parameter by default; inputs/outputs are discrete)."""
        if isinstance(start, bool) or int(start) != start:
            raise ValueError(f"Integer variable {name!r}: start {start!r} is not an integer")
        return self._declare("Integer", int, name, int(start), causality, description,
                             None, min, max, None)

    def boolean(self, name: str, start: bool, *, causality: str = "parameter",
                description: str) -> str:
        """Declare a Boolean variable (parameter by default; inputs/outputs are discrete)."""
        return self._declare("Boolean", bool, name, bool(start), causality, description,
                             None, None, None, None)

    def string(self, name: str, start: str, *, description: str) -> str:
        """Declare a String parameter (e.g. a file path). fmpy.ssp cannot set Strings; our master
        and libcosim can."""
        return self._declare("String", str, name, str(start), "parameter", description,
                             None, None, None, None)

    def parameter_values(self) -> dict[str, Any]:
        """Current values of all declared parameters, by FMI name (``{"world[1].kind": 4, ...}``)."""
        return {name: getattr(self, m["attr"]) for name, m in self.meta.items()
                if m["causality"] == "parameter"}

    def values(self, causality: str | None = None) -> dict[str, Any]:
        """Current values of the declared variables (of one causality if given), by FMI name."""
        return {name: getattr(self, m["attr"]) for name, m in self.meta.items()
                if causality is None or m["causality"] == causality}

    def _declare(self, type_name, convert, name, start, causality, description,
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
        if causality == "output" and name in self._published_names():
            initial = "calculated"      # set by setup from the parameters: an initial unknown
        setattr(self, attr, start)

        def getter(_attr=attr):
            return getattr(self, _attr)

        def setter(value, _attr=attr, _convert=convert):
            setattr(self, _attr, _convert(value))

        var = self._make_variable(type_name, name, start=start, causality=causality, description=description,
                                  variability=variability, initial=initial, unit=unit,
                                  getter=getter, setter=setter)
        self._attr_by_vr[var.value_reference] = attr
        self._vr_info[var.value_reference] = (type_name, causality, variability, name)
        self.meta[name] = {
            "type": type_name,
            **self._extra_meta(type_name),
            "causality": causality,
            "variability": variability,
            "initial": initial,
            "setup_input": causality == "input" and name in self.setup_inputs,
            "start": start,
            "unit": unit,
            "min": min_,
            "max": max_,
            "description": description,
            "attr": attr,
            "value_reference": var.value_reference,
        }
        return attr

    def _make_variable(self, type_name, name, **kw):
        """Create and register the pythonfmu variable; return it (the version's part)."""
        raise NotImplementedError

    @classmethod
    def _published_names(cls) -> set:
        """The outputs set from the core (``publish``, and ``also_calculated``: outputs a slave
        publishes itself): ``initial="calculated"``, initial unknowns."""
        out = set(getattr(cls, "also_calculated", ()))
        for key in cls.publish:
            out.update(key if isinstance(key, tuple) else (key,))
        return out

    def _extra_meta(self, type_name) -> dict:
        return {}

    # ------------------------------------------------------------------ fast Real access
    # pythonfmu's get/set of Reals look every value reference up, type-check it and call a
    # getter closure per variable. A co-simulation master asks for the same list of references
    # every step, so cache, per list, the attribute names (type-checked once) and read them with
    # one operator.attrgetter / write them with one dict update. Same values, same errors for
    # a reference that is not a Real.
    def _real_attr(self, vr) -> str:
        """The attribute behind a Real value reference; TypeError if it is not a Real (the version's part)."""
        raise NotImplementedError

    def _real_attrs(self, vrs, setting: bool = False) -> tuple:
        key = tuple(vrs)
        attrs = self._real_cache.get(key)
        if attrs is None:
            call = self._CALLS["Real"][1 if setting else 0]
            for vr in key:
                self._check_ref(call, "Real", vr)
            names = [self._real_attr(vr) for vr in key]
            getter = operator.attrgetter(*names) if names else (lambda obj: ())
            attrs = (tuple(names), getter, len(names) == 1, self._set_plan(key))
            self._real_cache[key] = attrs
        return attrs

    # The two calls a master makes every step: guarded inline (no wrapper frame, :func:`_fmi_call`)
    def _get_reals(self, vrs):
        try:
            if self._phase == "instantiated" and len(vrs):
                self._refuse_get(self._CALLS["Real"][0])
            names, getter, single, _ = self._real_attrs(vrs)
            if self._stale:
                self._lazy_setup()
            return [getter(self)] if single else list(getter(self))
        except BaseException as exc:
            _raising(self, exc)
            raise

    def _set_reals(self, vrs, values):
        try:
            names, _, _, plan = self._real_attrs(vrs, True)
            stepping = self._phase == "stepping"
            if not (stepping and plan[0]):
                self._check_set(self._CALLS["Real"][1], plan)
            values = list(map(float, values))
            if not stepping:
                self._note_sets(names, values)
            self.__dict__.update(zip(names, values))
        except BaseException as exc:
            _raising(self, exc)
            raise

    _get_reals._auvnav_fmi_call = _set_reals._auvnav_fmi_call = True

    # ------------------------------------------------------------------ the standard's rules
    # The native glue's rules and messages (fmus/_native/instance.c: an_allowed, an_get, an_set,
    # an_check_refs), word for word: a variable is read from Initialization Mode on, only
    # parameters and inputs are set, a fixed parameter only before exitInitializationMode, an
    # unknown value reference is named.
    def _vr_type(self, vr) -> str | None:
        info = self._vr_info.get(vr)
        return info[0] if info else None

    def _check_ref(self, call: str, type_name: str, vr) -> None:
        if self._vr_type(vr) != type_name:
            self._refuse(f"{self.instance_name}: {call}: valueReference {vr} is not a "
                         f"{self._TYPE_NAMES[type_name]} variable of this FMU")

    def _refuse_get(self, call: str) -> None:
        if not self._in_wrapper:        # pythonfmu's builder reads the start values of a fresh instance
            return
        self._refuse(f"{self.instance_name}: {call} is not allowed in Instantiated: variables are read "
                     f"from Initialization Mode on ({self._READ_FROM})")

    def _set_plan(self, key: tuple) -> tuple:
        """(every variable may be set in Step Mode, ((name, kind), ...)) of a list of value
        references; kind "o" output, "n" independent, "p" fixed / "t" tunable parameter, "i" input."""
        kinds = []
        for vr in key:
            _, causality, variability, name = self._vr_info[vr]
            if causality == "parameter":
                kinds.append((name, "t" if variability == "tunable" else "p"))
            else:
                kinds.append((name, {"input": "i", "output": "o"}.get(causality, "n")))
        return all(k in "it" for _, k in kinds), tuple(kinds)

    def _check_set(self, call: str, plan: tuple) -> None:
        phase = self._phase
        for name, kind in plan[1]:
            if kind in "on":
                self._refuse(f"{self.instance_name}: {call}: {name} is an "
                             f"{'output' if kind == 'o' else 'independent variable'}: only parameters and "
                             f"inputs can be set")
            ok = phase in ("instantiated", "initialization") or (phase == "stepping" and kind in "it")
            if not ok:
                if phase == "failed":
                    self._refuse(f"{self.instance_name}: {call} refused: the instance failed earlier: "
                                 f"{self._reason()}")
                param = kind in "pt"
                self._refuse(f"{self.instance_name}: {call}: {'the fixed parameter' if param else 'the input'} "
                             f"{name} cannot be set in {MODE_NAMES[phase]}"
                             f"{' (only before exitInitializationMode)' if param else ''}")

    def _check_access(self, type_name: str, vrs, setting: bool) -> None:
        """The rules for a get or set of Integer, Boolean or String values."""
        call = self._CALLS[type_name][1 if setting else 0]
        if not setting and self._phase == "instantiated" and len(vrs):
            self._refuse_get(call)
        for vr in vrs:
            self._check_ref(call, type_name, vr)
        if setting:
            self._check_set(call, self._set_plan(tuple(vrs)))

    # ------------------------------------------------------------------ lazy initialization
    def _note_sets(self, attrs, values) -> None:
        """Before exitInitializationMode: a changed parameter or setup input makes the core stale."""
        watched = self._setup_attrs
        if watched is None:
            watched = self._setup_attrs = frozenset(
                m["attr"] for m in self.meta.values()
                if m["causality"] == "parameter" or m.get("setup_input"))
        d = self.__dict__
        for a, v in zip(attrs, values):
            if a in watched and not (d.get(a) == v or (v != v and d.get(a) != d.get(a))):
                self._stale = True
                return

    def _lazy_setup(self) -> None:
        """Rebuild the core for a read before exitInitializationMode. A failure is kept for
        exitInitializationMode to report (the outputs keep their values meanwhile)."""
        self._stale = False
        try:
            self.setup()
            self._setup_error, self._setup_ok = None, True
        except Exception as exc:  # never let it escape a get: that is Fatal in pythonfmu
            self._setup_error, self._setup_ok = _describe(exc), False

    def _mark_other_set(self) -> None:
        if self._phase != "stepping":
            self._stale = True

    # Integer, Boolean and String variables are parameters here: any set before
    # exitInitializationMode marks the core stale; any read while stale rebuilds it.
    def set_integer(self, vrs, values):
        self._check_access("Integer", vrs, True)
        self._mark_other_set()
        return super().set_integer(vrs, values)

    def set_boolean(self, vrs, values):
        self._check_access("Boolean", vrs, True)
        self._mark_other_set()
        return super().set_boolean(vrs, values)

    def set_string(self, vrs, values):
        self._check_access("String", vrs, True)
        self._mark_other_set()
        return super().set_string(vrs, values)

    def get_integer(self, vrs):
        self._check_access("Integer", vrs, False)
        if self._stale:
            self._lazy_setup()
        return super().get_integer(vrs)

    def get_boolean(self, vrs):
        self._check_access("Boolean", vrs, False)
        if self._stale:
            self._lazy_setup()
        return super().get_boolean(vrs)

    def get_string(self, vrs):
        self._check_access("String", vrs, False)
        if self._stale:
            self._lazy_setup()
        return super().get_string(vrs)

    # ------------------------------------------------------------------ NaN inputs
    def nan_inputs(self, t: float) -> bool:
        """True when a Real input is NaN this step. Logs a warning naming the inputs (the first
        ten, then one in a thousand, so a NaN source cannot flood the log); the caller then holds
        its state for the step (the navigators: "estimate held"; :attr:`nan_held` names what)."""
        if self._inputs_finite:                         # doStep found them finite already
            return False
        attrs, get, single = self._nan_check or self._input_check()
        if get is None:
            return False
        d = self.__dict__
        total = get(d) if single else sum(get(d))     # NaN if an input is NaN (or for inf - inf)
        if total == total:
            return False
        bad = [name for name, a in attrs if d[a] != d[a]]
        if not bad:
            return False
        self._nan_warnings = n = getattr(self, "_nan_warnings", 0) + 1
        if n <= 10 or n % 1000 == 0:
            self.warn(f"t = {t:.4f} s: NaN input {', '.join(bad)}; {self.nan_held} held (warning {n})")
        return True

    def _input_check(self) -> tuple:
        attrs = tuple((name, m["attr"]) for name, m in self.meta.items()
                      if m["causality"] == "input" and m["type"] == "Real")
        get = operator.itemgetter(*(a for _, a in attrs)) if attrs else None
        self._nan_check = (attrs, get, len(attrs) == 1)
        return self._nan_check

    def infinite_inputs(self) -> list[tuple[str, float]]:
        """(name, value) of every Real input that is +-inf now (checked by doStep, which refuses
        the step then: see :meth:`do_step`)."""
        attrs, get, single = self._nan_check or self._input_check()
        if get is None:
            return []
        d = self.__dict__
        total = get(d) if single else sum(get(d))
        if total - total == 0.0:                    # finite: no inf (and no NaN) among them
            return []
        return [(name, d[a]) for name, a in attrs if math.isinf(d[a])]

    # ------------------------------------------------------------------ logging
    def info(self, msg: str) -> None:
        """Log ``msg`` with OK status (category logAll)."""
        self.log(str(msg).replace("%", "%%"), self._STATUS["ok"], "logAll")

    def warn(self, msg: str) -> None:
        """Log ``msg`` with Warning status, category logStatusWarning."""
        self.log(str(msg).replace("%", "%%"), self._STATUS["warning"], "logStatusWarning")

    def error(self, msg: str) -> None:
        """Log ``msg`` with Error status, category logStatusError."""
        self.log(str(msg).replace("%", "%%"), self._STATUS["error"], "logStatusError")

    # ------------------------------------------------------------------ the slave skeleton
    def make_core(self) -> Any:
        """The core object for the current parameters: ``core_class.from_parameters(
        self.parameter_values())`` (None without a core class). Override for anything else (a
        file to read, an input's initial value); raise ``ValueError`` naming the parameter for
        out-of-range values."""
        if self.core_class is None:
            return None
        return self.core_class.from_parameters(self.parameter_values())

    def setup(self) -> None:
        """Build the core object from the parameters and publish the outputs. Called lazily (a
        read before exitInitializationMode after a parameter changed) and at
        exitInitializationMode; it starts over from the current parameters every time. The
        parameters are checked first (:meth:`check_parameters`)."""
        self.check_parameters()
        if self.step_rule is not None:
            period = getattr(self, "sample_period", None)
            if period is None:
                raise TypeError(f"{type(self).__name__}: step_rule {self.step_rule!r} needs the sample_period "
                                f"parameter (declare_sample_period)")
            if not (math.isfinite(period) and period > 0.0):
                raise ValueError(f"sample_period must be > 0 s, got {period!r}")
            self._period = float(period)
        self._ticks, self._t_first = 0, None
        self.core = self.make_core()
        self.publish_outputs()

    def check_parameters(self) -> None:
        """Refuse (:class:`Refused`) a Real or Integer parameter outside its declared min/max or
        a NaN one, as the native glue does (an_check_parameters, the same messages)."""
        for name, m in self.meta.items():
            if m["causality"] != "parameter" or m["type"] not in ("Real", "Integer"):
                continue
            value, lo, hi = getattr(self, m["attr"]), m["min"], m["max"]
            if value != value:
                raise Refused(f"parameter {name} is NaN: a number is expected")
            show = (lambda x: repr(float(x))) if m["type"] == "Real" else (lambda x: str(int(x)))
            if lo is not None and value < lo:
                raise Refused(f"parameter {name} = {show(value)} is below its minimum {show(lo)} "
                              f"(modelDescription.xml)")
            if hi is not None and value > hi:
                raise Refused(f"parameter {name} = {show(value)} is above its maximum {show(hi)} "
                              f"(modelDescription.xml)")

    def advance(self, t: float, h: float) -> None:
        """Advance the core object from ``t`` to ``t + h`` (the slave's part)."""
        raise NotImplementedError(f"{type(self).__name__} must implement advance(t, h)")

    def step(self, t: float, h: float) -> bool | None:
        """Advance from ``t`` to ``t + h`` and set the outputs (return ``False`` to discard)."""
        if self.hold_on_nan and self.nan_inputs(t):
            return None
        self.advance(t, h)
        self._publish(self.core)
        return None

    def publish_outputs(self) -> None:
        """Set the outputs from the core object as :attr:`publish` says (nothing without one)."""
        if self.core is not None:
            self._publish(self.core)

    def _publish(self, core) -> None:
        """Compile :attr:`publish` (:meth:`_compile_publish`), then publish; the compiled function
        takes this method's place on the instance."""
        self._compile_publish()(core)

    def _compile_publish(self):
        """:attr:`publish` as one generated function of the core object that sets the output
        attributes, once per instance: as fast as hand-written assignments (it runs every step).
        Every name must be a declared output; each value is converted to the output's declared
        type."""
        cls = type(self).__name__
        outputs = {n: m for n, m in self.meta.items() if m["causality"] == "output"}

        def target(name):
            m = outputs.get(name)
            if m is None:
                raise ValueError(f"{cls}.publish names {name!r}, which is not a declared output "
                                 f"(outputs: {', '.join(outputs) or 'none'})")
            return repr(m["attr"]), _CONVERT[m["type"]].__name__

        def path(text):
            parts = text.split(".") if isinstance(text, str) else []
            if not parts or not all(p.isidentifier() and not keyword.iskeyword(p) for p in parts):
                raise ValueError(f"{cls}.publish: {text!r} is not an attribute name of the core object")
            return "core." + text

        lines, names = [], {}
        for i, (key, what) in enumerate(self.publish.items()):
            keys = key if isinstance(key, tuple) else (key,)
            targets = [target(k) for k in keys]
            if isinstance(key, tuple) and not callable(what):
                raise ValueError(f"{cls}.publish[{key!r}]: several outputs need a function that returns "
                                 f"their values, got {what!r}")
            if isinstance(what, Held):
                (attr, conv), = targets
                lines += [f"v = {path(what.path)}", f"if v == v: d[{attr}] = {conv}(v)"]
            elif isinstance(what, str):
                (attr, conv), = targets
                lines.append(f"d[{attr}] = {conv}({path(what)})")
            elif callable(what):
                names[f"_f{i}"] = what
                if isinstance(key, tuple):
                    values = [f"v{i}_{j}" for j in range(len(keys))]
                    lines.append(f"{', '.join(values)}, = _f{i}(core)")
                    lines += [f"d[{attr}] = {conv}({v})" for (attr, conv), v in zip(targets, values)]
                else:
                    (attr, conv), = targets
                    lines.append(f"d[{attr}] = {conv}(_f{i}(core))")
            else:
                raise ValueError(f"{cls}.publish[{key!r}]: expected an attribute name, held(name) or a "
                                 f"function of the core object, got {what!r}")
        # the instance's attributes and the converters as defaults: local names, the fastest lookup
        source = ("def publish(core, d=_d, float=float, int=int, bool=bool, str=str):\n"
                  + "".join(f"    {line}\n" for line in lines or ["pass"]))
        namespace = {**names, "_d": self.__dict__}
        exec(compile(source, f"<{cls}.publish>", "exec"), namespace)
        self._publish = namespace["publish"]
        return self._publish

    def internal_state(self) -> Any:
        """Hidden state for the FMU state, picklable: the core object's ``get_state()`` (None
        before setup)."""
        return None if self.core is None else self.core.get_state()

    def restore_internal_state(self, state: Any) -> None:
        """Restore what :meth:`internal_state` returned (a fresh unpickled copy); builds the core
        object first if this instance has none yet (a state restored before initialization)."""
        if state is None:
            return
        if self.core is None:
            self.core = self.make_core()
        self.core.set_state(state)

    @property
    def failed(self) -> str | None:
        """The logged failure message once setup or a step failed, else ``None``."""
        return self._failure

    # ------------------------------------------------------------------ FMI calls
    # The native glue's state machine (fmus/_native/instance.c), its messages word for word. What
    # pythonfmu lets Python return: an exception out of any call is fmi2Fatal / fmi3Fatal (the
    # wrapper's only non-OK status outside doStep); doStep returning False is fmi2Discard /
    # fmi3Discard, and in FMI 3 a returned Fmi3StepResult gives its status (fmi3Error).
    def _refuse(self, message: str):
        """Log ``message`` with Error status and end the current FMI call with it (:class:`Refused`:
        pythonfmu makes it fmi2Fatal / fmi3Fatal; the instance stays usable for the calls the
        standard still allows, and is freed with the component)."""
        self.error(message)
        raise Refused(message)

    def _reason(self) -> str:
        """Why the instance failed, without the instance name (as the native glue's ``failure``)."""
        prefix = f"{self.instance_name}: "
        failure = self._failure or ""
        return failure[len(prefix):] if failure.startswith(prefix) else failure

    def _not_allowed(self, call: str) -> str:
        if self._phase == "failed":
            return f"{self.instance_name}: {call} refused: the instance failed earlier: {self._reason()}"
        return f"{self.instance_name}: {call} is not allowed in {MODE_NAMES[self._phase]}"

    def _fail(self, message: str) -> None:
        """The instance failed (a setup or a step): sticky until fmi2Reset or an earlier FMU state."""
        self._failure = message
        self._phase = "failed"
        self.error(message)

    def setup_experiment(self, start_time=0.0, *args, **kwargs):
        """fmi2SetupExperiment: keep the start time (the Smoother's pre-filled samples count at it).
        pythonfmu3 0.3 never calls this (its fmi3EnterInitializationMode drops startTime)."""
        if self._phase != "instantiated":
            self._refuse(self._not_allowed("fmi2SetupExperiment"))
        self._start_time = float(start_time)
        return super().setup_experiment(start_time, *args, **kwargs)

    def enter_initialization_mode(self):
        if self._phase != "instantiated":
            self._refuse(self._not_allowed("EnterInitializationMode"))
        self._phase = "initialization"
        self._stale = True          # the first read in Initialization Mode builds the core

    def exit_initialization_mode(self):
        if self._phase != "initialization":
            self._refuse(self._not_allowed("ExitInitializationMode"))
        if self._stale or not self._setup_ok:
            self._lazy_setup()
        if self._setup_error is not None:
            self._fail(f"{self.instance_name}: setup failed at exitInitializationMode: {self._setup_error}")
            raise Refused(self._failure)
        self._phase = "stepping"

    def terminate(self):
        if self._phase not in ("stepping", "failed", "terminated"):
            self._refuse(self._not_allowed("Terminate"))
        self._phase = "terminated"
        return super().terminate()

    def _refuse_step(self, message: str):
        """What a doStep refused by the step rule returns, the reason logged and the instance
        failed (the version's part: FMI 2 raises, fmi2Fatal; FMI 3 returns Error)."""
        raise Refused(message)

    def _step_refused(self, message: str):
        """What a doStep refused in the wrong mode or with a bad step returns, the reason logged
        (the version's part: FMI 2 False, fmi2Discard, the closest pythonfmu gives; FMI 3
        fmi3Error, as the native glue)."""
        return False

    def do_step(self, current_time: float, step_size: float):
        """The step, after the native glue's checks in its order: the mode (Step Mode only), the
        step (finite, > 0) and the inputs (finite: an infinite Real input refuses the step with
        Discard, the reason logged, and leaves the state as it was, so a later step with finite
        inputs goes on from it; a NaN input is the slave's to hold, :attr:`hold_on_nan`)."""
        try:
            return self._do_step(current_time, step_size)
        except BaseException as exc:
            _raising(self, exc)
            raise

    do_step._auvnav_fmi_call = True

    def _do_step(self, current_time: float, step_size: float):
        if self._phase != "stepping":
            message = self._not_allowed("DoStep")
            self.error(message)
            return self._step_refused(message)
        if not (0.0 < step_size < math.inf and current_time - current_time == 0.0):
            message = (f"{self.instance_name}: DoStep at t = {float(current_time)!r} with step "
                       f"{float(step_size)!r} refused: the communication step must be a finite number > 0 "
                       f"and the time finite")
            self.error(message)
            return self._step_refused(message)
        attrs, get, single = self._nan_check or self._input_check()
        total = 0.0 if get is None else (get(self.__dict__) if single else sum(get(self.__dict__)))
        finite = total - total == 0.0
        infinite = [] if finite else self.infinite_inputs()
        if infinite:
            t = repr(float(current_time))
            self.error(f"{self.instance_name}: DoStep at t = {t} refused: infinite input "
                       f"{', '.join(f'{n} = {v!r}' for n, v in infinite)} (a finite number is expected); "
                       f"the state stays as it was at t = {t}")
            return False
        self._inputs_finite = finite
        try:
            return self._step_by_rule(current_time, step_size)
        finally:
            self._inputs_finite = False

    def _step_by_rule(self, current_time: float, step_size: float):
        rule = self.step_rule
        if rule is not None and self._period is None:      # a state saved before any setup
            self._period = float(self.sample_period)
        if rule == "refuse":
            period = self._period
            if abs(step_size - period) > STEP_TOLERANCE:
                self._fail(
                    f"{self.instance_name}: doStep at t={current_time:.9g} with communication step "
                    f"{step_size:.9g} s refused: {type(self).__name__} takes one sample every "
                    f"sample_period = {period:.9g} s (canHandleVariableCommunicationStepSize = false); "
                    f"step the system at {period:.9g} s, or set sample_period to the step")
                return self._refuse_step(self._failure)
            ok = self._run_step(current_time, period, current_time, step_size)
        elif rule == "substep":
            period = self._period
            if self._t_first is None:
                self._t_first = current_time
            target = math.floor((current_time + step_size - self._t_first) / period + 1e-6)
            ok = True
            while ok and self._ticks < target:
                tick = self._t_first + self._ticks * period
                ok = self._run_step(tick, period, current_time, step_size)
                self._ticks += 1
        else:
            ok = self._run_step(current_time, step_size, current_time, step_size)
        if ok:
            self._after_step(current_time, step_size)
        return ok

    def _run_step(self, t: float, h: float, t_call: float, h_call: float) -> bool:
        """:meth:`step` from t to t + h inside the doStep (t_call, h_call); False if it failed."""
        try:
            result = self.step(t, h)
        except Exception as exc:
            where = f"t={t_call:.9g} (h={h_call:.9g})" if (t, h) == (t_call, h_call) else \
                f"t={t:.9g} (period {h:.9g} inside the doStep at t={t_call:.9g}, h={h_call:.9g})"
            self._fail(f"{self.instance_name}: step failed at {where}: {_describe(exc)}")
            return False
        return result is not False

    def _after_step(self, t: float, h: float) -> None:
        pass

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self) -> dict[str, Any]:
        values = {var.name: var.getter() for var in self.vars.values()}
        clock = (self._period, self._ticks, self._t_first)
        blob = pickle.dumps((_STATE_VERSION, values, self._failure, self.internal_state(), clock, self._phase),
                            protocol=pickle.HIGHEST_PROTOCOL)
        return {_STATE_KEY: base64.b64encode(blob).decode("ascii")}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        version, values, failure, internal, *rest = pickle.loads(base64.b64decode(state[_STATE_KEY]))
        if version not in (1, _STATE_VERSION):
            raise ValueError(f"FMU state version {version} is not {_STATE_VERSION}")
        if rest:
            self._period, self._ticks, self._t_first = rest[0]
        self._phase = rest[1] if len(rest) > 1 else ("failed" if failure else "stepping")
        by_name = {var.name: var for var in self.vars.values()}
        for name, value in values.items():
            if self._restore_value(name, value):
                continue
            var = by_name.get(name)
            if var is not None and var.setter is not None:
                var.setter(value)
        self._failure = failure
        self.restore_internal_state(internal)

    def _restore_value(self, name: str, value) -> bool:
        """Restore a variable the ordinary setters do not cover; True if handled."""
        return False

    # ------------------------------------------------------------------ module cache check
    def _check_shadowing(self) -> None:
        """Warn when this FMU runs another build's ``_auvnav_core`` / base module.

        All FMUs in one process share one ``sys.modules``: the first FMU loaded provides
        ``_auvnav_core`` and the base module for all. Harmless for FMUs of one build (identical
        copies), wrong when builds differ: compare this FMU's copies with the fingerprints taken
        when the modules were loaded (the first FMU's folder may be gone by now).
        """
        if not self.resources or not os.path.isdir(self.resources):
            return
        base = self._BASE_MODULE
        own = {base: _fingerprint([os.path.join(self.resources, f"{base}.py")]),
               "_auvnav_core": _fingerprint_tree(os.path.join(self.resources, "_auvnav_core"))}
        for modname, fp in own.items():
            loaded = _LOADED_FINGERPRINTS.get(modname)
            if fp is not None and loaded is not None and fp != loaded[0]:
                self.warn(f"{self.instance_name}: module {modname} was loaded from {loaded[1]} "
                          f"(another FMU) and differs from this FMU's copy in {self.resources}: "
                          f"two different builds share one process, so results may be wrong")


for _name in FMI_METHODS:
    if callable(SlaveBase.__dict__.get(_name)):
        setattr(SlaveBase, _name, _fmi_call(SlaveBase.__dict__[_name]))
del _name
