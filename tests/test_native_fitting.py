"""The map learning's fits in C (fmus/Navigator/native/learn_pyops.h, learn_fitting.h, learn_features.h,
learn_cluster.h: the C port of auvnav/fitting.py, features.py and promotion._fit_cluster) against
the Python, bit for bit: every output's float64 bits equal (a NaN equal to a NaN of either sign),
the labels equal, a C status AN_FIT_RAISE exactly where the Python raises.

(1) What real runs give the fits: the Python learner runs pool-unmodeled-learn, harbour-uncharted
and a generated obstacle field (several seeds, the longer ones slow) with every call of the fits,
the clustering, the features' methods and the chart's ray cast recorded (arguments and results),
and each recorded call is made again in C. (2) Hostile inputs: NaN, +-inf, huge values, collinear,
duplicate and three points, a full point buffer, zero noise. tests/chost/fitprobe.c exposes the
headers to ctypes; it is compiled with the FMUs' flags, and once with AddressSanitizer and UBSan
(the hostile cases run in a child process under it).
"""

from __future__ import annotations

import ctypes
import math
import os
import random
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from auvnav import features, fitting, mapping, promotion
from auvnav.cosim import ssp
from auvnav.cosim.native import CFLAGS, cc_command, find_cc
from auvnav.features import FEATURE_POINTS, RADIUS_PRIOR, Feature

REPO = Path(__file__).resolve().parents[1]
PROBE = REPO / "tests" / "chost" / "fitprobe.c"
INCLUDES = [REPO / "fmus" / "_native", REPO / "fmus" / "Navigator" / "native"]
SANITIZE = ["-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer",
            "-g"]
RAISES = (ZeroDivisionError, OverflowError, ValueError, IndexError)
OK, NONE, RAISE = 1, 0, -1
D = ctypes.POINTER(ctypes.c_double)
I = ctypes.POINTER(ctypes.c_int)


def compile_probe(out: Path, flags=()) -> Path:
    subprocess.run([*cc_command(), *CFLAGS, *flags, *(f"-I{d}" for d in INCLUDES), "-o", str(out), str(PROBE), "-lm"],
                   check=True, capture_output=True, text=True)
    return out


class Probe:
    """The C functions of fitprobe.c, called with numpy arrays."""

    def __init__(self, lib: Path):
        self.dll = dll = ctypes.CDLL(str(lib))
        dll.fp_np_sum.restype = dll.fp_np_mean.restype = dll.fp_median.restype = ctypes.c_double
        dll.fp_np_median.restype = dll.fp_centre_sigma.restype = dll.fp_arc_min.restype = ctypes.c_double
        dll.fp_np_sum.argtypes = dll.fp_np_mean.argtypes = [ctypes.c_long, D, ctypes.c_long]
        dll.fp_median.argtypes = dll.fp_np_median.argtypes = [ctypes.c_int, D]
        dll.fp_centre_sigma.argtypes = [D]
        dll.fp_sym2_eig.argtypes = [ctypes.c_double] * 3 + [D]
        dll.fp_plausible_circle.argtypes = [ctypes.c_int, D, D] + [ctypes.c_double] * 5
        dll.fp_point_sigma.argtypes = [ctypes.c_int, D, ctypes.c_double, D]
        dll.fp_components.argtypes = [ctypes.c_int, D, D, ctypes.c_int, ctypes.c_double, I, I]
        dll.fp_sightings.argtypes = [ctypes.c_int, D, ctypes.c_int, ctypes.c_long, I]
        dll.fp_feature_new.argtypes = [ctypes.c_int, D, ctypes.c_double, ctypes.c_int, D, D, D, ctypes.c_double,
                                       ctypes.c_longlong, ctypes.c_longlong, D]
        dll.fp_feature_refit.argtypes = [D, ctypes.c_double]
        dll.fp_feature_overlaps.argtypes = [D, D, ctypes.c_double]
        dll.fp_fit_cluster.argtypes = [D, I, D, ctypes.c_int, D, ctypes.c_longlong, D]
        self.size = dll.fp_state_size()
        assert dll.fp_feature_points() == FEATURE_POINTS

    @staticmethod
    def arr(v, dtype=float):
        return None if v is None else np.ascontiguousarray(v, dtype=dtype)

    @staticmethod
    def ptr(a, kind=D):
        return None if a is None else a.ctypes.data_as(kind)

    def fit_circle(self, x, y, start=None, iterations=12, sigma=None, radius_prior=None):
        x, y, start, sigma, rp = (self.arr(v) for v in (x, y, start, sigma, radius_prior))
        out = np.zeros(13)
        rc = self.dll.fp_fit_circle(len(x), self.ptr(x), self.ptr(y), self.ptr(start), iterations, self.ptr(sigma),
                                    self.ptr(rp), self.ptr(out))
        return rc, (out[0], out[1], out[2], out[3], out[4:].reshape(3, 3)) if rc == OK else None

    def fit_segment(self, x, y, noise=None):
        x, y, noise = self.arr(x), self.arr(y), self.arr(noise)
        out = np.zeros(6)
        rc = self.dll.fp_fit_segment(len(x), self.ptr(x), self.ptr(y), self.ptr(noise), self.ptr(out))
        return rc, tuple(out) if rc == OK else None

    def one(self, fn, values, *extra, kind=ctypes.c_double):
        a = self.arr(values)
        out = kind()
        rc = getattr(self.dll, fn)(len(a), self.ptr(a), *extra, ctypes.byref(out))
        return rc, out.value

    def components(self, x, y, link):
        x, y = self.arr(x), self.arr(y)
        labels, count = np.zeros(len(x), dtype=np.int32), ctypes.c_int()
        rc = self.dll.fp_components(len(x), self.ptr(x), self.ptr(y), 1, link, self.ptr(labels, I), ctypes.byref(count))
        return rc, labels, count.value

    def sightings(self, pings, scan_pings):
        return self.one("fp_sightings", pings, 1, scan_pings, kind=ctypes.c_int)

    def point_sigma(self, ranges, noise):
        r = self.arr(ranges)
        out = np.zeros(len(r))
        return self.dll.fp_point_sigma(len(r), self.ptr(r), noise, self.ptr(out)), out

    def plausible(self, x, y, cx, cy, r, sigma, radius_max):
        x, y = self.arr(x), self.arr(y)
        return self.dll.fp_plausible_circle(len(x), self.ptr(x), self.ptr(y), cx, cy, r, sigma, radius_max)

    def chart(self, slots):
        kind = np.array([s[0] for s in slots], dtype=np.int32)
        coef = np.array([s[1:] for s in slots], dtype=float)
        return kind, coef

    def fit_cluster(self, params, slots, p, ping):
        kind, coef = self.chart(slots)
        p, params, state = self.arr(p), self.arr(params), np.zeros(self.size)
        rc = self.dll.fp_fit_cluster(self.ptr(params), self.ptr(kind, I), self.ptr(coef), len(p), self.ptr(p), ping,
                                     self.ptr(state))
        return rc, state

    # features as FP_STATE doubles (fitprobe.c's layout)
    def state(self, f: Feature) -> np.ndarray:
        s = np.zeros(self.size)
        s[:HEAD] = (f.kind, f.a, f.b, f.c, f.d, f.sigma, len(f.px), f.noise, f.count, f.misses, f.miss_first, f.fresh,
                    f.first_ping, f.learned_ping, f.fitted)
        for k, v in enumerate((f.px, f.py, f.pr)):
            s[HEAD + k * FEATURE_POINTS:HEAD + k * FEATURE_POINTS + len(v)] = v
        return s


