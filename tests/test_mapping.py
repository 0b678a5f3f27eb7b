"""Map learning (auvnav/mapping.py, the Navigator's learn_map): the fits, the learned features
against the true world, nothing learned where nothing is uncharted or on a charted surface, the
charted map's correction untouched by a learned feature, retirement, and the Navigator FMU
(outputs in Initialization Mode, FMU state, the native twin's empty slots)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from reliability import check_row, cli

from auvnav.chart_returns import chart_corrections_run
from auvnav.cosim import ssp
from auvnav.cosim.master import simulate_system
from auvnav.environment import Circle
from auvnav.features import RADIUS_PRIOR, SIGMA_MAX, _centre_sigma, plausible_circle, point_sigma
from auvnav.mapping import K_WINDOW, KIND_CIRCLE, Feature, MapLearner, fit_circle, fit_segment
from auvnav.metrics import summary
from auvnav.navigator import LmsNavigator
from auvnav.pipeline import NavigationChain

sys.path.insert(0, str(Path(__file__).parent))
from native_helpers import Instance  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SYSTEMS = REPO / "systems"
H = 0.0225


def params(system: str, seed: int, **navigator) -> dict:
    p = {c: {k: v for k, (_, v) in q.items()} for c, q in ssp.read_system(SYSTEMS / system).parameters.items()}
    for comp in ("vehicle", "sonar"):
        p.setdefault(comp, {})["seed"] = seed
    p["navigator"].update(navigator)
    return p


def run(system, seed, stop=72.0, **navigator):
    ch = NavigationChain(params(system, seed, **navigator))
    return ch, ch.run(stop)


def circle_errors(learner, circle: Circle):
    """(centre error, radius error) of the learned circle nearest to a true one, None if none."""
    near = [f for f in learner.features if f.kind == KIND_CIRCLE and math.hypot(f.a - circle.cx, f.b - circle.cy) < 1.0]
    if not near:
        return None
    f = min(near, key=lambda f: math.hypot(f.a - circle.cx, f.b - circle.cy))
    return math.hypot(f.a - circle.cx, f.b - circle.cy), f.c - circle.r


# ------------------------------------------------------------------ fits

def test_circle_fit_recovers_a_cylinder_from_its_front_arc_despite_outliers():
    rng = np.random.default_rng(7)
    th = rng.uniform(-1.2, 1.2, 60)                  # the arc a sonar sees from one side
    x = 3.0 + 0.25 * np.cos(th) + rng.normal(0, 0.01, 60)
    y = 3.0 + 0.25 * np.sin(th) + rng.normal(0, 0.01, 60)
    x[:5] += 0.3            # five false returns 0.3 ft off, inside the cluster's link distance
    cx, cy, r, scale, cov = fit_circle(x, y)
    assert math.hypot(cx - 3.0, cy - 3.0) < 0.02 and abs(r - 0.25) < 0.02
    assert scale < 0.02 and cov.shape == (3, 3) and np.all(np.diag(cov) > 0)


def test_segment_fit_is_the_total_least_squares_line_and_its_extent():
    t = np.linspace(0.0, 4.0, 41)
    x1, y1, x2, y2, scale, sigma = fit_segment(1.0 + t * 0.6, 2.0 + t * 0.8)
    assert np.allclose(sorted([(x1, y1), (x2, y2)]), [(1.0, 2.0), (3.4, 5.2)], atol=1e-9)
    assert scale < 1e-9 and sigma < 1e-9


def test_bad_learning_parameter_is_refused_with_its_name():
    with pytest.raises(ValueError, match=r"learn_gate must be in \[0.0, 10.0\], got -1"):
        LmsNavigator.from_parameters({"learn_map": True, "learn_gate": -1})
    with pytest.raises(ValueError, match="learn_buffer must be a whole number, got 20.5"):
        LmsNavigator.from_parameters({"learn_map": True, "learn_buffer": 20.5})


# ------------------------------------------------------------------ learned against the true world

@pytest.mark.parametrize("seed", [1, 2, 3])
def test_pool_unmodeled_learns_both_cylinders_where_they_are(seed):
    """Fig. 3.5-3.7's cylinders r 0.25 ft at (3, 3) and (9, 9), off the map: both learned as
    circles, within 0.2 ft (centre) and 0.16 ft (radius) of the true world (seeds 1-3 measured
    0.02-0.13 ft and -0.05..+0.10 ft), within four scans of first sight (measured 9.3-10.1 s,
    within two scans; over seeds 101-120 too, docs/benchmarks.md section 10), nothing else
    learned."""
    ch, _ = run("pool-unmodeled", seed, learn_map=True)
    learner = ch.navigator.learner
    for c in (Circle(3.0, 3.0, 0.25), Circle(9.0, 9.0, 0.25)):
        err = circle_errors(learner, c)
        assert err is not None, f"seed {seed}: cylinder ({c.cx}, {c.cy}) not learned: {learner.features}"
        assert err[0] <= 0.2 and abs(err[1]) <= 0.16, f"seed {seed}: ({c.cx}, {c.cy}): {err}"
    assert len(learner.features) == 2 and learner.retired == 0
    assert all((f.learned_ping - f.first_ping) * H <= 4 * 9.0 for f in learner.features)
    assert ch.navigator.learned_slots[0] == 2 and all(f.sigma > 0 and f.count >= 8 for f in learner.features)


@pytest.mark.parametrize("seed", [60, 76, 78])
def test_a_refit_is_the_points_circle_not_one_near_a_circle_learned_off_its_place(seed):
    """The (9, 9) cylinder of pool-unmodeled, promoted 0.3-0.4 ft off from its first 8 far
    returns: its first refit, on the 40 points kept by then (closer returns among them), started
    from those values settled near them, the newer points weighted down (centre 0.63 / 0.51 /
    0.47 ft and radius +0.22 / +0.12 / +0.07 ft off). Values fitted on fewer than half the kept
    points are no start: afresh (Kasa) the refit is the points' own circle (measured 0.044 /
    0.072 / 0.010 ft, radius -0.02 .. +0.01 ft), the better fit to them by every measure (Huber,
    least squares, robust scale)."""
    ch, _ = run("pool-unmodeled", seed, learn_map=True)
    err = circle_errors(ch.navigator.learner, Circle(9.0, 9.0, 0.25))
    assert err is not None and err[0] <= 0.1 and abs(err[1]) <= 0.05, (seed, err)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_harbour_uncharted_learns_its_buoy(seed):
    ch, _ = run("harbour-uncharted", seed)            # learn_map is on in the system
    learner = ch.navigator.learner
    err = circle_errors(learner, Circle(5.0, 10.0, 0.2))
    assert err is not None and err[0] <= 0.25 and abs(err[1]) <= 0.1, (seed, err, learner.features)
    assert len(learner.features) == 1


def _near_run(system, seed, learn):
    """pool-unmodeled(-near) with learning on or off: (x error RMS over t >= 18 s, the near
    cylinder's returns as (time, corrected on the chart), the chain)."""
    return chart_corrections_run(NavigationChain(params(system, seed, learn_map=learn)), surface=20)   # world[2]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_near_cylinder_is_learned_and_its_returns_no_longer_correct_on_the_wall(seed):
    """Fig. 3.8's cylinder at (1, 3), 0.75 ft from the x = 0 wall (pool-unmodeled-near-learn):
    without learning every one of its returns after two scans is corrected on the chart (the
    thesis's erroneous correction); with learning it is learned (seeds 1-3: centre 0.05-0.10 ft,
    radius -0.03..+0.03 ft off) and at most one of its returns after that gets the chart's
    correction (seed 1: 1 of 48, at 36.8 s, a return the wall explains better than the circle
    learned 0.05 ft off; seeds 2, 3: 0 of 50). (Its x error against the far-cylinder case:
    test_near_cylinder_x_error_is_the_far_cases.)"""
    _, blind, _ = _near_run("pool-unmodeled-near-learn", seed, False)
    late = [c for t, c in blind if t >= 18.0]
    assert len(late) > 20 and all(late)
    _, seen, ch = _near_run("pool-unmodeled-near-learn", seed, True)
    learner = ch.navigator.learner
    err = circle_errors(learner, Circle(1.0, 3.0, 0.25))
    assert err is not None and err[0] <= 0.25 and abs(err[1]) <= 0.1, (seed, err, learner.features)
    f = min(learner.features, key=lambda f: math.hypot(f.a - 1.0, f.b - 3.0))
    after = [c for t, c in seen if t > f.learned_ping * H]
    assert len(after) > 20 and sum(after) <= 1


@pytest.mark.slow
def test_near_cylinder_x_error_is_the_far_cases():
    """With learning, the x error of pool-unmodeled-near-learn (t >= 18 s) is within 1.2x that of
    the far-cylinder case (pool-unmodeled-learn), on the mean over seeds 101-120 (measured
    0.995x). Not per seed: the far case learns its two cylinders at 13-21 s and corrects on them
    in the product map from then on, while the near cylinder is learned later (21-27 s on seeds
    1-3, 16.9 s after first sight in the median over 101-120), and until then its returns are
    corrected on the wall (per seed 0.78-1.40x)."""
    seeds = range(101, 121)
    near = np.mean([_near_run("pool-unmodeled-near-learn", s, True)[0] for s in seeds])
    far = np.mean([_near_run("pool-unmodeled-learn", s, True)[0] for s in seeds])
    assert near <= 1.2 * far, (near, far)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_nothing_uncharted_nothing_learned_and_the_same_estimate_bit_for_bit(seed):
    """The plain pool (map = world): no feature, and then learning changes no float of the track."""
    ch_on, on = run("pool", seed, learn_map=True)
    _, off = run("pool", seed, learn_map=False)
    assert ch_on.navigator.learner.features == [] and ch_on.navigator.learner.retired == 0
    assert ch_on.navigator.learned_slots == (0,) + (0, 0.0, 0.0, 0.0, 0.0, 0.0, 0) * 8
    for c in ("navigator.x", "navigator.y"):
        assert np.array_equal(on[c], off[c])


def test_a_charted_surface_is_never_learned():
    """pool-marker charts the (3, 3) cylinder and leaves the (9, 9) one out: only (9, 9) is learned."""
    for seed in (1, 2):
        ch, _ = run("pool-marker", seed, learn_map=True)
        feats = ch.navigator.learner.features
        assert not any(math.hypot(f.a - 3.0, f.b - 3.0) < 1.0 for f in feats), feats
        assert circle_errors(ch.navigator.learner, Circle(9.0, 9.0, 0.25)) is not None, feats


# ------------------------------------------------------------------ the correction

def _navigator():
    return LmsNavigator.from_parameters({**params("pool-unmodeled", 1)["navigator"], "learn_map": True})


def test_a_learned_feature_leaves_the_charted_maps_correction_unchanged():
    """Until the chart has explained ``K_WINDOW`` returns (no normalization for a learned circle
    yet), a ping on a charted wall gets the product map's correction, bit for bit, whatever is
    learned, and a ping on the learned cylinder gets -mu F(k d) F'(k d) k u along the beam."""
    base = _navigator()
    for _ in range(5):                                  # a few wall pings: k and the previous tip
        base.update(5.0, 180.0, 0.33, 0.0, H)
    state = base.get_state()
    wall = (4.2, 179.0, 0.33, 0.0)                      # from (x, 2.5) west to the x = 0 wall
    a = _navigator()
    a.set_state(state)
    a.update(*wall, H)
    b = _navigator()
    b.set_state(state)
    b.learner.features.append(Feature(KIND_CIRCLE, (8.0, 8.0, 0.3, 0.0), 0.02, [8.3], [8.0], [3.0], 0.0233, 0, 0))
    b.update(*wall, H)
    assert (a.x, a.y, a.correction) == (b.x, b.y, b.correction) and a.correction > 0

    # on the learned circle: the beam from the estimate toward (8, 8)
    c = _navigator()
    c.set_state(state)
    c.learner.features.append(Feature(KIND_CIRCLE, (8.0, 8.0, 0.3, 0.0), 0.02, [8.3], [8.0], [3.0], 0.0233, 0, 0))
    ox, oy = c.x + 0.33 * H, c.y
    bearing = math.atan2(8.0 - oy, 8.0 - ox)
    t = math.hypot(8.0 - ox, 8.0 - oy) - 0.3
    x0 = c.x
    c.update(t + 0.05, math.degrees(bearing), 0.33, 0.0, H)
    k, mu = c.learner.k, c.mu
    v = math.tanh(0.5 * k * 0.05)
    s = -mu * v * 0.5 * (1.0 - v * v) * k
    assert k > 0 and c.correction == pytest.approx(abs(s), rel=1e-9)
    assert c.x == pytest.approx(x0 + H * (0.33 + s * math.cos(bearing)), rel=1e-12)


def test_a_learned_circle_enters_the_product_map_normalized():
    """Once the chart has explained ``K_WINDOW`` returns, a learned circle is a factor of the product
    map, P_f = ((x - a)^2 + (y - b)^2 - r^2) / s2 with s2 the mean |(x - a)^2 + (y - b)^2 - r^2| over
    the chart's explained border points: a wall ping is corrected by -mu V grad V (.) w of
    V = F(B P_f / lambda) (checked against the analytic product computed here), and the charted
    surfaces keep their slope on average (the mean of P_f over those points is 1)."""
    nav = _navigator()
    for i in range(K_WINDOW + 40):                      # returns off the x = 0 and y = 0 walls, alternately
        if i % 2:
            nav.update(nav.x + 0.33 * H + 0.01, 180.0, 0.33, 0.0, H)
        else:
            nav.update(nav.y + 0.01, 270.0, 0.33, 0.0, H)
    learner = nav.learner
    assert learner.tips_n >= K_WINDOW
    learner.features.append(Feature(KIND_CIRCLE, (8.0, 8.0, 0.3, 0.0), 0.02, [8.3], [8.0], [3.0], 0.0233, 0, 0))
    tips = learner.tips[1:learner.tips_n + 1]
    p = [abs((x - 8.0) ** 2 + (y - 8.0) ** 2 - 0.09) for x, y in tips]
    s2 = sum(p) / len(p)
    assert learner.factors() == [(8.0, 8.0, 0.09, s2)] and s2 > 20.0
    assert np.mean(np.array(p) / s2) == pytest.approx(1.0, rel=1e-12)
    x0, y0, prev = nav.x, nav.y, nav._prev_tip
    # a return off the x = 0 wall, 0.01 ft off the chart (the estimate has settled: a return off
    # the chart would be kept as evidence and get no correction)
    rng = x0 + 0.33 * H + 0.01
    nav.update(rng, 180.0, 0.33, 0.0, H)
    ox, oy = x0 + 0.33 * H, y0
    tx, ty = ox - rng, oy + rng * math.sin(math.radians(180.0))
    assert (nav.tip_x, nav.tip_y) == pytest.approx((tx, ty), rel=0, abs=1e-12)
    # the pool's B = x (x - 12) y (y - 12) times the learned factor, analytically
    b = tx * (tx - 12) * ty * (ty - 12)
    bx = (2 * tx - 12) * ty * (ty - 12)
    by = tx * (tx - 12) * (2 * ty - 12)
    q = ((tx - 8) ** 2 + (ty - 8) ** 2 - 0.09) / s2
    zx, zy = (bx * q + b * 2 * (tx - 8) / s2), (by * q + b * 2 * (ty - 8) / s2)
    lam, mu = nav.potential.lam, nav.mu
    z = b * q / lam
    v = math.tanh(0.5 * z)
    g = 0.5 * (1.0 - v * v) / lam
    a = math.atan2(abs(ty - prev[1]), abs(tx - prev[0]))     # the wall-orientation weight (pool)
    cx = -mu * v * g * zx * math.sin(a)
    cy = -mu * v * g * zy * math.cos(a)
    assert nav.correction > 0.0 and nav.correction == pytest.approx(math.hypot(cx, cy), rel=1e-9)
    assert nav.x == pytest.approx(x0 + H * (0.33 + cx), rel=1e-12)
    assert nav.y == pytest.approx(y0 + H * cy, rel=1e-12)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_learned_buoy_buys_the_charted_harbours_accuracy(seed):
    """harbour-uncharted (the buoy off the chart, lambda and mu the three-wall chart's): the buoy
    as a perfect learned feature (at its true place from the start, clustering off) brings the
    RMS after 2 scans within 1.2x the charted harbour's (systems/harbour; measured 1.09-1.14x)
    and below 0.7x learning off (measured 0.52-0.63x); the learned buoy, within 0.9x learning off
    (measured 0.76-0.79x: until it is learned at 21.8 s the estimate navigates on the walls alone)."""
    def after_2_scans(ch):
        r = ch.run(72.0)
        return summary(r["time"], r["vehicle.x"], r["vehicle.y"], r["navigator.x"], r["navigator.y"])["rms_after_2_scans"]

    charted = after_2_scans(NavigationChain(params("harbour", seed)))
    off = after_2_scans(NavigationChain(params("harbour-uncharted", seed, learn_map=False)))
    learned = after_2_scans(NavigationChain(params("harbour-uncharted", seed)))
    ch = NavigationChain(params("harbour-uncharted", seed))
    learner = ch.navigator.learner
    learner.features.append(Feature(KIND_CIRCLE, (5.0, 10.0, 0.2, 0.0), 0.0, [5.2], [10.0], [1.0], 0.0233, 0, 0))
    learner.cluster = lambda ping: None
    perfect = after_2_scans(ch)
    assert perfect <= 1.2 * charted and perfect <= 0.7 * off, (perfect, charted, off)
    assert learned <= 0.9 * off, (learned, off)


def test_a_learned_feature_where_nothing_is_is_retired():
    """A circle injected where the pool is empty: the beams cross it and come back long, so it
    is retired after learn_retire misses in a row, once they span two sightings (18 s: two scans)."""
    ch = NavigationChain(params("pool", 1, learn_map=True, learn_retire=10))
    learner = ch.navigator.learner
    learner.features.append(Feature(KIND_CIRCLE, (6.0, 6.0, 0.3, 0.0), 0.02, [6.3], [6.0], [3.0], 0.0233, 0, 0))
    ch.run(18.0)
    assert learner.features == [] and learner.retired == 1


def test_overlapping_learned_circles_merge():
    learner = MapLearner(NavigationChain().navigator.potential.environment)
    pts = [(3.0 + 0.25 * math.cos(a), 3.0 + 0.25 * math.sin(a)) for a in np.linspace(0, 3, 20)]
    x, y = [p[0] for p in pts], [p[1] for p in pts]
    learner.features += [Feature(KIND_CIRCLE, (3.02, 3.0, 0.25, 0.0), 0.02, x[:10], y[:10], [3.0] * 10, 0.0233, 5, 9),
                         Feature(KIND_CIRCLE, (2.98, 3.01, 0.24, 0.0), 0.02, x[10:], y[10:], [3.0] * 10, 0.0233, 7, 12)]
    learner._merge()
    (f,) = learner.features
    # the pooled points refitted: the fit of all 20 (its radius prior pulls it by < 0.01 ft)
    cx, cy, r, _, _ = fit_circle(x, y, start=(3.02, 3.0, 0.25), sigma=point_sigma([3.0] * 20, 0.0233),
                                 radius_prior=RADIUS_PRIOR)
    assert f.count == 20 and f.first_ping == 5 and (f.a, f.b, f.c) == pytest.approx((cx, cy, r), abs=1e-6)
    assert math.hypot(f.a - 3.0, f.b - 3.0) < 0.01 and abs(f.c - 0.25) < 0.01



def test_a_refit_starts_from_values_fitted_on_half_its_points_else_afresh():
    """Feature.refit's start: from the feature's values when they were fitted on at least half
    the kept points (a feature learned from all 40: the fit started 0.3 ft off, as the kept
    values are), afresh from Kasa's circle when on fewer (19 of 40); the two fits differ in the
    last digits, so the test tells them apart. The FMU state keeps the count (and a state
    without it counts as fitted on every kept point)."""
    th = np.linspace(-0.6, 0.6, 40)
    x, y = 3.0 - 0.25 * np.cos(th), 3.0 + 0.25 * np.sin(th)
    f = Feature(KIND_CIRCLE, (3.3, 3.0, 0.25, 0.0), 0.02, x, y, [3.0] * 40, 0.0233, 0, 0)
    assert f.fitted == 40
    fit = fit_circle(x, y, start=(3.3, 3.0, 0.25), sigma=point_sigma([3.0] * 40, 0.0233), radius_prior=RADIUS_PRIOR)
    assert f.refit(1.5) and (f.a, f.b, f.c) == fit[:3] and f.fitted == 40
    f.fitted = 19                                   # ... fitted on fewer than half: afresh (Kasa)
    fit = fit_circle(x, y, sigma=point_sigma([3.0] * 40, 0.0233), radius_prior=RADIUS_PRIOR)
    assert f.refit(1.5) and (f.a, f.b, f.c) == fit[:3] and f.fitted == 40
    assert Feature.from_state(f.state()).fitted == 40 and Feature.from_state(f.state()[:16]).fitted == 40


def test_a_refit_to_an_implausible_circle_keeps_the_feature():
    """The kept points of a learned circle come to lie on a 2 ft straight line (a wall's returns
    supported it): their circle fit is a radius-2 ft circle whose centre is 1.9 ft behind them,
    beyond radius_max, so the refit refuses it and the feature keeps its place and radius."""
    rng = np.random.default_rng(5)
    y = np.linspace(2.0, 4.0, 150)
    x = 3.25 + rng.normal(0.0, 0.01, 150)
    f = Feature(KIND_CIRCLE, (3.0, 3.0, 0.25, 0.0), 0.02, x, y, [3.0] * 150, 0.0233, 0, 0)
    cx, cy, r, _, _ = fit_circle(x, y, start=(3.0, 3.0, 0.25), sigma=point_sigma([3.0] * 150, 0.0233),
                                 radius_prior=RADIUS_PRIOR)
    assert r > 1.5 and cx < 1.5                      # the case: the fit itself runs off
    assert f.refit(1.5) is False and (f.a, f.b, f.c, f.sigma) == (3.0, 3.0, 0.25, 0.02)


def test_a_circle_on_a_short_arc_is_not_plausible():
    """Points on 12 deg of a 1.4 ft circle: the fit's radius and centre sigma are within bounds,
    but so short an arc fixes no radius (ARC_MIN); 60 deg of the same circle does."""
    for deg, ok in ((12.0, False), (60.0, True)):
        th = np.radians(np.linspace(-deg / 2, deg / 2, 40))
        rng = np.random.default_rng(3)
        x = 10.0 + 1.4 * np.cos(th) + rng.normal(0.0, 0.003, 40)
        y = 10.0 + 1.4 * np.sin(th) + rng.normal(0.0, 0.003, 40)
        cx, cy, r, _, cov = fit_circle(x, y, sigma=point_sigma([2.0] * 40, 0.0233))
        sigma = _centre_sigma(cov)
        assert r <= 1.5 and sigma <= SIGMA_MAX and math.hypot(cx - 10.0, cy - 10.0) < 0.4
        assert plausible_circle(x, y, cx, cy, r, sigma, 1.5) is ok


def test_obstacle_field_learns_no_absurd_circle(fmu_dir, tmp_path, capsys):
    """Generated field 12 (open water, five uncharted cylinders) through the real FMUs: its
    learner used to end with circles of radius 1.2e8 ft and 1614 ft in its learned slots (refits
    of kept points gone collinear, a radius no bound checked); now every learned circle of the
    run is plausible and four of the five cylinders are learned within 0.5 ft."""
    from auvnav.obstacle_field import generate
    code, _, err = cli(capsys, "scenario", 12, "--out", tmp_path / "field")
    assert code == 0, err
    out = tmp_path / "run"
    code, stdout, err = cli(capsys, "run", tmp_path / "field", "--build-dir", fmu_dir, "--out", out, "--no-plots",
                            "--seed", 12)
    check_row("32.1", code, err, stdout)
    r = pd.read_csv(out / "results.csv")
    final = []
    for i in range(1, 9):
        kind, c, sigma = (r[f"navigator.learned[{i}].{f}"].to_numpy() for f in ("kind", "c", "sigma"))
        circle = kind == KIND_CIRCLE
        assert np.all(c[circle] <= 1.5) and np.all(sigma[circle] <= SIGMA_MAX)    # at every step of the run
        if circle[-1]:
            final.append((r[f"navigator.learned[{i}].a"].iloc[-1], r[f"navigator.learned[{i}].b"].iloc[-1]))
    hits = [any(math.hypot(a - c[0], b - c[1]) <= 0.5 for a, b in final) for c in generate(12).cylinders]
    assert sum(hits) >= 4

# ------------------------------------------------------------------ the FMU

def test_navigator_fmu_learns_as_the_core_does(fmu_dir):
    """pool-unmodeled-learn through our master: the learned slots are the in-process chain's."""
    r = simulate_system(SYSTEMS / "pool-unmodeled-learn", build_dir=fmu_dir, echo_log=False)
    ch = NavigationChain(params("pool-unmodeled-learn", 1))
    ch.run(72.0)
    slots = ch.navigator.learned_slots
    assert r["navigator.learned_count"][-1] == slots[0] == 2
    for i in (1, 2):
        got = [r[f"navigator.learned[{i}].{f}"][-1] for f in ("kind", "a", "b", "c", "d", "sigma", "count")]
        assert got == list(slots[1 + 7 * (i - 1): 1 + 7 * i])
    assert r["navigator.learned_count"][0] == 0 and np.all(np.diff(r["navigator.learned_count"]) >= 0)


def test_map_learned_png_is_drawn_when_something_was_learned(fmu_dir, tmp_path):
    from auvnav.viz import learned

    run_params = params("pool-unmodeled-learn", 1)
    r = simulate_system(SYSTEMS / "pool-unmodeled-learn", build_dir=fmu_dir, echo_log=False)
    feats = learned.learned_features(r)
    assert [f[0] for f in feats] == [3, 3] and feats[0][6] == r["navigator.learned[1].count"][-1]
    (png,) = learned.figures(r, run_params, tmp_path, "pool-unmodeled-learn")
    assert png.name == "map_learned.png" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    plain = simulate_system(SYSTEMS / "pool-unmodeled", build_dir=fmu_dir, echo_log=False, stop_time=9.0)
    assert learned.figures(plain, params("pool-unmodeled", 1), tmp_path / "plain") == []


def _learning_inputs(n):
    ch = NavigationChain(params("pool-unmodeled", 1))
    r = ch.run(n * H)
    return {"range": r["sonar.range"], "bearing": r["sonar.bearing"], "speed": r["vehicle.speed_measured"],
            "heading": r["vehicle.heading_measured"]}


def test_learning_outputs_in_initialization_mode_and_fmu_state(fmu_dir):
    nav_params = params("pool-unmodeled-learn", 1)["navigator"]
    k1, k2 = 300, 1400                               # 6.75 s (evidence, nothing learned yet), 31.5 s
    inputs = _learning_inputs(k2)
    outs = ["learned_count"] + [f"learned[{i}].{f}" for i in (1, 2) for f in ("kind", "a", "b", "c", "sigma", "count")]
    a, b = Instance(fmu_dir / "Navigator.fmu", "nav_a"), Instance(fmu_dir / "Navigator.fmu", "nav_b")
    try:
        for inst in (a, b):
            inst.enter()
            inst.set({k: v for k, v in nav_params.items() if k in inst.vars})
            inst.set({k: v[0] for k, v in inputs.items()})
            assert inst.get(outs) == [0.0] * len(outs)          # Initialization Mode: nothing learned
            inst.exit()

        def steps(inst, lo, hi):
            rows = []
            for k in range(lo, hi):
                inst.set({n: v[k + 1] for n, v in inputs.items()})
                inst.step(k * H, H)
                rows.append(inst.get(outs))
            return np.array(rows)

        steps(a, 0, k1)
        state = a.slave.getFMUstate()
        blob = a.slave.serializeFMUstate(state)
        first = steps(a, k1, k2 - 1)
        assert first[0, 0] == 0 and first[-1, 0] >= 1              # learned between t1 and t2
        a.slave.setFMUstate(state)
        np.testing.assert_array_equal(steps(a, k1, k2 - 1), first)
        b.slave.setFMUstate(b.slave.deSerializeFMUstate(blob))
        np.testing.assert_array_equal(steps(b, k1, k2 - 1), first)
    finally:
        a.close()
        b.close()


def test_native_navigator_publishes_empty_slots_and_takes_learn_map(native_fmu_dir):
    """Without learning the native twin's learned slots are empty; with learn_map it initializes
    (it learns as the Python core: tests/test_native_learning.py)."""
    outs = ["learned_count", "learned[1].kind", "learned[1].count", "learned[8].sigma"]
    for name, values in (("native_nav", {}), ("native_nav_learn", {"learn_map": True})):
        inst = Instance(native_fmu_dir / "Navigator.fmu", name)
        try:
            inst.enter()
            inst.set(values)
            assert inst.get(outs) == [0.0] * len(outs)
            inst.exit()
            inst.step(0.0, H)
            assert inst.get(outs) == [0.0] * len(outs)
            assert not [m for s, c, m in inst.log if s >= 2]
        finally:
            inst.close()
