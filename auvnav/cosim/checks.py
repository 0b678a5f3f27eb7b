"""The master's checks: what stops a run (a NaN, a runaway estimate, a signal) and what a component's
parameters may not be (an LMS gain past the stability bound of the step).

A *step check* is a function ``check(t, outs, ins) -> None | message``, called after every
communication point (the initial one included) with the time and the master's per-component lists
of output and input values; a message (a ``str``, or a :class:`Stop` that also says what kind of
stop it is) ends the run through the master's one abort path, which keeps every recorded row and
reports the message. An *initialization check* is ``check(component, read, step) -> None |
message`` for a component whose FMU has a given model name, called after its
exitInitializationMode with ``read(variable)``, the value the instance holds; it is a function of
the values it reads and the step (a sweep's worker that finds the instance holding, bit for bit,
the values a check read in the previous run takes its message again: :mod:`auvnav.cosim.reuse`).

The checks of a run (:func:`step_checks`): the stop signals (:class:`StopSignals`, SIGINT and
SIGTERM set a flag), a NaN or inf on any output connector (every connected input is one), the
checks the system declares in its SSD and those each component's model declares in its folder,
``fmus/<Model>/host.py`` (:mod:`auvnav.cosim.models`: the Sonar's collision stop on its clearance).
Initialization checks (:func:`initialization_check`): those the model declares there (the
Navigator's gain bound, :mod:`auvnav.stability`). This module knows no model by name; a
component whose model has no folder gets none.

Declared checks: an SSP 1.0 annotation of type ``org.auvnav.checks`` on the SSD's
DefaultExperiment or System (other engines ignore annotation types they do not know)::

    <ssc:Annotation type="org.auvnav.checks">
      <auvnav:Checks xmlns:auvnav="urn:auvnav:ssp:checks">
        <auvnav:ErrorBound estimate="navigator.x navigator.y" truth="vehicle.x vehicle.y" bound="6" unit="ft"/>
      </auvnav:Checks>
    </ssc:Annotation>

``ErrorBound``: the distance between the estimate's and the truth's output connectors (one to
three of each, in the same order) must stay at or below ``bound`` (``unit`` is only reported).
A system that declares no checks gets :data:`DEFAULT_ERROR_BOUND` when it has the connectors
(navigator.x/y and vehicle.x/y, the names the run summary reads).
"""

from __future__ import annotations

import math
import signal
import threading
from dataclasses import dataclass

import numpy as np
from lxml import etree

from . import models as _models
from . import ssp

#: the annotation type and the namespace of its elements
ANNOTATION_TYPE = "org.auvnav.checks"
NAMESPACE = "urn:auvnav:ssp:checks"


class Stop(str):
    """A check's message, with the kind of stop: ``diverged`` (a NaN, a runaway estimate),
    ``interrupted`` (a signal, ``signal`` its number) or ``stopped`` (any other condition)."""

    kind = "stopped"
    signal: int | None = None

    def __new__(cls, message: str, kind: str = "stopped", signal_number: int | None = None):
        s = super().__new__(cls, message)
        s.kind = kind
        s.signal = signal_number
        return s


# --------------------------------------------------------------------------- declared checks
@dataclass(frozen=True)
class ErrorBound:
    """|estimate - truth| <= bound, each a tuple of ``component.connector`` names."""

    estimate: tuple[str, ...]
    truth: tuple[str, ...]
    bound: float
    unit: str = ""
    source: str = "that the system declares"


#: the bound of a system that declares none: a navigation error past 100 ft is a runaway estimate
#: in every charted environment of the thesis (the largest, the harbour, is 36 ft across)
DEFAULT_ERROR_BOUND = ErrorBound(("navigator.x", "navigator.y"), ("vehicle.x", "vehicle.y"), 100.0, "ft",
                                 "of the master's default (the system declares none)")


