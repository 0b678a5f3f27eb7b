"""The co-simulation master: runs an SSP system of FMI 2.0 and FMI 3.0 co-simulation FMUs with fmpy.

Fixed step, two algorithms:

* ``gauss-seidel`` (default): the components step one after the other in the order of the
  connections (upstream first: vehicle, sonar, navigator, smoother, as the SIMULINK diagram
  evaluates its blocks), and each sets its inputs from the outputs its upstream components have
  just computed for the end of this step. Feedback connections (none in our systems) see the
  previous step's values.
* ``jacobi``: every component sets its inputs from the outputs of the previous communication
  point, then all step; every coupling is one step late (what libcosim and fmpy.ssp do).

Initialization goes component by component in the same order: parameters, then the inputs from
the upstream components' initialized outputs, then exitInitializationMode.

A run (:meth:`Simulation.run`) is three parts: ``_experiment`` (start, stop, step from the call or
the SSD), ``_initialize`` (instantiate all, then initialize each as above) and ``_step_loop``. Every
way a run ends early (an FMU call failing, a component refusing its parameters, Ctrl-C) raises
``_Abort(message)``, and ``run`` hands it to ``_abort``, the one place that frees the instances,
writes the message to ``meta["error"]`` and raises CosimError with the partial Result.

The step loop is the hot path: value references and ctypes argument arrays are built once, each
component costs one fmi2SetReal, one fmi2DoStep and one fmi2GetReal a step (calls to the C
functions through a ``ctypes.PyDLL`` view of the FMU's library, without fmpy's per-call wrappers),
and each communication point goes to a record sink as one tuple ``(t, outputs of each component...,
inputs of each component...)`` through its ``append`` (:class:`~auvnav.cosim.results.ResultRows`
keeps them in memory; its ``close(meta)`` flattens them into the Result). Where later needs fit:

* streaming results to results.csv in blocks: another sink with the same ``append``, ``__len__``
  and ``close(meta)`` (writing every n records), made in ``run`` instead of ResultRows;
* stop conditions after each step (a NaN or inf on a connector, an output such as a sonar
  clearance below 0, SIGINT/SIGTERM): a list of checks ``check(t, outs, ins) -> message | None``
  run after ``record(...)``, each message raised as ``_Abort`` (SIGINT already arrives as
  KeyboardInterrupt and ends that way; a SIGTERM handler can raise KeyboardInterrupt too);
* recording every k-th step: ``record(...)`` under ``if (k + 1) % every == 0`` (or a sink that
  keeps every k-th record).

FMI 3.0 FMUs (``auvnav build --fmi-version 3``, pythonfmu3) run through fmpy's ``FMU3Slave`` and
may be mixed with FMI 2.0 ones: ``fmi3InstantiateCoSimulation``, ``fmi3EnterInitializationMode``
(start/stop time, no setupExperiment), ``fmi3SetFloat64``/``fmi3SetInt32``/``fmi3SetBoolean`` for
parameters, and in the step loop ``fmi3SetFloat64``, ``fmi3DoStep`` (with its event/terminate/
early-return out-arguments) and ``fmi3GetFloat64``, bound once per component with prebuilt
argument arrays so every component is still called as ``do_step(inst, t, h, flag)``. The FMI 2
components keep the bare ctypes functions (no wrapper, no extra Python frame): the FMI 2 hot path
is unchanged. ``fmi_version=3`` (``auvnav run --fmi-version 3``) resolves each component's FMU from
``<build_dir>/fmi3/`` instead of ``<build_dir>/`` (a packed .ssp always uses the FMUs inside it).
"""

from __future__ import annotations

import ctypes
import difflib
import math
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from . import ssp
from .fmi import FmuLog
from .results import Result, ResultRows

