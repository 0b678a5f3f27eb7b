"""Results of a run: a time column and one column per recorded variable, ``component.variable``.

The files of a run in its output folder (:class:`ResultStream` writes them as the run goes,
:meth:`Result.to_csv` at once):

* ``results.csv``: a comment line ``# auvnav results, run <run id> ...``, the header ``time,
  component.variable, ...`` and one row per recorded communication point (``repr`` floats, so a
  file reads back bit for bit). Read it with :meth:`Result.read_csv` (or any CSV reader told that
  ``#`` starts a comment, e.g. ``pandas.read_csv(path, comment="#")``).
* ``results.json``: the run's settings, its ``run_id`` (the same as the csv's), ``status``
  (``running`` while it runs, then ``ok``, ``failed``, ``diverged``, ``interrupted`` or
  ``stopped``), ``rows`` and the timings.

Both always belong to the same run and each is always a whole, valid file. The csv is replaced
by a rename at the end of every block (``os.replace`` of a hard link to a file that is complete
up to that block: two hidden files ``.results.a.csv``/``.results.b.csv`` take turns, each
catching up by the block it lags before it is linked as results.csv, so the file being written
is never the one published); the json by a rename as well. The order: at the start the old json
is removed, the new csv (comment and header) published, then the new json (status running); at
each block end the csv; at the end the csv, then the final json. So a kill at any moment leaves
either no json (only in the instant between the first two renames), or a json whose run id is the
csv's, with a csv of whole blocks (``rows`` in the final json equals the csv's). There is no
fsync: a kill loses nothing that was renamed, a power cut may.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..columns import read_columns, write_columns

RESULTS_CSV = "results.csv"
RESULTS_JSON = "results.json"
_RUN_ID = re.compile(r"^# auvnav results, run ([0-9a-f]+)")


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
        """Write results.csv (full float precision) and, beside it, the run's metadata as JSON,
        each by a rename (the old json removed first, then the csv, then the json). The csv's
        comment line carries ``meta["run_id"]`` when the metadata has one."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        json_path = path.with_suffix(".json")
        _remove(json_path)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        run_id = self.meta.get("run_id")
        write_columns(tmp, {"time": self.time, **self.columns}, comments=[_comment(run_id)] if run_id else [])
        os.replace(tmp, path)
        write_json(json_path, self.meta)
        return path

    @classmethod
    def read_csv(cls, path) -> Result:
        """A results.csv (and its JSON metadata, if beside it); ValueError naming the file and line.
        (:func:`csv_run_id` gives the run id of its comment line.)"""
        path = Path(path)
        cols = read_columns(path, comment="#")
        if next(iter(cols)) != "time":
            raise ValueError(f"{path}: the first column must be 'time', got {next(iter(cols))!r}")
        meta_path = path.with_suffix(".json")
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8")) if meta_path.exists() else {}
        except (OSError, UnicodeDecodeError, ValueError) as e:
            raise ValueError(f"{meta_path}: cannot read it: {e}") from None
        time = cols.pop("time")
        return cls(time, cols, meta)


def _comment(run_id: str) -> str:
    return f"auvnav results, run {run_id} (its results.json has the same run_id)"


def csv_run_id(path) -> str | None:
    """The run id of a results.csv's comment line (None if it has none)."""
    with open(path, encoding="utf-8", errors="replace") as f:
        m = _RUN_ID.match(f.readline())
    return m.group(1) if m else None


