"""Build the auvnav FMUs: ``fmus/<Model>/auvnav_<model>.py`` -> ``<out_dir>/<Model>.fmu``.

What goes into an FMU is :mod:`auvnav.cosim.layout`: the slave script, the base modules from
``fmus/_shared`` and the core package as ``_auvnav_core``. Per-FMU resource files: every file of
``fmus/<Model>/resources/`` (top level; sub-folders are copied whole) is bundled into that FMU's
``resources/`` under its own name, where the slave finds it at ``os.path.join(self.resources,
name)`` (e.g. the Playback FMU's default ping log). Nothing else of ``fmus/<Model>/`` is bundled.
A resource may not be named like the script, ``auvnav_slave.py``, ``_auvnav_core`` or
``pythonfmu`` (BuildError).

pythonfmu (``FmuBuilder.build_FMU``, FMI 2) and pythonfmu3 (FMI 3) run in ONE subprocess for
all FMUs (:mod:`auvnav.cosim._build_worker`), never in the calling process: a process that
imported a slave module would run that copy in every FMU of the same module name afterwards
(``sys.modules`` clash). The worker also collects each slave's ``meta`` (its declared variables:
type, causality, unit, min, max, start, description), from which
:mod:`auvnav.cosim.fmudescription` completes the model description; each FMU carries the
requirements of :mod:`auvnav.cosim.requirements`.

Reproducible: two builds of the same sources give byte-identical FMUs: the GUID comes from the
digest of what is staged (:func:`auvnav.cosim.fmudescription.fmu_guid`); generationDateAndTime
and every zip timestamp are :func:`auvnav.cosim.archive.source_date` (``SOURCE_DATE_EPOCH`` or
1980-01-01); the zip is written by :func:`auvnav.cosim.archive.write_zip` (sorted entries, fixed
permissions and compression).

FMI 3.0 (``fmi_version=3``, ``auvnav build --fmi-version 3``, extra ``auvnav[fmi3]``): the same
slave scripts and core are built with pythonfmu3. Each FMU stages
``fmus/_shared/auvnav_slave3.py`` (the FMI 3 twin of the base class, same declaration API) and a
copy of the script named ``auvnav_<model>_fmi3.py`` whose base-class import and class line are
rewritten by :func:`fmi3_script` (see the docstring of auvnav_slave3.py for why both). FMI 3 FMUs
go to their own folder, by convention ``<build>/fmi3/`` (:func:`fmu_dir`, :data:`FMI3_SUBDIR`),
since they have the same file names as the FMI 2 ones; a build folder's ``.auvnav-build.json``
records the FMI version it holds.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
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

from .archive import atomic_write, source_date, write_zip
from .buildstatus import BUILD_INFO, file_status, read_info, status_key
from .errors import BuildError
from .fmudescription import (DEFAULT_EXPERIMENT, UNITS, complete_model_description, fmu_guid,
                             model_description_xml)
from .layout import (BASE_MODULE, fmi3_script, BASE_MODULE3, CORE_PACKAGE, REQUIREMENTS, common_modules,
                     RESOURCES_DIR_NAME, SHARED_DIR_NAME, core_files)
from .locks import build_lock
from .paths import CORE_DIR, DEFAULT_BUILD_DIR, FMUS_DIR
from .requirements import fmu_imports, fmu_requirements_of, requirements_file

__all__ = [
    "BuildError", "UNITS", "DEFAULT_EXPERIMENT", "BUILD_INFO", "build_fmus", "ensure_fmus", "intact_fmu",
    "validate_fmus", "fmu_sources_digest", "discover_slaves", "core_files",
    "complete_model_description", "model_description_xml", "fmu_guid", "fmi3_script", "fmu_dir",
    "FMI_VERSIONS", "FMI3_SUBDIR", "fmu_imports", "fmu_requirements_of", "requirements_file",
]

FMI_VERSIONS = (2, 3)
#: sub-folder of a build folder that holds the FMI 3.0 FMUs
FMI3_SUBDIR = "fmi3"
WORKER = Path(__file__).with_name("_build_worker.py")
MODEL_DESCRIPTION = "modelDescription.xml"
ARCHIVE = Path(__file__).with_name("archive.py")
#: the other build modules whose code decides the bytes of an FMU (they count in the digest)
_BUILD_MODULES = tuple(Path(__file__).with_name(n) for n in ("layout.py", "fmudescription.py", "requirements.py"))
#: the build tool of each FMI version: (module, the extra that installs it)
_TOOLS = {2: ("pythonfmu", None), 3: ("pythonfmu3", "fmi3")}


def fmu_dir(build_dir: Path | str = DEFAULT_BUILD_DIR, fmi_version: int = 2) -> Path:
    """The folder of a build's FMUs of one FMI version: ``build_dir`` for 2,
    ``build_dir/fmi3`` for 3."""
    _check_version(fmi_version)
    return Path(build_dir) / FMI3_SUBDIR if fmi_version == 3 else Path(build_dir)


def _check_version(fmi_version) -> None:
    if fmi_version not in FMI_VERSIONS:
        raise BuildError(f"FMI version must be 2 or 3, got {fmi_version!r}")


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


def build_tool(fmi_version: int):
    """The build tool module of an FMI version (pythonfmu, pythonfmu3); BuildError naming the extra
    when it is missing."""
    _check_version(fmi_version)
    name, extra = _TOOLS[fmi_version]
    try:
        return importlib.import_module(name)
    except ImportError:
        hint = f"pip install 'auvnav[{extra}]'" if extra else "pip install auvnav"
        raise BuildError(f"FMI {fmi_version}.0 builds need {name}, which is not installed: "
                         f"{hint}") from None


def _hash_files(h, entries: Iterable[tuple[str, Path]]) -> None:
    for rel, path in entries:
        data = path.read_bytes()
        h.update(f"{rel}\0{len(data)}\0".encode())
        h.update(data)


def _build_code_entries() -> list[tuple[str, Path]]:
    """This build code itself: it writes the model descriptions and the zips."""
    return [(f"build/{p.name}", p) for p in (Path(__file__), WORKER, ARCHIVE, *_BUILD_MODULES)]


def _tool_version(fmi_version: int) -> tuple[str, str]:
    """``(name, __version__)`` of the build tool, read from its ``_version.py`` without importing
    the package (pythonfmu's ``__init__`` imports its builder: 40 ms of every run's build check);
    imported as :func:`build_tool` does when that file does not say it plainly, and BuildError
    naming the extra when it is missing."""
    _check_version(fmi_version)
    name = _TOOLS[fmi_version][0]
    loaded = sys.modules.get(name, False)
    if loaded is not False and loaded is not None:
        return name, loaded.__version__
    try:
        spec = importlib.util.find_spec(name) if loaded is not None else None
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.submodule_search_locations:
        try:
            text = (Path(list(spec.submodule_search_locations)[0]) / "_version.py").read_text()
        except OSError:
            text = ""
        m = re.fullmatch(r'__version__ = "([^"\\]+)"\n?', text)
        if m:
            return name, m.group(1)
    tool = build_tool(fmi_version)
    return tool.__name__, tool.__version__


def fmu_sources_digest(fmus_dir: Path | str | None = None,
                       core_dir: Path | str | None = None, fmi_version: int = 2) -> str:
    """SHA-256 over everything the FMUs are made of: the Python files of fmus/<Model>/ and
    fmus/_shared/ and every fmus/<Model>/resources/ entry, the bundled core files, the pythonfmu
    (FMI 2) or pythonfmu3 (FMI 3) version and this build code. Readmes, reference CSVs and
    plots in fmus/ are not bundled, so they do not count. :func:`ensure_fmus` rebuilds when it
    changes."""
    name, version = _tool_version(fmi_version)
    h = hashlib.sha256()
    h.update(f"{name} {version} fmi{fmi_version}\n".encode())
    _hash_files(h, _digest_entries(fmus_dir, core_dir))
    return h.hexdigest()


def _digest_entries(fmus_dir, core_dir) -> list[tuple[str, Path]]:
    """``(name, file)`` of every file :func:`fmu_sources_digest` is made of."""
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    entries = [("fmus/" + p.relative_to(fmus_dir).as_posix(), p)
               for p in (_tree_files(fmus_dir) if fmus_dir.is_dir() else [])
               if len(p.relative_to(fmus_dir).parts) > 1
               and (p.suffix == ".py" or RESOURCES_DIR_NAME in p.relative_to(fmus_dir).parts[1:2])]
    entries += [(f"core/{p.name}", p) for p in core_files(core_dir)]
    return entries + _build_code_entries()


def _staged_digest(stage: Path, fmi_version: int) -> str:
    """SHA-256 over what one FMU is built from: its staged files, the build tool's version and
    this build code (the GUID of :func:`fmu_guid` comes from it)."""
    tool = build_tool(fmi_version)
    h = hashlib.sha256(f"{tool.__name__} {tool.__version__} fmi{fmi_version}\n".encode())
    _hash_files(h, [(p.relative_to(stage).as_posix(), p) for p in _tree_files(stage)]
                + _build_code_entries())
    return h.hexdigest()


# --------------------------------------------------------------------------- requirements


# --------------------------------------------------------------------------- build
def _stage(name: str, script: Path, shared: Path, core: list[Path], root: Path,
           fmi_version: int = 2) -> dict:
    """Stage one FMU: the slave script, ``auvnav_slave.py``, ``auvnav_slave_*.py`` and ``_auvnav_core/``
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
    common = [p.name for p in common_modules(shared.parent)]
    for f in common:
        shutil.copy2(shared.parent / f, stage / f)
    pkg = stage / CORE_PACKAGE
    pkg.mkdir()
    for f in core:
        shutil.copy2(f, pkg / f.name)
    if not (pkg / "__init__.py").exists():
        (pkg / "__init__.py").write_text('"""The auvnav core, bundled into this FMU."""\n')
    project = [str(stage / base), *(str(stage / f) for f in common), str(pkg)]
    project += _stage_resources(name, script, stage / "_resources", {staged.name, base, *common})
    return {"name": name, "script": str(staged), "fmi_version": fmi_version, "project_files": project}


