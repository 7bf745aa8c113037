"""Figures of a sweep's ``results.csv``: per-method distributions and solve time vs size."""

from __future__ import annotations

import csv
import math
from pathlib import Path

__all__ = ["read_results", "plot_sweep"]


def read_results(path: Path) -> list[dict[str, str]]:
    """The rows of a sweep's ``results.csv`` (values as strings, as written)."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _values(rows, key: str, scale: float = 1.0) -> list[float]:
    out = []
    for r in rows:
        try:
            v = float(r.get(key, ""))
        except ValueError:
            continue
        if math.isfinite(v):
            out.append(scale * v)
    return out


def _groups(rows) -> list[tuple[str, list]]:
    """The rows per method, and per method and margin when the sweep has several margins."""
    methods = list(dict.fromkeys(r["method"] for r in rows))
    margins = sorted({r.get("margin", "") for r in rows}, key=lambda v: _values([{"v": v}], "v"))
    if len(margins) < 2:
        return [(m, [r for r in rows if r["method"] == m]) for m in methods]
    return [
        (f"{m}\neps {mg}", rs)
        for m in methods
        for mg in margins
        if (rs := [r for r in rows if r["method"] == m and r.get("margin", "") == mg])
    ]


#: Groups with fewer values than this are drawn as their points, not as a box.
MIN_BOX = 5


def _box(ax, groups, key: str, label: str) -> None:
    """Box plots (median, quartiles, mean, outliers) of ``key`` per group; a group of fewer
    than :data:`MIN_BOX` values is drawn as its points. A legend names every marker drawn."""
    from matplotlib.lines import Line2D

    data = [(name, _values(rs, key)) for name, rs in groups]
    data = [(n, d) for n, d in data if d]
    ax.set_ylabel(label)
    ax.grid(axis="y", alpha=0.3)
    if not data:
        ax.text(
            0.5,
            0.5,
            f"no '{key}' in the ok rows",
            ha="center",
            va="center",
            transform=ax.transAxes,
            color="0.4",
        )
        return
    pos = list(range(1, len(data) + 1))
    boxed = [(i, d) for i, (_, d) in zip(pos, data, strict=True) if len(d) >= MIN_BOX]
    few = [(i, d) for i, (_, d) in zip(pos, data, strict=True) if len(d) < MIN_BOX]
    handles = []
    if boxed:
        parts = ax.boxplot(
            [d for _, d in boxed],
            positions=[i for i, _ in boxed],
            showmeans=True,
            meanprops={"marker": "^", "markersize": 5},
        )
        handles += [
            Line2D([], [], color=parts["medians"][0].get_color(), label="median"),
            Line2D(
                [],
                [],
                ls="",
                marker="^",
                color=parts["means"][0].get_markerfacecolor(),
                label="mean",
            ),
            Line2D([], [], color="black", lw=1, label="quartiles, 1.5 IQR whiskers"),
        ]
        if any(len(f.get_ydata()) for f in parts["fliers"]):
            handles.append(
                Line2D([], [], ls="", marker="o", mfc="none", color="black", label="outlier")
            )
    for i, d in few:
        ax.plot([i] * len(d), d, ls="", marker="o", ms=5, color="tab:blue")
    if few:
        handles.append(
            Line2D(
                [],
                [],
                ls="",
                marker="o",
                ms=5,
                color="tab:blue",
                label=f"each run (groups of < {MIN_BOX})",
            )
        )
    ax.set_xticks(pos, [f"{n}\n(n={len(d)})" for n, d in data])
    ax.set_xlim(0.5, len(data) + 0.5)
    ax.tick_params(axis="x", labelsize=8)
    ax.legend(handles=handles, fontsize=7, loc="best", framealpha=0.8)


def plot_sweep(results_csv: Path, path: Path, title: str | None = None) -> bool:
    """Draw path length and maximum tracking deviation per method (box plots, ok rows) and
    smooth-stage time against the number of cells of the corridor (scatter, log scale).

    Parameters
    ----------
    results_csv : Path
        A sweep's ``results.csv``.
    path : Path
        The figure to write (PNG).
    title : str, optional
        What the sweep is (the suite's name); default the folder of ``results_csv``.

    Returns
    -------
    bool
        False (and nothing drawn) when ``results_csv`` has no row with status ok.
    """
    rows = [r for r in read_results(Path(results_csv)) if r.get("status") == "ok"]
    if not rows:
        return False
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from .world import save

    methods = list(dict.fromkeys(r["method"] for r in rows))
    groups = _groups(rows)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
    _box(axes[0], groups, "path_length", "path length [m]")
    axes[0].set_title("path length")
    _box(axes[1], groups, "max_deviation", "max deviation [m]")
    axes[1].set_title("pure-pursuit tracking: max deviation")
    margins = sorted(set(_values(rows, "margin")))
    for mg in margins:
        axes[1].axhline(mg, color="tab:red", lw=0.8, ls="--", alpha=0.6)
    if margins:
        line = axes[1].plot([], [], color="tab:red", lw=0.8, ls="--", label="safety margin(s)")
        old = axes[1].get_legend()
        handles = (old.legend_handles if old is not None else []) + line
        axes[1].legend(handles=handles, fontsize=7, loc="best", framealpha=0.8)
    ax = axes[2]
    for m in methods:
        rs = [r for r in rows if r["method"] == m and r.get("route_cells") and r.get("time_smooth")]
        x, y = _values(rs, "route_cells"), _values(rs, "time_smooth", 1e3)
        if len(x) == len(y) and x:
            ax.scatter(x, y, s=12, alpha=0.6, label=m)
    ax.set_yscale("log")
    ax.set_xlabel("cells in the corridor (route)")
    ax.set_ylabel("smooth stage [ms]")
    ax.set_title("solve time vs problem size")
    ax.grid(alpha=0.3, which="both")
    if ax.collections:
        ax.legend(fontsize=8)
    n_all = len(read_results(Path(results_csv)))
    name = title or Path(results_csv).parent.name
    fig.suptitle(f"{name}: {len(rows)} ok rows of {n_all}")
    fig.tight_layout()
    save(fig, Path(path))
    return True
