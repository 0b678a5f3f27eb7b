"""results.csv that the usual readers load, and runs of any length in flat memory
(docs/reliability.md): the four readers with their default arguments on the file `auvnav run`
streams, the figures of merit computed online equal to the batch ones, and a run of 1e9 s stopped
by Ctrl-C with its results kept. In-process CLI runs and child processes."""

import csv
import json
import signal
import time

import numpy as np
import pytest

from auvnav.cosim.results import Result, check_pair
from reliability import CIRCLING_ARGS, POOL, check_row, cli, popen_cli, run_args


def test_results_csv_loads_in_the_usual_readers_with_default_arguments(capsys, fmu_dir, tmp_path):
    import fmpy.util
    import pandas

    out = tmp_path / "out"
    code, stdout, err = cli(capsys, *run_args(fmu_dir, out, "--stop-time", "2"))
    assert code == 0, err
    path = out / "results.csv"
    ref = Result.read_csv(path)
    names = ["time", *ref.columns]
    assert len(ref) == 90 and len(names) > 20
    header = path.read_text().splitlines()[0]
    # fmpy.util.read_csv (the FMI cross-check reader): a structured array, a field per column
    a = fmpy.util.read_csv(path)
    assert list(a.dtype.names) == names
    assert all(np.array_equal(a[n], ref[n]) for n in names)
    # numpy.genfromtxt(names=True, delimiter=","): numpy drops the dots of names ("vehicle.x" ->
    # "vehiclex"), as it does for any file; the columns come in order, every value exact
    g = np.genfromtxt(path, names=True, delimiter=",")
    assert g.dtype.names == tuple(n.replace(".", "") for n in names) and g.shape == (90,)
    assert all(np.array_equal(g[g.dtype.names[i]], ref[n]) for i, n in enumerate(names))
    # pandas.read_csv: the header's names; pandas' default float parser may differ in the last bit
    df = pandas.read_csv(path)
    assert list(df.columns) == names and df.shape == (90, len(names))
    for n in names:
        np.testing.assert_allclose(df[n].to_numpy(), ref[n], rtol=1e-15, atol=0)
    # csv.DictReader: the header's names, every value exact
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == names and len(rows) == 90
    assert all(np.array_equal([float(r[n]) for r in rows], ref[n]) for n in names)
    # and the json tells which csv it belongs to
    meta = json.loads((out / "results.json").read_text())
    assert check_pair(out) == "ok" and meta["rows"] == 90 and meta["last_time"] == ref.time[-1]
    check_row("10.1", code, header)


@pytest.mark.slow
@pytest.mark.parametrize("plots", [False, True], ids=["no-plots", "plots"])
def test_a_run_of_1e9_s_stopped_by_ctrl_c_keeps_its_results_and_figures(fmu_dir, tmp_path, plots):
    """The stop time no longer sizes anything (it preallocated 2.91 TiB and died before the first
    step); Ctrl-C ends the run with its rows and the figures of merit of the rows so far, computed
    as it went, equal to the batch figures of the csv."""
    from auvnav.metrics import run_summary

    out = tmp_path / "out"
    p = popen_cli("run", POOL, "--build-dir", fmu_dir, "--out", out, "--stop-time", "1e9", *CIRCLING_ARGS,
                  *(() if plots else ("--no-plots",)))
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and p.poll() is None:
        try:
            if json.loads((out / "results.json").read_text())["rows"] >= 3000:    # past the first scans
                break
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    stdout, err = p.communicate(timeout=120)
    check_row("10.2", p.returncode, err, stdout)
    assert check_pair(out) == "interrupted"
    r = Result.read_csv(out / "results.csv")
    meta = r.meta
    assert meta["rows"] == len(r) >= 3000 and meta["last_time"] == r.time[-1] and meta["stop_time"] == 1e9
    assert f"interrupted at t = {r.time[-1]:.4f} s (SIGINT)" in err
    assert f"(results up to t = {r.time[-1]:g} s kept in {out / 'results.csv'})" in err
    want = run_summary(r)
    assert list(meta["figures"]) == list(want)
    assert all(meta["figures"][k] == want[k] or (want[k] != want[k] and meta["figures"][k] is None)
               or meta["figures"][k] != meta["figures"][k] for k in want), (meta["figures"], want)
    assert f"RMS error after 2 scans     {want['rms_after_2_scans']:.3f} ft" in stdout
    assert not list(out.glob("*.png"))                       # an interrupted run draws no plots


def test_mission_figures_describe_the_mission_not_its_start(capsys, fmu_dir, tmp_path):
    """open-transit passes its first buoy at 1.45 ft 1.9 s after the start on every seed, which
    was its minimum clearance; now the minimum clearance is the mission's after the first scan,
    the start's apart, and the navigation's settling is when the error first held for a scan."""
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--stop-time", "40", "--seed", "1",
                                           system=POOL.parent / "open-transit"))
    check_row("10.3", code, err, out)
    r = Result.read_csv(tmp_path / "out" / "results.csv")
    f = r.meta["figures"]
    c, t = r["sonar.clearance"], r.time
    first = t < 9.0 - 1e-9
    assert f["mission_start_clearance"] == c[first].min() and abs(t[np.argmin(c)] - 1.93) < 0.05
    assert f["mission_min_clearance"] == c[~first].min() > f["mission_start_clearance"] + 1.0   # 2.59 against 1.45
    assert 3.0 < f["mission_settling_time"] < 9.0 and 0.0 < f["mission_unsettled"] < 50.0     # 6.10 s, 9.95 %
    assert f"clearance in the first scan {f['mission_start_clearance']:.3f} ft" in out