#: the head of fitprobe.c's feature layout: kind .. learned_ping, fitted
HEAD = 15


def bits(v) -> np.ndarray:
    """The float64 bits, every NaN as one pattern (a NaN's sign is not kept: README of fmus/_native)."""
    a = np.array(v, dtype=float).ravel()
    b = a.view(np.uint64).copy()
    b[np.isnan(a)] = np.uint64(0x7FF8000000000000)
    return b


def same(a, b) -> bool:
    return np.shape(a) == np.shape(b) and np.array_equal(bits(a), bits(b))


def feature_values(s: np.ndarray) -> list:
    """(kind, a, b, c, d, sigma, n, noise, counters..., points, segment cache) of a C state."""
    n = int(s[6])
    pts = [s[HEAD + k * FEATURE_POINTS:HEAD + k * FEATURE_POINTS + n] for k in range(3)]
    return [s[:HEAD], *pts, s[-5:] if s[0] == 2 else np.zeros(5)]


def python_values(f: Feature) -> list:
    head = np.array([f.kind, f.a, f.b, f.c, f.d, f.sigma, len(f.px), f.noise, f.count, f.misses, f.miss_first, f.fresh,
                     f.first_ping, f.learned_ping, f.fitted], dtype=float)
    cache = np.array([f.ex, f.ey, f.l2, f.nx, f.ny]) if f.kind == 2 else np.zeros(5)
    return [head, np.array(f.px), np.array(f.py), np.array(f.pr), cache]


def assert_feature(c_state, f: Feature, what=""):
    for k, (a, b) in enumerate(zip(feature_values(c_state), python_values(f))):
        assert same(a, b), f"{what}: part {k} differs:\nC  {a}\nPy {b}"


def python(fn, *args, **kw):
    """(status, value) of a Python call: RAISE where it raises, NONE where it returns None."""
    try:
        v = fn(*args, **kw)
    except RAISES:
        return RAISE, None
    return (NONE, None) if v is None else (OK, v)


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    if not find_cc():
        pytest.skip("no C compiler (cc): the native code cannot be compiled")
    return Probe(compile_probe(tmp_path_factory.mktemp("fitprobe") / "fitprobe.so"))


# ------------------------------------------------------------------ checks of one call

def check_fit_circle(probe, x, y, start=None, iterations=12, sigma=None, radius_prior=None, expect=None):
    prc, pv = python(fitting.fit_circle, x, y, start=start, iterations=iterations, sigma=sigma,
                     radius_prior=radius_prior)
    crc, cv = probe.fit_circle(x, y, start, iterations, sigma, radius_prior)
    assert crc == prc, f"fit_circle status C {crc} Python {prc}"
    if expect is not None:
        assert prc == expect, f"the case meant to give status {expect} gives {prc}"
    if prc == OK:
        for k, (a, b) in enumerate(zip(cv, pv)):
            assert same(a, b), f"fit_circle output {k}: C {a} Python {b}"
    return prc


def check_fit_segment(probe, x, y, noise=None, expect=None):
    prc, pv = python(fitting.fit_segment, x, y, noise)
    crc, cv = probe.fit_segment(x, y, noise)
    assert crc == prc, f"fit_segment status C {crc} Python {prc}"
    if expect is not None:
        assert prc == expect
    if prc == OK:
        assert same(cv, pv), f"fit_segment: C {cv} Python {pv}"
    return prc


def check_components(probe, x, y, link):
    prc, pv = python(fitting._components, np.asarray(x, dtype=float), np.asarray(y, dtype=float), link)
    crc, labels, count = probe.components(x, y, link)
    assert crc == prc
    if prc == OK:
        assert np.array_equal(labels, pv) and count == (int(pv.max()) + 1 if len(pv) else 0), (labels, pv)


def check_spread(probe, angles):
    rc, v = probe.one("fp_circular_spread", angles)
    assert rc == OK and same(v, fitting._circular_spread(np.asarray(angles, dtype=float)))


def check_sightings(probe, pings, scan_pings):
    rc, v = probe.sightings(pings, scan_pings)
    assert rc == OK and v == fitting._sightings(np.asarray(pings, dtype=float), scan_pings)


def check_fit_cluster(probe, learner, p, ping, expect=None):
    params = (learner.gate, learner.gate_range, learner.link, learner.radius_max, learner.fit_tol)
    prc, pf = python(promotion._fit_cluster, learner, p, ping)
    crc, state = probe.fit_cluster(params, learner._test_slots, p, ping)
    assert crc == prc, f"_fit_cluster status C {crc} Python {prc}"
    if expect is not None:
        assert prc == expect
    if prc == OK:
        assert_feature(state, pf, "_fit_cluster")
    return prc


def check_refit(probe, f: Feature, radius_max):
    s = probe.state(f)
    g = Feature.from_state(f.state())
    prc, pv = python(g.refit, radius_max)
    crc = probe.dll.fp_feature_refit(probe.ptr(s), radius_max)
    assert crc == (prc if prc == RAISE else int(pv)), f"refit: C {crc} Python {prc} {pv}"
    if prc == OK:
        assert_feature(s, g, "refit")


def check_methods(probe, f: Feature, beams):
    beams = np.ascontiguousarray(beams, dtype=float).reshape(-1, 4)
    out, central = np.zeros((len(beams), 5)), np.zeros(len(beams), dtype=np.int32)
    assert probe.dll.fp_feature_eval(probe.ptr(probe.state(f)), len(beams), probe.ptr(beams), probe.ptr(out),
                                     probe.ptr(central, I)) == OK
    for k, (ox, oy, dx, dy) in enumerate(beams):
        t, c = f.ray(ox, oy, dx, dy)
        want = [t, f.distance(ox, oy), *f.signed_distance(ox, oy)]
        assert same(out[k], want) and bool(central[k]) == c, (out[k], want, central[k], c)


