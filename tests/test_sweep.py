"""Monte Carlo sweeps on Dask (auvnav/cosim/sweep.py, ``auvnav sweep``): rows and summary against
direct simulate_system runs, a failing combination, an existing cluster, an interrupted sweep.

What is tested here is the sweep's mechanics (rows, summary, failures, interrupts), not the
navigation: the runs stop at 20 s (past the 18 s from which rms_after_2_scans counts). One
local cluster of two worker processes serves the module; the interrupted sweep's command starts its
own (``--workers 2``), which is how run_sweep's own cluster is tested.
"""

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim.master import simulate_system
from auvnav.cosim.sweep import SweepError, combinations, parse_grid, read_runs, run_sweep, summarize
from auvnav.metrics import summary

REPO = Path(__file__).resolve().parents[1]
POOL = REPO / "systems" / "pool"


def direct(fmu_dir, seed, parameters, stop_time=None):
    r = simulate_system(POOL, build_dir=fmu_dir, seed=seed, parameters=parameters, stop_time=stop_time,
                        echo_log=False)
    return summary(r.time, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_parse_grid_and_combinations():
    grid = parse_grid(["navigator.mu=2,5", "navigator.lambda = 25, 50 ,100"])
    assert grid == {"navigator.mu": ["2", "5"], "navigator.lambda": ["25", "50", "100"]}
    combos = combinations(grid)
    assert len(combos) == 6 and combos[0] == {"navigator.mu": "2", "navigator.lambda": "25"}
    assert combos[-1] == {"navigator.mu": "5", "navigator.lambda": "100"}
    assert combinations({}) == [{}]
    for bad, match in (["mu=2,5"], "component.variable"), (["navigator.mu="], "empty"), \
                      (["navigator.mu=2,,5"], "empty"), (["navigator.mu=2", "navigator.mu=3"], "twice"), \
                      (["navigator.mu=2,2"], "repeated"):
        with pytest.raises(SweepError, match=match):
            parse_grid(bad)


def test_summary_statistics():
    rows = [{"combination": 0, "k": "1", "seed": s, "status": "ok", "rms_after_2_scans": v,
             "convergence_time": c, "wall_time": 1.0} for s, v, c in ((1, 0.1, 2.0), (2, 0.3, math.nan))]
    rows.append({"combination": 0, "k": "1", "seed": 3, "status": "failed", "rms_after_2_scans": math.nan,
                 "convergence_time": math.nan, "wall_time": 0.1})
    _, (s,) = summarize(rows, ["k"])
    assert (s["n_runs"], s["n_ok"], s["n_failed"], s["n_converged"]) == (3, 2, 1, 1)
    assert s["rms_after_2_scans_mean"] == pytest.approx(0.2)
    assert s["rms_after_2_scans_std"] == pytest.approx(np.std([0.1, 0.3], ddof=1))
    assert (s["rms_after_2_scans_min"], s["rms_after_2_scans_max"]) == (0.1, 0.3)
    assert s["convergence_time_mean"] == 2.0 and math.isnan(s["convergence_time_std"])
    assert s["wall_time_mean"] == 1.0                  # the failed run's time is not in it


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of two worker processes (each loads the FMUs itself), shared by the module."""
    import logging

    from distributed import LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                     scheduler_kwargs={"dashboard_address": ":0"}, silence_logs=logging.ERROR)
    yield c
    c.close()


STOP = 20.0


@pytest.mark.slow
def test_sweep_of_two_values_by_four_seeds_on_a_local_cluster(fmu_dir, tmp_path, cluster):
    grid = parse_grid(["navigator.mu=2,5"])
    seen = []
    sweep = run_sweep(POOL, seeds=range(1, 5), grid=grid, scheduler=cluster.scheduler_address, out_dir=tmp_path,
                      build_dir=fmu_dir, stop_time=STOP, progress=False, on_row=seen.append)
    assert sweep.workers == 2 and not sweep.interrupted and sweep.n_failed == 0
    assert len(seen) == 8
    rows = read_runs(tmp_path / "runs.csv")
    assert [(r["navigator.mu"], r["seed"]) for r in rows] == [(m, s) for m in ("2", "5") for s in (1, 2, 3, 4)]
    assert all(r["status"] == "ok" and r["message"] == "" and r["wall_time"] > 0 for r in rows)
    assert len({r["worker"] for r in rows}) == 2                  # both worker processes ran tasks
    assert all(r["worker"].split(":")[-1] != str(os.getpid()) for r in rows)

    ref = {(mu, s): direct(fmu_dir, s, {"navigator.mu": mu}, STOP) for mu in ("2", "5") for s in (1, 2, 3, 4)}
    for r in rows:
        d = ref[r["navigator.mu"], r["seed"]]
        for m in ("rms_after_2_scans", "rms_after_1_scan", "final_error", "convergence_time"):
            assert r[m] == d[m], (r["navigator.mu"], r["seed"], m)    # bit-identical runs
    summ = read_csv(tmp_path / "summary.csv")
    assert [s["navigator.mu"] for s in summ] == ["2", "5"]
    for s in summ:
        vals = np.array([ref[s["navigator.mu"], seed]["rms_after_2_scans"] for seed in (1, 2, 3, 4)])
        assert (int(s["n_runs"]), int(s["n_ok"]), int(s["n_failed"])) == (4, 4, 0)
        assert float(s["rms_after_2_scans_mean"]) == pytest.approx(vals.mean(), rel=1e-14)
        assert float(s["rms_after_2_scans_std"]) == pytest.approx(vals.std(ddof=1), rel=1e-12)
        assert float(s["rms_after_2_scans_min"]) == vals.min()
        assert float(s["rms_after_2_scans_max"]) == vals.max()
    # the gain matters on the pool: the thesis's mu = 5 and a gentler mu = 2 differ in error
    assert float(summ[0]["rms_after_2_scans_mean"]) != float(summ[1]["rms_after_2_scans_mean"])


@pytest.mark.slow
def test_failing_combination_is_recorded_and_the_sweep_finishes_on_an_existing_cluster(fmu_dir, tmp_path,
                                                                                        cluster):
    sweep = run_sweep(POOL, seeds=[1, 2], grid=parse_grid(["navigator.lambda=0,50"]),
                      scheduler=cluster.scheduler_address, out_dir=tmp_path, build_dir=fmu_dir,
                      stop_time=STOP, progress=False)
    assert sweep.workers == 2 and len(sweep.rows) == 4 and sweep.n_failed == 2
    rows = read_runs(tmp_path / "runs.csv")
    failed = [r for r in rows if r["status"] == "failed"]
    assert [(r["navigator.lambda"], r["seed"]) for r in failed] == [("0", 1), ("0", 2)]
    for r in failed:
        assert "navigator: initialization failed" in r["message"] and "lambda must be > 0" in r["message"]
        assert math.isnan(r["rms_after_2_scans"])
    ok = [r for r in rows if r["status"] == "ok"]
    assert ok[0]["rms_after_2_scans"] == direct(fmu_dir, 1, {"navigator.lambda": 50.0}, STOP)["rms_after_2_scans"]
    summ = read_csv(tmp_path / "summary.csv")
    assert [(s["n_ok"], s["n_failed"]) for s in summ] == [("0", "2"), ("2", "0")]
    assert summ[0]["rms_after_2_scans_mean"] == "nan"


@pytest.mark.slow
def test_cli_sweep_writes_rows_summary_and_plots(cli, fmu_dir, tmp_path, cluster):
    # in-process, on the module's cluster (the interrupted sweep below starts one with --workers)
    p = cli("sweep", "pool", "--seeds", "2", "--grid", "navigator.lambda=0,50", "--scheduler",
            cluster.scheduler_address, "--out", str(tmp_path), "--build-dir", str(fmu_dir), "--stop-time", str(STOP),
            "--no-progress")
    out, err = p.stdout, p.stderr
    assert p.returncode == 1, err                 # a sweep with failed runs is not a success
    assert "2 of 4 runs did not finish ok (0 diverged, 2 failed)" in err
    assert "4 runs, 2 failed" in out and "failed: navigator.lambda=0, seed 1: navigator: initialization failed" in out
    assert len(read_csv(tmp_path / "runs.csv")) == 4 and len(read_csv(tmp_path / "summary.csv")) == 2
    png = (tmp_path / "error_vs_navigator.lambda.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000


def test_cli_sweep_usage_errors(cli, tmp_path):
    for args, match in ((["pool", "--seeds", "0"], "--seeds must be >= 1"),
                        (["pool", "--seeds", "2", "--grid", "nosuch.mu=1,2"], "no component 'nosuch'"),
                        (["pool", "--seeds", "2", "--grid", "navigator.mu"], "component.variable=v1,v2")):
        p = cli("sweep", *args, "--out", str(tmp_path))
        err = p.stderr
        assert p.returncode == 2 and match in err, err


@pytest.mark.slow
def test_interrupted_sweep_keeps_the_finished_rows(fmu_dir, tmp_path):
    # A child process: a real Ctrl-C (SIGINT) to `python -m auvnav sweep`, through the console entry
    # point, on the cluster it starts with --workers. The child takes SIGINT's default action as a
    # terminal's foreground process does, even when this test run was started in the background
    # (`&`, nohup), which ignores SIGINT: an ignored signal would be inherited and the sweep run on.
    p = subprocess.Popen([sys.executable, "-m", "auvnav", "sweep", "pool", "--seeds", "200", "--workers", "2",
                          "--out", str(tmp_path), "--build-dir", str(fmu_dir), "--stop-time", str(STOP),
                          "--no-progress", "--no-plots"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = tmp_path / "runs.csv"
    deadline = time.monotonic() + 300          # generous for a loaded machine; the loop ends at row 3
    while time.monotonic() < deadline:
        if runs.exists() and len(runs.read_text().splitlines()) >= 4:   # header + 3 rows
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=180)
    assert p.returncode == 130, err
    rows = read_runs(runs)
    assert 3 <= len(rows) < 200 and all(r["status"] == "ok" for r in rows)
    assert [r["seed"] for r in rows] == sorted(r["seed"] for r in rows)
    assert "interrupted" in err
    (s,) = read_csv(tmp_path / "summary.csv")
    assert int(s["n_runs"]) == len(rows)


def test_the_grid_is_checked_before_the_cluster_starts(fmu_dir, tmp_path):
    """run_sweep refuses a grid past its limit (counted, no combination made), a variable its FMU
    does not have (the run's did-you-mean) and a value of the wrong type, before any cluster
    starts or any runs.csv is written."""
    from auvnav.cosim.grid import MAX_RUNS, count_runs

    big = {"navigator.lambda": [str(i) for i in range(1, 101)], "navigator.mu": [str(i) for i in range(1, 101)]}
    assert count_runs(big, 2) == 20000 > MAX_RUNS
    with pytest.raises(SweepError, match=r"^10000 combination\(s\) x 2 seed\(s\) = 20000 runs is more than the limit "
                                         r"of 10000 runs: narrow the grid, or pass --max-runs 20000 to run them all$"):
        run_sweep(POOL, seeds=[1, 2], grid={"navigator.mu": big["navigator.mu"]} | big, out_dir=tmp_path,
                  build_dir=fmu_dir, workers=1)
    with pytest.raises(SweepError, match="^navigator.muu: Navigator.fmu has no variable 'muu'; did you mean mu"):
        run_sweep(POOL, seeds=[1], grid={"navigator.muu": ["1"]}, out_dir=tmp_path, build_dir=fmu_dir, workers=1)
    with pytest.raises(SweepError, match="navigator.mu: expected a Real value, got 'fast'"):
        run_sweep(POOL, seeds=[1], grid={"navigator.mu": ["1", "fast"]}, out_dir=tmp_path, build_dir=fmu_dir,
                  workers=1)
    with pytest.raises(SweepError, match="navigator.x: is an output, only parameters and inputs can be set"):
        run_sweep(POOL, seeds=[1], grid={"navigator.x": ["1"]}, out_dir=tmp_path, build_dir=fmu_dir, workers=1)
    assert not (tmp_path / "runs.csv").exists()


def test_the_estimate_is_cells_x_seeds_x_the_time_of_a_run():
    from auvnav.cosim import ssp
    from auvnav.cosim.grid import COMPONENT_STEP_TIME, LOAD_TIME, estimate

    pool = ssp.read_system(POOL)                      # 72 s of 0.0225 s steps, 4 FMUs
    per_run = LOAD_TIME + 3200 * 4 * COMPONENT_STEP_TIME
    assert abs(per_run - 0.196) < 0.001               # the pool's measured cost on one worker (docs/benchmarks.md)
    assert estimate(pool, 1000, 2) == "~0.2 s a run on an idle core (3200 steps of 4 FMUs), ~98 s on 2 workers"
    assert estimate(pool, 100000, 1, stop_time=36.0) == "~0.13 s a run on an idle core (1600 steps of 4 FMUs), ~3.5 h on 1 worker"


#: the columns of runs.csv that say how and where a run ran, not what it computed
TIMING = ("wall_time", "cpu_time", "worker")


def _computed(path):
    """runs.csv as lists of text, without the timing columns."""
    rows = read_csv(path)
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


@pytest.mark.slow
def test_a_native_sweep_writes_the_runs_csv_of_the_python_sweep(fmu_dir, native_fmu_dir, tmp_path, cluster):
    """The same grid and seeds on the Python FMUs and on their native twins (several runs per task,
    each worker reusing its native instances through fmi2Reset): runs.csv and summary.csv equal as
    text, but for the timings; a failed run fails in both, each FMU giving its own words."""
    grid = parse_grid(["navigator.mu=2,5", "navigator.lambda=0,50"])
    common = dict(seeds=range(1, 4), grid=grid, scheduler=cluster.scheduler_address, build_dir=fmu_dir,
                  stop_time=STOP, progress=False)
    py = run_sweep(POOL, out_dir=tmp_path / "python", **common)
    nat = run_sweep(POOL, out_dir=tmp_path / "native", native=True, batch=4, **common)
    assert py.meta["batch"] == 1 and nat.meta["batch"] == 4 and nat.meta["native"]
    a, b = _computed(tmp_path / "python" / "runs.csv"), _computed(tmp_path / "native" / "runs.csv")
    assert len(a) == len(b) == 12
    assert [r["status"] for r in a] == [r["status"] for r in b] == ["failed"] * 3 + ["ok"] * 3 + ["failed"] * 3 + ["ok"] * 3
    for ra, rb in zip(a, b):
        if ra["status"] == "ok":
            assert ra == rb
        else:
            assert "lambda must be > 0" in ra.pop("message") and "lambda must be > 0" in rb.pop("message")
            assert ra == rb
    sa, sb = read_csv(tmp_path / "python" / "summary.csv"), read_csv(tmp_path / "native" / "summary.csv")
    assert [{k: v for k, v in s.items() if not k.startswith("wall_time")} for s in sa] == \
           [{k: v for k, v in s.items() if not k.startswith("wall_time")} for s in sb]
    # the navigation differs between the cells: equal files are not equal by accident
    assert len({r["rms_after_2_scans"] for r in a if r["status"] == "ok"}) == 6


def test_the_batch_size_keeps_dask_small_and_the_workers_busy():
    from auvnav.cosim.sweep import NATIVE_BATCH, batch_size

    assert batch_size(1000, 2, native=False) == 1                       # Python runs: one a task
    assert batch_size(1000, 2, native=True) == NATIVE_BATCH == 25       # 40 tasks, 20 a worker
    assert batch_size(64, 2, native=True) == 4                          # still 8 tasks a worker
    assert batch_size(3, 2, native=True) == 1


def test_the_last_round_of_a_native_sweep_goes_in_smaller_batches():
    """The runs in order, each once; the last round (a batch a worker) in quarter batches, so the
    workers end within a small task of each other; one worker or a short sweep: equal batches."""
    from auvnav.cosim.sweep import batches

    runs = list(range(1000))
    b = batches(runs, 25, 2)
    assert sum(b, []) == runs
    assert [len(x) for x in b] == [25] * 38 + [6] * 8 + [2]
    assert [len(x) for x in batches(runs, 25, 1)] == [25] * 40
    assert [len(x) for x in batches(runs[:90], 25, 2)] == [25, 25, 25, 15]
    assert batches(runs[:5], 1, 2) == [[i] for i in range(5)]


@pytest.mark.slow
def test_a_sweep_on_the_callers_client_leaves_it_open_and_its_workers_loaded(fmu_dir, tmp_path, cluster):
    """The caller owns the cluster and the client: two sweeps on it, the client still open after
    them, the workers' SystemsPlugin registered once and its loaded system reused by the second."""
    from distributed import Client

    from auvnav.cosim import workers

    digest = workers.ship(POOL, fmu_dir).digest

    def runs(client):
        return sum(i["runs"] for v in client.run(workers.loaded_systems).values() for i in v if i["digest"] == digest)

    with Client(cluster) as client:
        before = runs(client)
        for out in ("a", "b"):
            s = run_sweep(POOL, seeds=[1, 2, 3], client=client, out_dir=tmp_path / out, build_dir=fmu_dir,
                          stop_time=5.0, progress=False)
            assert s.n_failed == 0 and s.workers == 2
        assert client.status == "running" and runs(client) == before + 6
        loaded = client.run(workers.loaded_systems)
        assert all(sum(1 for i in v if i["digest"] == digest) <= 1 for v in loaded.values())
    assert _computed(tmp_path / "a" / "runs.csv") == _computed(tmp_path / "b" / "runs.csv")