def resource_files(script: Path) -> list[Path]:
    """The entries of ``fmus/<Model>/resources/`` bundled into the FMU's resources/ (sorted)."""
    folder = script.parent / RESOURCES_DIR_NAME
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.name != "__pycache__" and not p.name.startswith("."))


def _stage_resources(name: str, script: Path, dest: Path, reserved: set) -> list[str]:
    """Copy the resource entries of ``script``'s FMU folder to ``dest``; their staged paths."""
    reserved = set(reserved) | {CORE_PACKAGE, "pythonfmu", "pythonfmu3", REQUIREMENTS}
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


def build_fmus(out_dir: Path | str = DEFAULT_BUILD_DIR, names: Iterable[str] | None = None, *,
               fmus_dir: Path | str | None = None,
               core_dir: Path | str | None = None, fmi_version: int = 2) -> dict[str, Path]:
    """Build the FMUs of ``fmus/*/auvnav_*.py`` (or only ``names``) into ``out_dir``.

    ``fmi_version=3`` builds FMI 3.0 FMUs with pythonfmu3 into ``out_dir`` (the CLI passes
    ``<build>/fmi3``, see :func:`fmu_dir`); everything else is as for FMI 2.

    Stages each FMU (its script, ``auvnav_slave.py``, ``_auvnav_core/``, the files of
    ``fmus/<Model>/resources/``; other files of ``fmus/<Model>/`` are not bundled), builds all
    of them with pythonfmu's ``FmuBuilder.build_FMU`` (FMU state: get/set and serialize) in one
    subprocess that also dumps each slave's ``meta``, completes every modelDescription.xml
    (:func:`complete_model_description`), writes every zip deterministically to
    ``out_dir/<Model>.fmu`` (a unique temporary name, then ``os.replace``: concurrent builds do
    not collide) and records :func:`fmu_sources_digest` in ``out_dir/.auvnav-build.json``.

    ``fmus_dir`` / ``core_dir`` default to the installed package's ``fmus/`` and ``auvnav/``
    (tests point them elsewhere). Returns ``{model folder name: FMU path}``. Raises
    :class:`BuildError` naming the FMU (with the subprocess's stderr tail) when a slave fails to
    import or pythonfmu fails, or naming the extra when the FMI 3 build tool is missing.
    """
    t_start = time.perf_counter()
    build_tool(fmi_version)
    source_date()  # a bad SOURCE_DATE_EPOCH fails here, not after the build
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
    # a missing build tool or a bad SOURCE_DATE_EPOCH is reported above, before the folder is made or locked
    with build_lock(out_dir):     # one build at a time per folder; a second waits (auvnav.cosim.locks)
        return _build_locked(out_dir, slaves, shared, core, fmus_dir, core_dir, digest, fmi_version, t_start)


