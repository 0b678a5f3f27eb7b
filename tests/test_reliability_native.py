"""The native FMUs' build at its edges: $CC with flags or naming a missing compiler (the FMUs and
the C step loop), a folder of the native FMUs that cannot be written, and the FLT_EVAL_METHOD
guard of fmus/_native/auvnav_native.h, value by value (C99 5.2.4.2.2, C23 / TS 18661-3)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from auvnav.cosim.native import NativeBuildError, build_native_fmus, find_cc, native_models

from reliability import REPO, check_row

HEADER = REPO / "fmus" / "_native" / "auvnav_native.h"

pytestmark = pytest.mark.skipif(find_cc() is None and not os.environ.get("CC"), reason="no C compiler (cc on PATH)")


def _plain_cc() -> str:
    """The compiler without $CC's words (the tests set $CC themselves)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no cc or gcc on PATH")
    return cc


def _python_fmus(fmu_dir, out: Path) -> Path:
    """A build folder holding the session's Python FMUs, so a CLI build only compiles the C ones."""
    out.mkdir(parents=True, exist_ok=True)
    for f in fmu_dir.iterdir():
        if f.is_file():
            shutil.copy2(f, out / f.name)
    return out


# ------------------------------------------------------------------ $CC
def test_cc_with_flags_is_split_as_make_does(cli, fmu_dir, tmp_path, monkeypatch):
    cc = _plain_cc()
    monkeypatch.setenv("CC", f"{cc} -O2")
    r = cli("build", "--native", "--out", _python_fmus(fmu_dir, tmp_path / "b"))
    check_row("13.2", r.returncode, r.stderr, r.stdout)
    assert sorted(p.name for p in (tmp_path / "b" / "native").glob("*.fmu")) == \
        sorted(f"{m}.fmu" for m in native_models())
    # the words after the compiler reach it: a flag that trips the guard fails the build by it
    monkeypatch.setenv("CC", f"{cc} -DAN_FLT_EVAL_METHOD=2")
    r = cli("build", "--native", "--out", tmp_path / "b")
    assert r.returncode == 1 and "FLT_EVAL_METHOD is 2: double arithmetic is evaluated in long double" in r.stderr, r.stderr


def test_cc_naming_a_missing_compiler_says_so(cli, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "nonexistent-cc -O2")
    r = cli("build", "--native", "--out", tmp_path / "b")
    check_row("13.3", r.returncode, r.stderr, r.stdout)
    assert "$CC = 'nonexistent-cc -O2'" in r.stderr
    assert not (tmp_path / "b").exists()          # named before anything is built


def _steploop(tmp_path, cc) -> str:
    """In a fresh process (the loop is compiled once per process): available, and why not."""
    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)
    env = {**os.environ, "CC": cc, "TMPDIR": str(tmp), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    code = "from auvnav.cosim import steploop; print(steploop.available()); print(steploop._error)"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=REPO,
                          timeout=120).stdout


def test_the_c_step_loop_takes_cc_as_make_does(tmp_path):
    cc = _plain_cc()
    assert _steploop(tmp_path, f"{cc} -O2").split("\n")[:2] == ["True", "None"]
    assert list((tmp_path / "cache" / "auvnav").glob("auvnav-steploop-*.so"))    # in the user cache
    assert list((tmp_path / "tmp").iterdir()) == []                                 # not in TMPDIR
    out = _steploop(tmp_path, "nonexistent-cc")
    assert out.startswith("False\n$CC names a missing compiler: 'nonexistent-cc' is not on PATH"), out


# ------------------------------------------------------------------ the folder of the native FMUs
def _immutable(path: Path) -> bool:
    """chattr +i (root is not stopped by chmod; an immutable folder stops it), if the file system allows."""
    tool = shutil.which("chattr")
    return bool(tool) and subprocess.run([tool, "+i", str(path)], capture_output=True).returncode == 0


