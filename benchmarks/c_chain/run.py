"""The native pool chain in our master's C step loop against its plain-C floor, in one run.

    python benchmarks/c_chain/run.py [--repeat 21] [--chunk 400] [--build-dir build]

The floor is the same chain (vehicle -> sonar -> navigator -> smoother, the pool's 3200 steps of
0.0225 s) as one plain C function with no FMI between the blocks (``chain.c``): the twins' own
component code (``block.c`` compiled over each native FMU's ``sources/``, without the FMI glue),
the outputs handed on as doubles in the order of the master's Gauss-Seidel loop. Every round of
every variant is asserted equal, bit for bit, to the master's run of the native FMUs (vehicle x,
y, navigator x, y, smoother x, y at every step).

Variants, interleaved round by round (the order rotating), each run timed in C calls of
``--chunk`` steps; medians per macro step over every chunk of every round (a preempted chunk does
not move them) and over whole runs:

1. floor: direct calls, one LTO build (``floor_chain``);
2. floor + one indirect call per block (``floor_chain_indirect``);
   floor + each block's input scans of ``instance.c`` before its step (``floor_chain_scanned``);
3. the instances' doStep without the FMI glue (``floor_chain_instance``: the input scans and the
   step rule of ``instance.c``, no set/get, no value references);
4. the same, also copying the master's row (every output, then every input: 29 values a step);
5. our master's C step loop on the native FMUs (``auvnav.cosim.steploop``): the loop alone (the
   time inside ``steploop.Loop.run``: fmi2SetReal / fmi2DoStep / fmi2GetReal per FMU, the rows)
   and the master's loop wall time (``meta["wall_time"]``: also the step checks and the result
   rows' append).

Target: the master's C step loop within 2x of the floor.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import numpy as np  # noqa: E402
from common import REPO, interleaved, machine, master_run, median, native_setup, system_parameters  # noqa: E402

from auvnav.cosim import steploop  # noqa: E402
from auvnav.cosim.native import cc_command  # noqa: E402

POOL = REPO / "systems" / "pool"
#: chain order (the master's Gauss-Seidel order), model, the twin's component source
BLOCKS = (("vehicle", "Vehicle"), ("sonar", "Sonar"), ("navigator", "Navigator"), ("smoother", "Smoother"))
#: the connected inputs of each block, from its upstream outputs (systems/pool/SystemStructure.ssd)
INPUTS = {"sonar": {"x": ("vehicle", "x"), "y": ("vehicle", "y"), "theta": ("vehicle", "theta")},
          "navigator": {"range": ("sonar", "range"), "bearing": ("sonar", "bearing"),
                        "speed": ("vehicle", "speed_measured"), "heading": ("vehicle", "heading_measured")},
          "smoother": {"x_in": ("navigator", "x"), "y_in": ("navigator", "y")}}
#: floor_chain_instance's index table, in its order
INSTANCE_INDICES = (("vehicle", ("x", "y", "theta", "speed_measured", "heading_measured")),
                    ("sonar", ("x", "y", "theta", "range", "bearing")),
                    ("navigator", ("range", "bearing", "speed", "heading", "x", "y")),
                    ("smoother", ("x_in", "y_in", "x", "y")))
#: every output of each block, as the master records them (its row: these, then the inputs)
ROW_OUTPUTS = {"vehicle": ("x", "y", "theta", "v", "r", "speed_measured", "heading_measured"),
               "sonar": ("range", "bearing", "head", "clearance", "clearance_surface"),
               "navigator": ("x", "y", "border_x", "border_y", "correction"), "smoother": ("x", "y", "t_ref")}
COLUMNS = ("vehicle.x", "vehicle.y", "navigator.x", "navigator.y", "smoother.x", "smoother.y")
VARIANTS = ("floor", "floor + indirect call", "floor + input scans", "instance doStep", "instance + rows", "C step loop",
            "master loop")
FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-fvisibility=hidden", "-fno-semantic-interposition",
         "-flto", "-Wall", "-Wextra", "-Wno-unused-function")


def build_floor(nat: Path, out_dir: Path) -> ctypes.CDLL:
    """Compile block.c over each native FMU's own sources/ (unpacked from the built FMU) and
    chain.c into one shared library (one LTO link)."""
    cc = cc_command()
    objects = []
    for comp, model in BLOCKS:
        src = out_dir / model
        with zipfile.ZipFile(nat / f"{model}.fmu") as z:
            for name in z.namelist():
                if name.startswith("sources/") and not name.endswith("/"):
                    (src / Path(name).relative_to("sources")).parent.mkdir(parents=True, exist_ok=True)
                    (src / Path(name).relative_to("sources")).write_bytes(z.read(name))
        component = next((REPO / "fmus" / model / "native").glob("*.c")).name
        obj = out_dir / f"{comp}.o"
        subprocess.run([*cc, *FLAGS, f"-DFLOOR_{comp.upper()}", f"-DFLOOR_PREFIX=floor_{comp}",
                        f'-DFLOOR_COMPONENT="{component}"', f"-I{src}", "-c", "-o", str(obj), str(HERE / "block.c")],
                       check=True)
        objects.append(str(obj))
    lib = out_dir / "libfloor.so"
    subprocess.run([*cc, *FLAGS, "-shared", "-o", str(lib), str(HERE / "chain.c"), *objects, "-lm"], check=True)
    dll = ctypes.CDLL(str(lib))
    p, d = ctypes.c_void_p, ctypes.c_double
    for comp, _ in BLOCKS:
        getattr(dll, f"floor_{comp}_new").restype = p
        getattr(dll, f"floor_{comp}_new").argtypes = [ctypes.c_char_p, d, d]
        getattr(dll, f"floor_{comp}_set").argtypes = [p, ctypes.c_char_p, d]
        getattr(dll, f"floor_{comp}_real_index").argtypes = [ctypes.c_char_p]
        getattr(dll, f"floor_{comp}_reals").restype = ctypes.POINTER(d)
        getattr(dll, f"floor_{comp}_reals").argtypes = [p]
        getattr(dll, f"floor_{comp}_init").argtypes = [p]
        getattr(dll, f"floor_{comp}_failure").restype = ctypes.c_char_p
        getattr(dll, f"floor_{comp}_failure").argtypes = [p]
        getattr(dll, f"floor_{comp}_free").argtypes = [p]
    for name in ("floor_chain", "floor_chain_indirect", "floor_chain_scanned"):
        getattr(dll, name).restype = ctypes.c_long
        getattr(dll, name).argtypes = [p, p, p, p, d, d, ctypes.c_long, ctypes.c_long, ctypes.POINTER(d)]
    dll.floor_chain_instance.restype = ctypes.c_long
    ip = ctypes.POINTER(ctypes.c_int)
    dll.floor_chain_instance.argtypes = [p, p, p, p, ctypes.POINTER(ctypes.POINTER(d)), ip, ctypes.c_int, ip, ip,
                                         ctypes.POINTER(d), d, d, ctypes.c_long, ctypes.c_long, ctypes.POINTER(d)]
    return dll


class FloorChain:
    """The four blocks instantiated and initialized as the master does: parameters from the
    .ssv, then in chain order each block's inputs from its upstream blocks' initial outputs."""

    def __init__(self, dll, params: dict, t0: float, stop: float):
        self.dll = dll
        self.inst = {}
        for comp, _ in BLOCKS:
            inst = getattr(dll, f"floor_{comp}_new")(comp.encode(), t0, stop)
            for name, value in params.get(comp, {}).items():
                if getattr(dll, f"floor_{comp}_set")(inst, name.encode(), float(value)) != 0:
                    raise SystemExit(f"floor: {comp} has no variable {name!r} (systems/pool/{comp}.ssv)")
            for name, (src, out) in INPUTS.get(comp, {}).items():
                getattr(dll, f"floor_{comp}_set")(inst, name.encode(), self.real(src, out))
            if getattr(dll, f"floor_{comp}_init")(inst) != 0:
                raise SystemExit(f"floor: {comp} initialization failed: "
                                 f"{getattr(dll, f'floor_{comp}_failure')(inst).decode()}")
            self.inst[comp] = inst

    def index(self, comp: str, name: str) -> int:
        k = getattr(self.dll, f"floor_{comp}_real_index")(name.encode())
        if k < 0:
            raise SystemExit(f"floor: {comp} has no Real variable {name!r}")
        return k

    def real(self, comp: str, name: str) -> float:
        return getattr(self.dll, f"floor_{comp}_reals")(self.inst[comp])[self.index(comp, name)]

    def run(self, variant: str, t0: float, h: float, n: int, chunk: int) -> tuple[np.ndarray, list[float]]:
        """(rows (n, 6), wall time [s] of each C call of ``chunk`` steps)."""
        rows = np.empty((n, 6))
        insts = [self.inst[c] for c, _ in BLOCKS]
        if variant in ("instance", "wide"):
            dp = ctypes.POINTER(ctypes.c_double)
            reals = (dp * 4)(*[getattr(self.dll, f"floor_{c}_reals")(self.inst[c]) for c, _ in BLOCKS])
            ix = [self.index(c, v) for c, names in INSTANCE_INDICES for v in names]
            index = (ctypes.c_int * len(ix))(*ix)
            # the master's row: every output of every block, then every input (results.csv's columns)
            cols = [(b, v) for b, (c, _) in enumerate(BLOCKS) for v in ROW_OUTPUTS[c]]
            cols += [(b, v) for b, (c, _) in enumerate(BLOCKS) for v in INPUTS.get(c, {})]
            width = len(cols) if variant == "wide" else 0
            wc = (ctypes.c_int * len(cols))(*[b for b, _ in cols])
            wi = (ctypes.c_int * len(cols))(*[self.index(BLOCKS[b][0], v) for b, v in cols])
            # one chunk's rows, touched before timing and reused chunk after chunk (steploop's rows
            # of a chunk, 400 x 29 doubles, come from the heap the allocator reuses)
            wide = np.zeros((chunk, max(width, 1)))
            f = self.dll.floor_chain_instance
            pre = (*insts, reals, index, width, wc, wi, None)
        else:
            f = {"direct": self.dll.floor_chain, "indirect": self.dll.floor_chain_indirect,
                 "scanned": self.dll.floor_chain_scanned}[variant]
            pre = tuple(insts)
        walls = []
        for k0 in range(0, n, chunk):
            m = min(chunk, n - k0)
            ptr = rows[k0:].ctypes.data_as(ctypes.POINTER(ctypes.c_double))
            args = pre
            if len(pre) > 4:
                args = (*pre[:-1], wide.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
            t_start = time.perf_counter()
            done = f(*args, t0, h, k0, m, ptr)
            walls.append(time.perf_counter() - t_start)
            if done != m:
                raise SystemExit(f"floor ({variant}): a block failed at step {k0 + done + 1} of {n}")
        return rows, walls

    def close(self):
        for comp, inst in self.inst.items():
            getattr(self.dll, f"floor_{comp}_free")(inst)
        self.inst = {}


def main() -> None:
    setup = native_setup(__doc__, POOL, 21, lambda ap: ap.add_argument(
        "--chunk", type=int, default=400, help="steps per timed C call (default 400)"))
    args, build, nat, system = setup.args, setup.build, setup.native, setup.system
    params = system_parameters(system)
    t0, stop, h, n = setup.t0, setup.stop, setup.step, setup.n_steps

    # the C loop alone: the time inside steploop.Loop.run, one call per chunk of --chunk steps
    loop_times: list[float] = []
    original_run, original_chunk = steploop.Loop.run, steploop.CHUNK

    def timed_run(self, *a, **k):
        t_start = time.perf_counter()
        try:
            return original_run(self, *a, **k)
        finally:
            loop_times.append(time.perf_counter() - t_start)

    def run_master():
        return master_run(system, build, [nat])

    ref = run_master()
    if ref.meta.get("step_loop") != "c":
        raise SystemExit(f"the master did not step in C (step_loop = {ref.meta.get('step_loop')!r})")
    expected = np.column_stack([np.asarray(ref[c])[1:] for c in COLUMNS])
    if expected.shape != (n, 6):
        raise SystemExit(f"the master recorded {expected.shape[0]} steps, expected {n}")

    # per variant: the whole run's time of each round, and the per-step time of every chunk
    runs: dict[str, list[float]] = {k: [] for k in VARIANTS}
    chunks: dict[str, list[float]] = {k: [] for k in VARIANTS if k != "master loop"}
    steploop.Loop.run, steploop.CHUNK = timed_run, args.chunk
    try:
        with tempfile.TemporaryDirectory(prefix="auvnav-c-chain-") as tmp:
            dll = build_floor(nat, Path(tmp))

            def floor(variant, key):
                def run():
                    ch = FloorChain(dll, params, t0, stop)
                    try:
                        rows, walls = ch.run(variant, t0, h, n, args.chunk)
                    finally:
                        ch.close()
                    equal(rows, expected, key)
                    runs[key].append(sum(walls))
                    chunks[key] += per_step(walls, n, args.chunk)
                return run

            def master():
                loop_times.clear()
                r = run_master()
                equal(np.column_stack([np.asarray(r[c])[1:] for c in COLUMNS]), expected, "master")
                if len(loop_times) != -(-n // args.chunk):
                    raise SystemExit(f"the C loop ran in {len(loop_times)} calls, expected {-(-n // args.chunk)}")
                runs["C step loop"].append(sum(loop_times))
                chunks["C step loop"] += per_step(loop_times, n, args.chunk)
                runs["master loop"].append(r.meta["wall_time"])

            interleaved({"floor": floor("direct", "floor"), "indirect": floor("indirect", "floor + indirect call"),
                         "scanned": floor("scanned", "floor + input scans"),
                         "instance": floor("instance", "instance doStep"),
                         "wide": floor("wide", "instance + rows"), "master": master}, args.repeat)
    finally:
        steploop.Loop.run, steploop.CHUNK = original_run, original_chunk
    report(runs, chunks, n, expected, args)


def per_step(walls: list[float], n: int, chunk: int) -> list[float]:
    """us per step of each chunk."""
    return [w / min(chunk, n - k * chunk) * 1e6 for k, w in enumerate(walls)]


def equal(rows: np.ndarray, expected: np.ndarray, what: str) -> None:
    """Bit for bit (NaNs included) or exit naming the first differing step and column."""
    a, b = rows.view(np.uint64), expected.view(np.uint64)
    if not np.array_equal(a, b):
        k, j = map(int, np.argwhere(a != b)[0])
        raise SystemExit(f"{what}: step {k + 1}, {COLUMNS[j]} = {float(rows[k, j])!r}, the master's native run "
                         f"{float(expected[k, j])!r}: not bit for bit")


def report(runs: dict, chunks: dict, n: int, expected: np.ndarray, args) -> None:
    whole = {k: median(v) / n * 1e6 for k, v in runs.items()}
    part = {k: median(v) for k, v in chunks.items()}
    print(f"machine: {machine()}")
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"pool: {n} macro steps of 4 blocks, {args.repeat} interleaved rounds, in chunks of {args.chunk} steps; "
          f"every round bit for bit equal to the master's native run ({expected.size} values; final vehicle "
          f"({float(expected[-1, 0])!r}, {float(expected[-1, 1])!r}), navigator ({float(expected[-1, 2])!r}, "
          f"{float(expected[-1, 3])!r}), smoother ({float(expected[-1, 4])!r}, {float(expected[-1, 5])!r}))")
    print(f"{'us per macro step':<24} {'chunks':>8} {'x floor':>8} {'runs':>8} {'x floor':>8}   runs min..max")
    for k in VARIANTS:
        c = f"{part[k]:8.3f} {part[k] / part['floor']:8.2f}" if k in part else f"{'':8} {'':8}"
        lo, hi = min(runs[k]) / n * 1e6, max(runs[k]) / n * 1e6
        print(f"{k:<24} {c} {whole[k]:8.3f} {whole[k] / whole['floor']:8.2f}   {lo:.3f}..{hi:.3f}")
    ratio = part["C step loop"] / part["floor"]
    print(f"C step loop / floor = {ratio:.2f} (chunk medians; whole runs "
          f"{whole['C step loop'] / whole['floor']:.2f}), target <= 2: {'met' if ratio <= 2 else 'NOT met'}")
    print("where the C step loop's time over the floor goes, per macro step (differences of the chunk medians):")
    print(f"  one indirect call per block:                 {part['floor + indirect call'] - part['floor']:7.3f} us")
    print(f"  the instances' doStep (input scans, rule):   "
          f"{part['instance doStep'] - part['floor + indirect call']:7.3f} us")
    print(f"    of which the input scans (floor + scans):  {part['floor + input scans'] - part['floor']:7.3f} us")
    print(f"  the master's rows (29 values a step):        "
          f"{part['instance + rows'] - part['instance doStep']:7.3f} us")
    print(f"  FMI set/get calls (value references, checks): "
          f"{part['C step loop'] - part['instance + rows']:7.3f} us")
    print(f"  the master around the C loop (whole runs):   {whole['master loop'] - whole['C step loop']:7.3f} us")


if __name__ == "__main__":
    main()
