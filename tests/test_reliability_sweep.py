"""Sweeps and tunes that fail loudly and leave nothing wrong behind (docs/reliability.md): diverged
and failed runs marked, counted and listed with their cause, one exit-status rule for sweep and
tune, grids refused before anything is spent on them, an interrupted tune that writes no best.ssv,
no temporary folder left in TMPDIR, a progress bar that leaves no residue."""

import csv
import io
import math
import os
import re
import signal
import tempfile
import time

import pytest

from auvnav.cosim.sweep import METRICS, read_runs, run_sweep
from reliability import POOL, REPO, check_row, cli, popen_cli

HARBOUR = REPO / "systems" / "harbour"
#: a TMPDIR as unusual as they come: a space, non-ASCII letters, a symbol
ODD = "tmp dir ü ✓"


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


def test_a_tune_lists_its_failed_and_diverged_cells_and_fails(capsys, fmu_dir, tmp_path):
    """The same rule as sweep's: a diverged run fails the tune too (it exited 0, its cell unlisted),
    and each failed or diverged cell is listed with its seeds and cause, and ranked nowhere."""
    from auvnav.cosim.tune import read_tune_csv

    code, out, err = cli(capsys, "tune", HARBOUR, "--seeds", "1", "--grid", "navigator.mu=10,500,-1", "--workers", "1",
                         "--stop-time", "10", "--objective", "start_error", "--out", tmp_path, "--build-dir", fmu_dir,
                         "--no-plots", "--no-progress")
    check_row("11.3", code, err, out)
    assert re.search(r"  diverged: navigator\.mu=500, seed 1: diverged: navigator\.x, navigator\.y is ", err)
    assert "  failed: navigator.mu=-1, seed 1: navigator: initialization failed" in err and "parameter mu = -1.0 is below its minimum 0.0" in err
    cells = {r["navigator.mu"]: r for r in read_tune_csv(tmp_path / "tune.csv")}
    assert cells["10"]["rank"] == 1 and cells["500"]["rank"] is None and cells["-1"]["rank"] is None
    assert (cells["500"]["n_diverged"], cells["-1"]["n_failed"]) == (1, 1)
    assert "best: navigator.mu=10: " in out and (tmp_path / "best.ssv").is_file()


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_a_variable_typo_is_refused_by_name_before_the_runs(command, capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, command, POOL, "--seeds", "1", "--grid", "navigator.lamda=50,500", "--out", tmp_path,
                         "--build-dir", fmu_dir, "--no-plots", "--no-progress")
    check_row("11.4", code, err, out)
    assert not (tmp_path / "runs.csv").exists() and not (tmp_path / "grid").exists()        # nothing run


@pytest.mark.parametrize("spec", ["log:a:b:c", "log:1:10:-3", "lin:1:2:1.5", "log:0:10:4"])
def test_a_malformed_range_is_refused_when_the_grid_is_parsed(spec, capsys, tmp_path):
    code, out, err = cli(capsys, "tune", POOL, "--seeds", "1", "--grid", f"navigator.mu={spec}", "--out", tmp_path)
    check_row("11.5", code, err, out)
    assert f"--grid navigator.mu={spec}: " in err and not (tmp_path / "grid").exists()


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_a_grid_past_the_limit_is_refused_before_anything_is_spent(command, capsys, tmp_path):
    values = ",".join(str(i) for i in range(1, 935))
    code, out, err = cli(capsys, command, POOL, "--seeds", "1", "--grid", f"navigator.lambda={values}",
                         "--grid", f"navigator.mu={values}", "--out", tmp_path / "o", "--build-dir", tmp_path / "b")
    check_row("11.6", code, err, out)
    assert "872356 runs is more than the limit of 10000 runs" in err and "--max-runs 872356" in err
    assert not (tmp_path / "o").exists() and not (tmp_path / "b").exists()


def test_tune_out_on_an_unusable_path_names_the_path(capsys, tmp_path):
    (tmp_path / "afile").write_text("")
    code, out, err = cli(capsys, "tune", POOL, "--seeds", "1", "--grid", "navigator.mu=2,5",
                         "--out", tmp_path / "afile" / "out", "--build-dir", tmp_path / "b")
    check_row("11.10", code, err, out)
    assert f"{tmp_path / 'afile' / 'out'}: " in err and "[Errno" not in err


