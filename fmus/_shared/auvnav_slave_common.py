"""What the FMI 2 and FMI 3 slave bases share (bundled into each FMU as ``resources/auvnav_slave_common.py``).

``auvnav_slave.py`` (pythonfmu, FMI 2.0) and ``auvnav_slave3.py`` (pythonfmu3, FMI 3.0) differ only
in their FMI types and calls; the variable-name rule, the allowed variabilities, error
descriptions, the ``_auvnav_core`` path fix-up, the module fingerprints behind the
"two builds in one process" warning and :func:`declare_environment` live here once.
"""

from __future__ import annotations

import hashlib
import keyword
import os
import re
import sys
import traceback

__all__ = ["CAUSALITIES", "SLOTS", "KINDS", "attr_name", "declare_environment", "register_fingerprint"]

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
}

_STATE_KEY = "auvnav_state"
_STATE_VERSION = 1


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


def register_fingerprint(module_name: str, path: str) -> None:
    """Record the fingerprint of a base module as loaded in this process (see _check_shadowing)."""
    fp = _fingerprint([os.path.abspath(path)])
    if fp is not None:
        _LOADED_FINGERPRINTS[module_name] = (fp, os.path.dirname(os.path.abspath(path)))
