"""results.csv's text whatever the records hold (docs/reliability.md, row 29.1): a sink fed
numpy scalars or arrays (library code, a custom loop) writes numbers, with the C writer and with
Python's repr writer alike, and the file reads back bit for bit with default readers."""

import numpy as np
import pandas as pd
import pytest

from auvnav.cosim import csvformat
from auvnav.cosim.results import Result, ResultStream
from reliability import check_row

WRITERS = ["c", "repr"] if csvformat.available() else ["repr"]


@pytest.mark.parametrize("writer", WRITERS)
def test_records_of_numpy_scalars_are_written_as_numbers(tmp_path, writer):
    out = tmp_path / writer
    s = ResultStream(out, ["a.x", "a.y", "b.n"], block=2, text=None if writer == "c" else csvformat.repr_rows)
    s.start({})
    rows = [(np.float64(0.5), np.array([1.5, -0.0]), [np.float32(0.25)]),
            (0.75, np.array([np.nan, 1e-05]), [3]),            # an int among the floats: 3.0
            (np.float64(1.0), [np.float64(2.0 / 3.0), np.inf], np.array([-7.5]))]
    for r in rows:
        s.append(r)
    s.close({})
    text = (out / "results.csv").read_text()
    check_row("29.1", None, "", text)
    assert text == ("time,a.x,a.y,b.n\n0.5,1.5,-0.0,0.25\n0.75,nan,1e-05,3.0\n"
                    "1.0,0.6666666666666666,inf,-7.5\n")
    back, frame = Result.read_csv(out / "results.csv"), pd.read_csv(out / "results.csv")
    want = np.array([[0.5, 1.5, -0.0, 0.25], [0.75, np.nan, 1e-05, 3.0], [1.0, 2.0 / 3.0, np.inf, -7.5]])
    for j, name in enumerate(["time", "a.x", "a.y", "b.n"]):
        assert np.array_equal(back[name], want[:, j], equal_nan=True)
        assert np.array_equal(frame[name].to_numpy(), want[:, j], equal_nan=True)
    assert np.signbit(back["a.y"][0])
