"""Line-of-sight path following: the heading that steers the vehicle onto the path.

For the element being flown (a leg or a turn of :mod:`auvnav.path`) with path heading psi_p at
the point nearest to the vehicle and cross-track error e (positive left of the path),

    psi_d = psi_p - atan(e / Delta)

aims at a point ``lookahead`` Delta ft ahead on the path (the lookahead-based LOS steering law
of Fossen, Breivik and Skjetne 2003, "Line-of-sight path following of underactuated marine
craft", IFAC MCMC): far from the path the vehicle heads straight for it, near it the heading
turns smoothly into the path's. On a turn of radius R flown at speed v the path heading turns at
r_p = v / R, returned as the feedforward rate for the autopilot.

The element switches when the along-track distance reaches its end; a closed path starts again at
element 0 (a lap), an open one is complete after its last element.
"""

from __future__ import annotations

import math

from .path import Path


class LineOfSight:
    """Follows a :class:`~auvnav.path.Path`: the current element, laps flown, completion."""

    def __init__(self, path: Path, lookahead: float, speed: float):
        if not (math.isfinite(lookahead) and lookahead > 0.0):
            raise ValueError(f"lookahead must be > 0, got {lookahead!r}")
        self.path = path
        self.lookahead = float(lookahead)
        self.speed = float(speed)
        self.element = 0
        self.laps = 0
        self.complete = False
        # outputs of the latest update
        self.heading = 0.0          # psi_d [deg]
        self.rate = 0.0             # feedforward r_p [deg/s]
        self.cross_track = 0.0      # e [ft], + left of the path
        self.along = 0.0            # along-track distance on the element [ft]

    def update(self, x: float, y: float):
        """Locate (x, y) on the path (switching elements as their ends are passed) and set
        ``heading``, ``rate``, ``cross_track``, ``along``. Returns psi_d [deg]."""
        path = self.path
        n = len(path.elements)
        for _ in range(n + 1):       # at most one pass over the path per update
            e = path.elements[self.element]
            along, cross, tangent, turn = e.locate(x, y)
            if along < e.length or self.complete:
                break
            if self.element + 1 < n:
                self.element += 1
            elif path.closed:
                self.element = 0
                self.laps += 1
            else:
                self.complete = True
                break
        self.along, self.cross_track = along, cross
        self.heading = tangent - math.degrees(math.atan2(cross, self.lookahead))
        self.rate = turn * math.degrees(self.speed / e.radius) if turn else 0.0
        return self.heading

    @property
    def progress(self) -> float:
        """Distance flown along the path [ft], laps included (the along-track distance on the
        current element clipped to the element)."""
        e = self.path.elements[self.element]
        along = min(max(self.along, 0.0), e.length)
        return self.laps * self.path.length + self.path.offsets[self.element] + along

    def on_leg(self) -> bool:
        return self.path.is_leg(self.element)

    def get_state(self):
        return (self.element, self.laps, self.complete)

    def set_state(self, state) -> None:
        self.element, self.laps, self.complete = int(state[0]), int(state[1]), bool(state[2])
