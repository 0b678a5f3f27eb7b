"""``auvnav export DIR``: everything a user needs to import our FMUs and systems elsewhere.

    DIR/fmus/<Model>.fmu        every FMU (built or refreshed with ensure_fmus), each with
                                resources/requirements.txt so that `pythonfmu deploy -f` works
    DIR/systems/<system>.ssp    every system of systems/ packed with those FMUs (pack_system)
    DIR/fmus/native/<Model>.fmu the native (C) FMUs, no Python needed (auvnav build --native; when cc is there)
    DIR/systems/native/<system>.ssp  every system with the native FMUs where there is one
    DIR/requirements.txt        the Python packages the FMUs import (pinned to the tested versions)
    DIR/IMPORTING.md            how to run them: fmpy, libcosim, other tools, libpython preload

The requirements are found, not listed by hand: the union over the FMI 2 FMUs of what each one
imports and does not carry (:func:`auvnav.cosim.build.fmu_requirements_of`: its slave script,
auvnav_slave.py and the core modules it reaches; not the FMI 3 base, so no pythonfmu3), mapped to
distributions and pinned to the installed version. Today that is numpy alone. Every built FMU
also carries its own, unpinned list (``resources/requirements.txt`` of ``auvnav build``); the
exported copies carry this pinned one instead.
"""

from __future__ import annotations

import importlib.metadata
import sys
import sysconfig
import zipfile
from pathlib import Path

from .archive import write_zip
from .paths import DEFAULT_BUILD_DIR, SYSTEMS_DIR, OutputPathError, output_folder

__all__ = ["export", "fmu_requirements", "requirements_text", "BUNDLED_MODULES"]

#: importable inside every FMI 2 FMU without installing anything
BUNDLED_MODULES = frozenset({"_auvnav_core", "auvnav_slave", "auvnav_slave_common", "auvnav_slave_basics",
                             "auvnav_slave_loading", "auvnav_slave_decl", "auvnav_slave_access",
                             "auvnav_slave_skeleton", "auvnav_slave_calls", "auvnav_slave_state",
                             "auvnav_slave_faststep", "pythonfmu"})


def fmu_requirements(fmus_dir: Path | str | None = None, core_dir: Path | str | None = None,
                     fmi_version: int = 2) -> dict[str, str | None]:
    """``{distribution: installed version or None}`` of the third-party modules the FMUs of one
    FMI version import: the union of :func:`auvnav.cosim.build.fmu_requirements_of` over the
    slaves (each slave script with the base module of that version, never the other version's:
    FMI 2 users are not asked for pythonfmu3)."""
    from .build import discover_slaves, fmu_requirements_of

    names: set[str] = set()
    for script in discover_slaves(fmus_dir).values():
        names.update(fmu_requirements_of(script, fmi_version, fmus_dir=fmus_dir, core_dir=core_dir))
    out: dict[str, str | None] = {}
    for dist in sorted(names, key=str.lower):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = None
    return out


def requirements_text(reqs: dict[str, str | None]) -> str:
    """requirements.txt for ``pip install -r`` (and ``pythonfmu deploy``)."""
    v = sys.version_info
    lines = [
        "# Python packages the auvnav FMUs import at run time (found by `auvnav export` from the",
        "# bundled code; pythonfmu itself and the auvnav core are inside every FMU).",
        f"# The FMUs run in the HOST's Python: >= 3.11 (built and tested with {v.major}.{v.minor}.{v.micro}).",
        "# Pinned to the tested versions: the same seed gives bit-identical results with them.",
        "#   pip install -r requirements.txt      (or: pythonfmu deploy -f fmus/<Model>.fmu)",
    ]
    for dist, version in reqs.items():
        lines.append(f"{dist}=={version}" if version else dist)
    return "\n".join(lines) + "\n"


def _with_requirements(src: Path, dst: Path, text: str) -> None:
    """Copy FMU ``src`` to ``dst`` adding ``resources/requirements.txt`` (deterministic zip)."""
    with zipfile.ZipFile(src) as zin:
        data = {i.filename: zin.read(i) for i in zin.infolist() if not i.is_dir()}
    data["resources/requirements.txt"] = text.encode()
    write_zip(dst, data, first=("modelDescription.xml",))


