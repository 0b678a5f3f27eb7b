"""The EKF baseline navigator (auvnav/ekf.py, fmus/EkfNavigator) and the systems pool-ekf and
open-ekf: the range Jacobian, the Joseph-form update, gating, angle wrapping, parameter errors,
the FMU against the in-process filter, and the RMS error over 3 seeds."""

import math
import random
from pathlib import Path

import numpy as np
import pytest

from auvnav.cosim import ssp
from auvnav.cosim.master import CosimError, simulate_system
from auvnav.ekf import DEFAULTS, PARAMETERS, EkfNavigator, first_hit, range_jacobian, _casters
from auvnav.environment import Environment
from auvnav.metrics import position_error, rms_after, summary
from auvnav.navigator import LmsNavigator
from auvnav.pipeline import NavigationChain
from auvnav.smoother import TrackSmoother

REPO = Path(__file__).resolve().parents[1]
SYSTEMS = REPO / "systems"
POOL_MAP = Environment.from_slots([(4, 0.0, 0.0, 12.0, 12.0)])
HARBOUR_MAP = Environment.from_slots([(1, 0.0, 1.0, 0.0, 0.0), (1, 1.0, 0.0, -20.0, 0.0),
                                      (1, 1.0, 1.0, -36.0, 0.0), (3, 5.0, 10.0, 0.2, 0.0)])

# Thresholds from the runs recorded in systems/pool-ekf/README.md and systems/open-ekf/README.md
# (RMS after 2 scans, seeds 1-3: pool 0.018 / 0.019 / 0.012 ft, open 0.034 / 0.027 / 0.030 ft),
# with margin; the LMS navigator's figures on the same seeds are 0.10-0.11 ft and 0.12-0.25 ft.
POOL_EKF_RMS = 0.03
OPEN_EKF_RMS = 0.05


def parameters(system, seed):
    system = ssp.read_system(system)
    p = {c: {k: v for k, (_, v) in q.items()} for c, q in system.parameters.items()}
    for c in ("vehicle", "sonar"):
        p[c]["seed"] = seed
    return p


def ekf_chain(params, **override):
    """The in-process chain with the EKF as navigator (the co-simulation's Gauss-Seidel order)."""
    ch = NavigationChain({k: v for k, v in params.items() if k != "navigator"})
    ch.navigator = EkfNavigator.from_parameters({**params["navigator"], **override})
    ch.smoother = TrackSmoother(int(params["smoother"]["window"]), ch.navigator.x, ch.navigator.y)
    return ch


def ekf_navigator_params(system_name):
    """The EKF's navigator parameters for a system of the LMS navigator: its map, its initial
    estimate, its sonar's range noise."""
    p = parameters(SYSTEMS / system_name, 1)
    nav = {k: v for k, v in p["navigator"].items() if k.startswith("map[") or k in ("x0", "y0")}
    nav["range_noise"] = p["sonar"].get("range_noise", 0.0225)
    return nav


# --------------------------------------------------------------------------- measurement model
@pytest.mark.parametrize("env", [POOL_MAP, HARBOUR_MAP], ids=["pool", "harbour"])
def test_range_jacobian_matches_finite_differences_of_the_ray_cast(env):
    rng = random.Random(5)
    casters = _casters(env)
    checked = 0
    while checked < 200:
        x, y = (rng.uniform(1, 11), rng.uniform(1, 11)) if env is POOL_MAP else (rng.uniform(1, 19), rng.uniform(1, 15))
        if env is HARBOUR_MAP and (x + y > 35 or math.hypot(x - 5, y - 10) < 0.5):
            continue
        phi = rng.uniform(-math.pi, math.pi)
        dx, dy = math.cos(phi), math.sin(phi)
        rho, hit = first_hit(casters, x, y, dx, dy)
        if hit is None or hit.kind == 3:
            continue
        assert rho == pytest.approx(env.ray_cast(x, y, phi), rel=1e-12)
        jx, jy, jphi = range_jacobian(hit, x, y, rho, dx, dy)
        if jx is None or abs(jphi) > 1e3:
            continue
        h = 1e-6
        fd = [(env.ray_cast(x + h, y, phi) - env.ray_cast(x - h, y, phi)) / (2 * h),
              (env.ray_cast(x, y + h, phi) - env.ray_cast(x, y - h, phi)) / (2 * h),
              (env.ray_cast(x, y, phi + h) - env.ray_cast(x, y, phi - h)) / (2 * h)]
        if max(abs(f) for f in fd) > 1e4:      # a corner between the two evaluations
            continue
        assert [jx, jy, jphi] == pytest.approx(fd, rel=1e-5, abs=1e-6)
        checked += 1


