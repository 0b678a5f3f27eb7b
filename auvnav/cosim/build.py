"""Build the auvnav FMUs: ``fmus/<Model>/auvnav_<model>.py`` -> ``<out_dir>/<Model>.fmu``.

Each FMU's ``resources/`` holds the slave script, ``auvnav_slave.py`` (the base class from
``fmus/_shared``) and a copy of the core package ``auvnav/``
(its top-level ``*.py`` except ``cli.py`` and ``__main__.py``; subpackages such as ``cosim``, ``viz`` and ``commands`` are never bundled) named ``_auvnav_core``,
so an FMU never imports the checkout or an installed ``auvnav`` at run time.

Per-FMU resource files: every file of ``fmus/<Model>/resources/`` (top level; sub-folders are
copied whole) is bundled into that FMU's ``resources/`` under its own name, where the slave finds it
at ``os.path.join(self.resources, name)`` (e.g. the Playback FMU's default ping log). Nothing else
of ``fmus/<Model>/`` is bundled. A resource may not be named like the script, ``auvnav_slave.py``,
``_auvnav_core`` or ``pythonfmu`` (BuildError).

pythonfmu runs in ONE subprocess for all FMUs (:mod:`auvnav.cosim._build_worker`), never in the
calling process: a process that imported a slave module would run that copy in every FMU of the
same module name afterwards (``sys.modules`` clash). The model description that pythonfmu writes
is then completed (units, min/max, DefaultExperiment, ModelStructure dependencies, description)
and every FMU zip is rewritten deterministically (sorted entries, fixed timestamps).

FMI 3.0 (``fmi_version=3``, ``auvnav build --fmi-version 3``): the same slave scripts and core are
built with pythonfmu3. Each FMU stages ``fmus/_shared/auvnav_slave3.py`` (the FMI 3 twin of the
base class, same declaration API) and a copy of the script named ``auvnav_<model>_fmi3.py`` whose
base-class import and class line are rewritten by :func:`fmi3_script` (see the docstring of
auvnav_slave3.py for why both). The completed model description follows the FMI 3.0 schema
(``<Float64>``/``<Int32>`` variables, ``<Output dependencies="">`` in ModelStructure). FMI 3 FMUs
go to their own folder, by convention ``<build>/fmi3/`` (:func:`fmu_dir`, :data:`FMI3_SUBDIR`),
since they have the same file names as the FMI 2 ones; a build folder's ``.auvnav-build.json``
records the FMI version it holds.

Functions: :func:`build_fmus`, :func:`ensure_fmus`, :func:`validate_fmus`,
:func:`fmu_sources_digest`, :func:`discover_slaves`, :func:`core_files`,
:func:`complete_model_description`, :func:`fmi3_script`, :func:`fmu_dir`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Iterable, Mapping

from .locks import locked_build_folder
from .paths import CORE_DIR, DEFAULT_BUILD_DIR, FMUS_DIR

__all__ = [
    "BuildError", "UNITS", "DEFAULT_EXPERIMENT", "BUILD_INFO", "build_fmus", "ensure_fmus",
    "validate_fmus", "fmu_sources_digest", "discover_slaves", "core_files",
    "complete_model_description", "fmi3_script", "fmu_dir", "FMI_VERSIONS", "FMI3_SUBDIR",
]

#: file in out_dir recording the sources digest and the FMUs built from it
BUILD_INFO = ".auvnav-build.json"
#: written when the slave sets no DefaultExperiment (72 s run, 0.0225 s sonar step)
DEFAULT_EXPERIMENT = {"startTime": "0", "stopTime": "72", "stepSize": "0.0225"}
#: core files that are not bundled into FMUs
CORE_EXCLUDE = frozenset({"cli.py", "__main__.py"})
SHARED_DIR_NAME = "_shared"
BASE_MODULE = "auvnav_slave.py"
BASE_MODULE3 = "auvnav_slave3.py"
#: what the two bases share, bundled beside either
COMMON_MODULE = "auvnav_slave_common.py"
FMI_VERSIONS = (2, 3)
#: sub-folder of a build folder that holds the FMI 3.0 FMUs
FMI3_SUBDIR = "fmi3"
CORE_PACKAGE = "_auvnav_core"
#: folder of fmus/<Model>/ whose entries are bundled into the FMU's resources/ (module docstring)
RESOURCES_DIR_NAME = "resources"
WORKER = Path(__file__).with_name("_build_worker.py")

_DEG = math.pi / 180.0
_RPM = 2.0 * math.pi / 60.0
#: unit name -> BaseUnit attributes (SI exponents and factor); "1" is dimensionless by declaration
UNITS: dict[str, dict[str, float]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "ft": {"m": 1, "factor": 0.3048},
    "ft/s": {"m": 1, "s": -1, "factor": 0.3048},
    "ft/s2": {"m": 1, "s": -2, "factor": 0.3048},
    "deg": {"rad": 1, "factor": _DEG},
    "deg/s": {"rad": 1, "s": -1, "factor": _DEG},
    "deg/s2": {"rad": 1, "s": -2, "factor": _DEG},
    "rpm": {"rad": 1, "s": -1, "factor": _RPM},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    # b1 of the vehicle: acceleration per shaft speed, (m/s2)/(rad/s) = m s-1 rad-1
    "ft/s2/rpm": {"m": 1, "s": -1, "rad": -1, "factor": 0.3048 / _RPM},
}
_BASE_UNIT_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
# fmiModelDescription children in FMI 2.0 schema order
_ROOT_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions",
               "LogCategories", "DefaultExperiment", "VendorAnnotations", "ModelVariables",
               "ModelStructure")
# fmiModelDescription children in FMI 3.0 schema order
_ROOT_ORDER3 = ("ModelExchange", "CoSimulation", "ScheduledExecution", "UnitDefinitions",
                "TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables",
                "ModelStructure")
_FMI3_REAL = ("Float64", "Float32")
_FMI3_INT = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def fmu_dir(build_dir: Path | str = DEFAULT_BUILD_DIR, fmi_version: int = 2) -> Path:
    """The folder of a build's FMUs of one FMI version: ``build_dir`` for 2,
    ``build_dir/fmi3`` for 3."""
    _check_version(fmi_version)
    return Path(build_dir) / FMI3_SUBDIR if fmi_version == 3 else Path(build_dir)


def _check_version(fmi_version) -> None:
    if fmi_version not in FMI_VERSIONS:
        raise BuildError(f"FMI version must be 2 or 3, got {fmi_version!r}")


class BuildError(RuntimeError):
    """An FMU could not be built; the message names the FMU and quotes the build's stderr."""


