"""What a run costs outside its step loop: no heavy import a run does not need, the results on
disk before the plots start, and the numpy nearest-distance search that spares a short run
scipy's import giving scipy's numbers bit for bit."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvnav import metrics

REPO = Path(__file__).resolve().parents[1]

# The CLI's main in a fresh interpreter, then which heavy packages it imported
CHILD = r'''
import json, os, sys
from auvnav.cli import main
code = main(sys.argv[1:])
heavy = sorted({m.split(".")[0] for m in sys.modules} & {"matplotlib", "scipy", "pandas", "dask", "distributed",
                                                       "xmlschema", "pythonfmu3"})
print("HEAVY " + json.dumps(heavy))
sys.stdout.flush()
os._exit(code)
'''


def _heavy(*args) -> tuple[int, list, str]:
    p = subprocess.run([sys.executable, "-c", CHILD, *map(str, args)], capture_output=True, text=True, cwd=REPO)
    line = [x for x in p.stdout.splitlines() if x.startswith("HEAVY ")]
    assert line, p.stdout + p.stderr
    return p.returncode, json.loads(line[-1][6:]), p.stdout


@pytest.mark.parametrize("native", [False, True])
def test_run_without_plots_imports_neither_matplotlib_nor_scipy(native, fmu_dir, tmp_path, request):
    if native:
        request.getfixturevalue("native_fmu_dir")
    code, heavy, out = _heavy("run", "pool", "--no-plots", *(["--native"] if native else []),
                              "--build-dir", fmu_dir, "--out", tmp_path / "o")
    assert code == 0, out
    assert "smoothed, RMS to the track  0.103 ft" in out     # the figure that needs the nearest distances
    assert heavy == []


def test_results_are_complete_before_the_plots_start(fmu_dir, tmp_path, monkeypatch, cli):
    import auvnav.viz as viz

    seen = {}
    draw = viz.run_figures

    def spy(result, params, out_dir, title=""):
        seen["csv"] = (Path(out_dir) / "results.csv").read_bytes()
        seen["json"] = (Path(out_dir) / "results.json").read_bytes()
        return draw(result, params, out_dir, title)

    monkeypatch.setattr(viz, "run_figures", spy)
    r = cli("run", "pool", "--build-dir", fmu_dir, "--out", tmp_path / "o")
    assert r.returncode == 0, r.stderr
    assert "wrote " + str(tmp_path / "o" / "error.png") in r.stdout
    assert seen["csv"] == (tmp_path / "o" / "results.csv").read_bytes()
    assert seen["json"] == (tmp_path / "o" / "results.json").read_bytes()
    assert seen["csv"].count(b"\n") == 3202
    meta = json.loads(seen["json"])
    assert meta["status"] == "ok" and meta["figures"]["smoothed_track_distance_rms"] == pytest.approx(0.103, abs=5e-4)


def _kdtree(xt, yt, xq, yq):
    from scipy.spatial import cKDTree

    return cKDTree(np.column_stack([xt, yt])).query(np.column_stack([xq, yq]))[0]


@pytest.mark.parametrize("kind", ["scatter", "walk", "ties", "one x", "one point"])
def test_numpy_nearest_is_the_kd_trees_bit_for_bit(kind):
    rng = np.random.default_rng(7)
    for _ in range(25):
        n, m = int(rng.integers(1, 2500)), int(rng.integers(1, 2500))
        if kind == "scatter":
            xt, yt = rng.normal(size=n) * 10, rng.normal(size=n) * 10
        elif kind == "walk":
            xt, yt = np.cumsum(rng.normal(size=(2, n)) * 0.05, axis=1)
        elif kind == "ties":
            xt, yt = rng.integers(0, 5, n).astype(float), rng.integers(0, 5, n).astype(float)
        elif kind == "one x":
            xt, yt = np.full(n, 3.0), rng.normal(size=n)
        else:
            xt, yt = rng.normal(size=1), rng.normal(size=1)
        pick = rng.integers(0, len(xt), m)
        xq, yq = xt[pick] + rng.normal(size=m) * 0.1, yt[pick] + rng.normal(size=m) * 0.1
        if kind == "ties":
            xq, yq = np.round(xq * 2) / 2, np.round(yq * 2) / 2
        got, want = metrics._nearest(xt, yt, xq, yq), _kdtree(xt, yt, xq, yq)
        assert got.tobytes() == want.tobytes()


def test_track_distance_the_same_either_way(monkeypatch):
    """A windowed track distance over a lapped path with NaNs: the numpy search (every block
    small enough) and scipy's k-d tree (every block too large) give the same bytes."""
    rng = np.random.default_rng(3)
    t = np.arange(12000) * 0.0225
    xt, yt = 20 * np.cos(t / 20) + 0.01 * rng.normal(size=t.size), 10 * np.sin(t / 20)
    xe, ye = np.roll(xt, 200) + 0.05, np.roll(yt, 200)
    xe[[5, 700, 9000]] = np.nan
    xt[[10, 4000]] = np.nan
    args = (xt, yt, xe, ye)
    monkeypatch.setattr(metrics, "NUMPY_PAIRS", 1 << 62)
    a = metrics.track_distance(*args, t_true=t, t_est=t, window=60.0)
    monkeypatch.setattr(metrics, "NUMPY_PAIRS", 0)
    b = metrics.track_distance(*args, t_true=t, t_est=t, window=60.0)
    assert np.isnan(a[[5, 700, 9000]]).all() and np.isfinite(np.delete(a, [5, 700, 9000])).all()
    assert a.tobytes() == b.tobytes()


