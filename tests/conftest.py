"""Shared fixtures: the real FMUs, built once per test session with pythonfmu (in a subprocess),
the pool runs several test files compare against, and ``cli``: the ``auvnav`` command in this
process.

Every FMU this process loads comes from ONE build, ``fmu_dir`` (or ``fmu3_dir`` in test_fmi3.py for
FMI 3): FMUs of different builds in one process share the modules ``_auvnav_core`` and
``auvnav_slave`` in sys.modules. So in-process CLI runs take ``--build-dir`` with the session's
folder, and tests of other builds run those FMUs in a child process (tests/test_build.py). Each
pytest-xdist worker process is a session of its own, with its own build.
"""

import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from auvnav.cosim.build import build_fmus

REPO = Path(__file__).resolve().parents[1]
POOL = REPO / "systems" / "pool"

# The quick loop (``-m "not slow"``) runs the tests parametrized over the systems (a ``system``
# or ``name`` parameter naming a folder of systems/) on these two, one open-loop and one
# closed-loop; the full suite runs them on every system.
QUICK_SYSTEMS = frozenset({"pool", "pool-survey"})
ALL_SYSTEMS = frozenset(p.name for p in (REPO / "systems").iterdir() if (p / "SystemStructure.ssd").is_file())


# The quick loop also leaves out what needs builds beyond the session's FMI 2 Python FMUs.
SLOW_FIXTURES = frozenset({"fmu3_dir", "native_fmu_dir", "native_fmu3_dir"})


def pytest_collection_modifyitems(config, items):
    """Mark ``slow`` every per-system case of a system outside :data:`QUICK_SYSTEMS` and every
    test that uses one of :data:`SLOW_FIXTURES`."""
    for item in items:
        if SLOW_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
            continue
        params = getattr(getattr(item, "callspec", None), "params", {})
        for key in ("system", "name"):
            value = params.get(key)
            name = Path(value).name if isinstance(value, (str, os.PathLike)) else None
            if name in ALL_SYSTEMS and name not in QUICK_SYSTEMS:
                item.add_marker(pytest.mark.slow)
                break


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory) -> Path:
    """The session's own cache of unpacked FMUs (auvnav.cosim.hosts.fmucache), for this process and
    the child processes it starts: the tests' builds stay out of the user's cache."""
    folder = tmp_path_factory.mktemp("fmu-cache")
    os.environ["AUVNAV_FMU_CACHE"] = str(folder)
    return folder


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """A build folder with every FMU of fmus/, built from the working tree."""
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory) -> Path:
    """The FMI 3 FMUs as ``auvnav build --fmi-version 3 --out OUT`` writes them (OUT/fmi3/), run
    from a folder outside the checkout, once per session: every FMI 3 test uses this one build,
    and test_fmi3.py's test_cli_build_fmi3_goes_to_its_own_folder checks what the command wrote."""
    from auvnav.cli import main

    out = tmp_path_factory.mktemp("build")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(out.parent)
        assert main(["build", "--fmi-version", "3", "--out", str(out)]) == 0
    return out / "fmi3"


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory) -> Path:
    """tests/fixtures/Faulty built into an FMU: fails in doStep from its fail_time on."""
    src = tmp_path_factory.mktemp("faulty-src")
    shutil.copytree(REPO / "tests" / "fixtures" / "Faulty", src / "Faulty")
    shutil.copytree(REPO / "fmus" / "_shared", src / "_shared")
    out = tmp_path_factory.mktemp("faulty")
    return build_fmus(out, fmus_dir=src)["Faulty"]


class RunCache(dict):
    """Runs shared by several tests: a missing key is computed with ``make(key)`` on first use and
    kept, so a selection of tests (``-m "not slow"`` keeps seed 1) costs only the runs it reads.
    The results are shared: tests read them and never change them."""

    def __init__(self, make):
        super().__init__()
        self._make = make

    def __missing__(self, key):
        self[key] = value = self._make(key)
        return value


