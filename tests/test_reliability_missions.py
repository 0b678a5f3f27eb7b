"""Missions the guidance cannot fly: refused at initialization with the reason (the waypoint or
parameter named), and a vehicle with no safe heading, which holds and says so (docs/reliability.md,
rows 17.*)."""

import json

import pytest

from auvnav.cosim.results import Result
from reliability import REPO, check_row, cli, run_args

SYSTEMS = REPO / "systems"
REFUSED = {   # row id: system, --set arguments
    "17.1": ("pool-survey", ("guidance.path=0", "guidance.waypoints=2", "guidance.repeat=false", "guidance.wp[2].y=20")),
    "17.2": ("pool-survey", ("guidance.survey_spacing=4",)),
    "17.3": ("harbour-patrol", ("guidance.wp[1].x=5", "guidance.wp[1].y=10")),
    "17.4": ("harbour-patrol", ("guidance.wp[3].x=25",)),
    "17.5": ("pool-survey", ("guidance.safety_distance=6",)),
    "42.1": ("pool-survey", ("guidance.sm_eta=30",)),
    "42.2": ("pool-survey", ("guidance.turn_rudder=15",)),
}


@pytest.mark.parametrize("rid", ["17.1", "17.2", "17.3", "17.4", "17.5", "42.1", "42.2"])
def test_an_infeasible_mission_is_refused_at_initialization(capsys, fmu_dir, tmp_path, rid):
    """Rows "17.1" .. "17.5", "42.1", "42.2": exit 1 before the first step, the reason in the error."""
    system, sets = REFUSED[rid]
    extra = [a for s in sets for a in ("--set", s)]
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "o", *extra, system=SYSTEMS / system))
    check_row(rid, code, err, out)
    assert "guidance: initialization failed: " in err and err.count("error: ") == 1
    assert not (tmp_path / "o" / "results.csv").exists() or len(Result.read_csv(tmp_path / "o" / "results.csv")) == 0


#: a buoy 0.7 ft above the vehicle, which starts 0.7 ft from the pool's bottom wall (safety distance 1.5 ft)
SQUEEZE = ("vehicle.y0=0.7", "sonar.world[2].kind=3", "sonar.world[2].a=3", "sonar.world[2].b=1.6",
           "sonar.world[2].c=0.2", "guidance.map[2].kind=3", "guidance.map[2].a=3", "guidance.map[2].b=1.6",
           "guidance.map[2].c=0.2")


def test_no_safe_heading_holds_and_says_so(capsys, fmu_dir, tmp_path):
    """Row "17.6": between a charted buoy and the wall, both inside the safety distance, every
    heading closes on one of them: the guidance holds (rpm 0), the log and the summary say so,
    and the vehicle stops clear of both."""
    extra = [a for s in SQUEEZE for a in ("--set", s)]
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "o", "--stop-time", "20", *extra,
                                           system=SYSTEMS / "pool-survey-truth"))
    check_row("17.6", code, err, out)
    r = Result.read_csv(tmp_path / "o" / "results.csv")
    assert r["guidance.holding"].min() == 1.0 and r["guidance.rpm_command"].max() == 0.0
    assert r["sonar.clearance"].min() > 0.5 and r["vehicle.v"][-1] < 0.01
    assert ("guidance held (no heading keeps the safety distance) from t = 0.00 s, 20.00 s in all (guidance.holding)"
            in out)
    assert json.loads((tmp_path / "o" / "results.json").read_text())["guidance_held"].startswith("guidance held")


def test_scenario_refuses_a_seed_that_is_no_whole_number(capsys, tmp_path):
    """Row "24.1": the generator's seed is checked before anything is written."""
    code, out, err = cli(capsys, "scenario", "2.5", "--out", tmp_path / "field")
    check_row("24.1", code, err, out)
    assert err.count("error: ") == 1 and not (tmp_path / "field").exists()