# ------------------------------------------------------------------ recording real runs

@contextmanager
def recording(cap: int = 400, every: int = 25):
    """Record the calls of the learning's fits, clustering, features' methods and chart cast made
    while the block runs: {name: [(args, ...)]}, the first ``cap`` calls of each and every
    ``every``-th after them."""
    rec: dict[str, list] = {}
    seen: dict[str, int] = {}
    saved = []

    def keep(name) -> bool:
        k = seen[name] = seen.get(name, 0) + 1
        return k <= cap or k % every == 0

    def patch(owner, name, key, make):
        orig = getattr(owner, name)
        saved.append((owner, name, orig))
        setattr(owner, name, make(orig, key))

    def copy(v):
        return v.copy() if isinstance(v, np.ndarray) else list(v) if isinstance(v, list) else v

    def plain(orig, key):
        def wrapper(*args, **kw):
            if keep(key):
                rec.setdefault(key, []).append((tuple(map(copy, args)), {k: copy(v) for k, v in kw.items()}))
            return orig(*args, **kw)
        return wrapper

    def method(orig, key):
        def wrapper(self, *args, **kw):
            if keep(key):
                rec.setdefault(key, []).append((Feature.from_state(self.state()), args))
            return orig(self, *args, **kw)
        return wrapper

    def init(orig, key):
        def wrapper(self, chart, **params):
            orig(self, chart, **params)
            self._test_slots = chart.to_slots()
            rec.setdefault("learner", []).append(self)
        return wrapper

    def fit_cluster(orig, key):
        def wrapper(learner, p, ping):
            rec.setdefault(key, []).append((learner, p.copy(), ping))
            return orig(learner, p, ping)
        return wrapper

    patch(mapping.MapLearner, "__init__", "init", init)
    patch(promotion, "_fit_cluster", "_fit_cluster", fit_cluster)
    for owner in (promotion, features):
        patch(owner, "fit_circle", "fit_circle", plain)
        patch(owner, "fit_segment", "fit_segment", plain)
        patch(owner, "plausible_circle", "plausible_circle", plain)
    for name in ("_components", "_sightings", "_circular_spread"):
        patch(promotion, name, name, plain)
    for owner in (mapping, promotion):
        patch(owner, "chart_distance", "chart_distance", plain)
    patch(mapping, "chart_ray", "chart_ray", plain)
    for name in ("ray", "distance", "signed_distance", "refit", "support", "overlaps"):
        patch(Feature, name, name, method)
    try:
        yield rec
    finally:
        for owner, name, orig in reversed(saved):
            setattr(owner, name, orig)


def system_params(folder: Path, seed: int) -> dict:
    p = {c: {k: v for k, (_, v) in q.items()} for c, q in ssp.read_system(folder).parameters.items()}
    for c in p.values():
        if "seed" in c:
            c["seed"] = seed
    return p


#: runs with a charted surface taken off the navigator's map (the learner then fits its returns:
#: the harbour's quay y = 0 as wall segments, the pool's walls as clusters that qualify or not)
OFF_CHART = {"harbour-uncharted-quay": ("harbour-uncharted", 1), "pool-unmodeled-learn-walls": ("pool-unmodeled-learn", 1)}


def record_run(case: str, seed: int, tmp_path: Path) -> dict:
    """The recorded calls (:func:`recording`) of a run of the Python learner: a system of
    systems/ (72 s), one of OFF_CHART, or "field", the obstacle field of the seed (120 s)."""
    from auvnav.closed_loop import ClosedLoopChain
    from auvnav.cosim.fieldsystem import write_field
    from auvnav.obstacle_field import generate
    from auvnav.pipeline import NavigationChain

    with recording() as rec:
        if case == "field":
            folder = write_field(generate(seed), tmp_path / f"field{seed}")
            ClosedLoopChain(system_params(folder, seed)).run(120.0)
        else:
            system, slot = OFF_CHART.get(case, (case, None))
            p = system_params(REPO / "systems" / system, seed)
            if slot is not None:
                p["navigator"][f"map[{slot}].kind"] = 0
            NavigationChain(p).run(72.0)
    return rec


RUNS = [("pool-unmodeled-learn", 1), ("harbour-uncharted", 1), ("harbour-uncharted-quay", 1), ("field", 4),
        *(pytest.param(c, s, marks=pytest.mark.slow) for c, s in
          [("pool-unmodeled-learn", 2), ("pool-unmodeled-learn", 3), ("harbour-uncharted", 2),
           ("harbour-uncharted", 5), ("harbour-uncharted-quay", 2), ("harbour-uncharted-quay", 3),
           ("pool-unmodeled-learn-walls", 1), ("pool-unmodeled-learn-walls", 2), ("field", 1), ("field", 8),
           ("field", 10)])]


@pytest.mark.parametrize("case,seed", RUNS)
def test_the_fits_of_a_real_run_are_the_pythons_bit_for_bit(probe, tmp_path, case, seed):
    """Every recorded call of a run made again in C gives the Python's outputs bit for bit; the
    run exercises what the learning does (clusters fitted, features learned and refitted)."""
    rec = record_run(case, seed, tmp_path)
    if case != "pool-unmodeled-learn-walls":          # there no cluster qualifies: the clustering only
        assert len(rec.get("_fit_cluster", [])) >= 1 and len(rec.get("refit", [])) >= 1, sorted(rec)
    if case == "harbour-uncharted-quay":
        assert len(rec.get("fit_segment", [])) >= 5
    learned = 0
    for learner, p, ping in rec.get("_fit_cluster", []):
        learned += check_fit_cluster(probe, learner, p, ping) == OK
    assert learned >= 1 or case == "pool-unmodeled-learn-walls"
    for args, kw in rec.get("fit_circle", []):
        check_fit_circle(probe, *args, **kw)
    for args, kw in rec.get("fit_segment", []):
        check_fit_segment(probe, *args, **kw)
    for args, _ in rec.get("plausible_circle", []):
        assert probe.plausible(*args) == int(features.plausible_circle(*args))
    for args, _ in rec["_components"]:
        check_components(probe, *args)
    for args, _ in rec.get("_sightings", []):
        check_sightings(probe, *args)
    for args, _ in rec.get("_circular_spread", []):
        check_spread(probe, args[0])
    learner = rec["learner"][0]
    beams = np.array([a[1:] for a, _ in rec["chart_ray"]], dtype=float)
    points = np.array([a[1:] for a, _ in rec["chart_distance"]], dtype=float)
    kind, coef = probe.chart(learner._test_slots)
    for q, key in ((beams, "ray"), (np.hstack([points, np.zeros((len(points), 2))]), "distance")):
        ray, dist = np.zeros(len(q)), np.zeros(len(q))
        assert probe.dll.fp_chart_ray(probe.ptr(kind, I), probe.ptr(coef), len(q), probe.ptr(probe.arr(q)),
                                      probe.ptr(ray), probe.ptr(dist)) == 0
        if key == "ray":
            assert same(ray, [features.chart_ray(learner.casters, *b) for b in q])
        assert same(dist, [features.chart_distance(learner.casters, b[0], b[1]) for b in q])
    for f, args in rec.get("refit", []):
        check_refit(probe, f, *args)
    for key in ("ray", "distance", "signed_distance"):
        for f, args in rec.get(key, []):
            check_methods(probe, f, [(args + (1.0, 0.0))[:4]])
    for f, args in rec.get("support", []):
        s, g = probe.state(f), Feature.from_state(f.state())
        g.support(*args)
        assert probe.dll.fp_feature_support(probe.ptr(s), 1, probe.ptr(probe.arr(args))) == OK
        assert_feature(s, g, "support")
    for f, (g, link) in rec.get("overlaps", []):
        assert probe.dll.fp_feature_overlaps(probe.ptr(probe.state(f)), probe.ptr(probe.state(g)), link) == \
            int(f.overlaps(g, link))


