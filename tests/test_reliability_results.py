"""results.csv that the usual readers load, and runs of any length in flat memory
(docs/reliability.md): the four readers with their default arguments on the file `auvnav run`
streams, the figures of merit computed online equal to the batch ones, and a run of 1e9 s stopped
by Ctrl-C with its results kept. In-process CLI runs and child processes."""

import csv
import json
import signal
import time

import numpy as np
import pytest

from auvnav.cosim.results import Result, check_pair
from reliability import CIRCLING_ARGS, POOL, check_row, cli, popen_cli, run_args


def test_results_csv_loads_in_the_usual_readers_with_default_arguments(capsys, fmu_dir, tmp_path):
    import fmpy.util
    import pandas

    out = tmp_path / "out"
    code, stdout, err = cli(capsys, *run_args(fmu_dir, out, "--stop-time", "2"))
    assert code == 0, err
    path = out / "results.csv"
    ref = Result.read_csv(path)
    names = ["time", *ref.columns]
    assert len(ref) == 90 and len(names) > 20
    header = path.read_text().splitlines()[0]
    # fmpy.util.read_csv (the FMI cross-check reader): a structured array, a field per column
    a = fmpy.util.read_csv(path)
    assert list(a.dtype.names) == names
    assert all(np.array_equal(a[n], ref[n]) for n in names)
    # numpy.genfromtxt(names=True, delimiter=","): numpy drops the dots of names ("vehicle.x" ->
    # "vehiclex"), as it does for any file; the columns come in order, every value exact
    g = np.genfromtxt(path, names=True, delimiter=",")
    assert g.dtype.names == tuple(n.replace(".", "") for n in names) and g.shape == (90,)
    assert all(np.array_equal(g[g.dtype.names[i]], ref[n]) for i, n in enumerate(names))
    # pandas.read_csv: the header's names; pandas' default float parser may differ in the last bit
    df = pandas.read_csv(path)
    assert list(df.columns) == names and df.shape == (90, len(names))
    for n in names:
        np.testing.assert_allclose(df[n].to_numpy(), ref[n], rtol=1e-15, atol=0)
    # csv.DictReader: the header's names, every value exact
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == names and len(rows) == 90
    assert all(np.array_equal([float(r[n]) for r in rows], ref[n]) for n in names)
    # and the json tells which csv it belongs to
    meta = json.loads((out / "results.json").read_text())
    assert check_pair(out) == "ok" and meta["rows"] == 90 and meta["last_time"] == ref.time[-1]
    check_row("10.1", code, header)
