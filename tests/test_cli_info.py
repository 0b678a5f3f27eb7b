"""``auvnav --version``, ``auvnav systems`` and ``auvnav show SYSTEM``: what a new user asks first."""

import importlib.metadata
import re

from auvnav.cosim import ssp
from reliability import POOL, REPO, cli

SYSTEMS = sorted(d for d in (REPO / "systems").iterdir() if (d / "SystemStructure.ssd").is_file())


def test_version_is_the_package_metadata(capsys):
    code, out, err = cli(capsys, "--version")
    assert code == 0
    assert out.strip() == f"auvnav {importlib.metadata.version('auvnav')}"


def test_systems_lists_every_system_with_its_title(capsys):
    code, out, err = cli(capsys, "systems")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert len(lines) == len(SYSTEMS) + 1 and lines[-1].startswith(f"({len(SYSTEMS)} systems;")
    for line, folder in zip(lines, SYSTEMS):
        title = (folder / "README.md").read_text(encoding="utf-8").splitlines()[0]
        assert title.startswith(f"# {folder.name}: ")
        assert re.fullmatch(rf"{re.escape(folder.name)} +{re.escape(title.partition(': ')[2])}", line), line
    assert re.search(r"^pool +sonar navigation in a rectangular pool$", out, re.M)


def _show(capsys, system):
    code, out, err = cli(capsys, "show", system)
    assert code == 0 and err == "", err
    return out


def test_show_prints_components_connections_parameters_and_what_it_reproduces(capsys):
    out = _show(capsys, "pool")
    system = ssp.read_system(POOL)
    assert out.startswith("pool: sonar navigation in a rectangular pool\n")
    assert "The thesis's pool experiment (Chapter 3, Fig. 3.1 and 3.2)." in out
    assert re.search(r"^  vehicle +resources/Vehicle\.fmu +AUV dynamics with compass and velocimeter", out, re.M)
    assert re.search(r"^  navigator +resources/Navigator\.fmu +Potential-function map and LMS", out, re.M)
    section = out.split("connections (9):\n")[1].split("\n\n")[0].splitlines()
    assert section == [f"  {c}" for c in system.connections]
    assert "  vehicle.x -> sonar.x" in section and "  navigator.y -> smoother.y_in" in section
    params = out.split("parameters (30, ")[1].split("\n\n")[0].splitlines()[1:]
    assert len(params) == 30
    # the values of the .ssv files, as written there
    for line in ("  navigator.lambda = 50", "  navigator.mu = 5", "  navigator.x0 = 3.5", "  vehicle.v0 = 0.328",
                 "  vehicle.use_schedule = true", "  smoother.window = 400", "  sonar.world[1].c = 12"):
        assert line in params, line
    assert out.rstrip().endswith("default experiment: start 0 s, stop 72 s, step 0.0225 s")


def test_show_of_a_packed_system_reads_it_from_the_archive(capsys, fmu_dir, tmp_path):
    packed = ssp.pack_system(POOL, [fmu_dir], tmp_path / "pool.ssp")
    folder, archive = _show(capsys, "pool").splitlines(), _show(capsys, packed).splitlines()
    assert archive[1] == f"  {packed}"
    assert archive[:1] + archive[2:] == folder[:1] + folder[2:]


def test_show_of_an_unknown_system_names_the_systems(capsys):
    code, out, err = cli(capsys, "show", "nosuch")
    assert code == 2
    assert "nosuch: no such system folder, .ssd or .ssp (systems: convergence-1d, " in err
