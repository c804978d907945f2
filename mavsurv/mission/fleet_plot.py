"""``route.png`` of a fleet plan: every slot's loop in its own colour, the sorties' legs, targets and base.

matplotlib is imported inside :func:`render_fleet_png` (Agg, a bare Figure), so importing this costs nothing.
The colours are :data:`SLOT_COLOURS` (slot ``k`` has ``slot_colour(k)``), shared with the HTML view.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mavsurv.mission.fleet_missions import SortieMission
    from mavsurv.planning.fleet.records import FleetPlan
    from mavsurv.survey.survey_map import SurveyMap

#: One colour per slot (matplotlib's tab10 without its orange, kept for targets, and grey): hex, for PNG and HTML.
SLOT_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")


def slot_colour(slot: int) -> str:
    """The colour of loop slot ``slot`` (1-based); beyond 8 slots the colours repeat (drawn dashed)."""
    return SLOT_COLOURS[(slot - 1) % len(SLOT_COLOURS)]


def render_fleet_png(plan: FleetPlan, survey_map: SurveyMap, missions: Sequence[SortieMission] = (),
                     *, dpi: int = 110) -> bytes:
    """The fleet plan on the grid (column east, row north), as PNG bytes.

    Each slot's loop is a solid line of its colour with arrows; each sortie's take-off and return legs
    (from ``missions``' routes) are thin dashed lines of the same colour; targets are stars, the base a circle.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from mavsurv.mission.fleet_missions import sortie_route

    g = survey_map.grid
    size = max(5.0, min(11.0, 0.12 * max(g.rows, g.cols) + 5))
    fig = Figure(figsize=(size * g.cols / max(g.rows, g.cols) + 2.5, size), dpi=dpi)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_xlim(-0.5, g.cols - 0.5)
    ax.set_ylim(-0.5, g.rows - 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("column (east)")
    ax.set_ylabel("row (north)")
    for r, c in survey_map.no_fly:
        ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, color="0.35", zorder=1))
    if survey_map.no_fly:
        ax.plot([], [], "s", color="0.35", label="no-fly")
    for m in missions:
        route = sortie_route(plan, survey_map, m.sortie).route
        colour = slot_colour(m.sortie.slot)
        cells = route.cells
        ax.plot([c for _, c in cells], [r for r, _ in cells], ls=(0, (2, 2)), color=colour, lw=0.9, alpha=0.8,
                zorder=2)
    for d in plan.drones:
        colour = slot_colour(d.slot)
        xs, ys = [c for _, c in d.loop], [r for r, _ in d.loop]
        style = "-" if d.slot <= len(SLOT_COLOURS) else "--"
        ax.plot(xs, ys, style, color=colour, lw=2.2, zorder=3,
                label=f"slot {d.slot}: {d.loop_time_s:.0f} s/lap, {len(d.targets)} targets")
        step = max(1, len(d.loop) // 30)
        for i in range(0, len(d.loop) - 1, step):
            ax.annotate("", xy=(xs[i + 1], ys[i + 1]), xytext=(xs[i], ys[i]),
                        arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.2}, zorder=3)
    for t in survey_map.targets:
        r, c = t.cell
        ax.plot(c, r, "*", markersize=13, color="tab:orange", zorder=4)
        lag = plan.time_lags_s.get(t.name)
        label = t.name + (f" {lag:.0f} s" if lag is not None else "") + (f" (w={t.weight:g})" if t.weight != 1 else "")
        ax.annotate(label, (c, r), textcoords="offset points", xytext=(6, 6), fontsize=8, zorder=5)
    ax.plot([], [], "*", color="tab:orange", markersize=10, label="target (planned time lag)")
    br, bc = plan.base
    ax.plot(bc, br, "o", color="black", markersize=10, zorder=4, label="base")
    if missions:
        ax.plot([], [], ls=(0, (2, 2)), color="0.3", lw=0.9, label="sortie legs")
    spares = f" + {plan.spec.spares} spare" + ("s" if plan.spec.spares != 1 else "") if plan.spec.spares else ""
    ax.set_title(f"{plan.map_name}: {plan.spec.drones} drones{spares} by {plan.solver}: worst weighted lag "
                 f"{plan.worst_weighted_time_lag_s:.1f} s, bound {plan.lower_bound:.1f} s", fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
