"""The master's fixed-step loops: Gauss-Seidel or Jacobi over the components, in Python
(:func:`python_steps`) or in C (:func:`c_steps`, over :class:`~auvnav.cosim.hosts.CLoop`), each
handing the sink its records and running the step checks after every step. What ends a run early
is raised: :class:`Abort` (a check's message), :class:`StepFailure` (a failed FMI call),
KeyboardInterrupt or OSError (a sink that cannot write), the last three through the caller's
``abort``; the master's abort path takes them."""

from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass

import numpy as np

from . import checks as _checks
from . import steploop
from .errors import CosimError
from .hosts import FMI2_DISCARD, FMI2_ERROR

ALGORITHMS = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class Experiment:
    t0: float
    t_end: float
    h: float
    n_steps: int
    algorithm: str


def experiment(system, start_time, stop_time, step_size, algorithm) -> Experiment:
    """Start, stop, step and algorithm from the call, else from the SSD's DefaultExperiment."""
    if algorithm not in ALGORITHMS:
        raise CosimError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got '{algorithm}'")
    de_start, de_stop, de_step = system.default_experiment
    t0 = float(start_time if start_time is not None else (de_start or 0.0))
    t_end = float(stop_time if stop_time is not None else (de_stop if de_stop is not None else 72.0))
    for what, value in (("start time", t0), ("stop time", t_end)):
        if not math.isfinite(value):
            raise CosimError(f"{what} must be a finite number of seconds, got {value:g}")
    h = step_size if step_size is not None else de_step
    if h is None:
        raise CosimError(f"{system.source}: no step size: give --step-size or the OSP FixedStepAlgorithm "
                         "annotation in the SSD's DefaultExperiment")
    h = float(h)
    if not (h > 0 and math.isfinite(h)):
        raise CosimError(f"step size must be > 0, got {h}")
    if not t_end > t0:
        raise CosimError(f"stop time ({t_end:g} s) must be after the start time ({t0:g} s)")
    n_steps = int(round((t_end - t0) / h))
    if n_steps < 1:
        raise CosimError(f"stop time {t_end:g} s is less than one step ({h:g} s) after the start time "
                         f"({t0:g} s)")
    return Experiment(t0, t_end, h, n_steps, algorithm)


class Abort(Exception):
    """A run ending early; its message is the CosimError's (see Simulation._abort), ``kind`` is
    ``failed``, ``diverged``, ``interrupted`` or ``stopped`` and ``signal`` the signal's number."""

    def __init__(self, message: str, kind: str = "failed", signal_number: int | None = None):
        super().__init__(message)
        self.kind = kind
        self.signal = signal_number

    @classmethod
    def stop(cls, message, n_records: int) -> "Abort":
        """The abort for a step check's message (a str or a :class:`~auvnav.cosim.checks.Stop`)."""
        return cls(f"{message}; results keep the {n_records} communication points up to it",
                   getattr(message, "kind", "stopped"), getattr(message, "signal", None))


class StepFailure(Exception):
    def __init__(self, component, call, t):
        self.component, self.call, self.time = component, call, t


def step_plan(components) -> list[tuple]:
    """Per component, what the Python step loop needs: the raw C functions of its host
    (:meth:`~auvnav.cosim.hosts.FmuHost.step_functions`) and prebuilt ctypes argument arrays
    (value references, values) of its inputs and outputs."""
    real_t, vr_t = ctypes.c_double, ctypes.c_uint
    plan = []
    for ci, c in enumerate(components):
        inst, do_step, set_real, get_real = c.host.step_functions()
        n_in, n_out = len(c.inputs), len(c.outputs)
        plan.append((
            ci, c, inst, do_step, set_real, get_real,
            (vr_t * n_in)(*[p.vr for p in c.inputs]), (real_t * n_in)(), n_in, tuple(c.input_sources),
            (vr_t * n_out)(*[p.vr for p in c.outputs]), (real_t * n_out)(), n_out,
        ))
    return plan


def _drain(sink) -> None:
    """The end of a loop: a sink that writes in a thread of its own (``drain``, e.g.
    :class:`~auvnav.cosim.results.ResultStream`) finishes writing what it was handed, inside
    the loop's wall time and its handling of a sink that cannot write."""
    drain = getattr(sink, "drain", None)
    if drain is not None:
        drain()


