"""The cost of an `auvnav run` outside the step loop, phase by phase, against its floors.

    python benchmarks/startup.py [--rounds 7] [--system pool] [--importtime]

Every measurement is a fresh interpreter, the kinds interleaved round by round (order rotating,
so machine load hits all alike), medians over the rounds. Kinds:

* ``run --native --no-plots`` and ``run`` (Python FMUs, with the plots): the real CLI
  (:func:`auvnav.cli.main`), its phases timed by wrapping the functions that do them: interpreter
  (process start to the script's first line), imports (the CLI and the modules ``auvnav run``
  imports), the build check (``_ensure_built``), reading the system, extraction and loading of
  the FMUs (``Simulation.load``), initialization, the step loop (less the results writing inside
  it), results writing (every ``ResultStream`` call), the figures of merit, the plots
  (``auvnav.viz.run_figures`` and the import of ``auvnav.viz``, which imports matplotlib), the
  rest and the exit;
* floor ``import numpy, fmpy``: ``python -c "import numpy, fmpy"``, the least any run that reads
  an FMU with fmpy costs;
* floor in-process: the same scenario in numpy, in-process (:class:`auvnav.pipeline.NavigationChain`
  with the system's parameters, its columns written with ``numpy.savetxt``);
* floor bare matplotlib: a plain matplotlib script (Agg) drawing the figures ``auvnav run`` draws
  for the pool (track, smoothed track, error against time) from the run's results.csv: the time from
  the data in memory to the last figure written, matplotlib's import included;
* floor ``import numpy, pyplot``: ``python -c "import numpy, matplotlib.pyplot"`` (Agg), what any
  process that draws with pyplot costs before its first figure.

Ratios against the targets: a ``--native --no-plots`` process <= 1.5x ``import numpy, fmpy``;
``auvnav run`` <= 3x the in-process floor; the plots <= 1.3x the bare matplotlib script.
Python's bytecode cache is on in the children (``PYTHONDONTWRITEBYTECODE`` removed: an installed
package has its .pyc files, as numpy and fmpy do); ``--no-bytecode-cache`` keeps it as set.
``--importtime`` also lists the heaviest imports of ``run --native --no-plots`` (``-X importtime``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# The CLI with its phases timed (argv: out, json-file, cli args...). perf_counter is
# CLOCK_MONOTONIC: comparable with the parent's clock.
RUN = r'''
import time
T_START = time.perf_counter()
import json, os, sys
spans = {}
def timed(owner, name, phase):
    f = getattr(owner, name)
    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            spans[phase] = spans.get(phase, 0.0) + time.perf_counter() - t
    setattr(owner, name, wrapper)
from auvnav import cli
from auvnav.commands import build_run as br
from auvnav.cosim import master, results, ssp
from auvnav.cosim import checks, locks  # noqa: F401  (what cmd_run imports)
import auvnav.online  # noqa: F401
T_IMPORTED = time.perf_counter()
timed(br, "_ensure_built", "build check")
timed(ssp, "read_system", "read system")
timed(master.Simulation, "load", "extract + load FMUs")
timed(master.Simulation, "_initialize", "initialization")
timed(master.Simulation, "_c_step_loop", "step loop (with writing)")
timed(master.Simulation, "_step_loop", "step loop (with writing)")
for n in ("append", "append_block"):
    timed(results.ResultStream, n, "writing in the loop")
for n in ("start", "close"):
    timed(results.ResultStream, n, "results writing")
timed(br, "_figures", "figures of merit")
plots = "--no-plots" not in sys.argv
if plots:                   # matplotlib's import (auvnav.viz's) counts to the plots, as in the bare script
    t = time.perf_counter()
    import auvnav.viz as viz
    spans["plots"] = time.perf_counter() - t
    timed(viz, "run_figures", "plots")
code = cli.main(sys.argv[2:])
T_END = time.perf_counter()
loop_writing = spans.pop("writing in the loop", 0.0)   # its first rows are written before the loop
spans["step loop"] = spans.pop("step loop (with writing)", 0.0) - loop_writing
spans["results writing"] = spans.get("results writing", 0.0) + loop_writing
inside = sum(v for k, v in spans.items())
spans["imports"] = T_IMPORTED - T_START
spans["rest"] = T_END - T_IMPORTED - inside
spans["matplotlib imported"] = float("matplotlib" in sys.modules)
spans["scipy imported"] = float("scipy" in sys.modules)
with open(sys.argv[1], "w") as f:
    json.dump({"start": T_START, "end": T_END, "code": code, "spans": spans}, f)
sys.stdout.flush()
sys.stderr.flush()
os._exit(code)
'''

INPROCESS = r'''
import sys, json
import numpy as np
from auvnav.pipeline import NavigationChain
params, stop, step, out = json.loads(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
r = NavigationChain(params).run(stop, step)
names = sorted(r)
np.savetxt(out, np.column_stack([np.asarray(r[n], dtype=float) for n in names]), delimiter=",",
           header=",".join(names), comments="")
'''

# The pool's three figures as auvnav/viz/navigation.py draws them (the same artists: walls,
# border points, the tracks and their start points, grid, legend; 7x7 and 8x4 inches, 110 dpi),
# drawn plainly: one tight_layout, a legend in the corner matplotlib picks
BARE_PLOTS = r'''
import json, sys, time
import numpy as np
report, src, out = sys.argv[1], sys.argv[2], sys.argv[3]
with open(src) as f:
    names = f.readline().strip().split(",")
d = np.loadtxt(src, delimiter=",", skiprows=1)
c = {n: d[:, i] for i, n in enumerate(names)}
T0 = time.perf_counter()       # the data in memory, as auvnav run has it: from here the plots
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
ok = c["sonar.range"] > 0
bx, by = c["navigator.border_x"][ok], c["navigator.border_y"][ok]
x0, x1, y0, y1 = np.nanmin(bx), np.nanmax(bx), np.nanmin(by), np.nanmax(by)
walls = ([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0])
xa, ya = c["vehicle.x"], c["vehicle.y"]
for name, est, color in (("track", "navigator", "tab:red"), ("smoothed", "smoother", "tab:green")):
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(*walls, color="0.6", lw=3, label="true world")
    if name == "track":
        ax.plot(bx, by, ".", ms=1.5, color="tab:orange", label="estimated border points")
    ax.plot(xa, ya, "-.", color="tab:blue", label="actual track")
    ax.plot(c[est + ".x"], c[est + ".y"], "-", color=color, lw=1, label="estimate")
    if name == "track":
        ax.plot(xa[0], ya[0], "o", color="tab:blue")
        ax.plot(c[est + ".x"][0], c[est + ".y"][0], "o", color=color)
    ax.set(xlabel="x (ft)", ylabel="y (ft)", aspect="equal", title="pool: " + name)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(f"{out}/{name}.png", dpi=110)
    plt.close(fig)
fig, ax = plt.subplots(figsize=(8, 4))
t = c["time"]
ax.plot(t, np.hypot(c["navigator.x"] - xa, c["navigator.y"] - ya), color="tab:red", lw=0.8, label="raw")
ax.plot(t, np.hypot(c["smoother.x"] - xa, c["smoother.y"] - ya), color="tab:green", lw=1, label="smoothed")
ax.vlines(9.0 * np.arange(1, int(t[-1] // 9) + 1), 0, 1, transform=ax.get_xaxis_transform(), colors="0.85",
          lw=0.8, zorder=0)
ax.set(xlabel="time (s)", ylabel="position error (ft)", xlim=(t[0], t[-1]), ylim=(0, None), title="pool: error")
ax.grid(True, alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(f"{out}/error.png", dpi=110)
plt.close(fig)
T1 = time.perf_counter()
with open(report, "w") as f:
    json.dump({"start": T0, "end": T1, "code": 0, "spans": {"plots": T1 - T0}}, f)
'''


def timed_process(cmd: list[str], cwd: Path) -> tuple[float, dict | None]:
    """Wall time [s] of one process from spawn to exit, and the phases it reported (RUN)."""
    info = None
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        report = f.name
    cmd = [c.replace("@REPORT@", report) for c in cmd]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=str(cwd), capture_output=True, text=True, env=ENV)
    t1 = time.perf_counter()
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])}... failed ({p.returncode}):\n{p.stderr[-3000:]}")
    try:
        with open(report) as f:
            text = f.read()
        if text:
            info = json.loads(text)
            info["spans"]["interpreter"] = info["start"] - t0
            info["spans"]["exit"] = t1 - info["end"]
    finally:
        os.unlink(report)
    return t1 - t0, info


def import_list(py: str, build_dir: str, out: Path, system: str, n: int = 15) -> list[tuple[int, str]]:
    """The ``n`` heaviest top-level imports (cumulative us) of ``auvnav run SYSTEM --native --no-plots``."""
    p = subprocess.run([py, "-X", "importtime", "-m", "auvnav", "run", system, "--native", "--no-plots",
                        "--build-dir", build_dir, "--out", str(out)], cwd=str(REPO), capture_output=True, text=True,
                       env=ENV)
    rows = []
    for line in p.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cum, name = line.split("|")
        if cum.strip().isdigit() and not name.startswith("   "):
            rows.append((int(cum), name.strip()))
    return sorted(rows, reverse=True)[:n]


#: the children's environment: Python's bytecode cache on (as an installed package has it, and
#: numpy's and fmpy's .pyc files are) unless --no-bytecode-cache keeps PYTHONDONTWRITEBYTECODE
ENV = dict(os.environ)

PHASES = ["interpreter", "imports", "build check", "read system", "extract + load FMUs", "initialization",
          "step loop", "results writing", "figures of merit", "plots", "rest", "exit"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--system", default="pool")
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--importtime", action="store_true")
    ap.add_argument("--against", metavar="DIR",
                    help="also time the two runs of another checkout DIR (its auvnav/ and build/; e.g. a `git archive` "
                         "of an earlier revision with auvnav/fmus and auvnav/systems linked to its fmus/ and systems/)")
    ap.add_argument("--no-bytecode-cache", action="store_true",
                    help="keep PYTHONDONTWRITEBYTECODE as set (auvnav's modules compiled from source every run)")
    args = ap.parse_args()
    if not args.no_bytecode_cache:
        ENV.pop("PYTHONDONTWRITEBYTECODE", None)
    py = sys.executable
    sys.path.insert(0, str(REPO))
    from auvnav.cosim import ssp
    from auvnav.commands.build_run import _ensure_built

    path = REPO / "systems" / args.system
    system = ssp.read_system(path)
    _ensure_built(path, system, Path(args.build_dir), 2, True)     # built before anything is timed
    params = {c: {k: v for k, (_, v) in p.items()} for c, p in system.parameters.items()}
    stop, step = system.default_experiment[1], system.default_experiment[2]
    tmp = Path(tempfile.mkdtemp(prefix="auvnav-startup-"))
    base = ["--build-dir", args.build_dir]
    kinds = {
        "run --native --no-plots": [py, "-c", RUN, "@REPORT@", "run", args.system, "--native", "--no-plots",
                                    *base, "--out", str(tmp / "native")],
        "run (plots)": [py, "-c", RUN, "@REPORT@", "run", args.system, *base, "--out", str(tmp / "plots")],
        "floor: import numpy, fmpy": [py, "-c", "import numpy, fmpy"],
        "floor: in-process numpy": [py, "-c", INPROCESS, json.dumps(params), str(stop), str(step),
                                    str(tmp / "inprocess.csv")],
        "floor: bare matplotlib": [py, "-c", BARE_PLOTS, "@REPORT@", str(tmp / "plots" / "results.csv"), str(tmp)],
        "floor: import numpy, pyplot": [py, "-c", "import numpy, matplotlib; matplotlib.use('Agg'); "
                                        "import matplotlib.pyplot"],
    }
    where = {k: REPO for k in kinds}
    if args.against:
        other = Path(args.against).resolve()
        for k in ("run --native --no-plots", "run (plots)"):
            cmd = [c.replace(args.build_dir, str(other / "build")).replace(str(tmp), str(tmp / "against"))
                   for c in kinds[k]]
            kinds[f"{other.name}: {k}"] = cmd
            where[f"{other.name}: {k}"] = other
            timed_process(cmd, other)                      # built and warmed up
    timed_process(kinds["run (plots)"], REPO)          # warm-up (and the CSV the bare plots read)
    walls = {k: [] for k in kinds}
    phases = {k: {} for k in kinds}
    flags = {}
    names = list(kinds)
    for r in range(args.rounds):
        for k in names[r % len(names):] + names[:r % len(names)]:
            wall, info = timed_process(kinds[k], where[k])
            walls[k].append(wall)
            if info:
                for ph, v in info["spans"].items():
                    phases[k].setdefault(ph, []).append(v)
    med = {k: statistics.median(v) for k, v in walls.items()}
    cache = "off (PYTHONDONTWRITEBYTECODE)" if ENV.get("PYTHONDONTWRITEBYTECODE") else "on"
    print(f"{args.system}: {args.rounds} rounds, fresh interpreters, kinds interleaved, medians "
          f"({os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}, bytecode cache {cache})")
    for k in names:
        print(f"  {k:<28} {med[k] * 1e3:8.1f} ms   (min {min(walls[k]) * 1e3:7.1f})")
    for k in [k for k in names if "run" in k and not k.startswith("floor")]:
        print(f"  phases of {k}:")
        for ph in PHASES:
            if ph in phases[k]:
                print(f"    {ph:<22} {statistics.median(phases[k][ph]) * 1e3:8.1f} ms")
        flags[k] = {f: max(phases[k].get(f, [0.0])) for f in ("matplotlib imported", "scipy imported")}
        print(f"    matplotlib imported: {'yes' if flags[k]['matplotlib imported'] else 'no'}, "
              f"scipy imported: {'yes' if flags[k]['scipy imported'] else 'no'}")
    nat, full = med["run --native --no-plots"], med["run (plots)"]
    plots = statistics.median(phases["run (plots)"]["plots"])
    bare = statistics.median(phases["floor: bare matplotlib"]["plots"])
    print(f"  plots of run (plots): {plots * 1e3:.1f} ms; the bare matplotlib script's import + figures "
          f"(data in memory): {bare * 1e3:.1f} ms")
    print("ratios against the targets:")
    print(f"  run --native --no-plots / import numpy, fmpy   {nat / med['floor: import numpy, fmpy']:5.2f}x  "
          f"(target <= 1.5x)")
    print(f"  run (plots) / in-process numpy                 {full / med['floor: in-process numpy']:5.2f}x  "
          f"(target <= 3x)")
    print(f"  plots / bare matplotlib script                 {plots / bare:5.2f}x  "
          f"(target <= 1.3x)")
    inproc = med["floor: in-process numpy"]
    print(f"  bare matplotlib script's figures / in-process numpy   {bare / inproc:5.2f}x  (the plots alone, drawn "
          f"as plainly as matplotlib draws them: a bound from below on run (plots) / in-process numpy)")
    print(f"  import numpy, pyplot / in-process numpy       {med['floor: import numpy, pyplot'] / inproc:5.2f}x")
    for k in names:
        if k.endswith(": run --native --no-plots"):
            print(f"  {k} / import numpy, fmpy   {med[k] / med['floor: import numpy, fmpy']:5.2f}x  "
                  f"(this tree / it: {nat / med[k]:5.2f})")
        elif k.endswith(": run (plots)"):
            print(f"  {k} / in-process numpy   {med[k] / med['floor: in-process numpy']:5.2f}x  "
                  f"(this tree / it: {full / med[k]:5.2f})")
    if args.importtime:
        print("heaviest top-level imports of run --native --no-plots (-X importtime, cumulative):")
        for us, name in import_list(py, args.build_dir, tmp / "imp", args.system):
            print(f"  {us / 1e3:8.1f} ms  {name}")


if __name__ == "__main__":
    main()