ALGORITHMS = ("gauss-seidel", "jacobi")
FMI2_ERROR = 3
# pythonfmu cannot return fmi2Error from Python: a failing doStep returns fmi2Discard (see
# fmus/_shared/auvnav_slave.py). For a fixed-step master a discarded step is a failed one.
FMI2_DISCARD = 2
#: FMI type names of the coupled (Real) variables: FMI 2.0 "Real", FMI 3.0 "Float64"
REAL_TYPES = ("Real", "Float64")
#: where ``fmi_version=3`` looks for FMI 3.0 FMUs, relative to the build folder
FMI3_SUBDIR = "fmi3"
# FMI 3.0 type names -> the FMI 2.0 names used for coercion and routing
_TYPE_ALIAS = {"Float64": "Real", "Float32": "Real", "Int32": "Integer", "Int64": "Integer",
               "Int16": "Integer", "Int8": "Integer", "UInt32": "Integer", "UInt64": "Integer",
               "UInt16": "Integer", "UInt8": "Integer"}


class CosimError(Exception):
    """A run that could not start or could not finish. ``result`` holds every step completed."""

    def __init__(self, message: str, result: Result | None = None):
        super().__init__(message)
        self.result = result


@dataclass
class _Port:
    name: str
    vr: int
    type: str          # 'Real' | 'Integer' | 'Boolean'
    causality: str


@dataclass
class _Component:
    name: str
    fmu_path: Path
    unzip_dir: str = ""
    slave: FMU2Slave | FMU3Slave | None = None
    fmi3: bool = False
    variables: dict = field(default_factory=dict)
    outputs: list = field(default_factory=list)       # recorded + connected Real outputs (_Port)
    inputs: list = field(default_factory=list)        # connected Real inputs (_Port)
    input_sources: list = field(default_factory=list)  # (component index, output index) per input
    messages: list = field(default_factory=list)      # (status, category, message) from the FMU's logger


def _coerce(value, vtype: str, where: str):
    """A parameter value in the variable's FMI type, or CosimError naming it."""
    vtype = _TYPE_ALIAS.get(vtype, vtype)
    try:
        if vtype == "Real":
            return float(value)
        if vtype in ("Integer", "Enumeration"):
            if isinstance(value, str):
                value = float(value)
            if float(value) != int(float(value)):
                raise ValueError("not a whole number")
            return int(float(value))
        if vtype == "Boolean":
            if isinstance(value, str):
                low = value.strip().lower()
                if low in ("true", "1"):
                    return True
                if low in ("false", "0"):
                    return False
                raise ValueError("not true/false")
            return bool(value)
        if vtype == "String":
            return str(value)
    except (TypeError, ValueError) as e:
        article = "an" if vtype[:1] in ("A", "E", "I", "O", "U") else "a"
        raise CosimError(f"{where}: expected {article} {vtype} value, got {value!r} ({e})") from None
    raise CosimError(f"{where}: variables of type {vtype} are not supported")


