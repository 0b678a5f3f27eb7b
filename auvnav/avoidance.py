"""Obstacle avoidance from the potential function of the modeled map (Eq. 2.4-2.6, Ch. VI.C).

The thesis closes with the recommendation to combine a sliding-mode controller with the
environment potential function for obstacle avoidance (Ch. VI.C). The map's potential
V = F(B / lambda) (:mod:`auvnav.potential`) is 0 on every modeled surface and grows away from
them; F is increasing, so V has the level sets of B = prod_i P_i and its gradient points the way
grad B does. At the guided position p:

* away-from-surface direction n = sign(B) grad B / |grad B| (= sign(V) grad V / |grad V|);
* distance to the nearest surface, to first order d = |B| / |grad B| (one Newton step to the zero
  level set). Exact for a line; for a circle (rho^2 - r^2) / (2 rho): rho - r close to the rim,
  about half the distance farther out (rho >> r); about 0.7 of the distance in a rectangle's
  corner: it errs on the safe side. B rather than V: F saturates far from the surfaces and
  grad V underflows there.

Inside the safety distance d_s the commanded heading's component along n is held at or above

    a_min(w) = -1 + w (1 + sin(avoid_angle)),   w = 1 - d / d_s

at d = d_s nothing is constrained; at d = d_s / 3 (w = 2/3, with avoid_angle 30 deg) the vehicle
may at most run parallel to the surface; on the surface it must head away from it at avoid_angle
or more. A desired heading that violates the constraint, or that the vehicle could only reach by
turning through the forbidden headings (those pointing at the surface), is replaced by the
boundary heading a_min n + sqrt(1 - a_min^2) t on the side of the surface normal the desired
heading is on (t the unit tangent that side); a desired heading within about 11 deg of head-on
keeps the side chosen before (first: the side the vehicle points to), so a head-on approach
cannot dither between left and right. A vehicle already pointing into the forbidden headings
turns out of them the way it points. Where the shorter turn to the target would sweep the bow
across the surface, the vehicle is first turned round on the free side (commanded along n).

The map is what the vehicle knows: surfaces missing from it (unmodeled obstacles) are not
avoided, and the distance is from the estimated position.
"""

from __future__ import annotations

import math

from .environment import Environment

#: |tangential component| of a desired heading below which it counts as head-on (about 11.5 deg)
HEAD_ON = 0.2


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
        self.side = 0               # +1 / -1: the side of the surface normal the vehicle turns to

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

    def adjust(self, x: float, y: float, heading: float, vehicle_heading: float | None = None) -> float:
        """The heading [deg] to command at (x, y) instead of the desired ``heading``, for a vehicle
        heading ``vehicle_heading`` (default: the desired one); sets ``distance`` and ``weight``."""
        d, nx, ny = self.surface(x, y)
        self.distance = d
        ds = self.safety_distance
        if not d < ds:
            self.weight = 0.0
            self.side = 0
            return heading
        w = 1.0 - d / ds
        self.weight = w
        a_min = -1.0 + w * (1.0 + self._sin)
        if vehicle_heading is None:
            vehicle_heading = heading
        if not a_min > -1.0:
            return heading
        hd, hv = math.radians(heading), math.radians(vehicle_heading)
        ud, uv = (math.cos(hd), math.sin(hd)), (math.cos(hv), math.sin(hv))
        tl = (-ny, nx)                                   # tangent to the left of n
        a_d = ud[0] * nx + ud[1] * ny
        a_v = uv[0] * nx + uv[1] * ny
        t_d = ud[0] * tl[0] + ud[1] * tl[1]
        if abs(t_d) >= HEAD_ON:
            self.side = 1 if t_d > 0.0 else -1           # the side the desired heading is on
        elif self.side == 0:                             # head-on: the side the vehicle points to
            t_v = uv[0] * tl[0] + uv[1] * tl[1]
            self.side = -1 if t_v < 0.0 else 1
        if a_v < a_min:                                  # pointing into the forbidden headings
            side = 1 if uv[0] * tl[0] + uv[1] * tl[1] >= 0.0 else -1
            return self._boundary(heading, a_min, nx, ny, tl, side)
        if a_d >= a_min:
            target, bx, by = heading, ud[0], ud[1]
        else:
            target = self._boundary(heading, a_min, nx, ny, tl, self.side)
            bx, by = math.cos(math.radians(target)), math.sin(math.radians(target))
        if self._turns_through_surface(hv, math.atan2(by, bx), nx, ny):
            out = math.degrees(math.atan2(ny, nx))     # turn round on the free side first
            return heading + ((out - heading + 180.0) % 360.0 - 180.0)
        return target

    @staticmethod
    def _boundary(heading, a_min, nx, ny, tl, side):
        """The allowed heading closest to the surface on ``side`` of n, on the branch of ``heading``."""
        c = math.sqrt(max(0.0, 1.0 - a_min * a_min))
        bx, by = a_min * nx + c * side * tl[0], a_min * ny + c * side * tl[1]
        out = math.degrees(math.atan2(by, bx))
        return heading + ((out - heading + 180.0) % 360.0 - 180.0)

    @staticmethod
    def _turns_through_surface(hv: float, hd: float, nx: float, ny: float) -> bool:
        """Whether the shorter turn from heading hv to hd [rad] passes the heading -n (straight
        at the surface)."""
        delta = (hd - hv + math.pi) % (2.0 * math.pi) - math.pi
        e = (math.atan2(-ny, -nx) - hv + math.pi) % (2.0 * math.pi) - math.pi
        return (e > 0.0) == (delta > 0.0) and abs(e) < abs(delta)
