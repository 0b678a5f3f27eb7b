"""best.ssv of a tune (:mod:`auvnav.cosim.tune`): the best cell's values as SSP 1.0 parameter
sets, written with lxml, named after the system, validated against the SSV schema."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, Sequence

from . import ssp

__all__ = ["write_best_ssv", "pinned_values"]


def pinned_values(system: ssp.System, keys: Sequence[str]) -> dict:
    """component.variable -> the value the system pins (its parameter bindings); keys it does not
    bind are left out."""
    out = {}
    for key in keys:
        comp, _, var = key.partition(".")
        if var in system.parameters.get(comp, {}):
            out[key] = system.parameters[comp][var][1]
    return out


_SSV_TYPES = {"Real": "Real", "Float64": "Real", "Integer": "Integer", "Int32": "Integer", "Enumeration": "Integer",
              "Boolean": "Boolean", "String": "String"}


def _variable_types(system: ssp.System, component: str, build_dir) -> dict[str, str]:
    """variable -> FMI type of a component's FMU (for a tuned parameter the system does not bind)."""
    from fmpy import read_model_description

    try:
        fmu = ssp.resolve_fmu(system, component, [build_dir] if build_dir else [])
        md = read_model_description(str(fmu))
    except Exception:  # noqa: BLE001 - without the FMU, numbers are written as Real
        return {}
    return {v.name: v.type for v in md.modelVariables}


SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


def _ssv_text(vtype: str, value) -> str:
    if vtype == "Boolean":
        return "true" if str(value).strip().lower() in ("true", "1", "1.0") else "false"
    if vtype == "Integer":
        return str(int(float(value)))
    if vtype == "Real":
        return repr(float(value))
    return str(value)


def write_best_ssv(system: ssp.System, best: Mapping[str, str], out_dir: Path, *, build_dir=None,
                   comment: str = "") -> list[Path]:
    """The best parameters as SSP 1.0 parameter sets, one per tuned component (see the module
    docstring), each the system's parameters of that component with the tuned ones replaced.
    Written with lxml; the ssv:ParameterSet is named after the system, as every parameter set of
    systems/ is (a host such as Ecos applies the set of that name); validated against the SSV
    schema of SSP 1.0."""
    from lxml import etree

    by_comp: dict[str, dict[str, str]] = {}
    for key, value in best.items():
        comp, _, var = key.partition(".")
        by_comp.setdefault(comp, {})[var] = value
    written = []
    for comp, tuned in by_comp.items():
        bound = dict(system.parameters.get(comp, {}))
        types = None
        for var, value in tuned.items():
            if var in bound:
                vtype = bound[var][0]
            else:
                types = types if types is not None else _variable_types(system, comp, build_dir)
                vtype = _SSV_TYPES.get(types.get(var, "Real"), "Real")
            bound[var] = (vtype, value)
        root = etree.Element(f"{{{SSV_NS}}}ParameterSet", nsmap={"ssv": SSV_NS})
        root.set("version", "1.0")
        root.set("name", system.name)
        params = etree.SubElement(root, f"{{{SSV_NS}}}Parameters")
        for var, (vtype, value) in bound.items():
            par = etree.SubElement(params, f"{{{SSV_NS}}}Parameter", name=var)
            etree.SubElement(par, f"{{{SSV_NS}}}{vtype}", value=_ssv_text(vtype, value))
        tree = etree.ElementTree(root)
        if comment:
            root.addprevious(etree.Comment(" " + comment.replace("--", "- -").rstrip("-") + " "))
        etree.indent(tree, space="  ")
        name = "best.ssv" if len(by_comp) == 1 else f"best.{comp}.ssv"
        path = Path(out_dir) / name
        tmp = path.with_name(path.name + ".tmp")
        tree.write(str(tmp), xml_declaration=True, encoding="UTF-8", pretty_print=True)
        try:
            ssp.validate(tmp)
        except ssp.SspError:
            tmp.unlink()
            raise
        os.replace(tmp, path)
        written.append(path)
    return written