def declared_checks(system: ssp.System) -> list[ErrorBound]:
    """The checks of the system's ``org.auvnav.checks`` annotations (SspError naming the line)."""
    out = []
    for atype, element, label in system.annotations:
        if atype != ANNOTATION_TYPE:
            continue
        where = f"{label}:{element.sourceline}"
        children = [c for c in element if isinstance(c.tag, str)]
        if len(children) != 1 or children[0].tag != f"{{{NAMESPACE}}}Checks":
            raise ssp.SspError(f"{where}: {ANNOTATION_TYPE}: expected one <auvnav:Checks "
                               f"xmlns:auvnav=\"{NAMESPACE}\"> element", label, element.sourceline)
        for c in children[0]:
            if not isinstance(c.tag, str):
                continue
            line = f"{label}:{c.sourceline}"
            if c.tag != f"{{{NAMESPACE}}}ErrorBound":
                raise ssp.SspError(f"{line}: {ANNOTATION_TYPE}: unknown check <{etree.QName(c).localname}> "
                                   "(known: ErrorBound)", label, c.sourceline)
            names = {}
            for key in ("estimate", "truth"):
                names[key] = tuple((c.get(key) or "").split())
                if not 1 <= len(names[key]) <= 3:
                    raise ssp.SspError(f"{line}: {ANNOTATION_TYPE}: ErrorBound {key} must name 1 to 3 "
                                       "connectors 'component.connector'", label, c.sourceline)
                for name in names[key]:
                    comp, _, conn = name.partition(".")
                    if comp not in system.components:
                        raise ssp.SspError(f"{line}: {ANNOTATION_TYPE}: ErrorBound {key} '{name}': no component "
                                           f"'{comp}' (components: {', '.join(system.components)})",
                                           label, c.sourceline)
                    connector = system.components[comp].connectors.get(conn)
                    if connector is None or connector.kind != "output":
                        raise ssp.SspError(f"{line}: {ANNOTATION_TYPE}: ErrorBound {key} '{name}': expected an "
                                           f"output connector of '{comp}'", label, c.sourceline)
            if len(names["estimate"]) != len(names["truth"]):
                raise ssp.SspError(f"{line}: {ANNOTATION_TYPE}: ErrorBound estimate and truth name different "
                                   "numbers of connectors", label, c.sourceline)
            try:
                bound = float(c.get("bound", ""))
            except ValueError:
                bound = math.nan
            if not (bound > 0 and math.isfinite(bound)):
                raise ssp.SspError(f"{line}: {ANNOTATION_TYPE}: ErrorBound bound must be a number > 0, got "
                                   f"{c.get('bound')!r}", label, c.sourceline)
            out.append(ErrorBound(names["estimate"], names["truth"], bound, c.get("unit", "")))
    return out


def _default_checks(system: ssp.System) -> list[ErrorBound]:
    b = DEFAULT_ERROR_BOUND
    for name in (*b.estimate, *b.truth):
        comp, _, conn = name.partition(".")
        connector = system.components.get(comp) and system.components[comp].connectors.get(conn)
        if not connector or connector.kind != "output":
            return []
    return [b]


# --------------------------------------------------------------------------- step checks
def nonfinite_check(names: list[list[str]]):
    """Stops at the first NaN or inf among the outputs; ``names[ci][j]`` names output j of
    component ci. One sum of all outputs a step (in C): a NaN or inf makes it non-finite, and
    only then are the values looked at one by one (a finite sum that overflows finds none)."""

    def check(t, outs, ins):
        s = sum(map(sum, outs))
        if s - s == 0.0:
            return None
        for ci, comp_vals in enumerate(outs):
            for j, v in enumerate(comp_vals):
                if not math.isfinite(v):
                    return Stop(f"diverged: {names[ci][j]} = {v!r} at t = {t:.4f} s", "diverged")
        return None

    def block(times, rows, layout):
        outputs = rows[:, :layout.n_outputs]
        with np.errstate(over="ignore", invalid="ignore"):      # inf + -inf, finite values past 1e308
            total = float(np.sum(outputs))
        if total - total == 0.0:                # every value finite (a NaN or inf makes the sum one)
            return None
        bad = ~np.isfinite(outputs).all(axis=1)
        return _confirm(check, np.flatnonzero(bad), times, rows, layout)

    check.block = block
    return check


