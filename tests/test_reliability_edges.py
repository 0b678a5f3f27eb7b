"""Hostile inputs at the edges (docs/reliability.md, rows 14.x): member FMUs past the archive's
limits, output folders that cannot be written, a full temporary folder, a build cache holding an
FMU cut short, and ``--set`` keys with no variable."""

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from auvnav.cosim import ssp
from auvnav.cosim.master import CosimError, simulate_system
from reliability import POOL, check_row, cli, run_args, subprocess_cli

PAD = ('<ScalarVariable name="pad{i}" valueReference="{vr}" causality="local" variability="continuous">'
       '<Real/></ScalarVariable>')


def fat_fmu(src: Path, dst: Path, variables: int) -> Path:
    """A copy of the FMU ``src`` whose modelDescription.xml declares ``variables`` more local
    variables, written in streaming (the test holds no copy of the description in memory)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename != "modelDescription.xml":
                zout.writestr(info, data)
                continue
            head, _, tail = data.partition(b"</ModelVariables>")
            with zout.open("modelDescription.xml", "w", force_zip64=True) as f:
                f.write(head)
                for start in range(0, variables, 10_000):
                    f.write("".join(PAD.format(i=i, vr=100_000 + i)
                                    for i in range(start, min(start + 10_000, variables))).encode())
                f.write(b"</ModelVariables>" + tail)
    return dst


def ssp_with(packed: Path, dst: Path, member: str, fmu: Path) -> Path:
    """A copy of the archive ``packed`` with its ``member`` replaced by the file ``fmu`` (stored)."""
    with zipfile.ZipFile(packed) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = fmu.read_bytes() if info.filename == member else zin.read(info)
            zout.writestr(info, data)
    return dst


@pytest.fixture(scope="module")
def packed(fmu_dir, tmp_path_factory):
    return ssp.pack_system(POOL, [fmu_dir], tmp_path_factory.mktemp("ssp") / "pool.ssp")


def test_a_member_fmu_of_a_million_variables_is_refused(capsys, fmu_dir, packed, tmp_path):
    fmu = fat_fmu(fmu_dir / "Vehicle.fmu", tmp_path / "Vehicle.fmu", 1_000_000)
    arc = ssp_with(packed, tmp_path / "fat.ssp", "resources/Vehicle.fmu", fmu)
    assert arc.stat().st_size < 10 << 20                       # 6-7 MB on disk, 124 MB of description
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("14.1", code, err)
    assert f"{arc}!/resources/Vehicle.fmu: member FMU: modelDescription.xml is " in err
    assert "more than the limit of 16777216 bytes for an FMU's model description " in err
    assert "(auvnav.cosim.ssp.LIMITS['fmu_description_bytes'])" in err
    assert "running pool" not in out


def test_a_member_fmu_of_too_many_variables_is_refused(capsys, fmu_dir, packed, tmp_path):
    # 60 000 variables in 7 MB of description: within the size limit, past the count
    fmu = fat_fmu(fmu_dir / "Vehicle.fmu", tmp_path / "Vehicle.fmu", 60_000)
    with zipfile.ZipFile(fmu) as zf:
        assert zf.getinfo("modelDescription.xml").file_size < ssp.LIMITS["fmu_description_bytes"]
    arc = ssp_with(packed, tmp_path / "many.ssp", "resources/Vehicle.fmu", fmu)
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("14.1", code, err)
    assert (f"{arc}!/resources/Vehicle.fmu: member FMU: modelDescription.xml declares more than the limit "
            f"of 50000 variables") in err
    # the same FMU beside an .ssd is refused by the master before fmpy reads it
    system = tmp_path / "pool"
    shutil.copytree(POOL, system)
    (system / "resources").mkdir()
    shutil.copy(fmu, system / "resources" / "Vehicle.fmu")
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out2", system=system))
    check_row("14.1", code, err)
    assert f"{system / 'resources' / 'Vehicle.fmu'}: modelDescription.xml declares more than the limit" in err


def test_a_compression_bomb_inside_a_member_fmu_is_refused(capsys, fmu_dir, packed, tmp_path):
    fmu = tmp_path / "Sonar.fmu"
    shutil.copy(fmu_dir / "Sonar.fmu", fmu)
    with zipfile.ZipFile(fmu, "a") as zf:
        zf.writestr("resources/zeros.bin", b"\0" * (64 << 20), compress_type=zipfile.ZIP_DEFLATED)
    arc = ssp_with(packed, tmp_path / "bomb.ssp", "resources/Sonar.fmu", fmu)
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("14.1", code, err)
    assert f"{arc}!/resources/Sonar.fmu: member FMU: member 'resources/zeros.bin' is compressed " in err


def test_our_member_fmus_pass_the_limits(packed):
    from auvnav.cosim.fmulimits import fmu_problem

    with zipfile.ZipFile(packed) as zf:
        fmus = [i for i in zf.infolist() if i.filename.endswith(".fmu")]
        assert len(fmus) == 4
        for info in fmus:
            with zf.open(info) as f:
                assert fmu_problem(f, ssp.LIMITS) is None


def test_an_export_folder_that_cannot_be_made_is_named(capsys, fmu_dir, tmp_path):
    (tmp_path / "file").write_text("in the way")
    code, out, err = cli(capsys, "export", tmp_path / "file" / "export", "--build-dir", fmu_dir)
    check_row("14.2", code, err)
    assert f"{tmp_path / 'file' / 'export'}: cannot create or write the folder: a file is in the way " \
           f"({tmp_path / 'file'} is a file)" in err
    assert "[Errno" not in err


def test_a_container_path_that_cannot_be_written_is_named(capsys, fmu_dir, tmp_path):
    (tmp_path / "file").write_text("in the way")
    code, out, err = cli(capsys, "container", POOL, "--build-dir", fmu_dir, "--out", tmp_path / "file" / "c.fmu")
    check_row("14.3", code, err)
    assert f"{tmp_path / 'file'}: cannot create or write the folder: a file is in the way; expected the folder " \
           "of the container FMU to write" in err
    code, out, err = cli(capsys, "container", POOL, "--build-dir", fmu_dir, "--out", tmp_path)
    check_row("14.3", code, err)
    assert f"{tmp_path}: is a folder; expected the container FMU to write (a .fmu file)" in err
    assert "[Errno" not in err


def _tmpfs(folder: Path, *options: str):
    """Mount a 64 kB tmpfs on ``folder``, or skip (saying why) where that cannot be done."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a small tmpfs needs root (mount -t tmpfs)")
    folder.mkdir(parents=True, exist_ok=True)
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join(("size=64k",) + options), "tmpfs", str(folder)],
                       capture_output=True, text=True)
    if p.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {p.stderr.strip()}")


