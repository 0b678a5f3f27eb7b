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

from .angles import ssa, ssa_rad
from .environment import Environment

#: |tangential component| of a desired heading below which it counts as head-on (about 11.5 deg)
HEAD_ON = 0.2


def _check_arguments(safety_distance: float, avoid_angle: float) -> None:
    if not (math.isfinite(safety_distance) and safety_distance >= 0.0):
        raise ValueError(f"safety_distance must be >= 0, got {safety_distance!r}")
    if not (math.isfinite(avoid_angle) and 0.0 <= avoid_angle <= 90.0):
        raise ValueError(f"avoid_angle must be in [0, 90] deg, got {avoid_angle!r}")


class PotentialAvoidance:
    """Heading constraint from the modeled map; ``distance`` and ``weight`` (w) of the latest call."""

    def __init__(self, environment: Environment, safety_distance: float, avoid_angle: float = 30.0):
        _check_arguments(safety_distance, avoid_angle)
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
            return heading + ssa(out - heading)
        return target

    @staticmethod
    def _boundary(heading, a_min, nx, ny, tl, side):
        """The allowed heading closest to the surface on ``side`` of n, on the branch of ``heading``."""
        c = math.sqrt(max(0.0, 1.0 - a_min * a_min))
        bx, by = a_min * nx + c * side * tl[0], a_min * ny + c * side * tl[1]
        out = math.degrees(math.atan2(by, bx))
        return heading + ssa(out - heading)

    @staticmethod
    def _turns_through_surface(hv: float, hd: float, nx: float, ny: float) -> bool:
        """Whether the shorter turn from heading hv to hd [rad] passes the heading -n (straight
        at the surface)."""
        delta = ssa_rad(hd - hv)
        e = ssa_rad(math.atan2(-ny, -nx) - hv)
        return (e > 0.0) == (delta > 0.0) and abs(e) < abs(delta)


# ---------------------------------------------------------------------------------------------
# Safe-heading avoidance on the exact distance to each surface
# ---------------------------------------------------------------------------------------------
#: candidate headings are searched on this grid [deg] about the vehicle's heading, then refined
GRID_STEP = 3.0
#: bisection steps that refine the chosen heading towards the desired one (3 deg / 2^6 = 0.05 deg)
REFINE = 6
#: along-path spacing [ft] of the planned path's clearance table
PATH_SPACING = 0.1
#: how much farther [deg] from the desired heading the side chosen before may be than the other side
SIDE_HOLD = 90.0
#: the safe-heading constraints keep (1 + KEEP_MARGIN) x the safety distance: the margin takes up
#: the lag of the turn round a circle, the heading-rate reversals of a turn along a wall and part
#: of the navigation error, so that the true clearance stays above 0.8 x the safety distance
#: (benchmarks/avoidance_seeds.py; 0.1 let a turn along the top wall of the pool in to 0.55 x)
KEEP_MARGIN = 0.2
#: a vehicle heading within this [deg] of the desired heading takes the path's side of a surface
HEAD_ON_DEG = 11.5
#: slack [unitless / ft] below which a constraint counts as met
EPS = 1e-9
#: a turn may not close on any surface within the largest turn cost faster than the vehicle does
#: now (SafeHeadingAvoidance._reach; where no such turn reaches a safe heading, only those inside
#: the kept distance count)
SWEEP_CHECK = True


def _window_min(values, k: int):
    """[min(values[j:j + k + 1]) for each j]: the sliding-window minimum, right to left."""
    from collections import deque
    out, window = [0.0] * len(values), deque()
    for j in range(len(values) - 1, -1, -1):
        while window and values[window[-1]] >= values[j]:
            window.pop()
        window.append(j)
        while window[0] > j + k:
            window.popleft()
        out[j] = values[window[0]]
    return out


class PlannedPath:
    """The planned path's clearance table: points ``PATH_SPACING`` ft apart and, from each, the
    smallest distance to a charted surface over the ``horizon`` ahead (round a closed path)."""

    def __init__(self, path, charted, horizon: float):
        from .clearance import nearest
        pts = []
        for e in path.elements:
            n = max(1, int(math.ceil(e.length / PATH_SPACING)))
            pts.extend(e.point(e.length * i / n) for i in range(n))
        pts.append(path.elements[-1].end)
        clear = [nearest(charted, x, y)[0] for x, y in pts]
        self.closed, self.pts = path.closed, pts
        n, k_h = len(pts), int(math.ceil(horizon / PATH_SPACING)) + 1
        ext = clear + (clear[:k_h] if path.closed else [clear[-1]] * k_h)
        self.ahead, self.k_h = _window_min(ext, k_h)[:n], k_h

    def clear(self, s: float, learned, ds: float) -> bool:
        """Whether the path from ``s`` ft over the horizon keeps ``ds`` from the charted surfaces
        and from ``learned`` [(label, primitive)]."""
        k = min(len(self.ahead) - 1, max(0, int(s / PATH_SPACING)))
        if self.ahead[k] < ds:
            return False
        if learned:
            from .clearance import nearest
            n = len(self.pts)
            for j in range(k, k + self.k_h + 1):
                if j >= n and not self.closed:
                    break
                x, y = self.pts[j % n]
                if nearest(learned, x, y)[0] < ds:
                    return False
        return True

    def bearing(self, x: float, y: float, progress: float) -> float:
        """Bearing [deg] from (x, y) to the path one horizon ahead (where the vehicle is to be
        once past the surface)."""
        n = len(self.pts)
        k = int(progress / PATH_SPACING) + self.k_h
        px, py = self.pts[k % n] if self.closed else self.pts[min(k, n - 1)]
        return math.degrees(math.atan2(py - y, px - x))


