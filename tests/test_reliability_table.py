"""docs/reliability.md is kept true: every row of its table names a test that exists and checks that
row (``check_row("<id>", ...)``), and every row id a test checks is in the table."""

import ast
import re

import pytest

from reliability import REPO, TABLE, rows

TESTS = REPO / "tests"


def _functions(path):
    """name -> source of each top-level function, its decorators included (where a parametrized
    test names its rows)."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    out = {}
    for n in ast.parse(text).body:
        if isinstance(n, ast.FunctionDef):
            first = min([n.lineno] + [d.lineno for d in n.decorator_list])
            out[n.name] = "\n".join(lines[first - 1:n.end_lineno])
    return out


@pytest.mark.parametrize("rid", sorted(rows(), key=lambda r: [int(x) for x in r.split(".")]))
def test_every_row_has_its_test(rid):
    r = rows()[rid]
    assert r["tests"], f"{TABLE.name} row {rid}: names no test"
    for test in r["tests"]:
        file, _, name = test.partition("::")
        path = TESTS / file
        assert path.is_file(), f"{TABLE.name} row {rid}: no test file {file}"
        funcs = _functions(path)
        assert name in funcs, f"{TABLE.name} row {rid}: no test {name} in {file}"
        src = funcs[name]
        assert "check_row(" in src and (f'check_row("{rid}"' in src or f'"{rid}"' in src), \
            f"{name} does not check row {rid}"
    assert r["sees"] and r["kept"], f"row {rid}: say what the user sees and what is kept"


def test_every_checked_row_is_in_the_table():
    checked = set()
    for path in TESTS.glob("test_reliability_*.py"):
        if path.name != "test_reliability_table.py":
            text = path.read_text(encoding="utf-8")
            checked |= set(re.findall(r"check_row\(\"([0-9.]+)\"", text))
            checked |= set(re.findall(r"\(signal\.SIG\w+, \"([0-9.]+)\"\)", text))
    assert checked, "no test checks a row"
    assert checked <= set(rows()), f"rows checked but not in {TABLE.name}: {sorted(checked - set(rows()))}"
    named = {t.partition("::")[2] for r in rows().values() for t in r["tests"]}
    for path in TESTS.glob("test_reliability_*.py"):
        if path.name == "test_reliability_table.py":
            continue
        for name, src in _functions(path).items():
            if name.startswith("test_") and "check_row(" in src:
                assert name in named, f"{path.name}::{name} checks a row but the table does not name it"


def test_the_table_covers_every_part_of_the_reliability_work():
    # 0: inputs refused well before; 1 divergence; 2 output and concurrency; 3 paths; 4 integers;
    # 5 archives; 6 signals; 7 the small ones; 8 identify; 9 the figures' names; 10 and on: later
    # rounds (10 results.csv for the usual readers and runs of any length)
    assert {str(i) for i in range(11)} <= {rid.split(".")[0] for rid in rows()}
