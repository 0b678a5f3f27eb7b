"""Sweep workers that load a shipped system once and reuse its FMUs (auvnav/cosim/workers.py):
a reused instance against a fresh process bit for bit, a second build refused, and a sweep on a
real ``dask scheduler`` / ``dask worker`` cluster that needs no checkout and no build folder."""

import io
import json
import math
import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from auvnav.cli import main as cli_main
from auvnav.columns import read_columns
from auvnav.cosim import workers
from auvnav.cosim.master import simulate_system
from auvnav.cosim.paths import SYSTEMS_DIR
from auvnav.cosim.runrow import METRICS
from auvnav.cosim.sweep import read_runs, run_sweep
from auvnav.metrics import summary

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow

POOL = SYSTEMS_DIR / "pool"


def _fresh_process_run(fmu_dir, out, *args):
    """``auvnav run pool`` in a new interpreter: the reference of a never-reused instance."""
    p = subprocess.run([sys.executable, "-m", "auvnav", "run", "pool", "--build-dir", str(fmu_dir), "--out", str(out),
                        "--no-plots", *args], capture_output=True, text=True, timeout=300, cwd=out.parent)
    assert p.returncode == 0, p.stderr
    return read_columns(out / "results.csv")


def test_reused_instances_equal_a_fresh_process_bit_for_bit(fmu_dir, tmp_path):
    shipped = workers.ship(POOL, fmu_dir)
    cache = workers.SystemCache()
    loaded = cache.load(shipped)
    sim = loaded.sim
    # other parameters, another seed and reverberation first: state a reset must not carry over
    sim.run(seed=7, parameters={"navigator.mu": 2.0, "navigator.lambda": 500.0, "sonar.p_false_in": 0.2},
            stop_time=30.0)
    reused = sim.run(seed=2)
    reused_short = sim.run(seed=3, stop_time=9.0)
    assert sim.resets == 2 * len(sim.components)            # the instances were reset, not re-created
    assert cache.load(shipped) is loaded                     # kept by digest
    for result, args in ((reused, ("--seed", "2")), (reused_short, ("--seed", "3", "--stop-time", "9"))):
        fresh = _fresh_process_run(fmu_dir, tmp_path / f"fresh{args[1]}", *args)
        assert set(fresh) == {"time", *result.columns}
        assert np.array_equal(fresh["time"], result.time)
        for name, values in result.columns.items():
            assert np.array_equal(fresh[name], values), name


