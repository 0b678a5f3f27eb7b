"""Figures of runs and maps (matplotlib; never bundled into an FMU).

Each module of this package that defines ``figures(result, params, out_dir, title) -> list[Path]``
(listed in :data:`FIGURE_MODULES`) contributes the figures it knows how to draw for a run (and
returns [] for runs it does not apply to); :func:`run_figures` collects them for ``auvnav run``.
``params`` is component -> {variable: value}, the parameters the run used.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")


#: the modules of this package that define ``figures`` (tests/test_startup.py checks it against
#: them): run_figures imports only these, not the tune, sweep, map and diagram modules and what
#: they import (30-60 ms of a run's plots)
FIGURE_MODULES = ("learned", "mission", "navigation", "oned", "playback", "sliding")


def run_figures(result, params: dict, out_dir, title: str = "") -> list[Path]:
    """Every figure any viz module draws for this run."""
    written: list[Path] = []
    for name in FIGURE_MODULES:
        module = importlib.import_module(f"{__name__}.{name}")
        written += module.figures(result, params, Path(out_dir), title) or []
    return written


def figure_modules() -> list[str]:
    """The modules of this package that define ``figures`` (imports them all)."""
    return sorted(info.name for info in pkgutil.iter_modules(__path__)
                  if hasattr(importlib.import_module(f"{__name__}.{info.name}"), "figures"))


def save_figure(fig, path: Path) -> Path:
    """Lay out, place the legends asked for with :func:`auvnav.viz.legends.legend` where they cover
    no data (again after each layout that moved one), write (PNG, 110 dpi) and close a figure."""
    import matplotlib.pyplot as plt

    from .legends import place_legends

    for _ in range(4):
        _tight_layout(fig)
        if not place_legends(fig):
            break
    # Agg renders a long line in chunks of 5000 points: its memory grows with the length a line
    # covers in pixels, which for the track of a long mission flying its laps again and again
    # grows with the run even when the points are thinned (10.2 MB for 58 laps against 4.1 MB)
    with plt.rc_context({"agg.path.chunksize": PATH_CHUNK}):
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _tight_layout(fig) -> None:
    """``fig.tight_layout()``: the same subplot parameters, computed by the same engine, but the
    figure keeps no layout engine, so savefig does not draw it once more without rendering before
    it draws it (what matplotlib does for a figure that has one): the same PNG bytes, one pass over
    every artist less."""
    if fig.get_layout_engine() is not None:
        fig.tight_layout()
        return
    from matplotlib.layout_engine import TightLayoutEngine

    TightLayoutEngine().execute(fig)


#: points per chunk in which Agg draws a line (matplotlib's ``agg.path.chunksize``)
PATH_CHUNK = 5000
