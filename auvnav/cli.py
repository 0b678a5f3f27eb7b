"""The ``auvnav`` command: a thin layer over the library.

Every module of :mod:`auvnav.commands` that defines ``register(subparsers)`` adds its
subcommands (``build`` and ``run`` in :mod:`auvnav.commands.build_run`, and so on; a command line
imports only the module of its command, :data:`COMMANDS`); this module only dispatches and turns
the library's errors into one-line messages and exit statuses.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from . import commands


def _version() -> str:
    """The installed package's version (importlib.metadata), or say that it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("auvnav")
    except PackageNotFoundError:
        return "(not installed: no package metadata)"


class _VersionAction(argparse.Action):
    """argparse's "version" action with the version looked up only when asked for (reading the
    package metadata costs every other command 10-20 ms)."""

    def __call__(self, parser, namespace, values, option_string=None):
        parser._print_message(f"auvnav {_version()}\n", sys.stdout)
        parser.exit()


#: the module of :mod:`auvnav.commands` that registers each subcommand: a command line naming one
#: of them imports and registers that module only (importing and registering all costs a run
#: 10-20 ms); ``auvnav --help``, an unknown command and :func:`make_parser` without a command
#: take them all (tests/test_startup.py checks this table against what the modules register)
COMMANDS = {"build": "build_run", "run": "build_run", "identify": "identify", "diagram": "interop",
            "container": "interop", "export": "interop", "scenario": "scenario", "plot-map": "scenarios",
            "correction": "scenarios", "smooth": "smooth", "sweep": "sweep", "systems": "systems",
            "show": "systems", "tune": "tune"}


def _command(argv) -> str | None:
    """The subcommand a command line names when it is its first word (None when an option comes
    first: the top-level ones, help and version, show every command or none)."""
    return argv[0] if argv and not argv[0].startswith("-") else None


def make_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``auvnav`` parser: with a known ``command``, only the module that registers it."""
    p = argparse.ArgumentParser(prog="auvnav", description="Sonar-based AUV navigation as FMI co-simulation "
                                "components (potential-function map, LMS estimator).")
    p.add_argument("--version", action=_VersionAction, nargs=0, default=argparse.SUPPRESS,
                   help="show program's version number and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    if command in COMMANDS:
        names = [COMMANDS[command]]
    else:
        import pkgutil

        names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__))
    for name in names:
        module = importlib.import_module(f"{commands.__name__}.{name}")
        if hasattr(module, "register"):
            module.register(sub)
    return p


def _message(e: Exception) -> str:
    """The one-line message of an error: a bare OSError ("[Errno 13] Permission denied: 'x'", which
    names nothing the user gave) as "x: Permission denied"; every other error as it is."""
    if isinstance(e, OSError) and str(e).startswith("[Errno") and e.filename is not None:
        both = f"{e.filename} -> {e.filename2}" if e.filename2 is not None else f"{e.filename}"
        return f"{both}: {e.strerror}"
    return str(e)


def main(argv=None) -> int:
    from .commands import UsageError
    from .cosim.build import BuildError
    from .cosim.master import CosimError
    from .cosim.ssp import SspError

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = make_parser(_command(argv))
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except BrokenPipeError:             # `auvnav show pool | head`: the reader has gone
        sys.stdout = open(os.devnull, "w")
        return 141
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (BuildError, SspError, CosimError, ValueError, OSError) as e:
        print(f"error: {_message(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """Console entry point. Ends the process with os._exit once the output is flushed
    (:func:`auvnav.cosim.hardexit.hard_exit`): pythonfmu 0.7's library can corrupt the heap during
    interpreter finalization, which would turn a finished run into an abort (exit 134) after
    everything was written."""
    from .cosim.hardexit import hard_exit

    hard_exit(main())


if __name__ == "__main__":
    entry()
