"""A preview of a built site (``mavsurv site build --png``): the grid over the real shapes.

Drawn in the grid's own frame (metres along the columns and the rows, cell ``(r, c)``
centred on ``(c·size, r·size)``, as the cell rule judges it,
:func:`~mavsurv.survey.site_cells.to_grid_frame`): every cell's square, the no-fly cells
filled grey, the area's outline (its holes dashed), the zones in red (polygons with
their holes open, circles as circles), the start and the targets labelled with their
names and weights.  An 800 × 800 px PNG (8 in at 100 dpi).  matplotlib is imported
inside :func:`render_site_png` with the Agg backend and a bare ``Figure`` (no pyplot state).
"""

from __future__ import annotations

import io
import textwrap
from typing import Any

from mavsurv.survey.site_cells import to_grid_frame
from mavsurv.survey.survey_map import SurveyMap

SIZE_IN = 8.0
DPI = 100
"""The picture is SIZE_IN × DPI pixels square."""


def _path(poly: Any) -> Any:
    """A matplotlib Path of a shapely polygon with its holes (even-odd: the holes stay open)."""
    from matplotlib.path import Path

    rings = [poly.exterior, *poly.interiors]
    return Path.make_compound_path(*(Path(list(r.coords), closed=True) for r in rings))


def render_site_png(smap: SurveyMap, *, title: str | None = None) -> bytes:
    """The grid of ``smap`` over its area, zones and targets, as PNG bytes."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.collections import PatchCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, PathPatch, Rectangle

    g = smap.grid
    cs = g.cell_size_m
    fig = Figure(figsize=(SIZE_IN, SIZE_IN), dpi=DPI)
    ax = fig.add_subplot(1, 1, 1)
    free = [Rectangle(((c - 0.5) * cs, (r - 0.5) * cs), cs, cs) for r, c in g.cells() if (r, c) not in smap.no_fly]
    blocked = [Rectangle(((c - 0.5) * cs, (r - 0.5) * cs), cs, cs) for r, c in sorted(smap.no_fly)]
    ax.add_collection(PatchCollection(free, facecolor="none", edgecolor="0.75", linewidth=0.5))
    ax.add_collection(PatchCollection(blocked, facecolor="0.55", edgecolor="0.75", linewidth=0.5, alpha=0.8))
    shapes = smap.shapes
    if shapes is not None:
        area = to_grid_frame(shapes.area_lonlat(), g)
        ax.plot(*area.exterior.xy, color="black", lw=1.6)
        for hole in area.interiors:
            ax.plot(*hole.xy, color="black", lw=1.2, ls="--")
        for z in shapes.zones:
            shape = to_grid_frame(z.lonlat(), g)
            if z.circle is not None:
                ax.add_patch(Circle((shape.x, shape.y), z.circle[2], facecolor="tab:red", alpha=0.35,
                                    edgecolor="tab:red", lw=1.2))
                where = (shape.x, shape.y)
            else:
                ax.add_patch(PathPatch(_path(shape), facecolor="tab:red", alpha=0.35, edgecolor="tab:red", lw=1.2))
                where = (shape.centroid.x, shape.centroid.y)
            ax.annotate(textwrap.fill(z.name, 22), where, fontsize=7, color="darkred", ha="center")
    sr, sc = smap.start
    ax.plot(sc * cs, sr * cs, marker="H", ms=10, color="black", ls="none")
    ax.annotate("start", (sc * cs, sr * cs), textcoords="offset points", xytext=(6, -10), fontsize=7)
    for t in smap.targets:
        r, c = t.cell
        ax.plot(c * cs, r * cs, marker="*", ms=11, color="tab:orange", markeredgecolor="black", ls="none")
        label = t.name if t.weight == 1.0 else f"{t.name} ({t.weight:g})"
        ax.annotate(label, (c * cs, r * cs), textcoords="offset points", xytext=(5, 4), fontsize=7)
    ax.set_xlim(-cs, g.cols * cs)
    ax.set_ylim(-cs, g.rows * cs)
    ax.set_aspect("equal")
    n = g.rows * g.cols
    ax.set_title(title or f"{smap.name}: {g.rows} x {g.cols} cells of {cs:g} m, rotation {g.rotation_deg:g} deg; "
                 f"{n - len(smap.no_fly)} flyable, {len(smap.no_fly)} no-fly (grey)", fontsize=9)
    ax.set_xlabel("along the columns [m]")
    ax.set_ylabel("along the rows [m]")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