def _fresh_tmpdir(tmp_path):
    tmp = tmp_path / ODD
    tmp.mkdir()
    return tmp


def _links_to(folder):
    """Symlinks of plain temporary folders that point into ``folder``."""
    out = []
    for root in {"/tmp", "/var/tmp", "/dev/shm"}:
        for p in (os.scandir(root) if os.path.isdir(root) else ()):
            if p.name.startswith("auvnav-sweep-") and p.is_symlink() and str(folder) in os.readlink(p.path):
                out.append(p.path)
    return out


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_no_temporary_folder_is_left_in_an_unusual_tmpdir(command, fmu_dir, tmp_path):
    tmp = _fresh_tmpdir(tmp_path)
    objective = ["--objective", "start_error"] if command == "tune" else []
    p = popen_cli(command, POOL, "--seeds", "2", "--grid", "navigator.mu=2,5", "--workers", "2", "--stop-time", "5",
                  "--out", tmp_path / "out", "--build-dir", fmu_dir, "--no-plots", "--no-progress", *objective,
                  env={"TMPDIR": str(tmp)})
    out, err = p.communicate(timeout=300)
    check_row("11.7", p.returncode, err, out)
    assert "4 runs" in out
    assert os.listdir(tmp) == [] and _links_to(tmp) == []          # no auvnav-run-*, no dask-scratch-space


def test_the_workers_temporary_folders_are_in_tmpdir_while_the_sweep_runs(fmu_dir, tmp_path, monkeypatch):
    """Not in the system's default temporary folder: in the sweep's own folder in TMPDIR (reached
    through a plain-letter symlink, as pythonfmu needs, when TMPDIR's path has other letters)."""
    tmp = _fresh_tmpdir(tmp_path)
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", None)
    seen = []

    def look(row):
        (folder,) = [p for p in tmp.iterdir() if p.name.startswith("auvnav-sweep-")]
        seen.append(sorted(p.name.split("-")[0] + "-" + p.name.split("-")[1] for p in folder.iterdir()))

    sweep = run_sweep(POOL, seeds=[1, 2], grid={"navigator.mu": ["2", "5"]}, workers=2, out_dir=tmp_path / "out",
                      build_dir=fmu_dir, stop_time=5.0, progress=False, on_row=look)
    assert sweep.n_failed == 0 and len(seen) == 4
    assert "dask-scratch" in seen[-1] and "auvnav-worker" in seen[-1], seen
    assert os.listdir(tmp) == [] and _links_to(tmp) == []


@pytest.mark.parametrize("sig,row", [(signal.SIGINT, "11.1"), (signal.SIGTERM, "11.2")])
def test_an_interrupted_tune_writes_no_best_ssv_and_leaves_no_temporary_folder(sig, row, fmu_dir, tmp_path):
    """It wrote best.ssv from the 1 or 4 of 6 cells it had finished, claiming the lowest mean over
    all seeds, and exited 130 on SIGTERM: now tune.csv of the cells so far (n_runs says how many
    seeds each has), no best.ssv (a stale one from an earlier tune is removed), 130 / 143."""
    tmp = _fresh_tmpdir(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "best.ssv").write_text("stale")
    p = popen_cli("tune", POOL, "--seeds", "30", "--grid", "navigator.mu=2,3,5", "--grid", "navigator.lambda=50,500",
                  "--workers", "2", "--stop-time", "36", "--out", out, "--build-dir", fmu_dir, "--no-plots",
                  "--no-progress", env={"TMPDIR": str(tmp)}, start_new_session=True)
    runs = out / "grid" / "runs.csv"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and not (runs.exists() and len(runs.read_text().splitlines()) >= 3):
        time.sleep(0.05)
    if sig == signal.SIGINT:
        os.killpg(p.pid, sig)              # as Ctrl-C: the workers get it too
    else:
        p.send_signal(sig)
    stdout, err = p.communicate(timeout=120)
    check_row(row, p.returncode, err, stdout)
    assert "distributed." not in err and "best: " not in stdout, err
    assert not (out / "best.ssv").exists() and not list(out.glob("best*.ssv"))
    with open(out / "tune.csv", newline="") as fh:
        cells = list(csv.DictReader(fh))
    assert 1 <= len(cells) <= 6 and sum(int(c["n_runs"]) for c in cells) < 180
    assert all(c["rank"] == "" for c in cells if int(c["n_runs"]) < 30)      # a cell short of seeds: no rank
    assert os.listdir(tmp) == [] and _links_to(tmp) == []


