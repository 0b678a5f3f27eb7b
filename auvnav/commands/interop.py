"""``auvnav diagram``, ``auvnav container`` and ``auvnav export``: what an importing user needs."""

from __future__ import annotations

from pathlib import Path

from ..cosim.paths import DEFAULT_BUILD_DIR
from . import system_path


def cmd_diagram(args) -> int:
    from ..cosim import ssp
    from ..viz.diagram import draw_system

    path = system_path(args.system)
    system = ssp.read_system(path)
    out = Path(args.out) if args.out else Path("out") / system.name
    for p in draw_system(system, out):
        print(f"wrote {p}")
    return 0


def cmd_container(args) -> int:
    from ..cosim.container import build_container

    path = system_path(args.system)
    fmu = build_container(path, args.out, build_dir=args.build_dir)
    print(f"wrote {fmu}")
    return 0


def cmd_export(args) -> int:
    from ..cosim.export import export

    written = export(args.dir, build_dir=args.build_dir)
    for group in ("fmus", "systems", "native", "files"):
        for p in written[group]:
            print(f"wrote {p}")
    return 0


def register(sub) -> None:
    d = sub.add_parser("diagram", help="draw a system's block diagram from its .ssd (SVG and PNG)")
    d.add_argument("system", help="system folder, .ssd or .ssp, or a name in systems/")
    d.add_argument("--out", help="output folder (default: out/<system>); writes <system>_diagram.svg/.png")
    d.set_defaults(func=cmd_diagram)

    c = sub.add_parser("container", help="pack a system's FMUs and connections into one FMI 3 container FMU")
    c.add_argument("system", help="system folder, .ssd or .ssp, or a name in systems/")
    c.add_argument("--out", help="the FMU to write (default: <build-dir>/<system>_container.fmu)")
    c.add_argument("--build-dir", default=str(DEFAULT_BUILD_DIR),
                   help="where the FMUs are built (default: build/)")
    c.set_defaults(func=cmd_container)

    e = sub.add_parser("export", help="FMUs, .ssp archives, requirements.txt and an importing guide in DIR")
    e.add_argument("dir", metavar="DIR", help="output folder")
    e.add_argument("--build-dir", default=str(DEFAULT_BUILD_DIR),
                   help="where the FMUs are built (default: build/)")
    e.set_defaults(func=cmd_export)