def test_a_native_folder_that_cannot_be_written_is_named(cli, fmu_dir, tmp_path):
    out = _python_fmus(fmu_dir, tmp_path / "b")
    (out / "native").write_text("a file in the way\n")             # OUT/native is a file
    r = cli("build", "--native", "--out", out)
    check_row("13.4", r.returncode, r.stderr, r.stdout)
    assert f"{out / 'native'}: cannot create or write the folder of the native FMUs " \
           "(a file of that name is in the way)" in r.stderr
    blocker = tmp_path / "file"
    blocker.write_text("")
    r = cli("build", "--native", "--out", blocker / "sub")           # a parent that is a file
    check_row("13.4", r.returncode, r.stderr, r.stdout)
    assert f"{blocker / 'sub' / 'native'}: cannot create or write the folder of the native FMUs (Not a directory)" \
        in r.stderr
    (out / "native").unlink()
    (out / "native").mkdir()
    if os.geteuid() != 0:
        (out / "native").chmod(0o555)
        locked, reason = True, "Permission denied"
    else:
        locked, reason = _immutable(out / "native"), "Operation not permitted"
    if locked:                                                     # a read-only (or immutable) folder
        try:
            r = cli("build", "--native", "--out", out)
        finally:
            if os.geteuid() == 0:
                subprocess.run(["chattr", "-i", str(out / "native")], check=True)
            (out / "native").chmod(0o755)
        check_row("13.4", r.returncode, r.stderr, r.stdout)
        assert f"{out / 'native'}: cannot create or write the folder of the native FMUs ({reason})" in r.stderr
        assert list((out / "native").iterdir()) == []


# ------------------------------------------------------------------ FLT_EVAL_METHOD
ACCEPTED = (0, 1, 16, 32, 33, 64)       # double arithmetic in double (33: where _Float32x is double)
REFUSED = {2: "FLT_EVAL_METHOD is 2: double arithmetic is evaluated in long double (x87 extended precision)",
           65: "FLT_EVAL_METHOD is 33, 65, 128 or 129: double arithmetic is evaluated in a wider type",
           128: "FLT_EVAL_METHOD is 33, 65, 128 or 129: double arithmetic is evaluated in a wider type",
           129: "FLT_EVAL_METHOD is 33, 65, 128 or 129: double arithmetic is evaluated in a wider type",
           -1: "FLT_EVAL_METHOD is -1: the precision of double arithmetic is indeterminable",
           7: "FLT_EVAL_METHOD has a value this guard does not know"}


def _preprocess(*flags) -> subprocess.CompletedProcess:
    return subprocess.run([_plain_cc(), "-std=c99", *flags, "-E", "-o", os.devnull, "-x", "c", str(HEADER)],
                          capture_output=True, text=True)


@pytest.mark.parametrize("value", ACCEPTED + tuple(REFUSED))
def test_flt_eval_guard_refuses_only_what_widens_double(value):
    p = _preprocess(f"-DAN_FLT_EVAL_METHOD={value}")
    if value in ACCEPTED:
        assert p.returncode == 0, p.stderr
    else:
        assert p.returncode != 0 and REFUSED[value] in p.stderr, p.stderr
        if value != 2:
            assert "extended precision" not in p.stderr
        assert _preprocess(f"-DAN_FLT_EVAL_METHOD={value}", "-DAN_ALLOW_EXCESS_PRECISION").returncode == 0


def test_gcc_with_avx512_fp16_builds_the_fmus(fmu_dir, tmp_path):
    """gcc's -mavx512fp16 (what -march=native gives on a CPU with AVX512-FP16) in a GNU mode
    sets FLT_EVAL_METHOD to 16, which the old guard took for extended precision. Built only:
    this machine need not run AVX-512 code."""
    flags = ["-std=gnu11", "-mavx512fp16"]
    p = subprocess.run([_plain_cc(), *flags, "-dM", "-E", "-x", "c", os.devnull], capture_output=True, text=True)
    if p.returncode != 0 or "#define __FLT_EVAL_METHOD__ 16" not in p.stdout:
        pytest.skip("this compiler does not set FLT_EVAL_METHOD 16 for -mavx512fp16")
    built = build_native_fmus(tmp_path, 2, ["Sonar", "Navigator"], python_dir=fmu_dir, out_dir=tmp_path / "n",
                              cc=_plain_cc(), extra_flags=flags)
    assert sorted(built) == ["Navigator", "Sonar"] and all(p.is_file() for p in built.values())
    with pytest.raises(NativeBuildError) as e:      # and x87's 2 is refused with its reason
        build_native_fmus(tmp_path, 2, ["Sonar"], python_dir=fmu_dir, out_dir=tmp_path / "m", cc=_plain_cc(),
                          extra_flags=["-DAN_FLT_EVAL_METHOD=2"])
    check_row("13.5", None, str(e.value))
