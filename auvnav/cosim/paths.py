"""Where the FMU sources, the systems and the core are: package data of auvnav, found through
importlib.resources (``auvnav.fmus`` is the repository's ``fmus/``, ``auvnav.systems`` its
``systems/``), so an editable checkout and an installed wheel find them alike. The build
folder is relative to the working directory."""

from importlib.resources import files
from pathlib import Path


def _package_dir(package: str) -> Path:
    folder = files(package)
    if not isinstance(folder, Path):
        raise RuntimeError(f"package {package} is not a folder on the file system ({folder!r}); "
                           f"install auvnav unzipped")
    return folder


FMUS_DIR = _package_dir("auvnav.fmus")
#: the co-simulation tooling's folder: its C step loop (steploop.c) is package data there
COSIM_DIR = _package_dir("auvnav.cosim")
SYSTEMS_DIR = _package_dir("auvnav.systems")
CORE_DIR = _package_dir("auvnav")
DEFAULT_BUILD_DIR = Path("build")
