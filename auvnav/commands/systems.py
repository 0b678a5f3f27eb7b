"""``auvnav systems`` (the systems of the package, a line each) and ``auvnav show SYSTEM`` (its
components and their FMUs, connections, parameters and what it reproduces)."""

from __future__ import annotations

import textwrap

from . import UsageError, system_path


def _value(v) -> str:
    """A parameter value as the .ssv writes it: 50, 0.0225, 1e-06, true, a string in quotes."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        text = repr(v)
        return text[:-2] if text.endswith(".0") else text
    if isinstance(v, str):
        return repr(v)
    return str(v)


def cmd_systems(args) -> int:
    from ..cosim.catalog import card, system_folders

    folders = system_folders()
    width = max((len(f.name) for f in folders), default=0)
    for folder in folders:
        print(f"{folder.name:<{width}}  {card(folder).title}")
    print(f"({len(folders)} systems; `auvnav show ID` for one, `auvnav run ID` to run it)")
    return 0


def cmd_show(args) -> int:
    from ..cosim import ssp
    from ..cosim.catalog import card

    path = system_path(args.system)
    try:
        c = card(path)
    except ssp.SspError as e:
        raise UsageError(str(e)) from None
    system = c.system
    print(f"{c.id}: {c.title}" if c.title else c.id)
    print(f"  {path}")
    if c.about:
        print()
        print(textwrap.fill(c.about, width=100, initial_indent="  ", subsequent_indent="  "))
    print(f"\ncomponents ({len(c.components)}):")
    width = max(len(n) for n in c.components) if c.components else 0
    swidth = max(len(s) for s, _ in c.components.values()) if c.components else 0
    for name, (source, description) in c.components.items():
        print(f"  {name:<{width}}  {source:<{swidth}}  {description}".rstrip())
    print(f"\nconnections ({len(system.connections)}):")
    for conn in system.connections:
        print(f"  {conn}")
    n = sum(len(p) for p in system.parameters.values())
    print(f"\nparameters ({n}, from the parameter sets of the system; every other parameter is the FMU's default):")
    for comp, params in system.parameters.items():
        for var, (_, value) in params.items():
            print(f"  {comp}.{var} = {_value(value)}")
    start, stop, step = system.default_experiment
    parts = [f"start {_value(float(start))} s"]
    parts += [f"stop {_value(float(stop))} s"] if stop is not None else []
    parts += [f"step {_value(float(step))} s"] if step is not None else []
    print(f"\ndefault experiment: {', '.join(parts)}")
    return 0


def register(sub) -> None:
    s = sub.add_parser("systems", help="list the systems of the package, a line each: id and what it reproduces")
    s.set_defaults(func=cmd_systems)
    w = sub.add_parser("show", help="a system's components (with their FMUs), connections, parameters and "
                       "what it reproduces")
    w.add_argument("system", help="system folder, .ssd or .ssp, or a name in systems/")
    w.set_defaults(func=cmd_show)
