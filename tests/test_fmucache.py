"""The cache of unpacked FMUs (auvnav.cosim.hosts.fmucache): a run unpacks an FMU once, keyed by
the digest of its archive; a changed archive (same path, size and times) is unpacked anew;
concurrent runs each get whole folders and the same numbers; where the cache cannot be used
(off, a path pythonfmu cannot take, a full disk) the run unpacks into TMPDIR as before."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim.hosts import fmucache, fmufile
from auvnav.cosim.master import Simulation, simulate_system
from auvnav.cosim import ssp

REPO = Path(__file__).resolve().parents[1]
POOL = REPO / "systems" / "pool"


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv(fmucache.SWITCH, str(folder))
    return folder


@pytest.fixture
def unpacks(monkeypatch) -> list:
    """Every FMU a run unpacks (fmufile._unpack), by file name."""
    seen = []
    real = fmufile._unpack

    def counting(path, folder):
        seen.append(Path(path).name)
        return real(path, folder)

    monkeypatch.setattr(fmufile, "_unpack", counting)
    return seen


def _run(build, stop=4.5, **kw):
    return simulate_system(POOL, build_dir=build, stop_time=stop, echo_log=False, **kw)


def _folders(build) -> dict:
    sim = Simulation(ssp.read_system(POOL), build_dir=build, echo_log=False)
    sim.load()
    try:
        return {c.name: Path(c.host.unzip_dir) for c in sim.components}
    finally:
        sim.close()


def test_a_run_unpacks_each_fmu_once_and_the_next_runs_reuse_it(fmu_dir, cache, unpacks, tmp_path):
    first = _run(fmu_dir)
    assert sorted(unpacks) == ["Navigator.fmu", "Smoother.fmu", "Sonar.fmu", "Vehicle.fmu"]
    entries = sorted(p.name for p in cache.iterdir())
    assert entries == sorted(fmucache.archive_digest(fmu_dir / n) for n in unpacks)
    unpacks.clear()
    again = _run(fmu_dir)
    assert unpacks == []                                      # nothing unpacked, nothing read again
    for name in first.columns:
        assert np.asarray(again[name]).tobytes() == np.asarray(first[name]).tobytes(), name
    folders = _folders(fmu_dir)
    assert {p.parent for p in folders.values()} == {cache}
    assert (folders["sonar"] / "modelDescription.xml").read_bytes() == \
        zipfile.ZipFile(fmu_dir / "Sonar.fmu").read("modelDescription.xml")
    assert not [p for p in cache.iterdir() if p.name.startswith(".tmp-")]


def test_a_changed_archive_is_unpacked_again_even_with_the_same_name_and_times(fmu_dir, cache, unpacks, tmp_path):
    build = tmp_path / "build"
    shutil.copytree(fmu_dir, build, ignore=shutil.ignore_patterns("native", "fmi3", "*.lock"))
    first = _run(build, stop=0.5)
    sonar = build / "Sonar.fmu"
    st = sonar.stat()
    before = _folders(build)["sonar"]
    with zipfile.ZipFile(sonar, "a") as z:        # the archive changed where it is, its times put back
        z.writestr("resources/changed.txt", "another build")
    os.utime(sonar, ns=(st.st_atime_ns, st.st_mtime_ns))
    unpacks.clear()
    again = _run(build, stop=0.5)
    assert unpacks == ["Sonar.fmu"]
    folder = _folders(build)["sonar"]
    assert folder != before and folder.name == fmucache.archive_digest(sonar)
    assert (folder / "resources" / "changed.txt").read_text() == "another build"
    assert not (before / "resources" / "changed.txt").exists()
    assert again["sonar.range"].tobytes() == first["sonar.range"].tobytes()


CONCURRENT = r'''
import sys
import numpy as np
from auvnav.cosim.master import simulate_system
r = simulate_system(sys.argv[1], build_dir=sys.argv[2], stop_time=9.0, echo_log=False)
np.save(sys.argv[3], np.column_stack([np.asarray(r[n], dtype=float) for n in sorted(r.columns)]))
'''


def test_concurrent_runs_on_an_empty_cache_race_safely(fmu_dir, cache, tmp_path):
    """Four processes start on an empty cache at once: each runs to the same numbers as a run
    without the cache, one whole folder per FMU is left and no temporary folder."""
    env = {**os.environ, fmucache.SWITCH: str(cache)}
    procs = [subprocess.Popen([sys.executable, "-c", CONCURRENT, str(POOL), str(fmu_dir), str(tmp_path / f"r{i}.npy")],
                              env=env, cwd=REPO, stderr=subprocess.PIPE, text=True) for i in range(4)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, errs
    off = {**os.environ, fmucache.SWITCH: "0"}
    subprocess.run([sys.executable, "-c", CONCURRENT, str(POOL), str(fmu_dir), str(tmp_path / "ref.npy")],
                   env=off, cwd=REPO, check=True)
    ref = np.load(tmp_path / "ref.npy")
    for i in range(4):
        assert np.load(tmp_path / f"r{i}.npy").tobytes() == ref.tobytes()
    names = sorted(p.name for p in cache.iterdir())
    assert names == sorted(fmucache.archive_digest(fmu_dir / f"{m}.fmu")
                           for m in ("Navigator", "Smoother", "Sonar", "Vehicle"))
    for n in names:
        with zipfile.ZipFile(next(f for f in fmu_dir.glob("*.fmu") if fmucache.archive_digest(f) == n)) as z:
            want = {i.filename for i in z.infolist() if not i.is_dir() and fmufile._run_time_entry(i.filename)}
        got = {p.relative_to(cache / n).as_posix() for p in (cache / n).rglob("*")
               if p.is_file() and "__pycache__" not in p.parts and not p.name.startswith(".auvnav-md")}
        assert got == want


def test_the_threads_of_one_process_filling_one_entry_get_the_same_whole_folder(fmu_dir, cache):
    import threading
    import time

    root = cache
    root.mkdir()
    path = fmu_dir / "Sonar.fmu"
    digest = fmucache.archive_digest(path)
    got, barrier = [], threading.Barrier(4)

    def slow_unpack(p, folder):
        barrier.wait()
        folder = fmufile._unpack(p, folder)
        time.sleep(0.05)
        return folder

    def one():
        got.append(fmucache.fill(root, digest, path, slow_unpack, lambda f: fmufile._description(f, path, "t")))

    threads = [threading.Thread(target=one) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert [g[0] for g in got] == [root / digest] * 4
    assert len({g[1].guid for g in got}) == 1
    assert sorted(p.name for p in root.iterdir()) == [digest]
    assert (root / digest / "modelDescription.xml").is_file()


@pytest.mark.parametrize("setting", ["off", "odd letters", "full disk"])
def test_without_the_cache_a_run_unpacks_into_tmpdir_and_removes_it(fmu_dir, tmp_path, monkeypatch, unpacks, setting):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(fmufile.tempfile, "tempdir", str(tmp))
    seen = {}
    if setting == "off":
        monkeypatch.setenv(fmucache.SWITCH, "0")
    elif setting == "odd letters":                 # a path pythonfmu cannot take in a resource URI
        monkeypatch.setenv(fmucache.SWITCH, str(tmp_path / "cache ü"))
    else:
        monkeypatch.setenv(fmucache.SWITCH, str(tmp_path / "cache"))

        def full(path, folder):
            if str(folder).startswith(str(tmp_path / "cache")):
                raise OSError(errno.ENOSPC, "No space left on device", str(folder))
            return fmufile.extract(str(path), unzipdir=str(folder), include=fmufile._run_time_entry)

        monkeypatch.setattr(fmufile, "_unpack", full)
    real_mkdtemp = fmufile.tempfile.mkdtemp

    def spy(*a, **k):
        d = real_mkdtemp(*a, **k)
        seen.setdefault("dirs", []).append(d)
        return d

    monkeypatch.setattr("auvnav.cosim.master.tempfile.mkdtemp", spy)
    ref = _run(fmu_dir, stop=1.0)
    runs = [Path(d) for d in seen["dirs"] if Path(d).name.startswith("auvnav-run-")]
    assert [d.parent for d in runs] == [tmp]                         # the run's folder in TMPDIR
    assert list(tmp.iterdir()) == []                                 # and removed after it
    if setting == "off":
        assert sorted(unpacks) == ["Navigator.fmu", "Smoother.fmu", "Sonar.fmu", "Vehicle.fmu"]
    folder = tmp_path / ("cache ü" if setting == "odd letters" else "cache")
    assert not folder.exists() or list(folder.iterdir()) == []     # nothing (half-)unpacked in the cache
    monkeypatch.setenv(fmucache.SWITCH, "0")
    assert _run(fmu_dir, stop=1.0)["navigator.x"].tobytes() == ref["navigator.x"].tobytes()


def test_a_broken_pickled_description_is_read_again(fmu_dir, cache, monkeypatch):
    _run(fmu_dir, stop=0.5)
    entry = cache / fmucache.archive_digest(fmu_dir / "Sonar.fmu")
    pickled = fmucache._description_file(entry)
    whole = pickled.read_bytes()
    pickled.write_bytes(whole[: len(whole) // 2])
    folder, md = fmufile.open_fmu(fmu_dir / "Sonar.fmu", cache / "unused", "t")
    assert folder == entry and md.modelName == "Sonar"
    assert pickled.read_bytes() != whole[: len(whole) // 2]
    assert fmucache.lookup(cache, entry.name, None)[1].guid == md.guid


def test_unused_entries_are_removed_when_another_is_added(fmu_dir, cache):
    cache.mkdir()
    old, recent, tmp_left = cache / ("0" * 64), cache / ("1" * 64), cache / ".tmp-abc-x"
    for d in (old, recent, tmp_left):
        d.mkdir()
        (d / "f").write_text("x")
    now = __import__("time").time()
    os.utime(old, (now - 40 * 86400, now - 40 * 86400))
    os.utime(recent, (now - 600, now - 600))
    os.utime(tmp_left, (now - 7200, now - 7200))
    fmufile.open_fmu(fmu_dir / "Sonar.fmu", cache / "unused", "t")
    assert sorted(p.name for p in cache.iterdir()) == sorted([recent.name, fmucache.archive_digest(fmu_dir / "Sonar.fmu")])


def test_an_entry_changed_by_hand_is_unpacked_again(fmu_dir, cache, unpacks):
    """A cached folder whose model description was deleted or spoiled (the pickle gone too) is
    taken out of the cache and the archive unpacked again: the run goes on."""
    _run(fmu_dir, stop=0.5)
    entry = cache / fmucache.archive_digest(fmu_dir / "Sonar.fmu")
    fmucache._description_file(entry).unlink()
    (entry / "modelDescription.xml").write_text("<not xml")
    unpacks.clear()
    folder, md = fmufile.open_fmu(fmu_dir / "Sonar.fmu", cache / "unused", "t")
    assert unpacks == ["Sonar.fmu"] and folder == entry and md.modelName == "Sonar"
    (entry / "modelDescription.xml").unlink()
    unpacks.clear()
    assert fmufile.open_fmu(fmu_dir / "Sonar.fmu", cache / "unused", "t")[0] == entry
    assert unpacks == ["Sonar.fmu"]
    assert not [p for p in cache.iterdir() if p.name.startswith(".tmp-")]


def test_an_archive_replaced_while_it_is_unpacked_is_not_cached_under_its_old_digest(fmu_dir, cache, tmp_path):
    """A build replaces the FMU between the run's hash and its unpacking: nothing is published
    under the digest of bytes the folder does not hold; the run takes the file as it is now."""
    cache.mkdir()
    path = tmp_path / "Sonar.fmu"
    shutil.copyfile(fmu_dir / "Sonar.fmu", path)
    old = fmucache.archive_digest(path)

    def replaced_meanwhile(p, folder):
        with zipfile.ZipFile(p, "a") as z:
            z.writestr("resources/rebuilt.txt", "new")
        return fmufile._unpack(p, folder)

    got = fmucache.fill(cache, old, path, replaced_meanwhile, lambda f: fmufile._description(f, path, "t"))
    assert got is None and list(cache.iterdir()) == []
