"""results.csv's text in C (auvnav/cosim/csvformat.c over the vendored Ryu): exactly Python's repr
of every double, the per-column cache, the fallback without a compiler, and whole runs whose
results.csv is byte for byte the one Python's repr writes."""

import json
import math
import struct
import sys

import numpy as np
import pandas as pd
import pytest

from auvnav.cosim import csvformat
from auvnav.cosim.master import simulate_system
from auvnav.cosim.results import Result, ResultStream
from native_helpers import SYSTEMS

pytestmark = pytest.mark.skipif(not csvformat.available(), reason=f"no C formatter: {csvformat.why_not()}")


def _bits(u: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", u))[0]


def _first_difference(block: np.ndarray) -> str:
    """'' when the C text of ``block`` is repr's, else the first row that differs."""
    got, want = csvformat.CRows(block.shape[1])(block), csvformat.repr_rows(block)
    if got == want:
        return ""
    for i, (g, w) in enumerate(zip(got.split(b"\n"), want.split(b"\n"))):
        if g != w:
            return f"row {i} {block[i].tolist()}: C {g!r}, repr {w!r}"
    return f"lengths differ: {len(got)} against {len(want)}"


def _specials() -> list[float]:
    v = [0.0, -0.0, math.nan, -math.nan, _bits(0x7FF0000000000001), _bits(0xFFF8000000000001), math.inf, -math.inf,
         5e-324, 1e-323, _bits(0x000FFFFFFFFFFFFF), 2.2250738585072014e-308, sys.float_info.max, sys.float_info.min,
         sys.float_info.epsilon, 0.1, 0.2, 0.3, 0.1 + 0.2, 1 / 3, 2 / 3, 0.7, 1.1, 123.456, 1e23, 8.41e21, 5e-310,
         9007199254740992.0, 9007199254740993.0, 9007199254740991.0, 9999999999999998.0, 1e16, 123.0, 1.5e16,
         0.0001, 0.00001, 1e-5, 0.00012345678901234567, 1234567890123456.7, 4.35, 2.5, 0.5]
    v += [10.0 ** k for k in range(-325, 309)]
    v += [2.0 ** k for k in range(-1074, 1024)]
    v += [float(k) for k in range(0, 1001)] + [float(2 ** k - 1) for k in range(1, 54)]
    v += [float(f"1e{k}") for k in range(-324, 309)] + [float(f"9.999999999999999e{k}") for k in range(-300, 300)]
    near = []
    for x in v:
        if math.isfinite(x):
            near += [math.nextafter(x, math.inf), math.nextafter(x, -math.inf)]
    v += near
    return v + [-x for x in v]


def test_every_special_value_and_boundary_is_reprs():
    vals = _specials()
    bad = [(x, csvformat.c_repr(x), repr(x)) for x in vals if csvformat.c_repr(x) != repr(x)]
    assert not bad, bad[:10]
    # the layout's edges as CPython writes them
    for x, text in ((1e-5, "1e-05"), (1.5e16, "1.5e+16"), (0.0001, "0.0001"), (123.0, "123.0"), (-0.0, "-0.0"),
                    (math.nan, "nan"), (-math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf"), (1e16, "1e+16"),
                    (9999999999999998.0, "9999999999999998.0"), (5e-324, "5e-324"), (1e100, "1e+100"),
                    (-1.7976931348623157e308, "-1.7976931348623157e+308"), (-2.2250738585072014e-308,
                                                                          "-2.2250738585072014e-308")):
        assert csvformat.c_repr(x) == text == repr(x)
    assert _first_difference(np.array(vals).reshape(-1, 2)) == ""


def test_integers_up_to_2_to_the_53():
    rng = np.random.default_rng(53)
    ints = np.concatenate([rng.integers(0, 2 ** 53, 200_000), rng.integers(0, 10 ** 7, 50_000),
                           rng.integers(0, 1000, 50_000) * 10 ** rng.integers(0, 13, 50_000)]).astype(float)
    assert _first_difference(np.column_stack([ints, -ints])) == ""


def test_millions_of_random_bit_patterns_and_nice_decimals():
    rng = np.random.default_rng(2026)
    bits = rng.integers(0, 2 ** 64, size=(400_000, 5), dtype=np.uint64, endpoint=False).view(np.float64)
    assert _first_difference(bits) == ""
    # decimals with 1 to 15 significant digits and exponents -20 .. 20 (as a reader makes them:
    # m / 10^k and m * 10^k are correctly rounded for these m and k), the values a model prints
    m = rng.integers(1, 10 ** rng.integers(1, 16, 1_000_000), dtype=np.int64).astype(float)
    k = rng.integers(0, 21, 1_000_000)
    nice = np.where(rng.random(1_000_000) < 0.5, m / 10.0 ** k, m * 10.0 ** k)
    nice[::3] *= -1
    assert _first_difference(nice.reshape(-1, 4)) == ""


def test_a_repeated_value_reuses_its_text_but_not_across_bits():
    """The cache is keyed on the bits: 0.0 then -0.0, or a value after a NaN, is written anew."""
    rows = np.array([[0.0, 1.0, math.nan, 2.5], [-0.0, 1.0, math.nan, 2.5], [0.0, 1.0, 3.0, 2.5],
                     [0.0, math.nextafter(1.0, 2.0), 3.0, -2.5], [0.0, 1.0, -math.inf, -2.5]])
    f = csvformat.CRows(4)
    assert f(rows) == csvformat.repr_rows(rows) == (
        b"0.0,1.0,nan,2.5\n-0.0,1.0,nan,2.5\n0.0,1.0,3.0,2.5\n0.0,1.0000000000000002,3.0,-2.5\n0.0,1.0,-inf,-2.5\n")
    # the cache lives on between calls (a stream's blocks): the next block starts from the last row
    assert f(rows[:1]) == b"0.0,1.0,nan,2.5\n" and f(rows[4:]) == b"0.0,1.0,-inf,-2.5\n"
    assert f(np.empty((0, 4))) == b""
    with pytest.raises(ValueError, match="rows of 4 values expected"):
        f(np.zeros((2, 3)))


def test_a_value_of_an_earlier_column_of_the_row_reuses_its_text():
    """The master's rows hold each connected input beside its source output: a changed value
    equal to an earlier column's of the same row is copied from it, whichever column that is
    (the one that matched last time or another), and never across different bits."""
    rng = np.random.default_rng(11)
    n = 20_000
    src = rng.normal(size=(n, 4))
    src[rng.random((n, 4)) < 0.2] = 0.0
    src[rng.random((n, 4)) < 0.1] = -0.0
    pick = rng.integers(0, 4, size=(n, 4))                   # each twin column copies a source, varying
    twins = np.take_along_axis(src, pick, axis=1)
    fresh = rng.random((n, 4)) < 0.2                          # and sometimes a value of its own
    twins[fresh] = rng.normal(size=int(fresh.sum()))
    block = np.column_stack([src, twins, src[:, ::-1]])
    assert _first_difference(block) == ""
    rows = np.array([[1.5, 0.0, 1.5, -0.0, 0.0], [2.5, -0.0, 1.5, 2.5, -0.0], [2.5, 0.0, 2.5, 0.0, -0.0]])
    assert csvformat.CRows(5)(rows) == b"1.5,0.0,1.5,-0.0,0.0\n2.5,-0.0,1.5,2.5,-0.0\n2.5,0.0,2.5,0.0,-0.0\n"


def _fresh_formatter(monkeypatch, cc=None):
    monkeypatch.setattr(csvformat, "_lib", None)
    monkeypatch.setattr(csvformat, "_error", None)
    if cc is not None:
        monkeypatch.setenv("CC", cc)


def test_without_a_compiler_the_stream_writes_the_same_bytes_by_repr(monkeypatch, tmp_path):
    rng = np.random.default_rng(7)
    names = ["a.x", "a.y", "b.z"]
    times = np.arange(1, 2501) * 0.0225
    block = np.column_stack([rng.normal(size=2500), np.repeat(rng.normal(size=25), 100), np.zeros(2500)])
    block[::7, 2] = -0.0

    def stream(out):
        s = ResultStream(out, names, block=300)
        s.start({})
        for i in range(0, 1000, 1):                    # records one by one (the Python loop) ...
            s.append((times[i], block[i, :2], [block[i, 2]]))
        s.append_block(times[1000:], block[1000:])     # ... then a block (the C loop)
        s.close({})
        return (out / "results.csv").read_bytes(), json.loads((out / "results.json").read_text())

    c_text, c_meta = stream(tmp_path / "c")
    _fresh_formatter(monkeypatch, cc="no-such-compiler-here")
    assert not csvformat.available() and "no-such-compiler-here" in csvformat.why_not()
    assert csvformat.row_writer(4) is csvformat.repr_rows
    py_text, py_meta = stream(tmp_path / "py")
    assert c_text == py_text and c_meta["csv_sha256"] == py_meta["csv_sha256"] and c_meta["rows"] == 2500
    lines = py_text.decode().splitlines()
    assert lines[0] == "time,a.x,a.y,b.z" and lines[7] == ",".join(map(repr, [float(times[6]), *block[6].tolist()]))
    assert lines[8].endswith(",-0.0") and len(lines) == 2501


@pytest.mark.slow
def test_c_loop_and_python_loop_write_byte_identical_results_csv(fmu_dir, native_fmu_dir, tmp_path, monkeypatch):
    """The native pool's C step loop with the C writer against its Python loop with Python's
    repr writer: the same results.csv byte for byte, read back bit for bit by numpy and pandas."""
    c = simulate_system(SYSTEMS / "pool", build_dir=fmu_dir, fmu_dirs=[native_fmu_dir], echo_log=False,
                        out_dir=tmp_path / "c")
    assert c.meta["step_loop"] == "c" and len(c) == 3201          # 72 s of 0.0225 s steps and t0
    _fresh_formatter(monkeypatch, cc="no-such-compiler-here")
    py = simulate_system(SYSTEMS / "pool", build_dir=fmu_dir, fmu_dirs=[native_fmu_dir], echo_log=False,
                         out_dir=tmp_path / "py", step_loop="python")
    assert py.meta["step_loop"] == "python" and not csvformat.available()
    a, b = (tmp_path / "c" / "results.csv").read_bytes(), (tmp_path / "py" / "results.csv").read_bytes()
    assert a == b and a.count(b"\n") == len(c) + 1
    from fmpy.util import read_csv

    path = tmp_path / "c" / "results.csv"
    back, frame, fm = Result.read_csv(path), pd.read_csv(path), read_csv(str(path))
    table = np.genfromtxt(path, names=True, delimiter=",")          # drops the dots of the names
    assert len(table.dtype.names) == len(fm.dtype.names) == len(c.columns) + 1
    for k, (name, col) in enumerate([("time", c.time), *c.columns.items()]):
        for got in (back[name], frame[name].to_numpy(), table[table.dtype.names[k]], fm[fm.dtype.names[k]]):
            assert np.array_equal(got, col, equal_nan=True) and np.array_equal(np.signbit(got), np.signbit(col)), name


def _formatter_in_a_process(tmp_path, cache) -> str:
    """A fresh process (the formatter is compiled or found once per process) with TMPDIR and
    XDG_CACHE_HOME set: whether it is available, and the library it loaded."""
    import os
    import subprocess

    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)
    env = {**os.environ, "TMPDIR": str(tmp), "XDG_CACHE_HOME": str(cache)}
    code = "from auvnav.cosim import csvformat as c; print(c.available(), c._lib._name, c.c_repr(1e-05))"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300).stdout


@pytest.mark.slow
def test_the_compiled_formatter_is_kept_in_the_user_cache_not_in_tmpdir(tmp_path):
    """A run leaves nothing in TMPDIR (docs/reliability.md, rows 3.1 and 3.2): the library goes to
    $XDG_CACHE_HOME/auvnav, and to TMPDIR only when that folder cannot be made."""
    out = _formatter_in_a_process(tmp_path, tmp_path / "cache")
    lib = next((tmp_path / "cache" / "auvnav").glob("auvnav-csvformat-*.so"))
    assert out == f"True {lib} 1e-05\n" and list((tmp_path / "tmp").iterdir()) == []
    (tmp_path / "blocked").write_text("a file where the cache folder would go\n")
    out = _formatter_in_a_process(tmp_path, tmp_path / "blocked")
    lib = next((tmp_path / "tmp").glob("auvnav-csvformat-*.so"))
    assert out == f"True {lib} 1e-05\n"