def test_joseph_update_is_symmetric_and_equals_the_standard_form_for_the_optimal_gain():
    nav = EkfNavigator(POOL_MAP)
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    P0 = A @ A.T + 0.1 * np.eye(4)
    nav.P = [list(map(float, r)) for r in P0]
    h = np.array([0.3, -0.9, 0.1, 0.0])
    r = 0.04
    s0 = np.array(nav.s)
    assert nav.scalar_update(tuple(h), 1.5, r)
    S = h @ P0 @ h + r
    K = P0 @ h / S
    P_std = P0 - np.outer(K, K) * S
    P = np.array(nav.P)
    assert np.array_equal(P, P.T)
    assert np.allclose(P, P_std, rtol=1e-12, atol=1e-12)
    assert np.allclose(nav.s, s0 + K * (1.5 - h @ s0))
    assert np.all(np.linalg.eigvalsh(P) > 0)


def test_innovation_gate_rejects_a_return_that_does_not_fit_the_map():
    nav = EkfNavigator(POOL_MAP, x0=6.0, y0=6.0, sigma_p0=0.05)
    # wall at x = 12 straight ahead, 6 ft; a return at 3 ft is an unmodeled obstacle
    nav.update(3.0, 0.0, 0.0, 0.0, 0.0225)
    assert (nav.accepted, nav.rejected) == (0, 1) and nav.nis > 9.0
    assert (nav.x, nav.y) == pytest.approx((6.0, 6.0), abs=1e-9)
    nav.update(5.9, 0.0, 0.0, 0.0, 0.0225)           # 0.1 ft off: within 3 sigma
    assert (nav.accepted, nav.rejected) == (1, 1) and nav.nis < 9.0
    assert nav.x > 6.0                                  # the wall is nearer than predicted


