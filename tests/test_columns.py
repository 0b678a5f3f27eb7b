"""The column CSV helper (auvnav.columns) and the files written through it: bit-exact round trips,
and errors that name the file and the line."""

import hashlib
import math
import struct

import numpy as np
import pytest

from auvnav.columns import format_columns, parse_columns, read_columns, write_columns
from auvnav.cosim.results import Result

AWKWARD = [0.1, 1 / 3, -0.0, 5e-324, 1.7976931348623157e308, 2.0 ** -1074 * 3, 123456789.12345679, -1e-300]


def bits(values):
    return [struct.pack("<d", v) for v in values]


def test_round_trip_is_bit_exact_with_unix_line_ends(tmp_path):
    cols = {"time": np.arange(len(AWKWARD)) * 0.0225, "a.x": AWKWARD, "b": [math.nan, math.inf, -math.inf] + [1.0] * 5}
    path = write_columns(tmp_path / "sub" / "f.csv", cols, comments=["made by a test", ""])
    raw = path.read_bytes()
    assert b"\r" not in raw and raw.startswith(b"# made by a test\n#\ntime,a.x,b\n0.0,0.1,")
    got = read_columns(path, comment="#")
    assert list(got) == ["time", "a.x", "b"]
    assert bits(got["a.x"]) == bits(AWKWARD)                 # -0.0 and the denormals included
    assert bits(got["time"]) == bits(np.arange(len(AWKWARD)) * 0.0225)
    assert math.isnan(got["b"][0]) and got["b"][1] == math.inf and got["b"][2] == -math.inf
    # written again, the same bytes
    assert format_columns(got, ["made by a test", ""]) == raw.decode()


def test_header_only_gives_empty_columns():
    got = parse_columns("time,x\n", "h.csv")
    assert list(got) == ["time", "x"] and got["time"].shape == (0,)


@pytest.mark.parametrize("text,options,message", [
    ("time,x\n0,1\n0.1,2,3\n", {}, r"^f\.csv:3: expected 2 values 'time, x', got 3: '0\.1,2,3'$"),
    ("time,x\n\n0,1\n0.1,abc\n", {}, r"^f\.csv:4: expected numbers 'time, x', got '0\.1,abc' \(x: 'abc'\)$"),
    ("time,x\n0,nan\n", {"finite": True}, r"^f\.csv:2: values must be finite"),
    ("# c\ntime,y\n0,1\n", {"comment": "#", "names": ("time", "x")}, r"^f\.csv:2: expected the header 'time,x'"),
    ("time,x,x\n0,1,2\n", {}, r"^f\.csv:1: the header needs distinct, non-empty column names"),
    ("time,,x\n0,1,2\n", {}, r"^f\.csv:1: the header needs distinct"),
    ("", {}, r"^f\.csv: empty file, expected a header line"),
    ("\n# only comments\n", {"comment": "#"}, r"^f\.csv: empty file"),
    ("0,1\n2\n", {"header": False, "names": ("a", "b")}, r"^f\.csv:2: expected 2 values 'a, b', got 1"),
])
def test_errors_name_the_file_and_line(text, options, message):
    with pytest.raises(ValueError, match=message):
        parse_columns(text, "f.csv", **options)


def test_wide_files_count_the_columns_and_cut_long_lines():
    names = [f"c{i}" for i in range(40)]
    text = ",".join(names) + "\n" + ",".join(["1.0"] * 39) + "\n"
    with pytest.raises(ValueError, match=r"^w\.csv:2: expected 40 values \(the 40 columns of the header\), "
                                         r"got 39: '1\.0,1\.0.*\.\.\.'$"):
        parse_columns(text, "w.csv")


def test_optional_header_and_comments():
    names = ("time", "bearing_deg", "range_ft")
    with_header = parse_columns("# c\nTime, Bearing_deg ,range_ft\n0,1,2\n", "p.csv", names=names, header=None,
                                comment="#")
    without = parse_columns("0,1,2\n", "p.csv", names=names, header=None)
    assert list(with_header) == list(without) == list(names)
    assert [with_header[n].tolist() for n in names] == [without[n].tolist() for n in names] == [[0.0], [1.0], [2.0]]
    # the header is recognized on the first line only: later it is a malformed data line
    with pytest.raises(ValueError, match=r"^p\.csv:2: expected numbers"):
        parse_columns("0,1,2\ntime,bearing_deg,range_ft\n", "p.csv", names=names, header=None)
    with pytest.raises(ValueError, match="needs the column names"):
        parse_columns("0,1\n", "p.csv", header=False)


def test_unreadable_file_is_named(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.csv: cannot read it: No such file"):
        read_columns(tmp_path / "nope.csv")
    (tmp_path / "bin.csv").write_bytes(b"time\n\xff\xfe\n")
    with pytest.raises(ValueError, match=r"bin\.csv: cannot read it"):
        read_columns(tmp_path / "bin.csv")


def test_columns_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match="columns differ in length: a 2, b 1"):
        format_columns({"a": [1.0, 2.0], "b": [1.0]})


def test_results_csv_round_trip_and_errors(tmp_path):
    r = Result(np.array([0.0, 0.0225]), {"vehicle.x": np.array([6.0, 1 / 3]), "vehicle.y": np.array([-0.0, 5e-324])},
               {"system": "pool"})
    path = r.to_csv(tmp_path / "results.csv")
    back = Result.read_csv(path)
    assert bits(back.time) == bits(r.time) and list(back.columns) == list(r.columns)
    assert all(bits(back[n]) == bits(r[n]) for n in r.columns)
    text = path.read_bytes()
    assert text.startswith(b"time,vehicle.x,vehicle.y\n")          # a plain CSV, the header first
    assert back.meta == {"system": "pool", "rows": 2, "csv_bytes": len(text), "last_time": 0.0225,
                         "csv_sha256": hashlib.sha256(text).hexdigest()}
    bad = tmp_path / "bad.csv"
    bad.write_text("time,vehicle.x\n0.0,1.0\n0.0225,1.5,2\n")
    with pytest.raises(ValueError, match=r"bad\.csv:3: expected 2 values 'time, vehicle\.x', got 3"):
        Result.read_csv(bad)
    bad.write_text("t,vehicle.x\n0.0,1.0\n")
    with pytest.raises(ValueError, match=r"bad\.csv: the first column must be 'time', got 't'"):
        Result.read_csv(bad)
