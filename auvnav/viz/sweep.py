"""Figures of a parameter sweep (``auvnav sweep``): the position error against each swept
parameter. Plain functions called by the sweep command (no ``figures`` hook: these are not
figures of one ``auvnav run``)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METRIC = "rms_after_2_scans"


def _value(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def error_plots(rows: list[dict], grid: dict, out_dir, title: str = "") -> list[Path]:
    """One PNG per swept parameter, ``error_vs_<component.variable>.png``: every successful
    seed's RMS error after two scans (dots) and the mean over the seeds with its standard
    deviation (line and bars), one line per combination of the other swept parameters; failed
    runs are marked on the axis. With no grid: ``error_by_seed.png``, the error of each seed."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    ok = [r for r in rows if r["status"] == "ok" and not math.isnan(float(r[METRIC]))]
    if not grid:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.bar([str(r["seed"]) for r in ok], [float(r[METRIC]) for r in ok], color="tab:blue")
        ax.set_xlabel("seed")
        ax.set_ylabel("RMS position error after 2 scans [ft]")
        ax.set_title(f"{title}: error by seed" if title else "error by seed")
        ax.grid(True, axis="y", alpha=0.3)
        path = out / "error_by_seed.png"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return [path]
    for key, values in grid.items():
        others = [k for k in grid if k != key]
        xs = [_value(v) for v in values]
        numeric = all(isinstance(x, float) for x in xs)
        pos = {v: (xs[i] if numeric else i) for i, v in enumerate(values)}
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        groups: dict[tuple, list[dict]] = {}
        failed_labelled = False
        for r in rows:
            groups.setdefault(tuple(r[k] for k in others), []).append(r)
        for gi, (gkey, grows) in enumerate(sorted(groups.items())):
            label = ", ".join(f"{k}={v}" for k, v in zip(others, gkey)) or None
            color = f"C{gi % 10}"
            mx, my, ms = [], [], []
            for v in values:
                seeds = [float(r[METRIC]) for r in grows if r[key] == v and r in ok]
                failed = [r for r in grows if r[key] == v and r not in ok]
                if seeds:
                    ax.plot([pos[v]] * len(seeds), seeds, ".", color=color, alpha=0.45)
                    mean = sum(seeds) / len(seeds)
                    std = (math.sqrt(sum((s - mean) ** 2 for s in seeds) / (len(seeds) - 1))
                           if len(seeds) > 1 else 0.0)
                    mx.append(pos[v]), my.append(mean), ms.append(std)
                if failed:
                    ax.plot([pos[v]], [0.0], "x", color="red", markersize=9, clip_on=False,
                            label=None if failed_labelled else "failed run(s)")
                    failed_labelled = True
            if mx:
                ax.errorbar(mx, my, yerr=ms, color=color, marker="o", capsize=3, label=label)
        if not numeric:
            ax.set_xticks(range(len(values)), values)
        ax.set_xlabel(key)
        ax.set_ylabel("RMS position error after 2 scans [ft]")
        n_seeds = len({r["seed"] for r in rows})
        ax.set_title((f"{title}: " if title else "") + f"error against {key} ({n_seeds} seeds)")
        ax.grid(True, alpha=0.3)
        ax.set_ylim(bottom=0.0)
        handles, labels = ax.get_legend_handles_labels()
        if any(labels):
            ax.legend(fontsize=8)
        path = out / f"error_vs_{_safe(key)}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