def _systems(systems_dir: Path) -> list[Path]:
    if not systems_dir.is_dir():
        return []
    return sorted(d for d in systems_dir.iterdir() if (d / "SystemStructure.ssd").is_file())


def _libpython() -> str:
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or "libpython3.so"
    return str(Path(libdir) / name) if libdir else name


def importing_guide(fmus: dict[str, Path], ssps: dict[str, Path], reqs: dict[str, str | None],
                    native: tuple | None = None) -> str:
    """The text of IMPORTING.md for an export holding ``fmus`` and ``ssps`` (and ``native``:
    (native FMUs, their systems, why there are none), see auvnav.cosim.native.export_native)."""

    example = "Vehicle" if "Vehicle" in fmus else (next(iter(fmus)) if fmus else "Model")
    system = "pool" if "pool" in ssps else (next(iter(ssps)) if ssps else "pool")
    native_text = importing_section(fmus, *(native or ({}, {}, "not exported")))
    return (_guide_contents(fmus, ssps, example, native_text) + _guide_python(reqs, example, system)
            + _guide_other_hosts(system))


def _guide_contents(fmus: dict[str, Path], ssps: dict[str, Path], example: str, native_text: str) -> str:
    """IMPORTING.md's title and its tables of the FMUs and systems."""
    from fmpy import read_model_description

    rows = []
    for name, p in fmus.items():
        md = read_model_description(str(p))
        n = {c: sum(1 for x in md.modelVariables if x.causality == c) for c in ("parameter", "input", "output")}
        rows.append(f"| `fmus/{p.name}` | {md.description or ''} | {n['parameter']} / {n['input']} / {n['output']} |")
    sys_rows = [f"| `systems/{p.name}` | {name} |" for name, p in ssps.items()]
    return f"""# Importing the auvnav FMUs and systems

Written by `auvnav export`. The FMUs of `fmus/` are FMI 2.0 co-simulation FMUs built with pythonfmu
{_version('pythonfmu')}, those of `fmus/native/` their C twins (see "Which FMUs need Python"); the
systems are SSP 1.0 archives holding their FMUs, parameter sets (.ssv) and the step size (OSP
FixedStepAlgorithm annotation, 0.0225 s).

| FMU | what | parameters / inputs / outputs |
|---|---|---|
{chr(10).join(rows)}

| system | |
|---|---|
{chr(10).join(sys_rows)}

Each FMU's variables, units, equations and reference outputs are described in `fmus/<Model>/README.md`
of the source checkout; `fmpy info fmus/{example}.fmu` lists them too.

{native_text}
"""


def _guide_python(reqs: dict[str, str | None], example: str, system: str) -> str:
    """IMPORTING.md's sections 1 to 3: the Python environment, fmpy and libcosim."""
    v = sys.version_info
    req_lines = "\n".join(f"    {d}=={ver}" if ver else f"    {d}" for d, ver in reqs.items()) or "    (none)"
    return f"""## 1. The Python environment the FMUs need

A pythonfmu FMU bundles its own code (the slave, `pythonfmu`'s runtime and the auvnav core package)
but **no Python interpreter and no numpy**: it runs inside the host process's Python, with that
Python's site-packages. The host needs

- CPython >= 3.11, 64-bit (these were built with {v.major}.{v.minor}.{v.micro}; a 3.11-built FMU
  also ran under 3.12 and 3.13), built with a shared libpython (`--enable-shared`) when the host
  is not Python itself;
- the packages of `requirements.txt`:

{req_lines}

  `pip install -r requirements.txt`, or `pythonfmu deploy -f fmus/{example}.fmu` (it installs
  `resources/requirements.txt` of the FMU, the same file, into the running interpreter).

Binaries: linux64 and win64 (no macOS, no aarch64). The pins are the tested versions: the same
seed gives bit-identical results with them; other numpy versions run but may differ in the last bits.

## 2. Running with fmpy (a Python host)

```sh
pip install fmpy -r requirements.txt
fmpy validate fmus/{example}.fmu
fmpy simulate fmus/{example}.fmu --stop-time 72 --output-interval 0.0225
```

```python
from fmpy import simulate_fmu
r = simulate_fmu("fmus/{example}.fmu", stop_time=72, output_interval=0.0225)
```

For co-simulation FMUs fmpy ignores `step_size`: `output_interval` is the communication step (use
0.0225 s, one sonar ping). fmpy already runs inside Python, so nothing has to be preloaded.
`fmpy.ssp.simulate_ssp("systems/{system}.ssp", ...)` runs an archive too, but it ignores the
SSD's ParameterBindings (only its `parameter_set=` argument applies) and its DefaultExperiment;
use libcosim or `auvnav run systems/{system}.ssp` for the systems as written.

## 3. Running a system with libcosim (the Open Simulation Platform's master)

```python
from libcosimpy.CosimExecution import CosimExecution
ex = CosimExecution.from_ssp_file("systems/{system}.ssp", step_size=22_500_000)   # ns
ex.simulate_until(72 * 10**9)
```

libcosim applies the SSD's parameter bindings and couples every connection one step late (Jacobi);
`auvnav run systems/{system}.ssp --algorithm jacobi` is the same scheme. Times are integer nanoseconds.

"""