def error_bound_check(bound: ErrorBound, where: dict[str, tuple[int, int]]):
    """Stops when the estimate is farther from the truth than ``bound.bound``; ``where`` maps a
    connector name to (component index, output index)."""
    pairs = [(where[e], where[t]) for e, t in zip(bound.estimate, bound.truth)]
    limit2 = bound.bound * bound.bound
    unit = f" {bound.unit}" if bound.unit else ""

    def check(t, outs, ins):
        d2 = 0.0
        for (a, b), (c, d) in pairs:
            x = outs[a][b] - outs[c][d]
            d2 += x * x
        if d2 <= limit2:
            return None
        return Stop(f"diverged: {', '.join(bound.estimate)} is {math.sqrt(d2):.4g}{unit} from "
                    f"{', '.join(bound.truth)} at t = {t:.4f} s, past the bound of {bound.bound:g}{unit} "
                    f"{bound.source}", "diverged")

    def block(times, rows, layout):
        d2 = np.zeros(len(rows))
        for (a, b), (c, d) in pairs:
            x = rows[:, layout.output(a, b)] - rows[:, layout.output(c, d)]
            d2 += x * x
        return _confirm(check, np.flatnonzero(~(d2 <= limit2)), times, rows, layout)

    check.block = block
    return check


class StopSignals:
    """SIGINT and SIGTERM set :attr:`signum` instead of raising in the middle of an FMU call
    (where Python's KeyboardInterrupt would become an FMU failure); :meth:`check` is the step
    check that stops the run at the next communication point. A second signal while one is
    pending raises KeyboardInterrupt (a way out of an FMU call that never returns).

    ``with StopSignals() as flag:`` installs the handlers (main thread only: elsewhere it is a
    no-op, since only the main thread may set handlers) and restores the previous ones on exit.
    Nested uses share one flag.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)
    _active: "StopSignals | None" = None

    def __init__(self):
        self.signum: int | None = None
        self._saved: dict = {}
        self._outer: StopSignals | None = None

    def __enter__(self) -> "StopSignals":
        if StopSignals._active is not None:
            self._outer = StopSignals._active
            return self._outer
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._saved[s] = signal.signal(s, self._handle)
            StopSignals._active = self
        return self

    def __exit__(self, *exc) -> None:
        if self._outer is not None:
            return
        for s, handler in self._saved.items():
            signal.signal(s, handler)
        if StopSignals._active is self:
            StopSignals._active = None

    def _handle(self, signum, frame):
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def check(self, t, outs, ins):
        if self.signum is None:
            return None
        return Stop(f"interrupted at t = {t:.4f} s ({signal.Signals(self.signum).name})", "interrupted",
                    self.signum)

    def block(self, times, rows, layout):
        """:meth:`check` for a block of rows: a pending signal stops at the block's last row."""
        if self.signum is None or not len(rows):
            return None
        return len(rows) - 1, self.check(times[-1], *layout.split(rows[-1]))


def step_checks(system: ssp.System, names: list[list[str]], model_names: dict[str, str],
                signals: StopSignals | None = None, parameters: dict | None = None,
                declarations: dict | None = None) -> list:
    """The step checks of a run (module docstring); ``names[ci]`` are component ci's output
    connector names ``component.connector``, ``model_names`` maps component to model name,
    ``parameters`` component to its parameter values as the run sets them (for the factories
    the models declare, ``STEP_CHECKS`` of :mod:`auvnav.cosim.models`). ``declarations``: model
    name -> its :class:`ModelChecks`, looked up before (default: looked up now)."""
    where = {n: (ci, j) for ci, comp in enumerate(names) for j, n in enumerate(comp)}
    out = []
    if signals is not None:
        def signal_check(t, outs, ins):
            return signals.check(t, outs, ins)

        signal_check.block = signals.block
        out.append(signal_check)
    out.append(nonfinite_check(names))
    bounds = declared_checks(system) or _default_checks(system)
    out += [error_bound_check(b, where) for b in bounds if all(n in where for n in (*b.estimate, *b.truth))]
    for comp, model in model_names.items():
        declared = declarations[model] if declarations is not None else model_checks(model)
        for factory in declared.step_factories:
            check = factory(system, comp, names, None if parameters is None else parameters.get(comp, {}))
            if check is not None:
                out.append(check)
    return out


