"""Column CSV files: a header row of names, then one row of floats per line.

The one reader and writer of the repository's data files (run results, recorded inputs and
reference outputs of the FMUs, ping logs, truth tracks). Values are written with ``repr`` (the
shortest text that reads back as the same float, so a file round-trips bit for bit), one row a
line, ``\\n`` line ends. A malformed file gives a ValueError naming the file and the line.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: more names than this are summed up as a count in error messages
_NAMES_SHOWN = 6
#: longer lines are cut in error messages
_LINE_SHOWN = 100


def _listing(names) -> str:
    if len(names) > _NAMES_SHOWN:
        return f"(the {len(names)} columns of the header)"
    return f"'{', '.join(names)}'"


def _shown(line: str) -> str:
    return repr(line if len(line) <= _LINE_SHOWN else line[:_LINE_SHOWN] + "...")


def parse_columns(text: str, source: str = "CSV text", *, names=None, header: bool | None = True,
                  comment: str | None = None, finite: bool = False) -> dict[str, np.ndarray]:
    """name -> float column of a CSV text, in the file's column order.

    ``header``: True, the first line (after blank and comment lines) holds the names (and equals
    ``names`` if given); None, it may (then it equals ``names``, case aside); False, there is none
    (``names`` gives them). ``comment``: lines starting with it are skipped, as are blank lines.
    ``finite``: NaN and inf are refused. A malformed line is a ValueError ``source:line: ...``.
    """
    if header is not True and names is None:
        raise ValueError(f"{source}: a file without a header line needs the column names")
    names = tuple(names) if names is not None else None
    columns = None if header is True else names
    header_next = header is not False
    rows: list[list[float]] = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or (comment and line.startswith(comment)):
            continue
        fields = [f.strip() for f in line.split(",")]
        if header_next:
            header_next = False
            if header is True:
                if names is not None and tuple(fields) != names:
                    raise ValueError(f"{source}:{lineno}: expected the header '{','.join(names)}', "
                                     f"got {_shown(line)}")
                if "" in fields or len(set(fields)) != len(fields):
                    raise ValueError(f"{source}:{lineno}: the header needs distinct, non-empty column names, "
                                     f"got {_shown(line)}")
                columns = tuple(fields)
                continue
            if [f.lower() for f in fields] == [n.lower() for n in names]:
                continue
        if len(fields) != len(columns):
            raise ValueError(f"{source}:{lineno}: expected {len(columns)} values {_listing(columns)}, "
                             f"got {len(fields)}: {_shown(line)}")
        try:
            row = [float(f) for f in fields]
        except ValueError:
            bad = next(i for i, f in enumerate(fields) if not is_float(f))
            raise ValueError(f"{source}:{lineno}: expected numbers {_listing(columns)}, got {_shown(line)} "
                             f"({columns[bad]}: {fields[bad]!r})") from None
        if finite and not all(map(math.isfinite, row)):
            raise ValueError(f"{source}:{lineno}: values must be finite, got {_shown(line)}")
        rows.append(row)
    if columns is None:
        raise ValueError(f"{source}: empty file, expected a header line of column names")
    data = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    return {name: data[:, i] for i, name in enumerate(columns)}


def is_float(text: str) -> bool:
    """Whether ``float(text)`` parses."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_columns(path, **options) -> dict[str, np.ndarray]:
    """:func:`parse_columns` of a file; an unreadable file is a ValueError naming it."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot read it: {getattr(e, 'strerror', None) or e}") from None
    return parse_columns(text, str(path), **options)


def format_columns(columns: dict, comments=(), comment: str = "#") -> str:
    """The text of a column CSV: ``comment`` lines first, the header, then the rows (``repr``)."""
    names = list(columns)
    cols = [np.asarray(columns[n], dtype=float).tolist() for n in names]
    lengths = {len(c) for c in cols}
    if len(lengths) > 1:
        raise ValueError("columns differ in length: " + ", ".join(f"{n} {len(c)}" for n, c in zip(names, cols)))
    lines = [f"{comment} {c}" if c else comment for c in comments]
    lines.append(",".join(names))
    lines += [",".join(map(repr, row)) for row in zip(*cols)]
    return "\n".join(lines) + "\n"


def write_columns(path, columns: dict, comments=(), comment: str = "#") -> Path:
    """Write :func:`format_columns` to ``path`` (its folder made if missing)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(format_columns(columns, comments, comment))
    return path
