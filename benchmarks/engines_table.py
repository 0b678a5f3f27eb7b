"""Every system in every engine against our Jacobi run, and the pool's wall time in each, from one run.

    python benchmarks/engines_table.py [--build-dir build] [--repeat 1] [SYSTEM ...]

Packs every system of systems/ with the FMUs of one build and runs it in

* ours: ``auvnav.cosim.master.simulate_system``, Jacobi (the reference of the table);
* libcosim and Ecos: ``auvnav.cosim.engines.run_isolated`` (one child process per engine for all
  systems, every Real connector recorded at every step);
* fmpy.ssp: ``run_fmpy_ssp`` with the system's parameters as its parameter set (it ignores the
  ParameterBindings); its rows are stamped one step early and recorded after the connections
  are copied, so its row k is compared with our row k + 1 (outputs) and k + 2 (inputs: they hold
  what the next step uses); its first step sees every input at 0.0 (docs/engines.md);
* the C host (tests/chost/chost.c, a plain FMI 2.0 host in C, Jacobi as ours): every system with
  the pythonfmu FMUs (the libpython preload and the environment of tests/chost/README.md), and
  every system made of the Vehicle, Sonar, Navigator and Smoother with their native (C) FMUs
  (``auvnav build --native``; no Python in the host's environment), against our all-Python run;
  skipped without a C compiler.

It prints two markdown tables: the largest |engine - ours| over every column our master records
(every output connector and every connected input; angles modulo 360 deg) and every row, per
system and engine, with the column where it is; and the
pool's wall time per engine, stepping alone ("loop", nothing recorded where the engine lets us)
and with loading and initialization ("total"), the median of ``--repeat`` runs, with the ratio to
ours; the pool's rows for the C host with either kind of FMU, and ours with the native FMUs (our
master steps an all-native system in C). The machine is shared: say so.
Given system names, only those rows are run (the pool is still timed).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import REPO, machine, median, system_parameters

from auvnav.cosim import ssp
from auvnav.cosim.build import ensure_fmus
from auvnav.cosim.engines import ecos_missing, run_fmpy_ssp, run_isolated
from auvnav.cosim.hardexit import hard_exit
from auvnav.cosim.master import simulate_system
from auvnav.cosim.native import ensure_native_fmus, find_cc, native_dir, native_models

sys.path.insert(0, str(REPO / "tests"))
import chost_tools as ct  # noqa: E402

NO_PYTHON = {"PATH": "/usr/bin:/bin"}


def largest_difference(r, ours, degrees: set, shift: int = 0, inputs: set = frozenset(),
                       input_shift: int = 0) -> tuple[float, str]:
    """(max |r - ours|, the column) over our columns and the rows both have (``r``'s row k
    against our row k + shift, + input_shift for ``inputs``); angles (``degrees``) modulo 360
    deg; inf if a column is missing."""
    worst, where = 0.0, ""
    for c in ours.columns:
        if c not in r.columns:
            return float("inf"), c
        k = shift + (input_shift if c in inputs else 0)
        n = min(len(r), len(ours) - k)
        d = np.abs(np.asarray(r[c][:n]) - np.asarray(ours[c][k:k + n]))
        if c in degrees:
            d = np.abs(d - 360.0 * np.round(d / 360.0))
        if len(d) and float(np.max(d)) > worst:
            worst, where = float(np.max(d)), c
    return worst, where


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "-" for ch in text)


class _ColumnResult:
    """The C host's columns (time first) with the ``Result`` reading largest_difference needs."""

    def __init__(self, cols: dict):
        self.time = cols["time"]
        self.columns = {k: v for k, v in cols.items() if k != "time"}

    def __getitem__(self, name):
        return self.time if name == "time" else self.columns[name]

    def __len__(self):
        return len(self.time)


def input_columns(system) -> set:
    return {f"{c}.{n}" for c, comp in system.components.items() for n, conn in comp.connectors.items()
            if conn.kind == "input"}


