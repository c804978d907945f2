"""What the plan view draws for a ``fleet.json``: the map, each slot's loop in its own colour, the schedule.

Every move of slot ``k``'s loop is one ``leg`` element with ``data-slot="k"`` and the slot's colour
(:func:`mavsurv.mission.fleet_plot.slot_colour`, the colours of ``route.png``); targets carry the
fleet-wide planned time lag; the base and each vehicle's pad are points of kind ``base``; the
geofence is the first sortie mission's (every sortie has the same).  The schedule (one row per sortie,
``data-kind="sortie"`` with ``data-sysid``, ``data-slot``, ``data-role``) is listed beside the map.
"""

from __future__ import annotations

from pathlib import Path

from mavsurv.errors import InputError
from mavsurv.mission import formats
from mavsurv.mission.fleet_files import FleetFile, read_fleet_file
from mavsurv.mission.fleet_plot import slot_colour
from mavsurv.view.scene import Scene, Shape, map_shapes, mission_shapes


def load_fleet_scene(path: str | Path) -> Scene:
    """The scene of a ``fleet.json`` written by ``plan --out`` (which embeds the map).

    Raises:
        InputError: a malformed file, or one without its map (``plan --json`` output).
    """
    ff = read_fleet_file(path)
    return scene_from_fleet(ff)


def scene_from_fleet(ff: FleetFile) -> Scene:
    """Map, coloured loops, base, fence and schedule of a fleet file."""
    plan, smap = ff.plan, ff.survey_map
    if smap is None:
        raise InputError(f"{ff.path}: no map embedded (a plan --json document?); view the fleet.json "
                         "that plan --out DIR writes")
    g = smap.grid
    shapes = map_shapes(smap, dict(plan.time_lags_s))
    for d in plan.drones:
        colour = slot_colour(d.slot)
        for i, (a, b) in enumerate(zip(d.loop, d.loop[1:], strict=False)):
            shapes.append(Shape(kind="leg", geometry="polyline", name=f"slot {d.slot} leg {i + 1}",
                                points=(g.cell_to_latlon(a), g.cell_to_latlon(b)), colour=colour,
                                data={"data-slot": str(d.slot)},
                                info={"slot": str(d.slot), "from": f"[{a[0]},{a[1]}]", "to": f"[{b[0]},{b[1]}]",
                                      "part": "loop"}))
    role = "the fleet's base; each vehicle takes off and lands at its pad" if plan.pads else \
        "take-off and landing of every sortie"
    shapes.append(Shape(kind="base", geometry="point", name="base", points=(g.cell_to_latlon(plan.base),),
                        info={"cell": f"[{plan.base[0]},{plan.base[1]}]", "role": role}))
    for sid in plan.spec.sysids() if plan.pads else ():  # each vehicle's pad (planning/fleet/pads.py)
        c = plan.pad_of(sid)
        shapes.append(Shape(kind="base", geometry="point", name=f"pad {sid}", points=(g.cell_to_latlon(c),),
                            info={"cell": f"[{c[0]},{c[1]}]", "role": f"take-off and landing of vehicle {sid}"}))
    if ff.missions:
        first = ff.mission_path(int(ff.missions[0]["sortie"]))
        if first.exists():
            fence = [s for s in mission_shapes(formats.read(first), legs=False) if s.kind == "fence"]
            shapes += fence
    rows = []
    names = {int(m["sortie"]): str(m["name"]) for m in ff.missions if isinstance(m.get("sortie"), int)}
    order = sorted(range(len(plan.sorties)), key=lambda i: (plan.sorties[i].takeoff_s, i))
    for i in order:
        s = plan.sorties[i]
        loop = plan.drones[s.slot - 1].loop
        n = len(loop) - 1
        j, lv = loop[s.join_index % n], loop[s.leave_index % n]
        rows.append({"sysid": str(s.sysid), "slot": str(s.slot), "role": s.role, "mission": names.get(i, ""),
                     "take-off": f"{s.takeoff_s:.1f} s", "join": f"{s.join_s:.1f} s at [{j[0]},{j[1]}]",
                     "leave": f"{s.leave_s:.1f} s at [{lv[0]},{lv[1]}]", "land": f"{s.land_s:.1f} s",
                     "colour": slot_colour(s.slot)})
    spares = f" + {plan.spec.spares} spare" + ("s" if plan.spec.spares != 1 else "") if plan.spec.spares else ""
    title = (f"{plan.map_name}: {plan.spec.drones} drones{spares} ({plan.solver}), worst weighted time lag "
             f"{plan.worst_weighted_time_lag_s:.1f} s")
    return Scene(title=title, shapes=tuple(shapes), schedule=tuple(rows))