# ------------------------------------------------------------------ hostile inputs

NAN, INF = math.nan, math.inf


def _arc(n, cx=3.0, cy=3.0, r=0.25, spread=1.2, noise=0.01, seed=7):
    rng = np.random.default_rng(seed)
    th = rng.uniform(-spread, spread, n)
    return cx + r * np.cos(th) + rng.normal(0, noise, n), cy + r * np.sin(th) + rng.normal(0, noise, n)


def _learner(**params):
    from auvnav.environment import Environment, Line

    chart = Environment([Line(0.0, 1.0, 0.0), Line(1.0, 0.0, -20.0)])
    learner = mapping.MapLearner(chart, **params)
    learner._test_slots = chart.to_slots()
    return learner


def _cluster(x, y, vx, vy, pings):
    n = len(x)
    return np.column_stack([x, y, np.broadcast_to(vx, n), np.broadcast_to(vy, n), np.broadcast_to(pings, n)]).astype(float)


def hostile_sorts(probe):
    """sorted() of lists with NaNs (where < is no order, the permutation is CPython's sort's),
    signed zeros and runs, every length to 700; numpy's pairwise sum over lengths and strides."""
    rng = random.Random(3)
    for trial in range(1500):
        n = rng.randrange(0, 700)
        v = [rng.choice([NAN, 0.0, -0.0, rng.random(), float(rng.randrange(5)), -rng.random()]) for _ in range(n)]
        if trial % 3 == 0:
            v = [a if a == a else rng.random() for a in v]
        elif trial % 3 == 1:
            v = sorted(a if a == a else 0.5 for a in v)[::rng.choice([1, -1])]
            for _ in range(rng.randrange(6)):
                if n:
                    v[rng.randrange(n)] = NAN
        a = np.array(v, dtype=float)
        assert probe.dll.fp_sort(n, probe.ptr(a)) == OK
        assert np.array_equal(a.view(np.uint64), np.array(sorted(v), dtype=float).view(np.uint64)), n
        if n:
            m = np.array(v, dtype=float)
            assert same(probe.dll.fp_median(n, probe.ptr(m.copy())), fitting._median(v))
            assert same(probe.dll.fp_np_median(n, probe.ptr(m.copy())), promotion._np_median(m))
    for n in [*range(0, 300), 1000, 4096, 5001]:
        a = np.random.default_rng(n).standard_normal(n * 3) * 10.0 ** (n % 7 - 3)
        for stride in (1, 3):
            b = a[::stride][:n]
            assert same(probe.dll.fp_np_sum(n, probe.ptr(a), stride), b.sum())
            if n:
                assert same(probe.dll.fp_np_mean(n, probe.ptr(a), stride), b.mean())


def hostile_circles(probe):
    x, y = _arc(60)
    xo, yo = x.copy(), y.copy()
    xo[:5] += 0.3
    sig = np.full(60, 0.02)
    cases = [
        ((x[:3], y[:3]), {}, OK),                                           # 3 points
        (([0.0, 1.0, 2.0], [0.0, 1.0, 2.0]), {}, NONE),                      # collinear: Kasa singular
        (([1.0] * 10, [2.0] * 10), {}, NONE),                                # duplicates
        (([1.0, 2.0], [1.0, 0.0]), {}, NONE),                                # 2 points
        ((xo, yo), {}, OK),                                                  # outliers
        ((xo, yo), {"sigma": sig, "radius_prior": RADIUS_PRIOR}, OK),
        ((x, y), {"start": (3.0, 3.0, 0.25), "iterations": 0}, OK),
        ((x, y), {"start": (1e10, -1e10, 5.0)}, None),
        ((x, y), {"start": (NAN, 3.0, 0.25)}, NONE),
        ((np.r_[x[:20], NAN], np.r_[y[:20], 1.0]), {}, NONE),
        ((np.r_[x[:20], 1.0], np.r_[y[:20], INF]), {}, NONE),
        ((np.r_[x[:20], -INF], np.r_[y[:20], INF]), {"start": (3.0, 3.0, 0.25)}, NONE),
        ((x * 1e150, y * 1e150), {}, None),
        ((x + 1e200, y), {}, None),
        ((x * 1e300, y * 1e300), {}, None),
        ((x * 1e-300, y * 1e-300), {}, None),
        ((x, y), {"sigma": np.r_[sig[:59], 0.0]}, RAISE),                    # 1 / 0.0
        ((x, y), {"sigma": np.r_[sig[:59], 1e-200]}, RAISE),                 # s * s underflows to 0
        ((x, y), {"sigma": np.full(60, INF)}, RAISE),                        # mean prior 0
        ((x, y), {"sigma": np.r_[sig[:59], NAN]}, NONE),
        ((x, y), {"sigma": np.r_[sig[:59], INF]}, None),
        ((x, y), {"radius_prior": (0.3, 0.0)}, RAISE),
        ((x, y), {"radius_prior": (0.3, 1e200)}, RAISE),                     # ** overflows
        ((x, y), {"radius_prior": (0.3, 1e-200)}, RAISE),                    # ** underflows to 0
        ((x, y), {"radius_prior": (NAN, 0.15)}, None),
    ]
    th = np.linspace(0.0, 2.0 * math.pi, 50, endpoint=False)
    cases.append(((2.0 + np.cos(th), -1.0 + np.sin(th)), {}, OK))         # exact: zero residuals
    bx, by = _arc(4096, r=1.0, spread=3.0, noise=0.05, seed=11)
    bx[::50] += 2.0
    cases.append(((bx, by), {"sigma": np.full(4096, 0.05), "radius_prior": RADIUS_PRIOR}, OK))
    for args, kw, expect in cases:
        check_fit_circle(probe, *args, expect=expect, **kw)
    rng = np.random.default_rng(5)
    specials = np.array([NAN, INF, -INF, 0.0, -0.0, 1e308, -1e308, 5e-324, 1e-300, 1e200])
    for trial in range(400):
        n = int(rng.integers(3, 90))
        cx, cy = _arc(n, seed=trial, noise=float(rng.choice([0.0, 0.01, 0.3])))
        for v in (cx, cy):
            k = rng.integers(0, 3)
            v[rng.integers(0, n, k)] = rng.choice(specials, k)
        s = None if trial % 2 else np.abs(rng.normal(0.02, 0.01, n)) + 1e-3
        start = None if trial % 3 else (3.0, 3.0, float(rng.choice([0.25, -0.25, 0.0, 1e-13])))
        check_fit_circle(probe, cx, cy, start=start, sigma=s, radius_prior=RADIUS_PRIOR if trial % 4 else None)