# --------------------------------------------------------------------------- sources
def discover_slaves(fmus_dir: Path | str | None = None,
                    names: Iterable[str] | None = None) -> dict[str, Path]:
    """Slave scripts ``<fmus_dir>/<Model>/auvnav_*.py`` by model folder name (sorted).

    Folders starting with ``_`` (``_shared``) are not FMUs. ``names`` restricts the result; an
    unknown name, a folder with two scripts or two scripts of one module name raise BuildError.
    """
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    found: dict[str, Path] = {}
    for folder in sorted(p for p in fmus_dir.iterdir() if p.is_dir()) if fmus_dir.is_dir() else []:
        if folder.name.startswith(("_", ".")):
            continue
        scripts = sorted(folder.glob("auvnav_*.py"))
        if len(scripts) > 1:
            raise BuildError(f"FMU {folder.name}: more than one slave script: "
                             f"{', '.join(s.name for s in scripts)}")
        if scripts:
            found[folder.name] = scripts[0]
    stems: dict[str, str] = {}
    for name, script in found.items():
        if script.name == BASE_MODULE:
            raise BuildError(f"FMU {name}: the script may not be named {BASE_MODULE}")
        if script.stem in stems:
            raise BuildError(f"FMUs {stems[script.stem]} and {name} both have a script named "
                             f"{script.name}: module names must be unique (sys.modules clash)")
        stems[script.stem] = name
    if names is not None:
        names = list(names)
        unknown = [n for n in names if n not in found]
        if unknown:
            raise BuildError(f"no slave script fmus/<name>/auvnav_*.py for: {', '.join(unknown)} "
                             f"(known: {', '.join(found) or 'none'})")
        found = {n: found[n] for n in sorted(set(names))}
    return found


