"""Figures of a sliding-mode observer run (thesis Fig. 5.2, 5.5): position and velocity, actual and
estimated, against time, and the sliding-mode trajectory in the error phase plane (e1, e2).

Applies to runs whose ``navigator`` component is the SlidingObserver FMU (results with
``navigator.vx`` and ``navigator.wall``); the track figures come from :mod:`auvnav.viz.navigation`.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from . import save_figure  # noqa: E402
from .legends import legend  # noqa: E402


def _axes_of(result):
    """[(axis label, actual position, actual velocity, estimated position, estimated velocity)]."""
    th = np.radians(result["vehicle.theta"])
    v = result["vehicle.v"]
    out = [("x", result["vehicle.x"], v * np.cos(th), result["navigator.x"], result["navigator.vx"])]
    if np.ptp(result["vehicle.y"]) > 1e-9 or np.ptp(result["navigator.y"]) > 1e-9:
        out.append(("y", result["vehicle.y"], v * np.sin(th), result["navigator.y"], result["navigator.vy"]))
    return out


def sliding_figures(result, out_dir, *, k1: float | None = None, title: str = "") -> list[Path]:
    """sliding_states.png (Fig. 5.2 / 5.5: position and velocity against time) and
    sliding_phase.png (the trajectory in the (e1, e2) phase plane)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    axes = _axes_of(result)
    written = []

    fig, grid = plt.subplots(2, len(axes), figsize=(6 * len(axes), 6), squeeze=False, sharex=True)
    for j, (name, p, v, ph, vh) in enumerate(axes):
        ax = grid[0][j]
        ax.plot(t, p, "-.", color="tab:blue", label=f"actual {name}")
        ax.plot(t, ph, "-", color="tab:red", lw=0.8, label=f"estimated {name}")
        ax.set(ylabel=f"{name} (ft)", title=f"position {name}")
        legend(ax, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax = grid[1][j]
        ax.plot(t, vh, "-", color="tab:red", lw=0.5, label=f"estimated v{name}")
        ax.plot(t, v, "-.", color="tab:blue", label=f"actual v{name}")
        ax.set(xlabel="time (s)", ylabel=f"v{name} (ft/s)", title=f"velocity {name}")
        legend(ax, fontsize=8)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{title}: actual and estimated states (Fig. 5.2, 5.5)".strip(": "), fontsize=10)
    written.append(save_figure(fig, out_dir / "sliding_states.png"))

    fig, grid = plt.subplots(1, len(axes), figsize=(6 * len(axes), 5), squeeze=False)
    for j, (name, p, v, ph, vh) in enumerate(axes):
        ax = grid[0][j]
        e1, e2 = ph - p, vh - v
        ax.plot(e1, e2, "-", color="tab:purple", lw=0.6)
        ax.plot(e1[0], e2[0], "o", color="tab:purple", label="start")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.8)
        if k1 is not None:
            for s in (-k1, k1):
                ax.axhline(s, color="0.6", ls="--", lw=0.8)
        ax.set(xlabel=f"e1 = {name}_hat - {name} (ft)", ylabel=f"e2 = v{name}_hat - v{name} (ft/s)",
               title=f"{name} pair: sliding-mode trajectory" + (f" (dashed: |e2| = k1 = {k1:g})" if k1 else ""))
        legend(ax, fontsize=8)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{title}: error phase plane".strip(": "))
    written.append(save_figure(fig, out_dir / "sliding_phase.png"))
    return written




def figures(result, params, out_dir, title=""):
    """sliding_states.png and sliding_phase.png for runs of the SlidingObserver."""
    needed = ("vehicle.x", "vehicle.y", "vehicle.v", "vehicle.theta", "navigator.x", "navigator.y",
              "navigator.vx", "navigator.vy", "navigator.wall")
    if not all(n in result for n in needed):
        return []
    from ..sliding import DEFAULTS

    k1 = float({**DEFAULTS, **params.get("navigator", {})}.get("k1", DEFAULTS["k1"]))
    return sliding_figures(result, out_dir, k1=k1, title=title)