def _build_locked(out_dir: Path, slaves: dict, shared: Path, core: list, fmus_dir: Path, core_dir: Path,
                  digest: str, fmi_version: int, t_start: float) -> dict[str, Path]:
    """The part of :func:`build_fmus` that writes into ``out_dir``, under its build lock."""
    out_dir.mkdir(parents=True, exist_ok=True)

    with tempfile.TemporaryDirectory(prefix="auvnav-build-") as tmp:
        root = Path(tmp)
        raw = root / "raw"
        jobs = {"dest": str(raw), "result": str(root / "result.json"),
                "fmus": [_stage(n, s, shared, core, root / "stage", fmi_version)
                         for n, s in slaves.items()]}
        staged = {n: _staged_digest(root / "stage" / n, fmi_version) for n in slaves}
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
        finished: dict[str, dict] = {}
        for name, info in result["fmus"].items():
            if info["model_name"] != name:
                raise BuildError(f"FMU {name}: slave class {info['class_name']} has modelName "
                                 f"{info['model_name']!r}; it must equal the folder name {name!r}")
            try:
                reqs = fmu_requirements_of(slaves[name], fmi_version, fmus_dir=fmus_dir, core_dir=core_dir)
                finished[name] = _finished_entries(Path(info["fmu"]), info["meta"], staged[name],
                                                   step_rule=info.get("step_rule"),
                                                   requirements=requirements_file(reqs, name))
            except BuildError as exc:
                raise BuildError(f"FMU {name}: {exc}") from None
        built = {name: write_zip(out_dir / f"{name}.fmu", entries, first=(MODEL_DESCRIPTION,))
                 for name, entries in finished.items()}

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
    atomic_write(info_file, (json.dumps(info, indent=1) + "\n").encode())