def hostile_segments(probe):
    t = np.linspace(0.0, 4.0, 41)
    x, y = 1.0 + t * 0.6, 2.0 + t * 0.8
    noisy = y + np.random.default_rng(2).normal(0, 0.02, 41)
    for args, expect in [((x, y), OK), ((x, noisy, np.full(41, 0.02)), OK), (([1.0, 2.0], [3.0, 3.0]), OK),
                         (([1.0], [1.0]), NONE), (([1.0] * 5, [2.0] * 5), NONE), ((np.full(9, 2.0), t[:9]), OK),
                         ((x, noisy, np.r_[np.full(40, 0.02), 0.0]), RAISE), ((x * 1e200, y * 1e200), OK),
                         (([0.0, 1e154, 2e154, 3e154], [0.0] * 4), RAISE),     # (t - tm) ** 2 overflows
                         ((np.r_[x, NAN], np.r_[y, 1.0]), None), ((np.r_[x, INF], np.r_[y, 1.0]), None),
                         ((x * 1e-310, y * 1e-310), None), ((x, noisy, np.r_[np.full(40, 0.02), NAN]), OK),
                         ((x + 1e16, y), None)]:
        check_fit_segment(probe, *args, expect=expect)


def hostile_clustering(probe):
    rng = np.random.default_rng(9)
    for n, link in [(1, 0.5), (2, 0.5), (40, 0.5), (300, 0.3), (300, INF), (50, 0.0)]:
        x, y = rng.uniform(0, 10, n), rng.uniform(0, 10, n)
        check_components(probe, x, y, link)
    chain = np.arange(30) * 0.5
    check_components(probe, chain[::-1], np.zeros(30), 0.5)               # distance == link: linked
    check_components(probe, np.r_[chain, chain], np.r_[np.zeros(30), np.ones(30)], 0.5)
    check_components(probe, [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], 0.5)
    for bad in (NAN, INF):
        check_components(probe, [1.0, bad, 2.0], [0.0, 0.0, 0.0], 0.5)    # IndexError in numpy
        check_components(probe, [1.0, bad, 1.2], [0.0, 0.0, 0.0], INF)
    check_components(probe, [1.0, 1.2], [0.0, 0.0], NAN)
    check_components(probe, [1e200, -1e200, 1e200], [0.0, 0.0, 1e-100], 0.5)
    rows = _cluster(rng.uniform(0, 5, 60), rng.uniform(0, 5, 60), 1.0, 2.0, rng.integers(0, 2000, 60))
    labels, count = np.zeros(60, dtype=np.int32), ctypes.c_int()
    assert probe.dll.fp_components(60, probe.ptr(rows), probe.ptr(rows[:, 1:]), 5, 0.5, probe.ptr(labels, I),
                                   ctypes.byref(count)) == OK      # rows of the evidence buffer: stride 5
    assert np.array_equal(labels, fitting._components(rows[:, 0], rows[:, 1], 0.5)) and count.value == labels.max() + 1
    assert probe.dll.fp_sightings(60, probe.ptr(rows[:, 4:]), 5, 400, ctypes.byref(count)) == OK
    assert count.value == fitting._sightings(rows[:, 4], 400)
    for pings, scan in [([5.0, 1.0, 900.0, 300.0], 400), ([0.0], 400), ([3.0, NAN, 1.0, 500.0], 400),
                        ([1.0, 2.0, 3.0], 1), ([0.0, 2.0, 4.0], 3), ([-0.0, 0.0, 1e300, INF], 400)]:
        check_sightings(probe, pings, scan)
    for angles in ([], [1.0], [0.0, -0.0], [NAN, 1.0], [INF, 1.0], [-3.0, 3.0, 10.0, -1e-17], [1e300, -1e300],
                   list(np.linspace(-7.0, 7.0, 333)), [6.283185307179586, 0.0]):
        check_spread(probe, angles)


