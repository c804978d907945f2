"""A fleet plan made by hand (no planner): two loop slots and a spare over tests/data/fleet/yard-fleet-10x10.yaml.

Used by the fleet-mission, file, view and upload tests so that they do not depend on the planner.
Slot 1 loops over gate and shed, slot 2 over silo and tank; each slot vehicle flies three laps,
the spare (sysid 3) relieves slot 1 where its vehicle left it and flies two laps and a half.
"""

from __future__ import annotations

from pathlib import Path

MAP = Path(__file__).resolve().parent / "data" / "fleet" / "yard-fleet-10x10.yaml"
SPEED_M_S = 5.0
HOLD_S = 5.0


def ring(cells):
    """A closed loop from cells a king move apart."""
    return (*cells, cells[0])


def hand_plan(smap=None, *, laps=3, spare_laps=2, wait_s=10.0, layer_m=None, endurance_s=None):
    """(map, FleetPlan) with sortie times computed on the planner's clock (fleet_missions.loop_time_s)."""
    from dataclasses import replace

    from mavsurv.mission.fleet_missions import _arc_s, _paths, loop_time_s
    from mavsurv.planning.fleet.records import DroneLoop, FleetPlan, Sortie
    from mavsurv.planning.patrol.graph import move_length_m
    from mavsurv.survey.fleet_spec import CLIMB_M_S
    from mavsurv.survey.survey_map import SurveyMap

    smap = smap or SurveyMap.from_yaml(MAP)
    spec = smap.fleet
    if layer_m is not None or endurance_s is not None:
        spec = replace(spec, layer_m=spec.layer_m if layer_m is None else layer_m,
                       endurance_s=spec.endurance_s if endurance_s is None else endurance_s)
    base = spec.base
    loops = (
        ring(((2, 2), (2, 3), (2, 4), (2, 5), (3, 5), (3, 4), (3, 3), (3, 2))),
        ring(((7, 2), (7, 3), (7, 4), (7, 5), (7, 6), (7, 7), (8, 7), (8, 6), (8, 5), (8, 4), (8, 3), (8, 2))),
    )
    targets = (("gate", "shed"), ("silo", "tank"))
    drones = []
    for k, (lp, tg) in enumerate(zip(loops, targets, strict=True), start=1):
        length = sum(move_length_m(a, b, smap.grid.cell_size_m) for a, b in zip(lp, lp[1:]))
        drones.append(DroneLoop(slot=k, sysid=k, loop=lp, loop_length_m=length,
                                loop_time_s=loop_time_s(lp, smap, SPEED_M_S, HOLD_S), targets=tg))
    work = replace(smap, start=base)
    targets_set = frozenset(smap.target_cells)

    def legs(lp, ji, li):
        up, down = _paths(work, base, lp[ji], lp[li], HOLD_S * SPEED_M_S)
        t_up = sum(HOLD_S * (a in targets_set) + move_length_m(a, b, 20) / SPEED_M_S for a, b in zip(up, up[1:]))
        t_dn = sum(HOLD_S * (a in targets_set) + move_length_m(a, b, 20) / SPEED_M_S for a, b in zip(down, down[1:]))
        return t_up, t_dn

    sorties = []
    leave1 = 0.0
    for d in drones:
        alt = spec.altitude_m(d.sysid, smap.altitude_m)
        t_up, t_dn = legs(d.loop, 0, 0)
        join = alt / CLIMB_M_S + t_up + wait_s
        leave = join + laps * d.loop_time_s
        land = leave + t_dn + alt / 1.0
        sorties.append(Sortie(sysid=d.sysid, slot=d.slot, role="primary", takeoff_s=0.0, join_s=join,
                              leave_s=leave, land_s=land, join_index=0, leave_index=0))
        if d.slot == 1:
            leave1 = leave
    d1 = drones[0]
    alt3 = spec.altitude_m(3, smap.altitude_m)
    t_up, t_dn = legs(d1.loop, 0, 4)
    join3 = leave1
    takeoff3 = join3 - alt3 / CLIMB_M_S - t_up
    leave3 = join3 + spare_laps * d1.loop_time_s + _arc_s(d1.loop, 0, 4, work, SPEED_M_S, HOLD_S)
    land3 = leave3 + t_dn + alt3 / 1.0
    sorties.append(Sortie(sysid=3, slot=1, role="spare", takeoff_s=takeoff3, join_s=join3, leave_s=leave3,
                          land_s=land3, join_index=0, leave_index=4))
    worst = max(d.loop_time_s for d in drones)
    plan = FleetPlan(map_name=smap.name, objective="tour", spec=spec, base=base, drones=tuple(drones),
                     sorties=tuple(sorties), schedule_period_s=land3 + spec.swap_s,
                     time_lags_s={t: d.loop_time_s for d in drones for t in d.targets},
                     worst_weighted_time_lag_s=worst, lower_bound=worst / 2, bound_source="hand-made (test)",
                     solver="hand", speed_m_s=SPEED_M_S, hold_s=HOLD_S)
    return smap, plan
