"""Deterministic, atomic zip archives: every FMU, container FMU and .ssp we write.

Same entries, same bytes: entries sorted by name (``first`` names in front), every timestamp
:func:`source_date` (``SOURCE_DATE_EPOCH`` when set, else 1980-01-01 00:00:00, the earliest zip
date), permissions 0644 (0755 for shared libraries), deflate level 6, except entries that are
archives themselves (``.fmu``, ``.ssp``, ``.zip``: stored). Written to a uniquely named temporary
file beside the target and moved over it with ``os.replace``: a reader never sees half an
archive, and concurrent writers never share a temporary file.
"""

from __future__ import annotations

import datetime
import os
import uuid
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Mapping

__all__ = ["write_zip", "folder_entries", "atomic_write", "source_date"]

_ZIP_EPOCH = datetime.datetime(1980, 1, 1, tzinfo=datetime.timezone.utc)
_STORED_SUFFIXES = (".fmu", ".ssp", ".zip")
_EXECUTABLE_SUFFIXES = (".so", ".dylib", ".dll")
COMPRESS_LEVEL = 6


def source_date() -> datetime.datetime:
    """The build date (UTC): ``SOURCE_DATE_EPOCH`` (seconds since 1970) when set, else
    1980-01-01; never before 1980 (zip cannot store it). ValueError for a value that is not a
    whole number."""
    value = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not value:
        return _ZIP_EPOCH
    try:
        seconds = int(value)
    except ValueError:
        raise ValueError(f"SOURCE_DATE_EPOCH={value!r}: expected a whole number of seconds since "
                         f"1970-01-01") from None
    date = datetime.datetime.fromtimestamp(seconds, datetime.timezone.utc)
    return max(date, _ZIP_EPOCH)


@contextmanager
def _replacing(path: Path):
    """A new binary file that replaces ``path`` when the block ends without an exception."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp")
    try:
        with open(tmp, "xb") as f:
            yield f
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write(path: Path | str, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a unique temporary file and ``os.replace``."""
    path = Path(path)
    with _replacing(path) as f:
        f.write(data)
    return path


def folder_entries(root: Path | str) -> dict[str, Path]:
    """``{posix path relative to root: file}`` for every file under ``root``, without
    ``__pycache__`` folders and ``.pyc`` files."""
    root = Path(root)
    return {p.relative_to(root).as_posix(): p for p in sorted(root.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


def write_zip(path: Path | str, entries: Mapping[str, bytes | Path],
              first: Iterable[str] = ()) -> Path:
    """Write ``entries`` (archive name -> bytes or a file to read) as a deterministic zip at
    ``path`` (module docstring); names in ``first`` come first, in that order. Returns ``path``."""
    path = Path(path)
    first = [n for n in first if n in entries]
    names = first + sorted(n for n in entries if n not in first)
    date = source_date().timetuple()[:6]
    with _replacing(path) as f, zipfile.ZipFile(f, "w") as zf:
        for name in names:
            data = entries[name]
            if isinstance(data, os.PathLike):
                data = Path(data).read_bytes()
            info = zipfile.ZipInfo(name, date_time=date)
            info.create_system = 3
            mode = 0o755 if name.lower().endswith(_EXECUTABLE_SUFFIXES) else 0o644
            info.external_attr = (0o100000 | mode) << 16
            if name.lower().endswith(_STORED_SUFFIXES):
                info.compress_type = zipfile.ZIP_STORED
                zf.writestr(info, data)
            else:
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, data, compresslevel=COMPRESS_LEVEL)
    return path