def test_a_killed_sweep_leaves_no_temporary_folder(fmu_dir, tmp_path):
    tmp = _fresh_tmpdir(tmp_path)
    p = popen_cli("sweep", POOL, "--seeds", "40", "--workers", "2", "--out", tmp_path / "out", "--build-dir", fmu_dir,
                  "--no-progress", "--no-plots", "--stop-time", "36", env={"TMPDIR": str(tmp)})
    runs = tmp_path / "out" / "runs.csv"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and not (runs.exists() and len(runs.read_text().splitlines()) >= 3):
        time.sleep(0.05)
    assert any(n.startswith("auvnav-sweep-") for n in os.listdir(tmp))     # it was there while it ran
    p.send_signal(signal.SIGTERM)
    stdout, err = p.communicate(timeout=120)
    check_row("11.9", p.returncode, err, stdout)
    assert os.listdir(tmp) == [] and _links_to(tmp) == []


class _Tty(io.StringIO):
    def isatty(self):
        return True


def _screen(text: str) -> list[str]:
    """What a terminal shows for ``text``: carriage return, newline and erase-to-end-of-line."""
    lines, line, col = [], [], 0
    for token in re.findall(r"\x1b\[K|\r|\n|[^\r\n\x1b]", text):
        if token == "\r":
            col = 0
        elif token == "\n":
            lines.append("".join(line))
            line, col = [], 0
        elif token == "\x1b[K":
            del line[col:]
        else:
            line[col:col + 1] = [token]
            col += 1
    return lines + ["".join(line)]


def test_the_sweep_bar_leaves_no_residue_and_the_runs_draw_none(fmu_dir, monkeypatch):
    """A line that gets shorter leaves nothing of the longer one (it left `24.0 s   ta 1 s`), and a
    run of the sweep draws no bar of its own on the terminal it shares with the sweep's bar."""
    from auvnav.cosim import master, progress
    from auvnav.cosim.runrow import run_one

    from types import SimpleNamespace

    clock = iter([0.0, 0.0, 24.0, 24.5])
    monkeypatch.setattr(progress, "time", SimpleNamespace(perf_counter=lambda: next(clock)))
    tty = _Tty()
    bar = progress.SweepProgress(40, stream=tty)            # drawn at 0.0
    bar.update(False)                                       # 1/40 runs, 24.0 s, eta 936 s
    bar.total = bar.done + 1                                # the last run to come: a shorter line
    bar.update(False)
    screen = _screen(tty.getvalue())
    assert screen == ["  [##############################] 2/2 runs, 24.5 s"], screen
    check_row("11.8", None, "", "")
    monkeypatch.undo()                                      # the real clock again

    monkeypatch.setattr(master._Progress, "AFTER", 0.0)    # a run's bar draws from its first step
    worker_stderr = _Tty()
    monkeypatch.setattr("sys.stderr", worker_stderr)
    row = run_one(str(POOL), str(fmu_dir), {}, 1, stop_time=3.0)
    monkeypatch.undo()
    assert row["status"] == "ok" and worker_stderr.getvalue() == "", row["message"]


def test_an_interrupt_while_the_runs_are_submitted_prints_no_traceback(fmu_dir, tmp_path):
    """Ctrl-C while 9000 runs are being submitted (the old sweep printed Dask's tracebacks, or
    hung): noted, acted on between two submissions, the sweep's interrupt path as ever."""
    tmp = _fresh_tmpdir(tmp_path)
    out = tmp_path / "out"
    p = popen_cli("sweep", POOL, "--seeds", "3000", "--grid", "navigator.mu=2,3,5", "--workers", "2",
                  "--stop-time", "1", "--out", out, "--build-dir", fmu_dir, "--no-plots", "--no-progress",
                  env={"TMPDIR": str(tmp)}, start_new_session=True)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and not (out / "runs.csv").exists():   # the cluster is up: submitting
        time.sleep(0.01)
    time.sleep(0.2)
    os.killpg(p.pid, signal.SIGINT)
    t0 = time.monotonic()
    stdout, err = p.communicate(timeout=120)
    check_row("11.12", p.returncode, err, stdout)
    assert time.monotonic() - t0 < 60 and "distributed." not in err and "Error" not in err, err
    assert "of 9000 runs kept in " in err and os.listdir(tmp) == []


