"""Results of a run: a time column and one column per recorded variable, ``component.variable``.

The files of a run in its output folder (:class:`ResultStream` writes them as the run goes,
:meth:`Result.to_csv` at once):

* ``results.csv``: a plain CSV, the header ``time,component.variable,...`` first, then one row
  per recorded communication point (``repr`` floats, so a file reads back bit for bit; written
  by :mod:`auvnav.cosim.csvformat`, the same text in C when a compiler is there). It loads
  with every usual reader's default arguments: ``fmpy.util.read_csv``, ``numpy.genfromtxt(path,
  names=True, delimiter=",")`` (which drops the dots of the names, as it does of any name),
  ``pandas.read_csv``, ``csv.DictReader``, and :meth:`Result.read_csv`.
* ``results.json``: the run's settings, its ``run_id``, ``status`` (``running`` while it runs,
  then ``ok``, ``failed``, ``diverged``, ``interrupted`` or ``stopped``), the timings, and what
  ties it to its csv: ``rows`` (data rows), ``csv_bytes`` and ``csv_sha256`` (the length and the
  SHA-256 of results.csv's first ``csv_bytes`` bytes: header and those rows), and ``last_time``
  (the time of the last of those rows; absent while there is none).

Both always belong to the same run and each is always a whole, valid file. The rows' text is
written as it is made (a block of records, or a chunk of the C step loop) to one of two hidden
files, ``.results.a.csv``/``.results.b.csv``, and published at most every
:attr:`ResultStream.PERIOD` (0.5 s) of wall time while the run goes, and at the end: the csv by a
rename (``os.replace`` of a hard link to the side file, complete up to that moment), then the
json by a rename. The other side then catches up by a copy from the one just published and is
written next, so the file being written is never the published one, and every publication ends
at a row (at a block of ``block`` records in the Python loop, at a chunk in the C one). The
order: at the start the old json is removed, the new csv (the header) published, then the new
json (status running, rows 0); at each publication the csv, then the json with the new rows and
digest; at the end the csv, then the final json. So a kill at any moment leaves either no json
(only in the instant between the first two renames), or a json whose digest is that of its
csv's first ``csv_bytes`` bytes: the whole csv, or, while running, all but the rows of the last
publication (a kill between its two renames). :func:`check_pair` checks that. There is no fsync:
a kill loses nothing that was renamed (and at most the last ``PERIOD`` of rows computed), a
power cut may lose more.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..columns import read_columns, write_columns
from ..thinning import Thinned  # noqa: F401  (re-exported: the master and the tests take it from here)
from . import csvformat, streamio

RESULTS_CSV = "results.csv"
RESULTS_JSON = "results.json"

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
        """Write results.csv (full float precision) and, beside it, the run's metadata as JSON
        with the csv's ``rows``, ``csv_bytes``, ``csv_sha256`` and ``last_time``, each by a rename
        (the old json removed first, then the csv, then the json)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        json_path = path.with_suffix(".json")
        _remove(json_path)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        write_columns(tmp, {"time": self.time, **self.columns})
        data = tmp.read_bytes()
        os.replace(tmp, path)
        write_json(json_path, {**self.meta, **csv_record(len(self.time), len(data), hashlib.sha256(data).hexdigest(),
                                                         self.time[-1] if len(self.time) else None)})
        return path

    @classmethod
    def read_csv(cls, path) -> Result:
        """A results.csv (and its JSON metadata, if beside it); ValueError naming the file and line.
        (Lines starting with ``#``, which the files of earlier versions began with, are skipped.)"""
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

def csv_record(rows: int, nbytes: int, digest: str, last_time=None) -> dict:
    """What results.json records of its csv: ``rows`` (data rows), ``csv_bytes`` and
    ``csv_sha256`` (the length and hex SHA-256 of the csv text so far) and ``last_time`` (the
    time of the last row, when there is one)."""
    rec = {"rows": int(rows), "csv_bytes": int(nbytes), "csv_sha256": digest}
    if last_time is not None:
        rec["last_time"] = float(last_time)
    return rec

