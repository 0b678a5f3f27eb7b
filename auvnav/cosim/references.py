"""Recorded inputs and reference outputs of each FMU, as modelica/Reference-FMUs keeps them.

``fmus/<Model>/<Model>_in.csv`` holds the inputs the FMU sees in the first two scans (18 s) of
the pool scenario, recorded from the in-process chain; ``<Model>_ref.csv`` the outputs the core
classes compute from them with the FMU's default parameters (the pool scenario). The component
tests drive each built FMU through fmpy with the inputs and compare with the reference.

    python -m auvnav.cosim.references      # regenerate after an intended change of an algorithm
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..columns import read_columns, write_columns
from ..guidance import Guidance
from ..navigator import LmsNavigator
from ..pipeline import NavigationChain
from ..smoother import TrackSmoother
from ..sonar import ScanningSonar
from ..vehicle import Auv
from .paths import FMUS_DIR

STOP_TIME = 18.0
STEP = 0.0225

INPUTS = {
    "Vehicle": {"rpm_command": None, "rudder_command": None},
    "Sonar": {"x": "vehicle.x", "y": "vehicle.y", "theta": "vehicle.theta"},
    "Navigator": {"range": "sonar.range", "bearing": "sonar.bearing", "speed": "vehicle.speed_measured",
                  "heading": "vehicle.heading_measured"},
    "Smoother": {"x_in": "navigator.x", "y_in": "navigator.y"},
    "Guidance": {"x": "navigator.x", "y": "navigator.y", "heading": "vehicle.heading_measured",
                 "speed": "vehicle.speed_measured"},
}
OUTPUTS = {
    "Vehicle": ("x", "y", "v", "theta", "r", "speed_measured", "heading_measured", "rpm_applied", "rudder_applied"),
    "Sonar": ("range", "bearing", "head"),
    "Navigator": ("x", "y", "border_x", "border_y", "correction"),
    "Smoother": ("x", "y", "t_ref"),
    "Guidance": Guidance.OUTPUTS,
}


def recorded_inputs(model: str) -> dict[str, np.ndarray]:
    """The model's inputs over the first 18 s of the pool scenario (default parameters)."""
    run = NavigationChain().run(STOP_TIME, STEP)
    n = len(run["time"])
    return {name: (np.zeros(n) if src is None else run[src]) for name, src in INPUTS[model].items()}


def reference_outputs(model: str, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """What the core classes compute from the inputs, stepped as the FMU steps (the slave's calls)."""
    n = len(next(iter(inputs.values())))
    rows = []
    if model == "Vehicle":
        auv = Auv.from_parameters({})
        for k in range(n):
            if k:
                auv.step((k - 1) * STEP, STEP, inputs["rpm_command"][k], inputs["rudder_command"][k])
            m = auv.model
            rows.append((m.x, m.y, m.v, m.theta, m.r, auv.speed_measured, auv.heading_measured,
                         auv.rpm_applied, auv.rudder_applied))
    elif model == "Sonar":
        s = ScanningSonar.from_parameters({})
        for k in range(n):
            if k:
                s.step(inputs["x"][k], inputs["y"][k], inputs["theta"][k], STEP)
            rows.append((s.range, s.bearing, s.head))
    elif model == "Navigator":
        nav = LmsNavigator.from_parameters({})
        bx, by = nav.x, nav.y
        for k in range(n):
            if k:
                nav.update(inputs["range"][k], inputs["bearing"][k], inputs["speed"][k], inputs["heading"][k], STEP)
                if not np.isnan(nav.tip_x):
                    bx, by = nav.tip_x, nav.tip_y
            rows.append((nav.x, nav.y, bx, by, nav.correction))
    elif model == "Smoother":
        sm = TrackSmoother(400, inputs["x_in"][0], inputs["y_in"][0], 0.0, STEP)
        for k in range(n):
            if k:
                sm.update(inputs["x_in"][k], inputs["y_in"][k])
            rows.append((sm.x, sm.y, sm.t_ref))
    elif model == "Guidance":
        g = Guidance.from_parameters({})
        for k in range(n):
            args = (inputs["x"][k], inputs["y"][k], inputs["heading"][k], inputs["speed"][k])
            if k:
                g.step(STEP, *args)
            else:
                g.start(*args)
            o = g.outputs()
            rows.append(tuple(o[name] for name in OUTPUTS[model]))
    else:
        raise KeyError(model)
    data = np.array(rows)
    return {name: data[:, i] for i, name in enumerate(OUTPUTS[model])}


def write_csv(path: Path, time: np.ndarray, columns: dict[str, np.ndarray]) -> None:
    write_columns(path, {"time": time, **columns})


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """name -> column (``time`` first) of a recorded-inputs or reference file."""
    return read_columns(path)


def main() -> None:
    for model in INPUTS:
        inputs = recorded_inputs(model)
        time = np.arange(len(next(iter(inputs.values())))) * STEP
        folder = FMUS_DIR / model
        write_csv(folder / f"{model}_in.csv", time, inputs)
        write_csv(folder / f"{model}_ref.csv", time, reference_outputs(model, inputs))
        print(f"wrote {folder / f'{model}_in.csv'} and {model}_ref.csv ({len(time)} rows)")


if __name__ == "__main__":
    main()
