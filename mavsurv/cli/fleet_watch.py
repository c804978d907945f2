"""``mavsurv watch --fleet FLEET_JSON --replan-on-loss``: re-plan a real fleet when a vehicle's HEARTBEAT stops.

Thin: :class:`~mavsurv.flight.fleet_replan.LossReplanner` watches the link; on a loss the fleet is
re-planned with one vehicle fewer (the fast ``split`` path) over the map embedded in fleet.json,
and each remaining vehicle gets its first sortie of the new plan uploaded and verified
(:func:`~mavsurv.flight.fleet_replan.upload_replanned`).  One line per event on stdout; errors
as ``mavsurv: error:`` lines.  Stops with Ctrl-C, or after ``--max-replans`` re-plans.
"""

from __future__ import annotations

import queue
from typing import Any

import click


def watch_fleet(fleet_json: str, addr: Any, *, timeout_s: float, max_replans: int | None, quiet: bool) -> None:
    """Watch, re-plan and upload until Ctrl-C or ``max_replans`` re-plans (see the module text)."""
    from mavsurv.errors import InputError
    from mavsurv.flight.fleet_replan import LossReplanner, ReplanResult, replanner, upload_replanned
    from mavsurv.link.address import resolve
    from mavsurv.mission.fleet_files import read_fleet_file

    ff = read_fleet_file(fleet_json)
    if ff.survey_map is None:
        raise InputError(f"--fleet {fleet_json}: it embeds no map (use the fleet.json of plan --out DIR)")
    smap, plan = ff.survey_map, ff.plan
    events: queue.Queue[ReplanResult] = queue.Queue()
    replan = replanner(smap, speed_m_s=plan.speed_m_s, hold_s=plan.hold_s)
    addr = resolve(addr)
    if addr.kind != "udp":
        raise click.UsageError("--replan-on-loss uploads the new missions over --udp HOST:PORT (the fleet's link)")
    where = f"[{addr.host}]:{addr.port}" if ":" in addr.host else f"{addr.host}:{addr.port}"
    done = 0
    if not quiet:
        click.echo(f"mavsurv: watching vehicles {', '.join(map(str, plan.spec.sysids()))} at {where}; a vehicle "
                   f"silent for {timeout_s:g} s re-plans the fleet", err=True)
    with LossReplanner(addr, plan, replan, events.put, timeout_s=timeout_s) as lr:
        try:
            while max_replans is None or done < max_replans:
                try:
                    res = events.get(timeout=0.5)
                except queue.Empty:
                    for err in lr.errors:
                        click.echo(f"mavsurv: error: {err}", err=True)
                    lr.errors.clear()
                    continue
                done += 1
                click.echo(f"vehicle {res.lost} lost (no HEARTBEAT for {res.silent_s:.1f} s); re-planned "
                           f"{res.plan.spec.drones} drones + {res.plan.spec.spares} spares in {res.wall_s:.2f} s "
                           f"({res.plan.solver}): worst weighted time lag {res.plan.worst_weighted_time_lag_s:.1f} s")
                for sysid, failure in upload_replanned(res, smap, lambda _s: where).items():
                    if failure is None:
                        click.echo(f"  vehicle {sysid}: new mission uploaded and verified")
                    else:
                        click.echo(f"mavsurv: error: vehicle {sysid}: {failure}", err=True)
        except KeyboardInterrupt:
            click.echo("mavsurv: stopped", err=True)