def degree_columns(system) -> set:
    return {f"{c}.{n}" for c, comp in system.components.items() for n, conn in comp.connectors.items()
            if getattr(conn, "unit", None) == "deg"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", default=str(REPO / "build"))
    ap.add_argument("--repeat", type=int, default=1, help="timing runs of the pool per engine (median)")
    ap.add_argument("systems", nargs="*", help="the systems of the first table (default: every one of systems/)")
    args = ap.parse_args()

    build = Path(args.build_dir)
    ensure_fmus(build)
    tmp = Path(tempfile.mkdtemp(prefix="auvnav-engines-"))
    systems = args.systems or sorted(d.name for d in (REPO / "systems").iterdir()
                                     if (d / "SystemStructure.ssd").is_file())
    packed = {s: ssp.pack_system(REPO / "systems" / s, [build], tmp / f"{s}.ssp") for s in systems}
    pool = packed.get("pool") or ssp.pack_system(REPO / "systems" / "pool", [build], tmp / "pool.ssp")
    ecos_reason = ecos_missing()

    ours = {s: simulate_system(p, build_dir=None, algorithm="jacobi", echo_log=False) for s, p in packed.items()}
    runs = {"libcosim": run_isolated("libcosim", {s: (p, {}) for s, p in packed.items()})}
    runs["Ecos"] = run_isolated("ecos", {s: (p, {}) for s, p in packed.items()}) if not ecos_reason else {}
    # the C host: every system with the pythonfmu FMUs, the four-model ones with the native FMUs
    cc = find_cc()
    nat = None
    runs["C host"], runs["C host, native"] = {}, {}
    if cc:
        ensure_native_fmus(build, 2)
        nat = native_dir(build, 2)
        host = ct.compile_host(tmp / "chost")
        models = set(native_models())
        for s in systems:
            for key, dirs in (("C host", [build]), ("C host, native", [nat, build])):
                if key == "C host, native" and not all(Path(c.source).stem in models
                                                       for c in ssp.read_system(packed[s]).components.values()):
                    continue
                try:
                    cols = ct.run_system(host, REPO / "systems" / s, dirs, tmp / _slug(key) / s,
                                         base_env=NO_PYTHON)[0]
                    runs[key][s] = _ColumnResult(cols)
                except (RuntimeError, ValueError, OSError) as e:
                    runs[key][s] = f"{type(e).__name__}: {e}"
    runs["fmpy.ssp"] = {}
    for s, p in packed.items():
        system = ssp.read_system(p)
        flat = {f"{c}.{k}": v for c, q in system_parameters(system).items() for k, v in q.items()
                if not isinstance(v, str)}
        try:
            runs["fmpy.ssp"][s] = run_fmpy_ssp(p, parameters=flat)
        except Exception as e:      # noqa: BLE001 - a row of the table, not a crash
            runs["fmpy.ssp"][s] = f"{type(e).__name__}: {e}"

    # timing: the pool, nothing recorded where the engine allows it
    times = {"ours": [], "libcosim": [], "Ecos": [], "fmpy.ssp": [], "C host": [], "ours, native": [],
             "C host, native": []}
    flat = {f"{c}.{k}": v for c, q in system_parameters(ssp.read_system(pool)).items() for k, v in q.items()}
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = simulate_system(pool, build_dir=None, algorithm="jacobi", echo_log=False)
        times["ours"].append((r.meta["wall_time"], time.perf_counter() - t0))
        for engine, key in (("libcosim", "libcosim"), ("ecos", "Ecos")):
            if engine == "ecos" and ecos_reason:
                continue
            r = run_isolated(engine, {"pool": (pool, {"record": False})})["pool"]
            times[key].append((r.meta["wall_time"], r.meta["wall_time"] + r.meta["setup_time"]))
        t0 = time.perf_counter()
        r = run_fmpy_ssp(pool, parameters=flat)
        times["fmpy.ssp"].append((None, time.perf_counter() - t0))
        if cc:
            t0 = time.perf_counter()
            r = simulate_system(REPO / "systems" / "pool", build_dir=build, algorithm="jacobi", echo_log=False,
                                fmu_dirs=[nat])
            times["ours, native"].append((r.meta["wall_time"], time.perf_counter() - t0))
            for key, dirs in (("C host", [build]), ("C host, native", [nat, build])):
                _, _, loop, wall = ct.run_system(host, REPO / "systems" / "pool", dirs, tmp / "timing" / _slug(key),
                                                 base_env=NO_PYTHON)
                times[key].append((loop, wall))

    print(f"machine: {machine()}")
    print(f"{len(systems)} systems, FMUs of {build}; Ecos: {ecos_reason or 'available'}; "
          f"C host: {'compiled with ' + cc if cc else 'no C compiler, not run'}\n")
    engines = ("libcosim", "Ecos", "fmpy.ssp", "C host", "C host, native")
    print("| system | " + " | ".join(engines) + " |")
    print("|---" * (len(engines) + 1) + "|")
    for s in systems:
        cells = []
        for engine in engines:
            r = runs[engine].get(s)
            if r is None:
                cells.append("n/a (a component without a C port)" if engine == "C host, native" and cc
                             else "not run")
            elif isinstance(r, str):
                cells.append(f"failed: {r.splitlines()[0][:60]}")
            else:
                system = ssp.read_system(packed[s])
                fs = engine == "fmpy.ssp"
                d, col = largest_difference(r, ours[s], degree_columns(system), shift=1 if fs else 0,
                                            inputs=input_columns(system), input_shift=1 if fs else 0)
                cells.append(f"{d:.3g}" + (f" ({col})" if d > 0 else ""))
        print(f"| {s} | {' | '.join(cells)} |")
    base_loop, base_total = (median([t[i] for t in times["ours"]]) for i in (0, 1))
    _, pool_stop, pool_step = ssp.read_system(pool).default_experiment
    print(f"\npool, {int(round(pool_stop / pool_step))} steps, median of {args.repeat}:\n")
    print("| engine | loop [ms] | total [ms] | total / ours |")
    print("|---|---|---|---|")
    for engine, ts in times.items():
        if not ts:
            print(f"| {engine} | not run | | |")
            continue
        loops = [t[0] for t in ts if t[0] is not None]
        loop = f"{median(loops) * 1e3:.0f}" if loops else ""
        total = median([t[1] for t in ts])
        print(f"| {engine} | {loop} | {total * 1e3:.0f} | {total / base_total:.2f} |")
    hard_exit(0)    # pythonfmu may abort at interpreter exit (auvnav.cosim.hardexit)


if __name__ == "__main__":
    main()