def hostile_features(probe):
    x, y = _arc(500, r=0.3, spread=2.5, noise=0.02)
    ranges = np.linspace(2.0, 8.0, 500)
    f = Feature(3, (3.0, 3.0, 0.3, 0.0), 0.05, x, y, ranges, 0.0233, 10, 400)
    s = np.zeros(probe.size)
    params = probe.arr((3.0, 3.0, 0.3, 0.0))
    assert probe.dll.fp_feature_new(3, probe.ptr(params), 0.05, 500, probe.ptr(probe.arr(x)), probe.ptr(probe.arr(y)),
                                    probe.ptr(probe.arr(ranges)), 0.0233, 10, 400, probe.ptr(s)) == OK
    assert_feature(s, f, "Feature() keeps the last 160 of 500")
    pts = np.column_stack(_arc(333, r=0.3, seed=4) + (np.full(333, 3.0),))
    assert probe.dll.fp_feature_support(probe.ptr(s), 333, probe.ptr(probe.arr(pts))) == OK
    for p in pts:
        f.support(*p)
    assert_feature(s, f, "support past a full buffer (the ring)")
    check_refit(probe, f, 1.5)
    check_refit(probe, f, 0.1)                                  # not plausible: keeps its values
    seg = Feature(2, (0.0, 0.0, 4.0, 3.0), 0.01, np.linspace(0, 4, 50), np.linspace(0, 3, 50), np.full(50, 3.0),
                  0.02, 1, 2)
    check_refit(probe, seg, 1.5)
    dup = Feature.from_state(seg.state())
    dup.px, dup.py = [1.0] * 50, [1.0] * 50
    check_refit(probe, dup, 1.5)                                # fit None: keeps its values
    tiny = Feature.from_state(seg.state())
    tiny.px, tiny.py, tiny.pr = [1.0, 1.0 + 1e-300, 1.0], [1.0, 1.0, 1.0 + 5e-324], [3.0] * 3
    check_refit(probe, tiny, 1.5)
    with pytest.raises(ZeroDivisionError):
        Feature(2, (1.0, 1.0, 1.0, 1.0), 0.0, [1.0], [1.0], [1.0], 0.02, 1, 2)
    z = np.zeros(probe.size)
    one = probe.arr([1.0])
    assert probe.dll.fp_feature_new(2, probe.ptr(probe.arr((1.0, 1.0, 1.0, 1.0))), 0.0, 1, probe.ptr(one),
                                    probe.ptr(one), probe.ptr(one), 0.02, 1, 2, probe.ptr(z)) == RAISE
    rng = np.random.default_rng(1)
    beams = np.column_stack([rng.uniform(-2, 8, 300), rng.uniform(-2, 8, 300), *(lambda a: (np.cos(a), np.sin(a)))(
        rng.uniform(0, 2 * math.pi, 300))])
    beams = np.vstack([beams, [[3.0, 3.0, 1.0, 0.0], [NAN, 1.0, 0.0, 1.0], [INF, 0.0, -1.0, 0.0], [3.0, 3.0, 0.0, 0.0],
                               [3.3, 3.0, 1.0, 0.0], [2.0, 1.5, 0.8, 0.6]]])
    for g in (f, seg):
        check_methods(probe, g, beams)
    other = Feature(3, (3.4, 3.0, 0.2, 0.0), 0.05, x[:10], y[:10], ranges[:10], 0.02, 1, 2)
    wall = Feature(2, (4.0, 3.1, 8.0, 6.1), 0.01, [0.0, 1.0], [0.0, 1.0], [1.0, 1.0], 0.02, 1, 2)
    far = Feature(2, (0.0, 9.0, 4.0, 6.0), 0.01, [0.0, 1.0], [0.0, 1.0], [1.0, 1.0], 0.02, 1, 2)
    for a, b in [(f, other), (other, f), (f, seg), (seg, wall), (wall, seg), (seg, far), (seg, seg)]:
        for link in (0.0, 0.5, 2.0):
            assert probe.dll.fp_feature_overlaps(probe.ptr(probe.state(a)), probe.ptr(probe.state(b)), link) == \
                int(a.overlaps(b, link))
    kind, v, count = ctypes.c_int(), np.zeros(5), ctypes.c_longlong()
    for g in (f, seg):
        probe.dll.fp_feature_slots(probe.ptr(probe.state(g)), ctypes.byref(kind), probe.ptr(v), ctypes.byref(count))
        assert (kind.value, *v, count.value) == g.slots() and same(v, g.slots()[1:6])
    for r, noise in [([1.0, 5.0, 0.0, NAN, INF], 0.0233), ([1e200], 0.5), ([3.0], 1e300), ([-2.0, 1e-170], 0.02)]:
        prc, pv = python(features.point_sigma, r, noise)
        crc, cv = probe.point_sigma(r, noise)
        assert crc == prc and (prc == RAISE or same(cv, pv))
    for cov in ([[1e-4, 2e-5, 0], [2e-5, 3e-4, 0], [0, 0, 1]], [[NAN, 0, 0], [0, 1, 0], [0, 0, 1]],
                [[-1.0, 0, 0], [0, -2.0, 0], [0, 0, 1]], [[1.0, 0.5, 0], [-0.5, 1.0, 0], [0, 0, 0]],
                [[INF, 1.0, 0], [1.0, INF, 0], [0, 0, 0]]):
        assert same(probe.dll.fp_centre_sigma(probe.ptr(probe.arr(cov))), features._centre_sigma(np.array(cov)))
    assert same(probe.dll.fp_arc_min(), features.ARC_MIN)
    for args in [(3.0, 3.0, 0.3, 0.05, 1.5), (3.0, 3.0, 0.3, 0.3, 1.5), (3.0, 3.0, 2.0, 0.05, 1.5),
                 (3.0, 3.0, 0.3, NAN, 1.5), (NAN, 3.0, 0.3, 0.05, 1.5), (10.0, 3.0, 0.3, 0.05, 1.5),
                 (3.0, 3.0, 0.0, 0.05, 1.5), (3.3, 3.0, 0.3, 0.05, 1.5)]:
        assert probe.plausible(x[:40], y[:40], *args) == int(features.plausible_circle(x[:40], y[:40], *args))


def hostile_clusters(probe):
    learner = _learner()
    x, y = _arc(40, cx=5.0, cy=10.0, r=0.25, spread=1.0, noise=0.01)
    viewpoint = (2.0, 10.0)
    pings = np.arange(40) * 3.0 + 800.0
    th = np.linspace(-0.6, 0.6, 40)             # an arc seen from inside its circle: beyond <= 0
    inside = _cluster(5.0 + 1.2 * np.cos(th), 10.0 + 1.2 * np.sin(th), 5.0, 10.0, pings)
    t = np.linspace(0.0, 6.0, 60)
    wall = _cluster(4.0 + t, 8.0 + 0.5 * t + np.random.default_rng(3).normal(0, 0.01, 60), 6.0, 14.0, 800.0)
    short = _cluster(4.0 + t[:10] * 0.1, 8.0 + t[:10] * 0.05, 6.0, 14.0, 800.0)
    quay = _cluster(4.0 + t, 0.1 + 0.001 * t, 6.0, 5.0, 800.0)     # on the charted y = 0
    cases = [(_cluster(x, y, *viewpoint, pings), OK), (inside, None), (wall, OK), (short, NONE), (quay, NONE),
             (_cluster([5.0] * 12, [10.0] * 12, *viewpoint, 900.0), NONE),
             (_cluster(x, y, *viewpoint, np.r_[pings[:39], NAN]), RAISE),
             (_cluster(x, y, *viewpoint, np.r_[pings[:39], -INF]), RAISE),
             (_cluster(np.r_[x[:39], NAN], y, *viewpoint, pings), None),
             (_cluster(x, y, x[0], y[0], pings), None),             # a point at its viewpoint: range 0
             (_cluster(x * 1e200, y * 1e200, *viewpoint, pings), None)]
    for p, expect in cases:
        check_fit_cluster(probe, learner, p, 1234, expect=expect)
    for tol in (0.1, 100.0):
        check_fit_cluster(probe, _learner(fit_tol=tol, radius_max=0.2), cases[0][0], 1234)
    p = cases[0][0]
    ranges = np.hypot(p[:, 0] - p[:, 2], p[:, 1] - p[:, 3])
    for sig in (np.array(features.point_sigma(ranges, 0.0233)), np.full(40, INF)):
        out = np.zeros(4)
        prc, pv = python(promotion._beam_centre, p, ranges, sig)
        crc = probe.dll.fp_beam_centre(40, probe.ptr(p), probe.ptr(ranges), probe.ptr(probe.arr(sig)), probe.ptr(out))
        assert crc == prc and (prc == RAISE or same(out, pv))


