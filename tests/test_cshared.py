"""The C code compiled at run time (auvnav/cosim/cshared.py): the step loop, the results
formatter and the track's nearest-point grid all go to the user's cache folder, none to TMPDIR."""

import pytest

from reliability import POOL, subprocess_cli

NAMES = ("csvformat", "nearest", "steploop")


@pytest.mark.slow
def test_a_native_run_compiles_its_three_libraries_into_the_user_cache_not_tmpdir(native_fmu_dir, tmp_path):
    """A native run (the C step loop, the C results writer and the track distance of its summary)
    in a fresh cache folder: the three libraries are compiled there, TMPDIR is left empty, and a
    second run reuses them (not compiled again) and writes the same bytes."""
    build = native_fmu_dir.parent
    tmp, cache = tmp_path / "tmp", tmp_path / "cache"
    tmp.mkdir()
    env = {"TMPDIR": str(tmp), "XDG_CACHE_HOME": str(cache)}
    runs, stamps = [], []
    for k in range(2):
        out = tmp_path / f"out{k}"
        p = subprocess_cli("run", POOL, "--native", "--build-dir", build, "--out", out, "--no-plots",
                           "--stop-time", "20", env=env)
        assert p.returncode == 0, p.stderr
        libs = sorted((cache / "auvnav").iterdir())
        assert [f.name.split("-")[1] for f in libs] == list(NAMES), libs
        assert all(f.suffix == ".so" and f.stat().st_size > 1000 for f in libs)
        assert list(tmp.iterdir()) == []
        stamps.append([(f.name, f.stat().st_mtime_ns) for f in libs])
        runs.append((out / "results.csv").read_bytes())
    assert stamps[0] == stamps[1]                     # found in the cache, not compiled again
    assert runs[0] == runs[1] and runs[0].count(b"\n") > 100