@pytest.fixture(scope="session")
def pool_runs(fmu_dir) -> RunCache:
    """The pool system (Gauss-Seidel, the SSD's stop time) by seed: ``pool_runs[seed]`` is its Result.
    Shared by the pool, FMI 3 and scenario tests; a test that needs a fresh run makes its own."""
    from auvnav.cosim.master import simulate_system

    return RunCache(lambda seed: simulate_system(POOL, build_dir=fmu_dir, seed=seed, echo_log=False))


@pytest.fixture(scope="session")
def run_cache():
    """:class:`RunCache`, for a test module's own shared runs."""
    return RunCache


@pytest.fixture(scope="session")
def pool_jacobi(fmu_dir):
    """The pool system in Jacobi mode with the SSD's own parameters (read-only, shared)."""
    from auvnav.cosim.master import simulate_system

    return simulate_system(POOL, build_dir=fmu_dir, algorithm="jacobi", echo_log=False)


@dataclass
class CliRun:
    """What ``auvnav ARGS`` gave: exit status and the text it wrote."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(capsys, monkeypatch):
    """``cli(*args, cwd=REPO)`` runs ``auvnav ARGS`` in this process through auvnav.cli.main, as
    ``python -m auvnav`` would from ``cwd``, and returns a :class:`CliRun`. An exception that
    main lets through (a traceback for the user) fails the test. What only a child process shows
    (the console entry point's os._exit, a real Ctrl-C) is tested with one: see
    test_pool_system.py and test_sweep.py."""
    import inspect

    from auvnav.cli import main, make_parser

    make_parser()                                 # imports every command module
    # A default argument ``file=sys.stdout`` is bound once, at import, to the stream of that moment
    # (here: an earlier test's capture, closed by now); in this process the commands print to the
    # stream of now, as a child process's would.
    for name, module in list(sys.modules.items()):
        if name.startswith("auvnav.commands") and module is not None:
            for fn in vars(module).values():
                if inspect.isfunction(fn) and any(hasattr(d, "write") for d in fn.__defaults__ or ()):
                    monkeypatch.setattr(fn, "__defaults__",
                                        tuple(None if hasattr(d, "write") else d for d in fn.__defaults__))

    def run(*args, cwd=REPO) -> CliRun:
        monkeypatch.chdir(cwd)
        capsys.readouterr()                       # drop what the test printed before
        try:
            code = main([str(a) for a in args])
        except SystemExit as e:                   # argparse's usage errors and --help
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        out, err = capsys.readouterr()
        return CliRun(code, out, err)

    return run


# pythonfmu 0.7's shared library corrupts the heap while the interpreter finalizes (valgrind:
# finalizePythonInterpreter touches memory exit() already freed), so a process that loaded its
# FMUs sometimes aborts *after* all work is done. The suite loads FMUs in-process; end the process
# with pytest's own exit status once everything is reported, before finalization can abort it
# (an xdist worker too: it has sent its results when its session finished).
_exit_status = {}


def pytest_sessionfinish(session, exitstatus):
    _exit_status["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if "code" in _exit_status and not os.environ.get("AUVNAV_NO_HARD_EXIT"):
        from auvnav.cosim.hardexit import hard_exit

        hard_exit(_exit_status["code"])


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
    """FMI 3: the pythonfmu3 FMUs of the models with a C port in <build>/fmi3 and their
    native twins in <build>/fmi3/native; returns <build>/fmi3. Skips without a C compiler."""
    from auvnav.cosim.native import build_native_fmus, find_cc, native_models

    if not find_cc():
        pytest.skip("no C compiler (cc on PATH): the native FMUs cannot be built")
    build = tmp_path_factory.mktemp("native3")
    build_fmus(build / "fmi3", native_models(), fmi_version=3)
    build_native_fmus(build, 3, python_dir=build / "fmi3")
    return build / "fmi3"
