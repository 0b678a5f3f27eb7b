"""What streaming results costs, side by side in one run: the pool's step loop with the records kept
in memory (the library's ResultRows), streamed to results.csv (ResultStream, as ``auvnav run``
does), streamed without keeping the values, and recording every 10th step; and the peak RSS of
the run alone (streamed to --out) and of ``auvnav run pool --no-plots`` (the run and its summary)
for a short and a ten times longer mission, with their ratios. Then the pool of native (C) FMUs,
stepped in C (auvnav.cosim.steploop): in memory, streamed with results.csv's text written in C
(auvnav.cosim.csvformat, the default: in the stream's writer thread), without the writer thread,
with a publication after every block (``period=0``, the cadence before publishing by wall time),
with Python's ``repr`` of every value, and on tmpfs (/dev/shm) with and without the thread; the
ratios to the in-memory loop, of the loop's wall time (the writing drained) and of it with the
sink's close(), and the extra cost per value written (the files byte-identical, and identical to
Python's repr of the in-memory rows: checked).

    python benchmarks/streaming.py [--repeat 3] [--stop 288] [--build-dir build] [--native-only]

The loop times include writing results.csv. Targets: the peak RSS of the long mission within 1.3x
the short one's; the native pool streamed with the C writer within 1.3x its loop in memory. The pool runs with its first turn never ending
(``vehicle.turn1_stop`` 1e9 s: the vehicle circles 2.2 ft or more from the walls); on its own
schedule it runs straight on after 72 s and into the right wall at 99.5 s, where the run stops.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from auvnav.cosim.build import ensure_fmus  # noqa: E402
from auvnav.cosim.master import simulate_system  # noqa: E402
from auvnav.cosim import csvformat, steploop  # noqa: E402
from auvnav.cosim.native import ensure_native_fmus, native_dir  # noqa: E402
from auvnav.cosim.results import ResultRows, ResultStream  # noqa: E402

POOL = REPO / "systems" / "pool"
CIRCLING = {"vehicle.turn1_stop": 1e9}

# argv[1] "cli": auvnav run (the run, the summary); "run": simulate_system(out_dir=...) alone
RSS_CHILD = r'''
import resource, sys
if sys.argv[1] == "cli":
    from auvnav.cli import main
    code = main(sys.argv[2:])
else:
    from auvnav.cosim.master import simulate_system
    a = sys.argv[2:]
    simulate_system(a[1], build_dir=a[3], out_dir=a[5], stop_time=float(a[8]), echo_log=False,
                    parameters={"vehicle.turn1_stop": 1e9})
    code = 0
print("maxrss_kb", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, flush=True)
from auvnav.cosim.hardexit import hard_exit
hard_exit(code)
'''


def loop_times(build: Path, stop: float, repeat: int, tmp: Path) -> dict[str, float]:
    modes = {
        "in memory (ResultRows)": {},
        "streamed, values kept (auvnav run)": {"sink": lambda n: ResultStream(tmp / "a", n)},
        "streamed, values not kept": {"sink": lambda n: ResultStream(tmp / "b", n, keep=False)},
        "in memory, every 10th step": {"output_interval": 10},
    }
    simulate_system(POOL, build_dir=build, stop_time=9.0, echo_log=False)            # warm-up
    out = {k: [] for k in modes}
    for i in range(repeat):
        for name, kw in (list(modes.items()) if i % 2 == 0 else list(modes.items())[::-1]):
            r = simulate_system(POOL, build_dir=build, stop_time=stop, echo_log=False, parameters=CIRCLING, **kw)
            out[name].append(r.meta["wall_time"])
    return {k: statistics.median(v) for k, v in out.items()}


CLOSES: list[float] = []          # the last close()'s wall time [s], by the sinks below


def _timed_close(cls):
    """``cls`` whose close() records its wall time in CLOSES (the final publication of a stream,
    the Result of the in-memory rows: outside the loop's wall time, counted here beside it)."""
    class Timed(cls):
        def close(self, meta):
            t0 = time.perf_counter()
            try:
                return super().close(meta)
            finally:
                CLOSES.append(time.perf_counter() - t0)
    return Timed


def native_times(build: Path, stop: float, repeat: int, tmp: Path, shm: Path | None):
    """The native pool in its C step loop: median times [s] per sink, of the loop (its wall time,
    the writing drained) and of the loop and the sink's close(), and the in-memory run's Result;
    the streamed files compared byte for byte."""
    dirs = [native_dir(build, 2)]
    rows_t, stream_t = _timed_close(ResultRows), _timed_close(ResultStream)
    modes = {
        "in memory (ResultRows)": rows_t,
        "streamed, C writer (the default)": lambda n: stream_t(tmp / "nc", n),
        "streamed, C writer, no writer thread": lambda n: stream_t(tmp / "n1", n, background=False),
        "streamed, C writer, every block published": lambda n: stream_t(tmp / "nb", n, period=0),
        "streamed, Python repr writer": lambda n: stream_t(tmp / "nr", n, text=csvformat.repr_rows),
    }
    if shm is not None:
        modes["streamed, C writer, --out on tmpfs"] = lambda n: stream_t(shm / "nc", n)
        modes["streamed, C writer, tmpfs, no thread"] = lambda n: stream_t(shm / "n1", n, background=False)
    simulate_system(POOL, build_dir=build, stop_time=9.0, echo_log=False, fmu_dirs=dirs)       # warm-up
    loop, whole = {k: [] for k in modes}, {k: [] for k in modes}
    memory = None
    for i in range(repeat):
        order = list(modes.items())
        order = order[i % len(order):] + order[:i % len(order)]         # the order rotating
        for name, sink in order:
            r = simulate_system(POOL, build_dir=build, stop_time=stop, echo_log=False, parameters=CIRCLING,
                                fmu_dirs=dirs, sink=sink)
            if r.meta.get("step_loop") != "c":
                raise SystemExit(f"the native pool ran in the {r.meta.get('step_loop')} step loop, not in C")
            loop[name].append(r.meta["wall_time"])
            whole[name].append(r.meta["wall_time"] + CLOSES[-1])
            if sink is rows_t:
                memory = r
    files = [tmp / d for d in ("nc", "n1", "nb", "nr")] + ([shm / "nc", shm / "n1"] if shm is not None else [])
    texts = {(d / "results.csv").read_bytes() for d in files}
    if len(texts) != 1:
        raise SystemExit("the streamed results.csv files differ")
    if texts.pop() != _reference_text(memory):
        raise SystemExit("the streamed results.csv differs from Python's repr of the in-memory rows")
    return ({k: statistics.median(v) for k, v in loop.items()}, {k: statistics.median(v) for k, v in whole.items()},
            memory)


def _reference_text(result) -> bytes:
    """results.csv as Python's ``repr`` writes the rows of ``result`` (the Python loop's text)."""
    rows = np.column_stack([result.time, *result.columns.values()])
    return (",".join(["time", *result.columns]) + "\n").encode() + csvformat.repr_rows(rows)


def text_alone(result, repeat: int) -> tuple[float, float]:
    """ns per value of the rows' text alone, C writer (best of ``repeat``, a fresh cache each) and
    Python's repr (once), on the run's own rows in the C loop's chunks."""
    rows = np.column_stack([result.time, *result.columns.values()])
    c = []
    for _ in range(repeat):
        f = csvformat.CRows(rows.shape[1])
        t0 = time.perf_counter()
        for i in range(0, len(rows), steploop.CHUNK):
            f.view(rows[i:i + steploop.CHUNK])
        c.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    csvformat.repr_rows(rows)
    py = time.perf_counter() - t0
    return min(c) / rows.size * 1e9, py / rows.size * 1e9


def print_native(build: Path, stop: float, repeat: int, tmp: Path) -> None:
    if not csvformat.available():
        print(f"native pool: no C formatter ({csvformat.why_not()})")
        return
    shm = Path(tempfile.mkdtemp(prefix="auvnav-bench-stream-", dir="/dev/shm")) if Path("/dev/shm").is_dir() else None
    load0 = os.getloadavg()[0]
    try:
        times, whole, memory = native_times(build, stop, repeat, tmp, shm)
    finally:
        if shm is not None:
            shutil.rmtree(shm, ignore_errors=True)
    base, base_whole = times["in memory (ResultRows)"], whole["in memory (ResultRows)"]
    rows, width = len(memory), len(memory.columns) + 1
    values = rows * width
    print(f"native pool in the C step loop, {stop:g} s = {rows} rows x {width} values, median of {repeat} "
          f"(order rotating); load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after")
    print(f"  {'':44s} {'loop':>8s} {'per step':>9s} {'ratio':>6s} {'+ per value':>12s}  {'loop+close':>10s} {'ratio':>6s}")
    for name, t in times.items():
        extra = f"+{(t - base) / values * 1e9:6.1f} ns" if t is not base else ""
        w = whole[name]
        print(f"  {name:44s} {t:7.4f}s {t / rows * 1e6:6.2f} us {t / base:5.2f}x {extra:>12s}  {w:9.4f}s "
              f"{w / base_whole:5.2f}x")
    print(f"  the loop alone: {base / values * 1e9:.1f} ns/value")
    c_ns, py_ns = text_alone(memory, repeat)
    print(f"  the rows' text alone, on these rows: C writer {c_ns:.1f} ns/value, Python repr {py_ns:.1f} ns/value "
          f"({py_ns / c_ns:.0f}x)")
    d = "streamed, C writer (the default)"
    print(f"  streamed with the C writer / in memory: {times[d] / base:.2f}x the loop, {whole[d] / base_whole:.2f}x "
          f"with close() (target <= 1.3x); every results.csv byte-identical to Python's repr of the rows")


def peak_rss(build: Path, stop: float, tmp: Path, mode: str) -> float:
    p = subprocess.run([sys.executable, "-c", RSS_CHILD, mode, "run", str(POOL), "--build-dir", str(build), "--out",
                        str(tmp / f"rss{stop:g}"), "--no-plots", "--stop-time", str(stop),
                        "--set", "vehicle.turn1_stop=1e9"],
                       capture_output=True, text=True, cwd=REPO, timeout=3600)
    line = [s for s in p.stdout.splitlines() if s.startswith("maxrss_kb")]
    if p.returncode or not line:
        raise SystemExit(f"auvnav run failed: {p.stderr[-2000:]}")
    return int(line[-1].split()[1]) / 1024.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--stop", type=float, default=288.0, help="mission length of the loop timings [s]")
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--native-only", action="store_true", help="only the native pool's figures")
    args = ap.parse_args()
    build = Path(args.build_dir)
    ensure_fmus(build)
    ensure_native_fmus(build, 2)
    steps = int(round(args.stop / 0.0225))
    with tempfile.TemporaryDirectory(prefix="auvnav-bench-stream-") as tmp:
        tmp = Path(tmp)
        print_native(build, args.stop, max(args.repeat, 7), tmp)
        if args.native_only:
            return 0
        times = loop_times(build, args.stop, args.repeat, tmp)
        base = times["in memory (ResultRows)"]
        print(f"pool, {args.stop:g} s = {steps} steps, median of {args.repeat}; load: {os.getloadavg()[0]:.1f}")
        for name, t in times.items():
            print(f"  {name:38s} {t:7.3f} s  {t / steps * 1e6:6.1f} us/step  {t / base:5.2f}x")
        for mode, what in (("run", "the run streamed to --out (simulate_system(out_dir=...))"),
                           ("cli", "auvnav run pool --no-plots (the run and its summary)")):
            short, long = peak_rss(build, 72.0, tmp, mode), peak_rss(build, 720.0, tmp, mode)
            print(f"  peak RSS of {what}: 72 s {short:.0f} MB, 720 s {long:.0f} MB, ratio {long / short:.2f}x "
                  "(target <= 1.3x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
