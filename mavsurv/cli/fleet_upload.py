"""``mavsurv upload --fleet DIR``: its options, and the thin call into the fleet's schedule runner.

By default the whole relief schedule runs, for ``--hours`` (default
:data:`DEFAULT_HOURS`) of schedule time (wall time x ``--time-scale``):
:func:`mavsurv.flight.fleet_live.fly_live_fleet` uploads and verifies each vehicle's first sortie
(from DIR's mission files), starts each at its take-off time, and then, for every later sortie,
waits for its vehicle to be on the ground and disarmed, uploads and verifies that sortie's mission
and starts it on time (held while the base is not clear); the command ends when the last sorties
have landed.  ``--first-sorties-only`` (or ``--no-start``) is the one-shot path
(:func:`mavsurv.link.fleet_upload.upload_fleet`): the first sorties uploaded and verified, started
at their take-off offsets (not with ``--no-start``), then the command exits.

Output: one line per event on stdout (``vehicle K: NAME period P uploaded and verified (N items) at T s``,
``vehicle K took off at T s for NAME period P, planned T0 s``, ``vehicle K landed at T s, battery P %``),
then one summary line per vehicle that did not fail; one ``mavsurv: error: sysid K (...): ...`` line per vehicle that
failed on stderr, then one summary line.  Exit status:

* 0: every vehicle flew its schedule (``--first-sorties-only``: holds its mission and was started);
* 2: bad input before any vehicle was contacted (a broken fleet.json, a missing mission file,
  a wrong number of ``--udp`` addresses);
* ``10 + N``: N vehicles failed (11: one failed, 12: two, ...); the others flew on.
  :data:`FAILED_BASE` is the 10;
* 130: stopped by Ctrl-C with no vehicle failed (the summary says how far each got).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from mavsurv.cli.common import FiniteFloat, signing_key_from_context

#: Exit status of a fleet upload in which N vehicles failed: FAILED_BASE + N.
FAILED_BASE = 10
#: ``upload --fleet``'s default ``--hours``: a working shift of relief.  Defined here, not in the
#: flight layer, so that building the CLI imports no planner (tests/cli/test_plan_imports.py).
DEFAULT_HOURS = 8.0
#: Exit status of a fleet run stopped by Ctrl-C (no vehicle failed).
STOPPED = 130
_SCHEDULE_FLAGS = ("hours", "first_sorties_only", "replan_on_loss", "heartbeat_timeout_s")


def fleet_upload_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``upload``'s ``--fleet`` options (the schedule's)."""
    for opt in reversed((
        click.option("--no-start", is_flag=True, help="With --fleet: upload and verify the first sorties only, "
                                                      "start nothing."),
        click.option("--start-partial", is_flag=True,
                     help="With --fleet: start the vehicles that hold their mission even when others failed."),
        click.option("--time-scale", default=1.0, show_default=True, type=FiniteFloat(0.1, 1000),
                     help="With --fleet: schedule seconds per wall second (an emulator at --speedup)."),
        click.option("--hours", "hours", default=None, type=FiniteFloat(0.001, 1000),
                     help=f"With --fleet: run the relief schedule this long (default {DEFAULT_HOURS:g} h of "
                          "schedule time), then wait for the last sorties to land."),
        click.option("--first-sorties-only", is_flag=True,
                     help="With --fleet: upload, verify and start each vehicle's first sortie, then exit (the "
                          "relief sorties after a battery swap are not flown)."),
        click.option("--replan-on-loss", "replan_on_loss", is_flag=True,
                     help="With --fleet: a vehicle without HEARTBEAT for --heartbeat-timeout-s re-plans the fleet "
                          "without it; the others get and start the new missions (docs/fleet.md)."),
        click.option("--heartbeat-timeout-s", "heartbeat_timeout_s", default=None, type=FiniteFloat(0.5, 3600),
                     help="With --replan-on-loss: the silence that counts as a lost vehicle (default 5)."),
    )):
        fn = opt(fn)
    return fn


def refuse_fleet_only(no_start: bool, start_partial: bool, time_scale: float, flags: dict[str, Any]) -> None:
    """Without ``--fleet``: refuse its options (and take the schedule's out of ``flags``)."""
    sched = {k: flags.pop(k, None) for k in _SCHEDULE_FLAGS}
    if no_start or start_partial or time_scale != 1.0 or any(v not in (None, False) for v in sched.values()):
        raise click.UsageError("--no-start, --start-partial, --time-scale, --hours, --first-sorties-only and "
                               "--replan-on-loss go with --fleet")


