"""Results of a run: a time column and one column per recorded variable, ``component.variable``."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..columns import read_columns, write_columns


@dataclass
class Result:
    time: np.ndarray
    columns: dict[str, np.ndarray]
    meta: dict = field(default_factory=dict)

    @classmethod
    def from_records(cls, records, names, meta) -> Result:
        """From the master's records: per communication point a tuple ``(t, values, values, ...)``
        of the time and one sequence per block of columns, flattened here in the order of ``names``."""
        n = len(records)
        if n:
            parts = [np.array([r[j] for r in records], dtype=float).reshape(n, -1) for j in range(1, len(records[0]))]
            data = np.hstack(parts) if parts else np.empty((n, 0))
        else:
            data = np.empty((0, len(names)))
        if data.shape[1] != len(names):
            raise ValueError(f"records hold {data.shape[1]} values a row, expected {len(names)} (one per name)")
        time = np.array([r[0] for r in records], dtype=float)
        return cls(time, {name: data[:, i] for i, name in enumerate(names)}, dict(meta))

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column '{name}' in the results (columns: {', '.join(self.columns)})") from None

    def __contains__(self, name: str) -> bool:
        return name == "time" or name in self.columns

    def __len__(self) -> int:
        return len(self.time)

    def to_csv(self, path) -> Path:
        """Write results.csv (full float precision) and, beside it, the run's metadata as JSON."""
        path = write_columns(path, {"time": self.time, **self.columns})
        path.with_suffix(".json").write_text(json.dumps(self.meta, indent=2, default=str) + "\n")
        return path

    @classmethod
    def read_csv(cls, path) -> Result:
        """A results.csv (and its JSON metadata, if beside it); ValueError naming the file and line."""
        path = Path(path)
        cols = read_columns(path)
        if next(iter(cols)) != "time":
            raise ValueError(f"{path}: the first column must be 'time', got {next(iter(cols))!r}")
        meta_path = path.with_suffix(".json")
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        time = cols.pop("time")
        return cls(time, cols, meta)


class ResultRows:
    """The master's record sink that keeps every record in memory; :meth:`close` makes the Result.

    ``append((t, values, values, ...))`` takes one communication point (the sequences are kept,
    not copied: the master makes fresh ones every step). ``append_block(times, block)`` takes
    many at once, as the C step loop hands them over: ``times`` of shape (n,) and ``block`` of
    shape (n, len(names)), each row the values of one record flattened in the order of ``names``
    (kept, not copied). The two may alternate; the records stay in the order they came. A sink
    that streams to a file instead offers the same ``append``, ``append_block``, ``__len__`` and
    ``close(meta) -> Result``.
    """

    def __init__(self, names: list[str]):
        self.names = list(names)
        self.records: list[tuple] = []
        self.append = self.records.append    # the step loop's call: a bound list.append, no Python frame
        self._blocks: list[tuple[np.ndarray, np.ndarray]] = []   # earlier records and blocks, in order
        self._n_blocks = 0

    def append_block(self, times, block) -> None:
        times, block = np.asarray(times, dtype=float), np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape != (len(times), len(self.names)):
            raise ValueError(f"a block of {len(times)} records needs the shape ({len(times)}, {len(self.names)}), "
                             f"got {block.shape}")
        self._flush()
        self._blocks.append((times, block))
        self._n_blocks += len(times)

    def _flush(self) -> None:
        """The records appended one by one so far become a block (the same list keeps taking
        ``append``)."""
        if self.records:
            r = Result.from_records(self.records, self.names, {})
            self._blocks.append((r.time, np.column_stack([r.columns[n] for n in self.names])
                                 if self.names else np.empty((len(r), 0))))
            self._n_blocks += len(r)
            self.records.clear()

    def __len__(self) -> int:
        return self._n_blocks + len(self.records)

    def close(self, meta: dict) -> Result:
        if not self._blocks:
            return Result.from_records(self.records, self.names, meta)
        self._flush()
        time = np.concatenate([t for t, _ in self._blocks])
        data = np.vstack([b for _, b in self._blocks])
        return Result(time, {name: data[:, i] for i, name in enumerate(self.names)}, dict(meta))
