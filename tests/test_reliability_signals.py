"""SIGINT and SIGTERM (docs/reliability.md): a run stops at its next step with "interrupted at t =
... s", exit 130 or 143, its results kept and its temporary folders removed; a sweep likewise,
without tracebacks. Child processes: these tests are about signals."""

import json
import os
import signal
import time

import pytest

from auvnav.cosim import ssp
from auvnav.cosim.results import Result
from reliability import CIRCLING_ARGS, POOL, check_row, popen_cli

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow


def _wait_streaming(out, p, timeout=120):
    """Until the run in ``p`` has published its results.json (it is in its step loop)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and p.poll() is None:
        try:
            if json.loads((out / "results.json").read_text())["status"] == "running":
                return
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.02)
    raise AssertionError(f"the run did not start streaming: {p.communicate()}")


@pytest.mark.parametrize("sig,row", [(signal.SIGINT, "6.1"), (signal.SIGTERM, "6.2")])
@pytest.mark.parametrize("packed", [False, True], ids=["folder", "ssp"])
def test_a_signal_stops_the_run_keeps_results_and_removes_temp_folders(fmu_dir, tmp_path, sig, row, packed):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    system = ssp.pack_system(POOL, [fmu_dir], tmp_path / "pool.ssp") if packed else POOL
    out = tmp_path / "out"
    p = popen_cli("run", system, "--build-dir", fmu_dir, "--out", out, "--no-plots", "--stop-time", "720",
                  *CIRCLING_ARGS, env={"TMPDIR": str(tmp)})
    _wait_streaming(out, p)
    time.sleep(0.5)
    p.send_signal(sig)
    stdout, err = p.communicate(timeout=120)
    check_row(row, p.returncode, err)
    r = Result.read_csv(out / "results.csv")
    assert 1 <= len(r) < 32001 and r.meta["status"] == "interrupted" and r.meta["rows"] == len(r)
    assert f"interrupted at t = {r.time[-1]:.4f} s ({sig.name})" in err
    assert "fmi2DoStep failed" not in err and "KeyboardInterrupt" not in err
    assert os.listdir(tmp) == [], os.listdir(tmp)                # no auvnav-run-* / auvnav-ssp-* left


@pytest.mark.parametrize("sig,row", [(signal.SIGINT, "6.3"), (signal.SIGTERM, "6.4")])
def test_a_signal_stops_a_sweep_without_tracebacks(fmu_dir, tmp_path, sig, row):
    # in a session of its own, so that SIGINT can go to its whole process group, as Ctrl-C does
    p = popen_cli("sweep", POOL, "--seeds", "40", "--workers", "2", "--out", tmp_path, "--build-dir", fmu_dir,
                  "--no-progress", "--no-plots", "--stop-time", "36", start_new_session=True)
    runs = tmp_path / "runs.csv"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        if runs.exists() and len(runs.read_text().splitlines()) >= 3:       # header + 2 rows
            break
        time.sleep(0.05)
    if sig == signal.SIGINT:
        os.killpg(p.pid, sig)              # the workers get it too
    else:
        p.send_signal(sig)
    stdout, err = p.communicate(timeout=120)
    check_row(row, p.returncode, err)
    assert "Traceback" not in err and "distributed." not in err, err
    text = runs.read_text().splitlines()
    assert 3 <= len(text) < 41 and (tmp_path / "summary.csv").exists()