def hostile_chart(probe):
    """_chart_casters, chart_ray and chart_distance of a chart with every kind (a rectangle's four
    walls, a line, a segment, a circle) from inside, outside, on the surfaces, along them, from
    NaN and infinite points and along zero and NaN directions."""
    from auvnav.environment import Environment

    slots = [(4, 0.0, 0.0, 12.0, 12.0), (1, 1.0, 1.0, -30.0, 0.0), (2, 2.0, 2.0, 5.0, 6.0), (3, 9.0, 3.0, 0.25, 0.0),
             (0, 0.0, 0.0, 0.0, 0.0), (1, 0.0, 1e-300, 5.0, 0.0), (0, 0.0, 0.0, 0.0, 0.0), (0, 0.0, 0.0, 0.0, 0.0)]
    casters = features._chart_casters(Environment.from_slots(slots, "map"))
    kind, coef = probe.chart(slots)
    kinds, v = ctypes.create_string_buffer(32), np.zeros((32, 5))
    n = probe.dll.fp_chart_casters(probe.ptr(kind, I), probe.ptr(coef), kinds, probe.ptr(v))
    assert n == len(casters) == 8
    for k, c in enumerate(casters):
        assert kinds.raw[k:k + 1].decode() == c[0] and same(v[k, :len(c) - 1], c[1:])
    rng = np.random.default_rng(8)
    a = rng.uniform(0, 2 * math.pi, 400)
    beams = np.column_stack([rng.uniform(-5, 40, 400), rng.uniform(-5, 40, 400), np.cos(a), np.sin(a)])
    edge = [[6.0, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0], [2.0, 2.0, 0.6, 0.8], [3.5, 4.0, 0.6, 0.8], [9.0, 3.25, 1.0, 0.0],
            [NAN, 1.0, 1.0, 0.0], [INF, 1.0, -1.0, 0.0], [1.0, -INF, 0.0, 1.0], [5.0, 5.0, 0.0, 0.0],
            [5.0, 5.0, NAN, 1.0], [1e308, 1e308, -1.0, 0.0], [15.0, 15.0, 0.0, -1.0], [8.0, 3.0, 1.0, 0.0]]
    beams = np.vstack([beams, edge])
    ray, dist = np.zeros(len(beams)), np.zeros(len(beams))
    assert probe.dll.fp_chart_ray(probe.ptr(kind, I), probe.ptr(coef), len(beams), probe.ptr(beams), probe.ptr(ray),
                                  probe.ptr(dist)) == 0
    assert same(ray, [features.chart_ray(casters, *b) for b in beams])
    assert same(dist, [features.chart_distance(casters, b[0], b[1]) for b in beams])


HOSTILE = (hostile_sorts, hostile_circles, hostile_segments, hostile_clustering, hostile_features, hostile_clusters,
           hostile_chart)


@pytest.mark.parametrize("check", HOSTILE, ids=lambda f: f.__name__)
def test_hostile_inputs_give_the_pythons_outputs_bit_for_bit(probe, check):
    check(probe)


# ------------------------------------------------------------------ sanitizers

CHILD = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import test_native_fitting as t
probe = t.Probe(Path(sys.argv[2]))
for check in t.HOSTILE:
    check(probe)
for case, seed in (("harbour-uncharted-quay", 1), ("field", 4)):
    t.test_the_fits_of_a_real_run_are_the_pythons_bit_for_bit(probe, Path(sys.argv[3]), case, seed)
