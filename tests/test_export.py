"""What an importing user gets: ``auvnav export DIR`` and the FMU readmes (fmus/<Model>/README.md)."""

import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from packaging.requirements import Requirement

from auvnav.cli import main as cli_main
from auvnav.cosim import ssp
from auvnav.cosim.build import discover_slaves
from auvnav.cosim.export import export, fmu_requirements
from auvnav.cosim.fmudocs import BEGIN, END, check_readme, model_folders
from auvnav.cosim.hardexit import script_tail
from auvnav.cosim.paths import FMUS_DIR, SYSTEMS_DIR
from auvnav.cosim.references import read_csv

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
MODELS = sorted(discover_slaves())
SYSTEMS = sorted(d.name for d in SYSTEMS_DIR.iterdir() if (d / "SystemStructure.ssd").is_file())


@pytest.fixture(scope="module")
def exported(fmu_dir, tmp_path_factory):
    # ensure=False: never rebuild the session's FMUs (other tests have them loaded)
    out = tmp_path_factory.mktemp("export") / "auvnav-export"
    export(out, build_dir=fmu_dir, ensure=False)
    return out


def test_export_cli(fmu_dir, tmp_path, capsys):
    build = tmp_path / "build"                # a copy: the CLI may rebuild it if sources changed
    shutil.copytree(fmu_dir, build)
    assert cli_main(["export", str(tmp_path / "exp"), "--build-dir", str(build)]) == 0
    out = capsys.readouterr().out
    assert "requirements.txt" in out and "IMPORTING.md" in out and "pool.ssp" in out
    assert (tmp_path / "exp" / "systems" / "pool.ssp").is_file()


def test_export_holds_every_fmu_and_system(exported):
    for m in MODELS:
        fmu = exported / "fmus" / f"{m}.fmu"
        assert fmu.is_file(), m
        with zipfile.ZipFile(fmu) as zf:   # for `pythonfmu deploy -f`
            assert zf.read("resources/requirements.txt") == (exported / "requirements.txt").read_bytes()
    for s in SYSTEMS:
        arc = exported / "systems" / f"{s}.ssp"
        system = ssp.read_system(arc)               # checks the SSD against the SSP XSD
        for comp in system.components:               # every FMU is inside the archive
            assert ssp.resolve_fmu(system, comp).is_file()
    guide = (exported / "IMPORTING.md").read_text()
    for needle in ("LD_PRELOAD", "_Py_NoneStruct", "PYTHONPATH", "libcosim", "from_ssp_file",
                   "simulate_fmu", "pip install -r requirements.txt", "pythonfmu deploy", "output_interval"):
        assert needle in guide, needle
    for m in MODELS:
        assert f"fmus/{m}.fmu" in guide


def test_requirements_parse_and_match_what_the_fmus_import(exported):
    lines = [ln.strip() for ln in (exported / "requirements.txt").read_text().splitlines()]
    reqs = [Requirement(ln) for ln in lines if ln and not ln.startswith("#")]
    names = {r.name.lower() for r in reqs}
    assert "numpy" in names                               # the core uses numpy
    assert "pythonfmu" not in names                       # bundled in every FMU
    assert "pythonfmu3" not in names                      # FMI 3 only: not for these FMI 2 FMUs
    assert not names & {"fmpy", "matplotlib", "lxml", "auvnav"}   # host tools, not FMU needs
    from importlib.metadata import version
    for r in reqs:                                        # the tested versions, installed here
        assert r.specifier.contains(version(r.name)), str(r)
    assert set(fmu_requirements()) == {r.name for r in reqs}


def test_exported_fmu_runs_outside_the_repo(exported, tmp_path):
    """The exported Vehicle under a fresh fmpy process whose cwd is not the checkout."""
    script = textwrap.dedent("""
        import json, os, sys
        from fmpy import simulate_fmu
        r = simulate_fmu("auvnav-export/fmus/Vehicle.fmu", stop_time=18, output_interval=0.0225,
                         output=["x", "y", "theta"])
        print(json.dumps({"t": r["time"].tolist(), "x": r["x"].tolist(), "y": r["y"].tolist(),
                          "cwd": os.getcwd(), "mods": sorted(m for m in sys.modules if m == "auvnav" or m.startswith("auvnav."))}))
    """) + script_tail()       # as source: the host shows the FMU runs without importing auvnav
    run_dir = exported.parent
    assert REPO not in run_dir.parents and run_dir != REPO
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    proc = subprocess.run([sys.executable, "-c", script], cwd=run_dir, env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["mods"] == []                              # the FMU imported no auvnav package
    ref = read_csv(FMUS_DIR / "Vehicle" / "Vehicle_ref.csv")
    assert len(got["x"]) == len(ref["x"])
    assert np.max(np.abs(np.array(got["x"]) - ref["x"])) <= 1e-12
    assert np.max(np.abs(np.array(got["y"]) - ref["y"])) <= 1e-12


# ----------------------------------------------------------------------------- FMU readmes
@pytest.mark.parametrize("model", MODELS)
def test_fmu_readme_is_current(model, fmu_dir):
    folder = model_folders()[model]
    problems = check_readme(model, fmu_dir / f"{model}.fmu", folder)
    assert not problems, ("\n".join(problems)
                          + "\nregenerate with: python -m auvnav.cosim.fmudocs")
    text = (folder / "README.md").read_text()
    eq = text.split(BEGIN, 1)[1].split(END, 1)[0]
    assert any(k in eq for k in ("Eq.", "Appendix", "Ch.", "Fig.")), "equations block cites no thesis equation"
    ref = folder / f"{model}_ref.csv"
    if ref.is_file():
        png = folder / f"{model}_ref.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({png.name})" in text
        assert f"{model}_in.csv" in text or not (folder / f"{model}_in.csv").is_file()


def test_readme_check_catches_a_missing_variable(fmu_dir, tmp_path):
    folder = tmp_path / "Smoother"
    folder.mkdir()
    text = (FMUS_DIR / "Smoother" / "README.md").read_text()
    (folder / "README.md").write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("| `window`")))
    for f in ("Smoother_ref.csv", "Smoother_ref.png"):
        (folder / f).write_bytes((FMUS_DIR / "Smoother" / f).read_bytes())
    problems = check_readme("Smoother", fmu_dir / "Smoother.fmu", folder)
    assert any("'window'" in p for p in problems)
