"""Per-step stop conditions of a run: the vehicle hitting a true surface.

The Sonar holds the true world and outputs the vehicle's ``clearance`` (auvnav.collision); a
system that records it (a ``clearance`` output connector) stops at the first step where it is
below 0, with the message "vehicle hit <surface> at t = ... s": the surface named as the Sonar's
``world[i]`` slots describe it (auvnav.collision.surface_name), from its ``clearance_surface``
output, read from the FMU once at the stop.
"""

from __future__ import annotations

from ..collision import surface_name
from ..environment import SLOTS

CLEARANCE = "clearance"
SURFACE = "clearance_surface"


class CollisionStop:
    """Watches one component's recorded ``clearance`` output (index ``component``, ``output`` in
    the master's per-component output lists)."""

    def __init__(self, component: int, output: int, name: str, slots):
        self.component, self.output, self.name, self.slots = component, output, name, slots

    def hit(self, outs) -> bool:
        """True when the clearance of this communication point is below 0."""
        return outs[self.component][self.output] < 0.0

    def message(self, code: float | None, t: float) -> str:
        surface = surface_name(int(code), self.slots) if code is not None else "a surface"
        return f"vehicle hit {surface} at t = {t:.4f} s"


def collision_stop(components, values: dict) -> CollisionStop | None:
    """The stop condition for a run of ``components`` (the master's, with ``outputs`` and
    ``variables``) and parameter ``values`` (component -> {variable: value}); None when no
    component records a clearance."""
    for ci, c in enumerate(components):
        names = [p.name for p in c.outputs]
        if CLEARANCE not in names:
            continue
        params = values.get(c.name, {})

        def value(var, default=0.0):
            if var in params:
                return float(params[var])
            v = c.variables.get(var)
            return float(v.start) if v is not None and v.start is not None else default

        slots = [tuple(value(f"world[{i}].{f}") for f in ("kind", "a", "b", "c", "d")) for i in range(1, SLOTS + 1)]
        return CollisionStop(ci, names.index(CLEARANCE), c.name, slots)
    return None