print("checked")
"""


@pytest.mark.slow
def test_the_fits_under_address_and_undefined_behaviour_sanitizers(tmp_path):
    """The hostile inputs and two real runs' calls again, the probe built with
    -fsanitize=address,undefined,float-cast-overflow (no recovery): no memory error, no undefined
    behaviour (a float cast out of range included), and still the Python's outputs bit for bit."""
    if not find_cc():
        pytest.skip("no C compiler (cc)")
    try:
        lib = compile_probe(tmp_path / "fitprobe-asan.so", SANITIZE)
    except subprocess.CalledProcessError:
        pytest.skip("the C compiler cannot build with -fsanitize=address,undefined (libasan/libubsan missing)")
    runtime = subprocess.run([*cc_command(), "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip()
    if not os.path.isabs(runtime):
        pytest.skip("libasan.so not found for LD_PRELOAD")
    env = {**os.environ, "LD_PRELOAD": runtime, "ASAN_OPTIONS": "detect_leaks=0:exitcode=23",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=24", "PYTHONWARNINGS": "ignore"}
    r = subprocess.run([sys.executable, "-c", CHILD, str(REPO / "tests"), str(lib), str(tmp_path)], env=env,
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0 and r.stdout.strip().endswith("checked"), (r.returncode, r.stdout[-2000:], r.stderr[-4000:])


# ------------------------------------------------------------------ the headers in the FMU's sources

def test_the_navigator_fmu_stages_its_headers_and_builds_with_the_one_cc_line(fmu_dir, tmp_path):
    """fmus/Navigator/native/*.h go into the FMU's sources/ beside navigator.c, the digest (so the
    GUID) covers them, and a navigator.c that includes them builds with the sources' one `cc ...
    fmu.c` line, without a warning; a header named like a shared or generated source is refused."""
    import shutil
    import zipfile

    from auvnav.cosim.native import NativeBuildError, build_native_fmus, stage_sources
    from auvnav.cosim.paths import FMUS_DIR

    src = tmp_path / "fmus"
    shutil.copytree(FMUS_DIR, src, ignore=shutil.ignore_patterns("*.png", "*.csv"))
    nav = src / "Navigator" / "native" / "navigator.c"
    nav.write_text(nav.read_text() + '\n#include "learn_fitting.h"\n#include "learn_features.h"\n'
                   '#include "learn_cluster.h"\n')
    headers = sorted(p.name for p in (FMUS_DIR / "Navigator" / "native").glob("*.h"))
    assert headers == ["learn_cluster.h", "learn_features.h", "learn_fitting.h", "learn_pyops.h", "learner.h"]
    with zipfile.ZipFile(fmu_dir / "Navigator.fmu") as z:
        xml = z.read("modelDescription.xml")
    staged = stage_sources("Navigator", xml, tmp_path / "sources", 2, src)
    for h in headers:
        assert h in staged["files"]
        assert (tmp_path / "sources" / h).read_bytes() == (FMUS_DIR / "Navigator" / "native" / h).read_bytes()
    unity = (tmp_path / "sources" / "fmu.c").read_text()
    line = next(w.strip() for w in unity.splitlines() if w.strip().startswith("cc "))
    subprocess.run(line.split(), cwd=tmp_path / "sources", check=True, capture_output=True, text=True)
    assert (tmp_path / "sources" / "Navigator.so").is_file()
    built = build_native_fmus(fmu_dir, 2, ["Navigator"], out_dir=tmp_path / "out", python_dir=fmu_dir, fmus_dir=src)
    info = __import__("json").loads((tmp_path / "out" / ".auvnav-native.json").read_text())
    assert info["fmus"]["Navigator"]["warnings"] == ""
    with zipfile.ZipFile(built["Navigator"]) as z:
        assert {f"sources/{h}" for h in headers} <= set(z.namelist())
    h = src / "Navigator" / "native" / "learn_fitting.h"
    h.write_text(h.read_text() + "/* a changed header */\n")
    again = stage_sources("Navigator", xml, tmp_path / "again", 2, src)
    assert again["guid"] != staged["guid"] and again["digest"] != staged["digest"]
    (src / "Navigator" / "native" / "model_vars.h").write_text("/* in the way */\n")
    with pytest.raises(NativeBuildError, match=r"Navigator: fmus/Navigator/native/model_vars.h has the name of a "
                                                r"shared or generated source; rename it"):
        stage_sources("Navigator", xml, tmp_path / "refused", 2, src)


def test_a_component_header_named_like_a_c_library_header_is_refused(cli, tmp_path, monkeypatch):
    """A header beside a component goes into sources/, which the build puts first on the include
    path: one named features.h would replace glibc's <features.h> in every C library header (the
    build failed in /usr/include). `auvnav build --native` names it before building anything."""
    import shutil

    from auvnav.cosim import native
    from auvnav.cosim.paths import FMUS_DIR

    from reliability import check_row

    if not find_cc():
        pytest.skip("no C compiler (cc)")
    src = tmp_path / "fmus"
    shutil.copytree(FMUS_DIR, src, ignore=shutil.ignore_patterns("*.png", "*.csv"))
    (src / "Navigator" / "native" / "features.h").write_text("/* the learned features */\n")
    monkeypatch.setattr(native, "FMUS_DIR", src)
    r = cli("build", "--native", "--out", tmp_path / "b")
    check_row("36.1", r.returncode, r.stderr, r.stdout)
    assert not (tmp_path / "b").exists()
    (src / "Navigator" / "native" / "features.h").rename(src / "Navigator" / "native" / "auvnav_native.h")
    with pytest.raises(native.NativeBuildError, match="auvnav_native.h has the name of a shared or generated source"):
        native.component_headers("Navigator", src)


def test_random_clusters_and_refits_give_the_pythons_features_bit_for_bit(probe):
    """150 synthetic clusters (arcs of cylinders seen from outside and from inside, walls, blobs,
    outliers, sizes 3 to 300) through _fit_cluster, and every learned feature refitted after more
    support: the same features, Nones and refits as the Python's, and every outcome among them
    (circles, beam-centred circles, segments, None)."""
    rng = np.random.default_rng(2024)
    learner = _learner()
    outcomes = {"circle": 0, "segment": 0, "none": 0, "beam": 0}
    for trial in range(150):
        n = int(rng.choice([3, 8, 20, 40, 90, 300]))
        kind = trial % 4
        cx, cy, r = rng.uniform(3, 15), rng.uniform(3, 15), rng.uniform(0.1, 2.0)
        vx, vy = cx + rng.uniform(-6, 6), cy + rng.uniform(-6, 6)
        if kind == 0:                   # an arc facing the viewpoint
            a0 = math.atan2(vy - cy, vx - cx)
            th = a0 + rng.uniform(-1.0, 1.0, n)
            x, y = cx + r * np.cos(th), cy + r * np.sin(th)
        elif kind == 1:                 # seen from inside its circle
            vx, vy = cx, cy
            th = rng.uniform(0, 1.5, n)
            x, y = cx + r * np.cos(th), cy + r * np.sin(th)
        elif kind == 2:                 # a wall
            t = rng.uniform(0, rng.uniform(0.5, 8.0), n)
            ang = rng.uniform(0, math.pi)
            x, y = cx + t * math.cos(ang), cy + t * math.sin(ang)
        else:                           # a blob
            x, y = cx + rng.normal(0, 0.1, n), cy + rng.normal(0, 0.1, n)
        noise = float(rng.choice([0.0, 0.005, 0.03, 0.2]))
        x, y = x + rng.normal(0, noise, n), y + rng.normal(0, noise, n)
        if trial % 7 == 0:
            x[rng.integers(0, n, 2)] += 1.0
        p = _cluster(x, y, vx, vy, rng.integers(100, 5000, n))
        status, pf = python(promotion._fit_cluster, learner, p, 6000)
        check_fit_cluster(probe, learner, p, 6000)
        if status != OK:
            outcomes["none"] += 1
            continue
        outcomes["circle" if pf.kind == 3 else "segment"] += 1
        outcomes["beam"] += pf.kind == 3 and pf.c == RADIUS_PRIOR[0] and kind == 1
        th = rng.uniform(0, 2 * math.pi, 200)
        for k in range(200):
            if pf.kind == 3:
                pf.support(pf.a + pf.c * math.cos(th[k]) + rng.normal(0, 0.02), pf.b + pf.c * math.sin(th[k]), 3.0)
            else:
                u = rng.uniform()
                pf.support(pf.a + u * (pf.c - pf.a), pf.b + u * (pf.d - pf.b) + rng.normal(0, 0.02), 3.0)
            if k % 40 == 39:
                check_refit(probe, pf, learner.radius_max)
                pf.refit(learner.radius_max)
    assert all(v >= 3 for v in outcomes.values()), outcomes
