"""Native FMUs: the C ports of every model with a ``fmus/<Model>/native/`` folder (the Vehicle,
Sonar, Navigator, Smoother, SlidingObserver, EkfNavigator, Guidance and Playback), built with the system's
C compiler into FMI 2.0 (``<build>/native/``) or FMI 3.0 (``<build>/fmi3/native/``) co-simulation
FMUs that need no Python at run time.

Sources: ``fmus/<Model>/native/*.c`` (the component, a port of the core class operation for
operation) and the headers beside it (``*.h``, included by the component) and ``fmus/_native/`` (shared: Python's float arithmetic, numpy's noise streams, the
environment's primitives, the instance logic and the FMI 2 / FMI 3 glue). Each FMU is one
translation unit, ``sources/fmu.c``, that includes them.

One description: the native FMU's modelDescription.xml is the Python FMU's completed one (built,
or reused when up to date, by :func:`auvnav.cosim.build.ensure_fmus`) with only what must differ
changed: ``generationTool``, the GUID / instantiationToken (derived from the digest of the
sources and the description), no ``needsExecutionTool``, and the sources (FMI 2
``<SourceFiles>``; FMI 3 ``sources/buildDescription.xml``). The C code gets the variables from
``model_vars.h``, generated from that same description (value references, start values, min/max
that exitInitializationMode enforces), so a variable renamed or re-numbered in the Python slave
is a compile error or a new header, never a silent mismatch.

Compiled as ``cc -std=c99 -O2 -ffp-contract=off -fPIC -shared -fvisibility=hidden fmu.c -lm``
(``CC`` overrides ``cc``, split into words as make does: ``CC="gcc -m64"``).
:func:`build_native_fmus`, :func:`ensure_native_fmus`, :func:`native_dir`, :func:`component_headers`,
:func:`derive_model_description`, :func:`model_vars_header`,
:func:`stage_sources`, :func:`compile_library`, :func:`find_cc`.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Iterable

from .archive import atomic_write, write_zip
from .build import BuildError, ensure_fmus, fmu_dir
from .nativedesc import (GENERATION_TOOL, UNITY_SOURCE, NativeBuildError, _parse, _serialize,
                         derive_model_description, model_vars_header)
from .nativesources import (_FMI2_HEADERS, _FMI3_HEADERS, _GENERATED, _LIBC_HEADERS, BUILD_INFO, CFLAGS,  # noqa: F401
                            COMPONENT_DIR_NAME, GUID_HEADER, NATIVE_SUBDIR, SHARED_DIR_NAME, VARS_HEADER,
                            ZIGGURAT_HEADER, component_headers)
from .paths import DEFAULT_BUILD_DIR, FMUS_DIR

__all__ = ["NativeBuildError", "NATIVE_SUBDIR", "CFLAGS", "GENERATION_TOOL", "native_models", "native_dir",
           "component_headers",
           "find_cc", "cc_command", "derive_model_description", "model_vars_header", "stage_sources", "compile_library",
           "build_native_fmus", "ensure_native_fmus", "fmi_headers_dir"]

def native_models(fmus_dir: Path | str | None = None) -> list[str]:
    """Model folders of fmus/ that have a C port (``fmus/<Model>/native/*.c``), sorted."""
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    return sorted(p.parent.parent.name for p in fmus_dir.glob(f"*/{COMPONENT_DIR_NAME}/*.c")
                  if not p.parent.parent.name.startswith(("_", ".")))


def native_dir(build_dir: Path | str = DEFAULT_BUILD_DIR, fmi_version: int = 2) -> Path:
    """Where the native FMUs of a build go: ``native/`` in the build's FMU folder of that FMI
    version, ``<build>/native`` (FMI 2) and ``<build>/fmi3/native`` (FMI 3). So an .ssd source
    ``resources/native/<Model>.fmu`` finds them in whichever FMU folder a run searches."""
    return fmu_dir(build_dir, fmi_version) / NATIVE_SUBDIR


def cc_command(cc: str | Iterable[str] | None = None) -> list[str]:
    """The C compiler's command: ``cc`` (a command line or its words), else ``$CC``, else ``cc``,
    split into words as make and the shell do (``CC="ccache gcc -m64"``), its first word found on
    PATH. Raises NativeBuildError naming what was asked for when that compiler is not there."""
    if cc is None:
        env = os.environ.get("CC", "")
        words, origin = (_split_cc(env, "$CC"), "$CC") if env.strip() else (["cc"], None)
    else:
        words, origin = (_split_cc(cc, "the compiler command") if isinstance(cc, str) else list(cc)), \
            "the compiler command"
    path = shutil.which(words[0]) if words else None
    if path is None:
        if origin is None:
            raise NativeBuildError("no C compiler: the native FMUs need cc (or $CC) on PATH, e.g. "
                                   "`apt-get install gcc`")
        shown = os.environ.get("CC", "") if origin == "$CC" else (cc if isinstance(cc, str) else " ".join(words))
        if not words:
            raise NativeBuildError(f"{origin} names no compiler ({origin} = {shown!r})")
        raise NativeBuildError(f"{origin} names a missing compiler: {words[0]!r} is not on PATH ({origin} = "
                               f"{shown!r}); set CC to a C compiler command (e.g. CC=gcc or CC='gcc -O2'), "
                               f"or unset it to use cc")
    return [path, *words[1:]]


def _split_cc(command: str, origin: str) -> list[str]:
    try:
        return shlex.split(command)
    except ValueError as e:      # an unmatched quote
        raise NativeBuildError(f"{origin} is {command!r}: not a command line ({e}); set CC to a C compiler "
                               f"command (e.g. CC=gcc or CC='gcc -O2')") from None


def find_cc() -> str | None:
    """The C compiler (the first word of :func:`cc_command`, found on PATH), None when there is
    none."""
    try:
        return cc_command()[0]
    except NativeBuildError:
        return None


def fmi_headers_dir() -> Path:
    """The FMI 2.0 / 3.0 headers fmpy ships (2-clause BSD, the licence is in each file)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _platform_dir(fmi_version: int) -> tuple[str, str]:
    """(binaries sub-folder, library suffix) for this machine."""
    system, machine = platform.system(), platform.machine().lower()
    machine = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    if system != "Linux":
        raise NativeBuildError(f"the native build runs on Linux (this is {system}); elsewhere rebuild the FMU "
                               f"from its sources/ with the commands in fmus/<Model>/native/README.md")
    if fmi_version == 3:
        return f"{machine}-linux", ".so"
    if machine != "x86_64":
        raise NativeBuildError(f"FMI 2.0 names no binaries folder for Linux on {machine}; build FMI 3 "
                               "(--fmi-version 3) or rebuild from sources/")
    return "linux64", ".so"


def _unity_source(model: str, component: str, fmi_version: int) -> str:
    return "\n".join([
        f"/* The {model} FMU (FMI {fmi_version}.0 co-simulation) as one translation unit, generated by",
        " * `auvnav build --native`. Rebuild (Linux, any C99 compiler):",
        f"     cc {' '.join(c for c in CFLAGS if not c.startswith('-W'))} -I. -o {model}.so fmu.c -lm",
        " * The components repeat the Python core's floating-point operations in the same order:",
        " * keep -ffp-contract=off (no fused multiply-add) and no -ffast-math. */",
        "#if defined(__clang__) || !defined(__GNUC__)",
        "#pragma STDC FP_CONTRACT OFF",
        "#endif",
        f'#include "{GUID_HEADER}"',
        f'#include "{VARS_HEADER}"',
        '#include "pymath.c"',
        '#include "rng.c"',
        '#include "environment.c"',
        f'#include "{component}"',
        '#include "instance.c"',
        f'#include "fmi{fmi_version}_glue.c"',
        "",
    ])


