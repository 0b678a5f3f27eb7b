"""Drive one FMU through fmpy with recorded inputs: the component-level test bench.

Semantics are those of the master's Gauss-Seidel mode: row 0 of the inputs is set during
initialization, row k + 1 before the doStep from t_k to t_{k+1}; output row k + 1 is read after it.
"""

from __future__ import annotations

import shutil
import tempfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from .fmi import fmi2_callbacks


def drive_fmu(fmu_path, inputs: dict, *, parameters: dict | None = None, step: float = 0.0225,
              outputs: list[str] | None = None, instance_name: str = "instance",
              log: list | None = None) -> dict[str, np.ndarray]:
    """Step the FMU over the rows of ``inputs`` (name -> array, all the same length n + 1) and
    return ``time`` and every output (or the named ones) as arrays of length n + 1. The FMU's
    log messages go to ``log`` as (status, category, message) when a list is given."""
    md = read_model_description(str(fmu_path))
    variables = {v.name: v for v in md.modelVariables}
    names = outputs or [v.name for v in md.modelVariables if v.causality == "output"]
    for name in list(inputs) + names + list(parameters or {}):
        if name not in variables:
            raise KeyError(f"{fmu_path}: no variable '{name}'")
    lengths = {len(v) for v in inputs.values()}
    if len(lengths) > 1:
        raise ValueError(f"input columns differ in length: {sorted(lengths)}")
    n_rows = lengths.pop() if lengths else 1
    in_names = list(inputs)
    in_vr = [variables[n].valueReference for n in in_names]
    out_vr = [variables[n].valueReference for n in names]
    data = np.column_stack([np.asarray(inputs[n], dtype=float) for n in in_names]) if in_names else None
    tmp = tempfile.mkdtemp(prefix="auvnav-drive-")
    unzip = extract(str(fmu_path), unzipdir=tmp)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance_name)
    out = np.empty((n_rows, len(names)))
    try:
        def record(_instance, status, category, message):
            if log is not None:
                log.append((status, category, message))

        fmu.instantiate(callbacks=fmi2_callbacks(record), loggingOn=log is not None)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        by_type = {"Real": ([], []), "Integer": ([], []), "Boolean": ([], [])}
        for name, value in (parameters or {}).items():
            v = variables[name]
            by_type[v.type][0].append(v.valueReference)
            by_type[v.type][1].append(value)
        if by_type["Real"][0]:
            fmu.setReal(by_type["Real"][0], [float(x) for x in by_type["Real"][1]])
        if by_type["Integer"][0]:
            fmu.setInteger(by_type["Integer"][0], [int(x) for x in by_type["Integer"][1]])
        if by_type["Boolean"][0]:
            fmu.setBoolean(by_type["Boolean"][0], [bool(x) for x in by_type["Boolean"][1]])
        if in_names:
            fmu.setReal(in_vr, data[0].tolist())
        fmu.exitInitializationMode()
        out[0] = fmu.getReal(out_vr)
        for k in range(n_rows - 1):
            if in_names:
                fmu.setReal(in_vr, data[k + 1].tolist())
            fmu.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            out[k + 1] = fmu.getReal(out_vr)
        fmu.terminate()
    finally:
        try:
            fmu.freeInstance()
        except Exception:
            pass
        shutil.rmtree(tmp, ignore_errors=True)
    result = {"time": np.arange(n_rows) * step}
    result.update({n: out[:, i] for i, n in enumerate(names)})
    return result
