"""The planned path of a mission: straight legs joined by circular turns the vehicle can fly.

A path is a sequence of elements, each a straight :class:`Leg` or a circular :class:`Turn`,
tangent to each other. It is built from corner points (:func:`polyline`): every corner is
rounded by a turn of the vehicle's turning radius, so the path cuts inside the corner. A
lawnmower survey (:func:`lawnmower`) is such a polyline: ``legs`` parallel legs of ``length`` at
``spacing``, alternately out and back, and, when the pattern repeats, a return leg half a spacing
behind the start side that closes it.

The turning radius follows from the vehicle model (Eq. 2.1-2.3): at steady state
v = (b1 / a1) rpm and r = (b2 / a2) rudder, so a turn flown with ``rudder`` deg at speed v has
R = v / r [r in rad/s] (:func:`turning_radius`). The path is planned with a rudder below the
limit so the autopilot keeps a margin for corrections.

Units: ft, deg (headings from the x-axis, counter-clockwise positive). Plain Python, no numpy,
so the Guidance FMU uses it as it is; :meth:`Path.sample` gives arrays for plots and metrics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .angles import ssa

#: smallest element kept [ft]: a straight part shorter than this between two turns is dropped
MIN_LENGTH = 1e-9


def cruise_speed(rpm: float, a1: float, b1: float) -> float:
    """Steady speed [ft/s] at ``rpm`` of the speed channel v' = -a1 v + b1 rpm (Eq. 2.3)."""
    return b1 * rpm / a1


def cruise_rpm(speed: float, a1: float, b1: float) -> float:
    """The rpm that holds ``speed`` [ft/s] at steady state (Eq. 2.3)."""
    return a1 * speed / b1


def turning_radius(speed: float, a2: float, b2: float, rudder: float) -> float:
    """Radius [ft] of the steady turn at ``speed`` [ft/s] with ``rudder`` [deg]: the heading-rate
    channel r' = -a2 r + b2 rudder (Eq. 2.3) settles at r = b2 rudder / a2 [deg/s], and R = v / r
    with r in rad/s."""
    rate = math.radians(abs(b2 * rudder / a2))
    if not rate > 0.0:
        raise ValueError(f"a turn needs a rudder angle and b2 != 0, got rudder {rudder} deg, b2 {b2}")
    return abs(speed) / rate


@dataclass(frozen=True)
class Leg:
    """A straight leg from (x1, y1) to (x2, y2)."""

    x1: float
    y1: float
    x2: float
    y2: float

    def __post_init__(self):
        length = math.hypot(self.x2 - self.x1, self.y2 - self.y1)
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "_u", ((self.x2 - self.x1) / length, (self.y2 - self.y1) / length))
        object.__setattr__(self, "heading", math.degrees(math.atan2(self.y2 - self.y1, self.x2 - self.x1)))

    def locate(self, x: float, y: float):
        """(along-track distance from the start [ft], cross-track error [ft], path heading [deg],
        turn direction 0): the cross-track error is positive when (x, y) is left of the leg."""
        ux, uy = self._u
        dx, dy = x - self.x1, y - self.y1
        return dx * ux + dy * uy, ux * dy - uy * dx, self.heading, 0

    def point(self, s: float):
        ux, uy = self._u
        return self.x1 + s * ux, self.y1 + s * uy

    @property
    def end(self):
        return self.x2, self.y2


@dataclass(frozen=True)
class Turn:
    """A circular arc about (cx, cy) of radius ``radius`` from angle ``start`` [deg, the direction
    from the centre to the arc's first point] through ``sweep`` [deg, + counter-clockwise, a left
    turn; - clockwise, a right turn]."""

    cx: float
    cy: float
    radius: float
    start: float
    sweep: float

    @property
    def length(self) -> float:
        return self.radius * math.radians(abs(self.sweep))

    @property
    def direction(self) -> int:
        return 1 if self.sweep > 0 else -1

    def locate(self, x: float, y: float):
        """As :meth:`Leg.locate`; the heading is the tangent's at the point nearest to (x, y)."""
        d = self.direction
        angle = math.degrees(math.atan2(y - self.cy, x - self.cx))
        swept = ssa(angle - self.start) * d            # progress along the arc [deg], in (-180, 180]
        rho = math.hypot(x - self.cx, y - self.cy)
        along = self.radius * math.radians(swept)
        tangent = self.start + d * swept + d * 90.0
        return along, d * (self.radius - rho), tangent, d

    def point(self, s: float):
        a = math.radians(self.start + self.direction * math.degrees(s / self.radius))
        return self.cx + self.radius * math.cos(a), self.cy + self.radius * math.sin(a)

    @property
    def end(self):
        return self.point(self.length)