def _build_description(model: str) -> bytes:
    """sources/buildDescription.xml of an FMI 3 FMU."""
    from lxml import etree

    root = etree.Element("fmiBuildDescription", fmiVersion="3.0")
    config = etree.SubElement(root, "BuildConfiguration", modelIdentifier=model,
                              description="Any C99 compiler; keep floating-point contraction off "
                                          "(-ffp-contract=off) for results equal to the Python FMU")
    files = etree.SubElement(config, "SourceFileSet", language="C99", compilerOptions="-ffp-contract=off")
    etree.SubElement(files, "SourceFile", name=UNITY_SOURCE)
    etree.SubElement(files, "IncludeDirectory", name=".")
    etree.SubElement(config, "Library", name="m", external="true", description="the C math library (libm)")
    return _serialize(root)


def stage_sources(model: str, python_xml: bytes, dest: Path, fmi_version: int,
                  fmus_dir: Path | str | None = None) -> dict:
    """Write the FMU's sources/ into ``dest``; returns ``{"description", "guid", "digest", "files"}``.

    The digest covers the model name, the FMI version, the flags and every source file but guid.h
    (which holds the GUID made from it); the GUID is a UUID of that digest, so the same sources
    and description always give the same GUID."""
    files, digest, guid = _staged(model, python_xml, fmi_version, fmus_dir)
    dest.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (dest / name).write_bytes(data)
    return {"description": derive_model_description(python_xml, guid, fmi_version), "guid": guid,
            "digest": digest, "files": sorted(files)}


