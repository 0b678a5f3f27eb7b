"""Runs that diverge fail (docs/reliability.md): a NaN or inf on any connector and an estimate
running past the bound the system declares stop the run with the component, variable and time, a
non-zero exit and the results up to it; NaN never counts as converged; an LMS gain far past the
stability bound of the system's step is refused at initialization with the bound."""

import json
import math
import shutil

import numpy as np
import pytest

from auvnav import metrics
from auvnav.cosim import checks, ssp
from auvnav.cosim.master import CosimError, simulate_system
from auvnav.cosim.results import Result
from auvnav.environment import Circle, Line, Rectangle, Segment
from auvnav.stability import NotStated, lms_gain_limit
from reliability import POOL, REPO, check_row, cli, run_args

HARBOUR = REPO / "systems" / "harbour"
POOL_DATA = REPO / "systems" / "pool-data"


# --------------------------------------------------------------------------- the bound itself
def test_lms_gain_bound_of_the_pool_is_derived_from_the_wall_gradient():
    # B = x (x - 12) y (y - 12): on the wall x = 0, |grad B| = 12 |y (y - 12)|, largest mid-wall:
    # 12 * 36 = 432; |grad V| = F'(0) |grad B| / lambda = 432 / (2 * 50) = 4.32 1/ft
    lim = lms_gain_limit([("map[1]", Rectangle(0, 0, 12, 12))], 50.0, 0.0225)
    assert lim.gradient == pytest.approx(4.32, rel=1e-12)
    assert lim.bound == pytest.approx(2 / (0.0225 * 4.32 ** 2), rel=1e-12)       # 4.763
    assert lim.limit == pytest.approx(4 * lim.bound, rel=1e-12)                  # refused past 19.05
    # one wall: |grad B| = |(a, b)| everywhere; the 1-D test's lambda 0.25 gives 22.2
    lim = lms_gain_limit([("map[1]", Line(1.0, 0.0, -12.0))], 0.25, 0.0225)
    assert lim.gradient == pytest.approx(2.0) and lim.bound == pytest.approx(2 / (0.0225 * 4.0))
    # a buoy alone: |grad B| = 2 r on its circle
    lim = lms_gain_limit([("map[1]", Circle(5, 5, 0.25))], 50.0, 0.0225)
    assert lim.gradient == pytest.approx(0.5 / 100)
    # two buoys: |grad P1| * |P2| on circle 1, largest on the far side: 0.5 * ((15 sqrt 2 + 0.25)^2 - 0.0625)
    lim = lms_gain_limit([("map[1]", Circle(5, 5, 0.25)), ("map[2]", Circle(20, 20, 0.25))], 50.0, 0.0225)
    far = 15 * math.sqrt(2) + 0.25
    assert lim.gradient == pytest.approx(0.5 * (far ** 2 - 0.0625) / 100, rel=1e-6)
    # a segment alone is a signed distance: |grad B| = 1
    assert lms_gain_limit([("map[1]", Segment(0, 0, 3, 4))], 1.0, 0.1).gradient == pytest.approx(0.5)


def test_lms_gain_bound_is_not_stated_for_an_infinite_wall_among_other_surfaces():
    with pytest.raises(NotStated, match=r"map\[1\] is an infinite line .* grows without bound along it"):
        lms_gain_limit([("map[1]", Line(0, 1, 0)), ("map[2]", Circle(5, 10, 0.2))], 20000.0, 0.0225)


@pytest.mark.parametrize("mu", ["500", "1e300"])
def test_lms_gain_far_past_the_bound_is_refused_at_initialization(capsys, fmu_dir, tmp_path, mu):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", f"navigator.mu={mu}"))
    check_row("1.1", code, err)
    assert f"mu = {float(mu):g}" in err and "mu <= 19.05" in err and "linear bound 4.763" in err
    assert not (tmp_path / "out" / "results.csv").exists()


def test_shipped_systems_are_inside_their_gain_limits(fmu_dir):
    # every shipped LMS system initializes (the check does not refuse the thesis's gains)
    for name in ("pool", "pool-marker", "pool-data", "open", "convergence-1d"):
        r = simulate_system(REPO / "systems" / name, build_dir=fmu_dir, stop_time=0.1, echo_log=False)
        assert len(r) > 1


# --------------------------------------------------------------------------- NaN / inf
def _pings_with(tmp_path, line_no: int, new_range: str):
    src = REPO / "fmus" / "Playback" / "resources" / "pool_data_pings.csv"
    lines = src.read_text().splitlines()
    t, b, _ = lines[line_no - 1].split(",")
    lines[line_no - 1] = f"{t},{b},{new_range}"
    out = tmp_path / "pings.csv"
    out.write_text("\n".join(lines) + "\n")
    return out, float(t)