def test_gating_keeps_the_estimate_in_a_pool_with_unmodeled_cylinders():
    """pool-unmodeled (Fig. 3.5): cylinders the map does not have. Gated, the EKF rejects their
    returns and keeps its pool accuracy; ungated, they pull it off by an order of magnitude."""
    p = parameters(SYSTEMS / "pool-unmodeled", 1)
    nav = ekf_navigator_params("pool-unmodeled")
    out = {}
    for gate in (9.0, 1e12):
        ch = ekf_chain({**p, "navigator": nav}, gate=gate)
        r = ch.run(72.0)
        e = position_error(r["time"], r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
        out[gate] = (rms_after(r["time"], e, 18.0), ch.navigator.rejected)
    assert out[9.0][0] <= 0.03 and out[9.0][1] >= 50
    assert out[1e12][0] >= 5 * out[9.0][0] and out[1e12][1] == 0


def test_angles_are_wrapped():
    a = EkfNavigator(POOL_MAP, x0=6.0, y0=6.0)
    b = EkfNavigator(POOL_MAP, x0=6.0, y0=6.0)
    for k in range(400):
        bearing = 0.9 * k
        a.update(5.0 + 0.001 * k, bearing, 0.3, 30.0, 0.0225)
        b.update(5.0 + 0.001 * k, bearing - 720.0, 0.3, 30.0 + 1080.0, 0.0225)
    assert (a.x, a.y) == pytest.approx((b.x, b.y), abs=1e-9)


@pytest.mark.parametrize("name,value", [("sigma_p0", 0.0), ("sigma_v0", -1.0), ("velocity_walk", -0.1),
                                        ("position_walk", math.nan), ("range_noise", 0.0),
                                        ("bearing_noise", -1.0), ("heading_noise", math.inf),
                                        ("speed_noise", -0.05), ("gate", 0.0), ("x0", math.nan)])
def test_bad_parameters_raise_value_error_naming_them(name, value):
    with pytest.raises(ValueError, match=rf"^{name} must be"):
        EkfNavigator.from_parameters({name: value})


def test_empty_map_is_refused():
    with pytest.raises(ValueError, match=r"map"):
        EkfNavigator.from_parameters({"map[1].kind": 0})


def test_defaults_are_the_pool_and_the_thesis_noise_figures():
    assert DEFAULTS["range_noise"] == 0.0225 and DEFAULTS["bearing_noise"] == 0.45
    assert DEFAULTS["heading_noise"] == 0.5 and DEFAULTS["speed_noise"] == 0.05
    assert (DEFAULTS["x0"], DEFAULTS["y0"]) == (3.5, 2.5) and DEFAULTS["map[1].kind"] == 4
    assert set(PARAMETERS) <= set(DEFAULTS)


def test_state_round_trip_continues_identically():
    p = parameters(SYSTEMS / "pool-ekf", 2)
    a, b = ekf_chain(p), ekf_chain(p)
    a.run(9.0)
    b.run(9.0)
    saved = a.navigator.get_state()
    a.navigator.update(6.0, 10.0, 0.33, 5.0, 0.0225)
    b.navigator.update(6.0, 10.0, 0.33, 5.0, 0.0225)
    a.navigator.set_state(saved)
    a.navigator.update(6.0, 10.0, 0.33, 5.0, 0.0225)
    assert a.navigator.get_state() == b.navigator.get_state()


def test_costs_more_than_lms_but_same_interface():
    """A drop-in: same update signature and outputs as the LMS navigator."""
    lms, ekf = LmsNavigator.from_parameters({}), EkfNavigator.from_parameters({})
    for nav in (lms, ekf):
        nav.update(8.5, 0.0, 0.328, 0.0, 0.0225)
        assert all(math.isfinite(v) for v in (nav.x, nav.y, nav.tip_x, nav.tip_y, nav.correction))


# --------------------------------------------------------------------------- the systems
# seed 1 in the quick loop (-m "not slow"), 2 and 3 in the full suite
SEEDS = (1, pytest.param(2, marks=pytest.mark.slow), pytest.param(3, marks=pytest.mark.slow))


@pytest.fixture(scope="module")
def ekf_runs(fmu_dir, run_cache):
    """ekf_runs[name, seed]: pool-ekf and open-ekf, each seed run when a test first reads it."""
    return run_cache(lambda key: simulate_system(SYSTEMS / key[0], build_dir=fmu_dir, seed=key[1], echo_log=False))


@pytest.mark.parametrize("seed", SEEDS)
def test_pool_ekf_accuracy(ekf_runs, seed):
    r = ekf_runs["pool-ekf", seed]
    assert r.time[-1] == pytest.approx(72.0)
    s = summary(r.time, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
    assert s["start_error"] >= 0.7
    assert s["rms_after_2_scans"] <= POOL_EKF_RMS
    assert s["rms_after_1_scan"] <= POOL_EKF_RMS
    assert s["convergence_time"] <= 3.0               # within the first third of a scan
    assert 0.005 <= r["navigator.position_sigma"][-1] <= 0.1   # its own uncertainty, same order


@pytest.mark.parametrize("seed", SEEDS)
def test_open_ekf_accuracy(ekf_runs, seed):
    r = ekf_runs["open-ekf", seed]
    assert r.time[-1] == pytest.approx(90.0)
    s = summary(r.time, r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])
    assert s["start_error"] >= 0.7
    assert s["rms_after_2_scans"] <= OPEN_EKF_RMS
    assert s["convergence_time"] <= 9.0               # at the first buoy pass (~6 s)


@pytest.mark.parametrize("name,stop", [("pool-ekf", 72.0), ("open-ekf", 90.0)])
def test_ekf_fmu_equals_the_in_process_filter(ekf_runs, name, stop):
    r = ekf_runs[name, 1]
    ref = ekf_chain(parameters(SYSTEMS / name, 1)).run(stop)
    for col in ("vehicle.x", "sonar.range", "navigator.x", "navigator.y", "smoother.y"):
        assert np.array_equal(r[col], ref[col]), col
    # the tip is undefined before the first return (NaN in-process, the initial estimate in the FMU)
    valid = ~np.isnan(ref["navigator.border_x"])
    assert valid.sum() > 1000 if name == "pool-ekf" else valid.sum() > 100
    assert np.array_equal(r["navigator.border_x"][valid], ref["navigator.border_x"][valid])


@pytest.mark.parametrize("name,lms", [("pool-ekf", "pool"), ("open-ekf", "open")])
def test_ekf_systems_mirror_the_lms_systems(name, lms):
    a, b = ssp.read_system(SYSTEMS / name), ssp.read_system(SYSTEMS / lms)
    assert list(a.components) == list(b.components)
    for comp in ("vehicle", "sonar", "smoother"):
        assert a.parameters[comp] == b.parameters[comp], comp
    assert [str(c) for c in a.connections] == [str(c) for c in b.connections]
    assert a.default_experiment == b.default_experiment
    assert set(b.components["navigator"].connectors) <= set(a.components["navigator"].connectors)
    assert a.components["navigator"].source.endswith("EkfNavigator.fmu")
    nav_a, nav_b = a.parameters["navigator"], b.parameters["navigator"]
    for k, v in nav_b.items():
        if k.startswith("map[") or k in ("x0", "y0"):
            assert nav_a[k] == v, k
    assert nav_a["range_noise"][1] == b.parameters["sonar"].get("range_noise", ("Real", 0.0225))[1]


def test_bad_parameter_fails_initialization_naming_it(fmu_dir):
    with pytest.raises(CosimError, match=r"navigator: initialization failed: .*sigma_p0 must be > 0"):
        simulate_system(SYSTEMS / "pool-ekf", build_dir=fmu_dir, parameters={"navigator.sigma_p0": 0.0},
                        stop_time=1.0, echo_log=False)
