"""Shared fixtures: the real FMUs, built once per test session with pythonfmu (in a subprocess)."""

import os
import shutil
import sys
from pathlib import Path

import pytest

from auvnav.cosim.build import build_fmus

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """A build folder with every FMU of fmus/, built from the working tree."""
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory) -> Path:
    """A build folder's fmi3/ with every FMU of fmus/ built as FMI 3.0 (pythonfmu3)."""
    out = tmp_path_factory.mktemp("build") / "fmi3"
    build_fmus(out, fmi_version=3)
    return out


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory) -> Path:
    """tests/fixtures/Faulty built into an FMU: fails in doStep from its fail_time on."""
    src = tmp_path_factory.mktemp("faulty-src")
    shutil.copytree(REPO / "tests" / "fixtures" / "Faulty", src / "Faulty")
    shutil.copytree(REPO / "fmus" / "_shared", src / "_shared")
    out = tmp_path_factory.mktemp("faulty")
    return build_fmus(out, fmus_dir=src)["Faulty"]


# pythonfmu 0.7's shared library corrupts the heap while the interpreter finalizes (valgrind:
# finalizePythonInterpreter touches memory exit() already freed), so a process that loaded its
# FMUs sometimes aborts *after* all work is done. The suite loads FMUs in-process; end the process
# with pytest's own exit status once everything is reported, before finalization can abort it.
_exit_status = {}


def pytest_sessionfinish(session, exitstatus):
    _exit_status["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if "code" in _exit_status and not os.environ.get("AUVNAV_NO_HARD_EXIT"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit_status["code"])


@pytest.fixture(scope="session")
def native_fmu_dir(fmu_dir) -> Path:
    """The native (C) FMUs, FMI 2, built from fmu_dir's Python FMUs' descriptions into
    fmu_dir/native (where `auvnav run --native` finds them); skips without a C compiler."""
    from auvnav.cosim.native import build_native_fmus, find_cc, native_dir

    if not find_cc():
        pytest.skip("no C compiler (cc on PATH): the native FMUs cannot be built")
    build_native_fmus(fmu_dir, 2, python_dir=fmu_dir)
    return native_dir(fmu_dir, 2)


@pytest.fixture(scope="session")
def native_fmu3_dir(tmp_path_factory) -> Path:
    """FMI 3: the pythonfmu3 FMUs of the four models with a C port in <build>/fmi3 and their
    native twins in <build>/fmi3/native; returns <build>/fmi3. Skips without a C compiler."""
    from auvnav.cosim.native import build_native_fmus, find_cc, native_models

    if not find_cc():
        pytest.skip("no C compiler (cc on PATH): the native FMUs cannot be built")
    build = tmp_path_factory.mktemp("native3")
    build_fmus(build / "fmi3", native_models(), fmi_version=3)
    build_native_fmus(build, 3, python_dir=build / "fmi3")
    return build / "fmi3"
