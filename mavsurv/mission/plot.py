"""PNG picture of a mission: flight path, numbered waypoints, geofence (for ``mavsurv show --png``).

matplotlib is imported inside :func:`render_png` with the non-interactive Agg
backend, so importing this module costs nothing and needs no display.
"""

from __future__ import annotations

import io
import math
import os

from mavsurv.atomic import write_bytes
from mavsurv.mission.formats._geo import fence_shapes, flight_path, waypoint_items
from mavsurv.mission.items import MavCmd, Mission


def render_png(mission: Mission, *, title: str | None = None, dpi: int = 120) -> bytes:
    """The mission drawn on a local lon/lat plot, as PNG bytes."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure  # a bare Figure: no pyplot state, thread-safe enough

    fig = Figure(figsize=(7.0, 7.0), dpi=dpi)
    ax = fig.add_subplot(1, 1, 1)
    for kind, inclusion, group in fence_shapes(mission):
        if kind == "polygon":
            xs = [g.lon_deg for g in group] + [group[0].lon_deg]
            ys = [g.lat_deg for g in group] + [group[0].lat_deg]
            if inclusion:
                ax.plot(xs, ys, color="tab:green", lw=1.5, ls="--", label="_inclusion")
            else:
                ax.fill(xs, ys, color="tab:red", alpha=0.35, lw=1.0, label="_exclusion")
    path = flight_path(mission)
    ax.plot([p.lon_deg for p in path], [p.lat_deg for p in path], color="tab:blue", lw=1.5, marker=".", ms=4)
    for it in waypoint_items(mission):
        hold = it.command == MavCmd.NAV_WAYPOINT and it.param1 > 0
        ax.plot(it.lon_deg, it.lat_deg, marker="*" if hold else "o", ms=12 if hold else 4,
                color="tab:orange" if hold else "tab:blue")
        ax.annotate(str(it.seq), (it.lon_deg, it.lat_deg), textcoords="offset points", xytext=(4, 4), fontsize=7)
    by_seq = {it.seq: it for it in mission.items}
    for j in (it for it in mission.items if it.command == MavCmd.DO_JUMP):
        before = [it for it in waypoint_items(mission) if it.seq < j.seq]
        target = next((it for it in waypoint_items(mission) if it.seq >= j.param1), None)
        if before and target is not None and int(j.param1) in by_seq:
            a = before[-1]
            ax.annotate("", xy=(target.lon_deg, target.lat_deg), xytext=(a.lon_deg, a.lat_deg),
                        arrowprops={"arrowstyle": "->", "ls": "--", "color": "tab:purple"})
    ax.plot(mission.home_lon_deg, mission.home_lat_deg, marker="H", ms=10, color="black")
    jumps = [it for it in mission.items if it.command == MavCmd.DO_JUMP]
    note = ", ".join(f"DO_JUMP -> {int(j.param1)} x{int(j.param2)}" for j in jumps)
    default_title = f"{mission.name} ({mission.autopilot}, {len(mission.items)} items)"
    ax.set_title(title or default_title + (f"; {note}" if note else ""),
                 fontsize=9)
    ax.set_xlabel("longitude [deg]")
    ax.set_ylabel("latitude [deg]")
    # Equal metres on both axes: a degree of longitude is cos(lat) of a degree of latitude.
    ax.set_aspect(1.0 / max(math.cos(math.radians(mission.home_lat_deg)), 1e-6))
    ax.ticklabel_format(useOffset=False)
    ax.grid(True, lw=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def write_png(path: str | os.PathLike[str], mission: Mission, *, title: str | None = None) -> None:
    """Render ``mission`` and write the PNG to ``path`` atomically."""
    write_bytes(path, render_png(mission, title=title))
