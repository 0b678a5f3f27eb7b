"""An FMU file on the host side: where a run unpacks it (:func:`extraction_root`) and how it is
opened (:func:`open_fmu`: checked, extracted, its model description read), with errors that name
the file."""

from __future__ import annotations

import errno
import os
import re
import tempfile
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description

from .. import ssp
from ..errors import CosimError
from ..fmulimits import fmu_problem

#: path characters that reach pythonfmu intact through the resource URI fmpy makes (see extraction_root)
_URI_SAFE = re.compile(r"[A-Za-z0-9/._+~ -]*")


def extraction_root() -> str:
    """The folder the FMUs of a run are extracted under: the temporary folder (TMPDIR), unless
    its path holds a character pythonfmu cannot take.

    Why: fmpy passes fmi2Instantiate the extracted resources/ folder as a file: URI, percent-
    encoding a non-ASCII letter, ``%`` or ``#`` in its path; pythonfmu 0.7 turns the URI back into a
    path without decoding it and crashes (a segfault inside fmi2Instantiate, no message) on such a
    path (spaces pass; measured with fmpy 0.3.32). So when TMPDIR's path holds anything beyond
    ASCII letters, digits, spaces and ``/._+~-``, the master extracts under the first of /tmp,
    /var/tmp, /dev/shm that exists, is writable and is plain; CosimError if none is.
    """
    default = tempfile.gettempdir()
    for folder in (default, "/tmp", "/var/tmp", "/dev/shm"):
        path = os.path.abspath(folder)
        if _URI_SAFE.fullmatch(path) and os.path.isdir(path) and os.access(path, os.W_OK | os.X_OK):
            return path
    raise CosimError(f"the temporary folder {default} has a character that pythonfmu cannot take in an "
                     f"FMU's resource path (a non-ASCII letter, '%' or '#'), and neither /tmp nor /var/tmp "
                     f"can be used instead: set TMPDIR to a writable folder of plain ASCII letters")


def _unprefixed(message: str, name: str) -> str:
    return message[len(name) + 2:] if message.startswith(name + ": ") else message


def _rebuild_hint(path: Path) -> str:
    """For an FMU of a build folder (one that holds the build's record): how to make it again."""
    if any((path.parent / f).is_file() for f in (".auvnav-build.json", ".auvnav-native.json")):
        return "; it is in a build folder: rebuild it with `auvnav build` (add --native for the native FMUs)"
    return ""


def _run_time_entry(name: str) -> bool:
    """What a run unpacks of an FMU: everything but its ``sources/`` (a native FMU's C files, which
    no host reads at run time: unpacking and deleting them again cost every run), save the
    ``sources/buildDescription.xml`` fmpy reads with the model description."""
    return not name.startswith("sources/") or name == "sources/buildDescription.xml"


def open_fmu(path: Path, unzip_dir, where: str):
    """(extraction folder, model description) of an FMU file: from the cache of unpacked FMUs
    (:mod:`.fmucache`, by the archive's digest) when it is there or can be put there, else
    unpacked into ``unzip_dir`` (a folder of the run's folder in the temporary folder, or a
    function giving it). CosimError naming the file when it is not a zip archive, has no
    (readable) modelDescription.xml or is past ``ssp.LIMITS``, and naming the temporary folder when
    that is full or cannot be written."""
    from . import fmucache

    path = Path(path)
    root = fmucache.cache_root()
    digest = None
    if root is not None:
        try:
            digest = fmucache.archive_digest(path)
        except OSError:
            digest = None       # the checks below name the file
        if digest is not None:
            hit = fmucache.lookup(root, digest, lambda folder: _description(folder, path, where))
            if hit is not None:
                return hit
    _check_archive(path, where)
    if digest is not None:
        try:
            got = fmucache.fill(root, digest, path, _unpack, lambda folder: _description(folder, path, where))
        except (zipfile.BadZipFile, ValueError) as e:
            raise CosimError(f"{where}: {path} is not a readable FMU (zip archive): {e}") from None
        if got is not None:
            return got
    unzip_dir = Path(unzip_dir() if callable(unzip_dir) else unzip_dir)
    try:
        folder = _unpack(path, unzip_dir)
    except OSError as e:
        if e.errno in (errno.ENOSPC, errno.EDQUOT):
            raise CosimError(f"{where}: no space left in the temporary folder {unzip_dir.parent.parent} to unpack "
                             f"{path}: free some there, or set TMPDIR to a folder with room") from None
        if e.filename is not None and str(e.filename).startswith(str(unzip_dir)):
            raise CosimError(f"{where}: cannot unpack {path} into the temporary folder {unzip_dir.parent.parent} "
                             f"({e.strerror or e}): set TMPDIR to a writable folder") from None
        raise CosimError(f"{where}: {path} is not a readable FMU (zip archive): {e}") from None
    except (zipfile.BadZipFile, ValueError) as e:
        raise CosimError(f"{where}: {path} is not a readable FMU (zip archive): {e}") from None
    return folder, _description(folder, path, where)


def _check_archive(path: Path, where: str) -> None:
    """CosimError naming ``path`` unless it is a readable zip archive with a modelDescription.xml
    at its root, within ``ssp.LIMITS``."""
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
    except (zipfile.BadZipFile, OSError, ValueError) as e:
        raise CosimError(f"{where}: {path} is not a readable FMU (zip archive): {e}{_rebuild_hint(path)}") from None
    if "modelDescription.xml" not in names:
        raise CosimError(f"{where}: {path} has no modelDescription.xml at its root (not an FMU)")
    problem = fmu_problem(path, ssp.LIMITS)
    if problem:
        raise CosimError(f"{where}: {path}: {problem}")


def _unpack(path: Path, folder: Path) -> Path:
    """What a run needs of the FMU ``path`` unpacked into ``folder`` (fmpy's extract)."""
    return Path(extract(str(path), unzipdir=str(folder), include=_run_time_entry))


def _description(folder: Path, path: Path, where: str):
    """fmpy's model description of the FMU unpacked in ``folder``; CosimError naming ``path``."""
    try:
        return read_model_description(str(folder))
    except Exception as e:  # noqa: BLE001 - fmpy raises plain Exception for an invalid description
        raise CosimError(f"{where}: {path}: cannot read its modelDescription.xml: {e}") from None
