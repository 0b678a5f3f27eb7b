"""``auvnav identify RESULTS.csv``: the vehicle's parameters from a run (PARAMEST.m, Appendix A;
:func:`auvnav.cosim.identify.identify_file`, the figure :mod:`auvnav.viz.identify`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..cosim.identify import COLUMNS
from . import UsageError


def cmd_identify(args) -> int:
    from ..cosim.identify import identify_file

    if not Path(args.results).is_file():
        raise UsageError(f"{args.results}: no such results file")
    columns = {k: getattr(args, k) for k in COLUMNS if getattr(args, k)}
    fits = identify_file(args.results, columns, keep_history=bool(args.plot))
    s, h = fits["speed"], fits["heading_rate"]
    values = {"a1": s.a_c, "b1": s.b_c, "a2": h.a_c, "b2": h.b_c}
    if args.json:
        print(json.dumps({**values, "ts": s.ts, "samples": s.samples,
                          "discrete": {"speed": [s.a, s.b], "heading_rate": [h.a, h.b]},
                          "columns": fits["columns"]}, indent=1))
    else:
        c = fits["columns"]
        print(f"{fits['file']}: {s.samples} RLS updates per channel, Ts = {s.ts:g} s, P0 = 1000 I")
        print(f"  speed        {c['speed']} <- {c['rpm']}: discrete a = {s.a:.8g}, b = {s.b:.8g}")
        print(f"  heading rate {c['rate']} <- {c['rudder']}: discrete a = {h.a:.8g}, b = {h.b:.8g}")
        print(f"a1 = {s.a_c:.6g} 1/s")
        print(f"b1 = {s.b_c:.6g} ft/s2/rpm")
        print(f"a2 = {h.a_c:.6g} 1/s")
        print(f"b2 = {h.b_c:.6g} 1/s2")
    if args.plot:
        from ..viz.identify import parameter_trajectories

        print(f"wrote {parameter_trajectories(fits, args.plot)}", file=sys.stderr if args.json else sys.stdout)
    return 0


def register(sub) -> None:
    p = sub.add_parser("identify", help="identify the vehicle's a1, b1, a2, b2 from a run (PARAMEST.m)",
                       description="Recursive least squares (P0 = 1000 I) on first-order ARX models of the speed "
                                   "and heading-rate channels of a results.csv, converted to continuous time "
                                   "(zero-order hold): prints a1, b1, a2, b2 of v' = -a1 v + b1 rpm, "
                                   "r' = -a2 r + b2 rudder.")
    p.add_argument("results", help="results.csv of a run (auvnav run) with the vehicle's columns")
    p.add_argument("--speed", help=f"speed column (default {COLUMNS['speed']})")
    p.add_argument("--rpm", help=f"rpm column, the input applied over the last step (default {COLUMNS['rpm']})")
    p.add_argument("--rate", help=f"heading-rate column (default {COLUMNS['rate']})")
    p.add_argument("--rudder", help=f"rudder column, applied over the last step (default {COLUMNS['rudder']})")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", metavar="PNG", help="also draw the parameter trajectories (Fig. A.2) to PNG")
    p.set_defaults(func=cmd_identify)