def python_steps(plan: list, exp: Experiment, outs: list, ins: list, sink, bar, every: int, stops: list,
                 abort) -> float:
    """Step every component from the start to the stop time, handing ``sink`` one record
    ``(t, outputs..., inputs...)`` every ``every`` communication points and running every check
    of ``stops`` after each step; the wall time [s] of the loop. A check's step is recorded even
    when it is not an every-th one. A failed FMI call, Ctrl-C or a sink that cannot write raises
    ``abort(exception, t, k)`` (an :class:`Abort`) at time ``t``, step ``k``."""
    t0, h, n_steps = exp.t0, exp.h, exp.n_steps
    record = sink.append
    jacobi = exp.algorithm == "jacobi"
    prev = outs
    wall0 = time.perf_counter()
    t = t0
    k = 0
    countdown = every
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
                        raise StepFailure(c, c.host.step_calls[0], t)
                    ins[ci] = vals
                if do_step(inst, t, h, 1) >= FMI2_DISCARD:
                    raise StepFailure(c, c.host.step_calls[1], t)
                if n_out:
                    if get_real(inst, out_vr, n_out, out_val) >= FMI2_ERROR:
                        raise StepFailure(c, c.host.step_calls[2], t)
                    outs[ci] = out_val[:]
            t_next = t0 + (k + 1) * h
            countdown -= 1
            if not countdown:
                record((t_next, *outs, *ins))
                countdown = every
            for check in stops:
                message = check(t_next, outs, ins)
                if message is not None:
                    if countdown != every:
                        record((t_next, *outs, *ins))
                    raise Abort.stop(message, len(sink))
            if not k & 255:
                bar.update(t_next)
        _drain(sink)
    except (StepFailure, KeyboardInterrupt, OSError) as e:
        raise abort(e, t, k) from None
    finally:
        bar.close()
    return time.perf_counter() - wall0


def c_steps(loop, components, exp: Experiment, sink, bar, every: int, stops: list, abort) -> float:
    """:func:`python_steps` in C: the same calls in the same order (steploop.c), so the same
    records bit for bit; the wall time [s] of the loop.

    The C loop returns here after every chunk of ``steploop.CHUNK`` steps (or at the step
    whose FMI call failed) with the chunk's rows, one per communication point holding
    ``(outputs..., inputs...)`` flattened as the Python loop's records are. Whatever the Python
    loop does between steps runs here on the chunk's rows: the step checks (each on the whole
    chunk at once where it offers ``block``, :func:`auvnav.cosim.checks.first_stop`), the
    every-k-th recording, the progress bar, the stop signals. A check that fires on row j is
    honoured as if it had fired right after step j: rows up to j go to the sink (row j even
    when it is not an every-k-th one, as in the Python loop), the rest of the chunk is
    dropped and the run ends through the abort path. The FMUs have by then stepped to the end
    of the chunk, which nothing sees: the run frees them. A signal is seen at the end of the
    chunk it arrives in (at most ``steploop.CHUNK`` steps, a few milliseconds).
    """
    t0, h, n_steps = exp.t0, exp.h, exp.n_steps
    jacobi = exp.algorithm == "jacobi"
    layout = _checks.RowLayout([len(c.outputs) for c in components], [len(c.inputs) for c in components])
    append_block = sink.append_block
    wall0 = time.perf_counter()
    k = 0
    try:
        while k < n_steps:
            block, failure = loop.step(t0, h, k, min(steploop.CHUNK, n_steps - k), jacobi)
            n = len(block)
            times = t0 + (k + 1 + np.arange(n)) * h
            hit = _checks.first_stop(stops, times, block, layout) if n else None
            m = n if hit is None else hit[0] + 1
            keep = (k + 1 + np.arange(m)) % every == 0          # step s (from 1) is recorded when s % every == 0
            if hit is not None:
                keep[hit[0]] = True
            if keep.all():                                      # every row: views, no copy
                append_block(times[:m], block[:m])
            elif keep.any():
                append_block(times[:m][keep], block[:m][keep])
            if hit is not None:
                raise Abort.stop(hit[1], len(sink))
            k += n
            if failure is not None:
                raise StepFailure(components[failure[0]], failure[1], t0 + k * h)
            bar.update(t0 + k * h)
        _drain(sink)
    except (StepFailure, KeyboardInterrupt, OSError) as e:
        raise abort(e, t0 + k * h, k) from None
    finally:
        bar.close()
    return time.perf_counter() - wall0
