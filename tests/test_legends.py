"""Legends cover no data (auvnav.viz.legends): each figure of a pool and a harbour run is drawn
through its viz module, and every data point (line vertices, and drawn lines sampled every pixel
between them: a wall of two end points crosses a box no vertex is in; scatter offsets) is checked
against the legend's window extent in display coordinates, as the saved PNG has them."""

import numpy as np
import pytest

import auvnav.viz as viz
from reliability import check_row, cli


def _samples(line, ax) -> np.ndarray:
    """The display points of a line drawn in data coordinates: its vertices and, where the line is
    drawn, a point every pixel along each segment."""
    xy = line.get_transform().transform(np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float))
    xy = xy[np.isfinite(xy).all(axis=1)] if line.get_linestyle() in ("None", "none", "", " ") else xy
    if line.get_linestyle() in ("None", "none", "", " ") or len(xy) < 2:
        return xy
    out = [xy]
    for p, q in zip(xy[:-1], xy[1:]):
        if np.isfinite(p).all() and np.isfinite(q).all():
            n = int(np.hypot(*(q - p))) + 2
            out.append(p + np.linspace(0, 1, n)[:, None] * (q - p))
    return np.concatenate(out)


def _data_points(ax) -> np.ndarray:
    pts = [_samples(line, ax) for line in ax.get_lines() if line.get_transform() == ax.transData]
    pts += [c.get_offset_transform().transform(np.asarray(c.get_offsets(), float)) for c in ax.collections
            if len(c.get_offsets())]
    pts = np.concatenate([p for p in pts if len(p)])
    return pts[np.isfinite(pts).all(axis=1)]


@pytest.fixture
def drawn(monkeypatch):
    """The figures a viz module saves, kept open (saved as usual, then not closed)."""
    figs = {}
    real = viz.save_figure

    def keep(fig, path):
        import matplotlib.pyplot as plt

        monkeypatch.setattr(plt, "close", lambda *a: None)
        figs[path.name] = fig
        return real(fig, path)

    for module in ("navigation", "mission"):
        monkeypatch.setattr(f"auvnav.viz.{module}.save_figure", keep)
    return figs


@pytest.mark.parametrize("name", ["pool", "harbour"])
def test_no_legend_covers_data(capsys, fmu_dir, tmp_path, drawn, name):
    code, out, err = cli(capsys, "run", name, "--build-dir", fmu_dir, "--out", tmp_path)
    check_row("14.8", code, err, out)
    assert sorted(drawn) == ["error.png", "smoothed.png", "track.png"]
    for png, fig in drawn.items():
        assert f"wrote {tmp_path / png}" in out
        renderer = fig.canvas.get_renderer()
        for ax in fig.axes:
            leg = ax.get_legend()
            assert leg is not None, png
            box = leg.get_window_extent(renderer)
            pts = _data_points(ax)
            assert len(pts) > 1000, png
            inside = (pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1)
            assert not inside.any(), f"{name} {png}: {inside.sum()} data points under the legend {box}"
            # and the legend is on the figure, not cut off
            fb = fig.bbox
            assert fb.x0 <= box.x0 and box.x1 <= fb.x1 and fb.y0 <= box.y0 and box.y1 <= fb.y1, png
