"""The co-simulation master: runs an SSP system of FMI 2.0 and FMI 3.0 co-simulation FMUs with fmpy.

The co-simulation algorithm only (order, coupling, checks, results, the abort path): every FMI
call goes through the host of its component's kind (:mod:`auvnav.cosim.hosts`: FMI 2, FMI 3, the
in-C step loop); no model is known here by name.

Fixed step, two algorithms:

* ``gauss-seidel`` (default): the components step one after the other in the order of the
  connections (upstream first, as a SIMULINK diagram evaluates its blocks), and each sets its
  inputs from the outputs its upstream components have just computed for the end of this step.
  Feedback connections see the previous step's values. A system whose connections close a cycle
  (a closed loop) is ordered by :func:`ssp.topological_order` from the component that comes
  first in the SSD, so the loop is broken at the connection into that component: it steps from t
  to t + h with the inputs its feedback sources computed at t (a zero-order hold: a sampled
  controller, and no algebraic loop), and every other component sees this step's values.
* ``jacobi``: every component sets its inputs from the outputs of the previous communication
  point, then all step; every coupling is one step late (what libcosim and fmpy.ssp do).

Initialization goes component by component in the same order: parameters, then the inputs from
the upstream components' initialized outputs, then exitInitializationMode. A feedback input keeps
its start value there; results record at the start time the value the first step sets, the
initialized output of its source (as libcosim and Ecos show it).

A run (:meth:`Simulation.run`) is three parts: ``_experiment`` (start, stop, step from the call or
the SSD; a stop time that is not finite or less than one step after the start is refused),
``_initialize`` (instantiate all, then initialize each as above, then the initialization check
its model declares, :mod:`auvnav.cosim.checks`) and the step loop (:mod:`auvnav.cosim.stepping`).
Every way a run ends early (an FMU call failing, a component refusing its parameters, a step
check's message, Ctrl-C) raises ``Abort(message, kind)``, and ``run`` hands it to ``_abort``, the
one place that frees the instances, writes the message and the kind (``failed``, ``diverged``,
``interrupted``, ``stopped``) to ``meta["error"]`` and ``meta["status"]`` and raises CosimError
with the partial Result.

The step loop is the hot path: value references and ctypes argument arrays are built once, each
component costs one set, one doStep and one get of its Reals a step (the bare C functions of its
host, :meth:`~auvnav.cosim.hosts.FmuHost.step_functions`), and each recorded communication point
goes to a record sink as one tuple ``(t, outputs of each component..., inputs of each
component...)`` through its ``append``. After each step:

* recording: every ``output_interval``-th communication point (the step stays h);
* the step checks, a list of ``check(t, outs, ins) -> None | message``
  (:func:`auvnav.cosim.checks.step_checks`): the stop signals (SIGINT and SIGTERM only set a flag,
  :class:`~auvnav.cosim.checks.StopSignals`, so Ctrl-C no longer arrives inside an FMU call as a
  KeyboardInterrupt that the FMU reports as its failure), a NaN or inf on any output connector,
  the error bounds the system declares (SSD annotation ``org.auvnav.checks``), and the step
  checks the components' models declare (such as a collision stop), each made with the run's
  parameter values of its component. A message is a ``str`` or a
  :class:`~auvnav.cosim.checks.Stop` carrying its kind; the step it fires on is recorded even when
  it is not an every-k-th one, then ``Abort`` ends the run (a ``stopped`` one: the CLI exits 1
  with the rows up to and including that step).

Sinks (``sink=`` of :meth:`Simulation.run`, a factory ``names -> sink``; protocol ``append``,
``len``, optional ``start(meta)`` once after initialization, ``close(meta) -> Result``):
:class:`~auvnav.cosim.results.ResultRows` keeps the records in memory (the library's default);
:class:`~auvnav.cosim.results.ResultStream` streams results.csv and results.json, published by
renames at most every 0.5 s and at the end, and keeps the values as float64 (the CLI, ``simulate_system(out_dir=...)``).
A progress bar on stderr (:class:`_Progress`) shows on a terminal once a run has taken 2 s, or
always with ``progress=True``.

When every FMU of a system is native (``auvnav build --native``: C, no Python inside), the same
loop runs in C (:class:`~auvnav.cosim.hosts.CLoop`, the same calls in the same order, compiled
with the system's cc on first use): a Python frame per FMI call would cost ten times what the
native FMUs compute. It returns to Python after every chunk of ``steploop.CHUNK`` steps, where
the chunk goes to the sink in one ``append_block(times, block)`` (a sink offers it beside
``append``) and where whatever runs between steps in the Python loop (progress, Ctrl-C, stop
checks) runs once per chunk. ``Simulation(step_loop="python")`` keeps the Python loop;
``results.json`` records which ran (``step_loop``).

FMI 3.0 FMUs (pythonfmu3) may be mixed with FMI 2.0 ones. ``fmi_version=3`` (``auvnav run
--fmi-version 3``) resolves each component's FMU from ``<build_dir>/fmi3/`` instead of
``<build_dir>/`` (a packed .ssp always uses the FMUs inside it); ``fmu_dirs`` (``auvnav run
--native``) are searched before that folder.
"""