Element = Leg | Turn


class Path:
    """The elements of a path in order; ``closed`` paths are flown again from the first element
    when the last one is done. ``offsets[k]`` is the distance along the path to element k."""

    def __init__(self, elements, closed: bool = False):
        self.elements = tuple(elements)
        if not self.elements:
            raise ValueError("a path needs at least one element")
        self.closed = bool(closed)
        self.offsets = []
        total = 0.0
        for e in self.elements:
            self.offsets.append(total)
            total += e.length
        self.length = total

    def __len__(self) -> int:
        return len(self.elements)

    def is_leg(self, k: int) -> bool:
        return isinstance(self.elements[k], Leg)

    def sample(self, spacing: float = 0.05):
        """(x, y) numpy arrays along the path, about ``spacing`` ft apart (for plots)."""
        import numpy as np

        xs, ys = [], []
        for e in self.elements:
            n = max(2, int(math.ceil(e.length / spacing)) + 1)
            for i in range(n):
                px, py = e.point(e.length * i / (n - 1))
                xs.append(px)
                ys.append(py)
        return np.array(xs), np.array(ys)

    def ahead(self, k: int, along: float, distance: float):
        """(heading change [deg], element index) over the ``distance`` ft of path ahead of the point
        ``along`` ft into element k: the turns' sweep within it (+ left) and the element where it
        ends, round a closed path; -1 past the end of an open one."""
        n = len(self.elements)
        turned, left, pos = 0.0, distance, along
        for _ in range(n + 1):
            e = self.elements[k]
            avail = e.length - pos
            if isinstance(e, Turn):
                turned += e.direction * math.degrees(min(avail, left) / e.radius)
            if left < avail:
                return turned, k
            left -= avail
            pos = 0.0
            k += 1
            if k == n:
                if not self.closed:
                    return turned, -1
                k = 0
        return turned, k

    def bounds(self):
        """(x0, x1, y0, y1) of the path."""
        xs, ys = self.sample(0.1)
        return float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max())


def polyline(points, radius: float, closed: bool = False) -> Path:
    """The path through corner points [(x, y), ...] with every corner rounded by a turn of
    ``radius`` ft (tangent to both legs, so it cuts inside the corner). A closed polyline also
    rounds the corners at its first point. ValueError when two turns would overlap on a leg (the
    legs are too short for the radius), when consecutive points coincide or a corner turns back
    on itself."""
    pts = [(float(x), float(y)) for x, y in points]
    if len(pts) < 2:
        raise ValueError(f"a path needs at least 2 points, got {len(pts)}")
    if not (math.isfinite(radius) and radius > 0.0):
        raise ValueError(f"turning radius must be > 0, got {radius!r}")
    for i in range(len(pts) - 1 + closed):
        a, b = pts[i], pts[(i + 1) % len(pts)]
        if math.hypot(b[0] - a[0], b[1] - a[1]) < MIN_LENGTH:
            raise ValueError(f"path points {i + 1} and {(i + 1) % len(pts) + 1} coincide at {a}")
    n = len(pts)
    corners = range(n) if closed else range(1, n - 1)
    # per corner: (tangent length, turn), and the trimmed legs between them
    cut_in, cut_out, turns = [0.0] * n, [0.0] * n, [None] * n
    for i in corners:
        p0, p1, p2 = pts[(i - 1) % n], pts[i], pts[(i + 1) % n]
        h_in = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
        h_out = math.atan2(p2[1] - p1[1], p2[0] - p1[0])
        delta = math.degrees(h_out - h_in)
        delta = ssa(delta)
        if abs(delta) < 1e-9:
            continue                                     # collinear: no turn
        if abs(abs(delta) - 180.0) < 1e-6:
            raise ValueError(f"path point {i + 1} {p1}: the path turns back on itself (180 deg)")
        t = radius * math.tan(math.radians(abs(delta)) / 2.0)
        d = 1 if delta > 0 else -1
        # centre: from the tangent point on the incoming leg, radius to the turn's side
        tx, ty = p1[0] - t * math.cos(h_in), p1[1] - t * math.sin(h_in)
        cx, cy = tx - d * radius * math.sin(h_in), ty + d * radius * math.cos(h_in)
        start = math.degrees(math.atan2(ty - cy, tx - cx))
        turns[i] = Turn(cx, cy, radius, start, delta)
        cut_in[i] = t
        cut_out[i] = t
    elements = []
    legs = range(n) if closed else range(n - 1)
    for i in legs:
        j = (i + 1) % n
        a, b = pts[i], pts[j]
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        s0, s1 = cut_out[i], length - cut_in[j]
        if s1 < s0 - 1e-9 * max(1.0, length):
            raise ValueError(f"path leg {i + 1}-{j + 1} ({length:.3g} ft) is too short for turns of radius "
                             f"{radius:.3g} ft at both ends (needs {cut_out[i] + cut_in[j]:.3g} ft)")
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        if s1 - s0 > MIN_LENGTH:
            elements.append(Leg(a[0] + s0 * ux, a[1] + s0 * uy, a[0] + s1 * ux, a[1] + s1 * uy))
        if turns[j] is not None and (closed or j < n - 1):
            elements.append(turns[j])
    return Path(elements, closed)