def write_json(path, data: dict) -> Path:
    """Write JSON by a rename (never a half-written file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def update_json(path, **items) -> dict:
    """Add ``items`` to a JSON file (by a rename); the new content."""
    path = Path(path)
    data = json.loads(path.read_text(encoding="utf-8"))
    data.update(items)
    write_json(path, data)
    return data


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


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



def _flat(record) -> list:
    """One record ``(t, values, values, ...)`` as one flat list of floats."""
    row = [record[0]]
    for part in record[1:]:
        row.extend(part)
    return row


class ResultStream:
    """The master's record sink that streams results.csv and results.json into ``out_dir`` in
    blocks of ``block`` records (the module docstring), so a run of any length holds at most one
    block of records as Python objects. ``keep``: also keep the values as float64 arrays (8 bytes
    a value) for the Result that :meth:`close` returns (the run summary and plots need them):
    True every column, a collection of names only those, False none (the Result has the
    metadata and no rows).

    The sink protocol of the master: ``append(record)``, ``len()``, ``start(meta)`` once after
    initialization (publishes the empty csv and the json of status running) and ``close(meta)``
    (publishes the rest and the final json; returns the Result). A sink that was never started
    (the run failed before) leaves the folder as it was.
    """

    BLOCK = 1000
    _SIDES = (".results.a.csv", ".results.b.csv")

    def __init__(self, out_dir, names, *, block: int = BLOCK, keep: bool = True, run_id: str | None = None):
        self.out = Path(out_dir)
        self.names = list(names)
        self.block = int(block)
        if keep is True:
            keep = self.names
        self.keep = [0] + [1 + self.names.index(n) for n in (keep or ()) if n in self.names] if keep else None
        self.run_id = run_id or uuid.uuid4().hex
        self.csv = self.out / RESULTS_CSV
        self.json = self.out / RESULTS_JSON
        self.records: list = []
        self._n = 0                  # records published
        self._started = False
        self._arrays: list[np.ndarray] = []
        self._kept: np.ndarray | None = None
        self._files = []
        self._lag = ""               # the text the other side still lacks
        self._side = 0

    def __len__(self) -> int:
        return self._n + len(self.records)

    def append(self, record) -> None:
        r = self.records
        r.append(record)
        if len(r) >= self.block:
            self._publish()

    def start(self, meta: dict) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        head = f"# {_comment(self.run_id)}\n" + ",".join(["time", *self.names]) + "\n"
        for name in self._SIDES:
            f = open(self.out / name, "w", encoding="utf-8", newline="")
            f.write(head)
            f.flush()
            self._files.append(f)
        if self.keep:
            h, every = meta.get("step_size"), meta.get("output_interval", 1)
            span = meta.get("stop_time", 0.0) - meta.get("start_time", 0.0)
            n = int(round(span / h)) // every + 2 if h else self.block
            # one contiguous column per name; pages are touched only as rows arrive
            self._kept = np.empty((n, len(self.keep)), order="F")
        _remove(self.json)
        self._link(0)
        self._side = 1
        self.meta = {**meta, "run_id": self.run_id, "csv": RESULTS_CSV}
        write_json(self.json, self.meta)
        self._started = True

    def _link(self, side: int) -> None:
        tmp = self.out / f".results.{os.getpid()}.link"
        _remove(tmp)
        try:
            os.link(self.out / self._SIDES[side], tmp)
        except OSError:                 # a file system without hard links: a copy (slower, as safe)
            shutil.copyfile(self.out / self._SIDES[side], tmp)
        os.replace(tmp, self.csv)

    def append_block(self, times, block) -> None:
        """Records as arrays: ``times`` (n) and ``block`` (n, names), one row per record with the
        values flattened as :meth:`append`'s records are (the master's C step loop hands its
        chunks this way). Published at once, in pieces of ``block`` records."""
        times, block = np.asarray(times, dtype=float), np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape != (len(times), len(self.names)):
            raise ValueError(f"a block of {len(times)} records needs the shape ({len(times)}, {len(self.names)}), "
                             f"got {block.shape}")
        self._publish()
        data = np.column_stack([times, block])
        for i in range(0, len(data), self.block):
            self._publish_array(data[i:i + self.block])

    def _publish(self) -> None:
        if not self._started or not self.records:
            return
        rows = [_flat(r) for r in self.records]
        self._publish_array(np.array(rows, dtype=float).reshape(len(rows), len(self.names) + 1), rows)
        self.records.clear()          # the same list: the master may hold its bound append

    def _publish_array(self, block: np.ndarray, rows: list | None = None) -> None:
        """Write the rows (time, values...) to the csv and publish it; ``rows`` the same as
        lists of floats if the caller has them (repr of a Python float: full precision)."""
        if not self._started or not len(block):
            return
        rows = block.tolist() if rows is None else rows
        text = "".join(",".join(map(repr, row)) + "\n" for row in rows)
        if self.keep:
            if len(self.keep) <= len(self.names):
                block = block[:, self.keep]
            end = self._n + len(rows)
            if end > len(self._kept):            # more records than the experiment's steps: grow
                grown = np.empty((len(self._kept) + max(end - len(self._kept), self.block), self._kept.shape[1]),
                                 order="F")
                grown[:self._n] = self._kept[:self._n]
                self._kept = grown
            self._kept[self._n:end] = block
        f = self._files[self._side]
        f.write(self._lag)
        f.write(text)
        f.flush()
        self._link(self._side)
        self._lag = text
        self._side ^= 1
        self._n += len(rows)

    def close(self, meta: dict) -> Result:
        if not self._started:
            return Result.from_records([], self.names, meta)
        self._publish()
        for f in self._files:
            f.close()
        for name in self._SIDES:
            _remove(self.out / name)          # results.csv keeps its own name of the published one
        self.meta = {**meta, "run_id": self.run_id, "csv": RESULTS_CSV, "rows": self._n}
        write_json(self.json, self.meta)
        if not self.keep:
            return Result(np.empty(0), {n: np.empty(0) for n in self.names}, self.meta)
        data = self._kept[:self._n]
        return Result(data[:, 0], {self.names[j - 1]: data[:, i] for i, j in enumerate(self.keep) if j},
                      self.meta)