from __future__ import annotations

import shutil
import signal
import sys
import tempfile
from contextlib import nullcontext
from pathlib import Path

from . import checks as _checks
from . import ssp
from .progress import RunProgress as _Progress
from .checks import StopSignals
from .components import Component, open_component, parameter_pairs, parameter_values, wire
from .errors import CosimError
from .fmi import FmuLog
from .hosts import FMI2_ERROR, CLoop, extraction_root
from .locks import output_lock
from .results import Result, ResultRows, ResultStream
from .stepping import ALGORITHMS, Abort, Experiment, StepFailure, c_steps, experiment, python_steps, step_plan
from .values import SEED_RANGE, check_seed
from .values import coerce as _coerce  # noqa: F401 - grid.py coerces grid values with it

__all__ = ["ALGORITHMS", "CosimError", "Simulation", "simulate_system", "check_seed", "extraction_root",
           "SEED_RANGE", "FMI3_SUBDIR"]

#: where ``fmi_version=3`` looks for FMI 3.0 FMUs, relative to the build folder
FMI3_SUBDIR = "fmi3"


class Simulation:
    """One run of a system. Use :func:`simulate_system` unless you need the pieces."""

    def __init__(self, system: ssp.System, *, build_dir: Path | str | None = None, echo_log: bool = True,
                 fmi_version: int = 2, fmu_dirs=(), step_loop: str = "auto"):
        if fmi_version not in (2, 3):
            raise CosimError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
        if step_loop not in ("auto", "python"):
            raise CosimError(f"step_loop must be 'auto' or 'python', got {step_loop!r}")
        self.fmi_version = fmi_version
        self.system = system
        self.build_dir = Path(build_dir) if build_dir else None
        #: folders searched for a component's FMU before the build folder (e.g. the native FMUs)
        self.fmu_dirs = [Path(d) for d in fmu_dirs]
        #: "auto": the step loop runs in C when every FMU is native (hosts.CLoop); "python": never
        self.step_loop = step_loop
        self.logger = FmuLog(echo_log)
        self.components: list[Component] = []
        self._tmp = None
        #: component -> the value its ``seed`` parameter holds after initialization (read back)
        self.seeds: dict[str, int] = {}

    # -- set-up -----------------------------------------------------------------------------
    def load(self, record=()) -> None:
        """Resolve, extract and read every FMU; check every connector against its FMU.
        ``record``: more outputs to record, "component.variable" (an FMU output that the SSD
        does not declare as a connector)."""
        system = self.system
        try:
            _checks.declared_checks(system)         # a bad annotation is reported before any FMU is read
        except ssp.SspError as e:
            raise CosimError(str(e)) from None
        order = ssp.topological_order(system)
        search = self.fmu_dirs + ([self.build_dir / FMI3_SUBDIR if self.fmi_version == 3 else self.build_dir]
                                  if self.build_dir else [])
        for name in order:
            self.components.append(open_component(system, name, search, lambda n=name: _unzip_dir(self, n)))
        wire(system, self.components, record)
        self._index = {c.name: i for i, c in enumerate(self.components)}

    # -- run --------------------------------------------------------------------------------
    def run(self, *, start_time: float | None = None, stop_time: float | None = None, step_size: float | None = None,
            algorithm: str = "gauss-seidel", parameters: dict | None = None, seed: int | None = None,
            progress: bool | None = None, output_interval: int = 1, sink=None, checks=(),
            signals: StopSignals | None = None) -> Result:
        """Initialize every component, step the system to the stop time, free the instances and
        return the Result; on failure raise CosimError whose ``result`` keeps every recorded step.

        ``output_interval`` k records every k-th communication point (t0, t0 + k h, ...; the step
        stays h, the checks run every step). ``sink`` is a factory ``names -> sink`` (default
        :class:`ResultRows`; :class:`~auvnav.cosim.results.ResultStream` streams to results.csv).
        ``checks`` are more step checks (:mod:`auvnav.cosim.checks`); ``signals`` a
        :class:`StopSignals` the caller has installed (default: installed for the run).
        ``progress``: a progress bar on stderr (None: on a terminal, for runs longer than a few
        seconds)."""
        exp = experiment(self.system, start_time, stop_time, step_size, algorithm)
        every = _output_interval(output_interval)
        if not self.components:
            self.load()
        values = parameter_values(self.system, self.components, parameters or {}, seed)
        comps = self.components
        out_names = [[f"{c.name}.{p.name}" for p in c.outputs] for c in comps]
        names = [n for comp in out_names for n in comp]
        names += [f"{c.name}.{p.name}" for c in comps for p in c.inputs]
        meta = {"system": self.system.name, "algorithm": algorithm, "step_size": exp.h, "start_time": exp.t0,
                "stop_time": exp.t_end, "seed": None if seed is None else check_seed(seed),
                "output_interval": every, "status": "running",
                "fmi_versions": {c.name: c.host.fmi_version for c in comps}}
        with StopSignals() if signals is None else nullcontext(signals) as flag:
            try:
                stops = self._step_checks(out_names, flag, values)
            except ssp.SspError as e:
                raise CosimError(str(e)) from None
            stops += list(checks)
            sink = ResultRows(names) if sink is None else sink(names)
            try:
                wall = self._initialize_and_step(exp, values, meta, sink, _Progress(exp, progress), every, stops)
            except Abort as e:
                raise self._abort(e, sink, meta) from None
        self._free(terminate=True)
        meta["status"] = "ok"
        meta["wall_time"] = wall
        meta["real_time_factor"] = (exp.t_end - exp.t0) / wall if wall > 0 else float("inf")
        errors = self.logger.errors()
        if errors:      # an FMU that logged an error but went on: not echoed so far (FmuLog)
            meta["fmu_errors"] = errors
            if self.logger.echo:
                for m in errors:
                    print(f"Error: {m}", file=sys.stderr)
        return sink.close(meta)

    def _initialize_and_step(self, exp: Experiment, values: dict, meta: dict, sink, bar, every: int,
                             stops: list) -> float:
        """Initialize, record the start time, run its checks, then the step loop (in C when every
        FMU is native and ``step_loop`` allows it); the wall time [s] of the loop."""
        outs, ins = self._initialize(exp, values)
        meta["seeds"] = dict(self.seeds)
        loop = None if self.step_loop == "python" else self._c_loop(outs, ins)
        meta["step_loop"] = "c" if loop is not None else "python"
        if hasattr(sink, "start"):
            sink.start(meta)
        sink.append((exp.t0, *outs, *ins))
        for check in stops:
            message = check(exp.t0, outs, ins)
            if message is not None:
                raise Abort.stop(message, len(sink))
        if loop is not None:
            return self._c_step_loop(exp, loop, sink, bar, every, stops)
        return self._step_loop(exp, outs, ins, sink, bar, every, stops)

    def _step_checks(self, out_names: list, flag, values: dict) -> list:
        """The run's step checks (:func:`auvnav.cosim.checks.step_checks`); a host that runs the
        same system many times (:mod:`auvnav.cosim.reuse`) keeps what does not change."""
        return _checks.step_checks(self.system, out_names,
                                   {c.name: c.model_description.modelName for c in self.components}, flag,
                                   parameters=values)

    def _c_loop(self, outs: list, ins: list):
        """The C step loop over the initialized components (None: the Python loop runs)."""
        return CLoop.over(self.components, outs, ins)

    def _set_parameters(self, c: Component, values: dict) -> None:
        """Set the component's parameter values, each checked (:func:`parameter_pairs`)."""
        c.host.set_parameters(parameter_pairs(c, values))

    def _initialization_check(self, c: Component):
        """The initialization check of the component's model (:mod:`auvnav.cosim.checks`)."""
        return _checks.initialization_check(c.model_description.modelName)

    def _abort(self, e: Abort, sink, meta: dict) -> CosimError:
        """The one way a run ends early: free every instance, record the reason and the kind of
        stop in the metadata, and give the CosimError (to raise) that carries the partial Result."""
        self._free()
        reason = str(e)
        meta["error"] = reason
        meta["status"] = e.kind
        try:
            result = sink.close(meta)
        except OSError as err:            # the sink cannot write either: what it published stays
            reason += f" (and the results could not be closed: {err})"
            result = None
        return CosimError(reason, result, kind=e.kind, signal=e.signal)

    def _initialize(self, exp: Experiment, values: dict) -> tuple[list, list]:
        """Instantiate every component, then initialize them in order: (setupExperiment,)
        enterInitializationMode, parameters, inputs from the upstream components' initialized
        outputs (not the feedback inputs), exitInitializationMode, the initialization check of
        its model. Returns the outputs and inputs at the start time, one list per component;
        raises Abort naming the component and the call that failed."""
        comps = self.components
        outs = [[0.0] * len(c.outputs) for c in comps]
        callbacks = self.logger.fmi2_callbacks()
        stage = ["instantiate"]
        c = None
        try:
            for c in comps:
                self._instantiate(c, callbacks)
            for ci, c in enumerate(comps):
                self._initialize_one(ci, c, exp, values[c.name], outs, stage)
        except Abort:
            raise
        except CosimError as e:
            raise Abort(str(e)) from None
        except Exception as e:
            raise Abort(f"{c.name if c else '?'}: {stage[0]} failed at t = {exp.t0:g} s: "
                        f"{_fmu_messages(self.logger, c) if c else e}") from None
        # the inputs at the start time: what the first step sets (feedback inputs included)
        ins = [[outs[a][b] for a, b in c.input_sources] for c in comps]
        return outs, ins

    def _initialize_one(self, ci: int, c: Component, exp: Experiment, values: dict, outs: list,
                        stage: list) -> None:
        """Initialize component ``ci`` (see :meth:`_initialize`), its initialized outputs into
        ``outs[ci]``; ``stage[0]`` names the call under way."""
        host = c.host
        stage[0] = "setupExperiment"
        host.setup_experiment(exp.t0, exp.t_end)
        stage[0] = "enterInitializationMode"
        host.enter_initialization()
        stage[0] = "setting parameters"
        self._set_parameters(c, values)
        # inputs from the components initialized before this one; a feedback input (its
        # source comes later in the order) keeps its start value until the first step
        fed = [(p.vr, outs[a][b]) for p, (a, b) in zip(c.inputs, c.input_sources) if a < ci]
        if fed:
            host.set_reals([vr for vr, _ in fed], [v for _, v in fed])
        stage[0] = "exitInitializationMode"
        n_before = len(self.logger.by_instance.get(c.name, []))
        try:
            host.exit_initialization()
            refused = None
        except Exception as e:  # our slaves end a failed setup with fmi2Fatal / fmi3Fatal
            refused = str(e)    # not e: its traceback would keep the instance alive until a gc
        if refused is not None or any(st >= FMI2_ERROR for st, _, _ in
                                      self.logger.by_instance.get(c.name, [])[n_before:]):
            reason = _fmu_messages(self.logger, c, n_before, FMI2_ERROR)
            if reason == "no message from the FMU" and refused is not None:
                reason = refused
            raise Abort(f"{c.name}: initialization failed: {reason}")
        stage[0] = "checking its parameters"
        init_check = self._initialization_check(c)
        if init_check is not None:
            message = init_check(c.name, lambda name: host.read(c.variables[name]), exp.h)
            if message is not None:
                raise Abort(f"{c.name}: initialization failed: {message}")
        if c.outputs:
            outs[ci] = host.get_reals([p.vr for p in c.outputs])
        stage[0] = "reading the seed back"
        if "seed" in c.variables:
            self.seeds[c.name] = host.read(c.variables["seed"])

    # -- the step loops (stepping.py) ---------------------------------------------------------
    def _step_loop(self, exp: Experiment, outs: list, ins: list, sink, bar: "_Progress", every: int,
                   stops: list) -> float:
        """The Python step loop (:func:`auvnav.cosim.stepping.python_steps`); its wall time [s]."""
        return python_steps(step_plan(self.components), exp, outs, ins, sink, bar, every, stops,
                            lambda e, t, k: _loop_abort(self.logger, e, t, k, exp.n_steps, sink))

    def _c_step_loop(self, exp: Experiment, loop: CLoop, sink, bar: "_Progress", every: int, stops: list) -> float:
        """The C step loop (:func:`auvnav.cosim.stepping.c_steps`): the same records bit for bit."""
        return c_steps(loop, self.components, exp, sink, bar, every, stops,
                       lambda e, t, k: _loop_abort(self.logger, e, t, k, exp.n_steps, sink))

    # -- instances ----------------------------------------------------------------------------
    def _instantiate(self, c: Component, callbacks) -> None:
        """Load the FMU's library and instantiate the component (``c.host``). A host that runs
        the same system many times (:mod:`auvnav.cosim.workers`) overrides this and
        :meth:`_release` to keep the loaded instance and reset it instead."""
        c.host.instantiate(self.logger, callbacks)

    def _release(self, c: Component, terminate: bool) -> None:
        """End a component's instance after a run (terminate if it completed) and free it."""
        c.host.release(terminate)

    def _free(self, terminate: bool = False) -> None:
        for c in self.components:
            if c.slave is not None:
                self._release(c, terminate)

    def close(self) -> None:
        self._free()
        if self._tmp:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None


