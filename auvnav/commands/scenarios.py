"""``auvnav plot-map SYSTEM`` (the potential function of a system's map, Fig. 2.1/2.2, 3.9,
4.1/4.2, 4.7/4.8) and ``auvnav correction --lambda L --mu M`` (CORRCALC.m, Fig. 2.5).

The figures of merit of the scenario readmes and tests are :func:`auvnav.metrics.figures_of_merit`.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from . import UsageError, run_parameters, system_path

from ..metrics import SCAN, THRESHOLD, figures_of_merit  # noqa: F401  (re-exported)


def _map_of(system_arg, overrides):
    from ..cosim import ssp
    from ..viz.navigation import environments

    path = system_path(system_arg)
    try:
        system = ssp.read_system(path)
    except Exception as e:  # one line, never a traceback
        raise UsageError(f"{path}: {e}")
    params = run_parameters(system, overrides)
    world, map_ = environments(params)
    if map_ is None:
        raise UsageError(f"{path}: navigator map parameters do not describe a map")
    nav = {**params.get("navigator", {})}
    return system, params, world, map_, nav


def cmd_plot_map(args) -> int:
    from ..navigator import DEFAULTS
    from ..viz.maps import map_figures
    from . import parse_set

    system, params, world, map_, nav = _map_of(args.system, parse_set(args.set))
    q = {**DEFAULTS, **nav}
    lam = float(args.lam) if args.lam is not None else float(q["lambda"])
    mu = float(args.mu) if args.mu is not None else float(q["mu"])
    out = Path(args.out) if args.out else Path("out") / system.name
    try:
        written = map_figures(map_, lam, mu, out, title=system.name, world=world, start=(q["x0"], q["y0"]),
                              step=args.step)
    except ValueError as e:
        raise UsageError(str(e))
    for p in written:
        print(f"wrote {p}")
    return 0


def correction_numbers(lam: float, mu: float, y: float = 6.0, span: float = 3.0, step: float = 0.005):
    """CORRCALC.m (flag 1, x-correction): the correction factor mu V dV/dx along y = ``y`` across
    the x = 12 ft wall of the 12 x 12 ft pool map (VGRAD.m), on [12 - span, 12 + span], and the width
    of the attractive region around the wall, taken as the distance between the correction's two
    extrema either side of it (between them the correction grows with the error, beyond them it
    fades away)."""
    from ..environment import Environment, Rectangle
    from ..potential import Potential

    if not (math.isfinite(lam) and lam > 0):
        raise UsageError(f"--lambda must be > 0, got {lam}")
    if not (math.isfinite(mu) and mu >= 0):
        raise UsageError(f"--mu must be >= 0, got {mu}")
    if not (math.isfinite(span) and span > 0):
        raise UsageError(f"--span must be > 0, got {span}")
    pot = Potential(Environment([Rectangle(0.0, 0.0, 12.0, 12.0)]), lam)
    x = np.arange(12.0 - span, 12.0 + span + step / 2, step)
    v, vx, _ = pot.value_and_gradient(x, np.full_like(x, y))
    corr = mu * v * vx
    inside, outside = x <= 12.0, x >= 12.0
    i_in = int(np.argmax(np.abs(np.where(inside, corr, 0.0))))
    i_out = int(np.argmax(np.abs(np.where(outside, corr, 0.0))))
    width = float(x[i_out] - x[i_in])
    return x, corr, {"lambda": lam, "mu": mu, "peak_correction": float(np.max(np.abs(corr))), "width": width,
                     "peak_at": (float(x[i_in]), float(x[i_out]))}


def width_curve(lams, span: float = 6.0):
    """Attractive-region width against lambda (Fig. 2.5) across the pool's x = 12 wall at y = 6."""
    return np.array([correction_numbers(float(l), 1.0, span=span, step=min(0.002, 1e-4 * float(l)))[2]["width"]
                     for l in lams])


def cmd_correction(args) -> int:
    from ..viz.maps import correction_figure

    x, corr, num = correction_numbers(args.lam, args.mu, span=args.span)
    lams = np.geomspace(1.0, 2000.0, 25)
    widths = width_curve(lams)
    print(f"lambda {num['lambda']:g}, mu {num['mu']:g} (across the x = 12 ft wall of the 12 x 12 ft pool map, y = 6 ft)")
    print(f"  peak correction mu V dV/dx  {num['peak_correction']:.4g} ft/s at x = {num['peak_at'][0]:.2f} / {num['peak_at'][1]:.2f} ft")
    print(f"  width of the attractive region  {num['width']:.3f} ft  (between the correction's extrema)")
    print("  lambda -> width [ft]: " + ", ".join(f"{l:.3g}: {w:.3f}" for l, w in zip(lams[::4], widths[::4])))
    out = Path(args.out) if args.out else Path("out") / "correction"
    for p in correction_figure(x, corr, num, lams, widths, out):
        print(f"wrote {p}")
    return 0


def _number(s):
    try:
        return float(s)
    except ValueError:
        raise UsageError(f"expected a number, got {s!r}")


def register(sub) -> None:
    p = sub.add_parser("plot-map", help="draw a system's potential function: 3-D surface, contours with the attractive field")
    p.add_argument("system", help="system folder, .ssd or .ssp, or a name in systems/")
    p.add_argument("--out", help="output folder (default: out/<system>)")
    p.add_argument("--lambda", dest="lam", type=_number, help="override the navigator's lambda")
    p.add_argument("--mu", dest="mu", type=_number, help="override the navigator's mu (scales the vector field)")
    p.add_argument("--step", type=_number, default=None, help="grid step [ft] (default: 1/150 of the plotted span)")
    p.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE", help="set a parameter (repeatable)")
    p.set_defaults(func=cmd_plot_map)

    c = sub.add_parser("correction", help="CORRCALC.m: correction factor across a wall and width of the attractive region")
    c.add_argument("--lambda", dest="lam", type=_number, required=True, help="lambda of the potential function")
    c.add_argument("--mu", dest="mu", type=_number, required=True, help="correction gain mu [1/s]")
    c.add_argument("--span", type=_number, default=3.0, help="plot +- span ft around the wall (default 3)")
    c.add_argument("--out", help="output folder (default: out/correction)")
    c.set_defaults(func=cmd_correction)
