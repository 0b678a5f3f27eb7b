"""The C code compiled at run time (the master's step loop, the results formatter, the track's
nearest-point grid): one way to build and load it.

:func:`load` compiles a C source with the system's C compiler (:func:`auvnav.cosim.native.cc_command`,
``$CC`` split as make does) into a shared library in :func:`cache_dir`, named by a digest of the
compiler command, the flags and every source, and loads it with ctypes. The library is compiled to
a temporary name beside it and moved into place with ``os.replace`` (atomic: processes compiling
the same library at once each get a whole one). Without a compiler (or when the build fails) it
gives None and :func:`why_not` says why, and the caller keeps its pure-Python path. The libraries
go to the user's cache folder, the temporary folder only when that cannot be written: a run leaves
nothing in TMPDIR.
"""

from __future__ import annotations

import os
from pathlib import Path

_errors: dict[str, str] = {}


def cache_dir() -> Path:
    """Where the compiled libraries are kept: ``$XDG_CACHE_HOME/auvnav`` (else ``~/.cache/auvnav``)
    if it can be made and written, else the temporary folder."""
    import tempfile

    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = Path(base) / "auvnav"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if os.access(folder, os.W_OK | os.X_OK):
            return folder
    except OSError:
        pass
    return Path(tempfile.gettempdir())


def load(source: Path, name: str, flags, extra_sources=(), includes=(), libs=()):
    """The ctypes.CDLL of ``source`` compiled with ``flags`` (plus ``-fPIC -shared``, ``-I`` of each
    of ``includes`` and, after the source, ``libs``), the library ``auvnav-<name>-<uid>-<digest>.so``
    in :func:`cache_dir`, compiled when not there yet; ``extra_sources`` are files it includes (in
    the digest, checked to be there). None when it cannot be had: :func:`why_not` (``name``) says why."""
    import ctypes
    import hashlib
    import subprocess

    from .native import NativeBuildError, cc_command

    _errors.pop(name, None)
    try:
        try:
            cc = cc_command()       # $CC split as make does, its first word on PATH
        except NativeBuildError as e:
            raise RuntimeError(str(e)) from None
        sources = [Path(source), *map(Path, extra_sources)]
        missing = [str(p) for p in sources if not p.is_file()]
        if missing:
            raise RuntimeError(f"{', '.join(missing)} missing")
        command = [*cc, *flags, "-fPIC", "-shared", *(w for d in includes for w in ("-I", str(d)))]
        h = hashlib.sha256("\0".join([*command, *libs]).encode())
        for p in sources:
            h.update(p.read_bytes())
        uid = os.getuid() if hasattr(os, "getuid") else 0
        lib = cache_dir() / f"auvnav-{name}-{uid}-{h.hexdigest()[:16]}.so"
        if not lib.is_file():
            tmp = lib.with_name(lib.name + f".{os.getpid()}.tmp")
            try:
                subprocess.run([*command, "-o", str(tmp), str(source), *libs], check=True, capture_output=True)
                os.replace(tmp, lib)
            finally:
                tmp.unlink(missing_ok=True)
        return ctypes.CDLL(str(lib))
    except (OSError, RuntimeError, subprocess.CalledProcessError) as e:
        _errors[name] = str(e)
        return None


def why_not(name: str) -> str | None:
    """Why the library ``name`` could not be had at the last :func:`load` (None when it could)."""
    return _errors.get(name)
