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
    def from_rows(cls, times, rows, components, names, meta) -> Result:
        """From the master's rows: per communication point a flat sequence of values, or a tuple
        of per-component lists (flattened here, in the order of ``names``)."""
        if rows and isinstance(rows[0], tuple):
            parts = [np.array([r[j] for r in rows], dtype=float).reshape(len(rows), -1) for j in range(len(rows[0]))]
            data = np.hstack(parts) if parts else np.empty((len(rows), 0))
        else:
            data = np.array(rows, dtype=float) if rows else np.empty((0, len(names)))
        return cls(np.array(times, dtype=float), {n: data[:, i] for i, n in enumerate(names)}, dict(meta))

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