def intact_fmu(path: Path) -> bool:
    """Whether ``path`` is a zip archive whose directory can be read and holds modelDescription.xml:
    a file cut short (a full disk, a copy interrupted) loses the directory at its end, so the build
    cache rebuilds it instead of handing it to the master (2 ms for our eight FMUs; a CRC check of
    every member would take 90)."""
    try:
        with zipfile.ZipFile(path) as zf:
            return "modelDescription.xml" in zf.namelist()
    except (zipfile.BadZipFile, OSError, ValueError):
        return False


def ensure_fmus(out_dir: Path | str = DEFAULT_BUILD_DIR, *, fmus_dir: Path | str | None = None,
                core_dir: Path | str | None = None, fmi_version: int = 2) -> dict[str, Path]:
    """Return ``{name: FMU path}`` for every slave, building only what is needed.

    Rebuilds all FMUs when :func:`fmu_sources_digest` differs from ``out_dir/.auvnav-build.json``
    (or that file is missing); with the same digest, builds only FMUs whose file is missing or
    not an intact zip archive (:func:`intact_fmu`).
    ``out_dir`` is the folder of the FMUs themselves (FMI 3: pass ``fmu_dir(build, 3)``).
    """
    _tool_version(fmi_version)      # a missing extra is named first; imported when a build needs it
    out_dir = Path(out_dir)
    slaves = discover_slaves(fmus_dir)
    key = status_key(_digest_entries(fmus_dir, core_dir), *_tool_version(fmi_version), fmi_version)
    # the check and the build under one lock: a second run waits, then finds the FMUs built
    with build_lock(out_dir):
        info = read_info(out_dir)
        trusted = info.get("inputs") == key and info.get("fmi_version", 2) == fmi_version
        digest = info["digest"] if trusted and "digest" in info else \
            fmu_sources_digest(fmus_dir, core_dir, fmi_version)
        paths = _ensure_locked(out_dir, slaves, digest, fmus_dir, core_dir, fmi_version,
                               info.get("status", {}) if trusted else {})
        status = {n: file_status(p) for n, p in paths.items()}
        info = read_info(out_dir)
        if info.get("digest") == digest and (info.get("inputs") != key or info.get("status") != status):
            try:
                atomic_write(out_dir / BUILD_INFO, (json.dumps({**info, "inputs": key, "status": status}, indent=1)
                                                    + "\n").encode())
            except OSError:
                pass                # a build folder this user cannot write: checked by digest each run
        return paths