def _fmu_messages(logger, c: Component, since: int = 0, min_status: int = 1) -> str:
    """The FMU's log messages of at least ``min_status`` since message ``since``, joined, each
    without the instance name our slaves put in front (the caller names the component).
    pythonfmu's own "Fatal py exception" line only repeats that a Python call raised: the
    slave's message says why, so that line is left out when there is another."""
    msgs = [m for status, _, m in logger.by_instance.get(c.name, [])[since:] if status >= min_status]
    msgs = [m for m in msgs if not m.startswith("Fatal py exception")] or msgs
    return "; ".join(_unprefixed(m, c.name) for m in msgs) or "no message from the FMU"


def _loop_abort(logger, e: BaseException, t: float, k: int, n_steps: int, sink) -> Abort:
    """What ends a step loop (either one) at time ``t``, step ``k``: a failed FMI call, Ctrl-C
    (exit 130), or a sink that could not write (a full disk: the blocks before stay)."""
    if isinstance(e, StepFailure):
        return Abort(f"{e.component.name}: {e.call} failed at t = {e.time:.4f} s (step {k + 1} of {n_steps}): "
                     f"{_fmu_messages(logger, e.component)}; results keep the {len(sink)} communication points "
                     "before it")
    if isinstance(e, KeyboardInterrupt):
        return Abort(f"interrupted at t = {t:.4f} s; results keep the {len(sink)} communication points "
                     "before it", "interrupted", signal.SIGINT)
    return Abort(f"cannot write the results at t = {t:.4f} s: {e}")


