"""The package's rooms, read from the source: every import of every module of ``auvnav/``
(top level and inside functions), parsed with ast, runs down core <- cosim <- viz <- commands.

core is ``auvnav/*.py`` (the algorithms, bundled into every FMU as ``_auvnav_core``), cosim
``auvnav/cosim/``, viz ``auvnav/viz/``, commands ``auvnav/commands/`` with ``cli.py`` and
``__main__.py``. The core also imports nothing but the standard library and numpy, and only
relatively (an FMU has no ``auvnav`` to import).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "auvnav"
LAYERS = ("core", "cosim", "viz", "commands")
COMMAND_MODULES = {"auvnav.cli", "auvnav.__main__"}


def layer_of(module: str) -> str | None:
    """The layer of an ``auvnav`` module name; None for anything outside the package."""
    parts = module.split(".")
    if parts[0] != "auvnav":
        return None
    if module in COMMAND_MODULES or (len(parts) > 1 and parts[1] == "commands"):
        return "commands"
    if len(parts) > 1 and parts[1] in ("cosim", "viz"):
        return parts[1]
    return "core"


def module_name(path: Path, root: Path = PACKAGE.parent) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path, root: Path = PACKAGE.parent) -> list[tuple[int, str, int]]:
    """(line, absolute module name, relative level) of every import in the file; ``from . import x``
    counts as importing the package's module ``x``."""
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name, 0) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            if node.module is None:          # from . import a, b: the modules a, b
                out += [(node.lineno, f"{target}.{alias.name}", node.level) for alias in node.names]
            else:
                out.append((node.lineno, target, node.level))
    return out


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_is_in_a_layer():
    assert MODULES
    assert {layer_of(module_name(p)) for p in MODULES} == set(LAYERS)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_imports_run_down_the_layers(path):
    """No core module imports cosim, viz or commands; no cosim module viz or commands; no viz
    module commands."""
    source = module_name(path)
    rank = LAYERS.index(layer_of(source))
    wrong = [f"{path.relative_to(PACKAGE.parent)}:{line} imports {target} ({layer_of(target)})"
             for line, target, _ in imports(path)
             if layer_of(target) is not None and LAYERS.index(layer_of(target)) > rank]
    assert wrong == []


CORE = [p for p in MODULES if layer_of(module_name(p)) == "core" and module_name(p) not in COMMAND_MODULES]


# core modules no FMU reaches, and the analysis libraries they may import besides numpy
ANALYSIS_ONLY = {"auvnav.metrics": {"scipy"}}


@pytest.mark.parametrize("path", CORE, ids=lambda p: module_name(p))
def test_core_imports_stdlib_numpy_and_itself_relatively(path):
    """What an FMU's ``_auvnav_core`` can import: the standard library, numpy, its own modules
    by relative import (the FMU has no ``auvnav`` package); a module no FMU reaches
    (:data:`ANALYSIS_ONLY`) also the analysis libraries listed for it."""
    allowed = {"numpy", "__future__", *ANALYSIS_ONLY.get(module_name(path), ())}
    wrong = []
    for line, target, level in imports(path):
        top = target.split(".")[0]
        if top == "auvnav" and level == 0:
            wrong.append(f"{path.name}:{line}: absolute import of {target}")
        elif top != "auvnav" and top not in allowed and top not in sys.stdlib_module_names:
            wrong.append(f"{path.name}:{line}: imports {target}")
    assert wrong == []


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_no_fmu_reaches_the_analysis_only_modules(fmi_version):
    """The FMUs' own imports (slave, base, the core modules they reach) hold none of the analysis
    libraries, so an FMU needs numpy only."""
    from auvnav.cosim.build import FMUS_DIR, fmu_imports
    extra = set().union(*ANALYSIS_ONLY.values())
    scripts = sorted(FMUS_DIR.glob("*/auvnav_*.py"))
    assert len(scripts) >= 8
    leaks = {s.parent.name: sorted(fmu_imports(s, fmi_version) & extra) for s in scripts}
    assert {k: v for k, v in leaks.items() if v} == {}


def test_the_checker_sees_a_wrong_import(tmp_path):
    """Relative imports are resolved, inside functions too, so a core module importing a command
    or a figure is caught."""
    probe = tmp_path / "auvnav" / "probe.py"
    probe.parent.mkdir()
    probe.write_text("import math\n\ndef f():\n    from .commands import scenarios\n    from . import viz\n"
                     "    from .cosim.ssp import read_system\n", encoding="utf-8")
    got = [(target, level) for _, target, level in imports(probe, tmp_path)]
    assert got == [("math", 0), ("auvnav.commands", 1), ("auvnav.viz", 1), ("auvnav.cosim.ssp", 1)]
    assert [layer_of(t) for t, _ in got] == [None, "commands", "viz", "cosim"]
