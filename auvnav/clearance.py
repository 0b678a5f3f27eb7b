"""Exact distance from a point to each surface of a map (the primitives of Eq. 2.4, 4.2-4.4).

The potential's product B = prod_i P_i (Eq. 4.2) mixes the surfaces: |B| / |grad B| is a
distance only to first order and only near one surface; in a corner of the pool it is about 0.7
of the distance, in the middle of a pool wall it is larger than the distance (at 1.9 ft from a
12 ft pool's wall it reads 2.3 ft). Avoidance needs the distance to each surface on its own, so
a corner is two walls, each with its own distance and direction:

* line a x + b y + c = 0: |a x + b y + c| / |(a, b)|;
* wall segment: distance to the nearest point of the segment (its ends included);
* circle: | |p - centre| - r |;
* rectangle (the pool): its four walls, each a segment.

:func:`surfaces` flattens an environment into (label, primitive) pairs, a rectangle into its
four walls (label ``map[i]`` for all four, ``wall`` naming which); :func:`distance` gives
(d, nx, ny): the distance and the unit direction from the nearest surface point to the point
(away from the surface). Plain Python, no numpy (the Guidance FMU uses it as it is).
"""

from __future__ import annotations

import math

from .environment import Circle, Environment, Line, Rectangle, Segment

WALL_NAMES = ("bottom (y = y1)", "right (x = x2)", "top (y = y2)", "left (x = x1)")


def surfaces(environment: Environment, prefix: str = "map", start: int = 1):
    """[(label, primitive)] of the environment's surfaces in slot order, rectangles as their four
    walls (label e.g. ``map[1] left (x = x1)``); slot numbers from ``start``."""
    out = []
    for i, p in enumerate(environment.primitives, start):
        if isinstance(p, Rectangle):
            out.extend((f"{prefix}[{i}] {name}", w) for name, w in zip(WALL_NAMES, p.walls()))
        else:
            out.append((f"{prefix}[{i}]", p))
    return out


def distance(p, x: float, y: float):
    """(d, nx, ny): exact distance from (x, y) to the surface ``p`` (a Line, Segment, Circle or
    Rectangle) and the unit direction away from it; (0, normal) on the surface itself."""
    if isinstance(p, Line):
        g = math.hypot(p.a, p.b)
        s = (p.a * x + p.b * y + p.c) / g
        sign = 1.0 if s >= 0.0 else -1.0
        return abs(s), sign * p.a / g, sign * p.b / g
    if isinstance(p, Segment):
        ex, ey = p.x2 - p.x1, p.y2 - p.y1
        t = ((x - p.x1) * ex + (y - p.y1) * ey) / (ex * ex + ey * ey)
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
        dx, dy = x - (p.x1 + t * ex), y - (p.y1 + t * ey)
        d = math.hypot(dx, dy)
        if d > 0.0:
            return d, dx / d, dy / d
        nx, ny = p.normal
        return 0.0, nx, ny
    if isinstance(p, Circle):
        ux, uy = x - p.cx, y - p.cy
        rho = math.hypot(ux, uy)
        if rho == 0.0:
            return p.r, 1.0, 0.0
        sign = 1.0 if rho >= p.r else -1.0
        return abs(rho - p.r), sign * ux / rho, sign * uy / rho
    if isinstance(p, Rectangle):
        return min((distance(w, x, y) for w in p.walls()), key=lambda r: r[0])
    raise TypeError(f"no distance for {p!r}")


def nearest(items, x: float, y: float):
    """(d, nx, ny, label) of the nearest of ``items`` [(label, primitive)]; (inf, 0, 0, '') if none."""
    best = (math.inf, 0.0, 0.0, "")
    for label, p in items:
        d, nx, ny = distance(p, x, y)
        if d < best[0]:
            best = (d, nx, ny, label)
    return best


def inside(p, x: float, y: float) -> bool:
    """Whether (x, y) is where the vehicle cannot be: inside a circle (the cylinder, the buoy)
    or outside a rectangle (the pool); lines and segments have no inside."""
    if isinstance(p, Circle):
        return math.hypot(x - p.cx, y - p.cy) <= p.r
    if isinstance(p, Rectangle):
        return not (p.x1 < x < p.x2 and p.y1 < y < p.y2)
    return False


def crosses(p, x1: float, y1: float, x2: float, y2: float) -> bool:
    """Whether the straight step from (x1, y1) to (x2, y2) crosses the wall ``p`` (a line, or a
    segment between its ends); circles and rectangles: False (see :func:`inside`)."""
    if isinstance(p, Line):
        s1, s2 = p.a * x1 + p.b * y1 + p.c, p.a * x2 + p.b * y2 + p.c
        return (s1 > 0.0) != (s2 > 0.0) or s1 == 0.0 or s2 == 0.0
    if isinstance(p, Segment):
        def side(ax, ay, bx, by, cx, cy):
            return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        d1 = side(p.x1, p.y1, p.x2, p.y2, x1, y1)
        d2 = side(p.x1, p.y1, p.x2, p.y2, x2, y2)
        d3 = side(x1, y1, x2, y2, p.x1, p.y1)
        d4 = side(x1, y1, x2, y2, p.x2, p.y2)
        return (d1 > 0.0) != (d2 > 0.0) and (d3 > 0.0) != (d4 > 0.0)
    return False
