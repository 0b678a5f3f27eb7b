"""``auvnav identify RESULTS.csv``: the vehicle's parameters from a run (PARAMEST.m, Appendix A)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from . import UsageError

COLUMNS = {"speed": "vehicle.v", "rpm": "vehicle.rpm_applied", "rate": "vehicle.r",
           "rudder": "vehicle.rudder_applied"}


def identify_file(path, columns: dict | None = None, keep_history: bool = False) -> dict:
    """{"speed": ArxFit, "heading_rate": ArxFit, "columns": ..., "file": ...} of a results CSV."""
    from ..cosim.results import Result
    from ..identify import identify_vehicle

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no such results file")
    cols = {**COLUMNS, **(columns or {})}
    try:
        result = Result.read_csv(path)
    except ValueError as e:
        raise ValueError(f"{path}: cannot read the results: {e}") from None
    missing = [c for c in cols.values() if c not in result]
    if missing:
        have = ", ".join(n for n in result.columns if n.startswith("vehicle.")) or "none"
        raise ValueError(f"{path}: no column {', '.join(repr(m) for m in missing)} (vehicle columns: {have}); "
                         f"run with --record {' --record '.join(missing)} (or the identification system), or "
                         f"name the columns with --speed/--rpm/--rate/--rudder")
    try:
        fits = identify_vehicle(result.time, result[cols["speed"]], result[cols["rpm"]], result[cols["rate"]],
                                result[cols["rudder"]], keep_history=keep_history)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    return {**fits, "columns": cols, "file": str(path), "time": result.time}


def _plot(fits: dict, out: Path) -> Path:
    """PARAMEST.m's Fig. A.2: the discrete parameters against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = fits["time"][1:]
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for row, key in enumerate(("speed", "heading_rate")):
        hist = fits[key].history
        for col, (i, name) in enumerate(((0, "a"), (1, "b"))):
            ax = axes[row][col]
            ax.plot(t[:len(hist)], [h[i] for h in hist], color="tab:blue")
            ax.set(title=f"{key.replace('_', ' ')}: discrete {name}", xlabel="time (s)")
            ax.grid(True, alpha=0.3)
    fig.suptitle("RLS parameter trajectories (PARAMEST.m, Fig. A.2)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def cmd_identify(args) -> int:
    """Print a1, b1, a2, b2; a channel the run did not excite gets a warning instead of numbers
    (and exit status 1)."""
    from ..identify import EXCITATION_LIMIT

    columns = {k: getattr(args, k) for k in COLUMNS if getattr(args, k)}
    fits = identify_file(args.results, columns, keep_history=bool(args.plot))
    s, h = fits["speed"], fits["heading_rate"]
    values = {"a1": s.a_c, "b1": s.b_c, "a2": h.a_c, "b2": h.b_c}
    c = fits["columns"]
    idle = []
    for fit, what, names, inp in ((s, "speed channel", "a1 and b1", c["rpm"]),
                                  (h, "heading-rate channel", "a2 and b2", c["rudder"])):
        if not fit.excited:
            idle.append(what)
            print(f"warning: {fits['file']}: the {what} was not excited: the condition number of its regression "
                  f"is {fit.condition:.3g} (above {EXCITATION_LIMIT:g}), so {names} are not identified from this "
                  f"run; vary {inp} (or start from rest)", file=sys.stderr)
    if args.json:
        print(json.dumps({**{k: (None if v != v else v) for k, v in values.items()}, "ts": s.ts, "samples": s.samples,
                          "discrete": {"speed": [s.a, s.b], "heading_rate": [h.a, h.b]},
                          "condition": {"speed": s.condition, "heading_rate": h.condition},
                          "not_excited": idle, "columns": c}, indent=1))
    else:
        print(f"{fits['file']}: {s.samples} RLS updates per channel, Ts = {s.ts:g} s, P0 = 1000 I")
        print(f"  speed        {c['speed']} <- {c['rpm']}: discrete a = {s.a:.8g}, b = {s.b:.8g}, "
              f"condition {s.condition:.3g}")
        print(f"  heading rate {c['rate']} <- {c['rudder']}: discrete a = {h.a:.8g}, b = {h.b:.8g}, "
              f"condition {h.condition:.3g}")
        for name, value, unit in (("a1", s.a_c, "1/s"), ("b1", s.b_c, "ft/s2/rpm"), ("a2", h.a_c, "1/s"),
                                  ("b2", h.b_c, "1/s2")):
            print(f"{name} = " + (f"{value:.6g} {unit}" if value == value else "not identified (channel not excited)"))
    if args.plot:
        print(f"wrote {_plot(fits, Path(args.plot))}", file=sys.stderr if args.json else sys.stdout)
    return 1 if idle else 0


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
