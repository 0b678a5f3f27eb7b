"""``auvnav build`` and ``auvnav run``."""

from __future__ import annotations

import sys
from pathlib import Path

from ..cosim.paths import DEFAULT_BUILD_DIR, SYSTEMS_DIR
from . import UsageError, parse_set, run_parameters, system_path


def cmd_build(args) -> int:
    """Build the FMUs (FMI 2 into --out, FMI 3 into --out/fmi3) and pack every system with them."""
    from ..cosim import ssp
    from ..cosim.build import build_fmus, fmu_dir

    version = int(getattr(args, "fmi_version", 2) or 2)
    out = fmu_dir(Path(args.out), version)
    folders = sorted(d for d in SYSTEMS_DIR.iterdir() if (d / "SystemStructure.ssd").exists())
    if getattr(args, "native", False):
        return _build_native(args, version, out, folders)
    for name, path in sorted(build_fmus(out, fmi_version=version).items()):
        print(f"built {path}")
    for folder in folders:
        print(f"packed {ssp.pack_system(folder, [out], out / f'{folder.name}.ssp')}")
    if getattr(args, "container", False):
        from ..cosim.container import build_container

        if version != 2:
            raise UsageError("--container packs FMI 2 FMUs (the container itself is FMI 3); drop --fmi-version 3")
        for folder in folders:
            print(f"container {build_container(folder, out / f'{folder.name}_container.fmu', build_dir=out, ensure=False)}")
    return 0


def _build_native(args, version, out, folders) -> int:
    """--native: the C FMUs into OUT/native (FMI 3: OUT/fmi3/native), every system packed there with
    them (the other components' Python FMUs from OUT)."""
    from ..cosim import ssp
    from ..cosim.native import build_native_fmus, native_dir

    if getattr(args, "container", False):
        raise UsageError("--container packs the Python FMUs; drop --native")
    for name, path in sorted(build_native_fmus(Path(args.out), version).items()):
        print(f"built {path}")
    nat = native_dir(Path(args.out), version)
    for folder in folders:
        print(f"packed {ssp.pack_system(folder, [nat, out], nat / f'{folder.name}.ssp')}")
    return 0


def print_summary(result, file=None) -> dict:
    """Print the figures of merit of a navigation run (:func:`auvnav.metrics.run_summary`; nothing
    for other runs) and the timings to ``file`` (default: sys.stdout as it is at the call, so a
    caller that redirects it, a test's capture, gets the text); returns the figures."""
    file = file if file is not None else sys.stdout
    from ..metrics import run_summary

    t = result["time"]
    fig = run_summary(result)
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
    m = result.meta
    if "wall_time" in m:
        print(f"  wall time {m['wall_time']:.2f} s for {t[-1] - t[0]:g} s simulated "
              f"({len(t) - 1} steps of {m['step_size']:g} s): real-time factor {m['real_time_factor']:.0f}x",
              file=file)
    return fig


def cmd_run(args) -> int:
    from ..cosim import ssp
    from ..cosim.build import ensure_fmus
    from ..cosim.master import CosimError, simulate_system

    path = system_path(args.system)
    system = ssp.read_system(path)
    out = Path(args.out) if args.out else Path("out") / system.name
    build_dir = Path(args.build_dir)
    version = int(getattr(args, "fmi_version", 2) or 2)
    fmu_dirs = []
    if path.suffix != ".ssp":
        from ..cosim.build import fmu_dir

        ensure_fmus(fmu_dir(build_dir, version), fmi_version=version)
        names_native = any("/native/" in f"/{c.source}" for c in system.components.values())
        if getattr(args, "native", False) or names_native:
            from ..cosim.native import ensure_native_fmus, native_dir

            ensure_native_fmus(build_dir, version)
            if getattr(args, "native", False):
                fmu_dirs = [native_dir(build_dir, version)]
    elif getattr(args, "native", False):
        raise UsageError(f"{path}: --native takes the FMUs of a system folder; a packed .ssp runs the FMUs "
                         f"inside it (pack one with native FMUs: auvnav build --native)")
    overrides = parse_set(args.set)
    print(f"running {system.name} ({path}) with {args.algorithm}"
          + (f", seed {args.seed}" if args.seed is not None else "")
          + (", native FMUs where there are" if fmu_dirs else ""), flush=True)
    try:
        result = simulate_system(system, build_dir=build_dir, algorithm=args.algorithm, stop_time=args.stop_time,
                                 step_size=args.step_size, parameters=overrides, seed=args.seed,
                                 fmi_version=version, fmu_dirs=fmu_dirs)
    except CosimError as e:
        if e.result is not None and len(e.result):
            csv = e.result.to_csv(out / "results.csv")
            print(f"error: {e}\n(partial results up to t = {e.result.time[-1]:g} s written to {csv})", file=sys.stderr)
        else:
            print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"wrote {result.to_csv(out / 'results.csv')}")
    print_summary(result)
    if not args.no_plots:
        from ..viz import run_figures

        params = run_parameters(system, overrides)
        if args.seed is not None:
            for comp in params.values():
                if "seed" in comp:
                    comp["seed"] = args.seed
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
    b.add_argument("--native", action="store_true",
                   help="build the C FMUs (no Python at run time) into OUT/native/ (FMI 3: OUT/fmi3/native/) with cc, "
                        "and pack every system there with them")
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
    r.add_argument("--native", action="store_true",
                   help="take the Vehicle, Sonar, Navigator and Smoother from the native (C) FMUs of BUILD_DIR/native/ "
                        "(built as needed with cc); the other components stay Python")
    r.add_argument("--no-plots", action="store_true", help="write results.csv only")
    r.set_defaults(func=cmd_run)
