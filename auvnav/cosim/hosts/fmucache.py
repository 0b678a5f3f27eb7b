"""Unpacked FMUs kept between runs: the user's cache holds each FMU archive unpacked once, in a
folder named by the SHA-256 of the archive's bytes, with fmpy's model description of it.

A run hashes each FMU file (under a millisecond for ours) and, when its folder is there, loads
the FMU from it instead of unpacking it into the temporary folder and reading and validating its
modelDescription.xml again (the run's 30 ms of extraction and loading; a pythonfmu FMU's Python
files also keep their compiled bytecode there). A changed archive has another digest, so it is
unpacked anew: nothing is judged by a file's name or time.

Where: ``$XDG_CACHE_HOME/auvnav/fmus`` (else ``~/.cache/auvnav/fmus``), when that folder can be
made, is the user's own and not writable by others, and its path is one pythonfmu can take in a
resource URI (:func:`auvnav.cosim.hosts.fmufile.extraction_root`); ``AUVNAV_FMU_CACHE=/abs/folder``
names another folder. Else, or with ``AUVNAV_FMU_CACHE=0``, or when the cache's disk is full, a run unpacks its FMUs into the
temporary folder and removes them after it, as before.

Concurrent runs: an FMU is unpacked into a temporary folder inside the cache and renamed to its
digest's name in one step (atomic); a run that loses the race to another removes its copy and
takes the other's, so a folder under a digest's name is always whole. The model description is
pickled beside it per fmpy version (written to a temporary name, then ``os.replace``). Each use
touches the folder; a new entry removes the folders unused for :data:`KEEP_DAYS` days, the
oldest beyond :data:`MAX_ENTRIES` (not those used within the hour) and leftovers of unpacking that
was cut short.
"""

from __future__ import annotations

import errno
import hashlib
import os
import pickle
import shutil
import tempfile
import threading
import time
from pathlib import Path

import fmpy

from .fmufile import _URI_SAFE

#: the environment variable that turns the cache off ("0", "off", "no", "false") or names its folder
#: (an absolute path)
SWITCH = "AUVNAV_FMU_CACHE"
#: folders unused for this many days are removed when another is added
KEEP_DAYS = 30
#: at most this many unpacked FMUs are kept (beyond it the least recently used go, if unused for an hour)
MAX_ENTRIES = 64
_TMP_PREFIX = ".tmp-"


def cache_root() -> Path | None:
    """The folder of the unpacked FMUs, made if missing; None when the cache is off or cannot be
    used safely (see the module's docstring)."""
    switch = os.environ.get(SWITCH, "").strip()
    if switch.lower() in ("0", "off", "no", "false"):
        return None
    if os.path.isabs(switch):
        root = Path(switch)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = Path(os.path.abspath(base)) / "auvnav" / "fmus"
    if not _URI_SAFE.fullmatch(str(root)):
        return None
    try:
        root.mkdir(parents=True, exist_ok=True, mode=0o700)
        st = root.stat()
        if (hasattr(os, "getuid") and st.st_uid != os.getuid()) or st.st_mode & 0o022 \
                or not os.access(root, os.W_OK | os.X_OK):
            return None
    except OSError:
        return None
    return root


def archive_digest(path: Path) -> str:
    """SHA-256 of the FMU file's bytes (OSError when it cannot be read)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _description_file(entry: Path) -> Path:
    return entry / f".auvnav-md-fmpy-{fmpy.__version__}.pickle"


def lookup(root: Path, digest: str, read_description):
    """``(folder, model description)`` of the FMU of ``digest`` when it is unpacked in the cache,
    else None. The description is the pickled one of this fmpy version, else read with
    ``read_description(folder)`` and pickled for the next run."""
    entry = root / digest
    if not (entry / "modelDescription.xml").is_file():
        if entry.is_dir():          # not as it was published (emptied by hand): unpacked again
            _discard(root, entry)
        return None
    md = None
    try:
        with open(_description_file(entry), "rb") as f:
            md = pickle.load(f)
    except FileNotFoundError:
        pass
    except Exception:  # noqa: BLE001 - a pickle cut short or of another fmpy: read it again
        md = None
    if md is None:
        try:
            md = read_description(entry)
        except Exception:  # noqa: BLE001 - an entry changed by hand: unpacked again from the archive
            _discard(root, entry)
            return None
        _write_description(entry, md)
    try:
        os.utime(entry)                 # used now (what the eviction goes by)
    except OSError:
        pass
    return entry, md


def _discard(root: Path, entry: Path) -> None:
    """Take a broken entry out of the cache (renamed first, so no run finds it half removed)."""
    try:
        gone = Path(tempfile.mkdtemp(prefix=f"{_TMP_PREFIX}gone-", dir=root))
    except OSError:
        return
    try:
        os.rename(entry, gone / entry.name)
    except OSError:
        pass
    shutil.rmtree(gone, ignore_errors=True)


def _write_description(entry: Path, md) -> None:
    target = _description_file(entry)
    tmp = target.with_name(f"{target.name}.{os.getpid()}-{threading.get_ident()}.tmp")
    try:
        with open(tmp, "wb") as f:
            pickle.dump(md, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, target)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass


def fill(root: Path, digest: str, path: Path, extract, read_description):
    """Unpack the FMU ``path`` (of ``digest``) into the cache with ``extract(path, folder)``, read
    its description with ``read_description(folder)`` (its errors pass through, nothing left
    behind) and publish both under the digest's name; ``(folder, description)``, or None when the
    cache's disk is full or cannot be written (the caller unpacks into the temporary folder)."""
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f"{_TMP_PREFIX}{digest[:12]}-", dir=root))
    except OSError:
        return None
    entry = root / digest
    try:
        try:
            extract(path, tmp)
        except OSError:
            return None             # a full disk, a read-only cache: unpacked into TMPDIR instead
        md = read_description(tmp)
        _write_description(tmp, md)
        try:
            if archive_digest(path) != digest:
                return None         # replaced while it was unpacked (a build): not under this digest
            os.rename(tmp, entry)
        except OSError as e:
            if e.errno not in (errno.EEXIST, errno.ENOTEMPTY) or not entry.is_dir():
                return None
            # another run published it first: take that one (the same bytes)
        else:
            _evict(root, keep=entry)
        return entry, md
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def _evict(root: Path, keep: Path) -> None:
    """Remove the entries unused for KEEP_DAYS days, the least recently used beyond MAX_ENTRIES
    (unused for an hour) and temporary folders older than an hour."""
    now = time.time()
    entries = []
    try:
        with os.scandir(root) as it:
            for d in it:
                try:
                    mtime = d.stat(follow_symlinks=False).st_mtime
                except OSError:
                    continue
                if d.name.startswith(_TMP_PREFIX):
                    if now - mtime > 3600:
                        shutil.rmtree(d.path, ignore_errors=True)
                elif d.is_dir(follow_symlinks=False) and d.path != str(keep):
                    entries.append((mtime, d.path))
    except OSError:
        return
    entries.sort(reverse=True)          # most recently used first
    for i, (mtime, p) in enumerate(entries):
        age = now - mtime
        if age > KEEP_DAYS * 86400 or (i + 1 >= MAX_ENTRIES and age > 3600):
            shutil.rmtree(p, ignore_errors=True)
