"""Clearance of the actual vehicle from the true world, and collisions.

The true world (the sonar's ``world[i]`` slots) is what the vehicle can hit. Its clearance is the
distance from the vehicle's position to the nearest true surface (a point vehicle): to a line,
to a wall segment, to a circle's rim (cylinders and buoys are solid), to the nearest wall of a
rectangle. A collision is a step whose straight move from the previous position reaches a surface
(a ray cast along the move, the sonar's own ray caster, so it is seen even when one step would
carry the vehicle across a wall). From then on the clearance is negative: minus the distance to
the surface hit (at least 1e-12 ft below 0, so a touch counts), and it stays negative.

Surfaces are named by the sonar's surface codes (:mod:`auvnav.sonar`): 10 i + j for world slot i,
j = 0 for a line, segment or circle, 1 right, 2 top, 3 left, 4 bottom wall of a rectangle.
"""

from __future__ import annotations

import math

from .environment import Circle, Line, Rectangle, Segment, make_primitive

#: clearance after a collision is at most minus this [ft]
TOUCH = 1e-12
_WALLS = {1: ("right", "x", 2), 2: ("top", "y", 3), 3: ("left", "x", 0), 4: ("bottom", "y", 1)}


def distance(p, x: float, y: float) -> float:
    """Distance [ft] from (x, y) to a surface (line, segment, circle's rim; a rectangle's walls)."""
    if isinstance(p, Line):
        return abs(p.a * x + p.b * y + p.c) / math.hypot(p.a, p.b)
    if isinstance(p, Segment):
        ex, ey = p.x2 - p.x1, p.y2 - p.y1
        f = ((x - p.x1) * ex + (y - p.y1) * ey) / (ex * ex + ey * ey)
        f = min(max(f, 0.0), 1.0)
        return math.hypot(x - p.x1 - f * ex, y - p.y1 - f * ey)
    if isinstance(p, Circle):
        return abs(math.hypot(x - p.cx, y - p.cy) - p.r)
    if isinstance(p, Rectangle):
        return min(distance(w, x, y) for w in p.walls())
    raise TypeError(f"not a surface: {p!r}")


def _distance_function(p):
    """A fast distance(x, y) for one caster (a line, segment or circle): the arithmetic of
    :func:`distance`, with the constants computed once."""
    if isinstance(p, Line):
        a, b, c, k = p.a, p.b, p.c, 1.0 / math.hypot(p.a, p.b)
        return lambda x, y: abs(a * x + b * y + c) * k
    if isinstance(p, Segment):
        return lambda x, y: distance(p, x, y)
    if isinstance(p, Circle):
        cx, cy, r = p.cx, p.cy, p.r
        return lambda x, y: abs(math.hypot(x - cx, y - cy) - r)
    return lambda x, y: distance(p, x, y)