@pytest.fixture
def small_tmpfs(tmp_path):
    folder = tmp_path / "tiny tmp"
    yield folder
    subprocess.run(["umount", str(folder)], capture_output=True)


@pytest.mark.slow
def test_a_read_only_export_folder_is_named(capsys, fmu_dir, small_tmpfs):
    _tmpfs(small_tmpfs, "ro")
    code, out, err = cli(capsys, "export", small_tmpfs / "export", "--build-dir", fmu_dir)
    check_row("14.2", code, err)
    assert f"{small_tmpfs / 'export'}: cannot create or write the folder (Read-only file system)" in err


@pytest.mark.slow
def test_a_full_temporary_folder_is_named(fmu_dir, packed, tmp_path, small_tmpfs):
    _tmpfs(small_tmpfs)
    env = {"TMPDIR": str(small_tmpfs), "AUVNAV_FMU_CACHE": "0"}     # unpacked in TMPDIR, not the cache
    for system in (POOL, packed):
        p = subprocess_cli(*run_args(fmu_dir, tmp_path / "out", "--stop-time", "1", system=system), env=env)
        check_row("14.4", p.returncode, p.stderr)
        assert f"no space left in the temporary folder {small_tmpfs} to unpack " in p.stderr
        assert "not a readable FMU" not in p.stderr and "cannot extract it" not in p.stderr
        assert list(small_tmpfs.iterdir()) == []                  # nothing half-unpacked left in it
    p = subprocess_cli("container", POOL, "--build-dir", fmu_dir, "--out", tmp_path / "c.fmu", env=env)
    check_row("14.4", p.returncode, p.stderr)
    assert f"no space left in the temporary folder {small_tmpfs} to assemble the container " in p.stderr


def test_a_truncated_fmu_in_the_build_cache_is_built_again(capsys, fmu_dir, tmp_path):
    build = tmp_path / "build"
    shutil.copytree(fmu_dir, build, ignore=shutil.ignore_patterns("native", "fmi3", "*.lock"))
    whole = (build / "Sonar.fmu").read_bytes()
    (build / "Sonar.fmu").write_bytes(whole[:len(whole) // 3])      # a copy or a disk cut short
    code, out, err = cli(capsys, *run_args(build, tmp_path / "out", "--stop-time", "1"))
    check_row("14.5", code, err, out)
    assert f"{build / 'Sonar.fmu'}: not an intact FMU (cut short?): building it again" in err
    assert (build / "Sonar.fmu").read_bytes() == whole              # the same FMU, byte for byte
    # a host that runs the cache without building names the file and the command that remakes it
    (build / "Sonar.fmu").write_bytes(whole[:len(whole) // 3])
    with pytest.raises(CosimError) as e:
        simulate_system(POOL, build_dir=build, stop_time=1.0, echo_log=False)
    assert f"{build / 'Sonar.fmu'} is not a readable FMU (zip archive): " in str(e.value)
    assert "it is in a build folder: rebuild it with `auvnav build`" in str(e.value)


@pytest.mark.parametrize("setting, message", [
    ("navigator.=5", "--set navigator.=5: no variable after 'navigator.'; expected component.variable=value"),
    (".mu=5", "--set .mu=5: no component before '.mu'; expected component.variable=value"),
])
def test_a_set_key_without_its_variable_is_named(capsys, fmu_dir, tmp_path, setting, message):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", setting))
    check_row("14.6", code, err)
    assert message in err and "unknown component" not in err
    assert not (tmp_path / "out").exists()
