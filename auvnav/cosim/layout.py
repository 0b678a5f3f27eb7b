"""The parts of an auvnav FMU as the build stages them: the slave bases, the core package, resources.

Each FMU's ``resources/`` holds the slave script, the base module of its FMI version with the
common base (from ``fmus/_shared``) and a copy of the core package ``auvnav/`` (its top-level
``*.py`` except ``cli.py`` and ``__main__.py``; subpackages such as ``cosim``, ``viz`` and
``commands`` are never bundled) named ``_auvnav_core``, so an FMU never imports the checkout or an
installed ``auvnav`` at run time.
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import BuildError
from .paths import CORE_DIR

#: core files that are not bundled into FMUs
CORE_EXCLUDE = frozenset({"cli.py", "__main__.py"})
SHARED_DIR_NAME = "_shared"
BASE_MODULE = "auvnav_slave.py"
BASE_MODULE3 = "auvnav_slave3.py"
#: what the two bases share, bundled beside either: this module and the parts it is made of,
#: every ``fmus/_shared/auvnav_slave_*.py`` (:func:`common_modules`)
COMMON_MODULE = "auvnav_slave_common.py"
COMMON_PATTERN = "auvnav_slave_*.py"
CORE_PACKAGE = "_auvnav_core"
#: folder of fmus/<Model>/ whose entries are bundled into the FMU's resources/ (see auvnav.cosim.build)
RESOURCES_DIR_NAME = "resources"
#: resources/ entry with the packages an FMU imports and does not carry
REQUIREMENTS = "requirements.txt"
#: the FMI 2 runtime: pythonfmu's builder bundles it whole into every FMU, nothing to install
BUNDLED_RUNTIME = {2: "pythonfmu", 3: None}


def core_files(core_dir: Path | str | None = None) -> list[Path]:
    """The core ``*.py`` files bundled as ``_auvnav_core`` (top level of ``auvnav/`` minus
    cli.py, __main__.py), sorted."""
    core_dir = Path(core_dir) if core_dir is not None else CORE_DIR
    return sorted(p for p in core_dir.glob("*.py") if p.name not in CORE_EXCLUDE)


def common_modules(shared: Path) -> list[Path]:
    """The modules of ``fmus/_shared`` bundled into every FMU, FMI 2 and FMI 3, beside the base of
    its version: ``auvnav_slave_common.py`` and the parts of the base it imports, every
    ``auvnav_slave_*.py`` (sorted)."""
    return sorted(p for p in Path(shared).glob(COMMON_PATTERN) if p.is_file())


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
