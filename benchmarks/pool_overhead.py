"""Pool co-simulation against the same core classes in-process, side by side in one run.

    python benchmarks/pool_overhead.py [--repeat 9] [--against REV]

Prints the wall time of each (median of the repeats, the two interleaved so that machine load
hits both alike), their ratio, and the FMI overhead per FMU per macro step:
(co-simulation - in-process) / (FMUs x steps). Targets: ratio <= 2x, overhead <= 10 us.

``--against REV`` (a git revision of this repository, e.g. ``HEAD~3``) also times this tree's
master against REV's, on the same FMUs: per round one fresh interpreter for each (order rotating),
each doing a warm-up run and ``--inner`` timed runs; medians over all timed runs, their ratio,
and whether the two masters' results are bit-identical. REV's ``auvnav/`` is taken with
``git archive`` into a temporary folder, outside the repository.
"""

from __future__ import annotations

import argparse
import io
import json
import platform
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from auvnav.cosim import ssp  # noqa: E402
from auvnav.cosim.build import ensure_fmus  # noqa: E402
from auvnav.cosim.master import Simulation  # noqa: E402
from auvnav.pipeline import NavigationChain  # noqa: E402

POOL = REPO / "systems" / "pool"

# One master (the auvnav package under argv[1]) on the pool: a warm-up run, then argv[3] timed
# runs; prints the loop and load+init+loop times and a digest of the last run's results.
CHILD = r'''
import hashlib, json, sys, time
tree, build_dir, inner, system_dir = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
sys.path.insert(0, tree)
import auvnav
assert auvnav.__file__.startswith(tree), (auvnav.__file__, tree)
from auvnav.cosim import ssp
from auvnav.cosim.master import Simulation
system = ssp.read_system(system_dir)
loops, totals = [], []
for i in range(inner + 1):
    sim = Simulation(system, build_dir=build_dir, echo_log=False)
    t0 = time.perf_counter()
    sim.load()
    r = sim.run()
    total = time.perf_counter() - t0
    sim.close()
    if i:
        loops.append(r.meta["wall_time"])
        totals.append(total)
h = hashlib.sha256(r.time.tobytes())
for name in sorted(r.columns):
    h.update(name.encode() + r.columns[name].tobytes())
print(json.dumps({"loop": loops, "total": totals, "digest": h.hexdigest()}))
'''


def extract_revision(rev: str, dest: Path) -> Path:
    """``auvnav/`` of git revision ``rev`` under ``dest``; SystemExit with git's message if it fails."""
    p = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", rev, "auvnav"], capture_output=True)
    if p.returncode != 0:
        raise SystemExit(f"--against {rev}: git archive failed: {p.stderr.decode(errors='replace').strip()}")
    with tarfile.open(fileobj=io.BytesIO(p.stdout)) as tar:
        tar.extractall(dest, filter="data")
    return dest


def child_run(tree: Path, build_dir: str, inner: int) -> dict:
    p = subprocess.run([sys.executable, "-c", CHILD, str(tree), build_dir, str(inner), str(POOL)],
                       capture_output=True, text=True, cwd=str(tree))
    if p.returncode != 0:
        raise SystemExit(f"the master under {tree} failed:\n{p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def compare_masters(rev: str, build_dir: str, repeat: int, inner: int, n_steps: int) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="auvnav-bench-"))
    try:
        trees = {"this tree": REPO, rev: extract_revision(rev, tmp)}
        loops = {k: [] for k in trees}
        totals = {k: [] for k in trees}
        digests = {k: set() for k in trees}
        names = list(trees)
        for k in range(repeat):
            for name in names[k % 2:] + names[:k % 2]:
                out = child_run(trees[name], build_dir, inner)
                loops[name] += out["loop"]
                totals[name] += out["total"]
                digests[name].add(out["digest"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    new, old = names
    ln, lo = statistics.median(loops[new]), statistics.median(loops[old])
    tn, to = statistics.median(totals[new]), statistics.median(totals[old])
    same = len(digests[new] | digests[old]) == 1
    print(f"master of this tree against {rev}: {repeat} rounds x {inner} runs each, fresh interpreters, "
          "order rotating")
    print(f"  step loop        this tree {ln * 1e3:8.1f} ms ({ln / n_steps * 1e6:5.2f} us/step)   "
          f"{rev} {lo * 1e3:8.1f} ms ({lo / n_steps * 1e6:5.2f} us/step)   ratio {ln / lo:5.3f}")
    print(f"  load+init+loop   this tree {tn * 1e3:8.1f} ms   {rev} {to * 1e3:8.1f} ms   ratio {tn / to:5.3f}")
    print(f"  min step loop    this tree {min(loops[new]) * 1e3:8.1f} ms   {rev} {min(loops[old]) * 1e3:8.1f} ms")
    print(f"  results bit-identical: {'yes' if same else 'NO'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--against", metavar="REV", help="also time this tree's master against git revision REV's")
    ap.add_argument("--inner", type=int, default=3, help="timed runs per interpreter with --against")
    args = ap.parse_args()

    ensure_fmus(Path(args.build_dir))
    system = ssp.read_system(POOL)
    params = {c: {k: v for k, (_, v) in p.items()} for c, p in system.parameters.items()}
    stop, step = system.default_experiment[1], system.default_experiment[2]
    n_steps = int(round(stop / step))
    n_fmus = len(system.components)

    cosim, inproc, loop_only = [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        chain = NavigationChain(params)
        chain.run(stop, step)
        inproc.append(time.perf_counter() - t0)

        sim = Simulation(system, build_dir=args.build_dir, echo_log=False)
        t0 = time.perf_counter()
        sim.load()
        result = sim.run()
        cosim.append(time.perf_counter() - t0)
        loop_only.append(result.meta["wall_time"])
        sim.close()

    c, i, lo = statistics.median(cosim), statistics.median(inproc), statistics.median(loop_only)
    print(f"machine: {platform.machine()} {platform.python_implementation()} {platform.python_version()}")
    print(f"pool: {stop:g} s at {step:g} s = {n_steps} macro steps, {n_fmus} FMUs, median of {args.repeat}")
    print(f"  in-process (core classes, no FMI)     {i * 1e3:8.1f} ms   {i / n_steps * 1e6:6.2f} us/step")
    print(f"  co-simulation step loop               {lo * 1e3:8.1f} ms   {lo / n_steps * 1e6:6.2f} us/step")
    print(f"  co-simulation incl. load + init       {c * 1e3:8.1f} ms")
    print(f"  ratio co-simulation loop / in-process {lo / i:8.2f}x     (target <= 2x)")
    print(f"  FMI overhead per FMU per macro step   {(lo - i) / (n_fmus * n_steps) * 1e6:8.2f} us   "
          "(target <= 10 us)")
    if args.against:
        compare_masters(args.against, str(Path(args.build_dir).resolve()), args.repeat, args.inner, n_steps)


if __name__ == "__main__":
    main()
