"""Figures of a navigation run, after the thesis's (Fig. 3.1, 3.2 and the error against time)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..environment import Circle, Environment, Line, Rectangle, Segment  # noqa: E402
from ..metrics import TRACK_WINDOW, position_error, track_distance  # noqa: E402
from ..online import TRACK_DISTANCE  # noqa: E402
from ..pipeline import environments  # noqa: E402
from . import save_figure  # noqa: E402
from .legends import legend  # noqa: E402


def draw_environment(ax, env: Environment, bounds, **style) -> None:
    """Draw the surfaces of an environment within bounds (x0, x1, y0, y1); a ``label`` is given
    to the first surface only, so the legend names the environment once."""
    style = {"color": "k", "lw": 1.5, **style}
    x0, x1, y0, y1 = bounds
    for i, p in enumerate(env.primitives):
        if i == 1:
            style.pop("label", None)
        if isinstance(p, Rectangle):
            ax.plot([p.x1, p.x2, p.x2, p.x1, p.x1], [p.y1, p.y1, p.y2, p.y2, p.y1], **style)
        elif isinstance(p, Segment):
            ax.plot([p.x1, p.x2], [p.y1, p.y2], **style)
        elif isinstance(p, Circle):
            a = np.linspace(0, 2 * np.pi, 90)
            ax.plot(p.cx + p.r * np.cos(a), p.cy + p.r * np.sin(a), **style)
        elif isinstance(p, Line):
            if abs(p.b) > abs(p.a):
                xs = np.array([x0, x1])
                ax.plot(xs, -(p.a * xs + p.c) / p.b, **style)
            else:
                ys = np.array([y0, y1])
                ax.plot(-(p.b * ys + p.c) / p.a, ys, **style)


def _bounds(*arrays, env: Environment | None = None, margin=1.0):
    """Plot limits around the tracks and the bounded surfaces; infinite walls (lines) are
    included where they cross that box, so a harbour's walls stay in the picture."""
    xs = np.concatenate([a for a in arrays[0::2] if a is not None and len(a)])
    ys = np.concatenate([a for a in arrays[1::2] if a is not None and len(a)])
    xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    if env is not None:
        lines = [p for p in env.primitives if isinstance(p, Line)]
        for p in lines:
            # a vertical or horizontal wall near the tracks widens the box to include it
            if p.b == 0 and abs(-p.c / p.a - (x0 + x1) / 2) < 3 * (x1 - x0 + 10):
                x = -p.c / p.a
                x0, x1 = min(x0, x), max(x1, x)
            elif p.a == 0 and abs(-p.c / p.b - (y0 + y1) / 2) < 3 * (y1 - y0 + 10):
                y = -p.c / p.b
                y0, y1 = min(y0, y), max(y1, y)
        for p in lines:
            # an oblique wall: include the stretch of it that faces the box
            if p.a != 0 and p.b != 0:
                for x in (x0, x1):
                    y = -(p.a * x + p.c) / p.b
                    if y0 - 10 <= y <= y1 + 10:
                        y0, y1 = min(y0, y), max(y1, y)
        for p in env.primitives:
            if isinstance(p, (Rectangle, Segment)):
                x0, x1 = min(x0, p.x1, p.x2), max(x1, p.x1, p.x2)
                y0, y1 = min(y0, p.y1, p.y2), max(y1, p.y1, p.y2)
            elif isinstance(p, Circle):
                x0, x1 = min(x0, p.cx - p.r), max(x1, p.cx + p.r)
                y0, y1 = min(y0, p.cy - p.r), max(y1, p.cy + p.r)
    return x0 - margin, x1 + margin, y0 - margin, y1 + margin


