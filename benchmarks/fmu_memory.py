"""Memory per instantiate/free cycle of the FMUs, through fmpy's FMU2Slave in this process.

Each cycle: instantiate, setupExperiment, enter/exitInitializationMode, 10 doSteps, terminate,
freeInstance (or, for the "fatal" cycles, a parameter outside its range so exitInitializationMode
refuses it, then freeInstance). After a warm-up, growth per cycle over ``--cycles`` cycles:
the process's RSS (``--cycles`` cycles), then the Python heap (tracemalloc, ``--cycles`` more), in
bytes per cycle.

    python benchmarks/fmu_memory.py                  # the FMUs built from the working tree
    python benchmarks/fmu_memory.py --before REV     # and, beside them, those of revision REV
    python benchmarks/fmu_memory.py --build-dir DIR  # FMUs built elsewhere (another checkout)

Each model runs in a child process of its own (one FMU build per process).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import tracemalloc
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

MODELS = ("Navigator", "Vehicle", "Sonar", "Smoother", "EkfNavigator", "Guidance")
#: a parameter outside its declared range per model: exitInitializationMode refuses it
BAD = {"Navigator": ("mu", -1.0), "Vehicle": ("v0", -1.0), "Sonar": ("p_dropout", 2.0),
       "Smoother": ("window", 0), "EkfNavigator": ("gate", -1.0), "Guidance": ("waypoints", 1)}


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _child(fmu: str, model: str, cycles: int, warmup: int, fatal: bool) -> dict:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    unzip = extract(fmu, unzipdir=tempfile.mkdtemp(prefix="auvnav-mem-"))
    var = {v.name: v for v in md.modelVariables}
    name, value = BAD[model]
    bad = var.get(name)

    def cycle():
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="m")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        if fatal and bad is not None:
            if bad.type == "Integer":
                s.setInteger([bad.valueReference], [int(value)])
            else:
                s.setReal([bad.valueReference], [float(value)])
            try:
                s.exitInitializationMode()
            except Exception:
                pass
        else:
            s.exitInitializationMode()
            for k in range(10):
                s.doStep(currentCommunicationPoint=k * 0.0225, communicationStepSize=0.0225)
            s.terminate()
        s.freeInstance()
        del s

    for _ in range(warmup):
        cycle()
    gc.collect()
    rss0 = _rss()                       # RSS first, without tracemalloc's own bookkeeping
    for _ in range(cycles):
        cycle()
    gc.collect()
    rss1 = _rss()
    tracemalloc.start()
    py0, _ = tracemalloc.get_traced_memory()
    for _ in range(cycles):
        cycle()
    gc.collect()
    py1, _ = tracemalloc.get_traced_memory()
    return {"rss": (rss1 - rss0) / cycles, "python": (py1 - py0) / cycles, "path": len(sys.path)}


def _build(rev: str | None) -> Path:
    """The FMUs of the working tree (rev None) or of git revision ``rev``, in a temporary folder."""
    from auvnav.cosim.build import build_fmus

    out = Path(tempfile.mkdtemp(prefix="auvnav-mem-build-"))
    if rev is None:
        build_fmus(out / "fmus")
        return out / "fmus"
    src = out / "src"
    src.mkdir()
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, "fmus", "auvnav"], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    build_fmus(out / "fmus", fmus_dir=src / "fmus", core_dir=src / "auvnav")
    return out / "fmus"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", type=Path, default=None, help="folder of built FMUs (default: build them)")
    ap.add_argument("--before", metavar="REV", default=None,
                    help="also build the FMUs of this git revision (fmus/ and auvnav/ of it) and show both")
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=30)
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--child", nargs=4, metavar=("FMU", "MODEL", "CYCLES", "FATAL"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        fmu, model, cycles, fatal = a.child
        print(json.dumps(_child(fmu, model, int(cycles), a.warmup, fatal == "1")), flush=True)
        from auvnav.cosim.hardexit import hard_exit

        hard_exit(0)    # pythonfmu 0.7 corrupts the heap when Python finalizes (exit 134 after the work is done)
    builds = [("now", a.build_dir or _build(None))]
    if a.before:
        builds.insert(0, (a.before, _build(a.before)))
    print(f"growth per instantiate/free cycle, {a.cycles} cycles after {a.warmup} of warm-up "
          f"(RSS over {a.cycles} cycles, then the Python heap over {a.cycles} more)")
    print(f"{'model':<14}{'cycle':<7}" + "".join(f"{label + ' RSS B':>18}{label + ' heap B':>18}"
                                               f"{label + ' sys.path':>18}" for label, _ in builds))
    for model in a.models.split(","):
        for fatal in ("0", "1"):
            cells = []
            for _, build in builds:
                out = subprocess.run([sys.executable, __file__, "--warmup", str(a.warmup), "--child",
                                      str(build / f"{model}.fmu"), model, str(a.cycles), fatal],
                                     capture_output=True, text=True)
                lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
                if not lines:
                    cells.append(f"{'failed':>54}")
                    print(out.stderr.strip()[-300:], file=sys.stderr)
                    continue
                r = json.loads(lines[-1])
                cells.append(f"{r['rss']:>18.0f}{r['python']:>18.0f}{r['path']:>18}")
            print(f"{model:<14}{'fatal' if fatal == '1' else 'ok':<7}" + "".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
