"""PNG plots of a planned route (like the paper's Fig. 5/6) and of learning (Fig. 3/4).

matplotlib is imported lazily with the Agg backend, so importing mavsurv never
pulls in a GUI toolkit.  Files are written atomically.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from mavsurv import atomic
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_route(
    survey_map: SurveyMap,
    cells: Sequence[Cell],
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
    reward: float | None = None,
) -> None:
    """Draw the grid with start, end, targets, no-fly cells and the route; write a PNG.

    Rows are drawn upward (north) and columns rightward (east), in grid units
    (the rotation of the map is not applied: this is the planner's view).
    """
    plt = _pyplot()
    g = survey_map.grid
    size = max(4.0, min(10.0, 0.7 * max(g.rows, g.cols) + 2))
    fig, ax = plt.subplots(figsize=(size * g.cols / max(g.rows, g.cols) + 1.5, size))
    try:
        ax.set_xlim(-0.5, g.cols - 0.5)
        ax.set_ylim(-0.5, g.rows - 0.5)
        ax.set_aspect("equal")
        ax.set_xticks(range(g.cols))
        ax.set_yticks(range(g.rows))
        ax.set_xticks(np.arange(-0.5, g.cols), minor=True)
        ax.set_yticks(np.arange(-0.5, g.rows), minor=True)
        ax.grid(which="minor", color="0.8", linewidth=0.8)
        ax.tick_params(which="minor", length=0)
        ax.set_xlabel("column (east)")
        ax.set_ylabel("row (north)")
        for r, c in survey_map.no_fly:
            ax.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, color="0.35", zorder=1))
        if survey_map.no_fly:
            ax.plot([], [], "s", color="0.35", label="no-fly")
        if len(cells) > 1:
            xs = [c for _, c in cells]
            ys = [r for r, _ in cells]
            ax.plot(xs, ys, "-", color="tab:blue", linewidth=2, zorder=2, label="route")
            for i in range(len(cells) - 1):
                ax.annotate(
                    "", xy=(xs[i + 1], ys[i + 1]), xytext=(xs[i], ys[i]),
                    arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 1.5}, zorder=3,
                )
        visited = set(cells)
        for t in survey_map.targets:
            r, c = t.cell
            ax.plot(c, r, "*", markersize=18, zorder=4,
                    color="tab:orange" if t.cell in visited else "tab:red")
            ax.annotate(t.name, (c, r), textcoords="offset points", xytext=(8, 8), fontsize=9, zorder=5)
        ax.plot([], [], "*", color="tab:orange", markersize=12, label="target (visited)")
        if any(t.cell not in visited for t in survey_map.targets):
            ax.plot([], [], "*", color="tab:red", markersize=12, label="target (missed)")
        sr, sc = survey_map.start
        er, ec = survey_map.end
        ax.plot(sc, sr, "o", color="tab:green", markersize=14, zorder=4, label="start")
        ax.plot(ec, er, "s", color="tab:purple", markersize=14, zorder=4, label="end")
        head = title or survey_map.name
        if reward is not None and math.isfinite(reward):
            head += f"  (reward {reward:.1f}, {len(cells) - 1} actions)"
        ax.set_title(head, fontsize=10)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
        fig.tight_layout()
        atomic.write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    finally:
        plt.close(fig)


def plot_history(history: Any, path: str | os.PathLike[str], *, title: str = "") -> None:
    """Plot ΔV per batch (Fig. 3) and the convergence metrics (Fig. 4) with phase boundaries.

    ``history`` is a :class:`mavsurv.planning.planner.LearnHistory` (duck-typed: it needs
    ``dv_iterations``, ``dv``, ``avg_pct``, ``std_pct``, ``phase_starts``,
    ``c_avg`` and ``c_std``).
    """
    plt = _pyplot()
    it = np.asarray(history.dv_iterations, dtype=float)
    dv = np.asarray(history.dv, dtype=float)
    avg = np.asarray(history.avg_pct, dtype=float)
    std = np.asarray(history.std_pct, dtype=float)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    try:
        ax1.plot(it, dv, linewidth=0.7, color="tab:blue")
        ax1.set_ylabel("ΔV per batch")
        if dv.size and np.nanmax(dv) > 0:
            ax1.set_yscale("symlog", linthresh=max(1e-3, float(np.nanmax(dv)) * 1e-4))
        ax1.set_title(title or "Value-function difference (cf. paper Fig. 3)", fontsize=10)
        ax2.plot(it, avg, linewidth=0.8, color="tab:green", label="average (crit. 4) %")
        ax2.plot(it, std, linewidth=0.8, color="tab:orange", label="std. dev. (crit. 5) %")
        if math.isfinite(getattr(history, "c_avg", math.nan)):
            ax2.axhline(history.c_avg, color="tab:green", linestyle=":", linewidth=1, label="C_avg")
        if math.isfinite(getattr(history, "c_std", math.nan)):
            ax2.axhline(history.c_std, color="tab:orange", linestyle=":", linewidth=1, label="C_std")
        ax2.set_ylabel("% of phase max ΔV")
        ax2.set_xlabel("iteration (environment steps)")
        finite = np.concatenate([avg[np.isfinite(avg)], std[np.isfinite(std)]])
        if finite.size:
            ax2.set_ylim(0, min(100.0, float(np.percentile(finite, 99)) * 1.1 + 1))
        for ax in (ax1, ax2):
            for k, (start, eps) in enumerate(history.phase_starts):
                ax.axvline(start, color="tab:red", linestyle="--", linewidth=0.8)
                if ax is ax1:
                    ax.annotate(f"ε={eps:.1f}", (start, 1.0), xycoords=("data", "axes fraction"),
                                xytext=(2, -10 - 9 * (k % 2)), textcoords="offset points",
                                fontsize=7, color="tab:red")
        ax2.legend(fontsize=8, loc="upper right")
        fig.tight_layout()
        atomic.write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    finally:
        plt.close(fig)