class Simulation:
    """One run of a system. Use :func:`simulate_system` unless you need the pieces."""

    def __init__(self, system: ssp.System, *, build_dir: Path | str | None = None, echo_log: bool = True,
                 fmi_version: int = 2):
        if fmi_version not in (2, 3):
            raise CosimError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
        self.fmi_version = fmi_version
        self.system = system
        self.build_dir = Path(build_dir) if build_dir else None
        self.logger = FmuLog(echo_log)
        self.components: list[_Component] = []
        self._tmp = None

    # -- set-up -----------------------------------------------------------------------------
    def load(self) -> None:
        """Resolve, extract and read every FMU; check every connector against its FMU."""
        system = self.system
        order = ssp.topological_order(system)
        self._tmp = tempfile.mkdtemp(prefix="auvnav-run-")
        search = [self.build_dir / FMI3_SUBDIR if self.fmi_version == 3 else self.build_dir] \
            if self.build_dir else []
        index = {}
        for name in order:
            comp = system.components[name]
            try:
                path = ssp.resolve_fmu(system, name, search_dirs=search)
            except ssp.SspError as e:
                raise CosimError(str(e)) from None
            c = _Component(name, Path(path))
            c.unzip_dir = extract(str(path), unzipdir=str(Path(self._tmp) / name))
            md = read_model_description(c.unzip_dir)
            c.model_description = md
            c.fmi3 = (md.fmiVersion or "").startswith("3.")
            if c.fmi3 and md.coSimulation is None:
                raise CosimError(f"{system.source}: component '{name}': {c.fmu_path.name} is an FMI 3.0 FMU "
                                 "without co-simulation")
            c.variables = {v.name: v for v in md.modelVariables}
            c.variables_by_vr = {v.valueReference: v for v in md.modelVariables}
            for conn_name, conn in comp.connectors.items():
                if conn_name not in c.variables:
                    close = difflib.get_close_matches(conn_name, c.variables, n=3)
                    hint = f"; did you mean {', '.join(close)}?" if close else ""
                    raise CosimError(f"{system.source}: component '{name}' has connector '{conn_name}', "
                                     f"but its FMU {c.fmu_path.name} has no variable of that name{hint}")
            index[name] = len(self.components)
            self.components.append(c)
        # Ports: every output connector is recorded; inputs are fed by their connection.
        feeds = {}
        for conn in system.connections:
            feeds[(conn.end_element, conn.end_connector)] = (conn.start_element, conn.start_connector)
        for c in self.components:
            comp = system.components[c.name]
            for conn_name, conn in comp.connectors.items():
                v = c.variables[conn_name]
                port = _Port(conn_name, v.valueReference, v.type, v.causality)
                if v.type not in REAL_TYPES:
                    raise CosimError(f"{system.source}: connector {c.name}.{conn_name} is {v.type}; "
                                     "this master couples Real connectors only")
                if v.causality == "output":
                    c.outputs.append(port)
        for c in self.components:
            for conn_name in system.components[c.name].connectors:
                v = c.variables[conn_name]
                if v.causality != "input":
                    continue
                src = feeds.get((c.name, conn_name))
                if src is None:
                    continue  # unconnected input: keeps its start value
                src_c = self.components[index[src[0]]]
                sv = src_c.variables[src[1]]
                if sv.causality != "output":
                    raise CosimError(f"{system.source}: connection {src[0]}.{src[1]} -> {c.name}.{conn_name} "
                                     f"starts at a variable of causality '{sv.causality}', expected an output")
                out_names = [p.name for p in src_c.outputs]
                c.inputs.append(_Port(conn_name, v.valueReference, v.type, v.causality))
                c.input_sources.append((index[src[0]], out_names.index(src[1])))
        self._index = index

    def _parameter_values(self, overrides: dict, seed: int | None) -> dict[str, dict]:
        """component -> {variable: value}: the SSD's bindings, then --seed, then --set."""
        values: dict[str, dict] = {c.name: {} for c in self.components}
        for comp_name, params in self.system.parameters.items():
            if comp_name not in values:
                raise CosimError(f"{self.system.source}: parameter binding for unknown component '{comp_name}'")
            for var, (vtype, value) in params.items():
                values[comp_name][var] = value
        if seed is not None:
            for c in self.components:
                if "seed" in c.variables:
                    values[c.name]["seed"] = int(seed)
        for key, value in (overrides or {}).items():
            comp_name, _, var = key.partition(".")
            if comp_name not in values or not var:
                raise CosimError(f"--set {key}={value}: unknown component '{comp_name}' "
                                 f"(components: {', '.join(values)})")
            values[comp_name][var] = value
        return values

    def _apply_parameters(self, c: _Component, values: dict) -> None:
        reals, ints, bools, strs = ([], []), ([], []), ([], []), ([], [])
        for var, value in values.items():
            v = c.variables.get(var)
            where = f"{c.name}.{var}"
            if v is None:
                close = difflib.get_close_matches(var, c.variables, n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
                raise CosimError(f"{where}: {c.fmu_path.name} has no variable '{var}'{hint}")
            if v.causality not in ("parameter", "input"):
                raise CosimError(f"{where}: is an {v.causality}, only parameters and inputs can be set")
            value = _coerce(value, v.type, where)
            if v.type == "Real" and not math.isfinite(value):
                raise CosimError(f"{where}: expected a finite number, got {value!r}")
            vt = _TYPE_ALIAS.get(v.type, v.type)
            target = {"Real": reals, "Integer": ints, "Enumeration": ints, "Boolean": bools, "String": strs}[vt]
            target[0].append(v.valueReference)
            target[1].append(value)
        s = c.slave
        if c.fmi3:
            if reals[0]:
                s.setFloat64(*reals)
            for vr, value in zip(*ints):  # FMI 3 has one setter per integer width
                {"Int64": s.setInt64, "UInt64": s.setUInt64}.get(
                    c.variables_by_vr[vr].type, s.setInt32)([vr], [value])
            if bools[0]:
                s.setBoolean(*bools)
            if strs[0]:
                s.setString(*strs)
            return
        if reals[0]:
            s.setReal(*reals)
        if ints[0]:
            s.setInteger(*ints)
        if bools[0]:
            s.setBoolean(*bools)
        if strs[0]:
            s.setString(*strs)

    def _messages(self, c: _Component, since: int = 0) -> str:
        msgs = self.logger.by_instance.get(c.name, [])[since:]
        return "; ".join(m for status, cat, m in msgs if status >= 1) or "no message from the FMU"

    # -- run --------------------------------------------------------------------------------
    def run(self, *, start_time: float | None = None, stop_time: float | None = None, step_size: float | None = None,
            algorithm: str = "gauss-seidel", parameters: dict | None = None, seed: int | None = None,
            progress: bool | None = None) -> Result:
        """Initialize every component, step the system to the stop time, free the instances and
        return the Result; on failure raise CosimError whose ``result`` keeps every completed step."""
        exp = self._experiment(start_time, stop_time, step_size, algorithm)
        if not self.components:
            self.load()
        values = self._parameter_values(parameters or {}, seed)
        comps = self.components
        names = [f"{c.name}.{p.name}" for c in comps for p in c.outputs]
        names += [f"{c.name}.{p.name}" for c in comps for p in c.inputs]
        meta = {"system": self.system.name, "algorithm": algorithm, "step_size": exp.h, "start_time": exp.t0,
                "stop_time": exp.t_end, "seed": seed,
                "fmi_versions": {c.name: 3 if c.fmi3 else 2 for c in comps}}
        sink = ResultRows(names)
        try:
            outs, ins = self._initialize(exp, values)
            sink.append((exp.t0, *outs, *ins))
            show = progress if progress is not None else (exp.n_steps > 20000 and sys.stderr.isatty())
            wall = self._step_loop(exp, outs, ins, sink, show)
        except _Abort as e:
            raise self._abort(str(e), sink, meta) from None
        self._free(terminate=True)
        meta["wall_time"] = wall
        meta["real_time_factor"] = (exp.t_end - exp.t0) / wall if wall > 0 else float("inf")
        return sink.close(meta)

    def _abort(self, reason: str, sink, meta: dict) -> CosimError:
        """The one way a run ends early: free every instance, record the reason in the metadata,
        and give the CosimError (to raise) that carries the partial Result."""
        self._free()
        meta["error"] = reason
        return CosimError(reason, sink.close(meta))

    def _experiment(self, start_time, stop_time, step_size, algorithm) -> _Experiment:
        """Start, stop, step and algorithm from the call, else from the SSD's DefaultExperiment."""
        if algorithm not in ALGORITHMS:
            raise CosimError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got '{algorithm}'")
        de_start, de_stop, de_step = self.system.default_experiment
        t0 = float(start_time if start_time is not None else (de_start or 0.0))
        t_end = float(stop_time if stop_time is not None else (de_stop if de_stop is not None else 72.0))
        h = step_size if step_size is not None else de_step
        if h is None:
            raise CosimError(f"{self.system.source}: no step size: give --step-size or the OSP FixedStepAlgorithm "
                             "annotation in the SSD's DefaultExperiment")
        h = float(h)
        if not (h > 0 and math.isfinite(h)):
            raise CosimError(f"step size must be > 0, got {h}")
        if not t_end > t0:
            raise CosimError(f"stop time ({t_end}) must be after the start time ({t0})")
        return _Experiment(t0, t_end, h, int(round((t_end - t0) / h)), algorithm)

    def _initialize(self, exp: _Experiment, values: dict) -> tuple[list, list]:
        """Instantiate every component, then initialize them in order: (setupExperiment,)
        enterInitializationMode, parameters, inputs from the upstream components' initialized
        outputs, exitInitializationMode. Returns the outputs and inputs at the start time, one
        list per component; raises _Abort naming the component and the call that failed."""
        comps = self.components
        outs = [[0.0] * len(c.outputs) for c in comps]
        ins = [[0.0] * len(c.inputs) for c in comps]
        t0, t_end = exp.t0, exp.t_end
        callbacks = self.logger.fmi2_callbacks()
        stage, c = "instantiate", None
        try:
            for c in comps:
                self._instantiate(c, callbacks)
            for ci, c in enumerate(comps):
                s = c.slave
                if c.fmi3:
                    stage = "enterInitializationMode"
                    s.enterInitializationMode(startTime=t0, stopTime=t_end)
                else:
                    stage = "setupExperiment"
                    s.setupExperiment(startTime=t0, stopTime=t_end)
                    stage = "enterInitializationMode"
                    s.enterInitializationMode()
                stage = "setting parameters"
                self._apply_parameters(c, values[c.name])
                if c.inputs:
                    vals = [outs[a][b] for a, b in c.input_sources]
                    (s.setFloat64 if c.fmi3 else s.setReal)([p.vr for p in c.inputs], vals)
                    ins[ci] = vals
                stage = "exitInitializationMode"
                n_before = len(self.logger.by_instance.get(c.name, []))
                s.exitInitializationMode()
                errors = [m for st, _, m in self.logger.by_instance.get(c.name, [])[n_before:] if st >= FMI2_ERROR]
                if errors:
                    raise _Abort(f"{c.name}: initialization failed: {'; '.join(errors)}")
                if c.outputs:
                    outs[ci] = (s.getFloat64 if c.fmi3 else s.getReal)([p.vr for p in c.outputs])
        except _Abort:
            raise
        except CosimError as e:
            raise _Abort(str(e)) from None
        except Exception as e:
            raise _Abort(f"{c.name if c else '?'}: {stage} failed at t = {t0:g} s: "
                         f"{self._messages(c) if c else e}") from None
        return outs, ins

    def _step_plan(self) -> list[tuple]:
        """Per component, what the step loop needs: the raw C functions and prebuilt ctypes
        argument arrays (value references, values) of its inputs and outputs."""
        real_t, vr_t = ctypes.c_double, ctypes.c_uint
        plan = []
        for ci, c in enumerate(self.components):
            f = _hot_functions3(c.slave) if c.fmi3 else _hot_functions(c.slave)
            n_in, n_out = len(c.inputs), len(c.outputs)
            plan.append((
                ci, c, c.slave.component, f["fmi2DoStep"], f["fmi2SetReal"], f["fmi2GetReal"],
                (vr_t * n_in)(*[p.vr for p in c.inputs]), (real_t * n_in)(), n_in, tuple(c.input_sources),
                (vr_t * n_out)(*[p.vr for p in c.outputs]), (real_t * n_out)(), n_out,
            ))
        return plan

    def _step_loop(self, exp: _Experiment, outs: list, ins: list, sink, show: bool) -> float:
        """Step every component from the start to the stop time, handing ``sink`` one record
        ``(t, outputs..., inputs...)`` per communication point; the wall time [s] of the loop.
        A failing FMI call or Ctrl-C raises _Abort (the records so far stay in the sink)."""
        plan = self._step_plan()
        t0, h, n_steps, t_end = exp.t0, exp.h, exp.n_steps, exp.t_end
        record = sink.append
        jacobi = exp.algorithm == "jacobi"
        prev = outs
        wall0 = time.perf_counter()
        next_report = wall0 + 1.0
        t = t0
        k = 0
        try:
            for k in range(n_steps):
                t = t0 + k * h
                if jacobi:
                    prev = outs[:]
                for ci, c, inst, do_step, set_real, get_real, in_vr, in_val, n_in, srcs, out_vr, out_val, n_out in plan:
                    if n_in:
                        src = prev if jacobi else outs
                        vals = [src[a][b] for a, b in srcs]
                        in_val[:] = vals
                        if set_real(inst, in_vr, n_in, in_val) >= FMI2_ERROR:
                            raise _StepFailure(c, "fmi2SetReal", t)
                        ins[ci] = vals
                    if do_step(inst, t, h, 1) >= FMI2_DISCARD:
                        raise _StepFailure(c, "fmi2DoStep", t)
                    if n_out:
                        if get_real(inst, out_vr, n_out, out_val) >= FMI2_ERROR:
                            raise _StepFailure(c, "fmi2GetReal", t)
                        outs[ci] = out_val[:]
                record((t0 + (k + 1) * h, *outs, *ins))
                if show and (k & 255) == 0 and time.perf_counter() > next_report:
                    next_report = time.perf_counter() + 1.0
                    print(f"\r  t = {t:8.2f} / {t_end:g} s ({100.0 * k / n_steps:5.1f} %)", end="", file=sys.stderr)
        except _StepFailure as e:
            raise _Abort(f"{e.component.name}: {e.call} failed at t = {e.time:.4f} s (step {k + 1} of {n_steps}): "
                         f"{self._messages(e.component)}; results keep the {len(sink)} communication points "
                         "before it") from None
        except KeyboardInterrupt:
            raise _Abort(f"interrupted at t = {t:.4f} s; results keep the {len(sink)} communication points "
                         "before it") from None
        wall = time.perf_counter() - wall0
        if show:
            print("\r" + " " * 60 + "\r", end="", file=sys.stderr)
        return wall

    def _instantiate(self, c: _Component, callbacks) -> None:
        """Load the FMU's library and instantiate the component (``c.slave``). A host that runs
        the same system many times (:mod:`auvnav.cosim.workers`) overrides this and
        :meth:`_release` to keep the loaded instance and reset it instead."""
        md = c.model_description
        cls = FMU3Slave if c.fmi3 else FMU2Slave
        c.slave = cls(guid=md.guid, unzipDirectory=c.unzip_dir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=c.name)
        c.slave._auvnav_generation_tool = md.generationTool
        if c.fmi3:
            c.slave.instantiate(loggingOn=True, logMessage=self.logger.fmi3(c.name))
        else:
            c.slave.instantiate(callbacks=callbacks, loggingOn=True)

    def _release(self, c: _Component, terminate: bool) -> None:
        """End a component's instance after a run (terminate if it completed) and free it."""
        try:
            if terminate:
                c.slave.terminate()
            c.slave.freeInstance()
        except Exception:
            pass
        c.slave = None

    def _free(self, terminate: bool = False) -> None:
        for c in self.components:
            if c.slave is not None:
                self._release(c, terminate)

    def close(self) -> None:
        self._free()
        if self._tmp:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None


def _hot_functions(slave: FMU2Slave) -> dict:
    """fmi2DoStep, fmi2SetReal and fmi2GetReal of a loaded FMU, for the step loop.

    Through a ``ctypes.PyDLL`` view of the same library handle: the call keeps the GIL instead of
    releasing it and having the FMU take it back (a Python FMU such as pythonfmu's takes the GIL on
    every call), which is most of the per-call cost. Only for FMUs that run Python inside
    (pythonfmu's generationTool); other FMUs keep the ordinary CDLL calls that release the GIL.
    """
    tool = (getattr(slave, "_auvnav_generation_tool", "") or "").lower()
    lib = slave.dll
    if "pythonfmu" in tool:
        lib = ctypes.PyDLL(slave.dll._name, handle=slave.dll._handle)
    out = {}
    for name, argtypes in (("fmi2DoStep", [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]),
                           ("fmi2SetReal", [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                                            ctypes.POINTER(ctypes.c_double)]),
                           ("fmi2GetReal", [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                                            ctypes.POINTER(ctypes.c_double)])):
        f = getattr(lib, name)
        f.argtypes = argtypes
        f.restype = ctypes.c_int
        out[name] = f
    return out


def _hot_functions3(slave: FMU3Slave) -> dict:
    """fmi3DoStep, fmi3SetFloat64 and fmi3GetFloat64 of a loaded FMI 3 FMU, called like the FMI 2
    functions of :func:`_hot_functions` (keys ``fmi2DoStep``/``fmi2SetReal``/``fmi2GetReal``,
    arguments ``(inst, t, h, flag)`` and ``(inst, vrs, n, values)``), so the step loop is one loop.

    fmi3DoStep's out-arguments (eventHandlingNeeded, terminateSimulation, earlyReturn,
    lastSuccessfulTime) are preallocated once; a terminateSimulation request counts as a failed
    step (the loop's status check sees fmi3Discard). The PyDLL view keeps the GIL, as for FMI 2.
    """
    tool = (getattr(slave, "_auvnav_generation_tool", "") or "").lower()
    lib = slave.dll
    if "pythonfmu" in tool:
        lib = ctypes.PyDLL(slave.dll._name, handle=slave.dll._handle)
    b, d, p = ctypes.c_bool, ctypes.c_double, ctypes.POINTER
    do_step = lib.fmi3DoStep
    do_step.argtypes = [ctypes.c_void_p, d, d, b, p(b), p(b), p(b), p(d)]
    do_step.restype = ctypes.c_int
    event, terminate, early, last = b(), b(), b(), d()
    r_event, r_term, r_early, r_last = (ctypes.byref(x) for x in (event, terminate, early, last))

    def fmi3_do_step(inst, t, h, _flag):
        status = do_step(inst, t, h, True, r_event, r_term, r_early, r_last)
        return status if status or not terminate.value else FMI2_DISCARD

    out = {"fmi2DoStep": fmi3_do_step}
    for key, name in (("fmi2SetReal", "fmi3SetFloat64"), ("fmi2GetReal", "fmi3GetFloat64")):
        f = getattr(lib, name)
        f.argtypes = [ctypes.c_void_p, p(ctypes.c_uint), ctypes.c_size_t, p(d), ctypes.c_size_t]
        f.restype = ctypes.c_int
        out[key] = (lambda raw: lambda inst, vr, n, val: raw(inst, vr, n, val, n))(f)
    return out


@dataclass(frozen=True)
class _Experiment:
    t0: float
    t_end: float
    h: float
    n_steps: int
    algorithm: str


class _Abort(Exception):
    """A run ending early; its message is the CosimError's (see Simulation._abort)."""


class _StepFailure(Exception):
    def __init__(self, component, call, t):
        self.component, self.call, self.time = component, call, t


def simulate_system(system, *, build_dir="build", algorithm="gauss-seidel", start_time=None, stop_time=None,
                    step_size=None, parameters=None, seed=None, progress=None, echo_log=True,
                    fmi_version: int = 2) -> Result:
    """Run an SSP system (folder, .ssd or .ssp) and return its :class:`Result`.

    ``parameters`` maps "component.variable" to a value (applied after the SSD's bindings),
    ``seed`` sets every component's ``seed`` parameter. ``fmi_version=3`` takes the FMUs of a
    system folder from ``<build_dir>/fmi3/`` (``auvnav build --fmi-version 3``). On failure raises
    CosimError whose ``result`` holds every communication point completed.
    """
    if not isinstance(system, ssp.System):
        try:
            system = ssp.read_system(system)
        except ssp.SspError as e:
            raise CosimError(str(e)) from None
    sim = Simulation(system, build_dir=build_dir, echo_log=echo_log, fmi_version=fmi_version)
    try:
        sim.load()
        return sim.run(start_time=start_time, stop_time=stop_time, step_size=step_size, algorithm=algorithm,
                       parameters=parameters, seed=seed, progress=progress)
    finally:
        sim.close()