def _echo_results(vehicles: list[Any], failed: list[Any]) -> None:
    for r in vehicles:
        if not r.failed:
            click.echo(r.line())
    for r in failed:
        click.echo(f"mavsurv: error: {r.line()}", err=True)
    if failed:
        who = ", ".join(str(getattr(r, "sysid", None) or r.job.sysid) for r in failed)
        click.echo(f"mavsurv: error: {len(failed)} of {len(vehicles)} vehicles failed (sysid {who}); "
                   f"exit {FAILED_BASE + len(failed)} = {FAILED_BASE} + vehicles failed", err=True)
        click.get_current_context().exit(FAILED_BASE + len(failed))


def _where(addr: Any) -> str:
    return f"[{addr.host}]:{addr.port}" if ":" in addr.host else f"{addr.host}:{addr.port}"


def _live(ff: Any, addresses: list[Any], missions: Any, *, hours: float | None, time_scale: float,
          start_partial: bool, limits: Any, force: bool, fence: bool, timeout_s: float, retries: int,
          replan_on_loss: bool, heartbeat_timeout_s: float, watch_only: bool = False,
          max_replans: int | None = None) -> None:
    """Run :func:`~mavsurv.flight.fleet_live.fly_live_fleet`, print its lines, exit with its status."""
    from mavsurv.cli.link_options import link_params
    from mavsurv.flight.fleet_live import fly_live_fleet
    from mavsurv.flight.fleet_replan import replanner
    from mavsurv.flight.fleet_vehicle import VehicleWorker
    from mavsurv.link.fleet_upload import upload_checked

    plan, smap = ff.plan, ff.survey_map
    sysids = sorted({s.sysid for s in plan.sorties} | set(plan.spec.sysids()))
    if len(addresses) not in (1, len(sysids)):
        raise click.UsageError(f"{len(addresses)} addresses for {len(sysids)} vehicles: give one or one each")
    where = {sid: _where(addresses[k if len(addresses) > 1 else 0]) for k, sid in enumerate(sysids)}
    key, params = signing_key_from_context(), link_params(timeout_s, retries)

    def upload(link: Any, mission: Any, in_air: bool) -> Any:
        return upload_checked(link, mission, limits=limits, fence=fence, verify=True, force=force or in_air)[0]

    def connect(sid: int, address: str) -> VehicleWorker:
        return VehicleWorker(sid, address, connect_timeout_s=heartbeat_timeout_s if watch_only else timeout_s,
                             signing_key=key, params=params, upload_fn=upload)

    replan = replanner(smap, speed_m_s=plan.speed_m_s, hold_s=plan.hold_s) if replan_on_loss else None
    res = fly_live_fleet(plan, smap, missions, where, hours=hours or DEFAULT_HOURS, upload_fn=upload,
                         time_scale=time_scale, start_partial=start_partial, connect=connect, replan=replan,
                         heartbeat_timeout_s=heartbeat_timeout_s, max_replans=max_replans, watch_only=watch_only,
                         say=click.echo)
    for rp in res.replans:
        click.echo(f"re-plan: {rp['plan'].spec.drones} drones + {rp['plan'].spec.spares} spares by "
                   f"{rp['plan'].solver} in {rp['wall_s']:.2f} s (wall); new missions uploaded, verified and "
                   f"started or scheduled {rp['switch_wall_s']:.2f} s (wall) after the loss was seen")
    if not res.started:
        bad = ", ".join(str(v.sysid) for v in res.failed)
        click.echo(f"mavsurv: nothing started (sysid {bad} failed; --start-partial starts the others)", err=True)
    if res.stopped:
        click.echo(f"mavsurv: stopped (Ctrl-C) at {res.end_s:.1f} s of the schedule; the vehicles keep what they "
                   "hold", err=True)
    _echo_results(res.vehicles, res.failed)
    if res.stopped:
        click.get_current_context().exit(STOPPED)


def run_fleet_schedule(ff: Any, addresses: list[Any], **kw: Any) -> None:
    """``upload --fleet DIR``: DIR's missions on the schedule (see the module text)."""
    from dataclasses import replace

    from mavsurv.errors import InputError
    from mavsurv.mission import formats
    from mavsurv.mission.fleet_missions import fleet_missions

    if ff.survey_map is None:
        raise InputError(f"{ff.path}: it embeds no map (the schedule needs it; use the fleet.json of plan --out DIR)")
    built = fleet_missions(ff.plan, ff.survey_map)
    missions = [replace(sm, mission=formats.read(ff.mission_path(i))) for i, sm in enumerate(built)]
    kw.pop("quiet", None)
    _live(ff, addresses, missions, **kw)


