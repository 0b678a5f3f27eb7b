"""``auvnav build`` and ``auvnav run``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..cosim.paths import DEFAULT_BUILD_DIR, SYSTEMS_DIR
from . import UsageError, parse_set, run_parameters, system_path


def cmd_build(args) -> int:
    """Build the FMUs (FMI 2 into --out, FMI 3 into --out/fmi3) and pack every system with them."""
    from ..cosim import ssp
    from ..cosim.build import build_fmus, fmu_dir

    version = int(getattr(args, "fmi_version", 2) or 2)
    out = fmu_dir(Path(args.out), version)
    for name, path in sorted(build_fmus(out, fmi_version=version).items()):
        print(f"built {path}")
    folders = sorted(d for d in SYSTEMS_DIR.iterdir() if (d / "SystemStructure.ssd").exists())
    for folder in folders:
        print(f"packed {ssp.pack_system(folder, [out], out / f'{folder.name}.ssp')}")
    if getattr(args, "container", False):
        from ..cosim.container import build_container

        if version != 2:
            raise UsageError("--container packs FMI 2 FMUs (the container itself is FMI 3); drop --fmi-version 3")
        for folder in folders:
            print(f"container {build_container(folder, out / f'{folder.name}_container.fmu', build_dir=out, ensure=False)}")
    return 0


def print_summary(result, file=None, params: dict | None = None) -> dict:
    """Print the figures of merit of a navigation run and of a closed-loop mission
    (:func:`auvnav.metrics.run_summary`; ``params`` component -> {variable: value} give the
    guidance's path; nothing for other runs) and the timings to ``file`` (default: the
    current sys.stdout); returns the figures."""
    from ..metrics import run_summary

    file = file or sys.stdout

    t = result["time"]
    fig = run_summary(result, params)
    if fig:
        print(f"  start error             {fig['start_error']:.3f} ft", file=file)
        print(f"  RMS error after 1 scan  {fig['rms_after_1_scan']:.3f} ft  (t >= 9 s)", file=file)
        print(f"  RMS error after 2 scans {fig['rms_after_2_scans']:.3f} ft  (t >= 18 s)", file=file)
        print(f"  final error             {fig['final_error']:.3f} ft", file=file)
        settle = fig["settling_time"]
        print("  settling time           " + ("never" if settle != settle else f"{settle:.2f} s")
              + "  (the error's 1-s running median stays <= 0.3 ft from then on)", file=file)
        if "smoothed_track_distance_rms" in fig:
            print(f"  smoothed: RMS distance to the actual track after 1 scan "
                  f"{fig['smoothed_track_distance_rms']:.3f} ft", file=file)
    if "mission_path_length" in fig:
        print_mission(result, fig, file)
    m = result.meta
    if "wall_time" in m:
        print(f"  wall time {m['wall_time']:.2f} s for {t[-1] - t[0]:g} s simulated "
              f"({len(t) - 1} steps of {m['step_size']:g} s): real-time factor {m['real_time_factor']:.0f}x",
              file=file)
    return fig


def _guided_on(result) -> str:
    """Which position the guidance's x input follows (this step's or, Jacobi, the previous one's)."""
    if "guidance.x" not in result:
        return "its x, y inputs"
    g = result["guidance.x"][1:]
    for column, what in (("vehicle.x", "the true position"), ("navigator.x", "the estimate"),
                         ("smoother.x", "the smoothed estimate")):
        if column in result:
            c = result[column]
            if np.array_equal(g, c[1:]) or np.array_equal(g, c[:-1]):
                return what
    return "its x, y inputs"