def lawnmower(x0: float, y0: float, heading: float, length: float, spacing: float, legs: int,
              radius: float, closed: bool = False) -> Path:
    """A lawnmower survey: ``legs`` parallel legs of ``length`` ft, the first from (x0, y0) along
    ``heading`` [deg], the next ones ``spacing`` ft further to the left, flown alternately out and
    back; the turns between them have ``radius``. ``closed``: a return leg ``spacing / 2`` behind
    the start side leads from the last leg back to the first, and the pattern is flown again
    (needs an even number of legs, so the last leg ends on the start side)."""
    for name, value in (("x0", x0), ("y0", y0), ("heading", heading)):
        if not math.isfinite(value):
            raise ValueError(f"survey {name} must be finite, got {value!r}")
    if not (math.isfinite(length) and length > 0.0):
        raise ValueError(f"survey leg length must be > 0, got {length!r}")
    if int(legs) != legs or legs < 1:
        raise ValueError(f"survey legs must be a whole number >= 1, got {legs!r}")
    legs = int(legs)
    if legs > 1 and not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"survey spacing must be > 0, got {spacing!r}")
    if legs > 1 and spacing < 2.0 * radius - 1e-12:
        raise ValueError(f"survey spacing {spacing:g} ft is less than twice the turning radius {radius:.3f} ft: "
                         f"the vehicle cannot turn from one leg to the next")
    if closed and legs % 2:
        raise ValueError(f"a repeating survey needs an even number of legs (the return leg runs along the start "
                         f"side), got {legs}")
    if closed and legs < 2:
        raise ValueError("a repeating survey needs at least 2 legs")
    h = math.radians(heading)
    ux, uy = math.cos(h), math.sin(h)              # along the first leg
    nx, ny = -uy, ux                               # to the left: where the next legs are
    pts = []
    for k in range(legs):
        bx, by = x0 + k * spacing * nx, y0 + k * spacing * ny
        ends = [(bx, by), (bx + length * ux, by + length * uy)]
        pts.extend(ends if k % 2 == 0 else ends[::-1])
    if closed:
        back = spacing / 2.0
        if back < radius - 1e-12:
            raise ValueError(f"survey spacing / 2 = {back:g} ft, the return leg's offset, is less than the turning "
                             f"radius {radius:.3f} ft")
        last, first = pts[-1], pts[0]
        pts[-1] = (last[0] - back * ux, last[1] - back * uy)
        pts[0] = (first[0] - back * ux, first[1] - back * uy)
        # the return leg's corners replace the start-side ends of the first and last legs; the
        # closed polyline starts on the first leg (the turn at pts[0] is its last element)
    return polyline(pts, radius, closed=closed)
