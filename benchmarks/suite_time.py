"""Wall and CPU time of the test suite: this working tree against a base revision, in one sitting.

    python benchmarks/suite_time.py [--base REV] [--rounds N]

REV (default: the merge base of HEAD and main) is exported with ``git archive`` into a temporary
folder and installed there as the README says (``python3.11 -m venv .venv && .venv/bin/pip install
-e '.[test]'``, about a minute). Then, N rounds (default 1), alternately: the base's full suite,
this tree's full suite and this tree's quick loop (``-m "not slow"``), each as ``python -m pytest
-q -p no:cacheprovider`` in its folder with its own venv (this tree's: the interpreter running
this script). Each run prints its wall time, its CPU time (user + sys of pytest and every child
process it waited for), the 1-minute load average before it, its closing line and its failures;
the end prints the medians and the ratios to the base. A load average above about 0.5 before a
run means the machine was not quiet: say so with the figures. ``--keep DIR`` keeps each run's
output there.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], check=True, capture_output=True, text=True).stdout.strip()


def export(rev: str, dest: Path) -> Path:
    archive = dest / "base.tar"
    with open(archive, "wb") as f:
        subprocess.run(["git", "-C", str(REPO), "archive", rev], check=True, stdout=f)
    with tarfile.open(archive) as tar:
        tar.extractall(dest / "base", filter="data")
    return dest / "base"


def install(folder: Path) -> str:
    """A venv in ``folder`` with the folder installed as the README's test command does; its python."""
    subprocess.run(["python3.11", "-m", "venv", ".venv"], cwd=folder, check=True)
    subprocess.run([".venv/bin/pip", "install", "-q", "-e", ".[test]"], cwd=folder, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return str(folder / ".venv" / "bin" / "python")


def run_suite(folder: Path, python: str, *extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider", *extra], cwd=folder,
                          env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    failed = [ln for ln in lines if ln.startswith(("FAILED", "ERROR"))]
    return {"wall": wall, "cpu": cpu, "load": load, "rc": proc.returncode, "last": lines[-1] if lines else "",
            "failed": failed, "output": proc.stdout + proc.stderr}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", help="revision to compare with (default: merge base of HEAD and main)")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--keep", type=Path, help="folder to keep each run's output in")
    args = ap.parse_args()
    base_rev = args.base or _git("merge-base", "HEAD", "main")
    print(f"base {base_rev[:12]} ({_git('log', '-1', '--format=%s', base_rev)[:60]}), tree {REPO}, "
          f"{os.cpu_count()} CPUs")
    runs = {"base full": [], "tree full": [], "tree quick": []}
    with tempfile.TemporaryDirectory(prefix="auvnav-suite-time-") as tmp:
        base = export(base_rev, Path(tmp))
        base_python = install(base)
        for k in range(args.rounds):
            for name, folder, python, extra in (("base full", base, base_python, ()),
                                                ("tree full", REPO, sys.executable, ()),
                                                ("tree quick", REPO, sys.executable, ("-m", "not slow"))):
                r = run_suite(folder, python, *extra)
                runs[name].append(r)
                if args.keep:
                    args.keep.mkdir(parents=True, exist_ok=True)
                    (args.keep / f"round{k + 1}-{name.replace(' ', '-')}.txt").write_text(r["output"])
                print(f"round {k + 1} {name:10s}  wall {r['wall']:6.1f} s  cpu {r['cpu']:6.1f} s  "
                      f"load before {r['load']:4.2f}  exit {r['rc']}  | {r['last']}", flush=True)
                for line in r["failed"]:
                    print(f"    {line}", flush=True)
    med = {name: (statistics.median(r["wall"] for r in rs), statistics.median(r["cpu"] for r in rs))
           for name, rs in runs.items()}
    print("\nmedian            wall [s]   cpu [s]   wall / base full")
    for name, (wall, cpu) in med.items():
        print(f"  {name:14s} {wall:8.1f} {cpu:9.1f} {wall / med['base full'][0]:12.2f}")
    return 0 if all(r["rc"] == 0 for rs in runs.values() for r in rs) else 1


if __name__ == "__main__":
    sys.exit(main())