def print_mission(result, fig: dict, file=None) -> None:
    """Print the closed-loop mission's figures of merit (the ``mission_*`` of
    :func:`auvnav.metrics.run_summary`)."""
    file = file or sys.stdout
    f = {k[len("mission_"):]: v for k, v in fig.items() if k.startswith("mission_")}
    print(f"  mission (guided on {_guided_on(result)}):", file=file)
    print(f"  cross-track error on the legs  RMS {f['cross_track_rms']:.3f} ft, max {f['cross_track_max']:.3f} ft"
          "  (actual track against the planned path, t >= 9 s)", file=file)
    print(f"  navigation error               RMS {f['navigation_rms']:.3f} ft, max {f['navigation_max']:.3f} ft"
          "  (t >= 9 s)", file=file)
    if f["min_clearance"] == f["min_clearance"]:
        print(f"  minimum clearance              {f['min_clearance']:.3f} ft  (from the true world)", file=file)
    mt, closed = f["mission_time"], f["path_closed"]
    print("  mission time                   " + ("not completed" if mt != mt else f"{mt:.1f} s")
          + f"  (path of {f['path_length']:.1f} ft" + (", first lap)" if closed else ")"), file=file)
    print(f"  path completed                 {f['path_completed']:.2f}" + (" laps" if closed else ""), file=file)


def cmd_run(args) -> int:
    from ..cosim import ssp
    from ..cosim.build import ensure_fmus
    from ..cosim.master import CosimError, simulate_system

    path = system_path(args.system)
    system = ssp.read_system(path)
    out = Path(args.out) if args.out else Path("out") / system.name
    build_dir = Path(args.build_dir)
    version = int(getattr(args, "fmi_version", 2) or 2)
    if path.suffix != ".ssp":
        from ..cosim.build import fmu_dir

        ensure_fmus(fmu_dir(build_dir, version), fmi_version=version)
    overrides = parse_set(args.set)
    params = run_parameters(system, overrides)
    if args.seed is not None:
        for comp in params.values():
            if "seed" in comp:
                comp["seed"] = args.seed
    print(f"running {system.name} ({path}) with {args.algorithm}"
          + (f", seed {args.seed}" if args.seed is not None else ""), flush=True)
    try:
        result = simulate_system(system, build_dir=build_dir, algorithm=args.algorithm, stop_time=args.stop_time,
                                 step_size=args.step_size, parameters=overrides, seed=args.seed,
                                 fmi_version=version)
    except CosimError as e:
        if e.result is not None and len(e.result):
            csv = e.result.to_csv(out / "results.csv")
            print(f"error: {e}\n(partial results up to t = {e.result.time[-1]:g} s written to {csv})", file=sys.stderr)
            if "stop" in e.result.meta:       # a collision: the run up to it is a result too
                print_summary(e.result, params=params)
        else:
            print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"wrote {result.to_csv(out / 'results.csv')}")
    print_summary(result, params=params)
    if not args.no_plots:
        from ..viz import run_figures

        for p in run_figures(result, params, out, system.name):
            print(f"wrote {p}")
    return 0


def register(sub) -> None:
    b = sub.add_parser("build", help="build every FMU and pack every system into an .ssp")
    b.add_argument("--out", default=str(DEFAULT_BUILD_DIR), help="output folder (default: build/)")
    b.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="FMI 2.0 (pythonfmu, into OUT/) or FMI 3.0 (pythonfmu3, into OUT/fmi3/); default 2")
    b.add_argument("--container", action="store_true",
                   help="also pack each system into one container FMU, OUT/<system>_container.fmu (fmpy container)")
    b.set_defaults(func=cmd_build)

    r = sub.add_parser("run", help="co-simulate a system, write results.csv and plots")
    r.add_argument("system", nargs="?", help="system folder, .ssd or .ssp, or a name in systems/ (default: pool)")
    r.add_argument("--out", help="output folder (default: out/<system>)")
    r.add_argument("--stop-time", type=float, help="override the SSD's DefaultExperiment stopTime [s]")
    r.add_argument("--step-size", type=float, help="override the SSD's step size [s]")
    r.add_argument("--seed", type=int, help="seed of every noise source (every component's 'seed' parameter)")
    r.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE", help="set a parameter (repeatable)")
    r.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="master algorithm (default: gauss-seidel, the SIMULINK diagram's order)")
    r.add_argument("--build-dir", default=str(DEFAULT_BUILD_DIR), help="where the FMUs are built (default: build/)")
    r.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="run a system folder with the FMI 3.0 FMUs of BUILD_DIR/fmi3/ (built as needed); default 2")
    r.add_argument("--no-plots", action="store_true", help="write results.csv only")
    r.set_defaults(func=cmd_run)