def test_native_build_check_sees_a_same_size_edit(native_fmu_dir, fmu_dir, tmp_path):
    """The native build check trusts the files' status key recorded with a build only while every
    file is as it was: a same-size edit of a C source (another mtime) rebuilds that FMU, and its
    sources/ hold the edit; an untouched tree rebuilds nothing."""
    import shutil
    import zipfile

    from auvnav.cosim.native import BUILD_INFO, ensure_native_fmus
    from auvnav.cosim.paths import FMUS_DIR

    build, fmus = tmp_path / "build", tmp_path / "fmus"
    shutil.copytree(fmu_dir, build)
    shutil.copytree(FMUS_DIR, fmus, ignore=shutil.ignore_patterns("__pycache__"))
    ensure_native_fmus(build, 2, fmus_dir=fmus)            # digests as built: nothing rebuilt, keys recorded
    sonar = build / "native" / "Sonar.fmu"
    before = {p.name: p.stat().st_mtime_ns for p in (build / "native").glob("*.fmu")}
    info = json.loads((build / "native" / BUILD_INFO).read_text())["fmus"]
    assert all(len(e.get("inputs", "")) == 64 for e in info.values())
    ensure_native_fmus(build, 2, fmus_dir=fmus)
    assert {p.name: p.stat().st_mtime_ns for p in (build / "native").glob("*.fmu")} == before
    src = fmus / "Sonar" / "native" / "sonar.c"
    text = src.read_bytes()
    i = text.index(b"/*") + 3
    edited = text[:i] + (b"Z" if text[i:i + 1] != b"Z" else b"Y") + text[i + 1:]
    assert len(edited) == len(text)
    src.write_bytes(edited)
    ensure_native_fmus(build, 2, fmus_dir=fmus)
    after = {p.name: p.stat().st_mtime_ns for p in (build / "native").glob("*.fmu")}
    assert [n for n in after if after[n] != before[n]] == ["Sonar.fmu"]
    with zipfile.ZipFile(sonar) as z:
        assert z.read("sources/sonar.c") == edited
    ensure_native_fmus(build, 2, fmus_dir=fmus)
    assert sonar.stat().st_mtime_ns == after["Sonar.fmu"]


def test_the_command_table_is_what_the_modules_register():
    """cli.COMMANDS (which module a command line imports) against what every module of
    auvnav.commands registers: the same commands, none left out."""
    import argparse
    import importlib
    import pkgutil

    from auvnav import cli, commands

    seen = {}
    for info in pkgutil.iter_modules(commands.__path__):
        module = importlib.import_module(f"auvnav.commands.{info.name}")
        if hasattr(module, "register"):
            sub = argparse.ArgumentParser().add_subparsers()
            module.register(sub)
            seen.update({name: info.name for name in sub.choices})
    assert seen == cli.COMMANDS
    assert set(cli.make_parser()._subparsers._group_actions[0].choices) == set(seen)
    assert set(cli.make_parser("run")._subparsers._group_actions[0].choices) == {"build", "run"}