def test_a_native_sweep_of_a_system_without_native_twins_is_refused_by_name(capsys, fmu_dir, tmp_path, monkeypatch):
    # every model of fmus/ has a C twin now (the Guidance's was the last): the refusal is for a
    # component without one, so the Guidance's twin is taken away here (a checkout without it)
    import auvnav.cosim.native as native

    models = native.native_models
    monkeypatch.setattr(native, "native_models", lambda *a, **k: [m for m in models(*a, **k) if m != "Guidance"])
    code, out, err = cli(capsys, "sweep", "pool-survey", "--seeds", "1", "--native", "--out", tmp_path / "out",
                         "--build-dir", fmu_dir, "--no-progress")
    check_row("21.1", code, err, out)
    assert "Sonar, Vehicle: run without --native\n" in err and "Traceback" not in err
    assert "Guidance" not in err.split("native twins exist for ")[1]
    assert not (tmp_path / "out" / "runs.csv").exists()


def test_a_native_sweep_marks_the_diverged_and_failed_runs_as_the_python_sweep_does(capsys, fmu_dir,
                                                                                    native_fmu_dir, tmp_path):
    """Row 7.7's sweep on the native twins: the same statuses, counts and figures; the diverged
    run stopped at the same step (its message the same), the refused one in the C FMU's words."""
    outs = {}
    for kind in ("python", "native"):
        outs[kind] = tmp_path / kind
        code, out, err = cli(capsys, "sweep", HARBOUR, "--seeds", "1", "--grid", "navigator.mu=10,500,-1",
                             "--workers", "1", "--stop-time", "10", "--out", outs[kind], "--build-dir", fmu_dir,
                             "--no-plots", "--no-progress", *(["--native"] if kind == "native" else []))
        check_row("21.2" if kind == "native" else "7.7", code, err, out)
    py, nat = (read_runs(outs[k] / "runs.csv") for k in ("python", "native"))
    assert [r["status"] for r in nat] == [r["status"] for r in py] == ["ok", "diverged", "failed"]
    timing = ("wall_time", "cpu_time", "worker")
    text = []
    for kind in ("python", "native"):
        with open(outs[kind] / "runs.csv", newline="") as fh:
            text.append([{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(fh)])
    assert text[0][0] == text[1][0] and text[0][0]["final_error"] != "nan"     # the ok run, as text
    assert nat[1]["message"] == py[1]["message"] and nat[1]["message"].startswith("diverged: navigator.x, navigator.y")
    assert "navigator: initialization failed" in nat[2]["message"]
    assert all(math.isnan(r[m]) for r in nat[1:] for m in METRICS)


def test_an_interrupted_native_sweep_keeps_every_row_that_arrived(fmu_dir, native_fmu_dir, tmp_path):
    """SIGINT while a native sweep runs its batches (several runs a task): exit 130, the rows that
    arrived kept, each a whole run, and no temporary folder left."""
    tmp = _fresh_tmpdir(tmp_path)
    out = tmp_path / "out"
    p = popen_cli("sweep", POOL, "--seeds", "3000", "--workers", "2", "--native", "--out", out, "--build-dir",
                  fmu_dir, "--no-plots", "--no-progress", env={"TMPDIR": str(tmp)}, start_new_session=True)
    runs = out / "runs.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (runs.exists() and len(runs.read_text().splitlines()) > 30):
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)
    stdout, err = p.communicate(timeout=120)
    check_row("21.3", p.returncode, err, stdout)
    rows = read_runs(runs)
    assert 30 <= len(rows) < 3000 and all(r["status"] == "ok" for r in rows)
    assert f"interrupted (SIGINT): {len(rows)} of 3000 runs kept in " in err and "Traceback" not in err
    assert os.listdir(tmp) == []
