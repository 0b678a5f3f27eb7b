"""The text of results.csv's rows: Python's ``repr`` of every float, in C when it can be.

``",".join(map(repr, row))`` costs about half a microsecond a value, many times what the C step
loop (:mod:`auvnav.cosim.steploop`) takes to compute it. csvformat.c writes the same text (the
shortest round-trip digits by Ryu, vendored in ``ryu/``, laid out as CPython's ``repr``), one call
per block, reusing a column's text when its value has the same bits as in the row before (or as
an earlier column of the same row). It is compiled on first use with the system's C compiler
by :mod:`auvnav.cosim.cshared`, as steploop.c is, into the user's cache folder
(``$XDG_CACHE_HOME/auvnav``, else ``~/.cache/auvnav``; the temporary folder when that cannot be
written: a run leaves nothing in TMPDIR), cached by the sources' digest; without a compiler :func:`available` is False and :func:`row_writer` gives the
``repr`` writer: the same bytes either way.
"""

from __future__ import annotations

import numpy as np

from .cshared import cache_dir  # noqa: F401  (where the library is kept)
from .paths import COSIM_DIR

SOURCE = COSIM_DIR / "csvformat.c"
RYU = COSIM_DIR / "ryu"
RYU_FILES = ("d2s.c", "ryu.h", "common.h", "digit_table.h", "d2s_intrinsics.h", "d2s_full_table.h")

_lib = None
_error: str | None = None


def _load():
    global _lib, _error
    if _lib is not None or _error is not None:
        return _lib
    import ctypes               # here, not at import: results.py imports this module

    from . import cshared

    dll = cshared.load(SOURCE, "csvformat", ["-std=c99", "-O2", "-DNDEBUG"],
                       extra_sources=[RYU / f for f in RYU_FILES], includes=[COSIM_DIR])
    if dll is None:
        _error = cshared.why_not("csvformat")
        return None
    dll.an_repr.restype = ctypes.c_int
    dll.an_repr.argtypes = [ctypes.c_double, ctypes.POINTER(ctypes.c_char)]
    dll.an_cell_size.restype = ctypes.c_size_t
    dll.an_cell_size.argtypes = []
    dll.an_format_capacity.restype = ctypes.c_size_t
    dll.an_format_capacity.argtypes = [ctypes.c_long, ctypes.c_int]
    dll.an_format_rows.restype = ctypes.c_long
    dll.an_format_rows.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_void_p,
                                   ctypes.c_void_p, ctypes.c_size_t]
    _lib = dll
    return _lib


def available() -> bool:
    """True when the C formatter is compiled (or can be)."""
    return _load() is not None


def why_not() -> str | None:
    """Why the C formatter is not available (None when it is)."""
    _load()
    return _error


def c_repr(x: float) -> str:
    """``repr(float(x))`` by the C formatter (for tests); RuntimeError when it is not available."""
    if _load() is None:
        raise RuntimeError(f"the C formatter is not available: {_error}")
    import ctypes

    buf = ctypes.create_string_buffer(48)       # the text and the room an_repr may write past it
    n = _lib.an_repr(float(x), buf)
    return buf.raw[:n].decode("ascii")


def repr_rows(block) -> bytes:
    """The rows' text by Python's ``repr`` (the reference the C formatter equals)."""
    rows = block.tolist() if isinstance(block, np.ndarray) else block
    return "".join(",".join(map(repr, row)) + "\n" for row in rows).encode("ascii")


class CRows:
    """The C formatter over rows of ``width`` values, its per-column cache kept between calls."""

    def __init__(self, width: int):
        if _load() is None:
            raise RuntimeError(f"the C formatter is not available: {_error}")
        self.width = int(width)
        self._cache = np.zeros(max(self.width, 1) * _lib.an_cell_size(), dtype=np.uint8)
        self._buf = np.empty(0, dtype=np.uint8)

    def __call__(self, block) -> bytes:
        """The text of ``block`` (rows of ``width`` floats), as :func:`repr_rows` writes it."""
        return bytes(self.view(block))

    def view(self, block) -> memoryview:
        """:meth:`__call__`'s text without the copy: a view of the formatter's buffer, good
        until its next call."""
        a = np.ascontiguousarray(block, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != self.width:
            raise ValueError(f"rows of {self.width} values expected, got the shape {a.shape}")
        n = len(a)
        if not n or not self.width:
            return memoryview(b"\n" * n if not self.width else b"")
        cap = _lib.an_format_capacity(n, self.width)
        if len(self._buf) < cap:
            self._buf = np.empty(cap, dtype=np.uint8)
        got = _lib.an_format_rows(a.ctypes.data, n, self.width, self._cache.ctypes.data, self._buf.ctypes.data, cap)
        if got < 0:
            raise RuntimeError("the C formatter's buffer is too small")
        return memoryview(self._buf[:got])


def row_writer(width: int):
    """A callable giving the text of a block of rows of ``width`` floats: :class:`CRows` when the
    C formatter is available, else :func:`repr_rows` (the same bytes)."""
    return CRows(width) if available() else repr_rows