class SafeHeadingAvoidance:
    """Safe-heading search over the exact distance to each surface (:mod:`auvnav.clearance`):
    charted ones (the map) and learned ones (:meth:`set_learned`). The thesis's Ch. VI.C combines
    the guidance with the map's potential; the product's |B| / |grad B| is no distance near a
    corner or between surfaces (:class:`PotentialAvoidance` lets the vehicle into a corner), so
    each surface i gets its own distance d_i and away-direction n_i.

    A heading u is *safe* for surface i when, with m = d_i - d_k (d_k = 1.2 d_s, d_s the safety
    distance: the 20 % take up the lag of a turn round a circle, rate reversals along a wall and
    part of the navigation error) and c = u . n_i (c < 0: closing at the angle gamma,
    sin gamma = -c), d_i taken where the turn to u ends (the arc of radius R from the vehicle's
    heading to u, a move closer only: the avoidance looks ahead by the turn the vehicle makes;
    with ``entry`` = L the arc begins L on along the vehicle's heading: a turn entered along the
    rate channel's response, r_d responding to the turn's rate over the time constant 1 / a2
    (Eq. 2.3, :class:`auvnav.autopilot.TurnEntry`), has its heading lag the arc by r / a2, i.e. it
    flies the arc shifted L = v / a2 ahead, closer by L sin gamma_v when the vehicle closes at
    gamma_v; the Guidance sets it with ``ramp_turns``, 0 keeps the arc at once as before):

    * m >= 0: the vehicle can still turn parallel before it is inside d_k: the turn from gamma
      to parallel costs R (1 - cos gamma) + L sin gamma <= m, R the turning radius at the rudder
      limit (Eq. 2.3, :func:`auvnav.path.turning_radius`), L = v / a2 the way flown while the
      heading rate builds up (the rate channel's time constant 1 / a2, Eq. 2.3);
    * m < 0 (inside): it heads out, c >= sin(avoid_angle) min(1, -m / (d_k / 2)).

    The desired (line-of-sight) heading is kept when it is safe for every surface and the turn
    to it never closes on a surface within d_k + R + L faster than the vehicle does now; otherwise the
    safe heading nearest to it on a 3 deg grid (refined by bisection to 0.05 deg) that the
    vehicle reaches by such a turn (so it never turns through the wall). No safe heading: the
    guidance *holds* (``holding`` true): rpm 0, the heading turned to the least unsafe one (the
    rate channel turns the vehicle at rest, Eq. 2.3), until the vehicle's own heading is safe.
    Between the two sides of a surface the vehicle keeps the side it chose before; it first takes
    the side it already heads to (so it never crosses in front of the surface), or, heading within
    11.5 deg of the desired heading, the side the path lies on one horizon ahead (a corner is left
    on the path's side); the other side only when it is 90 deg nearer the desired heading.

    The planned path is trusted where it keeps d_s: while the path ahead (a horizon of
    lookahead + 2 (R + L) + d_s) keeps d_s from every surface, the vehicle is outside d_s and
    within one lookahead of the path, the desired heading is not checked at all (so missions
    whose paths keep their distance fly as they did before this avoidance)."""

    def __init__(self, environment: Environment, safety_distance: float, avoid_angle: float = 30.0, *,
                 path=None, radius: float = 1.0, lag: float = 0.0, lookahead: float = 1.0, entry: float = 0.0):
        from .clearance import surfaces
        _check_arguments(safety_distance, avoid_angle)
        self.environment = environment
        self.safety_distance = float(safety_distance)
        self.keep = (1.0 + KEEP_MARGIN) * self.safety_distance     # what the constraints keep
        self.avoid_angle = float(avoid_angle)
        self._sin = math.sin(math.radians(avoid_angle))
        self.radius, self.lag, self.lookahead = float(radius), float(lag), float(lookahead)
        self.entry = float(entry)                    # the way flown on the heading before a turn's arc
        self.reach = self.radius + self.lag          # the largest turn cost (head-on)
        self.charted = surfaces(environment)
        self.learned = []
        self._learned_key = None
        self.distance = math.inf
        self.weight = 0.0
        self.side = 0
        self.holding = False
        self._held = False                            # held at the latest search (a hold has hysteresis)
        self._side_of = ""                            # the surface ``side`` is about
        self.acting = False                           # the latest heading is not the desired one
        self.nearest = ""
        self.horizon = self.lookahead + 2.0 * self.reach + self.safety_distance
        self._plan = PlannedPath(path, self.charted, self.horizon) if path is not None and \
            self.safety_distance > 0.0 else None

    def path_clear(self, s: float) -> bool:
        """Whether the planned path from ``s`` ft (within the lap) over the horizon keeps the
        safety distance from every charted and learned surface."""
        return self._plan is not None and self._plan.clear(s, self.learned, self.safety_distance)

    # -- learned features ---------------------------------------------------------------------
    def set_learned(self, slots) -> None:
        """The learned features [(kind, a, b, c, d)] (kinds 2 wall segment, 3 circle, as
        :mod:`auvnav.environment`); slots that describe no surface are skipped."""
        key = tuple(tuple(float(v) for v in s) for s in slots)
        if key == self._learned_key:
            return
        self._learned_key = key
        from .environment import KIND_CIRCLE, KIND_SEGMENT, make_primitive
        out = []
        for i, (kind, a, b, c, d) in enumerate(key, 1):
            if int(kind) not in (KIND_SEGMENT, KIND_CIRCLE):
                continue
            try:
                p = make_primitive(int(kind), a, b, c, d, f"learned[{i}]")
            except ValueError:
                continue
            out.append((f"learned[{i}]", p))
        self.learned = out

    # -- the heading ---------------------------------------------------------------------------
    def _violation(self, near, ux: float, uy: float, px: float = 0.0, py: float = 0.0) -> float:
        """The largest shortfall of heading (ux, uy) over the surfaces ``near`` (0: safe), judged
        (px, py) ft on from the vehicle (where the turn to it ends), a move closer only."""
        ds, worst = self.keep, 0.0
        for d, nx, ny, _ in near:
            c = ux * nx + uy * ny
            m = d - ds + min(0.0, px * nx + py * ny)
            if m >= 0.0:
                if c >= 0.0:
                    continue
                cos_g = math.sqrt(max(0.0, 1.0 - c * c))
                v = self.radius * (1.0 - cos_g) - self.lag * c - m
            else:
                v = self._sin * min(1.0, -2.0 * m / ds) - c
            if v > worst:
                worst = v
        return worst

    def measure(self, x: float, y: float):
        """Set ``distance`` (to the nearest charted or learned surface), ``nearest`` (its label) and
        ``weight`` (1 - distance / safety distance inside it, else 0); the surfaces within the
        safety distance plus the largest turn cost, [(d, nx, ny, label)]."""
        from .clearance import distance
        ds, keep = self.safety_distance, self.keep
        near, dmin, label = [], math.inf, ""
        for lab, p in self.charted + self.learned:
            d, nx, ny = distance(p, x, y)
            if d < dmin:
                dmin, label = d, lab
            if d < keep + self.reach:
                near.append((d, nx, ny, lab))
        self.distance, self.nearest = dmin, label
        self.weight = max(0.0, 1.0 - dmin / ds) if ds > 0.0 else 0.0
        self.holding = self.acting = False
        return near

    def adjust(self, x: float, y: float, heading: float, vehicle_heading: float,
               progress: float = 0.0, cross_track: float = 0.0) -> float:
        """The heading [deg] to command at (x, y) instead of the desired ``heading`` for a vehicle
        heading ``vehicle_heading``, ``progress`` ft along the path's lap and ``cross_track`` ft off
        it; sets ``distance``, ``weight``, ``holding``, ``acting``."""
        near = self.measure(x, y)
        ds, dmin = self.safety_distance, self.distance
        self.holding = self.acting = False
        if not near or ds <= 0.0:
            self.side, self._held = 0, False
            return heading
        if dmin >= ds and abs(cross_track) < self.lookahead and self.path_clear(progress) and not self._held:
            self.side = 0
            return heading
        ahead = None if self._plan is None else self._plan.bearing(x, y, progress)
        return self._search(near, heading, vehicle_heading, ahead)

    def _search(self, near, heading: float, vehicle_heading: float, ahead=None) -> float:
        hv = math.radians(vehicle_heading)

        ch, sh, r, e = math.cos(hv), math.sin(hv), self.radius, self.entry

        def bad(delta_deg):
            a = hv + math.radians(delta_deg)
            ca, sa = math.cos(a), math.sin(a)
            if delta_deg == 0.0 or r == 0.0:
                return self._violation(near, ca, sa)
            s = r if delta_deg > 0.0 else -r        # the arc of radius R the turn flies
            if e:                                   # entered L later, on the vehicle's heading
                return self._violation(near, ca, sa, s * (sa - sh) + e * ch, s * (ch - ca) + e * sh)
            return self._violation(near, ca, sa, s * (sa - sh), s * (ch - ca))

        n = int(round(180.0 / GRID_STEP)) - 1          # +-177 deg: the autopilot's shorter turn is this one
        grid = [k * GRID_STEP for k in range(-n, n + 1)]
        viol = [bad(g) for g in grid]
        reach = self._reach(near, hv, grid, viol, n, SWEEP_CHECK)
        if SWEEP_CHECK and not any(r and v <= EPS for r, v in zip(reach, viol)):
            reach = self._reach(near, hv, grid, viol, n, False)   # no such turn: as without the check
        want = ssa(heading - vehicle_heading)
        kw = min(2 * n, max(0, n + int(want / GRID_STEP)))      # the grid heading before the desired one
        if bad(want) <= EPS and reach[kw] and not (self._held and viol[n] > EPS):
            self.side = 0
            self._held = False
            return heading
        self.acting = True
        cands = [k for k in range(len(grid)) if reach[k] and viol[k] <= EPS]
        if not cands or self._held and viol[n] > EPS:   # a hold ends once the vehicle points to safety
            self.holding = self._held = True
            k = min(range(len(grid)), key=lambda j: (viol[j], abs(grid[j])))
            return vehicle_heading + grid[k]
        self._held = False
        k = self._pick(near, heading, vehicle_heading, ahead, grid, cands, want)
        # refine towards the desired heading: bisect between the safe grid heading and the next one
        toward = 1 if grid[k] > want else -1
        lo = grid[k]
        hi = want if abs(lo - want) < GRID_STEP else lo - toward * GRID_STEP
        for _ in range(REFINE):
            mid = 0.5 * (lo + hi)
            if bad(mid) <= EPS:
                lo = mid
            else:
                hi = mid
        return vehicle_heading + lo

    def _reach(self, near, hv: float, grid, viol, n: int, sweep: bool):
        """reach[k]: the vehicle turns from its heading hv [rad] to grid[k] [deg off it] without
        passing a heading that closes on a surface faster than it does now (it never turns
        through the wall): a surface inside the kept distance, and with ``sweep`` every surface
        within the largest turn cost of it (``near``: the turn the vehicle makes there passes
        every heading between, and one that faces the surface is no turn it can make and keep
        its distance, the heading rate's lag included)."""
        limit = self.keep + (self.reach if sweep else 0.0)
        inner = [(nx, ny, min(0.0, math.cos(hv) * nx + math.sin(hv) * ny) - EPS)
                 for d, nx, ny, _ in near if d < limit]

        def sweep_ok(k):
            a = hv + math.radians(grid[k])
            ux, uy = math.cos(a), math.sin(a)
            return all(ux * nx + uy * ny >= floor for nx, ny, floor in inner)

        reach = [False] * len(grid)
        reach[n] = True
        for step in (1, -1):
            k = n
            while 0 <= k + step < len(grid) and sweep_ok(k + step):
                k += step
                reach[k] = True
        return reach

    def _pick(self, near, heading, vehicle_heading, ahead, grid, cands, want) -> int:
        """The candidate grid index nearest the desired heading, keeping a side of the threat:
        the direction to the surface the desired heading violates most, in degrees from the
        vehicle's heading. The side chosen before; else the side the vehicle already heads to (it
        does not cross in front of the surface), unless it heads nearly at the surface: then the
        side the path lies on one horizon ahead (``ahead``, a bearing). Sets ``side``."""
        hd = math.radians(heading)
        d0, nx0, ny0, lab0 = max(near, key=lambda s: self._violation([s], math.cos(hd), math.sin(hd)))
        threat = ssa(math.degrees(math.atan2(-ny0, -nx0)) - vehicle_heading)

        def side_of(delta):
            off = ssa(delta - threat)
            return 0 if abs(off) < HEAD_ON_DEG else (1 if off > 0.0 else -1)

        prefer = (self.side if self._side_of == lab0 else 0) or side_of(0.0)
        if not prefer and ahead is not None:
            prefer = side_of(ahead - vehicle_heading)

        def cost(k):
            off = abs(ssa(grid[k] - want))
            side = side_of(grid[k])
            return off + (0.0 if prefer == 0 or side in (0, prefer) else SIDE_HOLD), abs(grid[k])

        k = min(cands, key=cost)
        self.side = side_of(grid[k]) or prefer
        self._side_of = lab0                      # the side is about this surface
        return k