def test_a_ping_range_of_1e308_stops_the_run_at_the_nan(capsys, fmu_dir, tmp_path):
    log, t_ping = _pings_with(tmp_path, 30, "1e308")            # the ping at t = 0.945 s
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", f"playback.log_path={log}",
                                           system=POOL_DATA))
    check_row("1.2", code, err)
    assert f"diverged: navigator.x = nan at t = {t_ping:.4f} s" in err
    r = Result.read_csv(tmp_path / "out" / "results.csv")
    assert r.time[-1] == pytest.approx(t_ping)                 # every step up to it, the NaN row last
    assert np.all(np.isfinite(r["navigator.x"][:-1])) and math.isnan(r["navigator.x"][-1])
    meta = json.loads((tmp_path / "out" / "results.json").read_text())
    assert meta["status"] == "diverged" and "navigator.x = nan" in meta["error"]


def test_a_nan_from_the_library_is_a_cosim_error_of_kind_diverged(fmu_dir, tmp_path):
    log, t_ping = _pings_with(tmp_path, 30, "1e308")
    with pytest.raises(CosimError) as info:
        simulate_system(POOL_DATA, build_dir=fmu_dir, parameters={"playback.log_path": str(log)}, echo_log=False)
    assert info.value.kind == "diverged"
    assert info.value.result.time[-1] == pytest.approx(t_ping)


# --------------------------------------------------------------------------- runaway estimate
def test_an_estimate_running_past_the_declared_bound_stops_the_run(capsys, fmu_dir, tmp_path):
    # the harbour's infinite walls leave the gain bound unstated; mu = 500 throws the estimate off
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", "navigator.mu=500",
                                           system=HARBOUR))
    check_row("1.3", code, err)
    r = Result.read_csv(tmp_path / "out" / "results.csv")
    e = np.hypot(r["navigator.x"] - r["vehicle.x"], r["navigator.y"] - r["vehicle.y"])
    assert e[-1] > 10.0 and np.all(e[:-1] <= 10.0)             # stopped at the first step past 10 ft
    assert f"at t = {r.time[-1]:.4f} s" in err


def test_the_bound_annotation_is_read_and_checked(tmp_path):
    system = ssp.read_system(POOL)
    (bound,) = checks.declared_checks(system)
    assert (bound.estimate, bound.truth, bound.bound, bound.unit) == \
        (("navigator.x", "navigator.y"), ("vehicle.x", "vehicle.y"), 6.0, "ft")
    copy = tmp_path / "pool"
    shutil.copytree(POOL, copy)
    ssd = copy / "SystemStructure.ssd"
    text = ssd.read_text()
    assert 'estimate="navigator.x navigator.y"' in text
    ssd.write_text(text.replace('estimate="navigator.x navigator.y"', 'estimate="navigatr.x navigator.y"'))
    line = next(i for i, s in enumerate(ssd.read_text().splitlines(), 1) if "navigatr.x" in s)
    with pytest.raises(CosimError, match=rf"SystemStructure.ssd:{line}: org.auvnav.checks: ErrorBound estimate "
                                         r"'navigatr.x': no component 'navigatr'"):
        simulate_system(copy, build_dir=None, stop_time=0.1, echo_log=False)


# --------------------------------------------------------------------------- figures of merit
def test_nan_is_never_converged():
    t = np.arange(0, 10, 0.0225)
    e = np.full(len(t), 0.1)
    e[200:] = math.nan
    assert math.isnan(metrics.convergence_time(t, e, 0.3))
    fm = metrics.figures_of_merit(t, np.zeros_like(t), np.zeros_like(t), e, np.zeros_like(t))
    assert math.isnan(fm["convergence_time"]) and math.isnan(fm["settling_time"])


def test_run_summary_of_a_nan_estimate_says_never(capsys, fmu_dir, tmp_path):
    from auvnav.commands.build_run import print_summary

    r = simulate_system(POOL, build_dir=fmu_dir, stop_time=3.0, echo_log=False)
    r.columns["navigator.x"] = r["navigator.x"].copy()
    r.columns["navigator.x"][50:] = math.nan
    fig = print_summary(r)
    out = capsys.readouterr().out
    check_row("1.4", None, "", out)
    assert math.isnan(fig["settling_time"]) and math.isnan(fig["convergence_time"])
