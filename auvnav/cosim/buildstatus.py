"""The build check's shortcut: the status of the files a build is made of (as make judges a
target), so that while nothing changed the check need not read and hash them again."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

#: the build folder's record of what its FMUs were built from (:mod:`auvnav.cosim.build`)
BUILD_INFO = ".auvnav-build.json"


def status_key(entries, name: str, version: str, fmi_version: int) -> str:
    """A key of every ``(name, file)`` of ``entries`` (the files the sources' digest reads), by
    path, size, modification and change time and inode, and the build tool's ``name`` and
    ``version``: while it matches the key recorded with the digest, the files are the ones that
    digest was made of."""
    h = hashlib.sha256(f"{name} {version} fmi{fmi_version}\n".encode())
    for rel, p in entries:
        try:
            st = os.stat(p)
            h.update(f"{rel}\0{os.path.abspath(p)}\0{st.st_size}\0{st.st_mtime_ns}\0{st.st_ctime_ns}\0"
                     f"{st.st_ino}\n".encode())
        except OSError:
            h.update(f"{rel}\0missing\n".encode())
    return h.hexdigest()


def file_status(path: Path) -> list | None:
    """(size, modification time, inode) of a built FMU, None when it is not there."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns, st.st_ino]


def read_info(out_dir: Path) -> dict:
    """The build folder's record (:data:`BUILD_INFO`), {} when it is missing or unreadable."""
    try:
        info = json.loads((Path(out_dir) / BUILD_INFO).read_text())
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        return {}