def check_pair(out_dir) -> str:
    """Check that results.csv and results.json of ``out_dir`` belong to one run: the json's
    ``csv_sha256`` is the digest of the csv's first ``csv_bytes`` bytes, and the csv holds the
    json's ``rows`` data rows (a finished run) or those and the whole rows of one publication
    more (a run that was killed while running, between the csv's rename and the json's).
    Returns the state: ``empty`` (neither file), ``csv only`` (the instant between a run's first
    two renames), or the json's ``status``. ValueError naming the files and what differs
    otherwise."""
    out = Path(out_dir)
    csv, js = out / RESULTS_CSV, out / RESULTS_JSON
    if not csv.exists():
        if js.exists():
            raise ValueError(f"{js}: there is no {RESULTS_CSV} beside it")
        return "empty"
    if not js.exists():
        return "csv only"
    meta = json.loads(js.read_text(encoding="utf-8"))
    data = csv.read_bytes()
    n = meta.get("csv_bytes")
    if not isinstance(n, int) or n > len(data) or hashlib.sha256(data[:n]).hexdigest() != meta.get("csv_sha256"):
        raise ValueError(f"{csv} and {js} are not of the same run: the json's csv_sha256 is not the digest "
                         f"of the csv's first {n} bytes")
    rows_in, rows_after = data[:n].count(b"\n") - 1, data[n:].count(b"\n")
    if rows_in != meta.get("rows"):
        raise ValueError(f"{js}: rows {meta.get('rows')}, but its {n} bytes of {csv} hold {rows_in}")
    if len(data) > n and (meta.get("status") != "running" or not data.endswith(b"\n")):
        raise ValueError(f"{csv} has {len(data) - n} bytes ({rows_after} whole rows) past the {rows_in} rows "
                         f"that {js} (status {meta.get('status')}) describes")
    return meta.get("status", "")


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
    ``close(meta) -> Result``. ``keep``: only the columns of these names (the Result has no
    other), each block's kept as contiguous columns (one copy), e.g. a sweep's worker that needs
    only what its figures read.
    """

    def __init__(self, names: list[str], keep=None):
        self.names = list(names)
        #: the indices of the kept columns (None: every column)
        self.kept = None if keep is None else [i for i, n in enumerate(self.names) if n in keep]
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
        self._blocks.append((times, block if self.kept is None else block.T[self.kept]))
        self._n_blocks += len(times)

    def _flush(self) -> None:
        """The records appended one by one so far become a block (the same list keeps taking
        ``append``)."""
        if self.records:
            r = Result.from_records(self.records, self.names, {})
            if self.kept is not None:
                block = np.array([r.columns[self.names[i]] for i in self.kept]).reshape(len(self.kept), len(r))
            else:
                block = np.column_stack([r.columns[n] for n in self.names]) if self.names else np.empty((len(r), 0))
            self._blocks.append((r.time, block))
            self._n_blocks += len(r)
            self.records.clear()

    def __len__(self) -> int:
        return self._n_blocks + len(self.records)

    def close(self, meta: dict) -> Result:
        if self.kept is not None:
            return self._close_kept(meta)
        if not self._blocks:
            return Result.from_records(self.records, self.names, meta)
        self._flush()
        time = np.concatenate([t for t, _ in self._blocks])
        data = np.vstack([b for _, b in self._blocks])
        return Result(time, {name: data[:, i] for i, name in enumerate(self.names)}, dict(meta))

    def _close_kept(self, meta: dict) -> Result:
        self._flush()
        names = [self.names[i] for i in self.kept]
        if not self._blocks:
            return Result(np.empty(0), {n: np.empty(0) for n in names}, dict(meta))
        if len(self._blocks) == 1:
            time, data = self._blocks[0]
        else:
            time = np.concatenate([t for t, _ in self._blocks])
            data = np.concatenate([b for _, b in self._blocks], axis=1)
        return Result(time, {n: data[j] for j, n in enumerate(names)}, dict(meta))


def _flat(record) -> list:
    """One record ``(t, values, values, ...)`` as one flat list of floats."""
    row = [record[0]]
    for part in record[1:]:
        row.extend(part)
    return row


class ResultStream:
    """The master's record sink that streams results.csv and results.json into ``out_dir`` (the
    module docstring): the records are made into results.csv's text in blocks of ``block``
    records (a run of any length holds at most one block of records as Python objects) or, from
    the C step loop, a chunk at a time, and published at most every ``period`` seconds of wall
    time while the run goes (0: after every block or chunk), and at the end. ``keep``: also keep
    the values as float64 arrays (8 bytes a value) for the Result that :meth:`close` returns
    (the run summary and plots need them): True every column, a collection of names only those,
    False none (the Result has the metadata and no rows). ``thin``: keep at most about that many
    rows of them (:class:`Thinned`: every k-th row, k a power of 2, and the last; for drawing a
    long run in bounded memory), None every row. ``observe``: callables given every block as one
    array (rows, 1 + len(names)), the time first and the columns in the order of ``names``, e.g.
    the online figures of merit (:class:`auvnav.online.OnlineFigures`). ``text``: what makes a
    block's rows into results.csv's bytes, e.g. :func:`csvformat.repr_rows`; None the C
    formatter when there is one (:func:`csvformat.row_writer`), the same bytes. ``background``:
    the text, its digest, the writes and the publications run in a thread of their own
    (:class:`~auvnav.cosim.streamio.Worker`) beside the step loop; None: from the first
    :meth:`append_block` on (the C step loop, which releases the GIL while it steps) when the
    C formatter makes the text (it releases the GIL too), not for the Python loop's records
    (whose loop holds the GIL: a thread there cost 1.28x against 1.14x without, docs/benchmarks.md
    section 8).

    The sink protocol of the master: ``append(record)``, ``len()``, ``start(meta)`` once after
    initialization (publishes the empty csv and the json of status running), ``drain()`` at the
    end of the step loop (everything handed over is written; a write's OSError raised there) and
    ``close(meta)`` (publishes the rest and the final json; returns the Result, its
    ``meta["rows"]`` the number of rows written). A sink that was never started (the run failed
    before) leaves the folder as it was.
    """

    BLOCK = 1000
    #: seconds of wall time between two publications while the run goes
    PERIOD = 0.5
    _SIDES = (".results.a.csv", ".results.b.csv")

    def __init__(self, out_dir, names, *, block: int = BLOCK, keep: bool = True, run_id: str | None = None,
                 thin: int | None = None, observe=(), text=None, period: float = PERIOD, background=None):
        self.out = Path(out_dir)
        self.names = list(names)
        self.block = int(block)
        self.period = float(period)
        if keep is True:
            keep = self.names
        self.keep = [0] + [1 + self.names.index(n) for n in (keep or ()) if n in self.names] if keep else None
        self.run_id = run_id or uuid.uuid4().hex
        self.csv = self.out / RESULTS_CSV
        self.json = self.out / RESULTS_JSON
        self.records: list = []
        self.observe = list(observe)
        self._handed = 0             # records made into blocks (handed to the writing)
        self._started = False
        # the kept values: Thinned rows, or (no thinning) the blocks themselves, joined by close()
        self._kept = Thinned(len(self.keep), thin) if self.keep and thin is not None else None
        self._kept_blocks: list[np.ndarray] | None = [] if self.keep and thin is None else None
        self._text = text            # the rows' text (csvformat.row_writer when None), set by start()
        self._background = background
        self._worker = None
        self._here = None            # the step loop thread's own formatter (_text_here)
        # the writing's state (the worker thread's while there is one)
        self._fds: list[int] = []
        self._have = [0, 0]          # bytes each side file holds
        self._side = 0               # the side being written (the other one is published)
        self._sha = hashlib.sha256()
        self._bytes = 0              # text written: header and rows
        self._n = 0                  # rows written
        self._published = 0          # bytes of the csv published last
        self._published_at = 0.0
        self._last_time = None

    def __len__(self) -> int:
        return self._handed + len(self.records)

    def append(self, record) -> None:
        r = self.records
        r.append(record)
        if len(r) >= self.block:
            self._publish()

    def start(self, meta: dict) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        head = (",".join(["time", *self.names]) + "\n").encode("utf-8")
        if self._text is None:
            self._text = csvformat.row_writer(len(self.names) + 1)
        for name in self._SIDES:
            # a killed run's side files: results.csv may be a hard link to one of them, so they
            # are unlinked, not truncated (opening one with O_TRUNC would empty that results.csv
            # while its results.json still describes it)
            _remove(self.out / name)
        for name in self._SIDES:
            fd = os.open(self.out / name, os.O_RDWR | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0), 0o666)
            self._fds.append(fd)
            streamio.write_all(fd, head)
        self._have = [len(head), len(head)]
        self._sha.update(head)
        self._bytes = len(head)
        _remove(self.json)
        self.meta = {**meta, "run_id": self.run_id, "csv": RESULTS_CSV}
        self._publish_now()
        self._started = True
        if self._background:
            self._worker = streamio.Worker(self._write)

    def _record(self, meta: dict) -> dict:
        """``meta`` with what ties it to the csv published so far (:func:`csv_record`)."""
        return {**meta, **csv_record(self._n, self._bytes, self._sha.hexdigest(), self._last_time)}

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
        chunks this way). Written as one block (the arrays are not kept: the text is made from
        a copy)."""
        times, block = np.asarray(times, dtype=float), np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape != (len(times), len(self.names)):
            raise ValueError(f"a block of {len(times)} records needs the shape ({len(times)}, {len(self.names)}), "
                             f"got {block.shape}")
        self._publish()
        if self._background is None and self._started:     # the C step loop's first chunk: the thread
            self._background = isinstance(self._text, csvformat.CRows)
            if self._background:
                self._worker = streamio.Worker(self._write)
        self._hand(np.column_stack([times, block]))

    def _publish(self) -> None:
        if not self._started or not self.records:
            return
        rows = [_flat(r) for r in self.records]
        self._hand(np.array(rows, dtype=float).reshape(len(rows), len(self.names) + 1))
        self.records.clear()          # the same list: the master may hold its bound append

    def _hand(self, block: np.ndarray) -> None:
        """The rows (time, values...) to the kept values and the observers here, and to the
        writing (:meth:`_write`, in the worker thread when there is one)."""
        if not self._started or not len(block):
            return
        for see in self.observe:
            see(block)
        kept = block if len(self.keep or ()) == block.shape[1] else block[:, self.keep] if self.keep else None
        if self._kept is not None:
            self._kept.add(kept)
        elif self._kept_blocks is not None:
            self._kept_blocks.append(kept)          # the block's own array (the writing only reads it)
        self._handed += len(block)
        if self._worker is not None:
            self._worker.put(block, self._text_here)
        else:
            self._write(block)

    def _text_here(self, block: np.ndarray) -> tuple:
        """The rows' text made in the caller's thread (its own formatter, the same bytes), for
        the writer thread to write when it is behind: (text, rows, last time)."""
        if self._here is None:
            self._here = csvformat.CRows(len(self.names) + 1)
        return self._here(block), len(block), float(block[-1, 0])

    def _write(self, block) -> None:
        """Write the rows' text to the side file being written and, when ``period`` has passed
        since the last publication, publish it. ``block``: the rows, or their text already made
        (:meth:`_text_here`). The text is ``repr`` of every value as a Python float (full
        precision): in C (:class:`csvformat.CRows`) when it is available, else by Python's
        ``repr`` of ``block.tolist()`` (never of the records' own objects: a numpy scalar's repr
        is not a number)."""
        if isinstance(block, tuple):
            text, n, last = block
        else:
            text = self._text.view(block) if isinstance(self._text, csvformat.CRows) else self._text(block)
            n, last = len(block), float(block[-1, 0])
        streamio.write_all(self._fds[self._side], text)
        self._sha.update(text)
        self._bytes += len(text)
        self._have[self._side] = self._bytes
        self._n += n
        self._last_time = last
        if time.monotonic() - self._published_at >= self.period:
            self._publish_now()

    def _publish_now(self) -> None:
        """results.csv by a rename of a hard link to the side being written, then results.json;
        the other side catches up (a copy from the one just published) and is written next."""
        self._link(self._side)
        write_json(self.json, self._record(self.meta))
        self._published = self._bytes
        self._published_at = time.monotonic()
        other = self._side ^ 1
        streamio.copy_range(self._fds[self._side], self._fds[other], self._have[other], self._bytes - self._have[other])
        self._have[other] = self._bytes
        self._side = other

    def drain(self) -> None:
        """Wait until everything handed over is written (the worker thread ends; what comes
        after is written here); the error of a write, if one failed."""
        worker, self._worker = self._worker, None
        self._background = bool(self._background)
        if worker is not None:
            worker.join()

    def close(self, meta: dict) -> Result:
        if not self._started:
            return Result.from_records([], self.names, meta)
        try:
            self._publish()
            self.drain()
            if self._bytes > self._published:
                self._link(self._side)
        finally:
            self.drain()
            for fd in self._fds:
                os.close(fd)
            self._fds = []
            for name in self._SIDES:
                _remove(self.out / name)          # results.csv keeps its own name of the published one
        self.meta = self._record({**meta, "run_id": self.run_id, "csv": RESULTS_CSV})
        write_json(self.json, self.meta)
        if not self.keep:
            return Result(np.empty(0), {n: np.empty(0) for n in self.names}, self.meta)
        meta = self.meta
        if self._kept is not None:
            data = self._kept.rows()
            if self._kept.stride > 1:
                meta = dict(self.meta, kept_every=self._kept.stride)
        else:
            blocks = self._kept_blocks
            data = blocks[0] if len(blocks) == 1 else np.concatenate(blocks) if blocks else np.empty((0, len(self.keep)))
            self._kept_blocks = []
        return Result(data[:, 0], {self.names[j - 1]: data[:, i] for i, j in enumerate(self.keep) if j}, meta)