def core_files(core_dir: Path | str | None = None) -> list[Path]:
    """The core ``*.py`` files bundled as ``_auvnav_core`` (top level of ``auvnav/`` minus
    cli.py, __main__.py), sorted."""
    core_dir = Path(core_dir) if core_dir is not None else CORE_DIR
    return sorted(p for p in core_dir.glob("*.py") if p.name not in CORE_EXCLUDE)


_ABS_IMPORT = re.compile(r"^\s*(from\s+auvnav(\.|\s)|import\s+auvnav\b)", re.MULTILINE)


def _check_core(files: list[Path]) -> None:
    for f in files:
        m = _ABS_IMPORT.search(f.read_text(encoding="utf-8"))
        if m:
            line = f.read_text(encoding="utf-8")[: m.start()].count("\n") + 1
            raise BuildError(f"core file {f.name}:{line} imports auvnav absolutely "
                             f"({m.group(0).strip()!r}); the bundled core (_auvnav_core) must use "
                             f"relative imports only")


def _tree_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc")


def fmu_sources_digest(fmus_dir: Path | str | None = None,
                       core_dir: Path | str | None = None, fmi_version: int = 2) -> str:
    """SHA-256 over everything an FMU is made of: the Python files of fmus/ (slaves and _shared)
    and every fmus/<Model>/resources/ entry, the bundled core files, the pythonfmu (FMI 2) or
    pythonfmu3 (FMI 3) version and this build code itself (it writes the model descriptions).
    Readmes, reference CSVs and plots in fmus/ are not bundled, so they do not count."""
    _check_version(fmi_version)
    if fmi_version == 3:
        import pythonfmu3 as tool
    else:
        import pythonfmu as tool

    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    h = hashlib.sha256()
    h.update(f"{tool.__name__} {tool.__version__} fmi{fmi_version}\n".encode())
    entries = [("fmus/" + p.relative_to(fmus_dir).as_posix(), p)
               for p in (_tree_files(fmus_dir) if fmus_dir.is_dir() else [])
               if p.suffix == ".py" or RESOURCES_DIR_NAME in p.relative_to(fmus_dir).parts[1:2]]
    entries += [(f"core/{p.name}", p) for p in core_files(core_dir)]
    entries += [(f"build/{p.name}", p) for p in (Path(__file__), WORKER)]
    for rel, path in entries:
        data = path.read_bytes()
        h.update(f"{rel}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


# --------------------------------------------------------------------------- build
_BASE_IMPORT = re.compile(r"^from[ \t]+auvnav_slave[ \t]+import[ \t]+(\([^)]*\)|[^\n#;]*[^\s#;])",
                          re.MULTILINE)
_BASE_CLASS = re.compile(r"^(class[ \t]+\w+[ \t]*\([^)]*\bAuvnavSlave\b[^)]*?)(\)[ \t]*:)",
                         re.MULTILINE)


def fmi3_script(text: str, label: str = "slave script") -> str:
    """The FMI 3 copy of a slave script: the two rewrites described in auvnav_slave3.py.

    ``from auvnav_slave import NAMES`` -> ``from auvnav_slave3 import NAMES; from auvnav_slave3
    import Fmi3Slave`` and every ``class X(...AuvnavSlave...):`` -> ``class X(..., Fmi3Slave):``.
    Both stay on their lines. Raises BuildError when the script has no such import or class line.
    """
    new, n_imports = _BASE_IMPORT.subn(
        lambda m: f"from auvnav_slave3 import {m.group(1)}; from auvnav_slave3 import Fmi3Slave", text)
    if not n_imports:
        raise BuildError(f"{label}: no line 'from auvnav_slave import ...' to point at the FMI 3 base "
                         f"(auvnav_slave3)")
    new, n_classes = _BASE_CLASS.subn(lambda m: f"{m.group(1)}, Fmi3Slave{m.group(2)}", new)
    if not n_classes:
        raise BuildError(f"{label}: no line 'class X(AuvnavSlave):' (pythonfmu3 finds the slave class "
                         f"by its class line)")
    return new


def _stage(name: str, script: Path, shared: Path, core: list[Path], core_dir: Path,
           root: Path, fmi_version: int = 2) -> dict:
    """Stage one FMU: the slave script, ``auvnav_slave.py``, ``auvnav_slave_common.py`` and ``_auvnav_core/``
    (FMI 3: ``auvnav_<model>_fmi3.py`` from :func:`fmi3_script` and ``auvnav_slave3.py``), and the
    entries of ``fmus/<Model>/resources/`` (:func:`resource_files`).

    Nothing else of ``fmus/<Model>/`` is bundled (reference data, csv inputs stay out of the FMU).
    """
    stage = root / name
    stage.mkdir(parents=True)
    if fmi_version == 3:
        staged = stage / f"{script.stem}_fmi3.py"
        staged.write_text(fmi3_script(script.read_text(encoding="utf-8"), f"FMU {name}: {script}"),
                          encoding="utf-8")
        base = BASE_MODULE3
    else:
        staged = stage / script.name
        shutil.copy2(script, staged)
        base = BASE_MODULE
    shutil.copy2(shared, stage / base)
    shutil.copy2(shared.parent / COMMON_MODULE, stage / COMMON_MODULE)
    pkg = stage / CORE_PACKAGE
    pkg.mkdir()
    for f in core:
        shutil.copy2(f, pkg / f.name)
    if not (pkg / "__init__.py").exists():
        (pkg / "__init__.py").write_text(f'"""auvnav core copied from {core_dir}."""\n')
    project = [str(stage / base), str(stage / COMMON_MODULE), str(pkg)]
    project += _stage_resources(name, script, stage / "_resources", {staged.name, base, COMMON_MODULE})
    return {"name": name, "script": str(staged), "fmi_version": fmi_version, "project_files": project}


def resource_files(script: Path) -> list[Path]:
    """The entries of ``fmus/<Model>/resources/`` bundled into the FMU's resources/ (sorted)."""
    folder = script.parent / RESOURCES_DIR_NAME
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.name != "__pycache__" and not p.name.startswith("."))


