"""Processes racing and dying (docs/reliability.md): two runs into one --out folder, two runs on one
fresh build folder, and the fault injection: a run killed (SIGKILL) at ten random points, after
each of which results.csv and results.json parse and belong to the same run (the json's digest is
that of the csv, whole or but its last block). Child processes:
these tests are about processes."""

import json
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim.build import discover_slaves
from auvnav.cosim.master import simulate_system
from auvnav.cosim.results import Result, ResultStream, check_pair
from reliability import CIRCLING, CIRCLING_ARGS, POOL, check_row, popen_cli

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow


def _run(fmu_dir, out, *extra):
    return popen_cli("run", POOL, "--build-dir", fmu_dir, "--out", out, "--no-plots", *CIRCLING_ARGS, *extra)


def consistent(out: Path, ref: Result | None = None) -> str:
    """Assert results.csv and results.json of ``out`` parse and belong to one run: the json's
    ``csv_sha256`` is the digest of the csv's first ``csv_bytes`` bytes (all of them when the run
    ended; while it was running all, or all but the rows of its last publication, whole blocks of
    the Python loop) and its ``rows`` are the rows in them. The state."""
    csv, js = out / "results.csv", out / "results.json"
    state = check_pair(out)                      # the digest and the rows (ValueError otherwise)
    if state == "empty":
        return state
    r = Result.read_csv(csv)                    # parses (ValueError naming the line otherwise)
    assert csv.read_text().startswith("time,")  # a plain CSV, the header first
    if ref is not None:                          # the rows are the run's own, bit for bit
        n = len(r)
        assert np.array_equal(r.time, ref.time[:n]) and all(np.array_equal(r[c], ref[c][:n]) for c in ref.columns)
    if state == "csv only":
        return state                             # the instant between the first two renames of a run
    meta = json.loads(js.read_text())
    assert meta["run_id"]
    if state == "running":
        assert meta["rows"] % ResultStream.BLOCK == 0, f"{meta['rows']} rows: not whole blocks"
        assert len(r) >= meta["rows"] and (len(r) - meta["rows"]) % ResultStream.BLOCK == 0, (len(r), meta["rows"])
        return "running, empty" if len(r) == 0 else "running"
    assert meta["rows"] == len(r) and meta["csv_bytes"] == csv.stat().st_size
    assert meta["last_time"] == r.time[-1]
    return meta["status"]


def _json_run_id(out: Path) -> str | None:
    try:
        return json.loads((out / "results.json").read_text()).get("run_id")
    except (OSError, ValueError):
        return None


@pytest.mark.slow
def test_a_run_killed_at_ten_random_points_leaves_results_that_agree_and_parse(fmu_dir, tmp_path):
    out = tmp_path / "out"
    stop = "720"
    ref = simulate_system(POOL, build_dir=fmu_dir, stop_time=float(stop), echo_log=False, parameters=CIRCLING)
    p = _run(fmu_dir, out, "--stop-time", "20")           # a finished run first: an old pair to replace
    assert p.wait(timeout=300) == 0
    assert consistent(out, ref) == "ok"
    rng = random.Random(20240611)
    states = []
    last_id = _json_run_id(out)
    for kill in range(10):
        p = _run(fmu_dir, out, "--stop-time", stop)
        if kill % 3 == 0:                                   # anywhere in the start-up
            time.sleep(rng.uniform(0.0, 1.5))
        else:                                               # anywhere once the run streams
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and p.poll() is None:
                try:
                    if json.loads((out / "results.json").read_text()).get("run_id") != last_id:
                        break
                except (OSError, ValueError):
                    pass
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 3.0))
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=60)
        states.append(consistent(out, ref))
        last_id = _json_run_id(out) or last_id
    assert len(states) == 10
    check_row("2.2", 0, "")
    # the kills did land inside runs that were streaming (not only before or after them)
    assert sum(s.startswith("running") for s in states) >= 5, states
    # and a run after all that is whole
    p = _run(fmu_dir, out, "--stop-time", "20")
    assert p.wait(timeout=300) == 0 and consistent(out, ref) == "ok"


def test_two_runs_into_one_out_folder(fmu_dir, tmp_path):
    out = tmp_path / "out"
    a = _run(fmu_dir, out, "--stop-time", "288")
    b = _run(fmu_dir, out, "--stop-time", "288", "--seed", "2")
    (ca, _, ea), (cb, _, eb) = [(p.wait(timeout=300), *p.communicate()) for p in (a, b)]
    codes = sorted([ca, cb])
    assert codes == [0, 1], (ca, ea, cb, eb)
    refused = ea if ca else eb
    check_row("2.1", 1, refused)
    assert consistent(out) == "ok"
    r = Result.read_csv(out / "results.csv")
    assert len(r) == 12801 and np.all(np.diff(r.time) > 0)


def test_two_runs_share_a_fresh_build_folder(tmp_path):
    build = tmp_path / "build"
    procs = [popen_cli("run", POOL, "--build-dir", build, "--out", tmp_path / f"out{i}", "--no-plots",
                       "--stop-time", "2") for i in range(2)]
    results = [(p.wait(timeout=600), *p.communicate()) for p in procs]
    check_row("2.3", max(c for c, _, _ in results), "".join(e for _, _, e in results))
    assert [c for c, _, _ in results] == [0, 0], results
    a, b = (Result.read_csv(tmp_path / f"out{i}" / "results.csv") for i in range(2))
    assert np.array_equal(a["navigator.x"], b["navigator.x"])
    assert sorted(p.stem for p in build.glob("*.fmu")) == sorted(discover_slaves())
    assert not list(build.glob("*.tmp"))


def test_a_new_run_killed_as_it_starts_leaves_the_killed_runs_pair_whole(tmp_path, monkeypatch):
    """A run killed while streaming leaves its side files, results.csv a hard link to one of them.
    The next run into that folder, killed right after opening its side files (before it removes
    the old results.json), must leave that old pair agreeing: it used to open the sides with "w",
    which emptied the inode the old results.csv still was, under a json that described 2 blocks."""
    from auvnav.cosim import results

    old = ResultStream(tmp_path, ["a"], block=2, period=0, background=False)
    old.start({"status": "running"})
    for k in range(5):
        old.append((k * 0.1, [float(k)]))
    assert check_pair(tmp_path) == "running"            # killed here: no close, the sides stay

    class Killed(BaseException):
        pass

    real_remove = results._remove

    def remove(path):
        if Path(path).name == results.RESULTS_JSON:     # the instant before the old json goes
            raise Killed
        real_remove(path)

    monkeypatch.setattr(results, "_remove", remove)
    with pytest.raises(Killed):
        ResultStream(tmp_path, ["a"], block=2, period=0).start({"status": "running"})
    assert check_pair(tmp_path) == "running"
    assert (tmp_path / "results.csv").read_text().splitlines()[:5] == ["time,a", "0.0,0.0", "0.1,1.0", "0.2,2.0",
                                                                     "0.30000000000000004,3.0"]
