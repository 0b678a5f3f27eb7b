"""Paths with spaces, non-ASCII letters, '%' and '#' (docs/reliability.md): TMPDIR (where the FMUs
are extracted), --out, --build-dir and the system's own folder. Child processes: TMPDIR is read
once per process."""

import shutil

import numpy as np
import pytest

from auvnav.cosim.master import simulate_system
from auvnav.cosim.results import Result
from reliability import POOL, check_row, subprocess_cli

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow

WEIRD = ["with space", "with ü", "with %41", "with #1"]


@pytest.fixture(scope="module")
def reference(fmu_dir):
    return simulate_system(POOL, build_dir=fmu_dir, stop_time=2.0, echo_log=False)


@pytest.mark.parametrize("name", WEIRD)
def test_tmpdir_with_any_letters(fmu_dir, tmp_path, reference, name):
    tmp = tmp_path / name
    tmp.mkdir()
    p = subprocess_cli("run", POOL, "--build-dir", fmu_dir, "--out", tmp_path / "out", "--no-plots",
                       "--stop-time", "2", env={"TMPDIR": str(tmp), "AUVNAV_FMU_CACHE": "0"})   # unpacked there
    check_row("3.1", p.returncode, p.stderr)
    r = Result.read_csv(tmp_path / "out" / "results.csv")
    assert np.array_equal(r["navigator.x"], reference["navigator.x"])
    assert list(tmp.iterdir()) == []                 # nothing left behind in it either


def test_out_build_dir_system_and_tmpdir_all_with_odd_letters(tmp_path, reference):
    odd = tmp_path / "ü %23 #x"
    tmp, system = odd / "tmp ü%#", odd / "systems ü%#" / "pool"
    tmp.mkdir(parents=True)
    shutil.copytree(POOL, system)
    p = subprocess_cli("run", system, "--build-dir", odd / "build ü%#", "--out", odd / "out ü%#", "--stop-time", "2",
                       env={"TMPDIR": str(tmp)})
    check_row("3.2", p.returncode, p.stderr)
    r = Result.read_csv(odd / "out ü%#" / "results.csv")
    assert np.array_equal(r["navigator.x"], reference["navigator.x"])
    assert (odd / "out ü%#" / "track.png").stat().st_size > 10000
    assert list(tmp.iterdir()) == []


def test_container_with_a_tmpdir_of_odd_letters(fmu_dir, tmp_path):
    plain, odd = tmp_path / "plain", tmp_path / "ü %20 #x ✓"
    plain.mkdir()
    odd.mkdir()
    out = {}
    for tmp in (plain, odd):
        out[tmp] = tmp_path / f"{tmp.name}.fmu"
        p = subprocess_cli("container", POOL, "--build-dir", fmu_dir, "--out", out[tmp], env={"TMPDIR": str(tmp)})
        check_row("14.7", p.returncode, p.stderr, p.stdout)
        assert f"wrote {out[tmp]}" in p.stdout
        assert list(tmp.iterdir()) == []
    assert out[odd].read_bytes() == out[plain].read_bytes()          # the same container, byte for byte