def _stage_resources(name: str, script: Path, dest: Path, reserved: set) -> list[str]:
    """Copy the resource entries of ``script``'s FMU folder to ``dest``; their staged paths."""
    reserved = set(reserved) | {CORE_PACKAGE, "pythonfmu", "pythonfmu3"}
    out = []
    for src in resource_files(script):
        if src.name in reserved:
            raise BuildError(f"FMU {name}: resource {RESOURCES_DIR_NAME}/{src.name} has a reserved name "
                             f"({', '.join(sorted(reserved))})")
        dest.mkdir(parents=True, exist_ok=True)
        target = dest / src.name
        if src.is_dir():
            shutil.copytree(src, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(src, target)
        out.append(str(target))
    return out


def _tail(text: str, lines: int = 40) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


@locked_build_folder          # one build at a time per folder; a second waits (auvnav.cosim.locks)
def build_fmus(out_dir: Path | str = DEFAULT_BUILD_DIR, names: Iterable[str] | None = None, *,
               fmus_dir: Path | str | None = None,
               core_dir: Path | str | None = None, fmi_version: int = 2) -> dict[str, Path]:
    """Build the FMUs of ``fmus/*/auvnav_*.py`` (or only ``names``) into ``out_dir``.

    ``fmi_version=3`` builds FMI 3.0 FMUs with pythonfmu3 into ``out_dir`` (the CLI passes
    ``<build>/fmi3``, see :func:`fmu_dir`); everything else is as for FMI 2.

    Stages each FMU (its script, ``auvnav_slave.py``, ``_auvnav_core/``, the files of
    ``fmus/<Model>/resources/``; other files of ``fmus/<Model>/`` are not bundled),
    runs ``pythonfmu build -f SCRIPT -d DIR --handle-state --serialize-state FILES...`` for all of
    them in one subprocess that also dumps each slave's ``meta``, completes every
    modelDescription.xml (:func:`complete_model_description`), rewrites the zips
    deterministically, moves them to ``out_dir/<Model>.fmu`` and records
    :func:`fmu_sources_digest` in ``out_dir/.auvnav-build.json``.

    ``fmus_dir`` / ``core_dir`` default to the checkout's ``fmus/`` and ``auvnav/`` (tests point
    them elsewhere). Returns ``{model folder name: FMU path}``. Raises :class:`BuildError` naming
    the FMU (with the subprocess's stderr tail) when a slave fails to import or pythonfmu fails.
    """
    t_start = time.perf_counter()
    _check_version(fmi_version)
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    core_dir = Path(core_dir) if core_dir is not None else CORE_DIR
    out_dir = Path(out_dir)
    slaves = discover_slaves(fmus_dir, names)
    if not slaves:
        raise BuildError(f"no slave scripts {fmus_dir}/<Model>/auvnav_*.py found")
    shared = fmus_dir / SHARED_DIR_NAME / (BASE_MODULE3 if fmi_version == 3 else BASE_MODULE)
    if not shared.is_file():
        raise BuildError(f"base class {shared} is missing")
    core = core_files(core_dir)
    _check_core(core)
    digest = fmu_sources_digest(fmus_dir, core_dir, fmi_version)
    out_dir.mkdir(parents=True, exist_ok=True)

    with tempfile.TemporaryDirectory(prefix="auvnav-build-") as tmp:
        root = Path(tmp)
        raw = root / "raw"
        jobs = {"dest": str(raw), "result": str(root / "result.json"),
                "fmus": [_stage(n, s, shared, core, core_dir, root / "stage", fmi_version)
                         for n, s in slaves.items()]}
        (root / "jobs.json").write_text(json.dumps(jobs, indent=1))
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
        proc = subprocess.run([sys.executable, str(WORKER), str(root / "jobs.json")],
                              cwd=root, env=env, capture_output=True, text=True)
        result_file = root / "result.json"
        if not result_file.exists():
            started = re.findall(r"^auvnav-build: start (\S+)", proc.stderr, re.MULTILINE)
            which = started[-1] if started else ", ".join(slaves)
            raise BuildError(f"FMU build subprocess died (exit code {proc.returncode}) while "
                             f"building FMU {which}:\n{_tail(proc.stderr)}")
        result = json.loads(result_file.read_text())
        if result["errors"]:
            msgs = "; ".join(f"FMU {n}: {m}" for n, m in result["errors"].items())
            raise BuildError(f"building failed for {msgs}\n--- build stderr (tail) ---\n"
                             f"{_tail(proc.stderr)}")
        built: dict[str, Path] = {}
        for name, info in result["fmus"].items():
            if info["model_name"] != name:
                raise BuildError(f"FMU {name}: slave class {info['class_name']} has modelName "
                                 f"{info['model_name']!r}; it must equal the folder name {name!r}")
            try:
                _finish_fmu(Path(info["fmu"]), out_dir / f"{name}.fmu", info, fmi_version)
            except BuildError as exc:
                raise BuildError(f"FMU {name}: {exc}") from None
            built[name] = out_dir / f"{name}.fmu"

    _write_build_info(out_dir, digest, built, seconds=time.perf_counter() - t_start,
                      worker_seconds=result.get("seconds"), fmi_version=fmi_version)
    return built


def _write_build_info(out_dir: Path, digest: str, built: Mapping[str, Path], **extra) -> None:
    info_file = out_dir / BUILD_INFO
    fmus: dict[str, str] = {}
    try:
        old = json.loads(info_file.read_text())
        if old.get("digest") == digest and old.get("fmi_version", 2) == extra.get("fmi_version", 2):
            fmus.update(old.get("fmus", {}))
    except (OSError, ValueError):
        pass
    fmus.update({n: p.name for n, p in built.items()})
    info = {"digest": digest, "fmus": dict(sorted(fmus.items())), **extra}
    tmp = info_file.with_name(info_file.name + ".tmp")
    tmp.write_text(json.dumps(info, indent=1) + "\n")
    os.replace(tmp, info_file)


@locked_build_folder          # the check and the build under one lock: a second run waits, then finds them
def ensure_fmus(out_dir: Path | str = DEFAULT_BUILD_DIR, *, fmus_dir: Path | str | None = None,
                core_dir: Path | str | None = None, fmi_version: int = 2) -> dict[str, Path]:
    """Return ``{name: FMU path}`` for every slave, building only what is needed.

    Rebuilds all FMUs when :func:`fmu_sources_digest` differs from ``out_dir/.auvnav-build.json``
    (or that file is missing); with the same digest, builds only FMUs whose file is missing.
    ``out_dir`` is the folder of the FMUs themselves (FMI 3: pass ``fmu_dir(build, 3)``).
    """
    out_dir = Path(out_dir)
    slaves = discover_slaves(fmus_dir)
    digest = fmu_sources_digest(fmus_dir, core_dir, fmi_version)
    try:
        info = json.loads((out_dir / BUILD_INFO).read_text())
    except (OSError, ValueError):
        info = {}
    paths = {n: out_dir / f"{n}.fmu" for n in slaves}
    if info.get("digest") != digest or info.get("fmi_version", 2) != fmi_version:
        return build_fmus(out_dir, fmus_dir=fmus_dir, core_dir=core_dir, fmi_version=fmi_version)
    missing = [n for n, p in paths.items() if n not in info.get("fmus", {}) or not p.is_file()]
    if missing:
        build_fmus(out_dir, missing, fmus_dir=fmus_dir, core_dir=core_dir, fmi_version=fmi_version)
    return paths


def validate_fmus(paths: Mapping[str, Path | str] | Iterable[Path | str]) -> dict[str, list[str]]:
    """``fmpy.validation.validate_fmu`` problems per FMU (``{name: []}`` when clean).

    ``paths`` is ``{name: path}`` (as returned by :func:`build_fmus`) or paths (name = stem).
    """
    from fmpy.validation import validate_fmu

    if not isinstance(paths, Mapping):
        paths = {Path(p).stem: p for p in paths}
    return {name: list(validate_fmu(str(path))) for name, path in paths.items()}


# --------------------------------------------------------------------------- model description
def _num(value, type_name: str) -> str:
    if type_name == "Integer":
        return str(int(value))
    return repr(float(value))


def _place(root, element, order=None) -> None:
    """Insert ``element`` among the root's children in schema order (default FMI 2.0's)."""
    order = _ROOT_ORDER if order is None else order
    rank = order.index(element.tag)
    for i, child in enumerate(root):
        if isinstance(child.tag, str) and child.tag in order and order.index(child.tag) > rank:
            root.insert(i, element)
            return
    root.append(element)


def _parse_described(xml: bytes, description: str | None):
    """Parse a modelDescription.xml and give its root a description (``description``, else a
    generic one) when pythonfmu wrote none."""
    from lxml import etree

    root = etree.fromstring(xml, etree.XMLParser(remove_blank_text=True))
    if description and not root.get("description"):
        root.set("description", description)
    if not root.get("description"):
        root.set("description", f"auvnav {root.get('modelName')} FMU")
    return root


def complete_model_description(xml: bytes, meta: Mapping[str, Mapping],
                               description: str | None = None) -> bytes:
    """Add what pythonfmu leaves out of ``modelDescription.xml`` and return the new document.

    * ``description`` on fmiModelDescription (the slave's docstring) if absent;
    * ``UnitDefinitions`` with exactly the units used (table :data:`UNITS`; unknown -> BuildError);
    * ``unit``/``min``/``max`` on each <Real> and ``min``/``max`` on each <Integer> from ``meta``;
    * ``DefaultExperiment`` (:data:`DEFAULT_EXPERIMENT`) if absent;
    * ``ModelStructure``: every output in ``Outputs`` with ``dependencies=""`` (outputs change only
      in doStep: no direct feedthrough, no algebraic loops for importers) and ``InitialUnknowns``
      with the outputs whose initial is approx/calculated (none for auvnav slaves, whose outputs
      are initial="exact").
    The GUID and everything else pythonfmu wrote is kept; children follow the FMI 2.0 order.
    """
    from lxml import etree

    root = _parse_described(xml, description)

    model_vars = root.find("ModelVariables")
    svs = [] if model_vars is None else model_vars.findall("ScalarVariable")
    used_units: list[str] = []
    for sv in svs:
        m = meta.get(sv.get("name"))
        if m is None:
            continue
        typed = sv[0]
        if typed.tag == "Real":
            unit = m.get("unit")
            if unit is not None:
                if unit not in UNITS:
                    raise BuildError(f"variable {sv.get('name')!r}: unit {unit!r} is not in the "
                                     f"unit table (known: {', '.join(UNITS)})")
                typed.set("unit", unit)
                if unit not in used_units:
                    used_units.append(unit)
        if typed.tag in ("Real", "Integer"):
            for key in ("min", "max"):
                if m.get(key) is not None:
                    typed.set(key, _num(m[key], typed.tag))
        if typed.tag in ("Real", "Integer") and typed.get("start") is not None:
            # keep attribute order as in the schema: declaredType..max before start
            start = typed.attrib.pop("start")
            typed.set("start", start)

    old_units = root.find("UnitDefinitions")
    if old_units is not None:
        root.remove(old_units)
    if used_units:
        units = etree.Element("UnitDefinitions")
        for name in sorted(used_units):
            unit_el = etree.SubElement(units, "Unit", name=name)
            base = etree.SubElement(unit_el, "BaseUnit")
            for key in _BASE_UNIT_ORDER:
                if key in UNITS[name]:
                    value = UNITS[name][key]
                    base.set(key, repr(float(value)) if key in ("factor", "offset")
                             else str(int(value)))
        _place(root, units)

    if root.find("DefaultExperiment") is None:
        _place(root, etree.Element("DefaultExperiment", DEFAULT_EXPERIMENT))

    old_structure = root.find("ModelStructure")
    if old_structure is not None:
        root.remove(old_structure)
    structure = etree.Element("ModelStructure")
    outputs = [(i, sv) for i, sv in enumerate(svs, start=1) if sv.get("causality") == "output"]
    if outputs:
        out_el = etree.SubElement(structure, "Outputs")
        for i, _sv in outputs:
            etree.SubElement(out_el, "Unknown", index=str(i), dependencies="")
    initial_unknowns = [
        i for i, sv in enumerate(svs, start=1)
        if (sv.get("causality") == "output" and sv.get("initial", "calculated") != "exact")
        or sv.get("causality") == "calculatedParameter"
    ]
    if initial_unknowns:
        iu = etree.SubElement(structure, "InitialUnknowns")
        for i in initial_unknowns:
            etree.SubElement(iu, "Unknown", index=str(i))  # no dependencies attr: depends on all
    _place(root, structure)
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + etree.tostring(root, encoding="UTF-8", xml_declaration=False, pretty_print=True))


