"""The frame of the sonar's bearing: the body-fixed head turned by the compass (the default), or
the inertial bearing of the thesis's listings (App. B), as the Sonar's, Navigator's and
EkfNavigator's ``bearing_frame`` parameter says. Plain Python: the EkfNavigator FMU needs no
numpy."""

from __future__ import annotations

BODY, INERTIAL = 0, 1


def bearing_frame(value) -> bool:
    """True for the inertial bearing (``bearing_frame`` 1), False for body axes (0); ValueError else."""
    if value not in (BODY, INERTIAL):
        raise ValueError(f"bearing_frame must be 0 (body axes) or 1 (inertial axes), got {value!r}")
    return value == INERTIAL
