"""Obstacle avoidance from the potential function of the modeled map (Eq. 2.4-2.6, Ch. VI.C).

The thesis closes with the recommendation to combine a sliding-mode controller with the
environment potential function for obstacle avoidance (Ch. VI.C). The map's potential
V = F(B / lambda) (:mod:`auvnav.potential`) is 0 on every modeled surface and grows away from
them; F is increasing, so V has the level sets of B = prod_i P_i and its gradient points the way
grad B does. At the guided position p:

* away-from-surface direction n = sign(B) grad B / |grad B| (= sign(V) grad V / |grad V|);
* distance to the nearest surface, to first order d = |B| / |grad B| (one Newton step to the zero
  level set; exact for a line, and for a circle (rho - r)(rho + r) / (2 rho), about rho - r near
  it). B rather than V: F saturates far from the surfaces and grad V underflows there.

Inside the safety distance d_s the commanded heading's component along n is held at or above

    a_min(w) = -1 + w (1 + sin(avoid_angle)),   w = 1 - d / d_s

keeping its component along the surface: at d = d_s nothing is constrained; at d = d_s / 3
(w = 2/3, with avoid_angle 30 deg) the vehicle may at most run parallel to the surface; on the
surface it must head away from it at avoid_angle or more. The constraint is continuous in d, so
the heading command has no jumps for the autopilot.

The map is what the vehicle knows: surfaces missing from it (unmodeled obstacles) are not
avoided, and the distance is from the estimated position.
"""

from __future__ import annotations

import math

from .environment import Environment


class PotentialAvoidance:
    """Heading constraint from the modeled map; ``distance`` and ``weight`` (w) of the latest call."""

    def __init__(self, environment: Environment, safety_distance: float, avoid_angle: float = 30.0):
        if not (math.isfinite(safety_distance) and safety_distance >= 0.0):
            raise ValueError(f"safety_distance must be >= 0, got {safety_distance!r}")
        if not (math.isfinite(avoid_angle) and 0.0 <= avoid_angle <= 90.0):
            raise ValueError(f"avoid_angle must be in [0, 90] deg, got {avoid_angle!r}")
        self.environment = environment
        self.safety_distance = float(safety_distance)
        self.avoid_angle = float(avoid_angle)
        self._sin = math.sin(math.radians(avoid_angle))
        self.distance = math.inf
        self.weight = 0.0

    def surface(self, x: float, y: float):
        """(d, nx, ny): estimated distance to the nearest modeled surface and the unit direction
        away from it (module docstring); (inf, 0, 0) for an empty map or a flat point."""
        if not self.environment.primitives:
            return math.inf, 0.0, 0.0
        b, bx, by = self.environment.describing(x, y)
        g = math.hypot(bx, by)
        if not g > 0.0 or not math.isfinite(g):
            return math.inf, 0.0, 0.0
        s = 1.0 if b >= 0.0 else -1.0
        return abs(b) / g, s * bx / g, s * by / g

    def adjust(self, x: float, y: float, heading: float) -> float:
        """The heading [deg] to command at (x, y) instead of ``heading``; sets ``distance`` and
        ``weight``."""
        d, nx, ny = self.surface(x, y)
        self.distance = d
        ds = self.safety_distance
        if not d < ds:
            self.weight = 0.0
            return heading
        w = 1.0 - d / ds
        self.weight = w
        a_min = -1.0 + w * (1.0 + self._sin)
        h = math.radians(heading)
        ux, uy = math.cos(h), math.sin(h)
        a = ux * nx + uy * ny
        if a >= a_min:
            return heading
        tx, ty = ux - a * nx, uy - a * ny            # the heading's component along the surface
        t = math.hypot(tx, ty)
        if t < 1e-12:                                # heading straight at it: turn left along it
            tx, ty, t = -ny, nx, 1.0
        tx, ty = tx / t, ty / t
        c = math.sqrt(max(0.0, 1.0 - a_min * a_min))
        vx, vy = a_min * nx + c * tx, a_min * ny + c * ty
        out = math.degrees(math.atan2(vy, vx))
        return heading + ((out - heading + 180.0) % 360.0 - 180.0)   # same branch as the input