def _unzip_dir(sim: Simulation, name: str) -> Path:
    """Where component ``name``'s FMU is unpacked when the cache of unpacked FMUs cannot take
    it (:mod:`auvnav.cosim.hosts.fmucache`): the run's folder in the temporary folder, made on
    first use and removed by :meth:`Simulation.close`."""
    if sim._tmp is None:
        sim._tmp = tempfile.mkdtemp(prefix="auvnav-run-", dir=extraction_root())
    return Path(sim._tmp) / name


def _unprefixed(message: str, name: str) -> str:
    return message[len(name) + 2:] if message.startswith(name + ": ") else message


def _output_interval(k) -> int:
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise CosimError(f"output interval must be a whole number of steps >= 1, got {k!r}")
    return k


def simulate_system(system, *, build_dir="build", algorithm="gauss-seidel", start_time=None, stop_time=None,
                    step_size=None, parameters=None, seed=None, progress=None, echo_log=True,
                    fmi_version: int = 2, out_dir=None, output_interval: int = 1, record=(), sink=None,
                    checks=(), signals=None, fmu_dirs=(), step_loop: str = "auto") -> Result:
    """Run an SSP system (folder, .ssd or .ssp) and return its :class:`Result`.

    ``parameters`` maps "component.variable" to a value (applied after the SSD's bindings),
    ``seed`` sets every component's ``seed`` parameter. ``fmi_version=3`` takes the FMUs of a
    system folder from ``<build_dir>/fmi3/`` (``auvnav build --fmi-version 3``). ``out_dir``:
    stream results.csv and results.json into that folder as the run goes
    (:class:`~auvnav.cosim.results.ResultStream`, holding its lock, :func:`~auvnav.cosim.locks.output_lock`).
    ``output_interval`` k records every k-th step; ``record`` names more FMU outputs to record
    ("component.variable"); ``sink``, ``checks`` and ``signals`` as for :meth:`Simulation.run`.
    ``fmu_dirs`` are searched first (the native FMUs of ``auvnav run --native``); ``step_loop="python"``
    keeps the Python step loop for all-native systems.
    On failure raises CosimError whose ``result`` holds every communication point recorded.
    """
    if not isinstance(system, ssp.System):
        try:
            system = ssp.read_system(system)
        except ssp.SspError as e:
            raise CosimError(str(e)) from None
    with StopSignals() if signals is None else nullcontext(signals) as flag:
        with output_lock(out_dir) if out_dir is not None else nullcontext(None):
            if out_dir is not None and sink is None:
                sink = lambda names: ResultStream(out_dir, names)  # noqa: E731
            sim = Simulation(system, build_dir=build_dir, echo_log=echo_log, fmi_version=fmi_version,
                             fmu_dirs=fmu_dirs, step_loop=step_loop)
            try:
                sim.load(record=record)
                return sim.run(start_time=start_time, stop_time=stop_time, step_size=step_size, algorithm=algorithm,
                               parameters=parameters, seed=seed, progress=progress,
                               output_interval=output_interval, sink=sink, checks=checks, signals=flag)
            finally:
                sim.close()