@functools.lru_cache(maxsize=None)
def _ziggurat_header() -> bytes:
    from .ziggurat import header

    return header().encode()


def _staged(model: str, python_xml: bytes, fmi_version: int, fmus_dir) -> tuple[dict, str, str]:
    """The files of the FMU's sources/ (name -> bytes), their digest and the GUID, in memory
    (:func:`stage_sources` writes them; the build check needs the digest only)."""
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    components = sorted((fmus_dir / model / COMPONENT_DIR_NAME).glob("*.c"))
    if len(components) != 1:
        raise NativeBuildError(f"{model}: expected one C file in fmus/{model}/{COMPONENT_DIR_NAME}/, found "
                               f"{', '.join(p.name for p in components) or 'none'}")
    shared = fmus_dir / SHARED_DIR_NAME
    files: dict[str, bytes] = {}
    for p in sorted(shared.glob("*.[ch]")):
        if p.name.startswith("fmi") and p.name.endswith("_glue.c") and p.name != f"fmi{fmi_version}_glue.c":
            continue
        files[p.name] = p.read_bytes()
    files[components[0].name] = components[0].read_bytes()
    for h in component_headers(model, fmus_dir if fmus_dir is not None else FMUS_DIR):
        files[h.name] = h.read_bytes()
    headers = fmi_headers_dir()
    for name in (_FMI3_HEADERS if fmi_version == 3 else _FMI2_HEADERS):
        files[name] = (headers / name).read_bytes()
    files[ZIGGURAT_HEADER] = _ziggurat_header()
    files[UNITY_SOURCE] = _unity_source(model, components[0].name, fmi_version).encode()
    # the description without GUID and date: what the GUID is derived from
    neutral = derive_model_description(python_xml, "", fmi_version)
    neutral_root = _parse(neutral)
    neutral_root.attrib.pop("generationDateAndTime", None)
    files[VARS_HEADER] = model_vars_header(neutral, fmi_version).encode()
    if fmi_version == 3:
        files["buildDescription.xml"] = _build_description(model)
    h = hashlib.sha256()
    h.update(f"auvnav native {model} fmi{fmi_version} {' '.join(CFLAGS)}\n".encode())
    h.update(_serialize(neutral_root))
    for name, data in [*sorted(files.items()), *_resources(model, fmus_dir).items()]:
        h.update(f"{name}\0{len(data)}\0".encode())
        h.update(data)
    digest = h.hexdigest()
    guid = "{" + str(uuid.UUID(bytes=bytes.fromhex(digest[:32]), version=5)) + "}"
    files[GUID_HEADER] = (f"/* the GUID of this build of the {model} FMU (from the digest of the other sources) */\n"
                          f'#define AN_GUID "{guid}"\n').encode()
    return files, digest, guid