def fleet_upload(fleet_dir: str, udp: tuple[str, ...], *, start: bool, start_partial: bool, time_scale: float,
                 fence: bool, verify: bool, timeout_s: float, retries: int, ready_timeout_s: float, quiet: bool,
                 pre: dict[str, Any], sched: dict[str, Any]) -> None:
    """Run ``upload --fleet`` and exit with the status of the module text."""
    from mavsurv.cli.check import limits_from_flags
    from mavsurv.cli.link_options import link_params, say
    from mavsurv.link.address import parse_address, resolve
    from mavsurv.link.fleet_upload import fleet_jobs, upload_fleet
    from mavsurv.mission.fleet_files import FLEET_FILE, read_fleet_file

    if not udp:
        raise click.UsageError("--fleet needs --udp HOST:PORT (one for all vehicles, or one per vehicle)")
    one_shot = sched["first_sorties_only"] or not start
    if one_shot and (sched["hours"] is not None or sched["replan_on_loss"]):
        raise click.UsageError("--hours and --replan-on-loss run the schedule: not with --first-sorties-only "
                               "or --no-start")
    if sched["heartbeat_timeout_s"] is not None and not sched["replan_on_loss"]:
        raise click.UsageError("--heartbeat-timeout-s goes with --replan-on-loss")
    if not one_shot and not verify:
        raise click.UsageError("--no-verify goes with --first-sorties-only or --no-start (the schedule starts "
                               "a sortie only on a vehicle whose read-back matched)")
    path = Path(fleet_dir)
    fleet_json = path / FLEET_FILE if path.is_dir() else path
    if not fleet_json.exists():
        raise click.UsageError(f"--fleet {fleet_dir}: no {FLEET_FILE} there (write it with plan --out DIR)")
    addresses = [resolve(parse_address("udp", a)) for a in udp]
    limits = limits_from_flags(pre)
    ff = read_fleet_file(fleet_json)
    jobs = fleet_jobs(ff, addresses)  # every first mission file read before any vehicle is contacted
    if not one_shot:
        run_fleet_schedule(ff, addresses, hours=sched["hours"], time_scale=time_scale, start_partial=start_partial,
                           limits=limits, force=bool(pre.get("force")), fence=fence, timeout_s=timeout_s,
                           retries=retries, replan_on_loss=sched["replan_on_loss"],
                           heartbeat_timeout_s=sched["heartbeat_timeout_s"] or 5.0, quiet=quiet)
        return
    results = upload_fleet(jobs, timeout_s=timeout_s, params=link_params(timeout_s, retries), limits=limits,
                           fence=fence, verify=verify, start=start, start_partial=start_partial,
                           time_scale=time_scale, ready_timeout_s=ready_timeout_s, force=bool(pre.get("force")),
                           signing_key=signing_key_from_context(), status=say(quiet))
    _echo_results(results, [r for r in results if r.failed])


def checked_fleet_upload(fleet_dir: str, mission_file: str | None, grid: str | None, udp: tuple[str, ...],
                         no_start: bool, start_partial: bool, time_scale: float, fence: bool, no_verify: bool,
                         timeout_s: float, retries: int, ready_timeout_s: float, quiet: bool, pre: dict[str, Any],
                         not_with_fleet: dict[str, Any], flags: dict[str, Any]) -> None:
    """``upload --fleet``: refuse what does not go with it, then :func:`mavsurv.cli.fleet_upload.fleet_upload`."""
    from mavsurv.cli.files import _given_builder_flags

    sched = {k: flags.pop(k, None) for k in _SCHEDULE_FLAGS}
    if mission_file is not None or grid is not None:
        raise click.UsageError("--fleet DIR takes its missions from DIR; give no MISSION_FILE or --grid")
    given = [k for k, v in not_with_fleet.items() if v is not None] + _given_builder_flags(flags)
    if given:
        raise click.UsageError(f"{', '.join(given)} cannot be used with --fleet (one --udp per vehicle or one "
                               "for all; the missions are the files in DIR)")
    fleet_upload(fleet_dir, udp, start=not no_start, start_partial=start_partial, time_scale=time_scale,
                 fence=fence, verify=not no_verify, timeout_s=timeout_s, retries=retries,
                 ready_timeout_s=ready_timeout_s, quiet=quiet, pre=pre, sched=sched)
