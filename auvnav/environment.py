"""Reflecting surfaces and their describing functions (Eq. 2.4, 4.2-4.4, Fig. 4.6).

Each surface i has a describing function P_i(x, y) that is zero on the surface; an environment
is a list of them. The same objects serve the true world (the sonar casts rays against them) and
the modeled map (the navigator's potential function, :mod:`auvnav.potential`).

Primitives and their slot encoding (kind, a, b, c, d), as the FMU parameters carry them:

====  ===========================  ======================================  ======================
kind  primitive                    parameters                              P(x, y)
====  ===========================  ======================================  ======================
0     empty slot                   -                                       1
1     line (infinite wall)         a x + b y + c = 0                       a x + b y + c
2     wall segment                 (a, b) to (c, d)                        signed distance to its line
3     circle (cylinder, buoy)      centre (a, b), radius c                 (x-a)^2 + (y-b)^2 - c^2
4     rectangle (pool)             corners (a, b), (c, d)                  (x-a)(x-c)(y-b)(y-d)
====  ===========================  ======================================  ======================

``evaluate`` works on floats and on numpy arrays alike (plain arithmetic only). The FMU parameters
of slot i are named ``<prefix>[i].kind`` and ``<prefix>[i].a`` .. ``.d`` (prefix ``world`` for the
sonar's true world, ``map`` for a navigator's map): :func:`slots_from_parameters`,
:func:`slot_defaults`, :meth:`Environment.from_parameters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

INF = math.inf
SLOTS = 8
KIND_EMPTY, KIND_LINE, KIND_SEGMENT, KIND_CIRCLE, KIND_RECTANGLE = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class Line:
    """An infinite wall a x + b y + c = 0 (e.g. x - 20, or the harbour's x + y - 36)."""

    a: float
    b: float
    c: float
    kind = KIND_LINE

    def evaluate(self, x, y):
        """(P, dP/dx, dP/dy)."""
        return self.a * x + self.b * y + self.c, self.a + 0.0 * x, self.b + 0.0 * y

    def ray(self, x: float, y: float, dx: float, dy: float) -> float:
        """Distance along the unit direction (dx, dy) to the surface, inf if none ahead."""
        den = self.a * dx + self.b * dy
        if den == 0.0:
            return INF
        t = -(self.a * x + self.b * y + self.c) / den
        return t if t > 0.0 else INF

    def slots(self):
        return (KIND_LINE, self.a, self.b, self.c, 0.0)


@dataclass(frozen=True)
class Segment:
    """A finite wall from (x1, y1) to (x2, y2); its describing function is the signed distance to
    the line through it (so it scales like a line of unit normal)."""

    x1: float
    y1: float
    x2: float
    y2: float
    kind = KIND_SEGMENT

    @property
    def normal(self) -> tuple[float, float]:
        length = math.hypot(self.x2 - self.x1, self.y2 - self.y1)
        return -(self.y2 - self.y1) / length, (self.x2 - self.x1) / length

    def evaluate(self, x, y):
        nx, ny = self.normal
        return nx * (x - self.x1) + ny * (y - self.y1), nx + 0.0 * x, ny + 0.0 * y

    def ray(self, x: float, y: float, dx: float, dy: float) -> float:
        ex, ey = self.x2 - self.x1, self.y2 - self.y1
        den = dx * ey - dy * ex
        if den == 0.0:
            return INF
        wx, wy = self.x1 - x, self.y1 - y
        t = (wx * ey - wy * ex) / den
        u = (wx * dy - wy * dx) / den
        return t if (t > 0.0 and 0.0 <= u <= 1.0) else INF

    def slots(self):
        return (KIND_SEGMENT, self.x1, self.y1, self.x2, self.y2)


def ray_circle(x: float, y: float, dx: float, dy: float, cx: float, cy: float, r: float) -> float:
    """Distance along the unit direction (dx, dy) from (x, y) to the circle of radius r at (cx, cy),
    inf if none ahead (the sonar's ray, and the map learning's prediction of a return)."""
    ux, uy = x - cx, y - cy
    half_b = dx * ux + dy * uy
    c = ux * ux + uy * uy - r * r
    disc = half_b * half_b - c
    if disc < 0.0:
        return INF
    root = math.sqrt(disc)
    t = -half_b - root
    if t > 0.0:
        return t
    t = -half_b + root
    return t if t > 0.0 else INF


@dataclass(frozen=True)
class Circle:
    """A cylinder or buoy of radius r at (cx, cy): (x - cx)^2 + (y - cy)^2 - r^2."""

    cx: float
    cy: float
    r: float
    kind = KIND_CIRCLE

    def evaluate(self, x, y):
        ux, uy = x - self.cx, y - self.cy
        return ux * ux + uy * uy - self.r * self.r, 2.0 * ux, 2.0 * uy

    def ray(self, x: float, y: float, dx: float, dy: float) -> float:
        return ray_circle(x, y, dx, dy, self.cx, self.cy, self.r)

    def slots(self):
        return (KIND_CIRCLE, self.cx, self.cy, self.r, 0.0)


@dataclass(frozen=True)
class Rectangle:
    """The rectangular pool with corners (x1, y1), (x2, y2): (x-x1)(x-x2)(y-y1)(y-y2) (Eq. 2.4)."""

    x1: float
    y1: float
    x2: float
    y2: float
    kind = KIND_RECTANGLE

    def evaluate(self, x, y):
        fx = (x - self.x1) * (x - self.x2)
        fy = (y - self.y1) * (y - self.y2)
        return fx * fy, (2.0 * x - self.x1 - self.x2) * fy, fx * (2.0 * y - self.y1 - self.y2)

    def walls(self) -> tuple[Segment, ...]:
        x1, y1, x2, y2 = self.x1, self.y1, self.x2, self.y2
        return (Segment(x1, y1, x2, y1), Segment(x2, y1, x2, y2), Segment(x2, y2, x1, y2), Segment(x1, y2, x1, y1))

    def ray(self, x: float, y: float, dx: float, dy: float) -> float:
        best = INF
        for wall in self.walls():
            t = wall.ray(x, y, dx, dy)
            if t < best:
                best = t
        return best

    def slots(self):
        return (KIND_RECTANGLE, self.x1, self.y1, self.x2, self.y2)


Primitive = Line | Segment | Circle | Rectangle


def make_primitive(kind: int, a: float, b: float, c: float, d: float, label: str = "primitive") -> Primitive | None:
    """The primitive a slot (kind, a, b, c, d) encodes, None for an empty slot; ValueError naming
    `label` (e.g. "world[2]") when the slot does not describe a surface."""
    values = (a, b, c, d)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{label}: a, b, c, d must be finite, got {values}")
    if kind == KIND_EMPTY:
        return None
    if kind == KIND_LINE:
        if a == 0.0 and b == 0.0:
            raise ValueError(f"{label}.a and {label}.b are both 0: not a line")
        return Line(a, b, c)
    if kind == KIND_SEGMENT:
        if a == c and b == d:
            raise ValueError(f"{label}: segment endpoints coincide")
        return Segment(a, b, c, d)
    if kind == KIND_CIRCLE:
        if not c > 0.0:
            raise ValueError(f"{label}.c (radius) must be > 0, got {c}")
        return Circle(a, b, c)
    if kind == KIND_RECTANGLE:
        if not (c > a and d > b):
            raise ValueError(f"{label}: rectangle needs c > a and d > b, got a={a} b={b} c={c} d={d}")
        return Rectangle(a, b, c, d)
    raise ValueError(f"{label}.kind must be 0 (empty), 1 (line), 2 (segment), 3 (circle) or 4 (rectangle), got {kind}")


class Environment:
    """A set of reflecting surfaces: the true world or the modeled map."""

    def __init__(self, primitives):
        self.primitives = tuple(p for p in primitives if p is not None)
        # Rectangles are cast as their four walls; keep a flat list of ray casters.
        casters = []
        for p in self.primitives:
            casters.extend(p.walls() if isinstance(p, Rectangle) else (p,))
        self._casters = tuple(casters)

    @classmethod
    def from_slots(cls, slots, label: str = "world") -> "Environment":
        """From [(kind, a, b, c, d), ...] as the FMU parameters carry them (slot i is label[i+1])."""
        return cls(make_primitive(int(k), float(a), float(b), float(c), float(d), f"{label}[{i}]")
                   for i, (k, a, b, c, d) in enumerate(slots, 1))

    def to_slots(self, n: int = SLOTS):
        out = [p.slots() for p in self.primitives]
        if len(out) > n:
            raise ValueError(f"{len(out)} primitives do not fit in {n} slots")
        return out + [(KIND_EMPTY, 0.0, 0.0, 0.0, 0.0)] * (n - len(out))

    def ray_cast(self, x: float, y: float, angle_rad: float) -> float:
        """Distance from (x, y) along the bearing to the first reflecting surface (inf if none)."""
        dx, dy = math.cos(angle_rad), math.sin(angle_rad)
        best = INF
        for p in self._casters:
            t = p.ray(x, y, dx, dy)
            if t < best:
                best = t
        return best

    def describing(self, x, y):
        """(B, dB/dx, dB/dy) for B = prod_i P_i (Eq. 4.2), by the running product rule."""
        b, bx, by = 1.0, 0.0, 0.0
        for p in self.primitives:
            v, vx, vy = p.evaluate(x, y)
            bx = bx * v + b * vx
            by = by * v + b * vy
            b = b * v
        return b, bx, by

    @classmethod
    def from_parameters(cls, q: dict, prefix: str) -> "Environment":
        """From FMU parameters named prefix[i].kind, prefix[i].a, ... (missing: 0, an empty slot)."""
        return cls.from_slots(slots_from_parameters(q, prefix), prefix)

    def __repr__(self) -> str:
        return f"Environment({list(self.primitives)})"


SLOT_FIELDS = ("kind", "a", "b", "c", "d")


def slots_from_parameters(q: dict, prefix: str):
    """[(kind, a, b, c, d)] from parameters named prefix[i].kind, prefix[i].a, ... (i = 1..8)."""
    return [tuple(q.get(f"{prefix}[{i}].{f}", 0) for f in SLOT_FIELDS) for i in range(1, SLOTS + 1)]


def slot_defaults(prefix: str, environment: Environment) -> dict:
    """Parameter values prefix[i].kind/a/b/c/d for an environment."""
    out = {}
    for i, slot in enumerate(environment.to_slots(), 1):
        for f, v in zip(SLOT_FIELDS, slot):
            out[f"{prefix}[{i}].{f}"] = int(v) if f == "kind" else float(v)
    return out


#: the 12 x 12 ft pool of the thesis's pool experiment (Ch. III, Fig. 3.1): the default world and map
POOL = Environment.from_slots([(4, 0.0, 0.0, 12.0, 12.0)], "world")