# --------------------------------------------------------------------------- compile and pack
def compile_library(sources: Path, out: Path, *, cc: str | Iterable[str] | None = None,
                    extra_flags: Iterable[str] = ()) -> str:
    """Compile ``sources/fmu.c`` into the shared library ``out`` with :func:`cc_command`; returns
    the compiler's warnings (empty when clean). Raises NativeBuildError with the compiler's output
    on failure."""
    cmd = [*cc_command(cc), *CFLAGS, *extra_flags, f"-I{sources}", "-o", str(out), str(sources / UNITY_SOURCE), "-lm"]
    out.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise NativeBuildError(f"compiling {sources / UNITY_SOURCE} failed ({' '.join(cmd)}):\n"
                               + "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-30:]))
    return (proc.stderr or "").strip()


def _resources(model: str, fmus_dir=None) -> dict[str, bytes]:
    """``resources/...`` -> bytes: the files of fmus/<Model>/resources/ (the Playback's ping log),
    packed into the native FMU as into the Python one."""
    folder = (Path(fmus_dir) if fmus_dir is not None else FMUS_DIR) / model / "resources"
    return {f"resources/{p.relative_to(folder).as_posix()}": p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _python_description(python_fmu: Path) -> bytes:
    try:
        with zipfile.ZipFile(python_fmu) as z:
            return z.read("modelDescription.xml")
    except (OSError, KeyError, zipfile.BadZipFile) as e:
        raise NativeBuildError(f"{python_fmu}: cannot read the Python FMU's modelDescription.xml ({e})") from None


def build_native_fmu(model: str, python_fmu: Path, out: Path, fmi_version: int = 2, *,
                     cc: str | None = None, extra_flags: Iterable[str] = (),
                     fmus_dir: Path | str | None = None) -> dict:
    """Build one native FMU ``out`` from the Python FMU ``python_fmu``'s description; returns
    ``{"fmu", "guid", "digest", "warnings"}``."""
    python_xml = _python_description(python_fmu)
    binaries, suffix = _platform_dir(fmi_version)
    with tempfile.TemporaryDirectory(prefix=f"auvnav-native-{model}-") as tmp:
        src = Path(tmp) / "sources"
        staged = stage_sources(model, python_xml, src, fmi_version, fmus_dir)
        lib = Path(tmp) / f"{model}{suffix}"
        try:
            warnings = compile_library(src, lib, cc=cc, extra_flags=extra_flags)
        except NativeBuildError as e:
            raise NativeBuildError(f"native FMU {model}: {e}") from None
        entries = {"modelDescription.xml": staged["description"],
                   f"binaries/{binaries}/{model}{suffix}": lib.read_bytes()}
        for name in staged["files"]:
            entries[f"sources/{name}"] = (src / name).read_bytes()
        entries.update(_resources(model, fmus_dir))
        write_zip(out, entries, first=("modelDescription.xml",))
    return {"fmu": str(out), "guid": staged["guid"], "digest": staged["digest"], "warnings": warnings}


def _inputs_key(model: str, python_fmu: Path, fmi_version: int, fmus_dir) -> str:
    """A key of every file :func:`_staged` reads (the Python FMU, the C sources, the FMI headers,
    the resources and the code that derives the rest), by path, size, modification and change
    time and inode, as make judges a target: while it matches the key recorded with a build, the
    sources are the ones the recorded digest was made of, and the build check need not stage
    them again (70 ms a run)."""
    from . import nativedesc

    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    headers = fmi_headers_dir()
    paths = [Path(python_fmu), *sorted((fmus_dir / model / COMPONENT_DIR_NAME).glob("*")),
             *sorted((fmus_dir / SHARED_DIR_NAME).glob("*")),
             *[headers / n for n in (_FMI3_HEADERS if fmi_version == 3 else _FMI2_HEADERS)],
             *sorted((fmus_dir / model / "resources").rglob("*")),
             Path(__file__), Path(nativedesc.__file__), Path(__file__).with_name("ziggurat.py")]   # not imported
    h = hashlib.sha256(f"{model} fmi{fmi_version} {' '.join(CFLAGS)} {os.path.abspath(fmus_dir)}\n".encode())
    for p in paths:
        try:
            st = os.stat(p)
            h.update(f"{os.path.abspath(p)}\0{st.st_size}\0{st.st_mtime_ns}\0{st.st_ctime_ns}\0{st.st_ino}\n".encode())
        except OSError:
            h.update(f"{os.path.abspath(p)}\0missing\n".encode())
    return h.hexdigest()


def _stage_digest(model: str, python_fmu: Path, fmi_version: int, fmus_dir) -> str:
    """The digest :func:`stage_sources` would give, without writing the sources anywhere."""
    return _staged(model, _python_description(python_fmu), fmi_version, fmus_dir)[1]


def build_native_fmus(build_dir: Path | str = DEFAULT_BUILD_DIR, fmi_version: int = 2,
                      names: Iterable[str] | None = None, *, out_dir: Path | str | None = None,
                      cc: str | None = None, extra_flags: Iterable[str] = (),
                      fmus_dir: Path | str | None = None, python_dir: Path | str | None = None) -> dict[str, Path]:
    """Build the native FMUs (all, or ``names``) into ``out_dir`` (default
    :func:`native_dir` of ``build_dir``), from the Python FMUs' descriptions in ``python_dir``
    (default the build's own, built or reused by ensure_fmus). Returns ``{model: FMU path}``."""
    if fmi_version not in (2, 3):
        raise NativeBuildError(f"FMI version must be 2 or 3, got {fmi_version!r}")
    cc = cc_command(cc)          # a missing compiler is named before anything is built
    for model in native_models(fmus_dir):
        component_headers(model, fmus_dir if fmus_dir is not None else FMUS_DIR)      # and so is a header in the way
    out_dir = Path(out_dir) if out_dir is not None else native_dir(build_dir, fmi_version)
    _check_writable(out_dir)     # and so is a folder that cannot take the FMUs
    models = native_models(fmus_dir)
    if names is not None:
        unknown = [n for n in names if n not in models]
        if unknown:
            raise NativeBuildError(f"no C port fmus/<Model>/native/*.c for: {', '.join(unknown)} "
                                   f"(native: {', '.join(models)})")
        models = [m for m in models if m in set(names)]
    if python_dir is None:
        python_fmus = ensure_fmus(fmu_dir(build_dir, fmi_version), fmi_version=fmi_version)
    else:
        python_fmus = {m: Path(python_dir) / f"{m}.fmu" for m in models}
    built, info = {}, {}
    for model in models:
        if model not in python_fmus or not Path(python_fmus[model]).is_file():
            raise NativeBuildError(f"native FMU {model}: no Python FMU {model}.fmu to take the description from")
        key = _inputs_key(model, Path(python_fmus[model]), fmi_version, fmus_dir)     # before it reads them
        try:
            result = build_native_fmu(model, Path(python_fmus[model]), out_dir / f"{model}.fmu", fmi_version,
                                      cc=cc, extra_flags=extra_flags, fmus_dir=fmus_dir)
        except OSError as e:
            raise _folder_error(out_dir, e) from None
        built[model] = out_dir / f"{model}.fmu"
        info[model] = {"file": f"{model}.fmu", "digest": result["digest"], "guid": result["guid"],
                       "warnings": result["warnings"], "flags": list(extra_flags), "inputs": key}
    try:
        _record(out_dir, fmi_version, info)
    except OSError as e:
        raise _folder_error(out_dir, e) from None
    return built


def _folder_error(folder: Path, e: OSError | None = None) -> NativeBuildError:
    reason = "a file of that name is in the way" if e is None else (e.strerror or str(e))
    inside = e is None or not e.filename or Path(os.path.abspath(e.filename)).parent in (
        Path(os.path.abspath(folder)), Path(os.path.abspath(folder)).parent)
    where = "" if inside else f" ({e.filename})"
    return NativeBuildError(f"{folder}: cannot create or write the folder of the native FMUs ({reason}){where}; "
                            f"expected a folder this user can write, or a path where one can be made "
                            f"(choose another --out)")


def _check_writable(folder: Path) -> None:
    """Make ``folder`` if missing and write a file in it, or raise NativeBuildError naming it (a file
    in the way, a read-only or immutable folder, a parent that is a file)."""
    if os.path.lexists(folder) and not folder.is_dir():        # a file or a broken link
        raise _folder_error(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".auvnav-write-test-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise _folder_error(folder, e) from None


def _record(out_dir: Path, fmi_version: int, info: dict) -> None:
    path = out_dir / BUILD_INFO
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        old = {}
    fmus = old.get("fmus", {}) if old.get("fmi_version") == fmi_version else {}
    fmus.update(info)
    atomic_write(path, (json.dumps({"fmi_version": fmi_version, "fmus": dict(sorted(fmus.items()))}, indent=1)
                        + "\n").encode())


def ensure_native_fmus(build_dir: Path | str = DEFAULT_BUILD_DIR, fmi_version: int = 2, *,
                       fmus_dir: Path | str | None = None) -> dict[str, Path]:
    """``{model: native FMU path}``, compiling only the FMUs whose sources or description changed
    since they were built (the digest recorded in ``<native dir>/.auvnav-native.json``)."""
    python_fmus = ensure_fmus(fmu_dir(build_dir, fmi_version), fmi_version=fmi_version)
    out_dir = native_dir(build_dir, fmi_version)
    try:
        info = json.loads((out_dir / BUILD_INFO).read_text())
    except (OSError, ValueError):
        info = {}
    recorded = info.get("fmus", {}) if info.get("fmi_version") == fmi_version else {}
    stale, checked = [], {}
    for model in native_models(fmus_dir):
        entry = recorded.get(model, {})
        if not (out_dir / f"{model}.fmu").is_file() or entry.get("flags"):
            stale.append(model)
            continue
        key = _inputs_key(model, Path(python_fmus[model]), fmi_version, fmus_dir)
        if entry.get("inputs") == key:
            continue                # the very files the recorded digest was made of
        if entry.get("digest") != _stage_digest(model, Path(python_fmus[model]), fmi_version, fmus_dir):
            stale.append(model)
        else:
            checked[model] = {**entry, "inputs": key}
    if checked:
        try:
            _record(out_dir, fmi_version, checked)
        except OSError:
            pass                    # a build folder this user cannot write: checked by digest each run
    if stale:
        build_native_fmus(build_dir, fmi_version, stale, fmus_dir=fmus_dir, python_dir=fmu_dir(build_dir, fmi_version))
    return {m: out_dir / f"{m}.fmu" for m in native_models(fmus_dir)}


# --------------------------------------------------------------------------- export
def export_native(out: Path | str, build_dir: Path | str, systems: Iterable[Path], *, ensure: bool = True,
                  python_fmus_dir: Path | str | None = None) -> tuple[dict[str, Path], dict[str, Path], str | None]:
    """For ``auvnav export``: the native FMUs into ``out/fmus/native/`` and every system packed
    with them (pythonfmu FMUs for the other components, from ``python_fmus_dir``) into
    ``out/systems/native/``. Built or refreshed first (``ensure``), else taken from the build's
    native folder. Returns ``(fmus, systems, None)``, or ``({}, {}, reason)`` when there are none
    (no C compiler, not built)."""
    from . import ssp

    out = Path(out)
    try:
        if ensure:
            try:
                cc_command()
            except NativeBuildError as e:
                return {}, {}, f"{e} (when the export was made)"
            built = ensure_native_fmus(build_dir, 2)
        else:
            built = {m: native_dir(build_dir, 2) / f"{m}.fmu" for m in native_models()}
            missing = [str(p) for p in built.values() if not p.is_file()]
            if missing:
                return {}, {}, f"the native FMUs were not built (`auvnav build --native`): {', '.join(missing)}"
    except BuildError as e:
        return {}, {}, f"the native build failed: {e}"
    dest = out / "fmus" / "native"
    dest.mkdir(parents=True, exist_ok=True)
    fmus = {}
    for model, path in sorted(built.items()):
        shutil.copyfile(path, dest / path.name)
        fmus[model] = dest / path.name
    search = [dest] + ([Path(python_fmus_dir)] if python_fmus_dir is not None else [])
    ssps = {folder.name: ssp.pack_system(folder, search, out / "systems" / "native" / f"{folder.name}.ssp")
            for folder in systems}
    return fmus, ssps, None
