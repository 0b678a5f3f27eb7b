"""Generated obstacle fields (``auvnav scenario``): the geometry from a seed, the system folder it
is written as (byte-identical for a seed, valid against the SSP 1.0 XSD, read like a shipped
system), the command, the field through the real FMUs equal to the in-process closed loop with
learning on, and transits over seeds 1-3 (slow; benchmarks/obstacle_fields.py: 20 seeds)."""

import math

import numpy as np
import pytest

from auvnav.cli import main as cli_main
from auvnav.closed_loop import ClosedLoopChain
from auvnav.cosim import ssp
from auvnav.cosim.fieldsystem import write_field
from auvnav.cosim.master import simulate_system
from auvnav.obstacle_field import NEAR, OFF_MIN, SPACING, generate, track_distance

FILES = ("SystemStructure.ssd", "README.md", "vehicle.ssv", "sonar.ssv", "navigator.ssv", "guidance.ssv",
         "smoother.ssv")
LEARNED_IN = ["learned_count"] + [f"learned[{i}].{f}" for i in range(1, 9) for f in ("kind", "a", "b", "c", "d")]


def params(folder, seed=None):
    s = ssp.read_system(folder)
    p = {c: {k: v for k, (_, v) in q.items()} for c, q in s.parameters.items()}
    if seed is not None:
        for c in p.values():
            if "seed" in c:
                c["seed"] = seed
    return p


def test_the_field_of_a_seed_keeps_its_geometry():
    fields = [generate(s) for s in range(1, 21)]
    assert len({f.cylinders for f in fields}) == 20 and generate(7) == generate(7)
    for f in fields:
        assert len(f.cylinders) == 5 and len(f.charted) == 2 and len(f.waypoints) == 4
        for cx, cy, r in f.cylinders:
            assert OFF_MIN * 0.9 <= track_distance(f.waypoints, cx, cy) <= NEAR and 0.25 <= r <= 0.5
        for cx, cy, _ in f.charted:
            assert track_distance(f.waypoints, cx, cy) >= 5.0 - 1e-9
        obstacles = f.cylinders + f.charted
        assert min(math.dist(a[:2], b[:2]) for i, a in enumerate(obstacles) for b in obstacles[i + 1:]) >= SPACING
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, got -1"):
        generate(-1)


def test_same_seed_same_folder_byte_for_byte_valid_against_the_xsd(tmp_path):
    a = write_field(generate(5), tmp_path / "a")
    b = write_field(generate(5), tmp_path / "b")
    c = write_field(generate(6), tmp_path / "c")
    assert sorted(p.name for p in a.iterdir()) == sorted(FILES)
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
        if name != "README.md":
            ssp.validate(a / name)                 # raises SspError naming the file when invalid
    assert (a / "sonar.ssv").read_bytes() != (c / "sonar.ssv").read_bytes()
    s = ssp.read_system(a)
    assert s.name == "obstacle-field-5" and ssp.topological_order(s) == ["vehicle", "sonar", "navigator", "guidance",
                                                                        "smoother"]
    feeds = {(x.end_element, x.end_connector): (x.start_element, x.start_connector) for x in s.connections}
    assert all(feeds[("guidance", n)] == ("navigator", n) for n in LEARNED_IN)
    assert feeds[("guidance", "x")] == ("navigator", "x") and s.default_experiment[1] == 300.0
    p = params(a)
    f = generate(5)
    world = [(p["sonar"][f"world[{i}].a"], p["sonar"][f"world[{i}].b"], p["sonar"][f"world[{i}].c"]) for i in range(1, 8)]
    assert tuple(world) == f.charted + f.cylinders and "world[8].kind" not in p["sonar"]
    for comp in ("navigator", "guidance"):       # the chart: the landmarks only
        assert [(p[comp][f"map[{i}].a"], p[comp][f"map[{i}].b"]) for i in (1, 2)] == [c[:2] for c in f.charted]
        assert "map[3].kind" not in p[comp]
    assert p["navigator"]["learn_map"] is True and p["guidance"]["repeat"] is False
    assert [(p["guidance"][f"wp[{i}].x"], p["guidance"][f"wp[{i}].y"]) for i in range(1, 5)] == list(f.waypoints)


def test_cli_scenario_writes_the_folder_and_refuses_a_bad_seed(tmp_path, capsys):
    assert cli_main(["scenario", "4", "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'f'}" in out and "5 uncharted cylinders, 2 charted landmarks" in out
    ref = write_field(generate(4), tmp_path / "ref")
    assert all((tmp_path / "f" / n).read_bytes() == (ref / n).read_bytes() for n in FILES)
    assert cli_main(["scenario", "four"]) == 2
    assert "error: scenario: SEED must be a whole number >= 0, got 'four'" in capsys.readouterr().err


def test_a_field_through_the_fmus_equals_the_in_process_loop_learning_on(fmu_dir, tmp_path):
    """Seed 1, 60 s in our master: the navigator learns within the first scans and the guidance
    takes its learned features (wired navigator.learned* -> guidance.learned*); the run equals the
    in-process closed loop, which feeds the learned features the same way, bit for bit."""
    folder = write_field(generate(1), tmp_path / "f")
    r = simulate_system(folder, build_dir=fmu_dir, stop_time=60.0, seed=1, echo_log=False)
    assert r["navigator.learned_count"][-1] >= 1.0
    assert np.array_equal(r["guidance.learned_count"][1:], r["navigator.learned_count"][1:])
    ref = ClosedLoopChain(params(folder, 1)).run(60.0)
    for c in ("vehicle.x", "vehicle.y", "navigator.x", "guidance.rudder_command", "guidance.surface_distance",
              "guidance.avoidance"):
        assert np.array_equal(r[c], ref[c]), c


@pytest.mark.slow
@pytest.mark.parametrize("seed", [4, 8, 12])
def test_a_generated_transit_with_learning_avoids_every_cylinder(tmp_path, seed):
    """The whole transit, learning on, on fields where the navigator learns all five cylinders
    and passes within the safety distance of a learned rim (how many it learns is the learner's,
    docs/benchmarks.md section 17; on some fields, 3, 6 and 10 among them, the learned circles are
    small enough that the path never comes that close, and the avoidance has nothing to do): no
    collision, and the avoidance acts on the learned cylinders (the path runs within the safety
    distance of their rims; the charted landmarks, 5 ft or more off the path, never make it act)."""
    folder = write_field(generate(seed), tmp_path / "f")
    ch = _Counting(params(folder, seed))
    r = ch.run(300.0)
    assert ch.collision is None and r["sonar.clearance"].min() > 0.0
    assert r["guidance.complete"][-1] == 1.0
    assert len(ch.guidance.avoidance.learned) >= 1 and ch.acting > 0


class _Counting(ClosedLoopChain):
    """The closed loop counting the steps in which the avoidance changed the heading."""

    acting = 0

    def _row(self):
        self.acting += bool(self.guidance.avoidance.acting)
        return super()._row()
