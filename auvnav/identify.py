"""Parameter identification of the vehicle model (Appendix A, Eq. A.2-A.5, PARAMEST.m).

Each channel is a first-order ARX model ``y[t] = -a y[t-1] + b u[t-1]`` (speed: y = v, u = rpm;
heading rate: y = r, u = rudder), fitted by recursive least squares (Eq. A.5) from theta = 0,
P0 = 1000 I, no forgetting, exactly as PARAMEST.m::

    phi = [-y[t-1], u[t-1]]
    K   = P phi / (1 + phi' P phi)
    P   = P - P phi phi' P / (1 + phi' P phi)
    theta = theta + K (y[t] - phi' theta)

Conversion to continuous time (d2c with a zero-order hold, first order): the discrete model is the
exact ZOH step of ``y' = -a_c y + b_c u`` when

    a_d = -a = exp(-a_c Ts)         b_d = b = b_c (1 - exp(-a_c Ts)) / a_c

so ``a_c = -ln(a_d) / Ts`` and ``b_c = b_d a_c / (1 - a_d)`` (``b_d / Ts`` in the limit a_d -> 1,
an integrator). This needs 0 < a_d <= 1 (a stable, non-oscillating first-order pole); anything
else is a ValueError naming the channel.

Alignment with our results (auvnav.vehicle): row t of a run holds the state at t and the input
*applied over the last step* (t-1, t] (``rpm_applied``, ``rudder_applied``), which is PARAMEST.m's
u(t-1). So the regression pairs y[t] with (y[t-1], u_applied[t]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

P0 = 1000.0


@dataclass(frozen=True)
class ArxFit:
    """A fitted first-order channel: discrete (a, b) of y[t] = -a y[t-1] + b u[t-1], the
    continuous (a_c, b_c) of y' = -a_c y + b_c u, the sample time and the number of updates."""

    a: float
    b: float
    a_c: float
    b_c: float
    ts: float
    samples: int
    history: tuple = ()      # (a, b) after each update (Fig. A.2's parameter trajectories)
    condition: float = 1.0   # of the regressors' normalized information matrix (:func:`excitation`)

    @property
    def excited(self) -> bool:
        """Whether the run excited the channel enough to identify it (:data:`EXCITATION_LIMIT`)."""
        return self.condition <= EXCITATION_LIMIT


#: largest condition number of the normalized information matrix at which a channel counts as
#: excited. Measured: the pool's speed channel (constant rpm at nearly the steady speed: the
#: regressors almost proportional) 2.8e9, where RLS reports a1 = 338 (true 0.5084); the same run
#: from rest 292, its heading channel (rudder steps) 124.
EXCITATION_LIMIT = 1e6


def excitation(y, u_prev) -> float:
    """The condition number of the RLS regressors phi = [-y[t-1], u_prev[t]] (t = 1..n-1): of
    sum phi phi', each regressor scaled to unit norm first (so units do not count), i.e. of
    [[1, c], [c, 1]] with c their cosine: (1 + |c|) / (1 - |c|); inf when they are proportional
    or one is all zero. Large means the data cannot tell a from b: the input did not excite it."""
    p0 = [-float(v) for v in y[:-1]]
    p1 = [float(v) for v in u_prev[1:]]
    r00 = math.fsum(v * v for v in p0)
    r11 = math.fsum(v * v for v in p1)
    if r00 == 0.0 or r11 == 0.0:
        return math.inf
    c = abs(math.fsum(a * b for a, b in zip(p0, p1))) / math.sqrt(r00 * r11)
    return math.inf if c >= 1.0 else (1.0 + c) / (1.0 - c)


def rls_arx1(y, u_prev, p0: float = P0, keep_history: bool = False):
    """RLS fit of y[t] = -a y[t-1] + b u_prev[t] over t = 1..n-1 (u_prev[t] is the input held over
    (t-1, t]). Returns (a, b, updates, history)."""
    n = len(y)
    if len(u_prev) != n:
        raise ValueError(f"output and input differ in length ({n}, {len(u_prev)})")
    if n < 3:
        raise ValueError(f"need at least 3 samples, got {n}")
    th0 = th1 = 0.0
    p00, p01, p11 = p0, 0.0, p0       # symmetric P
    history = []
    for t in range(1, n):
        f0 = -float(y[t - 1])
        f1 = float(u_prev[t])
        pf0 = p00 * f0 + p01 * f1          # P phi
        pf1 = p01 * f0 + p11 * f1
        den = 1.0 + f0 * pf0 + f1 * pf1
        k0, k1 = pf0 / den, pf1 / den
        err = float(y[t]) - (f0 * th0 + f1 * th1)
        th0 += k0 * err
        th1 += k1 * err
        p00 -= k0 * pf0
        p01 -= k0 * pf1
        p11 -= k1 * pf1
        if keep_history:
            history.append((th0, th1))
    return th0, th1, n - 1, tuple(history)


def d2c_first_order(a: float, b: float, ts: float, channel: str = "channel") -> tuple[float, float]:
    """(a_c, b_c) of y' = -a_c y + b_c u from the ARX y[t] = -a y[t-1] + b u[t-1] (ZOH)."""
    if not (ts > 0.0 and math.isfinite(ts)):
        raise ValueError(f"{channel}: sample time must be > 0, got {ts!r}")
    ad = -a
    if not (0.0 < ad <= 1.0):
        raise ValueError(f"{channel}: the fitted discrete pole -a = {ad:.6g} is not in (0, 1]: no "
                         f"first-order continuous model (is the input varied enough, the column right?)")
    if ad == 1.0:
        return 0.0, b / ts
    ac = -math.log(ad) / ts
    return ac, b * ac / (1.0 - ad)


def fit_channel(y, u_prev, ts: float, channel: str = "channel", keep_history: bool = False) -> ArxFit:
    """The RLS fit of one channel; a channel the data did not excite (:func:`excitation` past
    :data:`EXCITATION_LIMIT`) gets NaN continuous parameters instead of numbers that mean nothing."""
    a, b, n, hist = rls_arx1(y, u_prev, keep_history=keep_history)
    cond = excitation(y, u_prev)
    if cond > EXCITATION_LIMIT:
        return ArxFit(a, b, math.nan, math.nan, ts, n, hist, cond)
    ac, bc = d2c_first_order(a, b, ts, channel)
    return ArxFit(a, b, ac, bc, ts, n, hist, cond)


def sample_time(t) -> float:
    """The (uniform) sample time of a time column; ValueError when it is not uniform."""
    if len(t) < 2:
        raise ValueError("need at least 2 time samples")
    d = [b - a for a, b in zip(t, t[1:])]
    ts = sorted(d)[len(d) // 2]
    if not ts > 0.0 or max(abs(x - ts) for x in d) > 1e-6 * max(ts, 1.0):
        raise ValueError(f"the time column is not uniformly sampled (steps from {min(d):g} to {max(d):g} s)")
    return ts


def identify_vehicle(t, v, rpm_applied, r, rudder_applied, keep_history: bool = False) -> dict[str, ArxFit]:
    """PARAMEST.m on a run: {"speed": fit of (a1, b1), "heading_rate": fit of (a2, b2)}."""
    ts = sample_time(list(t))
    return {"speed": fit_channel(v, rpm_applied, ts, "speed channel (v against rpm)", keep_history),
            "heading_rate": fit_channel(r, rudder_applied, ts, "heading-rate channel (r against rudder)",
                                        keep_history)}