def _unit_definitions(used_units: Iterable[str]):
    from lxml import etree

    units = etree.Element("UnitDefinitions")
    for name in sorted(used_units):
        unit_el = etree.SubElement(units, "Unit", name=name)
        base = etree.SubElement(unit_el, "BaseUnit")
        for key in _BASE_UNIT_ORDER:
            if key in UNITS[name]:
                value = UNITS[name][key]
                base.set(key, repr(float(value)) if key in ("factor", "offset") else str(int(value)))
    return units


def complete_model_description3(xml: bytes, meta: Mapping[str, Mapping],
                                description: str | None = None) -> bytes:
    """:func:`complete_model_description` for an FMI 3.0 description written by pythonfmu3.

    Same additions in FMI 3.0 terms: ``unit``/``min``/``max`` on ``<Float64>``, ``min``/``max``
    on the integer types, ``UnitDefinitions`` (every unit used, the ``time`` variable's ``s``
    included), ``DefaultExperiment``, ``ModelStructure`` with ``<Output valueReference=..
    dependencies=""/>`` per output and ``<InitialUnknown>`` for approx/calculated outputs. The
    instantiationToken and the rest are kept; children follow the FMI 3.0 order.
    """
    from lxml import etree

    root = _parse_described(xml, description)
    model_vars = root.find("ModelVariables")
    variables = [] if model_vars is None else [v for v in model_vars if isinstance(v.tag, str)]
    used_units: list[str] = []
    for var in variables:
        m = meta.get(var.get("name"))
        if m is not None:
            if var.tag in _FMI3_REAL and m.get("unit") is not None:
                var.set("unit", m["unit"])
            if var.tag in _FMI3_REAL + _FMI3_INT:
                for key in ("min", "max"):
                    if m.get(key) is not None:
                        var.set(key, _num(m[key], "Real" if var.tag in _FMI3_REAL else "Integer"))
        unit = var.get("unit")
        if unit is not None:
            if unit not in UNITS:
                raise BuildError(f"variable {var.get('name')!r}: unit {unit!r} is not in the unit "
                                 f"table (known: {', '.join(UNITS)})")
            if unit not in used_units:
                used_units.append(unit)

    def place(element):
        _place(root, element, _ROOT_ORDER3)

    old_units = root.find("UnitDefinitions")
    if old_units is not None:
        root.remove(old_units)
    if used_units:
        place(_unit_definitions(used_units))
    if root.find("DefaultExperiment") is None:
        place(etree.Element("DefaultExperiment", DEFAULT_EXPERIMENT))
    old_structure = root.find("ModelStructure")
    if old_structure is not None:
        root.remove(old_structure)
    structure = etree.Element("ModelStructure")
    for var in variables:
        if var.get("causality") == "output":
            etree.SubElement(structure, "Output", valueReference=var.get("valueReference"),
                             dependencies="")
    for var in variables:
        if (var.get("causality") == "output" and var.get("initial", "calculated") != "exact") \
                or var.get("causality") == "calculatedParameter":
            etree.SubElement(structure, "InitialUnknown", valueReference=var.get("valueReference"))
    place(structure)
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + etree.tostring(root, encoding="UTF-8", xml_declaration=False, pretty_print=True))


def _finish_fmu(raw: Path, final: Path, info: Mapping, fmi_version: int = 2) -> None:
    """Complete the model description of ``raw`` and write it as a deterministic zip ``final``."""
    with zipfile.ZipFile(raw) as zin:
        entries = {zi.filename: zin.read(zi) for zi in zin.infolist() if not zi.is_dir()}
    if "modelDescription.xml" not in entries:
        raise BuildError(f"{raw.name} has no modelDescription.xml")
    complete = complete_model_description3 if fmi_version == 3 else complete_model_description
    entries["modelDescription.xml"] = complete(
        entries["modelDescription.xml"], info["meta"], info.get("description"))
    tmp = final.with_name(final.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for name in sorted(entries, key=lambda n: (n != "modelDescription.xml", n)):
            zi = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            zi.compress_type = zipfile.ZIP_DEFLATED
            zi.external_attr = 0o100644 << 16
            zi.create_system = 3
            zout.writestr(zi, entries[name])
    os.replace(tmp, final)
