"""Figures of a closed-loop mission (a ``guidance`` component): the planned path with the actual
track and the estimate, and the cross-track and navigation errors against time."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..metrics import cross_track_error, position_error  # noqa: E402
from . import save_figure  # noqa: E402
from .legends import legend  # noqa: E402
from ..pipeline import environments  # noqa: E402
from .navigation import _bounds, draw_environment  # noqa: E402


def mission_figures(result, path, out_dir, *, world=None, title: str = "") -> list[Path]:
    """mission_track.png (planned path, actual track, estimate) and mission_error.png (cross-track
    error of the actual track against the planned path, navigation error) for a closed-loop run."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    xa, ya = result["vehicle.x"], result["vehicle.y"]
    xe, ye = result["navigator.x"], result["navigator.y"]
    px, py = path.sample(0.05)
    written = []

    fig, ax = plt.subplots(figsize=(7.5, 7))
    bounds = _bounds(xa, ya, xe, ye, px, py, env=world)
    if world is not None:
        draw_environment(ax, world, bounds, label="true world")
    ax.plot(xe, ye, color="tab:red", lw=0.4, alpha=0.6, label="estimate (navigator)")
    ax.plot(xa, ya, color="tab:blue", lw=0.9, label="actual track")
    ax.plot(px, py, color="k", lw=1.0, ls="--", label="planned path")
    ax.plot(xa[:1], ya[:1], "o", color="tab:blue", ms=5)
    meta = getattr(result, "meta", {}) or {}
    if meta.get("status") == "stopped" and str(meta.get("error", "")).startswith("vehicle hit"):
        ax.plot(xa[-1:], ya[-1:], "x", color="k", ms=10, mew=2, label="collision")
    ax.set(xlim=bounds[:2], ylim=bounds[2:], xlabel="x (ft)", ylabel="y (ft)", aspect="equal",
           title=f"{title}: planned path, actual track, estimate".strip(": "))
    ax.grid(True, alpha=0.3)
    legend(ax, fontsize=8)
    written.append(save_figure(fig, out_dir / "mission_track.png"))

    ct = cross_track_error(path, xa, ya, result["guidance.element"])
    leg = np.asarray(result["guidance.on_leg"]) > 0.5
    fig, ax = plt.subplots(figsize=(9, 4.2))
    ax.plot(t, position_error(t, xa, ya, xe, ye), color="tab:red", lw=0.6, label="navigation error |p_hat - p|")
    ax.plot(t, np.where(leg, ct, np.nan), color="tab:blue", lw=0.8,
            label="cross-track error of the actual track, on legs (+ left)")
    ax.plot(t, np.where(leg, np.nan, ct), color="tab:blue", lw=0.5, alpha=0.35, label="... in turns")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set(xlabel="time (s)", ylabel="error (ft)", xlim=(t[0], t[-1]),
           title=f"{title}: cross-track and navigation error".strip(": "))
    ax.grid(True, alpha=0.3)
    legend(ax, fontsize=8)
    written.append(save_figure(fig, out_dir / "mission_error.png"))
    return written


def figures(result, params, out_dir, title=""):
    """mission_track.png and mission_error.png for runs with a guidance component."""
    needed = ("vehicle.x", "navigator.x", "guidance.element", "guidance.on_leg")
    if not all(c in result for c in needed):
        return []
    from ..guidance import build_path      # only for a run with a guidance

    try:
        path = build_path(params.get("guidance", {}))
    except ValueError:
        return []
    world, _ = environments(params)
    return mission_figures(result, path, out_dir, world=world, title=title)