def test_a_shipped_row_equals_a_direct_run(fmu_dir):
    shipped = workers.ship(POOL, fmu_dir)
    cache = workers.SystemCache()
    rows = [workers.run_shipped(shipped, {"navigator.mu": "2"}, seed, 20.0, cache=cache) for seed in (1, 2, 1)]
    assert [r["status"] for r in rows] == ["ok"] * 3
    r = simulate_system(POOL, build_dir=fmu_dir, seed=1, parameters={"navigator.mu": 2.0}, stop_time=20.0,
                        echo_log=False)
    d = summary(r.time, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
    for row in (rows[0], rows[2]):
        assert row["rms_after_2_scans"] == d["rms_after_2_scans"] and row["final_error"] == d["final_error"]
    assert rows[1]["rms_after_2_scans"] != rows[0]["rms_after_2_scans"]


def test_a_failed_run_frees_its_instances_and_the_next_run_is_fresh(fmu_dir):
    shipped = workers.ship(POOL, fmu_dir)
    cache = workers.SystemCache()
    bad = workers.run_shipped(shipped, {"navigator.lambda": "0"}, 1, 5.0, cache=cache)
    assert bad["status"] == "failed" and "lambda must be > 0" in bad["message"]
    good = workers.run_shipped(shipped, {}, 1, 5.0, cache=cache)
    r = simulate_system(POOL, build_dir=fmu_dir, seed=1, stop_time=5.0, echo_log=False)
    assert good["status"] == "ok" and good["final_error"] == float(
        np.hypot(r["navigator.x"][-1] - r["vehicle.x"][-1], r["navigator.y"][-1] - r["vehicle.y"][-1]))


def test_a_second_build_of_a_loaded_fmu_is_refused(fmu_dir):
    shipped = workers.ship(POOL, fmu_dir)
    cache = workers.SystemCache()
    cache.load(shipped)
    # the same archive with the Navigator's GUID changed: what a rebuilt Navigator.fmu looks like
    src = zipfile.ZipFile(io.BytesIO(shipped.data))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.endswith("Navigator.fmu"):
                inner, fmu = zipfile.ZipFile(io.BytesIO(data)), io.BytesIO()
                with zipfile.ZipFile(fmu, "w") as z:
                    for i in inner.infolist():
                        d = inner.read(i)
                        if i.filename == "modelDescription.xml":
                            text = d.decode()
                            start = text.index('guid="') + 6
                            d = (text[:start] + "{00000000-0000-0000-0000-000000000000}"
                                 + text[text.index('"', start):]).encode()
                        z.writestr(i, d)
                data = fmu.getvalue()
            dst.writestr(info, data)
    other = workers.ShippedSystem("pool", out.getvalue(), "other-digest")
    row = workers.run_shipped(other, {}, 1, 2.0, cache=cache)
    assert row["status"] == "failed"
    assert "already loaded another build of Navigator.fmu" in row["message"] and "restart the workers" in row["message"]


def test_ship_names_a_missing_fmu(tmp_path):
    with pytest.raises(workers.CosimError, match="FMU for source"):
        workers.ship(POOL, tmp_path)


def test_pool_data_is_measured_against_its_truth_track(fmu_dir):
    shipped = workers.ship(SYSTEMS_DIR / "pool-data", fmu_dir)
    assert shipped.truth is not None and len(shipped.truth[0]) > 1000
    row = workers.run_shipped(shipped, {}, 1)
    # systems/pool-data/README.md: track RMS error after 18 s 0.193 ft (log seed 1)
    assert row["status"] == "ok" and round(row["rms_after_2_scans"], 3) == 0.193


def _wait_for(path: Path, timeout: float = 60.0) -> dict:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if path.exists() and path.stat().st_size > 0:
            try:
                return json.loads(path.read_text())
            except json.JSONDecodeError:
                pass
        time.sleep(0.2)
    raise TimeoutError(f"{path} not written in {timeout} s")


@pytest.mark.slow
def test_sweep_on_a_dask_cluster_without_checkout_or_build_folder(fmu_dir, tmp_path):
    """A real scheduler and two worker processes started in an empty folder with their own
    TMPDIR; the client's build folder is deleted once the sweep is submitted."""
    from distributed import Client

    where = tmp_path / "cluster"          # no checkout, no systems/, no build/
    private_tmp = tmp_path / "worker tmp"
    where.mkdir()
    private_tmp.mkdir()
    build = tmp_path / "client-build"
    shutil.copytree(fmu_dir, build)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    env["TMPDIR"] = str(private_tmp)
    exe = Path(sys.executable).parent / "dask"          # the `dask` command of this environment
    if not exe.is_file():
        pytest.skip(f"no dask command beside {sys.executable}")
    sched_file = where / "scheduler.json"
    procs = [subprocess.Popen([str(exe), "scheduler", "--scheduler-file", str(sched_file), "--port", "0",
                               "--no-dashboard",
                               "--host", "127.0.0.1"], cwd=where, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        address = _wait_for(sched_file)["address"]
        for i in (1, 2):
            procs.append(subprocess.Popen([str(exe), "worker", address,
                                           "--nthreads", "1", "--no-dashboard", "--name", f"w{i}",
                                           "--local-directory", str(private_tmp)],
                                          cwd=where, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            assert {os.path.realpath(d) for d in client.run(os.getcwd).values()} == {os.path.realpath(where)}
            deleted = []
            sweep = run_sweep(POOL, seeds=range(1, 7), scheduler=address, out_dir=tmp_path / "out", build_dir=build,
                              stop_time=9.0, progress=False,
                              on_submitted=lambda: (shutil.rmtree(build), deleted.append(True)))
            loaded = client.run(workers.loaded_systems)
        assert deleted and not build.exists()
        assert sweep.n_failed == 0 and len(sweep.rows) == 6
        rows = read_runs(tmp_path / "out" / "runs.csv")
        assert len({r["worker"] for r in rows}) == 2                       # both workers ran tasks
        for r in rows:
            ref = simulate_system(POOL, build_dir=fmu_dir, seed=r["seed"], stop_time=9.0, echo_log=False)
            d = summary(ref.time, ref["vehicle.x"], ref["vehicle.y"], ref["navigator.x"], ref["navigator.y"])
            assert r["rms_after_1_scan"] == d["rms_after_1_scan"] and r["final_error"] == d["final_error"]
        # each worker loaded the system once, into its private TMPDIR, and reset its 4 instances per later run
        per_worker = [v for v in loaded.values() if v]
        assert len(per_worker) == 2 and all(len(v) == 1 for v in per_worker)
        assert all(Path(v[0]["folder"]).parent == private_tmp for v in per_worker)
        assert sum(v[0]["runs"] for v in per_worker) == 6
        assert sum(v[0]["resets"] for v in per_worker) == 4 * (6 - 2)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_cli_sweep_in_process_ships_the_system(fmu_dir, tmp_path, capsys):
    code = cli_main(["sweep", "pool", "--seeds", "2", "--workers", "1", "--out", str(tmp_path), "--build-dir",
                     str(fmu_dir), "--stop-time", "9", "--no-progress", "--no-plots"])
    assert code == 0
    rows = read_runs(tmp_path / "runs.csv")
    assert [r["status"] for r in rows] == ["ok", "ok"] and not math.isnan(rows[0]["rms_after_1_scan"])
    assert "2 runs, 0 failed" in capsys.readouterr().out


def test_two_threads_of_one_worker_never_share_instances(fmu_dir):
    import threading

    shipped = workers.ship(POOL, fmu_dir)
    cache = workers.SystemCache()
    rows = {}

    def task(seed):
        rows[seed] = workers.run_shipped(shipped, {}, seed, 9.0, cache=cache)

    threads = [threading.Thread(target=task, args=(s,)) for s in (4, 5, 6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for seed, row in rows.items():
        r = simulate_system(POOL, build_dir=fmu_dir, seed=seed, stop_time=9.0, echo_log=False)
        assert row["status"] == "ok" and row["final_error"] == summary(
            r.time, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])["final_error"]
    info = [v for v in workers.loaded_systems(cache=cache) if v["digest"] == shipped.digest][0]
    assert 1 <= info["simulations"] <= 3


def test_an_ssp_without_its_fmus_is_shipped_with_the_build_folders(fmu_dir, tmp_path):
    bare = tmp_path / "pool.ssp"
    with zipfile.ZipFile(bare, "w") as zf:
        for f in POOL.iterdir():
            if f.is_file():
                zf.write(f, f.name)
    shipped = workers.ship(bare, fmu_dir)
    names = zipfile.ZipFile(io.BytesIO(shipped.data)).namelist()
    assert "resources/Navigator.fmu" in names and "SystemStructure.ssd" in names
    with pytest.raises(workers.CosimError, match="FMU for source"):
        workers.ship(bare, tmp_path / "nothing")


@pytest.mark.slow
def test_native_instances_reused_through_fmi2_reset_equal_fresh_ones(fmu_dir, native_fmu_dir):
    """The native twins in a worker's cache: runs after runs with other parameters and seeds
    (fmi2Reset between them, the C step loop for each) equal runs on freshly instantiated native
    FMUs, every column bit for bit, and their figures equal the Python FMUs' run's."""
    shipped = workers.ship(POOL, native_fmu_dir)
    cache = workers.SystemCache()
    loaded = cache.load(shipped)
    run = workers._runner(loaded)
    run(seed=7, parameters={"navigator.mu": 2.0, "navigator.lambda": 500.0, "sonar.p_false_in": 0.2}, stop_time=30.0)
    failed = workers.run_shipped(shipped, {"navigator.lambda": "0"}, 1, 5.0, cache=cache)
    assert failed["status"] == "failed" and "lambda must be > 0" in failed["message"]
    reused = [run(seed=s, stop_time=20.0) for s in (2, 3)]
    assert loaded.sim.resets >= 4 and all(r.meta["step_loop"] == "c" for r in reused)
    for seed, result in zip((2, 3), reused):
        fresh = simulate_system(POOL, build_dir=fmu_dir, fmu_dirs=[native_fmu_dir], seed=seed, stop_time=20.0,
                                echo_log=False)
        assert fresh.meta["step_loop"] == "c" and np.array_equal(fresh.time, result.time)
        for name, values in result.columns.items():
            assert np.array_equal(fresh[name], values), name
        python = workers.run_shipped(workers.ship(POOL, fmu_dir), {}, seed, 20.0)
        native = workers.run_shipped(shipped, {}, seed, 20.0, cache=cache)
        assert {k: python[k] for k in METRICS} == {k: native[k] for k in METRICS}
    cache.close()
    assert not Path(loaded.folder).exists()


def test_sweep_figures_equal_run_summary_bit_for_bit(fmu_dir):
    """The sweep's cheap figures (a running count in place of most running medians, k-d trees
    kept per track) against auvnav.metrics.run_summary: real runs, and error series built to put
    window medians on the threshold, NaNs and ties."""
    from auvnav.cosim.runrow import _median_above, sweep_figures
    from auvnav.metrics import THRESHOLD, run_summary, running_median

    for seed, params in ((1, {}), (2, {"navigator.mu": 2.0}), (3, {"navigator.lambda": 20000.0})):
        r = simulate_system(POOL, build_dir=fmu_dir, seed=seed, parameters=params, stop_time=40.0, echo_log=False)
        a, b = run_summary(r), sweep_figures(r)
        assert list(a) == list(b) and all(a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])) for k in a)
    rng = np.random.default_rng(0)
    near = [0.1, 0.2, THRESHOLD, 0.4, np.nan, np.nextafter(THRESHOLD, 0), np.nextafter(THRESHOLD, 1)]
    for trial in range(300):
        n = int(rng.integers(1, 300))
        t = np.arange(n) * rng.choice([0.0225, 0.1, 0.25, 1 / 3])
        e = rng.choice(near, size=n) if trial % 2 else np.abs(rng.normal(THRESHOLD, 0.05, size=n))
        assert np.array_equal(~(running_median(t, e) <= THRESHOLD), _median_above(t, e, THRESHOLD)), trial


def _navigator_values(**changes) -> dict:
    from auvnav.cosim import ssp
    from auvnav.navigator import DEFAULTS

    values = dict(DEFAULTS)
    values.update({var: v for var, (_, v) in ssp.read_system(POOL).parameters["navigator"].items()})
    values.update(changes)
    return values


def test_lms_gain_check_kept_by_the_exact_values_never_stale(monkeypatch):
    """The Navigator's LMS gain check keeps its verdict per process by the exact values it read
    and the step: the same values again do not evaluate the map's gradient again, and any other
    value (mu, lambda, a map slot, -0.0 for 0.0, the step) gets the verdict a fresh check gives."""
    from auvnav import stability
    from auvnav.cosim import checks, models

    host = models.declaration("Navigator")
    check = checks.initialization_check("Navigator")
    host._VERDICTS.clear()
    evaluated = []
    real = stability.lms_gain_limit
    monkeypatch.setattr(stability, "lms_gain_limit", lambda *a: evaluated.append(a) or real(*a))

    def verdict(values, step=0.0225):
        return check("navigator", values.__getitem__, step)

    def fresh(values, step=0.0225):
        saved = dict(host._VERDICTS)
        host._VERDICTS.clear()
        try:
            return verdict(values, step)
        finally:
            host._VERDICTS.clear()
            host._VERDICTS.update(saved)

    bad = verdict(_navigator_values(mu=500.0))
    assert bad.startswith("mu = 500 is far past the LMS stability bound for the step of 0.0225 s")
    assert "mu <= 19.05" in bad and len(evaluated) == 1
    assert verdict(_navigator_values(mu=5.0)) is None and len(evaluated) == 2
    for _ in range(3):                                   # a sweep's seeds of the two cells: kept
        assert verdict(_navigator_values(mu=500.0)) == bad
        assert verdict(_navigator_values(mu=5.0)) is None
    assert len(evaluated) == 2
    # every other value is checked anew, and its verdict is what a fresh check gives
    others = [dict(mu=19.06), dict(mu=19.04), dict(mu=500.0, **{"lambda": 5000.0}), dict(mu=500.0, **{"map[1].c": 10.0}),
              dict(mu=30.0, **{"map[1].c": 24.0}), dict(mu=30.0, **{"map[1].c": 6.0}),
              dict(mu=500.0, **{"map[2].kind": 2, "map[2].a": 5.0, "map[2].b": 5.0, "map[2].c": 0.25})]
    seen = {bad}
    for change in others:
        values = _navigator_values(**change)
        expected = fresh(values)
        before = len(evaluated)
        got = verdict(values)
        assert got == expected and len(evaluated) == before + 1, change      # checked anew
        assert verdict(values) == got and len(evaluated) == before + 1, change  # then kept
        seen.add(got)
    assert len(seen - {None}) >= 4               # the cases differ: a stale verdict would show
    # the step is part of the key: the same values at another step give that step's bound
    other_step = verdict(_navigator_values(mu=500.0), 0.01)
    assert other_step != bad and other_step == fresh(_navigator_values(mu=500.0), 0.01)
    # -0.0 and 0.0 are different keys (bit for bit): the pool's x1 = 0.0 is kept, -0.0 is checked
    assert _navigator_values()["map[1].a"] == 0.0
    before = len(evaluated)
    assert verdict(_navigator_values(mu=500.0, **{"map[1].a": 0.0})) == bad and len(evaluated) == before
    assert verdict(_navigator_values(mu=500.0, **{"map[1].a": -0.0})) == bad and len(evaluated) == before + 1


@pytest.mark.slow
def test_a_sweep_still_refuses_a_cell_past_the_lms_bound_with_the_same_message(fmu_dir, native_fmu_dir):
    """A native sweep's worker (one cache, fmi2Reset between runs) alternating cells within and
    past the LMS gain bound: each cell past it is refused on every seed with the message a fresh
    run gives, and each cell within it runs, with the figures of a fresh run."""
    from auvnav.cosim.runrow import run_one

    host_module = __import__("auvnav.cosim.models", fromlist=["declaration"]).declaration("Navigator")
    shipped = workers.ship(POOL, native_fmu_dir)
    cache = workers.SystemCache()
    cells = [{"navigator.mu": "5"}, {"navigator.mu": "500"}, {"navigator.mu": "5"}, {"navigator.mu": "600"},
             {"navigator.mu": "500"}, {"navigator.lambda": "5000", "navigator.mu": "500"}]
    runs = [(ci, cell, seed) for seed in (1, 2) for ci, cell in enumerate(cells)]
    rows = workers.run_batch(shipped, runs, 20.0, cache=cache)
    cache.close()
    for (ci, cell, seed), row in zip(runs, rows):
        host_module._VERDICTS.clear()                   # the reference: a fresh process's check
        ref = run_one("pool", str(fmu_dir), cell, seed, 20.0, ci,
                      runner=lambda *a, **k: simulate_system(POOL, fmu_dirs=[native_fmu_dir], **k))
        assert row["status"] == ref["status"] and row["message"] == ref["message"], (cell, seed)
        assert [repr(row[k]) for k in METRICS] == [repr(ref[k]) for k in METRICS], (cell, seed)
    status = [r["status"] for r in rows]
    assert status == ["ok", "failed", "ok", "failed", "failed", "ok"] * 2
    assert rows[1]["message"].startswith("navigator: initialization failed: mu = 500 is far past the LMS stability "
                                         "bound for the step of 0.0225 s") and "mu <= 19.05" in rows[1]["message"]
    assert "mu = 600" in rows[3]["message"] and rows[1]["message"] == rows[4]["message"]


@pytest.mark.slow
def test_a_kept_initialization_verdict_is_taken_only_for_the_same_values(fmu_dir, native_fmu_dir, monkeypatch):
    """A worker's reused native navigator: its initialization check (the LMS gain bound) runs
    once per new set of values it reads; the next seeds of the same cell take its verdict again
    (the same refusal, word for word; the same figures as a fresh run), and any other value is
    checked anew."""
    from auvnav.cosim import models
    from auvnav.cosim.runrow import run_one

    host = models.declaration("Navigator")
    calls = []
    real = host.lms_gain_check
    monkeypatch.setattr(host, "INITIALIZATION_CHECKS", [lambda *a: calls.append(a[0]) or real(*a)])
    shipped = workers.ship(POOL, native_fmu_dir)
    cache = workers.SystemCache()
    bad, good = {"navigator.mu": "500"}, {"navigator.mu": "5"}
    runs = [(0, bad, 1), (0, bad, 2), (1, good, 1), (1, good, 2), (1, good, 3), (0, bad, 3)]
    rows = workers.run_batch(shipped, runs, 20.0, cache=cache)
    cache.close()
    assert [r["status"] for r in rows] == ["failed", "failed", "ok", "ok", "ok", "failed"]
    assert len(calls) == 3                                       # bad, good, bad again: each new
    assert rows[0]["message"] == rows[1]["message"] == rows[5]["message"]
    assert rows[0]["message"].startswith("navigator: initialization failed: mu = 500 is far past the LMS")
    for (ci, cell, seed), row in zip(runs[2:5], rows[2:5]):
        ref = run_one("pool", str(fmu_dir), cell, seed, 20.0, ci,
                      runner=lambda *a, **k: simulate_system(POOL, fmu_dirs=[native_fmu_dir], **k))
        assert [repr(row[k]) for k in METRICS] == [repr(ref[k]) for k in METRICS], seed