def _ensure_locked(out_dir: Path, slaves: dict, digest: str, fmus_dir, core_dir, fmi_version: int,
                   status: dict) -> dict[str, Path]:
    """The part of :func:`ensure_fmus` that reads and builds ``out_dir``, under its build lock;
    ``status``: the FMU files' status recorded when they were last found intact (trusted then)."""
    info = read_info(out_dir)
    paths = {n: out_dir / f"{n}.fmu" for n in slaves}
    if info.get("digest") != digest or info.get("fmi_version", 2) != fmi_version:
        return build_fmus(out_dir, fmus_dir=fmus_dir, core_dir=core_dir, fmi_version=fmi_version)
    missing = [n for n, p in paths.items() if n not in info.get("fmus", {}) or not p.is_file()]
    broken = [n for n, p in paths.items()
              if n not in missing and not (status.get(n) is not None and status.get(n) == file_status(p))
              and not intact_fmu(p)]
    for n in broken:
        print(f"{paths[n]}: not an intact FMU (cut short?): building it again", file=sys.stderr)
    missing += broken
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


def _finished_entries(raw: Path, meta: Mapping[str, Mapping], digest: str, *,
                      step_rule: str | None = None, requirements: bytes | None = None) -> dict[str, bytes]:
    """The entries of the built FMU ``raw`` with its model description completed (variable step
    sizes unless the slave's ``step_rule`` is "refuse") and ``resources/requirements.txt``."""
    from fmpy import read_model_description

    with zipfile.ZipFile(raw) as zin:
        entries = {zi.filename: zin.read(zi) for zi in zin.infolist() if not zi.is_dir()}
    if MODEL_DESCRIPTION not in entries:
        raise BuildError(f"{raw.name} has no {MODEL_DESCRIPTION}")
    # validate=False: pythonfmu3 writes units without UnitDefinitions; the completion adds them
    md = complete_model_description(read_model_description(str(raw), validate=False), meta, digest,
                                    variable_step=step_rule != "refuse")
    entries[MODEL_DESCRIPTION] = model_description_xml(md)
    if requirements is not None:
        entries[f"resources/{REQUIREMENTS}"] = requirements
    return entries
