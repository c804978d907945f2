"""``mavsurv check``: the pre-flight checks, offline or against a live vehicle; and the shared flags.

:func:`preflight_flags` adds the limit options (``--max-first-wp-m`` ...) and
``--force`` to a command; :func:`preflight` runs the checks against a connected
link and stops the command (one line per failed check on stderr, exit 1) before
anything is uploaded.  The checks live in :mod:`mavsurv.mission.preflight`, the
vehicle facts come from :mod:`mavsurv.link.vehicle_facts`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, overload

import click

from mavsurv.cli import main
from mavsurv.cli.common import FiniteFloat, echo_notes
from mavsurv.cli.grid_options import (
    AUTOPILOT_NUMBERING,
    check_source,
    grid_options,
    numbering,
    options_autopilot,
    plan_grid,
)

_LABELS = {"error": "ERROR", "ok": "ok", "skipped": "skip"}
PREFLIGHT_KEYS = ("max_first_wp_m", "max_leg_m", "min_alt_m", "max_alt_m", "max_speed_m_s", "max_hold_s",
                  "max_flight_s")


#: ``--force`` of upload: it lets the command change an armed or flying vehicle's mission.
UPLOAD_FORCE_HELP = "Replace the mission even of an armed or flying vehicle (and start it, with --start)."
#: ``--force`` of check, which changes nothing: it judges the vehicle's state as ``upload --force`` would.
CHECK_FORCE_HELP = ("With --vehicle: judge an armed or flying vehicle as upload --force does, not as an error "
                    "(check itself changes nothing).")


_Fn = Callable[..., Any]


@overload
def preflight_flags(f: _Fn, *, force_help: str | None = ...) -> _Fn: ...
@overload
def preflight_flags(f: None = None, *, force_help: str | None = ...) -> Callable[[_Fn], _Fn]: ...
def preflight_flags(f: _Fn | None = None, *, force_help: str | None = UPLOAD_FORCE_HELP) -> Any:
    """Add the pre-flight limit options (defaults in :class:`mavsurv.mission.preflight.Limits`) and ``--force``.

    ``@preflight_flags`` or ``@preflight_flags(force_help=...)``; ``force_help=None`` adds no
    ``--force`` (``fly``: the emulated vehicle starts disarmed on the ground, there is nothing to override).
    """
    if f is None:
        return lambda fn: _preflight_flags(fn, force_help)
    return _preflight_flags(f, force_help)


def _preflight_flags(f: Callable[..., Any], force_help: str | None) -> Callable[..., Any]:
    pos = FiniteFloat(min=0, min_open=True)
    opts = [
        click.option("--max-first-wp-m", type=pos, default=None,
                     help="Farthest first waypoint from the vehicle's home [m] (default 900, PX4 MIS_DIST_1WP)."),
        click.option("--max-leg-m", type=pos, default=None, help="Longest leg between waypoints [m] (default 900)."),
        click.option("--min-alt-m", type=FiniteFloat(), default=None,
                     help="Lowest waypoint altitude above home [m] (default 2)."),
        click.option("--max-alt-m", type=FiniteFloat(), default=None,
                     help="Highest waypoint altitude above home [m] (default 120)."),
        click.option("--max-speed-m-s", type=pos, default=None,
                     help="Speed limit when the vehicle's WPNAV_SPEED / MPC_XY_VEL_MAX is unknown [m/s] (default 20)."),
        click.option("--max-hold-s", type=pos, default=None, help="Longest hold at a waypoint [s] (default 600)."),
        click.option("--max-flight-s", type=pos, default=None,
                     help="Battery budget for the estimated mission time [s] (default: not checked)."),
    ]
    if force_help is not None:
        opts.append(click.option("--force", is_flag=True, default=False, help=force_help))
    for o in reversed(opts):
        f = o(f)
    return f


def limits_from_flags(flags: dict[str, Any]) -> Any:
    """A :class:`~mavsurv.mission.preflight.Limits` from :func:`preflight_flags` values (None = default)."""
    from mavsurv.mission.preflight import Limits

    kw = {k: flags[k] for k in PREFLIGHT_KEYS if flags.get(k) is not None}
    try:
        return Limits(**kw)
    except ValueError as exc:
        raise click.UsageError(f"pre-flight limits: {exc}".rstrip(".")) from None


def pop_preflight(flags: dict[str, Any]) -> dict[str, Any]:
    """Take the pre-flight options out of a command's ``**flags`` (they are not builder flags)."""
    return {k: flags.pop(k) for k in (*PREFLIGHT_KEYS, "force") if k in flags}


def refuse(failed: list[Any]) -> None:
    """One ``mavsurv: error: pre-flight ...`` line per failed check, then exit 1."""
    for f in failed:
        click.echo(f"mavsurv: error: pre-flight check failed: {f.line()}", err=True)
    click.get_current_context().exit(1)