def _guide_other_hosts(system: str) -> str:
    """IMPORTING.md's sections 4 and 5: a non-Python host (the preload) and the container FMU."""
    v = sys.version_info
    lib = _libpython()
    return f"""## 4. Importing into another tool (a non-Python host)

Tools written in C/C++/Java (OMSimulator, Simulink's FMU import, Dymola, FMU checkers, libcosim's own
`cosim` command line) load the FMU's shared library, which expects the Python C API to be present
in the process. It is not linked against libpython (so one FMU serves every Python 3.11+), hence:

```sh
# the libpython of the environment that has requirements.txt installed:
export LD_PRELOAD={lib}
# let the embedded interpreter find the venv's packages (numpy):
export PYTHONPATH=/path/to/venv/lib/python{v.major}.{v.minor}/site-packages
your-tool ...
```

Without the preload the FMU fails to load with `undefined symbol: _Py_NoneStruct`. Find the library
with `python -c "import sysconfig; print(sysconfig.get_config_var('LIBDIR'))"`. On Windows the
directory of `python3XY.dll` must be on `PATH` instead.

Known limits of pythonfmu 0.7 that an importer sees:

- A failing step returns fmi2Discard (pythonfmu cannot return fmi2Error from Python); the FMU logs
  the reason with status fmi2Error (category `logStatusError`) when logging is on. Treat a discarded
  fixed step as a failure.
- The FMU's library may abort the process while the interpreter shuts down, after all work is done:
  write your results before exiting (our tools end with `os._exit`).
- Two different FMUs whose slave scripts share a file name would share one module; ours have unique
  names (`auvnav_<model>.py`). Do not rebuild and reload an FMU inside one process.
- FMU state: get/set and serialize FMU state are supported and include the hidden state (random
  generators, smoother window, navigator history).

## 5. One FMU for the whole system

`auvnav container {system}` packs a system's FMUs and connections into one FMI 3.0 co-simulation FMU
(fmpy's container FMU, native master, fixed-step Jacobi), with the SSP's parameter bindings as its
parameters' start values and every recorded output as an output: import that single block to get the
complete navigation.
"""


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "?"


def export(out_dir, *, build_dir=DEFAULT_BUILD_DIR, systems_dir: Path | str | None = None,
           fmus_dir: Path | str | None = None, core_dir: Path | str | None = None,
           ensure: bool = True) -> dict[str, list[Path]]:
    """Write the export folder (see the module docstring). Returns {"fmus": [...], "systems": [...],
    "files": [requirements.txt, IMPORTING.md]}.

    The FMUs are (re)built in ``build_dir`` with :func:`auvnav.cosim.build.ensure_fmus` first;
    with ``ensure=False`` the FMUs already in ``build_dir`` are taken as they are (BuildError
    naming the missing ones).
    """
    from .locks import LockError

    out = output_folder(out_dir, "the export folder (fmus/, systems/, requirements.txt, IMPORTING.md)")
    try:
        return _export(out, build_dir, systems_dir, fmus_dir, core_dir, ensure)
    except OSError as e:
        if e.filename is None or isinstance(e, (OutputPathError, LockError)):
            raise
        raise OutputPathError(f"{out}: the export stopped at {e.filename} ({e.strerror or e}); expected a "
                              "writable export folder and the FMUs readable in the build folder") from None


