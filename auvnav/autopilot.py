"""The autopilot: a sliding-mode heading controller on rudder and a speed loop on rpm.

Heading, after Healey and Lienard 1993 ("Multivariable sliding mode control for autonomous
diving and steering of unmanned underwater vehicles", IEEE J. Oceanic Eng. 18(3)), on the
thesis's heading channel (Eq. 2.3, theta' = r, r' = -a2 r + b2 delta), with the heading error
e = ssa(heading - psi_cmd) (their theta~, see docs/symbols.md) and r~ = r - r_d::

    sigma = r~ + lambda e
    delta = (a2 r - lambda r~ + r_d' - eta tanh(sigma / phi)) / b2,   |delta| <= rudder_limit

r is the output of a copy of the rate channel driven by the rudder commanded (the vehicle has no
rate sensor). Speed: a PI loop around the steady-state rpm of Eq. 2.3,
rpm = (a1 v_d / b1) (1 + (kp (v_d - v_m) + ki int(v_d - v_m) dt) / v_d), in [0, rpm_max].
The derivation: fmus/Guidance/README.md. Units: deg, deg/s, deg/s^2, ft/s, rpm.
"""

from __future__ import annotations

import math

from .angles import ssa


class SlidingModeHeading:
    """Heading autopilot with its rate observer; ``rate`` is the estimated r [deg/s]."""

    def __init__(self, a2: float, b2: float, lam: float, eta: float, phi: float, rudder_limit: float,
                 r0: float = 0.0):
        for name, value in (("a2", a2), ("sm_lambda", lam), ("sm_eta", eta), ("sm_phi", phi),
                            ("rudder_limit", rudder_limit)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if not (math.isfinite(b2) and b2 != 0.0):
            raise ValueError(f"b2 must be finite and non-zero (the rudder must turn the vehicle), got {b2!r}")
        self.a2, self.b2 = float(a2), float(b2)
        self.lam, self.eta, self.phi = float(lam), float(eta), float(phi)
        self.limit = float(rudder_limit)
        self.rate = float(r0)
        self.sigma = 0.0
        self._h = None
        self._coef = (1.0, 0.0)

    def command(self, heading: float, psi_cmd: float, rate_d: float = 0.0, rate_dot: float = 0.0) -> float:
        """Rudder [deg] for the measured heading, the commanded heading psi_cmd [deg], the
        desired rate r_d [deg/s] and its derivative r_d' [deg/s^2] (fed forward)."""
        err = ssa(heading - psi_cmd)
        r_err = self.rate - rate_d
        sigma = r_err + self.lam * err
        self.sigma = sigma
        u = self.a2 * self.rate - self.lam * r_err
        if rate_dot != 0.0:
            u += rate_dot
        delta = (u - self.eta * math.tanh(sigma / self.phi)) / self.b2
        return min(max(delta, -self.limit), self.limit)

    @property
    def reaching_rudder(self) -> float:
        """The most rudder [deg] the law holds off a planned turn (r_d = 0, the reaching term at
        its bound eta): the steady turn of the rate channel (Eq. 2.3) where
        b2 delta = (a2 - lambda) r - eta, r = b2 delta / a2, i.e. |delta| = a2 eta / (lambda |b2|)."""
        return self.a2 * self.eta / (self.lam * abs(self.b2))

    def propagate(self, h: float, rudder: float) -> None:
        """Advance the rate observer by h [s] with ``rudder`` held (zero-order hold, exact)."""
        if h != self._h:
            e = math.exp(-self.a2 * h)
            self._coef = (e, -math.expm1(-self.a2 * h) / self.a2)
            self._h = h
        e, g = self._coef
        self.rate = e * self.rate + g * self.b2 * rudder


class TurnEntry:
    """The desired rate of a path's turns entered along the rate channel's response (Eq. 2.3).

    A turn planned with ``turn_rudder`` has the path rate r_p = b2 turn_rudder / a2; a rudder step
    of turn_rudder gives r(t) = r_p (1 - exp(-a2 t)), the heading lagging the arc by r_p / a2.
    Started one time constant 1 / a2 (L = v / a2 ft) before the turn, the response flies onto
    the arc (to second order in the lag). So the desired rate r_d is the rate channel's
    response to the path rate L ahead, r_ahead:

        r_d' = a2 (r_ahead - r_d),   feedforward (a2 r_d + r_d') / b2 = a2 r_ahead / b2

    (= turn_rudder in a turn, 0 on a leg), and the heading the response leads the path's by,
    lead = psi_path(s + L) - psi_path(s) - r_d / a2 (the integral of r_d - r_p; 0 on a leg and
    on the arc), is added to the commanded heading. A planned turn then needs its turn_rudder
    only; the reaching term acts on the errors alone. The Guidance applies it while the vehicle
    is within one lookahead of the path and 45 deg of its heading (off it the path's turns are not the vehicle's: a
    feedforward the reaching term could not outweigh, eta < turn_rudder, would keep it circling).

    Any other heading change (the avoidance's, or back to the path) is a turn of the same kind
    (:meth:`turn_to`): r_d responds to the path's rate r_t = |b2 turn_rudder / a2| towards the
    commanded heading until the heading still to turn is what the rate's decay turns, |r_d| / a2,
    then to 0; with the reaching term the turn has turn_rudder + a2 eta / (lambda |b2|)."""

    def __init__(self, path, a2: float, speed: float, turn_rate: float):
        self.path, self.a2, self.speed = path, float(a2), float(speed)
        self.turn_rate = abs(float(turn_rate))          # r_t [deg/s]
        self.distance = self.speed / self.a2            # L = v / a2
        self.rate = 0.0                                 # r_d [deg/s]
        self.ahead = 0.0                                # r_ahead of the latest update [deg/s]

    def update(self, element: int, along: float):
        """(lead [deg], r_d [deg/s], r_d' [deg/s^2]) at ``along`` ft (clipped) into ``element``."""
        turned, k = self.path.ahead(element, along, self.distance)
        ahead = 0.0
        if k >= 0:
            e = self.path.elements[k]
            if not self.path.is_leg(k):
                ahead = e.direction * math.degrees(self.speed / e.radius)
        self.ahead = ahead
        return turned - self.rate / self.a2, self.rate, self.a2 * (ahead - self.rate)

    def turn_to(self, delta: float):
        """(r_d, r_d') of a turn through ``delta`` deg still to go (+ left)."""
        ahead = 0.0
        if abs(delta) > abs(self.rate) / self.a2:
            ahead = self.turn_rate if delta > 0.0 else -self.turn_rate
        self.ahead = ahead
        return self.rate, self.a2 * (ahead - self.rate)

    def propagate(self, coef) -> None:
        """Advance r_d over a step with r_ahead held, on the rate observer's (e, g) of that step."""
        e, g = coef
        self.rate = e * self.rate + g * self.a2 * self.ahead


class SpeedLoop:
    """rpm from the speed error: steady-state feedforward plus PI (module docstring)."""

    def __init__(self, a1: float, b1: float, kp: float, ki: float, rpm_max: float):
        if not (math.isfinite(a1) and a1 > 0.0):
            raise ValueError(f"a1 must be > 0, got {a1!r}")
        if not (math.isfinite(b1) and b1 > 0.0):
            raise ValueError(f"b1 must be > 0 (more rpm, more speed), got {b1!r}")
        for name, value in (("speed_kp", kp), ("speed_ki", ki)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be >= 0, got {value!r}")
        if not (math.isfinite(rpm_max) and rpm_max > 0.0):
            raise ValueError(f"rpm_max must be > 0, got {rpm_max!r}")
        self.a1, self.b1, self.kp, self.ki, self.rpm_max = float(a1), float(b1), float(kp), float(ki), float(rpm_max)
        self.integral = 0.0
        self.saturated = False

    def command(self, speed_d: float, speed: float) -> float:
        """rpm for desired and measured speed [ft/s]."""
        ff = self.a1 * speed_d / self.b1
        rpm = ff * (1.0 + (self.kp * (speed_d - speed) + self.ki * self.integral) / speed_d)
        self.saturated = not 0.0 < rpm < self.rpm_max
        return min(max(rpm, 0.0), self.rpm_max)

    def integrate(self, h: float, speed_d: float, speed: float) -> None:
        """Add the speed error over h [s] to the integral, unless the rpm was at a limit."""
        if not self.saturated:
            self.integral += (speed_d - speed) * h
