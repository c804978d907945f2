"""``mavsurv check``: the pre-flight checks, offline or against a live vehicle; and the shared flags.

:func:`preflight_flags` adds the limit options (``--max-first-wp-m`` ...) and
``--force`` to a command; :func:`preflight` runs the checks against a connected
link and stops the command (one line per failed check on stderr, exit 1) before
anything is uploaded.  The checks live in :mod:`mavsurv.mission.preflight`, the
vehicle facts come from :mod:`mavsurv.link.vehicle_facts`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import click

from mavsurv.cli import main
from mavsurv.cli.common import FiniteFloat, echo_notes

PREFLIGHT_KEYS = ("max_first_wp_m", "max_leg_m", "min_alt_m", "max_alt_m", "max_speed_m_s", "max_hold_s",
                  "max_flight_s")


def preflight_flags(f: Callable[..., Any]) -> Callable[..., Any]:
    """Add the pre-flight limit options (defaults in :class:`mavsurv.mission.preflight.Limits`) and ``--force``."""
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
        click.option("--force", is_flag=True, default=False,
                     help="Change the mission even of an armed or flying vehicle."),
    ]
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
              param_overrides: dict[str, float] | None = None) -> Any:
    """Check ``mission`` (None for ``clear``) against the vehicle behind ``link``; exit 1 on a failure.

    ``param_overrides`` are parameter values about to be set (``--set-param``): checked as if set.

    Returns:
        The :class:`~mavsurv.mission.preflight.VehicleFacts` used.
    """
    from dataclasses import replace

    from mavsurv.link.vehicle_facts import fetch_vehicle_facts
    from mavsurv.mission import preflight as pf

    limits = limits_from_flags(pre)
    facts = fetch_vehicle_facts(link)
    if param_overrides:
        facts = replace(facts, params={**facts.params, **param_overrides})
    findings = pf.check_vehicle_state(facts, action, force=bool(pre.get("force")))  # type: ignore[arg-type]
    if mission is not None:
        findings += pf.check_mission(mission, facts, limits)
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


def _check_mission(source: Any, method: str, seed: int, options: Any, autopilot: str | None) -> Any:
    """The mission to check (``source`` a SurveyMap to plan over, or a Mission), in the vehicle's numbering."""
    from dataclasses import replace

    from mavsurv.mission.builder import build_mission, convert_autopilot
    from mavsurv.mission.items import Mission

    numbering = autopilot if autopilot in ("px4", "ardupilot") else None
    if isinstance(source, Mission):
        return convert_autopilot(source, numbering) if numbering else source  # type: ignore[arg-type]
    from mavsurv.cli.plan import flyable_route

    mission = build_mission(flyable_route(source, method, seed),
                            replace(options, autopilot=numbering or "px4"))
    echo_notes(mission)
    return mission


def _builder_flags(f: Callable[..., Any]) -> Callable[..., Any]:
    from mavsurv.cli.files import builder_flags

    return builder_flags(f)


def _vehicle_address(text: str) -> Any:
    from mavsurv.link.address import parse_address, parse_url, resolve

    if text.split(":", 1)[0] in ("udpout", "udpin", "tcp", "udp"):
        return resolve(parse_url(text))
    return resolve(parse_address("udp", text))


@main.command("check")
@click.argument("mission_file", required=False, type=click.Path(dir_okay=False))
@click.option("--grid", type=click.Path(dir_okay=False), help="Check the mission planned over this map.yaml.")
@click.option("--method", default="exact", show_default=True,
              type=click.Choice(["improved", "paper", "scheduled", "exact"]), help="Planner method (with --grid).")
@click.option("--seed", default=0, show_default=True, type=int, help="Planner seed (with --grid).")
@click.option("--vehicle", metavar="ADDRESS",
              help="Check against this vehicle's home and parameters: HOST:PORT (UDP, as --udp) or "
                   "udpout:/udpin:/tcp:HOST:PORT.")
@click.option("--timeout-s", default=10.0, show_default=True, type=FiniteFloat(0.1, 3600),
              help="Wait this long for the vehicle's HEARTBEAT.")
@preflight_flags
@_builder_flags
def check_cmd(mission_file: str | None, grid: str | None, method: str, seed: int, vehicle: str | None,
              timeout_s: float, **flags: Any) -> None:
    """Run the pre-flight checks on a mission file (or a plan over --grid MAP) and list the findings.

    Without --vehicle the mission's planned home is home and the speed limit is
    --max-speed-m-s; with it, the vehicle's home, parameters and state are used
    (and nothing is uploaded).  Exit 1 if any check fails.
    """
    from mavsurv.cli.files import BUILDER_KEYS, options_from_flags
    from mavsurv.mission import preflight as pf

    if (mission_file is None) == (grid is None):
        raise click.UsageError("give either a MISSION_FILE or --grid MAP (exactly one)")
    if mission_file is not None and any(flags.get(k) not in (None, False) for k in BUILDER_KEYS):
        raise click.UsageError(f"mission-builder options only apply to --grid, not to {mission_file}")
    limits = limits_from_flags(flags)
    options = options_from_flags("px4", **flags)
    addr = _vehicle_address(vehicle) if vehicle is not None else None
    # Read the input before asking the vehicle anything: a bad file is exit 2 at once.
    if grid is not None:
        from mavsurv.survey.survey_map import SurveyMap

        source: Any = SurveyMap.from_yaml(grid)
    else:
        from mavsurv.mission import formats

        source = formats.read(str(mission_file))
    if addr is None:
        mission = _check_mission(source, method, seed, options, None)
        findings = pf.check_mission(mission, pf.VehicleFacts.offline(mission), limits)
    else:
        from mavsurv.link.records import LinkParams
        from mavsurv.link.vehicle_facts import fetch_vehicle_facts
        from mavsurv.link.vehicle_link import VehicleLink

        with VehicleLink.connect(addr, timeout_s=timeout_s, params=LinkParams()) as link:
            facts = fetch_vehicle_facts(link)
        mission = _check_mission(source, method, seed, options, facts.autopilot)
        findings = pf.check_mission(mission, facts, limits) + pf.check_vehicle_state(
            facts, "upload", force=bool(flags.get("force")))
    label = grid if grid is not None else str(mission_file)
    where = "its planned home" if addr is None else f"the vehicle at {addr}"
    click.echo(f"pre-flight check of {label} ({mission.autopilot}, {len(mission.items)} items) against {where}:")
    for f in findings:
        click.echo(f"  {'ERROR' if f.severity == 'error' else 'ok':<5}  {f.line()}")
    n = len(pf.errors(findings))
    click.echo(f"{n} error{'s' if n != 1 else ''}" + ("" if n else ": ready to upload"))
    if n:
        click.get_current_context().exit(1)
