"""The components of a run as the master couples them: each one's FMU host, variables and ports,
and the wiring of a system's connections into (component, output) sources per input."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from . import ssp
from .errors import CosimError
from .hosts import FmuHost, host_for, open_fmu
from .values import TYPE_ALIAS, check_seed, coerce

#: FMI type names of the coupled (Real) variables: FMI 2.0 "Real", FMI 3.0 "Float64"
REAL_TYPES = ("Real", "Float64")


@dataclass
class Port:
    name: str
    vr: int
    type: str          # 'Real' | 'Float64'
    causality: str


@dataclass
class Component:
    name: str
    fmu_path: Path
    host: FmuHost
    variables: dict = field(default_factory=dict)
    outputs: list = field(default_factory=list)       # recorded + connected Real outputs (Port)
    inputs: list = field(default_factory=list)        # connected Real inputs (Port)
    input_sources: list = field(default_factory=list)  # (component index, output index) per input

    @property
    def model_description(self):
        return self.host.model_description

    @property
    def slave(self):
        """fmpy's slave object of the instance (None when there is none)."""
        return self.host.slave

    @slave.setter
    def slave(self, value) -> None:
        self.host.slave = value


def _no_variable(var: str, c: Component) -> str:
    import difflib

    close = difflib.get_close_matches(var, c.variables, n=3)
    return f"; did you mean {', '.join(close)}?" if close else ""


def open_component(system: ssp.System, name: str, search: list, unzip_dir) -> Component:
    """Resolve, extract and read the FMU of component ``name`` (:func:`~auvnav.cosim.hosts.open_fmu`:
    ``unzip_dir`` a folder or a function giving one); check its connectors."""
    try:
        path = Path(ssp.resolve_fmu(system, name, search_dirs=search))
    except ssp.SspError as e:
        raise CosimError(str(e)) from None
    where = f"{system.source}: component '{name}'"
    folder, md = open_fmu(path, unzip_dir, where)
    c = Component(name, path, host_for(name, folder, md, f"{where}: {path.name}"))
    c.variables = {v.name: v for v in md.modelVariables}
    for conn_name in system.components[name].connectors:
        if conn_name not in c.variables:
            raise CosimError(f"{system.source}: component '{name}' has connector '{conn_name}', "
                             f"but its FMU {path.name} has no variable of that name{_no_variable(conn_name, c)}")
    return c


def wire(system: ssp.System, components: list[Component], record=()) -> None:
    """The ports of every component: every output connector (then ``record``'s outputs,
    "component.variable") recorded, every connected input fed by its (component, output)."""
    for c in components:
        for conn_name in system.components[c.name].connectors:
            v = c.variables[conn_name]
            if v.type not in REAL_TYPES:
                raise CosimError(f"{system.source}: connector {c.name}.{conn_name} is {v.type}; "
                                 "this master couples Real connectors only")
            if v.causality == "output":
                c.outputs.append(Port(conn_name, v.valueReference, v.type, v.causality))
    _add_recorded(system, components, record)
    _connect_inputs(system, components)


def _add_recorded(system: ssp.System, components: list[Component], record) -> None:
    by_name = {c.name: c for c in components}
    for item in record or ():
        comp_name, _, var = str(item).partition(".")
        c = by_name.get(comp_name)
        if c is None or not var:
            raise CosimError(f"record {item}: expected component.variable with a component of "
                             f"{system.name} ({', '.join(by_name)})")
        v = c.variables.get(var)
        if v is None:
            raise CosimError(f"record {item}: {c.fmu_path.name} has no variable '{var}'{_no_variable(var, c)}")
        if v.causality != "output" or v.type not in REAL_TYPES:
            raise CosimError(f"record {item}: is a {v.type} {v.causality}; only Real outputs can be recorded")
        if var not in [p.name for p in c.outputs]:
            c.outputs.append(Port(var, v.valueReference, v.type, v.causality))


def _connect_inputs(system: ssp.System, components: list[Component]) -> None:
    index = {c.name: i for i, c in enumerate(components)}
    feeds = {(conn.end_element, conn.end_connector): (conn.start_element, conn.start_connector)
             for conn in system.connections}
    for c in components:
        for conn_name in system.components[c.name].connectors:
            v = c.variables[conn_name]
            if v.causality != "input":
                continue
            src = feeds.get((c.name, conn_name))
            if src is None:
                continue  # unconnected input: keeps its start value
            src_c = components[index[src[0]]]
            sv = src_c.variables[src[1]]
            if sv.causality != "output":
                raise CosimError(f"{system.source}: connection {src[0]}.{src[1]} -> {c.name}.{conn_name} "
                                 f"starts at a variable of causality '{sv.causality}', expected an output")
            out_names = [p.name for p in src_c.outputs]
            c.inputs.append(Port(conn_name, v.valueReference, v.type, v.causality))
            c.input_sources.append((index[src[0]], out_names.index(src[1])))


def parameter_pairs(c: Component, values: dict) -> list:
    """``(variable, value)`` of a component's parameter values, each checked: a variable of its
    FMU, a parameter or an input, a value of its type (:func:`~auvnav.cosim.values.coerce`)."""
    pairs = []
    for var, value in values.items():
        v = c.variables.get(var)
        where = f"{c.name}.{var}"
        if v is None:
            raise CosimError(f"{where}: {c.fmu_path.name} has no variable '{var}'{_no_variable(var, c)}")
        if v.causality not in ("parameter", "input"):
            raise CosimError(f"{where}: is an {v.causality}, only parameters and inputs can be set")
        value = coerce(value, v.type, where)
        if TYPE_ALIAS.get(v.type, v.type) == "Real" and not math.isfinite(value):   # FMI 3: Float64, Float32
            raise CosimError(f"{where}: expected a finite number, got {value!r}")
        pairs.append((v, value))
    return pairs


def parameter_values(system: ssp.System, components: list[Component], overrides: dict,
                     seed: int | None) -> dict[str, dict]:
    """component -> {variable: value}: the SSD's bindings, then --seed, then --set."""
    values: dict[str, dict] = {c.name: {} for c in components}
    for comp_name, params in system.parameters.items():
        if comp_name not in values:
            raise CosimError(f"{system.source}: parameter binding for unknown component '{comp_name}'")
        for var, (vtype, value) in params.items():
            values[comp_name][var] = value
    if seed is not None:
        seed = check_seed(seed)
        for c in components:
            if "seed" in c.variables:
                values[c.name]["seed"] = seed
    for key, value in (overrides or {}).items():
        comp_name, _, var = key.partition(".")
        if not var:
            raise CosimError(f"--set {key}={value}: no variable after '{comp_name}.'; "
                             "expected component.variable=value")
        if comp_name not in values:
            raise CosimError(f"--set {key}={value}: unknown component '{comp_name}' "
                             f"(components: {', '.join(values)})")
        values[comp_name][var] = value
    return values
