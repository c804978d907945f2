"""The real fleet's schedule from the CLI: ``upload --fleet DIR`` (its schedule) and ``watch --fleet --replan-on-loss``.

Thin: both call :func:`mavsurv.flight.fleet_live.fly_live_fleet` (the scheduler the emulated flight
uses, on wall time), with :func:`mavsurv.link.fleet_upload.upload_checked` as each vehicle's upload.
``upload --fleet`` flies the missions of DIR's files; ``watch`` flies nothing until a vehicle's
HEARTBEAT stops for ``--heartbeat-timeout-s``: then the fleet is re-planned with one vehicle fewer
(the fast ``split`` path, :func:`~mavsurv.flight.fleet_replan.replanner`) over the map embedded in
fleet.json, the vehicles in the air get their new sortie's mission in flight and the grounded ones
follow the new schedule for ``--hours``.  One line per event on stdout; per-vehicle failures as
``mavsurv: error: sysid K (...)`` lines and the exit status 10 + vehicles failed
(:mod:`mavsurv.cli.fleet_upload`).  Stops with Ctrl-C (exit 130 unless a vehicle failed).
"""

from __future__ import annotations

from typing import Any

import click


def watch_fleet(fleet_json: str, addr: Any, *, timeout_s: float, max_replans: int | None, quiet: bool,
                hours: float | None = None, time_scale: float = 1.0) -> None:
    """``watch --fleet FLEET_JSON --replan-on-loss`` (see the module text)."""
    from mavsurv.cli.fleet_upload import _live, _where
    from mavsurv.errors import InputError
    from mavsurv.link.address import resolve
    from mavsurv.mission.fleet_files import read_fleet_file
    from mavsurv.mission.fleet_missions import fleet_missions
    from mavsurv.mission.preflight import Limits

    ff = read_fleet_file(fleet_json)
    if ff.survey_map is None:
        raise InputError(f"--fleet {fleet_json}: it embeds no map (use the fleet.json of plan --out DIR)")
    addr = resolve(addr)
    if addr.kind != "udp":
        raise click.UsageError("--replan-on-loss uploads the new missions over --udp HOST:PORT (the fleet's link)")
    if not quiet:
        click.echo(f"mavsurv: watching vehicles {', '.join(map(str, ff.plan.spec.sysids()))} at {_where(addr)}; "
                   f"a vehicle silent for {timeout_s:g} s re-plans the fleet", err=True)
    _live(ff, [addr], fleet_missions(ff.plan, ff.survey_map), hours=hours, time_scale=time_scale,
          start_partial=True, limits=Limits(), force=False, fence=False, timeout_s=timeout_s, retries=3,
          replan_on_loss=True, heartbeat_timeout_s=timeout_s, watch_only=True, max_replans=max_replans)
