"""``auvnav build`` and ``auvnav run``."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import numpy as np

from ..cosim.paths import DEFAULT_BUILD_DIR, SYSTEMS_DIR
from . import UsageError, parse_set, run_parameters, system_path


def cmd_build(args) -> int:
    """Build the FMUs (FMI 2 into --out, FMI 3 into --out/fmi3) and pack every system with them."""
    from ..cosim import ssp
    from ..cosim.build import build_fmus, build_tool, fmu_dir
    from ..cosim.locks import build_lock

    version = int(getattr(args, "fmi_version", 2) or 2)
    out = fmu_dir(Path(args.out), version)
    build_tool(version)         # a missing extra is named before the folder is made or locked
    folders = sorted(d for d in SYSTEMS_DIR.iterdir() if (d / "SystemStructure.ssd").exists())
    if getattr(args, "native", False):
        return _build_native(args, version, out, folders)
    with build_lock(out):       # FMUs and .ssp archives: one `auvnav build` at a time per folder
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


def print_summary(result, file=None, params: dict | None = None, figures: dict | None = None,
                  guided_on: str | None = None, held: str | None = None) -> dict:
    """The figures of merit of a navigation run (:data:`auvnav.metrics.FIGURES`, nothing for other
    runs) and of a closed-loop mission (:data:`auvnav.metrics.MISSION_FIGURES`, given the run's
    parameters ``params``, component -> {variable: value}: the guidance's give its path), each by
    its label, value and name, and the timings; the figures by name. ``figures`` and
    ``guided_on``: as computed while the run went (:class:`auvnav.online.OnlineFigures`; the
    result then need hold no rows), else from the result's rows."""
    from ..metrics import FIGURES, MISSION_FIGURES, run_summary

    file = file or sys.stdout
    fig = run_summary(result, params) if figures is None else figures
    for name, value in fig.items():
        if name == next(iter(MISSION_FIGURES)):
            print(f"  mission, guided on {guided_on or _guided_on(result)}:", file=file)
        label, unit, _ = FIGURES[name] if name in FIGURES else MISSION_FIGURES[name]
        if value != value and ((name == "smoothed_track_distance_rms" and "smoother.x" not in result)
                               or (name == "smoothed_aligned_rms" and "smoother.t_ref" not in result)):
            continue
        shown = "never" if value != value and unit == "s" else f"{value:.3f} {unit}" if unit == "ft" \
            else f"{value:.2f} {unit}"
        print(f"  {label:<27} {shown:<10} ({name})", file=file)
    held = holding_summary(result) if held is None else held
    if held:
        print(f"  {held}", file=file)
    m = result.meta
    if "wall_time" in m:
        steps = int(round((m["stop_time"] - m["start_time"]) / m["step_size"]))
        print(f"  wall time {m['wall_time']:.2f} s for {m['stop_time'] - m['start_time']:g} s simulated "
              f"({steps} steps of {m['step_size']:g} s): real-time factor {m['real_time_factor']:.0f}x",
              file=file)
    return fig


class HoldingSummary:
    """:func:`holding_summary` as the rows go by (a ``ResultStream`` observer): memory does not
    grow with the run, and a run that keeps no rows (``--no-plots``) still says it held."""

    def __init__(self, names):
        names = list(names)
        self.col = names.index("guidance.holding") + 1 if "guidance.holding" in names else None
        self.first = None          # time of the first held row
        self.held = 0              # held rows so far
        self.last_held = False     # the latest row was held (the last row counts no step)
        self.times: list[float] = []   # the first two times: the step

    def update(self, block) -> None:
        if self.col is None or not len(block):
            return
        block = np.asarray(block, dtype=float)
        t = block[:, 0]
        if len(self.times) < 2:
            self.times.extend(float(v) for v in t[:2 - len(self.times)])
        h = block[:, self.col] > 0.0
        if self.first is None and h.any():
            self.first = float(t[int(np.argmax(h))])
        self.held += int(np.count_nonzero(h))
        self.last_held = bool(h[-1])

    def summary(self) -> str:
        if self.first is None:
            return ""
        dt = self.times[1] - self.times[0] if len(self.times) == 2 else 0.0
        steps = self.held - (1 if self.last_held else 0)
        return (f"guidance held (no heading keeps the safety distance) from t = {self.first:.2f} s, "
                f"{steps * dt:.2f} s in all (guidance.holding)")


def holding_summary(result) -> str:
    """'guidance held ...' when the guidance found no safe heading during the run (its
    ``holding`` output), else ''."""
    if "guidance.holding" not in result:
        return ""
    h = np.asarray(result["guidance.holding"]) > 0.0
    if not h.any():
        return ""
    t = np.asarray(result["time"])
    first = int(np.argmax(h))
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return (f"guidance held (no heading keeps the safety distance) from t = {t[first]:.2f} s, "
            f"{np.count_nonzero(h[:-1]) * dt:.2f} s in all (guidance.holding)")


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


def cmd_run(args) -> int:
    """Run a system, streaming results.csv/results.json into --out (locked for the run), then
    the summary and the plots. Exit 1 on failure or divergence, 128 + N on signal N."""
    from ..cosim import ssp
    from ..cosim.checks import StopSignals
    from ..cosim.locks import output_lock
    from ..cosim.master import CosimError, simulate_system
    from ..cosim.results import RESULTS_CSV, RESULTS_JSON, ResultStream
    from ..cosim.nearest import nearest_into
    from ..online import OnlineFigures

    path = system_path(args.system)
    system = ssp.read_system(path)
    out = Path(args.out) if args.out else Path("out") / system.name
    build_dir = Path(args.build_dir)
    version = int(getattr(args, "fmi_version", 2) or 2)
    overrides = parse_set(args.set)
    every = getattr(args, "output_interval", 1)
    if every < 1:
        raise UsageError(f"--output-interval must be a whole number of steps >= 1, got {every}")
    native = getattr(args, "native", False)
    if native and path.suffix == ".ssp":
        raise UsageError(f"{path}: --native takes the FMUs of a system folder; a packed .ssp runs the FMUs "
                         f"inside it (pack one with native FMUs: auvnav build --native)")
    # SIGINT/SIGTERM stop the run at its next step; the --out folder is made, checked and locked
    # before anything is built or run
    with StopSignals() as signals, output_lock(out):
        fmu_dirs = _ensure_built(path, system, build_dir, version, native)
        print(f"running {system.name} ({path}) with {args.algorithm}"
              + (f", seed {args.seed}" if args.seed is not None else "")
              + (", native FMUs where there are" if fmu_dirs else ""), flush=True)
        params = run_parameters(system, overrides)
        if args.seed is not None:
            for comp in params.values():
                if "seed" in comp:
                    comp["seed"] = args.seed
        # the figures of merit are computed as the rows go by (auvnav.online); the rows kept in
        # memory are only those the plots draw, thinned to at most PLOT_ROWS (none without plots)
        online = {}
        limit = None if args.no_plots else PLOT_ROWS

        def sink(names):
            online["figures"] = OnlineFigures(names, params, series_limit=limit, nearest_into=nearest_into)
            online["held"] = HoldingSummary(names)
            return ResultStream(out, names, keep=not args.no_plots, thin=PLOT_ROWS,
                                observe=[online["figures"].update, online["held"].update])

        try:
            result = simulate_system(system, build_dir=build_dir, algorithm=args.algorithm, stop_time=args.stop_time,
                                     step_size=args.step_size, parameters=overrides, seed=args.seed,
                                     fmi_version=version, out_dir=out, output_interval=every,
                                     record=getattr(args, "record", None) or (), signals=signals,
                                     progress=getattr(args, "progress", None), fmu_dirs=fmu_dirs, sink=sink)
        except CosimError as e:
            r = e.result
            last = r.meta.get("last_time") if r is not None else None
            kept = f"\n(results up to t = {last:g} s kept in {out / RESULTS_CSV})" if last is not None else ""
            print(("" if e.kind == "interrupted" else "error: ") + f"{e}{kept}", file=sys.stderr)
            if e.kind == "interrupted" and last is not None and "figures" in online:
                _figures(online["figures"], r, out, online["held"].summary())       # a run of any length ends so: its figures
            return 128 + e.signal if e.kind == "interrupted" and e.signal else 1
        print(f"wrote {out / RESULTS_CSV} ({result.meta.get('rows', len(result))} rows) and {out / RESULTS_JSON}")
        return _after_run(result, online, out, args, params, system.name, signals)


def _ensure_built(path: Path, system, build_dir: Path, version: int, native: bool) -> list:
    """Build (or bring up to date) the FMUs a system folder's run needs, the native ones too when
    asked for or named by the SSD; the folders to search first (the native FMUs' with ``native``)."""
    from ..cosim.build import ensure_fmus, fmu_dir

    if path.suffix == ".ssp":
        return []
    names_native = any("/native/" in f"/{c.source}" for c in system.components.values())
    if not (native or names_native):
        ensure_fmus(fmu_dir(build_dir, version), fmi_version=version)
        return []
    from ..cosim.native import ensure_native_fmus, native_dir

    ensure_native_fmus(build_dir, version)      # the Python FMUs first (ensure_fmus), then their twins
    return [native_dir(build_dir, version)] if native else []


def _after_run(result, online: dict, out: Path, args, params: dict, name: str, signals) -> int:
    """A finished run: its figures (printed, into results.json), the guidance's holds, the plots
    (not after a signal); the exit status."""
    from ..cosim.results import RESULTS_JSON, Result, update_json

    _figures(online["figures"], result, out, online["held"].summary())
    held = online["held"].summary()
    if held:
        update_json(out / RESULTS_JSON, guidance_held=held)
    if signals.signum is None and not args.no_plots:
        from ..viz import run_figures

        plotted = Result(result.time, {**result.columns, **online["figures"].series()}, result.meta)
        for p in run_figures(plotted, params, out, name):
            print(f"wrote {p}")
    if signals.signum is not None:
        print(f"interrupted after the run ({signal.Signals(signals.signum).name}): results complete, "
              "plots not drawn", file=sys.stderr)
        return 128 + signals.signum
    return 0


def _figures(online, result, out: Path, held: str | None = None) -> None:
    """Print the run's figures (computed as it went) and add them to its results.json."""
    from ..cosim.results import RESULTS_JSON, update_json

    fig = print_summary(result, figures=online.figures(), guided_on=online.guided_on(), held=held)
    if fig:
        update_json(out / RESULTS_JSON, figures=fig)


#: the most rows `auvnav run` keeps for its plots: a longer run is drawn from every 2nd, 4th, ...
#: row (and its last), so its memory does not grow with it; runs up to 737 s at the pool's step
#: are drawn from every row
PLOT_ROWS = 1 << 15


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
                   help="take every component with a native (C) twin from the FMUs of BUILD_DIR/native/ "
                        "(built as needed with cc); the other components stay Python (the Guidance)")
    r.add_argument("--no-plots", action="store_true", help="write results.csv only")
    r.add_argument("--output-interval", type=int, default=1, metavar="K",
                   help="record every K-th step (the step stays the system's; default 1: every step)")
    r.add_argument("--record", action="append", metavar="COMPONENT.VARIABLE",
                   help="also record an FMU output the system does not connect (repeatable), "
                        "e.g. vehicle.rpm_applied")
    r.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: on a terminal, for runs longer than a few seconds)")
    r.set_defaults(func=cmd_run)