def preflight(link: Any, mission: Any, action: str, pre: dict[str, Any],
              param_overrides: dict[str, float] | None = None, reuse: Any = None) -> Any:
    """Check ``mission`` (None for ``clear``) against the vehicle behind ``link``; exit 1 on a failure.

    ``param_overrides`` are parameter values about to be set (``--set-param``): checked as if set.
    ``reuse`` is the facts of an earlier check in this session: its parameters are not read again
    (home and state are).  A check skipped because its parameter is not on this vehicle is one
    ``mavsurv: note: pre-flight: ...`` line on stderr (once per session).

    Returns:
        The :class:`~mavsurv.mission.preflight.VehicleFacts` used.
    """
    from dataclasses import replace

    from mavsurv.link.vehicle_facts import fetch_vehicle_facts
    from mavsurv.mission import preflight as pf

    limits = limits_from_flags(pre)
    if reuse is None:  # clear checks only the vehicle's state: it needs no parameters
        facts = fetch_vehicle_facts(link, params=() if mission is None else None)
    else:
        facts = fetch_vehicle_facts(link, known=reuse.params, missing=reuse.missing)
    if param_overrides:
        facts = replace(facts, params={**facts.params, **param_overrides})
    findings = pf.check_vehicle_state(facts, action, force=bool(pre.get("force")))  # type: ignore[arg-type]
    if mission is not None:
        findings += pf.check_mission(mission, facts, limits)
    settle = getattr(link, "settle_discovery", None)
    if settle is not None:
        settle()  # several vehicles on the link: refused before anything else is said
    if reuse is None:
        for f in pf.skipped(findings):
            click.echo(f"mavsurv: note: pre-flight: {f.line()}", err=True)
    failed = pf.errors(findings)
    if failed:
        refuse(failed)
    return facts


def offline_preflight(mission: Any, pre: dict[str, Any]) -> None:
    """The mission checks against the mission's planned home (no vehicle); exit 1 on a failure."""
    from mavsurv.mission import preflight as pf

    failed = pf.errors(pf.check_mission(mission, pf.VehicleFacts.offline(mission), limits_from_flags(pre)))
    if failed:
        refuse(failed)


def _file_mission(mission: Any, autopilot: str | None, vehicle: str | None) -> Any:
    """A mission file in the numbering ``upload --autopilot`` would send it in."""
    from mavsurv.mission.builder import convert_autopilot

    flavour = vehicle if autopilot in (None, "auto") else autopilot
    return convert_autopilot(mission, flavour) if flavour in ("px4", "ardupilot") else mission  # type: ignore[arg-type]


def _vehicle_address(text: str) -> Any:
    from mavsurv.link.address import parse_vehicle, resolve

    return resolve(parse_vehicle(text))


@main.command("check")
@click.argument("mission_file", required=False, type=click.Path(dir_okay=False))
@click.option("--grid", type=click.Path(dir_okay=False), help="Check the mission planned over this map.yaml.")
@click.option("--autopilot", type=AUTOPILOT_NUMBERING, default="auto", show_default=True,
              help="Mission numbering, as upload's; auto = the vehicle's with --vehicle, else PX4 for --grid "
                   "and the file's own for a MISSION_FILE.")
@click.option("--vehicle", metavar="ADDRESS",
              help="Check against this vehicle's home and parameters: HOST:PORT (UDP, as --udp) or "
                   "udpout:/udpin:/tcp:HOST:PORT (as --udp/--udpin/--tcp).")
@click.option("--timeout-s", default=10.0, show_default=True, type=FiniteFloat(0.1, 3600),
              help="Wait this long for the vehicle's HEARTBEAT.")
@preflight_flags(force_help=CHECK_FORCE_HELP)
@grid_options
def check_cmd(mission_file: str | None, grid: str | None, autopilot: str, vehicle: str | None, timeout_s: float,
              method: str, seed: int, objective: str | None, **flags: Any) -> None:
    """Run the pre-flight checks and list the findings.

    On a mission file, or on the plan over --grid MAP, planned and built exactly as
    ``upload --grid`` and ``fly --grid`` do with the same options (the map's objective,
    --method improved, seed 0 by default).  Without --vehicle the mission's planned home is home and the
    speed limit is --max-speed-m-s; with it, the vehicle's home, parameters and state
    are used (and nothing is uploaded).  Exit 1 if any check fails.
    """
    from mavsurv.cli.files import options_from_flags
    from mavsurv.mission import preflight as pf

    check_source(mission_file, grid)
    limits = limits_from_flags(flags)
    options = options_from_flags(options_autopilot(autopilot), **flags)
    addr = _vehicle_address(vehicle) if vehicle is not None else None
    # Read the input (and plan, as upload does before it connects) before asking the vehicle
    # anything: a bad file is exit 2 at once.
    if grid is not None:
        source: Any = plan_grid(grid, method, seed, objective, options)
    else:
        from mavsurv.mission import formats

        source = formats.read(str(mission_file))
    facts = None
    if addr is not None:
        from mavsurv.cli.link_options import refused_give_up_s, say
        from mavsurv.link.records import LinkParams
        from mavsurv.link.vehicle_facts import fetch_vehicle_facts
        from mavsurv.link.vehicle_link import VehicleLink

        with VehicleLink.connect(addr, timeout_s=timeout_s, params=LinkParams(), status=say(False),
                                 refused_give_up_s=refused_give_up_s()) as link:
            facts = fetch_vehicle_facts(link)
    vehicle_ap = facts.autopilot if facts is not None else None
    if grid is not None:
        mission = source.mission(numbering(autopilot, vehicle_ap))
        echo_notes(mission)
    else:
        mission = _file_mission(source, autopilot, vehicle_ap)
    if facts is None:
        findings = pf.check_mission(mission, pf.VehicleFacts.offline(mission), limits)
    else:
        findings = pf.check_mission(mission, facts, limits) + pf.check_vehicle_state(
            facts, "upload", force=bool(flags.get("force")))
    label = grid if grid is not None else str(mission_file)
    where = "its planned home" if addr is None else f"the vehicle at {addr}"
    click.echo(f"pre-flight check of {label} ({mission.autopilot}, {len(mission.items)} items) against {where}:")
    for f in findings:
        click.echo(f"  {_LABELS[f.severity]:<5}  {f.line()}")
    n = len(pf.errors(findings))
    click.echo(f"{n} error{'s' if n != 1 else ''}" + ("" if n else ": ready to upload"))
    if n:
        click.get_current_context().exit(1)
