"""The native Navigator's map learning (fmus/Navigator/native/learner.h) against the Python FMU's
(auvnav/mapping.py), bit for bit, FMI 2 and FMI 3, on inputs where the learning must act: every
case first runs the Python core with counters and asserts what the learning did there (features
learned, corrections on a learned feature, features merged, retired, the eight slots full), then
drives both FMUs with the same inputs and compares every output of every step, Initialization
Mode included; and an FMU state saved after a feature is learned, restored and deserialized into
a new instance, each twin against the other. The systems that learn are also in the tables of
tests/test_native_systems.py, test_native_fmus.py, test_chost.py and test_initialization.py
(native_helpers.systems_of)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from auvnav import mapping, promotion
from auvnav.cosim import ssp
from auvnav.cosim.master import simulate_system
from auvnav.navigator import LmsNavigator
from auvnav.pipeline import NavigationChain

from native_helpers import SYSTEMS, Instance, run_component, same

# builds the native FMUs
pytestmark = pytest.mark.slow

H = 0.0225
#: the navigator's map leaves out the pool's wall x = 12: learned as wall segments that merge
WALLS = {"map[1].kind": 2, "map[1].a": 0.0, "map[1].b": 0.0, "map[1].c": 12.0, "map[1].d": 0.0,
         "map[2].kind": 2, "map[2].a": 0.0, "map[2].b": 0.0, "map[2].c": 0.0, "map[2].d": 12.0,
         "map[3].kind": 2, "map[3].a": 0.0, "map[3].b": 12.0, "map[3].c": 12.0, "map[3].d": 12.0}
#: id -> (system of the inputs, [system whose inputs follow after ``n`` steps], seed, steps,
#: navigator parameters beyond the system's, what the Python core must have done)
CASES = {
    **{f"cylinders-{s}": ("pool-unmodeled-learn", None, s, 3200, {}, {"learned": 2, "corrected": 1})
       for s in (1, 2, 3)},
    **{f"buoy-{s}": ("harbour-uncharted", None, s, 3200, {}, {"learned": 1, "corrected": 1}) for s in (1, 2)},
    **{f"near-{s}": ("pool-unmodeled-near-learn", None, s, 3200, {}, {"learned": 2, "corrected": 1}) for s in (2, 3)},
    "missing-wall-1": ("pool-unmodeled-learn", None, 1, 3200, {**WALLS, "learn_link": 0.3},
                       {"learned": 5, "corrected": 1, "merged": 1}),
    **{f"missing-wall-{s}": ("pool-unmodeled-learn", None, s, 3200, {**WALLS, "learn_link": 0.25, "learn_min_points": 4},
                             {"learned": 5, "corrected": 1, "merged": 2}) for s in (2, 3, 4)},
    "missing-wall-full": ("pool-unmodeled-learn", None, 1, 3200, {**WALLS, "learn_link": 0.3},
                          {"max": 8, "merged": 1}),
    **{f"retired-{s}": ("pool-unmodeled-learn", "pool", s, 2000, {}, {"learned": 2, "retired": 1}) for s in (1, 2)},
    "accel-surface": ("pool-unmodeled-learn", None, 1, 3200, {"mode": 1, "weighting": 2},
                      {"learned": 1, "corrected": 1}),
    "plain-fast-retire": ("pool-unmodeled-learn", "pool", 3, 2000,
                          {"weighting": 0, "learn_retire": 5, "learn_warmup": 0}, {"learned": 1, "retired": 1}),
}


def _params(system: str, seed: int) -> dict:
    p = {c: {k: v for k, (_, v) in q.items()} for c, q in ssp.read_system(SYSTEMS / system).parameters.items()}
    for comp in ("vehicle", "sonar"):
        p.setdefault(comp, {})["seed"] = seed
    return p


@functools.lru_cache(maxsize=None)
def _chain_inputs(system: str, seed: int, n: int) -> dict:
    r = NavigationChain(_params(system, seed)).run((n - 1) * H)
    return {"range": r["sonar.range"], "bearing": r["sonar.bearing"], "speed": r["vehicle.speed_measured"],
            "heading": r["vehicle.heading_measured"]}


def case_inputs(case: str) -> tuple[dict, dict]:
    """(the navigator's parameters, its inputs) of a case: the system's navigator with learning,
    fed the in-process chain's sonar and vehicle outputs (the same track with the objects gone
    after ``n`` steps where a second system is named: what was learned is missed, then retired)."""
    system, then, seed, n, extra, _ = CASES[case]
    inputs = _chain_inputs(system, seed, n)
    if then:
        later = _chain_inputs(then, seed, 2 * n)
        inputs = {k: np.concatenate((v, later[k][n:])) for k, v in inputs.items()}
    nav = {**_params(system, seed)["navigator"], "learn_map": True, **extra}
    if nav.get("mode") == 1:
        k = np.arange(len(inputs["range"]))
        inputs = {**inputs, "acceleration": np.sin(k * 0.01) * 0.05, "acceleration_lateral": np.cos(k * 0.013) * 0.02}
    return nav, inputs


def core_actions(nav: dict, inputs: dict) -> dict:
    """What the Python core's learning does on the inputs (rows 1.. as the FMUs step them):
    features learned (most at once: ``max``, ``learned``: ever added), pings corrected on a learned
    feature, features merged away, retired."""
    core = LmsNavigator.from_parameters(nav)
    learner = core.learner
    stats = {"learned": 0, "corrected": 0, "merged": 0, "max": 0}
    observe, merge = learner.observe, promotion.merge

    def counted_observe(*a, **k):
        j = observe(*a, **k)
        stats["corrected"] += j >= 0
        return j

    def counted_merge(lrn):
        n0 = len(lrn.features)
        merge(lrn)
        stats["merged"] += n0 - len(lrn.features)

    learner.observe = counted_observe
    mapping.merge = promotion.merge = counted_merge
    try:
        before = 0
        zeros = np.zeros(len(inputs["range"]))
        rows = zip(*(inputs.get(n, zeros) for n in ("range", "bearing", "speed", "heading", "acceleration",
                                                     "acceleration_lateral")))
        next(rows)
        for rng, bearing, speed, heading, acc, acc_lat in rows:
            core.update(rng, bearing, speed, heading, H, acc, acc_lat)
            now = len(learner.features)
            stats["max"] = max(stats["max"], now)
            stats["learned"] += max(now - before, 0)
            before = now
    finally:
        mapping.merge = promotion.merge = merge
    stats["retired"] = learner.retired
    return stats


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def twins(request, fmu_dir, native_fmu_dir, native_fmu3_dir):
    """(Python Navigator.fmu, native Navigator.fmu) of one FMI version."""
    if request.param == 2:
        return fmu_dir / "Navigator.fmu", native_fmu_dir / "Navigator.fmu"
    return native_fmu3_dir / "Navigator.fmu", native_fmu3_dir / "native" / "Navigator.fmu"


@pytest.mark.parametrize("case", list(CASES))
def test_native_learning_equals_python_where_it_acts(twins, case):
    nav, inputs = case_inputs(case)
    stats = core_actions(nav, inputs)
    for what, least in CASES[case][5].items():
        assert stats[what] >= least, f"{case}: the Python core's learning: {stats}"
    py, nat = twins
    outputs = Instance(py).outputs()
    n = len(inputs["range"])
    params = {k: v for k, v in nav.items() if k in Instance(nat).vars}
    a, init_a, log_a = run_component(py, params, inputs, outputs, steps=n)
    b, init_b, log_b = run_component(nat, params, inputs, outputs, steps=n)
    assert len(b["x"]) == n
    for o in outputs:
        assert same(a[o], b[o]), (f"{case}: {o} differs, max {np.nanmax(np.abs(a[o] - b[o])):.3g} "
                                  f"from step {int(np.argmax(a[o] != b[o]))}")
        assert same(init_a[o], init_b[o]) and same(init_b[o], b[o][0]), f"{case}: {o} in Initialization Mode"
    assert b["learned_count"].max() == min(stats["max"], 8)
    assert [m for s, c, m in log_a if s >= 1] == [m for s, c, m in log_b if s >= 1] == []


def _run_with_state(fmu, params, inputs, k1):
    """Steps 0..k1, the state got and serialized; steps k1.. (first), the state set (second),
    the serialized state into a new instance (third): the three runs' outputs."""
    outs = Instance(fmu).outputs()
    n = len(inputs["range"])

    def start(name):
        inst = Instance(fmu, name=name)
        inst.enter()
        inst.set(params)
        inst.set({k: v[0] for k, v in inputs.items()})
        inst.exit()
        return inst

    def steps(inst, lo, hi):
        rows = []
        for k in range(lo, hi):
            inst.set({key: v[k + 1] for key, v in inputs.items()})
            inst.step(k * H, H)
            rows.append(inst.get(outs))
        return np.array(rows)

    a, b = start("a"), start("b")
    try:
        fmi3 = a.fmi3
        steps(a, 0, k1)
        at_save = a.get(["learned_count"])[0]
        state = a.slave.getFMUState() if fmi3 else a.slave.getFMUstate()
        blob = a.slave.serializeFMUState(state) if fmi3 else a.slave.serializeFMUstate(state)
        first = steps(a, k1, n - 1)
        (a.slave.setFMUState if fmi3 else a.slave.setFMUstate)(state)
        second = steps(a, k1, n - 1)
        restored = b.slave.deserializeFMUState(blob) if fmi3 else b.slave.deSerializeFMUstate(blob)
        (b.slave.setFMUState if fmi3 else b.slave.setFMUstate)(restored)
        third = steps(b, k1, n - 1)
        return at_save, first, second, third, outs
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("case", ["cylinders-1", "cylinders-2", "missing-wall-1", "retired-1"])
def test_native_learning_fmu_state_equals_python(twins, case):
    """An FMU state saved after a feature is learned (and more evidence is in the buffer), the run
    on, the state restored, and the serialized state in a new instance: the native twin's three
    runs equal the Python twin's bit for bit (a restored learner recomputes its circles' factors
    from the restored border points, as MapLearner.set_state does)."""
    nav, inputs = case_inputs(case)
    py, nat = twins
    params = {k: v for k, v in nav.items() if k in Instance(nat).vars}
    full, _, _ = run_component(nat, params, inputs, ["learned_count"], steps=len(inputs["range"]))
    k1 = int(np.argmax(full["learned_count"] > 0)) + 120
    assert full["learned_count"][k1] > 0
    runs_py = _run_with_state(py, params, inputs, k1)
    runs_c = _run_with_state(nat, params, inputs, k1)
    assert runs_py[0] == runs_c[0] > 0
    for name, p, c in zip(("first", "second", "third"), runs_py[1:4], runs_c[1:4]):
        for i, o in enumerate(runs_c[4]):
            assert same(p[:, i], c[:, i]), f"{case} {name} run: {o} differs from step {int(np.argmax(p[:, i] != c[:, i]))}"


