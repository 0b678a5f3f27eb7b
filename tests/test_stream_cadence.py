"""results.csv streamed by wall time (auvnav/cosim/results.py, ResultStream.PERIOD): a fast run
publishes at its start and end, not every block; the side files catch up by a copy; the writer
thread's bytes are the Python writer's; a write that fails reaches the caller and leaves the last
publication whole (docs/reliability.md, row 38.1)."""

import errno
import json
import os

import numpy as np
import pytest

from auvnav.cosim import csvformat, results, streamio
from auvnav.cosim.master import simulate_system
from auvnav.cosim.results import ResultRows, ResultStream, check_pair
from native_helpers import SYSTEMS
from reliability import check_row

CIRCLING = {"vehicle.turn1_stop": 1e9}
NAMES = ["a.x", "a.y", "b.z"]


def _rows(n: int, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    times = np.arange(1, n + 1) * 0.0225
    block = np.column_stack([rng.normal(size=n), np.repeat(rng.normal(size=n // 50 + 1), 50)[:n], np.zeros(n)])
    return times, block


def _text(times, block) -> bytes:
    head = (",".join(["time", *NAMES]) + "\n").encode()
    return head + csvformat.repr_rows(np.column_stack([times, block]))


def _count_csv_renames(monkeypatch) -> list:
    seen = []
    real = os.replace

    def replace(src, dst, *a, **k):
        if os.path.basename(os.fspath(dst)) == results.RESULTS_CSV:
            seen.append(dst)
        return real(src, dst, *a, **k)

    monkeypatch.setattr(results.os, "replace", replace)
    return seen


@pytest.mark.slow
def test_a_fast_c_loop_run_publishes_by_wall_time_not_every_block(fmu_dir, native_fmu_dir, tmp_path, monkeypatch):
    """The native pool, 288 s (12801 rows) in the C step loop: results.csv renamed at the start,
    at most once per PERIOD of the loop and at the end (the stream used to publish every 1000
    rows: 18 renames), and the file byte for byte Python's repr of the rows kept in memory."""
    kw = dict(build_dir=fmu_dir, fmu_dirs=[native_fmu_dir], echo_log=False, stop_time=288.0, parameters=CIRCLING)
    memory = simulate_system(SYSTEMS / "pool", **kw, sink=ResultRows)
    renames = _count_csv_renames(monkeypatch)
    streamed = simulate_system(SYSTEMS / "pool", **kw, out_dir=tmp_path / "o")
    assert streamed.meta["step_loop"] == "c" and streamed.meta["rows"] == len(memory) == 12801
    assert 2 <= len(renames) <= 2 + streamed.meta["wall_time"] / ResultStream.PERIOD, len(renames)
    rows = np.column_stack([memory.time, *memory.columns.values()])
    want = (",".join(["time", *memory.columns]) + "\n").encode() + csvformat.repr_rows(rows)
    assert (tmp_path / "o" / "results.csv").read_bytes() == want
    assert check_pair(tmp_path / "o") == "ok"
    assert not list((tmp_path / "o").glob(".results.*"))                   # no side file left
    check_row("38.1", None, "")


@pytest.mark.parametrize("background", [False, True])
def test_every_block_published_the_sides_catch_up_by_a_copy(tmp_path, monkeypatch, background):
    """period 0: a publication after every block, each followed by the other side's catch-up
    (os.copy_file_range, and by reads and writes where it fails): every published csv is a
    prefix of the run's text, its json the digest of it, and the end the whole text."""
    times, block = _rows(2600)
    want = _text(times, block)
    s = ResultStream(tmp_path, NAMES, block=100, period=0, background=background)
    s.start({"status": "running"})
    for i in range(0, 1200):                                   # the Python loop's records ...
        s.append((times[i], block[i, :2], [block[i, 2]]))
    s.drain()                                                  # (the thread's work done: a kill here)
    assert check_pair(tmp_path) == "running"
    meta = json.loads((tmp_path / "results.json").read_text())
    assert meta["rows"] == 1200 and (tmp_path / "results.csv").read_bytes() == want[:meta["csv_bytes"]]
    if hasattr(os, "copy_file_range"):                         # a file system without it
        def no_copy(*a, **k):
            raise OSError(errno.EXDEV, "Invalid cross-device link")
        monkeypatch.setattr(streamio.os, "copy_file_range", no_copy)
    for i in range(1200, 2600, 700):                           # ... then chunks of the C loop
        s.append_block(times[i:i + 700], block[i:i + 700])
    r = s.close({"status": "ok"})
    assert (tmp_path / "results.csv").read_bytes() == want and check_pair(tmp_path) == "ok"
    assert np.array_equal(r.time, times) and np.array_equal(r["a.x"], block[:, 0])


def test_a_slow_writer_is_helped_and_the_bytes_stay_the_same(tmp_path, monkeypatch):
    """The writer thread behind (its writes slowed): the step loop's thread makes the text of
    the chunks it cannot hand over at once; the file is the same text, in the same order."""
    import time

    times, block = _rows(6000, seed=9)
    real = streamio.write_all
    monkeypatch.setattr(streamio, "write_all", lambda fd, data: (time.sleep(0.02), real(fd, data)))
    helped = []
    s = ResultStream(tmp_path, NAMES, background=True)
    here = s._text_here
    s._text_here = lambda b: helped.append(len(b)) or here(b)
    s.start({})
    for i in range(0, 6000, 500):
        s.append_block(times[i:i + 500], block[i:i + 500])
    s.close({})
    assert helped and (tmp_path / "results.csv").read_bytes() == _text(times, block)


def test_a_write_that_fails_reaches_the_caller_and_the_last_publication_stays_whole(tmp_path, monkeypatch):
    """A disk that fills up in the writer thread: the OSError is raised in the caller's thread
    (at a later hand-over, at drain() or at close()), and what was published stays a pair."""
    times, block = _rows(4000, seed=3)
    s = ResultStream(tmp_path, NAMES, period=0, background=True)
    s.start({"status": "running"})
    s.append_block(times[:1000], block[:1000])
    s.drain()
    real, calls = streamio.write_all, []

    def full(fd, data):
        calls.append(1)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(streamio, "write_all", full)
    s._worker = streamio.Worker(s._write)                      # the thread again, as before drain()
    with pytest.raises(OSError, match="No space left"):
        for i in range(1000, 4000, 500):
            s.append_block(times[i:i + 500], block[i:i + 500])
        s.drain()
    assert len(calls) == 1                                     # nothing more written after it
    with pytest.raises(OSError, match="No space left"):
        s.close({"status": "failed"})
    monkeypatch.setattr(streamio, "write_all", real)
    assert check_pair(tmp_path) == "running"
    meta = json.loads((tmp_path / "results.json").read_text())
    assert meta["rows"] == 1000 and (tmp_path / "results.csv").read_bytes() == _text(times[:1000], block[:1000])
