"""map_learned.png: the true world, the chart, the navigator's learned features with their
uncertainty, and the track (map learning, thesis Ch. VI.C; auvnav/mapping.py)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..mapping import SLOTS  # noqa: E402
from ..pipeline import environments  # noqa: E402
from . import save_figure  # noqa: E402
from .navigation import _bounds, draw_environment  # noqa: E402


def learned_features(result, row: int = -1) -> list[tuple]:
    """[(kind, a, b, c, d, sigma, count)] of the learned slots recorded in a run's result, at a row."""
    out = []
    for i in range(1, SLOTS + 1):
        key = f"navigator.learned[{i}]."
        if key + "kind" not in result:
            break
        kind = int(result[key + "kind"][row])
        if kind:
            out.append((kind, *(float(result[key + f][row]) for f in ("a", "b", "c", "d", "sigma", "count"))))
    return out


def draw_learned(ax, features, label: str = "learned (1 sigma band)") -> None:
    for n, (kind, a, b, c, d, sigma, count) in enumerate(features):
        lab = label if n == 0 else None
        if kind == 3:
            t = np.linspace(0, 2 * np.pi, 90)
            for r, style in ((c, "-"), (c + sigma, ":"), (max(c - sigma, 0.0), ":")):
                ax.plot(a + r * np.cos(t), b + r * np.sin(t), style, color="tab:red", lw=1.5 if style == "-" else 0.8,
                        label=lab if style == "-" else None)
            ax.annotate(f"{count:.0f}", (a + c, b + c), color="tab:red", fontsize=7)
        elif kind == 2:
            ax.plot([a, c], [b, d], "-", color="tab:red", lw=2, label=lab)
            nx, ny = -(d - b), c - a
            n_len = float(np.hypot(nx, ny)) or 1.0
            for s in (sigma, -sigma):
                ox, oy = s * nx / n_len, s * ny / n_len
                ax.plot([a + ox, c + ox], [b + oy, d + oy], ":", color="tab:red", lw=0.8)


def figures(result, params, out_dir, title=""):
    """map_learned.png for runs whose navigator learned something."""
    if "navigator.learned_count" not in result or "vehicle.x" not in result:
        return []
    counts = np.asarray(result["navigator.learned_count"])
    if not np.any(counts > 0):
        return []
    feats = learned_features(result)
    world, chart = environments(params)
    xt, yt = np.asarray(result["vehicle.x"]), np.asarray(result["vehicle.y"])
    xe, ye = np.asarray(result["navigator.x"]), np.asarray(result["navigator.y"])
    bounds = _bounds(xt, yt, xe, ye, env=world)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    if world is not None:
        draw_environment(ax, world, bounds, color="0.55", lw=4, alpha=0.5, label="true world")
    if chart is not None:
        draw_environment(ax, chart, bounds, color="k", lw=1.2, label="chart (map)")
    draw_learned(ax, feats)
    ax.plot(xt, yt, color="tab:blue", lw=1, label="true track")
    ax.plot(xe, ye, color="tab:orange", lw=0.8, alpha=0.8, label="estimate")
    ax.set_xlim(bounds[0], bounds[1])
    ax.set_ylim(bounds[2], bounds[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [ft]")
    ax.set_ylabel("y [ft]")
    ax.set_title((title + ": " if title else "") + f"learned map ({len(feats)} features at the end)")
    ax.legend(loc="best", fontsize=8)
    return [save_figure(fig, Path(out_dir) / "map_learned.png")]
