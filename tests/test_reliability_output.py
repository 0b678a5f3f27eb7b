"""Output written as the run goes, atomically and exclusively (docs/reliability.md): the --out folder
checked before anything runs, results.csv streamed in blocks with results.json of the same run,
every k-th step recorded, flat memory, a progress bar. In-process CLI runs and library calls."""

import json
import tracemalloc

import numpy as np
import pytest

from auvnav.cosim import locks
from auvnav.cosim.master import simulate_system
from auvnav.cosim.results import Result, ResultStream, check_pair
from reliability import CIRCLING, POOL, check_row, cli, run_args


def test_an_unusable_out_folder_is_refused_before_the_run(capsys, fmu_dir, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("in the way\n")
    for out in (blocker / "out", blocker):
        code, stdout, err = cli(capsys, *run_args(fmu_dir, out))
        check_row("2.4", code, err)
        assert "running pool" not in stdout             # refused before the simulation
        assert str(out) in err
    assert blocker.read_text() == "in the way\n"


def test_a_second_process_holding_the_out_folder_is_named(fmu_dir, tmp_path, capsys):
    import subprocess
    import sys

    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c",
                               "import sys, time; from auvnav.cosim.locks import output_lock\n"
                               "with output_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)",
                               str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        code, stdout, err = cli(capsys, *run_args(fmu_dir, out))
        check_row("2.1", code, err)
        assert f"pid {holder.pid}" in err and "running pool" not in stdout
    finally:
        holder.kill()
        holder.wait()
    code, stdout, err = cli(capsys, *run_args(fmu_dir, out, "--stop-time", "1"))
    assert code == 0, err                              # the kernel dropped the dead holder's lock


def test_locks_are_reentrant_in_a_process(tmp_path):
    with locks.output_lock(tmp_path / "o"):
        with locks.output_lock(tmp_path / "o"):
            pass
        with locks.build_lock(tmp_path / "b"), locks.build_lock(tmp_path / "b"):
            pass
    assert "pid" in (tmp_path / "o" / locks.RUN_LOCK).read_text()


def _same(a: Result, b: Result):
    assert list(a.columns) == list(b.columns)
    assert np.array_equal(a.time, b.time)
    for name in a.columns:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_streamed_results_are_the_run_bit_for_bit(fmu_dir, tmp_path):
    ref = simulate_system(POOL, build_dir=fmu_dir, stop_time=10.0, echo_log=False)
    out = tmp_path / "out"
    got = simulate_system(POOL, build_dir=fmu_dir, stop_time=10.0, echo_log=False,
                          sink=lambda names: ResultStream(out, names, block=64))
    _same(got, ref)
    on_disk = Result.read_csv(out / "results.csv")
    _same(on_disk, ref)
    meta = json.loads((out / "results.json").read_text())
    assert meta["run_id"] == on_disk.meta["run_id"] and check_pair(out) == "ok"
    assert meta["csv_bytes"] == (out / "results.csv").stat().st_size and meta["last_time"] == ref.time[-1]
    assert meta["status"] == "ok" and meta["rows"] == len(ref) == 445
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "results.json"]     # no side files left
    # out_dir= streams with the default block, and takes the folder's lock meanwhile
    got = simulate_system(POOL, build_dir=fmu_dir, stop_time=10.0, echo_log=False, out_dir=tmp_path / "o2")
    _same(Result.read_csv(tmp_path / "o2" / "results.csv"), ref)
    assert sorted(p.name for p in (tmp_path / "o2").iterdir()) == [locks.RUN_LOCK, "results.csv", "results.json"]
    # keeping only some columns in memory; results.csv still has all
    got = simulate_system(POOL, build_dir=fmu_dir, stop_time=10.0, echo_log=False,
                          sink=lambda names: ResultStream(tmp_path / "o3", names, keep=["navigator.x", "vehicle.x"]))
    assert list(got.columns) == ["navigator.x", "vehicle.x"] and np.array_equal(got["navigator.x"], ref["navigator.x"])
    _same(Result.read_csv(tmp_path / "o3" / "results.csv"), ref)


def test_output_interval_records_every_kth_step(capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--output-interval", "10"))
    check_row("2.6", code, err, out)
    r = Result.read_csv(tmp_path / "out" / "results.csv")
    ref = simulate_system(POOL, build_dir=fmu_dir, echo_log=False)
    assert len(r) == 321 and r.meta["output_interval"] == 10 and r.meta["step_size"] == 0.0225
    assert np.array_equal(r.time, ref.time[::10])
    for name in ref.columns:                           # the same run (the step stays 0.0225 s)
        assert np.array_equal(r[name], ref[name][::10]), name
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--output-interval", "0"))
    assert code == 2 and "--output-interval must be a whole number of steps >= 1" in err


def test_progress_bar_on_request_and_not_in_a_pipe(capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--stop-time", "20", "--progress"))
    assert code == 0 and "\r  [" in err and "t = " in err and " %)" in err
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--stop-time", "20"))
    assert code == 0 and "\r  [" not in err            # stderr is not a terminal here


@pytest.mark.slow
def test_the_stream_holds_at_most_one_block_in_memory(tmp_path):
    names = [f"c.v{i}" for i in range(24)]
    rec = (0.0, [0.1] * 12, [0.2] * 12)

    def peak(n):
        s = ResultStream(tmp_path / f"s{n}", names, keep=False)
        s.start({"step_size": 0.0225, "start_time": 0.0, "stop_time": n * 0.0225})
        tracemalloc.start()
        for k in range(n):
            s.append((k * 0.0225, *rec[1:]))
        s.close({})
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert len(Result.read_csv(tmp_path / f"s{n}" / "results.csv")) == n
        return p

    small, large = peak(5_000), peak(50_000)
    assert large < 1.3 * small, (small, large)         # ten times the rows, the same peak


@pytest.mark.slow
def test_a_long_run_streamed_without_keeping_has_flat_memory(fmu_dir, tmp_path):
    def peak(stop):
        tracemalloc.start()
        simulate_system(POOL, build_dir=fmu_dir, stop_time=stop, echo_log=False, parameters=CIRCLING,
                        sink=lambda names: ResultStream(tmp_path / f"o{stop}", names, keep=False))
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return p

    peak(9.0)                                          # imports and caches before measuring
    short, long = peak(36.0), peak(144.0)
    check_row("2.5", None, "")
    assert long < 1.3 * short, (short, long)
    assert len(Result.read_csv(tmp_path / "o144.0" / "results.csv")) == 6401
