"""Legends that cover no data: :func:`legend` asks for one, :func:`place_legends` (called by
``save_figure`` once the figure is laid out) puts it in the first corner or edge of the axes
where its box, in display coordinates, holds no data: no vertex of a marker line or scatter
and no stretch of a drawn line (a wall of two end points crosses a box no vertex is in). Where
every place inside is taken (the pool's walls fill every corner), the legend goes below the
axes. Reference lines drawn in axes coordinates (``axvline``, ``axhline``) are not data.
"""

from __future__ import annotations

import numpy as np

__all__ = ["legend", "place_legends", "data_in_display", "covers"]

#: where a legend may go inside the axes, in the order tried
INSIDE = ("upper right", "upper left", "lower right", "lower left", "upper center", "lower center",
          "center right", "center left")
_KEY = "_auvnav_legend"
#: pixels kept free around the legend's box (a marker's half width, a line's width)
PAD = 3.0


def legend(ax, **kwargs) -> None:
    """Ask for a legend on ``ax`` (matplotlib's keyword arguments except ``loc``), placed where it
    covers no data when the figure is saved."""
    setattr(ax, _KEY, kwargs)
    ax.legend(loc="upper right", **kwargs)


def _is_data(artist, ax) -> bool:
    """Drawn in data coordinates (not an axvline/axhline, half in axes coordinates)."""
    transform = artist.get_transform()
    return transform is ax.transData or transform == ax.transData


def data_in_display(ax) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(polylines, point sets) of the axes' data in display coordinates: every drawn line as a
    polyline, every marker-only line and every collection's offsets (scatter) as points, and the
    paths of contour sets and other collections in data coordinates as polylines."""
    polylines, points = [], []
    for line in ax.get_lines():
        if not line.get_visible() or not _is_data(line, ax):
            continue
        xy = np.column_stack([np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)])
        if not len(xy):
            continue
        xy = line.get_transform().transform(xy)
        if line.get_linestyle() not in ("None", "none", "", " "):
            polylines.append(xy)
        if line.get_marker() not in (None, "None", "none", "", " ") or len(xy) == 1:
            points.append(xy)
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        offsets = np.asarray(coll.get_offsets(), float)
        if len(offsets) and coll.get_offset_transform() is not None:
            points.append(coll.get_offset_transform().transform(offsets))
        if coll.get_transform() == ax.transData:
            for path in coll.get_paths():
                for poly in path.to_polygons(closed_only=False):
                    if len(poly):
                        polylines.append(ax.transData.transform(poly))
    return polylines, points


def _segments_hit(box, xy: np.ndarray) -> bool:
    """Whether any segment of the polyline ``xy`` (n x 2) meets the box (x0, y0, x1, y1):
    Liang-Barsky clipping of every segment at once; segments with a non-finite end are gaps."""
    x0, y0, x1, y1 = box
    p, q = xy[:-1], xy[1:]
    ok = np.isfinite(p).all(axis=1) & np.isfinite(q).all(axis=1)
    p, q = p[ok], q[ok]
    if not len(p):
        return False
    d = q - p
    t0, t1 = np.zeros(len(p)), np.ones(len(p))
    for k, lo, hi in ((0, x0, x1), (1, y0, y1)):
        for num, den in ((p[:, k] - lo, -d[:, k]), (hi - p[:, k], d[:, k])):
            par = den == 0
            miss = par & (num < 0)
            t0[miss], t1[miss] = 1.0, 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                r = num / den
            enter = ~par & (den < 0)
            leave = ~par & (den > 0)
            t0 = np.where(enter, np.maximum(t0, r), t0)
            t1 = np.where(leave, np.minimum(t1, r), t1)
    return bool(np.any(t0 <= t1))


def covers(bbox, polylines, points, pad: float = PAD) -> bool:
    """Whether the display box ``bbox`` (a matplotlib Bbox), grown by ``pad`` pixels, holds any
    of the points or meets any of the polylines."""
    box = (bbox.x0 - pad, bbox.y0 - pad, bbox.x1 + pad, bbox.y1 + pad)
    for xy in points:
        inside = (xy[:, 0] >= box[0]) & (xy[:, 0] <= box[2]) & (xy[:, 1] >= box[1]) & (xy[:, 1] <= box[3])
        if inside.any():
            return True
    return any(_segments_hit(box, xy) for xy in polylines if len(xy) > 1)


def _place(ax, renderer) -> bool:
    """Put the legend of ``ax`` in the first free place; whether that changed its place."""
    kwargs = getattr(ax, _KEY)
    before = getattr(ax, _KEY + "_loc", None)
    polylines, points = data_in_display(ax)
    for loc in INSIDE:
        leg = ax.legend(loc=loc, **kwargs)
        if not covers(leg.get_window_extent(renderer), polylines, points):
            setattr(ax, _KEY + "_loc", loc)
            return loc != before
    n = len(ax.get_legend_handles_labels()[1])
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=min(n, 2), **kwargs)
    setattr(ax, _KEY + "_loc", "below")
    return before != "below"


def place_legends(fig) -> bool:
    """Place every legend asked for with :func:`legend` (once the figure is laid out); whether
    one of them moved (then lay the figure out and place them again). A legend that went below
    its axes stays there."""
    renderer = fig.canvas.get_renderer()
    moved = False
    for ax in fig.axes:
        if getattr(ax, _KEY, None) is not None and getattr(ax, _KEY + "_loc", None) != "below":
            moved |= _place(ax, renderer)
    return moved
