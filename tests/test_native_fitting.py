"""The map learning's fits in C (fmus/Navigator/native/learn_fitting.h, learn_features.h,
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
        s[:14] = (f.kind, f.a, f.b, f.c, f.d, f.sigma, len(f.px), f.noise, f.count, f.misses, f.miss_first, f.fresh,
                  f.first_ping, f.learned_ping)
        for k, v in enumerate((f.px, f.py, f.pr)):
            s[14 + k * FEATURE_POINTS:14 + k * FEATURE_POINTS + len(v)] = v
        return s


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
    pts = [s[14 + k * FEATURE_POINTS:14 + k * FEATURE_POINTS + n] for k in range(3)]
    return [s[:14], *pts, s[-5:] if s[0] == 2 else np.zeros(5)]


def python_values(f: Feature) -> list:
    head = np.array([f.kind, f.a, f.b, f.c, f.d, f.sigma, len(f.px), f.noise, f.count, f.misses, f.miss_first, f.fresh,
                     f.first_ping, f.learned_ping], dtype=float)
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
