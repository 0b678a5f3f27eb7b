"""A sweep whose runs diverge or fail (docs/reliability.md): diverged runs are marked and counted,
and the sweep's exit status is not 0 when any run did not finish ok."""

import csv

from auvnav.cosim.sweep import read_runs
from reliability import REPO, check_row, cli

HARBOUR = REPO / "systems" / "harbour"


def test_a_diverged_run_is_marked_counted_and_fails_the_sweep(capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, "sweep", HARBOUR, "--seeds", "1", "--grid", "navigator.mu=10,500,-1", "--workers", "1",
                         "--stop-time", "10", "--out", tmp_path, "--build-dir", fmu_dir, "--no-plots",
                         "--no-progress")
    check_row("7.7", code, err, out)
    rows = read_runs(tmp_path / "runs.csv")
    assert [(r["navigator.mu"], r["status"]) for r in rows] == [("10", "ok"), ("500", "diverged"), ("-1", "failed")]
    assert "diverged: navigator.x, navigator.y is " in rows[1]["message"]
    assert "navigator: initialization failed" in rows[2]["message"] and \
        "parameter mu = -1.0 is below its minimum 0.0" in rows[2]["message"]
    with open(tmp_path / "summary.csv", newline="") as fh:
        summ = list(csv.DictReader(fh))
    assert [(s["n_ok"], s["n_failed"], s["n_diverged"]) for s in summ] == \
        [("1", "0", "0"), ("0", "1", "1"), ("0", "1", "0")]
