"""Feasibility of a mission against its map, checked before the vehicle moves.

A mission the avoidance cannot fly is refused with the reason (ValueError naming the waypoint or
parameter), rather than flown into a wall or circled at it:

* a waypoint outside the pool (a rectangle of the map) or inside a cylinder or buoy (a circle);
* a path that leaves the pool: a lawnmower survey wider or longer than the pool, or any planned
  path point outside it;
* a leg between two waypoints that crosses a wall (a line or a wall segment of the map): the
  path runs through the wall, and no heading past it exists;
* a safety distance the pool has no room for: a pool narrower than twice the safety distance
  has no point that keeps it from both walls.

A path that runs *past* or *into* a circle (a buoy on the leg) or close to a wall is feasible:
the avoidance (:class:`auvnav.avoidance.SafeHeadingAvoidance`) takes it round.
"""

from __future__ import annotations

import math

from .clearance import crosses, inside
from .collision import describe_line
from .environment import Circle, Environment, Line, Rectangle, Segment


def _where(p) -> str:
    if isinstance(p, Rectangle):
        return f"the pool ({p.x1:g}..{p.x2:g} x {p.y1:g}..{p.y2:g} ft)"
    if isinstance(p, Circle):
        return f"the circle at ({p.cx:g}, {p.cy:g}) ft, r = {p.r:g} ft"
    if isinstance(p, Line):
        return f"the wall {describe_line(p.a, p.b, p.c)}"
    return f"the wall ({p.x1:g}, {p.y1:g})-({p.x2:g}, {p.y2:g}) ft"


def _survey(q: dict) -> str:
    return (f"the lawnmower survey (survey_x0 {float(q['survey_x0']):g}, survey_y0 {float(q['survey_y0']):g} ft, "
            f"survey_heading {float(q['survey_heading']):g} deg, {int(q['survey_legs'])} legs (survey_legs) of "
            f"{float(q['survey_length']):g} ft (survey_length), {float(q['survey_spacing']):g} ft apart "
            f"(survey_spacing))")


def _samples(path, spacing: float):
    """Points along the path about ``spacing`` ft apart, ends included (plain Python)."""
    out = []
    for e in path.elements:
        n = max(1, int(math.ceil(e.length / spacing)))
        out.extend(e.point(e.length * i / n) for i in range(n))
    out.append(path.elements[-1].end)
    return out


def check_mission(q: dict, path, world: Environment, safety_distance: float) -> None:
    """Raise ValueError with the reason when the mission of the Guidance parameters ``q`` (its
    planned ``path``) is infeasible on the map ``world`` with ``safety_distance`` (module
    docstring); return None when it is feasible."""
    slots = list(enumerate(world.primitives, 1))
    for i, p in slots:
        if isinstance(p, Rectangle):
            narrow = min(p.x2 - p.x1, p.y2 - p.y1)
            if narrow <= 2.0 * safety_distance:
                raise ValueError(f"safety_distance {safety_distance:g} ft: map[{i}], {_where(p)}, is {narrow:g} ft "
                                 f"across, so no point in it keeps the safety distance from both walls (needs a "
                                 f"safety distance below {narrow / 2.0:g} ft)")
    if int(q["path"]) == 0:
        n = int(q["waypoints"])
        pts = [(float(q[f"wp[{k}].x"]), float(q[f"wp[{k}].y"])) for k in range(1, n + 1)]
        for k, (x, y) in enumerate(pts, 1):
            for i, p in slots:
                if inside(p, x, y):
                    where = "outside" if isinstance(p, Rectangle) else "inside"
                    raise ValueError(f"wp[{k}] ({x:g}, {y:g}) ft lies {where} map[{i}], {_where(p)}: the mission "
                                     f"cannot be flown")
        legs = list(zip(range(1, n + 1), range(2, n + 1)))
        if str(q["repeat"]).strip().lower() in ("true", "1"):
            legs.append((n, 1))
        for a, b in legs:
            (x1, y1), (x2, y2) = pts[a - 1], pts[b - 1]
            for i, p in slots:
                if isinstance(p, (Line, Segment)) and crosses(p, x1, y1, x2, y2):
                    raise ValueError(f"the leg wp[{a}]-wp[{b}] ({x1:g}, {y1:g})-({x2:g}, {y2:g}) ft crosses map[{i}], "
                                     f"{_where(p)}: the path runs through a wall")
        what = "the planned path"
    else:
        what = _survey(q)
    pts = _samples(path, 0.1)
    for x, y in pts:
        for i, p in slots:
            if isinstance(p, Rectangle) and inside(p, x, y):
                raise ValueError(f"{what} reaches ({x:.2f}, {y:.2f}) ft, outside map[{i}], {_where(p)}")
    if int(q["path"]) == 1:
        for (x1, y1), (x2, y2) in zip(pts, pts[1:]):
            for i, p in slots:
                if isinstance(p, (Line, Segment)) and crosses(p, x1, y1, x2, y2):
                    raise ValueError(f"{what} crosses map[{i}], {_where(p)}, at ({x1:.2f}, {y1:.2f}) ft")
    if not math.isfinite(safety_distance):
        raise ValueError(f"safety_distance must be finite, got {safety_distance!r}")
