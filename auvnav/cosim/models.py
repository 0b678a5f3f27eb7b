"""What the host side knows about each FMU model, declared in the model's own folder:
``fmus/<Model>/host.py``.

An FMU folder may hold, beside its slave script, a small Python module ``host.py`` that the FMU
never sees (the build bundles only the slave script and ``resources/``). The master, the
reference recorder and the readme generator read it; every name in it is optional:

``STEP_CHECKS``
    factories ``factory(system, component, names, parameters) -> check | None`` of the master's
    step checks (:mod:`auvnav.cosim.checks`) for every component whose FMU has this model name:
    ``system`` the :class:`auvnav.cosim.ssp.System`, ``component`` the component's name,
    ``names[ci]`` the recorded output connectors ``component.connector`` of component ci,
    ``parameters`` the component's parameter values as the run sets them (None: the SSD's
    bindings). The Sonar's: the collision stop on its ``clearance`` output.
``INITIALIZATION_CHECKS``
    ``check(component, read, step) -> None | message``, called after exitInitializationMode with
    ``read(variable)`` (the value the instance holds) and the run's step; a message refuses the
    run. The Navigator's: the LMS gain bound (:mod:`auvnav.stability`).
``REFERENCE_INPUTS``, ``REFERENCE_OUTPUTS``, ``reference_outputs(inputs, step)``
    the recorded inputs (input -> column of the in-process pool chain,
    :class:`auvnav.pipeline.NavigationChain`, or None for zeros), the outputs of the reference
    and the function that computes them (rows, one tuple of ``REFERENCE_OUTPUTS`` values per
    step) from the core classes: :mod:`auvnav.cosim.references` writes ``<Model>_in.csv`` and
    ``<Model>_ref.csv`` from them, ``tests/test_components.py`` holds the built FMU to them.

The model name is the FMU's ``modelName``, the folder's name: a third-party FMU whose model has
no folder under ``fmus/`` (or a folder without ``host.py``) gets no model checks and runs as any
other. A ``host.py`` that cannot be imported is a :class:`ModelDeclarationError` naming the file.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import traceback
from pathlib import Path
from types import ModuleType

from .paths import FMUS_DIR
from .ssp import SspError

#: the declaration file of a model folder
HOST_FILE = "host.py"

_cache: dict[Path, tuple[tuple[int, int], ModuleType]] = {}
#: (model, fmus_dir) -> (its host.py as found, that file's stat key, the module) of a declaration
#: found before
_seen: dict[tuple, tuple[str, tuple, ModuleType]] = {}


class ModelDeclarationError(SspError):
    """A model's ``host.py`` that cannot be imported or declares a name wrongly."""


def model_folder(model: str, fmus_dir: Path | str | None = None) -> Path | None:
    """``fmus/<model>/`` when ``model`` names an FMU folder there (not ``_shared``), else None."""
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    if not model or model.startswith(("_", ".")) or "/" in model or "\\" in model or model in ("..",):
        return None
    folder = fmus_dir / model
    return folder if folder.is_dir() else None


def declaration(model: str, fmus_dir: Path | str | None = None) -> ModuleType | None:
    """The imported ``fmus/<model>/host.py`` (cached while the file is unchanged), or None. A
    model looked up before costs one ``stat`` of its file (a run looks each model up a few
    times; a sweep's worker runs thousands)."""
    base = str(fmus_dir if fmus_dir is not None else FMUS_DIR)
    seen = _seen.get((model, base))
    if seen is not None:
        try:
            st = os.stat(seen[0])
        except OSError:
            st = None
        if st is not None and (st.st_mtime_ns, st.st_size, st.st_ino, st.st_dev) == seen[1]:
            return seen[2]
    module = _declaration(model, fmus_dir)
    if module is not None:              # the file as found (a symlink followed: its target's key)
        path = os.path.join(base, model, HOST_FILE)
        st = os.stat(path)
        _seen[(model, base)] = (path, (st.st_mtime_ns, st.st_size, st.st_ino, st.st_dev), module)
    return module


def _declaration(model: str, fmus_dir: Path | str | None = None) -> ModuleType | None:
    folder = model_folder(model, fmus_dir)
    path = folder / HOST_FILE if folder is not None else None
    if path is None or not path.is_file():
        return None
    path = path.resolve()
    st = path.stat()
    key = (st.st_mtime_ns, st.st_size)
    hit = _cache.get(path)
    if hit is not None and hit[0] == key:
        return hit[1]
    name = f"_auvnav_host_{model}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    previous = sys.modules.get(name)
    sys.modules[name] = module            # dataclasses and pickling look their module up there
    try:
        spec.loader.exec_module(module)
    except Exception as e:
        if previous is None:
            sys.modules.pop(name, None)
        else:
            sys.modules[name] = previous
        frames = [f.lineno for f in traceback.extract_tb(e.__traceback__) if f.filename == str(path)]
        line = e.lineno if isinstance(e, SyntaxError) else (frames[-1] if frames else None)
        raise ModelDeclarationError(f"{path}{f':{line}' if line else ''}: the model declaration of {model} "
                                    f"cannot be imported: {type(e).__name__}: {e}", str(path), line) from None
    _cache[path] = (key, module)
    return module


def declared(model: str, attribute: str, fmus_dir: Path | str | None = None) -> list:
    """The list ``attribute`` of the model's ``host.py`` (empty when it declares none)."""
    module = declaration(model, fmus_dir)
    value = getattr(module, attribute, ()) if module is not None else ()
    if not isinstance(value, (list, tuple)) or not all(callable(v) for v in value):
        raise ModelDeclarationError(f"{module.__file__}: {attribute} must be a list of functions, "
                                    f"got {value!r}", module.__file__)
    return list(value)


def declaring(attribute: str, fmus_dir: Path | str | None = None) -> dict[str, ModuleType]:
    """``{Model: host module}`` of every FMU folder whose ``host.py`` defines ``attribute``, sorted."""
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    out = {}
    for folder in sorted(p for p in fmus_dir.iterdir() if p.is_dir()) if fmus_dir.is_dir() else []:
        module = declaration(folder.name, fmus_dir)
        if module is not None and hasattr(module, attribute):
            out[folder.name] = module
    return out