def _export(out: Path, build_dir, systems_dir, fmus_dir, core_dir, ensure: bool) -> dict[str, list[Path]]:
    from . import ssp
    from .build import BuildError, discover_slaves, ensure_fmus

    if ensure:
        built = ensure_fmus(build_dir, fmus_dir=fmus_dir, core_dir=core_dir)
    else:
        built = {n: Path(build_dir) / f"{n}.fmu" for n in discover_slaves(fmus_dir)}
        missing = [str(p) for p in built.values() if not p.is_file()]
        if missing:
            raise BuildError(f"FMUs missing (build them with `auvnav build`): {', '.join(missing)}")
    from .native import export_native

    native = export_native(out, build_dir, _systems(Path(systems_dir) if systems_dir is not None else SYSTEMS_DIR),
                           ensure=ensure, python_fmus_dir=build_dir)
    reqs = fmu_requirements(fmus_dir, core_dir)
    req_text = requirements_text(reqs)
    (out / "fmus").mkdir(parents=True, exist_ok=True)
    fmus: dict[str, Path] = {}
    for name, path in sorted(built.items()):
        dst = out / "fmus" / Path(path).name
        _with_requirements(Path(path), dst, req_text)
        fmus[name] = dst
    ssps: dict[str, Path] = {}
    systems_dir = Path(systems_dir) if systems_dir is not None else SYSTEMS_DIR
    for folder in _systems(systems_dir):
        ssps[folder.name] = ssp.pack_system(folder, [out / "fmus"], out / "systems" / f"{folder.name}.ssp")
    req = out / "requirements.txt"
    req.write_text(req_text)
    guide = out / "IMPORTING.md"
    guide.write_text(importing_guide(fmus, ssps, reqs, native))
    return {"fmus": list(fmus.values()), "systems": list(ssps.values()), "files": [req, guide],
            "native": list(native[0].values()) + list(native[1].values())}


def importing_section(python_fmus: dict[str, Path], native_fmus: dict[str, Path], native_ssps: dict[str, Path],
                      reason: str | None) -> str:
    """IMPORTING.md's section on which FMUs need Python and which do not."""
    rows = []
    for name in sorted(set(python_fmus) | set(native_fmus)):
        if name in python_fmus:
            rows.append(f"| `fmus/{name}.fmu` | pythonfmu | **needs Python** >= 3.11 with numpy in the host process "
                        f"(section 1; non-Python hosts: section 4) |")
        if name in native_fmus:
            rows.append(f"| `fmus/native/{name}.fmu` | C99 | **no Python**: libc and libm only; any FMI 2.0 host, "
                        f"nothing to preload or install |")
    lines = ["## Which FMUs need Python", "",
             "| FMU | built with | what the host needs |", "|---|---|---|", *rows, ""]
    if native_fmus:
        lines += [
            f"The native FMUs ({', '.join(sorted(native_fmus))}) give the pythonfmu FMUs' outputs bit for bit "
            "(the same noise streams: numpy's PCG64 and ziggurat, reproduced in C) and carry their C sources in "
            "`sources/` (rebuild: `cc -std=c99 -O2 -ffp-contract=off -fPIC -shared -I. -o <Model>.so fmu.c -lm` "
            "in `sources/`, see `fmus/<Model>/native/README.md` of the source checkout). Their binaries are "
            "Linux x86_64 only. `systems/native/<system>.ssp` holds each system with the native FMUs where there "
            "is one (only the models above; the others stay pythonfmu): "
            + ", ".join(f"`systems/native/{p.name}`" for p in native_ssps.values()) + ".",
            "",
            "A host that loads only native FMUs needs no `LD_PRELOAD`, no `PYTHONHOME`/`PYTHONPATH` and may "
            "end with a plain `exit()`; mixing in a pythonfmu FMU brings back everything of section 4.",
            ""]
    else:
        lines += [f"No native FMUs in this export: {reason}.", ""]
    return "\n".join(lines)
