"""``mavsurv plan`` for a fleet: the ``--drones/--endurance-s`` overrides, the text report and ``--json``.

The planning is :func:`mavsurv.planning.fleet.plan.plan_fleet`; this module only picks the
fleet (the map's ``fleet:`` block, the command line's overrides), prints the plan and, with
``--out``, writes ``fleet.json`` (the per-drone mission files are ``fleet_missions``' job).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

from mavsurv.cli.common import Progress, echo_json, plural
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.survey_map import SurveyMap


def fleet_spec(smap: SurveyMap, drones: int | None, endurance_s: float | None) -> FleetSpec | None:
    """The fleet to plan: the map's block with the overrides, a new fleet from them, or None (one drone)."""
    if drones is None and endurance_s is None:
        return smap.fleet
    if smap.objective == "route":
        flag = "--drones" if drones is not None else "--endurance-s"
        raise click.UsageError(f"{flag} plans a fleet, which patrols a loop: map {smap.name} has objective route "
                               "(a fleet needs tour or patrol)")
    try:
        if smap.fleet is not None:
            return smap.fleet.with_overrides(drones=drones, endurance_s=endurance_s)
        if drones is None or endurance_s is None:
            missing = "--endurance-s" if endurance_s is None else "--drones"
            raise click.UsageError(f"map {smap.name} has no fleet: block, so a fleet needs both --drones and "
                                   f"--endurance-s ({missing} missing)")
        return FleetSpec(drones=drones, endurance_s=endurance_s)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None


def relief_line(plan: Any) -> str:
    """One line on the relief schedule: the handover cycle, the sorties, the waits."""
    spec = plan.spec
    cycle = plan.stats["handover_cycle_s"]
    pauses = [cycle - laps * d.loop_time_s for laps, d in zip(plan.stats["laps"], plan.drones, strict=True)]
    longest = max(s.duration_s for s in plan.sorties)
    who = (f"{plural(spec.spares, 'spare')} take{'s' if spec.spares == 1 else ''} over at the handovers" if spec.spares
           else "no spares: each loop waits while its drone returns, swaps and flies out")
    wait = max(pauses)
    return (f"relief: {who}; a handover every {cycle:.1f} s per drone, {plural(len(plan.sorties), 'sortie')} per "
            f"{plan.schedule_period_s:.1f} s period, longest sortie {longest:.1f} s of {spec.endurance_s:g} s; "
            f"longest wait at a handover {wait:.1f} s")


def fleet_lines(plan: Any, seed: int) -> list[str]:
    """The text report of ``mavsurv plan`` for a fleet."""
    spec = plan.spec
    spares = f" + {plural(spec.spares, 'spare')}" if spec.spares else ""
    lines = [f"{plan.map_name}: fleet of {plural(spec.drones, 'drone')}{spares} (endurance {spec.endurance_s:g} s, "
             f"swap {spec.swap_s:g} s, base [{plan.base[0]},{plan.base[1]}]), objective {plan.objective}, seed {seed}"]
    for d in plan.drones:
        lines.append(f"drone {d.slot} (sysid {d.sysid}): loop {d.loop_length_m:.1f} m, {d.loop_time_s:.1f} s at "
                     f"{plan.speed_m_s:g} m/s with {plan.hold_s:g} s holds: {', '.join(d.targets)}")
    lines.append(relief_line(plan))
    lines.append("time lags: " + ", ".join(f"{k} {v:.1f} s" for k, v in plan.time_lags_s.items()))
    gap = plan.gap
    lines.append(f"worst weighted time lag {plan.worst_weighted_time_lag_s:.2f} s by {plan.solver}")
    lines.append(f"lower bound {plan.lower_bound:.2f} s ({plan.bound_source})  gap "
                 + (f"{gap * 100:.2f} % (at most this far above the optimum)" if math.isfinite(gap) else "unbounded"))
    solvers = plan.stats.get("solvers", {})
    lines.append("solvers in this run: " + ", ".join(
        f"{name} {v['value_s']:.2f} s" if v["value_s"] is not None else f"{name} none" for name, v in solvers.items()))
    return lines


def plan_fleet_cmd(smap: SurveyMap, spec: FleetSpec, method: str, seed: int, out_dir: str | None, options: Any,
                   as_json: bool, quiet: bool) -> None:
    """``plan`` with a fleet: plan, then print (text or JSON) and write ``fleet.json`` with ``--out``."""
    from mavsurv.planning.fleet.plan import fleet_costs, plan_fleet

    if method != "improved":
        raise click.UsageError(f"--method {method} is not for a fleet: a fleet is planned by improved (every "
                               "solver, the best kept)")
    costs = fleet_costs(smap, spec, options.speed_m_s, options.hold_s)  # refused before the search starts
    with Progress(f"planning a fleet of {spec.drones}", 1, quiet or as_json) as bar:
        plan = plan_fleet(smap, spec, seed=seed, speed_m_s=options.speed_m_s, hold_s=options.hold_s,
                          progress=None if bar.quiet else bar, costs=costs)
    written: list[Path] = []
    if out_dir is not None:  # every sortie's mission in every format, fleet.json, route.png (fleet-out's)
        from mavsurv.mission.fleet_files import write_fleet_outputs

        written = write_fleet_outputs(plan, smap, out_dir, options=options,
                                      note=lambda m: click.echo(f"mavsurv: note: {m}", err=True))
    if as_json:
        doc = plan.to_dict()
        doc["map_name"] = smap.name
        doc["files"] = [str(p) for p in written]
        echo_json(doc)
        return
    for line in fleet_lines(plan, seed):
        click.echo(line)
    for p in written:
        click.echo(f"wrote {p}")
