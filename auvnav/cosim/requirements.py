"""What each FMU imports and does not carry: its ``resources/requirements.txt``.

Every FMU carries ``resources/requirements.txt`` with the packages its Python code imports and
does not carry (:func:`fmu_requirements_of`: numpy where the core modules the slave reaches use
it; for FMI 3 also pythonfmu3), unpinned so the bytes do not depend on the builder's versions;
``pythonfmu deploy -f X.fmu`` installs them into the host's Python, and the base module checks
them when the FMU loads (a missing numpy is named, with the fix).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from typing import Iterable

from .layout import (BASE_MODULE, BASE_MODULE3, BUNDLED_RUNTIME, COMMON_MODULE, CORE_PACKAGE,
                     SHARED_DIR_NAME, common_modules, core_files)
from .paths import CORE_DIR, FMUS_DIR

__all__ = ["fmu_imports", "fmu_requirements_of", "requirements_file"]


def _imported(path: Path) -> list[tuple[int, str | None, list[str]]]:
    """(level, module, names) of every import statement of a Python file (lazy ones included)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(0, a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            out.append((node.level, node.module, [a.name for a in node.names]))
    return out


def fmu_imports(script: Path | str, fmi_version: int = 2, *, fmus_dir: Path | str | None = None,
                core_dir: Path | str | None = None) -> set[str]:
    """Top-level names of the modules one FMU's Python code imports: its slave script, the base
    module of its FMI version with ``auvnav_slave_common.py``, and the core modules the script
    reaches (``_auvnav_core.X`` and, from there, their relative imports), lazy imports included."""
    script = Path(script)
    fmus_dir = Path(fmus_dir) if fmus_dir is not None else FMUS_DIR
    core_dir = Path(core_dir) if core_dir is not None else CORE_DIR
    shared = fmus_dir / SHARED_DIR_NAME
    core = {p.stem: p for p in core_files(core_dir)}
    todo = [script, shared / (BASE_MODULE3 if fmi_version == 3 else BASE_MODULE), *common_modules(shared)]
    seen: set[Path] = set()
    names: set[str] = set()

    def reach(stem):
        if stem in core:
            todo.append(core[stem])

    while todo:
        f = todo.pop()
        if f in seen or not f.is_file():
            continue
        seen.add(f)
        in_core = f in core.values()
        for level, module, imported in _imported(f):
            parts = (module or "").split(".")
            if level == 0:
                names.add(parts[0])
                if parts[0] == CORE_PACKAGE:
                    reach("__init__")
                    if len(parts) > 1:
                        reach(parts[1])
                    else:
                        for n in imported:
                            reach(n)
            elif in_core and level == 1:
                reach("__init__")
                if module:
                    reach(parts[0])
                else:
                    for n in imported:
                        reach(n)
    return names


def fmu_requirements_of(script: Path | str, fmi_version: int = 2, **dirs) -> list[str]:
    """The distributions one FMU needs installed in the host's Python, sorted: the third-party
    modules of :func:`fmu_imports`, less what the FMU carries (the core package, the base modules,
    its script and, for FMI 2, pythonfmu, which pythonfmu's builder bundles whole); pythonfmu3 is
    listed for FMI 3."""
    fmus_dir = Path(dirs["fmus_dir"]) if dirs.get("fmus_dir") is not None else FMUS_DIR
    local = {CORE_PACKAGE, Path(script).stem, Path(BASE_MODULE).stem, Path(BASE_MODULE3).stem,
             Path(COMMON_MODULE).stem, "__future__"}
    local |= {p.stem for p in common_modules(fmus_dir / SHARED_DIR_NAME)}
    runtime = BUNDLED_RUNTIME.get(fmi_version)
    if runtime:
        local.add(runtime)
    third = sorted(m for m in fmu_imports(script, fmi_version, **dirs) - local
                   if m not in sys.stdlib_module_names)
    import importlib.metadata     # here: every run imports this module for its build check

    dists = importlib.metadata.packages_distributions()
    out = []
    for m in third:
        for dist in dists.get(m, [m]):
            if dist not in out:
                out.append(dist)
    return sorted(out, key=str.lower)


def requirements_file(reqs: Iterable[str], model: str) -> bytes:
    """``resources/requirements.txt`` of one FMU (for ``pip install -r`` / ``pythonfmu deploy``)."""
    lines = [f"# Python packages the {model} FMU imports and does not carry: it runs in the host's",
             "# own Python (>= 3.11). pip install -r requirements.txt, or: pythonfmu deploy -f <this FMU>"]
    reqs = list(reqs)
    lines += reqs or ["# (none: the standard library is enough)"]
    return ("\n".join(lines) + "\n").encode()