@pytest.mark.parametrize("seed", [3, 12])
def test_generated_obstacle_field_runs_all_native_as_python(fmu_dir, native_fmu_dir, tmp_path, seed):
    """A generated obstacle field (`auvnav scenario`: open water, uncharted cylinders, the
    navigator learning them, the Guidance avoiding what it learned) all native in the C step loop:
    every column of every row the all-Python run's, bit for bit, with five features learned."""
    from auvnav.cosim.fieldsystem import write_field
    from auvnav.obstacle_field import generate

    folder = write_field(generate(seed), tmp_path / "field")
    py = simulate_system(folder, build_dir=fmu_dir, echo_log=False)
    got = simulate_system(folder, build_dir=fmu_dir, echo_log=False, fmu_dirs=[native_fmu_dir])
    assert got.meta["step_loop"] == "c" and py.meta["step_loop"] != "c"
    assert list(got.columns) == list(py.columns) and same(got.time, py.time)
    for c in py.columns:
        assert same(got[c], py[c]), f"field {seed}: {c} differs from row {int(np.argmax(got[c] != py[c]))}"
    assert got["navigator.learned_count"][-1] == 5


@pytest.mark.parametrize("system", ["pool-unmodeled-learn", "harbour-uncharted"])
def test_auvnav_run_native_learning_system_is_the_python_run_byte_for_byte(fmu_dir, native_fmu_dir, tmp_path, system,
                                                                           capsys):
    """`auvnav run SYSTEM --native` of a learning system: the C step loop (results.json), and
    results.csv byte for byte the all-Python run's."""
    import json

    from auvnav.cli import main

    for name, extra in (("py", []), ("c", ["--native"])):
        assert main(["run", system, "--build-dir", str(fmu_dir), "--out", str(tmp_path / name), "--no-plots",
                     "--no-progress", *extra]) == 0
    capsys.readouterr()
    meta = {n: json.loads((tmp_path / n / "results.json").read_text()) for n in ("py", "c")}
    assert meta["c"]["step_loop"] == "c" and meta["py"]["step_loop"] == "python"
    assert (tmp_path / "c" / "results.csv").read_bytes() == (tmp_path / "py" / "results.csv").read_bytes()
