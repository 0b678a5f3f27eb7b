"""Host-side declarations of the Navigator FMU (auvnav.cosim.models): its initialization check
and its reference outputs. The FMU does not bundle this file."""

from __future__ import annotations

import struct
from collections import OrderedDict

#: the recorded inputs: the pool chain's sonar and on-board measurements
REFERENCE_INPUTS = {"range": "sonar.range", "bearing": "sonar.bearing", "speed": "vehicle.speed_measured",
                    "heading": "vehicle.heading_measured"}
REFERENCE_OUTPUTS = ("x", "y", "border_x", "border_y", "correction")


def reference_outputs(inputs, step):
    """The LMS estimator (Eq. 2.11) with the default parameters, stepped as the slave steps."""
    import numpy as np

    from auvnav.navigator import LmsNavigator

    nav = LmsNavigator.from_parameters({})
    bx, by = nav.x, nav.y
    rows = []
    for k in range(len(inputs["range"])):
        if k:
            nav.update(inputs["range"][k], inputs["bearing"][k], inputs["speed"][k], inputs["heading"][k], step)
            if not np.isnan(nav.tip_x):
                bx, by = nav.tip_x, nav.tip_y
        rows.append((nav.x, nav.y, bx, by, nav.correction))
    return rows


#: verdicts of :func:`lms_gain_check` in this process (a sweep's worker), keyed by the exact values
#: it read and the step, oldest first: a sweep runs the same parameter set for every seed
_VERDICTS: "OrderedDict[bytes, str | None]" = OrderedDict()
VERDICTS_KEPT = 1024
_MISSING = object()


def _exact_key(step: float, values) -> bytes:
    """The step and the values read, bit for bit (-0.0 is not 0.0; ints and bools as the exact
    floats they are: FMI Integers are 32-bit)."""
    return struct.pack(f"<{1 + len(values)}d", step, *values)


def lms_gain_check(component: str, read, step: float):
    """The Navigator's gain against :func:`auvnav.stability.lms_gain_limit` for the run's step
    (velocity-measured mode; mode 1's two-gain loop has no such one-line bound). The verdict is a
    function of the values read (mode, mu, lambda, the map's slots) and the step only: it is kept
    per process by those exact values (:data:`_VERDICTS`), so each parameter set of a sweep
    evaluates the map's gradient once, and any other value, in any slot, is checked anew."""
    from auvnav.environment import SLOTS

    mode = int(read("mode"))
    if mode != 0:
        return None
    mu, lam = float(read("mu")), float(read("lambda"))
    try:
        slots = [(int(read(f"map[{i}].kind")), *(float(read(f"map[{i}].{k}")) for k in "abcd"))
                 for i in range(1, SLOTS + 1)]
    except (KeyError, ValueError):
        return None            # no map to check (the FMU reports a bad map itself)
    key = _exact_key(step, [mode, mu, lam, *(v for slot in slots for v in slot)])
    verdict = _VERDICTS.get(key, _MISSING)
    if verdict is not _MISSING:
        try:
            _VERDICTS.move_to_end(key)
        except KeyError:       # another thread of the worker dropped it meanwhile
            pass
        return verdict
    verdict = _lms_gain_verdict(mu, lam, slots, step)
    _VERDICTS[key] = verdict
    while len(_VERDICTS) > VERDICTS_KEPT:
        try:
            _VERDICTS.popitem(last=False)
        except KeyError:
            break
    return verdict


def _lms_gain_verdict(mu: float, lam: float, slots, step: float):
    """The message of :func:`lms_gain_check` for these values (None: within the bound, or no
    bound to state)."""
    from auvnav.environment import make_primitive
    from auvnav.stability import NotStated, lms_gain_limit

    surfaces = []
    try:
        for i, (kind, *abcd) in enumerate(slots, 1):
            label = f"map[{i}]"
            surfaces.append((label, make_primitive(kind, *abcd, label=label)))
        lim = lms_gain_limit(surfaces, lam, step)
    except (NotStated, ValueError, KeyError):
        return None            # no bound to state (the FMU reports a bad map itself)
    if mu <= lim.limit:
        return None
    return (f"mu = {mu:g} is far past the LMS stability bound for the step of {step:g} s: "
            f"Ts mu max|grad V|^2 = {lim.loop_gain(mu):.3g} (stable below 2, refused above 8); "
            f"mu <= {lim.limit:.4g} (linear bound {lim.bound:.4g}; max |grad V| = {lim.gradient:.4g} 1/ft "
            f"on {lim.where}, lambda = {lam:g}; auvnav.stability)")


INITIALIZATION_CHECKS = [lms_gain_check]