# --------------------------------------------------------------------------- checks on a block of rows
class RowLayout:
    """Where a communication point's values sit in a flat row: every component's outputs, then
    every component's inputs (the order of the master's records and of the C step loop's rows);
    ``n_out[ci]`` / ``n_in[ci]`` the numbers of component ci."""

    def __init__(self, n_out: list[int], n_in: list[int]):
        self._out = [sum(n_out[:ci]) for ci in range(len(n_out))]
        self.n_outputs = sum(n_out)
        self._in = [self.n_outputs + sum(n_in[:ci]) for ci in range(len(n_in))]
        self._n_out, self._n_in = list(n_out), list(n_in)

    def output(self, ci: int, j: int) -> int:
        """The column of output j of component ci."""
        return self._out[ci] + j

    def split(self, row) -> tuple[list, list]:
        """A row as the per-component lists of outputs and inputs a step check takes."""
        row = row.tolist() if hasattr(row, "tolist") else list(row)
        return ([row[a:a + n] for a, n in zip(self._out, self._n_out)],
                [row[a:a + n] for a, n in zip(self._in, self._n_in)])


def _confirm(check, candidates, times, rows, layout):
    """The first of the candidate rows on which ``check`` itself gives a message: (row, message)."""
    for i in candidates:
        message = check(float(times[i]), *layout.split(rows[i]))
        if message is not None:
            return int(i), message
    return None


def first_stop(stops: list, times, rows, layout: RowLayout):
    """The first row of a block on which a step check stops the run, as the Python step loop finds
    it (row by row, the checks in their order on each row): (row, message) or None. A check with a
    ``block(times, rows, layout)`` attribute looks at the block at once; any other is called row by
    row, up to the earliest stop found so far."""
    best = None
    for check in stops:
        end = len(rows) if best is None else best[0]      # a later check must stop strictly earlier
        if end == 0:
            break
        vectorized = getattr(check, "block", None)
        hit = vectorized(times[:end], rows[:end], layout) if vectorized is not None \
            else _confirm(check, range(end), times, rows, layout)
        if hit is not None:
            best = hit
    return best


# --------------------------------------------------------------------------- initialization checks
@dataclass(frozen=True)
class ModelChecks:
    """What a model's folder declares (:mod:`auvnav.cosim.models`): its initialization check
    (:func:`initialization_check`, None for none) and its step check factories."""

    initialization: object
    step_factories: tuple


def model_checks(model: str) -> ModelChecks:
    """The checks model ``model`` declares; a bad declaration (either list) is refused here, before
    the run (:class:`~auvnav.cosim.models.ModelDeclarationError`)."""
    init = _models.declared(model, "INITIALIZATION_CHECKS")
    factories = _models.declared(model, "STEP_CHECKS")
    return ModelChecks(_combined(init), tuple(factories))


def initialization_check(model: str):
    """The initialization check of an FMU of model name ``model``: ``check(component, read, step)
    -> None | message``, the first message of the ``INITIALIZATION_CHECKS`` its folder declares
    (:mod:`auvnav.cosim.models`), or None when it declares none."""
    return _combined(_models.declared(model, "INITIALIZATION_CHECKS"))


def _combined(declared: list):
    """One check giving the first message of ``declared`` (None for none declared)."""
    if not declared:
        return None

    def check(component: str, read, step: float):
        for c in declared:
            message = c(component, read, step)
            if message is not None:
                return message
        return None

    return check
