"""``route.png`` of a tour/patrol plan: the grid, the loop with its visit order numbered, the legs.

matplotlib is imported lazily (Agg backend); the file is written atomically.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from mavsurv import atomic


def plot_loop(lp: Any, path: str | os.PathLike[str]) -> None:
    """Draw a :class:`~mavsurv.planning.patrol.plan.LoopPlan` into a PNG.

    No-fly cells, take-off and return legs (dashed), the loop (arrows) and each
    pass over a target numbered in visit order.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    smap = lp.route.survey_map
    g = smap.grid
    size = max(5.0, min(11.0, 0.12 * max(g.rows, g.cols) + 5))
    fig, ax = plt.subplots(figsize=(size * g.cols / max(g.rows, g.cols) + 2.0, size))
    try:
        ax.set_xlim(-0.5, g.cols - 0.5)
        ax.set_ylim(-0.5, g.rows - 0.5)
        ax.set_aspect("equal")
        if max(g.rows, g.cols) <= 30:
            ax.set_xticks(np.arange(-0.5, g.cols), minor=True)
            ax.set_yticks(np.arange(-0.5, g.rows), minor=True)
            ax.grid(which="minor", color="0.88", linewidth=0.6)
        ax.set_xlabel("column (east)")
        ax.set_ylabel("row (north)")
        for r, c in smap.no_fly:
            ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, color="0.35", zorder=1))
        if smap.no_fly:
            ax.plot([], [], "s", color="0.35", label="no-fly")
        cells = lp.route.cells
        i0, i1 = lp.route.loop_span
        for part, style, label in ((cells[:i0 + 1], "--", "take-off leg"), (cells[i1:], ":", "return leg")):
            if len(part) > 1:
                ax.plot([c for _, c in part], [r for r, _ in part], style, color="tab:green", lw=1.2, zorder=2,
                        label=label)
        loop = lp.loop
        xs, ys = [c for _, c in loop], [r for r, _ in loop]
        ax.plot(xs, ys, "-", color="tab:blue", lw=1.8, zorder=2, label="loop")
        step = max(1, len(loop) // 40)
        for i in range(0, len(loop) - 1, step):
            ax.annotate("", xy=(xs[i + 1], ys[i + 1]), xytext=(xs[i], ys[i]),
                        arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 1.2}, zorder=3)
        by_cell = {t.cell: t for t in smap.targets}
        numbers: dict[tuple[int, int], list[str]] = {}
        n = 0
        for c in loop[:-1]:
            if c in by_cell:
                n += 1
                numbers.setdefault(c, []).append(str(n))
        for t in smap.targets:
            r, c = t.cell
            ax.plot(c, r, "*", markersize=14, color="tab:orange", zorder=4)
            label = f"{t.name} {','.join(numbers.get(t.cell, []))}" + (f" (w={t.weight:g})" if t.weight != 1.0 else "")
            ax.annotate(label, (c, r), textcoords="offset points", xytext=(6, 6), fontsize=8, zorder=5)
        ax.plot([], [], "*", color="tab:orange", markersize=10, label="target (visit numbers)")
        sr, sc = smap.start
        ax.plot(sc, sr, "o", color="tab:green", markersize=11, zorder=4, label="start")
        if smap.end != smap.start:
            er, ec = smap.end
            ax.plot(ec, er, "s", color="tab:purple", markersize=11, zorder=4, label="end")
        unit = "m" if lp.objective == "tour" else "s"
        ax.set_title(f"{smap.name}: {lp.objective} by {lp.solver} — {lp.value:.1f} {unit}, "
                     f"bound {lp.lower_bound:.1f} {unit}, gap {lp.gap * 100:.2f} %", fontsize=9)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
        fig.tight_layout()
        atomic.write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    finally:
        plt.close(fig)
