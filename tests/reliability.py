"""Helpers of the fault, concurrency and hostile-input tests (the test_reliability_*.py files).

``docs/reliability.md`` lists every bad input and fault tried as a table; :func:`row` reads one
row by its id, and :func:`check_row` asserts that what a test saw (exit status, stderr) is what
that row says the user sees: the exit status of its ``exit`` column and every backquoted text of
its ``what the user sees`` column, in stderr (or stdout). So the table cannot drift from the code:
``test_reliability_table.py`` checks that every row has its test and every such test its row.
"""

from __future__ import annotations

import functools
import os
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TABLE = REPO / "docs" / "reliability.md"
POOL = REPO / "systems" / "pool"
#: the pool with its first turn never ending, for runs longer than the pool's 72 s: the vehicle
#: circles 2.2 ft or more from the walls (on the pool's own schedule it runs straight on after
#: 72 s and into the right wall at 99.5 s, where the collision check stops the run)
CIRCLING = {"vehicle.turn1_stop": 1e9}
CIRCLING_ARGS = ("--set", "vehicle.turn1_stop=1e9")


@functools.lru_cache(maxsize=None)
def rows() -> dict[str, dict]:
    """id -> {"id", "fault", "sees", "exit", "kept", "tests", "fragments"} of docs/reliability.md
    (``tests``: every ``file::function`` the row's test column names)."""
    out = {}
    header = None
    for line in TABLE.read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            header = None if not line.strip() else header
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = [c.lower() for c in cells]
            continue
        if set("".join(cells)) <= set("-: "):
            continue
        rec = dict(zip(header, cells))
        rid = rec["id"]
        assert rid not in out, f"{TABLE}: row id {rid} is used twice"
        out[rid] = {"id": rid, "fault": rec["bad input or fault"], "sees": rec["what the user sees"],
                    "exit": rec["exit"], "kept": rec["what is kept"],
                    "tests": re.findall(r"`([^`]+)`", rec["test"]),
                    "fragments": [f.replace("\\|", "|") for f in re.findall(r"`([^`]+)`", rec["what the user sees"])]}
    return out


def row(rid: str) -> dict:
    return rows()[rid]


def check_row(rid: str, code: int | None, err: str, out: str = "") -> None:
    """Assert the exit status and the texts that row ``rid`` of docs/reliability.md states (in
    stderr, or in stdout when given: what the user sees on the terminal)."""
    r = row(rid)
    if r["exit"] not in ("-", ""):
        assert code == int(r["exit"]), f"{rid}: exit status {code}, the table says {r['exit']}\n{err}"
    for fragment in r["fragments"]:
        assert fragment in err or fragment in out, f"{rid}: {fragment!r} not in stderr:\n{err}\nnor stdout:\n{out}"
    assert "Traceback" not in err and "Traceback" not in out, err


def cli(capsys, *args) -> tuple[int, str, str]:
    """``auvnav ARGS`` in this process: (exit status, stdout, stderr)."""
    from auvnav.cli import main

    try:
        code = main([str(a) for a in args])
    except SystemExit as e:      # argparse
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def run_args(fmu_dir, out, *extra, system=POOL):
    return ["run", system, "--build-dir", fmu_dir, "--out", out, "--no-plots", *extra]


def subprocess_cli(*args, env=None, cwd=None, timeout=300, **kwargs) -> subprocess.CompletedProcess:
    """``python -m auvnav ARGS`` in a child process (for what is about a process: signals, kills,
    concurrency, the environment)."""
    e = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "auvnav", *map(str, args)], capture_output=True, text=True,
                          env=e, cwd=cwd or REPO, timeout=timeout, **kwargs)


def popen_cli(*args, env=None, cwd=None, **kwargs) -> subprocess.Popen:
    e = dict(os.environ, **(env or {}))
    return subprocess.Popen([sys.executable, "-m", "auvnav", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=e, cwd=cwd or REPO, **kwargs)
