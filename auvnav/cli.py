"""The ``auvnav`` command: a thin layer over :mod:`auvnav.cosim` and :mod:`auvnav.plots`.

    auvnav build [--out DIR]                  build every FMU and pack every system to DIR/<system>.ssp
    auvnav run [SYSTEM] [--out DIR] ...       co-simulate a system (default: systems/pool), write
                                              results.csv and plots, print the figures of merit
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from .cosim.paths import DEFAULT_BUILD_DIR, SYSTEMS_DIR


class UsageError(Exception):
    pass


def _parse_set(items):
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or "." not in key:
            raise UsageError(f"--set {item}: expected component.variable=value")
        out[key.strip()] = value.strip()
    return out


def _system_path(arg: str | None) -> Path:
    if arg is None:
        return SYSTEMS_DIR / "pool"
    p = Path(arg)
    if not p.exists() and (SYSTEMS_DIR / arg).exists():
        p = SYSTEMS_DIR / arg      # `auvnav run harbour` works too
    if not p.exists():
        raise UsageError(f"{arg}: no such system folder, .ssd or .ssp (systems: "
                         f"{', '.join(sorted(d.name for d in SYSTEMS_DIR.iterdir() if d.is_dir()))})")
    return p


def cmd_build(args) -> int:
    from .cosim.build import build_fmus
    from .cosim import ssp

    out = Path(args.out)
    fmus = build_fmus(out)
    for name, path in sorted(fmus.items()):
        print(f"built {path}")
    for folder in sorted(d for d in SYSTEMS_DIR.iterdir() if (d / "SystemStructure.ssd").exists()):
        path = ssp.pack_system(folder, [out], out / f"{folder.name}.ssp")
        print(f"packed {path}")
    return 0


def _environments(params: dict):
    """The true world (sonar) and the modeled map (navigator) of a run, for the plots."""
    from .environment import Environment
    from . import navigator, sonar

    def env(component, prefix, defaults):
        if component not in params and component not in ("sonar", "navigator"):
            return None
        values = {**defaults, **{k: v[1] for k, v in params.get(component, {}).items()}}
        try:
            return Environment.from_slots(sonar.slots_from_parameters(values, prefix), prefix)
        except ValueError:
            return None

    return env("sonar", "world", sonar.DEFAULTS), env("navigator", "map", navigator.DEFAULTS)


def print_summary(result, file=sys.stdout) -> dict:
    from .metrics import summary, track_distance, rms_after

    t = result["time"]
    fig = {}
    if all(c in result for c in ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y")):
        fig = summary(t, result["vehicle.x"], result["vehicle.y"], result["navigator.x"], result["navigator.y"])
        print(f"  start error            {fig['start_error']:.3f} ft", file=file)
        print(f"  RMS error after 1 scan {fig['rms_after_1_scan']:.3f} ft   (t >= 9 s)", file=file)
        print(f"  RMS error after 2 scans {fig['rms_after_2_scans']:.3f} ft  (t >= 18 s)", file=file)
        print(f"  final error            {fig['final_error']:.3f} ft", file=file)
        if "smoother.x" in result:
            d = track_distance(result["vehicle.x"], result["vehicle.y"], result["smoother.x"], result["smoother.y"])
            fig["smoothed_track_distance_rms"] = rms_after(t, d, 9.0)
            print(f"  smoothed: RMS distance to the actual track after 1 scan "
                  f"{fig['smoothed_track_distance_rms']:.3f} ft", file=file)
    m = result.meta
    if "wall_time" in m:
        print(f"  wall time {m['wall_time']:.2f} s for {t[-1] - t[0]:g} s simulated "
              f"({len(t) - 1} steps of {m['step_size']:g} s): real-time factor {m['real_time_factor']:.0f}x",
              file=file)
    return fig


def cmd_run(args) -> int:
    from .cosim import ssp
    from .cosim.build import ensure_fmus
    from .cosim.master import CosimError, simulate_system

    path = _system_path(args.system)
    try:
        system = ssp.read_system(path)
    except ssp.SspError as e:
        raise UsageError(str(e)) from None
    out = Path(args.out) if args.out else Path("out") / system.name
    build_dir = Path(args.build_dir)
    if path.suffix != ".ssp":
        ensure_fmus(build_dir)
    overrides = _parse_set(args.set)
    print(f"running {system.name} ({path}) with {args.algorithm}"
          + (f", seed {args.seed}" if args.seed is not None else ""), flush=True)
    try:
        result = simulate_system(system, build_dir=build_dir, algorithm=args.algorithm, stop_time=args.stop_time,
                                 step_size=args.step_size, parameters=overrides, seed=args.seed)
    except CosimError as e:
        if e.result is not None and len(e.result):
            csv = e.result.to_csv(out / "results.csv")
            print(f"error: {e}\n(partial results up to t = {e.result.time[-1]:g} s written to {csv})", file=sys.stderr)
        else:
            print(f"error: {e}", file=sys.stderr)
        return 1
    csv = result.to_csv(out / "results.csv")
    print(f"wrote {csv}")
    print_summary(result)
    if not args.no_plots and "vehicle.x" in result and "navigator.x" in result:
        params = dict(system.parameters)
        for key, value in overrides.items():
            comp, _, var = key.partition(".")
            params.setdefault(comp, {})
            params[comp] = {**params[comp], var: ("", float(value) if _is_number(value) else value)}
        world, map_ = _environments(params)
        for p in _figures(result, out, world, map_, system.name):
            print(f"wrote {p}")
    return 0


def _figures(result, out, world, map_, name):
    from .plots import navigation_figures

    return navigation_figures(result, out, world=world, map_=map_, title=name)


def _is_number(s) -> bool:
    try:
        return math.isfinite(float(s))
    except (TypeError, ValueError):
        return False


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="auvnav", description="Sonar-based AUV navigation as FMI co-simulation "
                                "components (potential-function map, LMS estimator).")
    sub = p.add_subparsers(dest="command", required=True)

    b = sub.add_parser("build", help="build every FMU and pack every system into an .ssp")
    b.add_argument("--out", default=str(DEFAULT_BUILD_DIR), help="output folder (default: build/)")
    b.set_defaults(func=cmd_build)

    r = sub.add_parser("run", help="co-simulate a system and plot it")
    r.add_argument("system", nargs="?", help="system folder, .ssd or .ssp (default: systems/pool)")
    r.add_argument("--out", help="output folder (default: out/<system>)")
    r.add_argument("--stop-time", type=float, help="override the SSD's DefaultExperiment stopTime [s]")
    r.add_argument("--step-size", type=float, help="override the SSD's step size [s]")
    r.add_argument("--seed", type=int, help="seed of every noise source (every component's 'seed' parameter)")
    r.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE", help="set a parameter (repeatable)")
    r.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="master algorithm (default: gauss-seidel, the SIMULINK diagram's order)")
    r.add_argument("--build-dir", default=str(DEFAULT_BUILD_DIR), help="where the FMUs are built (default: build/)")
    r.add_argument("--no-plots", action="store_true", help="write results.csv only")
    r.set_defaults(func=cmd_run)
    return p


def main(argv=None) -> int:
    from .cosim.build import BuildError
    from .cosim.master import CosimError
    from .cosim.ssp import SspError

    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (BuildError, SspError, CosimError, ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """Console entry point. Ends the process with os._exit once the output is flushed: pythonfmu
    0.7's library can corrupt the heap during interpreter finalization, which would turn a
    finished run into an abort (exit 134) after everything was written."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()
