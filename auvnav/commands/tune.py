"""``auvnav tune``: a parameter grid over every seed on Dask, the best cell, an optional
refinement, tune.csv, best.ssv and the heat map (auvnav.cosim.tune)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..cosim.paths import DEFAULT_BUILD_DIR
from . import UsageError, check_components, parse_set, system_path


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf"
    if math.isnan(x):
        return "-"
    return f"{x:.4g}"


def cmd_tune(args) -> int:
    from ..cosim import ssp
    from ..cosim.build import ensure_fmus
    from ..cosim.sweep import SweepError, combinations
    from ..cosim.tune import OBJECTIVES, TuneError, expand_grid, run_tune

    path = system_path(args.system)
    system = ssp.read_system(path)
    if args.seeds < 1:
        raise UsageError(f"--seeds must be >= 1, got {args.seeds}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise UsageError("give --workers (a local cluster) or --scheduler (an existing one), not both")
    if args.objective not in OBJECTIVES:
        raise UsageError(f"--objective {args.objective}: expected one of {', '.join(OBJECTIVES)}")
    if args.refine == 1 or args.refine < 0:
        raise UsageError(f"--refine must be 0 (none) or >= 2 points per parameter, got {args.refine}")
    if not args.grid:
        raise UsageError("nothing to tune: give at least one --grid component.variable=v1,v2,... "
                         "(or =log:A:B:N, =lin:A:B:N)")
    try:
        grid = expand_grid(args.grid)
    except TuneError as e:
        raise UsageError(str(e)) from None
    fixed = parse_set(args.set)
    both = sorted(set(grid) & set(fixed))
    if both:
        raise UsageError(f"{', '.join(both)}: both in --grid and in --set")
    check_components(system, "--grid", grid)
    check_components(system, "--set", fixed)
    out = Path(args.out) if args.out else Path("out") / f"tune-{system.name}"
    build_dir = Path(args.build_dir)
    if path.suffix != ".ssp":
        ensure_fmus(build_dir)
    seeds = list(range(args.seed_start, args.seed_start + args.seeds))
    n = len(combinations(grid))
    where = f"scheduler {args.scheduler}" if args.scheduler else f"{args.workers or 'one per CPU'} local workers"
    print(f"tuning {system.name}: {n} cell(s) x {len(seeds)} seed(s) = {n * len(seeds)} runs on {where}, "
          f"objective {args.objective} (lower is better)"
          + (f", then {args.refine} points per parameter around the best cell" if args.refine else ""), flush=True)
    try:
        tune = run_tune(path, seeds=seeds, grid=grid, objective=args.objective, refine=args.refine,
                        workers=args.workers, scheduler=args.scheduler, out_dir=out, build_dir=build_dir,
                        stop_time=args.stop_time, progress=not args.no_progress, fixed=fixed)
    except SweepError as e:             # TuneError is one
        print(f"error: {e}", file=sys.stderr)
        return 1
    keys = list(grid)
    print(f"wrote {tune.tune_csv} ({len(tune.cells)} cells)")
    for p in tune.best_ssv:
        print(f"wrote {p}")
    width = max(12, *(len(k) + 2 for k in keys))
    print("  " + "".join(f"{k:>{width}s}" for k in keys) + f"  {'mean':>9s} {'std':>9s} {'ok':>6s}  rank")
    for c in sorted(tune.cells, key=lambda c: c.rank)[: args.show]:
        print("  " + "".join(f"{c.parameters[k]:>{width}s}" for k in keys)
              + f"  {_fmt(c.mean):>9s} {_fmt(c.std):>9s} {c.n_ok:>3d}/{c.n_runs:<3d} {c.rank:4d}"
              + ("  (refinement)" if c.stage == "refine" else ""))
    pinned = [c for c in tune.cells if all(k in tune.pinned and _same(c.parameters[k], tune.pinned[k])
                                           for k in keys)]
    if pinned:
        c = pinned[0]
        print(f"  pinned values ({', '.join(f'{k}={tune.pinned[k]}' for k in keys)}): mean {_fmt(c.mean)}, "
              f"rank {c.rank} of {len(tune.cells)}")
    if tune.best is None:
        print("no cell has a finite mean over its seeds (every cell has a failed or never-settling seed)",
              file=sys.stderr)
    else:
        b = tune.best
        print(f"best: {', '.join(f'{k}={b.parameters[k]}' for k in keys)}: {args.objective} mean {_fmt(b.mean)} "
              f"(std {_fmt(b.std)}, min {_fmt(b.min)}, max {_fmt(b.max)})")
    if not args.no_plots:
        from ..viz.tune import heat_map

        for stage, name in (("grid", "heatmap.png"), ("refine", "heatmap_refine.png")):
            if stage == "refine" and not tune.refined:
                continue
            p = heat_map(tune, stage, out / name, system.name)
            if p is not None:
                print(f"wrote {p}")
    failed = [r for s in tune.sweeps for r in s.rows if r["status"] == "failed"]
    for r in failed[:10]:
        label = ", ".join(f"{k}={r[k]}" for k in keys)
        print(f"  failed: {label}, seed {r['seed']}: {r['message']}", file=sys.stderr)
    if tune.interrupted:
        print(f"interrupted: the cells so far are in {tune.tune_csv}", file=sys.stderr)
        return 130
    if failed:
        print(f"{len(failed)} run(s) failed (see {out}/grid/runs.csv)", file=sys.stderr)
        return 1
    return 0 if tune.best is not None else 1


def _same(a, b) -> bool:
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-12)
    except (TypeError, ValueError):
        return str(a) == str(b)


def register(sub) -> None:
    s = sub.add_parser("tune", help="tune parameters on a grid x seeds on Dask; tune.csv, best.ssv, heat map")
    s.add_argument("system", help="system folder, .ssd or .ssp, or a name in systems/")
    s.add_argument("--seeds", type=int, required=True, metavar="N", help="seeds per cell (S..S+N-1)")
    s.add_argument("--seed-start", type=int, default=1, metavar="S", help="first seed (default 1)")
    s.add_argument("--grid", action="append", metavar="COMPONENT.VARIABLE=V1,V2,...",
                   help="values of one parameter, or log:A:B:N / lin:A:B:N (repeatable; every combination is run)")
    s.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE",
                   help="hold a parameter at one value in every run (a scenario's variant; repeatable)")
    s.add_argument("--objective", default="rms_after_2_scans",
                   help="figure of merit to minimize, a column of runs.csv (default rms_after_2_scans)")
    s.add_argument("--refine", type=int, default=0, metavar="K",
                   help="then K values per numeric parameter between the best cell's neighbours (default 0: none)")
    s.add_argument("--workers", type=int, metavar="W", help="local cluster of W worker processes (default: one per CPU)")
    s.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask cluster (tcp://host:port)")
    s.add_argument("--out", help="output folder (default: out/tune-<system>)")
    s.add_argument("--stop-time", type=float, help="override the SSD's stopTime [s]")
    s.add_argument("--build-dir", default=str(DEFAULT_BUILD_DIR), help="where the FMUs are built (default: build/)")
    s.add_argument("--show", type=int, default=10, metavar="N", help="print the N best cells (default 10)")
    s.add_argument("--no-plots", action="store_true", help="no heat map")
    s.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    s.set_defaults(func=cmd_tune)