ONE_COMMAND = r'''
import sys
from auvnav.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(sorted(m for m in sys.modules if m.startswith("auvnav.commands.")))
'''


@pytest.mark.parametrize("args, modules", [
    (["run", "--help"], ["auvnav.commands.build_run"]),
    (["tune", "--help"], ["auvnav.commands.tune"]),
    (["--help"], None),
])
def test_a_command_line_imports_the_module_of_its_command_only(args, modules):
    p = subprocess.run([sys.executable, "-c", ONE_COMMAND, *args], capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr
    got = ast.literal_eval(p.stdout.strip().splitlines()[-1])
    if modules is None:             # the help lists every command: every module registered
        assert "plot-map" in p.stdout and "tune" in p.stdout and len(got) == 9
    else:
        assert got == modules


def test_the_build_check_sees_a_same_size_edit_of_a_slave(tmp_path):
    """ensure_fmus trusts the digest recorded with a build while every file it is made of has the
    status recorded with it (size, times, inode): a same-size edit of the slave script (another
    mtime) rebuilds; an untouched tree, the FMU as built, rebuilds nothing and reads no source."""
    from test_build import _write_project

    from auvnav.cosim import build

    fmus, core = _write_project(tmp_path)
    out = tmp_path / "out"
    fmu = build.ensure_fmus(out, fmus_dir=fmus, core_dir=core)["Gain"]
    build.ensure_fmus(out, fmus_dir=fmus, core_dir=core)                 # records the files' status
    info = json.loads((out / build.BUILD_INFO).read_text())
    assert len(info["inputs"]) == 64 and list(info["status"]) == ["Gain"]
    mtime = fmu.stat().st_mtime_ns
    digests = []
    real = build.fmu_sources_digest
    build.fmu_sources_digest = lambda *a, **k: digests.append(1) or real(*a, **k)
    try:
        build.ensure_fmus(out, fmus_dir=fmus, core_dir=core)
        assert digests == [] and fmu.stat().st_mtime_ns == mtime         # nothing read, nothing built
        script = fmus / "Gain" / "auvnav_gain.py"
        text = script.read_text()
        edited = text.replace("k", "K", 1) if "k" in text else text[:-1] + "#"
        assert len(edited) == len(text) and edited != text
        script.write_text(edited)
        build.ensure_fmus(out, fmus_dir=fmus, core_dir=core)
        assert digests and fmu.stat().st_mtime_ns != mtime                # hashed again, rebuilt
    finally:
        build.fmu_sources_digest = real


PLOTTED = r'''
import json, os, sys
from auvnav.cli import main
code = main(sys.argv[1:])
print("MODULES " + json.dumps(sorted(m for m in sys.modules if m.startswith("auvnav."))))
sys.stdout.flush()
os._exit(code)
'''


def test_the_plots_import_only_the_modules_that_draw_a_run(fmu_dir, tmp_path):
    """auvnav.viz.FIGURE_MODULES is every module that defines figures(); a run of the pool with
    its plots imports those, and neither the tune, sweep, map nor diagram figures nor the guidance
    it does not have; the pool's three figures are written as before."""
    import auvnav.viz as viz

    assert list(viz.FIGURE_MODULES) == viz.figure_modules()
    p = subprocess.run([sys.executable, "-c", PLOTTED, "run", "pool", "--stop-time", "9", "--build-dir", str(fmu_dir),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr
    modules = json.loads(next(x for x in p.stdout.splitlines() if x.startswith("MODULES "))[8:])
    assert {f"auvnav.viz.{m}" for m in viz.FIGURE_MODULES} <= set(modules)
    assert not {"auvnav.viz.tune", "auvnav.viz.sweep", "auvnav.viz.maps", "auvnav.viz.diagram",
                "auvnav.cosim.tune", "auvnav.guidance"} & set(modules)
    assert [x for x in p.stdout.splitlines() if x.startswith("wrote ") and x.endswith(".png")] == \
        [f"wrote {tmp_path / 'o' / n}.png" for n in ("track", "smoothed", "error")]