def navigation_figures(result, out_dir, *, world: Environment | None = None, map_: Environment | None = None,
                       title: str = "") -> list[Path]:
    """track.png (Fig. 3.1), smoothed.png (Fig. 3.2) and error.png for a run with the standard
    components (vehicle, sonar, navigator, smoother). Returns the files written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    xa, ya = result["vehicle.x"], result["vehicle.y"]
    xe, ye = result["navigator.x"], result["navigator.y"]
    written = []
    border = None
    if "navigator.border_x" in result and "sonar.range" in result:
        ok = result["sonar.range"] > 0
        border = (result["navigator.border_x"][ok], result["navigator.border_y"][ok])
    env = map_ or world
    if border is not None and len(border[0]) > 20:
        # what the sonar saw (robust to a few wild returns) belongs in the picture too
        bx = np.nanpercentile(border[0], [1, 99])
        by = np.nanpercentile(border[1], [1, 99])
        bounds = _bounds(xa, ya, xe, ye, bx, by, env=env)
    else:
        bounds = _bounds(xa, ya, xe, ye, env=env)

    fig, ax = plt.subplots(figsize=(7, 7))
    if world is not None:
        draw_environment(ax, world, bounds, color="0.6", lw=3, label="true world")
    if map_ is not None:
        draw_environment(ax, map_, bounds, color="k", lw=1, ls="--")
    if border is not None:
        ax.plot(border[0], border[1], ".", ms=1.5, color="tab:orange", label="estimated border points")
    ax.plot(xa, ya, "-.", color="tab:blue", label="actual track")
    ax.plot(xe, ye, "-", color="tab:red", lw=1, label="estimated track")
    ax.plot(xa[0], ya[0], "o", color="tab:blue")
    ax.plot(xe[0], ye[0], "o", color="tab:red")
    ax.set(xlim=bounds[:2], ylim=bounds[2:], xlabel="x (ft)", ylabel="y (ft)", aspect="equal",
           title=f"{title}: actual and estimated track, estimated border points".strip(": "))
    ax.grid(True, alpha=0.3)
    legend(ax, fontsize=8)
    written.append(save_figure(fig, out_dir / "track.png"))

    if "smoother.x" in result:
        xs, ys = result["smoother.x"], result["smoother.y"]
        fig, ax = plt.subplots(figsize=(7, 7))
        if env is not None:
            draw_environment(ax, env, bounds)
        ax.plot(xa, ya, "-.", color="tab:blue", label="actual track")
        ax.plot(xs, ys, "-", color="tab:green", label="smoothed estimate")
        ax.set(xlim=bounds[:2], ylim=bounds[2:], xlabel="x (ft)", ylabel="y (ft)", aspect="equal",
               title=f"{title}: smoothed and actual track".strip(": "))
        ax.grid(True, alpha=0.3)
        legend(ax, fontsize=8)
        written.append(save_figure(fig, out_dir / "smoothed.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, position_error(t, xa, ya, xe, ye), color="tab:red", lw=0.8, label="raw estimate")
    if "smoother.x" in result:
        # the smoothed track lags by about 4.5 s (App. D): judge it by its distance to the actual track
        # (computed on every row as the run went when the rows drawn are thinned, auvnav.online)
        d = result[TRACK_DISTANCE] if TRACK_DISTANCE in result else \
            track_distance(xa, ya, result["smoother.x"], result["smoother.y"], t_true=t, t_est=t, window=TRACK_WINDOW)
        ax.plot(t, d, color="tab:green", lw=1, label="smoothed: distance to the actual track")
    # one grey line a scan, one artist for them all; a long run's every k-th scan (at most 100 lines)
    scans = int(t[-1] // 9)
    every = max(1, -(-scans // 100))
    ax.vlines(9.0 * np.arange(every, scans + 1, every), 0, 1, transform=ax.get_xaxis_transform(), colors="0.85",
              lw=0.8, zorder=0)
    lines = "one sonar scan each" if every == 1 else f"every {every}th sonar scan"
    ax.set(xlabel="time (s)", ylabel="position error (ft)", xlim=(t[0], t[-1]), ylim=(0, None),
           title=f"{title}: position error (grey lines: {lines})".strip(": "))
    ax.grid(True, alpha=0.3)
    legend(ax, fontsize=8)
    written.append(save_figure(fig, out_dir / "error.png"))
    return written




def figures(result, params, out_dir, title=""):
    """track.png, smoothed.png, error.png for runs with a vehicle and a navigator."""
    if "vehicle.x" not in result or "navigator.x" not in result:
        return []
    world, map_ = environments(params)
    return navigation_figures(result, out_dir, world=world, map_=map_, title=title)
