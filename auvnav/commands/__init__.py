"""Subcommands of ``auvnav``: each module defines ``register(subparsers)`` (see auvnav.cli)."""

from __future__ import annotations

import math
from pathlib import Path

from ..cosim.paths import SYSTEMS_DIR


class UsageError(Exception):
    """A command-line argument that does not make sense; exit status 2."""


def parse_set(items) -> dict:
    """["component.variable=value", ...] -> {"component.variable": "value"}."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        comp, dot, var = key.strip().partition(".")
        expected = "expected component.variable=value"
        if not sep or not dot:
            raise UsageError(f"--set {item}: {expected}")
        if not comp:
            raise UsageError(f"--set {item}: no component before '.{var}'; {expected}")
        if not var:
            raise UsageError(f"--set {item}: no variable after '{comp}.'; {expected}")
        out[key.strip()] = value.strip()
    return out


def check_components(system, flag: str, keys) -> None:
    """UsageError naming the option ``flag`` for the first "component.variable" key whose
    component the system does not have."""
    for key in keys:
        comp = key.partition(".")[0]
        if comp not in system.components:
            raise UsageError(f"{flag} {key}: {system.name} has no component '{comp}' "
                             f"(components: {', '.join(system.components)})")


def system_path(arg: str | None) -> Path:
    """A system argument: a folder, .ssd or .ssp, or the name of a folder of systems/."""
    if arg is None:
        return SYSTEMS_DIR / "pool"
    p = Path(arg)
    if not p.exists() and (SYSTEMS_DIR / arg).exists():
        p = SYSTEMS_DIR / arg
    if not p.exists():
        known = sorted(d.name for d in SYSTEMS_DIR.iterdir() if (d / "SystemStructure.ssd").is_file())
        raise UsageError(f"{arg}: no such system folder, .ssd or .ssp (systems: {', '.join(known)})")
    return p


def number(s):
    """A --set value as float when it is a number, else the string."""
    try:
        v = float(s)
        return v if math.isfinite(v) else s
    except (TypeError, ValueError):
        return s


def run_parameters(system, overrides: dict) -> dict:
    """component -> {variable: value}: the system's parameter bindings with --set applied."""
    params = {c: {k: v for k, (_, v) in p.items()} for c, p in system.parameters.items()}
    for key, value in overrides.items():
        comp, _, var = key.partition(".")
        params.setdefault(comp, {})[var] = number(value)
    return params
