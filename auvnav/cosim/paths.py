"""Where the FMU sources, the systems and the core are: package data of auvnav, found through
their packages' import specs (``auvnav.fmus`` is the repository's ``fmus/``, ``auvnav.systems`` its
``systems/``), so an editable checkout and an installed wheel find them alike. The build
folder is relative to the working directory."""

import importlib.util
from pathlib import Path


def _package_dir(package: str) -> Path:
    # the package's folder from its import spec: what importlib.resources.files gives for a
    # package on the file system, without importing importlib.resources (5-15 ms of every command)
    spec = importlib.util.find_spec(package)
    places = list(spec.submodule_search_locations or []) if spec is not None else []
    if len(places) == 1 and Path(places[0]).is_dir():
        return Path(places[0])
    from importlib.resources import files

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


class OutputPathError(OSError):
    """An output folder or file that cannot be made or written; the message names the path and
    what was expected there."""


def _probe(folder: Path) -> None:
    """OSError unless a file can be created in ``folder`` (permissions, a read-only mount)."""
    import os
    import tempfile

    fd, name = tempfile.mkstemp(prefix=".auvnav-probe-", dir=folder)
    os.close(fd)
    os.unlink(name)


def output_folder(folder, expected: str) -> Path:
    """``folder`` made if missing and checked writable, before any work is done;
    :class:`OutputPathError` naming it and ``expected`` (what the folder is for) otherwise."""
    folder = Path(folder)
    for parent in (folder, *folder.parents):
        if parent.exists():
            if not parent.is_dir():
                where = "" if parent == folder else f" ({parent} is a file)"
                raise OutputPathError(f"{folder}: cannot create or write the folder: a file is in the way{where}; "
                                      f"expected {expected}")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _probe(folder)
    except OSError as e:
        raise OutputPathError(f"{folder}: cannot create or write the folder ({e.strerror or e}); "
                              f"expected {expected}") from None
    return folder


def output_file(path, expected: str) -> Path:
    """The parent folder of ``path`` made and checked writable (:func:`output_folder`), and
    ``path`` itself not a folder; :class:`OutputPathError` naming it otherwise."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{path}: is a folder; expected {expected}")
    output_folder(path.parent, f"the folder of {expected}")
    return path