class ClearanceMonitor:
    """Clearance and collisions of one vehicle against the casters of a world: ``casters`` are
    ((code, primitive), ...) as :func:`auvnav.sonar.surface_casters` gives them. ``clearance`` [ft]
    and ``surface`` (the code of the nearest surface, or of the one hit) after :meth:`start` /
    :meth:`update`; ``hit`` is True from the collision on.

    The swept test is skipped when the move is shorter than the clearance before it: the distance
    to a surface changes by at most the distance moved, so no surface can be reached."""

    def __init__(self, casters):
        self.casters = tuple(casters)
        self._by_code = dict(self.casters)
        self._segments = tuple((c, p.x1, p.y1, p.x2 - p.x1, p.y2 - p.y1,
                                1.0 / ((p.x2 - p.x1) ** 2 + (p.y2 - p.y1) ** 2))
                               for c, p in self.casters if isinstance(p, Segment))
        self._others = tuple((c, _distance_function(p)) for c, p in self.casters if not isinstance(p, Segment))
        self.clearance = math.inf
        self.surface = 0
        self.hit = False
        self._pos = None

    def start(self, x: float, y: float) -> None:
        """The vehicle's initial position."""
        self._pos = (float(x), float(y))
        self.hit = False
        self._nearest(x, y)

    def update(self, x: float, y: float) -> None:
        """The vehicle has moved (in a straight line) to (x, y)."""
        if self._pos is None:
            self.start(x, y)
            return
        x0, y0 = self._pos
        self._pos = (x, y)
        if self.hit:
            self.clearance = -max(distance(self._by_code[self.surface], x, y), TOUCH)
            return
        dx, dy = x - x0, y - y0
        move = math.hypot(dx, dy)
        if move > 0.0 and move >= self.clearance:
            ux, uy = dx / move, dy / move
            best, code = math.inf, 0
            for c, p in self.casters:
                t = p.ray(x0, y0, ux, uy)
                if t < best:
                    best, code = t, c
            if code and best <= move:      # a surface was hit (none from a non-finite point)
                self.hit = True
                self.surface = code
                self.clearance = -max(distance(self._by_code[code], x, y), TOUCH)
                return
        self._nearest(x, y)

    def _nearest(self, x: float, y: float) -> None:
        best2, code = math.inf, 0
        for c, x1, y1, ex, ey, inv in self._segments:
            wx, wy = x - x1, y - y1
            f = (wx * ex + wy * ey) * inv
            if f < 0.0:
                f = 0.0
            elif f > 1.0:
                f = 1.0
            qx, qy = wx - f * ex, wy - f * ey
            d2 = qx * qx + qy * qy
            if d2 < best2:
                best2, code = d2, c
        best = math.sqrt(best2)
        for c, dist in self._others:
            d = dist(x, y)
            if d < best:
                best, code = d, c
        self.clearance, self.surface = best, code

    def get_state(self):
        return (self.clearance, self.surface, self.hit, self._pos)

    def set_state(self, state) -> None:
        self.clearance, self.surface, self.hit, self._pos = state


def _num(v: float) -> str:
    return f"{v:g}"


def describe_line(a: float, b: float, c: float) -> str:
    """'x = 20', 'y = 0' or 'x + y = 36' for a x + b y + c = 0."""
    if b == 0.0:
        return f"x = {_num(-c / a)}"
    if a == 0.0:
        return f"y = {_num(-c / b)}"

    def term(k, var):
        return var if abs(k) == 1.0 else f"{_num(abs(k))} {var}"

    lhs = ("-" if a < 0 else "") + term(a, "x") + (" - " if b < 0 else " + ") + term(b, "y")
    return f"{lhs} = {_num(-c)}"


def surface_name(code: int, slots, prefix: str = "world") -> str:
    """The surface of a surface code, as the world's slots describe it, e.g. "world[1] rectangle,
    right wall x = 12", "world[2] segment (20, 0)-(20, 16)", "world[4] circle at (5, 10), r = 0.2".
    ``slots`` are the (kind, a, b, c, d) of slot 1, 2, ..."""
    code = int(code)
    i, j = divmod(code, 10)
    label = f"{prefix}[{i}]"
    if not 1 <= i <= len(slots):
        return f"surface {code}"
    p = make_primitive(int(slots[i - 1][0]), *(float(v) for v in slots[i - 1][1:]), label=label)
    if isinstance(p, Rectangle) and j in _WALLS:
        side, axis, k = _WALLS[j]
        value = (p.x1, p.y1, p.x2, p.y2)[k]
        return f"{label} rectangle, {side} wall {axis} = {_num(value)}"
    if isinstance(p, Line):
        return f"{label} line {describe_line(p.a, p.b, p.c)}"
    if isinstance(p, Segment):
        return f"{label} segment ({_num(p.x1)}, {_num(p.y1)})-({_num(p.x2)}, {_num(p.y2)})"
    if isinstance(p, Circle):
        return f"{label} circle at ({_num(p.cx)}, {_num(p.cy)}), r = {_num(p.r)}"
    return f"{label} (surface {code})"
