"""The pool scenario (Fig. 3.1-3.2, the pinned 12 x 12 ft pool) as a co-simulation of the four real FMUs."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim import ssp
from auvnav.cosim.master import simulate_system
from auvnav.cosim.results import Result
from auvnav.metrics import position_error, rms_after
from auvnav.pipeline import NavigationChain

REPO = Path(__file__).resolve().parents[1]
POOL = REPO / "systems" / "pool"


def pool_parameters(seed):
    system = ssp.read_system(POOL)
    params = {c: {k: v for k, (_, v) in p.items()} for c, p in system.parameters.items()}
    for c in ("vehicle", "sonar"):
        params[c]["seed"] = seed
    return params


# seed 1 in the quick loop (-m "not slow"), 2 and 3 in the full suite
SEEDS = (1, pytest.param(2, marks=pytest.mark.slow), pytest.param(3, marks=pytest.mark.slow))


@pytest.fixture(scope="module")
def runs(pool_runs):
    """runs[seed]: the session's pool runs (conftest), each made when first read."""
    return pool_runs


@pytest.mark.parametrize("seed", SEEDS)
def test_pool_accuracy(runs, seed):
    r = runs[seed]
    assert r.time[-1] == pytest.approx(72.0) and len(r) == 3201
    e = position_error(r.time, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
    assert e[0] >= 0.7                                  # starts (3.5, 2.5) against (3, 3)
    assert rms_after(r.time, e, 9.0) <= 0.2             # after the first scan
    # the vehicle's loop stays inside the pool, at least 0.8 ft from the walls
    assert min(r["vehicle.x"].min(), r["vehicle.y"].min(), 12 - r["vehicle.x"].max(), 12 - r["vehicle.y"].max()) >= 0.8


@pytest.mark.parametrize("seed", SEEDS)
def test_gauss_seidel_cosimulation_equals_the_in_process_chain(runs, seed):
    ref = NavigationChain(pool_parameters(seed)).run(72.0, 0.0225)
    r = runs[seed]
    for name in ("vehicle.x", "vehicle.y", "vehicle.theta", "sonar.range", "sonar.bearing", "navigator.x",
                 "navigator.y", "smoother.x", "smoother.y"):
        assert np.array_equal(r[name], ref[name]), name


def test_seeds_are_deterministic_and_independent(runs, fmu_dir):
    again = simulate_system(POOL, build_dir=fmu_dir, seed=2, echo_log=False)
    for name in runs[2].columns:
        assert np.array_equal(again[name], runs[2][name], equal_nan=True), name
    assert not np.array_equal(runs[1]["sonar.range"], runs[2]["sonar.range"])


def test_jacobi_runs_one_step_late(runs, fmu_dir):
    j = simulate_system(POOL, build_dir=fmu_dir, seed=1, algorithm="jacobi", echo_log=False)
    gs = runs[1]
    # the vehicle has no inputs: identical; the sonar sees the vehicle one step late
    assert np.array_equal(j["vehicle.x"], gs["vehicle.x"])
    assert np.array_equal(j["sonar.x"][1:], gs["vehicle.x"][:-1])
    e = position_error(j.time, j["vehicle.x"], j["vehicle.y"], j["navigator.x"], j["navigator.y"])
    assert rms_after(j.time, e, 9.0) <= 0.2
    assert not np.array_equal(j["navigator.x"], gs["navigator.x"])


def test_packed_ssp_runs_like_the_folder(runs, fmu_dir, tmp_path):
    archive = ssp.pack_system(POOL, [fmu_dir], tmp_path / "pool.ssp")
    r = simulate_system(archive, build_dir=None, seed=1, echo_log=False)
    assert np.array_equal(r["navigator.x"], runs[1]["navigator.x"])


def test_cli_run_writes_results_plots_and_summary(fmu_dir, tmp_path):
    # The one `auvnav run` in a child process, as a user starts it: through the console entry point,
    # which ends the process with os._exit once the output is flushed (a process that loaded
    # pythonfmu FMUs can abort while the interpreter finalizes). The other CLI tests run in-process.
    p = subprocess.run([sys.executable, "-m", "auvnav", "run", "--build-dir", str(fmu_dir), "--out", str(tmp_path),
                        "--stop-time", "18", "--seed", "3"], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert p.returncode == 0, p.stderr
    r = Result.read_csv(tmp_path / "results.csv")
    for name in ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y", "smoother.x", "smoother.y"):
        assert name in r
    assert r.time[-1] == pytest.approx(18.0)
    direct = simulate_system(POOL, build_dir=fmu_dir, seed=3, stop_time=18.0, echo_log=False)
    assert np.array_equal(r["navigator.x"], direct["navigator.x"])   # CSV keeps full precision
    e = position_error(r.time, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
    assert re.search(rf"RMS error after 1 scan +{rms_after(r.time, e, 9.0):.3f} ft", p.stdout)
    assert "real-time factor" in p.stdout
    for png in ("track.png", "smoothed.png", "error.png"):
        data = (tmp_path / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
