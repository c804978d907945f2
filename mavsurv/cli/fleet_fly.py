"""``mavsurv fly --grid MAP`` for a fleet: the options, and the thin call into :mod:`mavsurv.flight.fleet_fly`.

A map with a ``fleet:`` block (or ``--drones N --endurance-s S``) flies as a fleet: planned by
:func:`~mavsurv.planning.fleet.plan.plan_fleet`, flown on the emulated fleet for ``--hours`` of
simulated time, reported per target (measured worst revisit vs the plan), per drone (sorties,
battery at landing, distance) and for the minimum separation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import click

from mavsurv.cli.common import FiniteFloat, echo_json

FLEET_FLAGS = ("drones", "endurance_s", "hours", "fail_drone", "port_per_vehicle", "replan_method", "fleet_method")
_DEFAULTS = (None, False, "split", "improved")
#: The fleet flight's default speed-up (the fleet's position-telemetry ceiling may lower it).
FLEET_SPEEDUP = 20.0


def _fail_drone(_ctx: click.Context, _param: click.Parameter, value: str | None) -> tuple[int, float] | None:
    if value is None:
        return None
    k, sep, t = value.partition("@")
    try:
        sysid, at_s = int(k), float(t)
    except ValueError:
        sysid, at_s, sep = 0, math.nan, ""
    if not sep or sysid < 1 or not (math.isfinite(at_s) and at_s >= 0):
        raise click.BadParameter(f"{value!r} not understood: give K@T, the vehicle's system id and the sim "
                                 "second it lands (e.g. 2@600)")
    return sysid, at_s


def fleet_fly_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fly``'s fleet options (used with --grid only)."""
    fn = click.option("--fleet-method", type=click.Choice(["improved", "split", "ortools", "pyvrp", "learner"]),
                      default="improved", show_default=True,
                      help="Fleet: the fleet planner's method (plan_fleet; --method is the one-drone planner's).")(fn)
    fn = click.option("--replan-method", type=click.Choice(["split", "improved"]), default="split",
                      show_default=True,
                      help="With --fail-drone: the re-plan; split is the fast path (milliseconds), improved "
                           "runs every fleet solver for 1 s each.")(fn)
    fn = click.option("--port-per-vehicle", is_flag=True,
                      help="Fleet: a UDP port each (like SITL instances) instead of one shared port "
                           "(a mesh radio).")(fn)
    fn = click.option("--fail-drone", callback=_fail_drone, metavar="K@T",
                      help="Fleet: vehicle K lands at sim second T of the schedule; the others re-plan and go on.")(fn)
    fn = click.option("--hours", type=FiniteFloat(1e-3, 1000), default=None,
                      help="Fleet: simulated hours to fly [default: 1].")(fn)
    fn = click.option("--endurance-s", type=FiniteFloat(1, 1e6), default=None,
                      help="Fleet: the longest sortie on one battery (overrides the map's fleet block).")(fn)
    return click.option("--drones", type=click.IntRange(1, 16), default=None,
                        help="Fly a fleet of N drones (overrides the map's fleet block).")(fn)


def pop_fleet(flags: dict[str, Any]) -> dict[str, Any]:
    """Take the fleet options out of ``fly``'s flags."""
    return {k: flags.pop(k, None) for k in FLEET_FLAGS}


def is_fleet(grid: str | None, fleet: dict[str, Any], objective: str | None) -> bool:
    """Whether ``fly`` flies a fleet: --drones given, or a map with a ``fleet:`` block.

    The other fleet options without a fleet are refused.
    """
    given = [f"--{k.replace('_', '-')}" for k in FLEET_FLAGS if fleet.get(k) not in _DEFAULTS]
    if grid is None:
        if given:
            raise click.UsageError(f"{', '.join(given)} only apply to a fleet flight (--grid MAP with a fleet)")
        return False
    if fleet.get("drones") is not None:
        return True
    from mavsurv.survey.survey_map import SurveyMap

    if SurveyMap.from_yaml(grid, objective=objective).fleet is not None:
        return True
    if given:
        raise click.UsageError(f"{', '.join(given)} only apply to a fleet: the map has no fleet: block "
                               "(give --drones N --endurance-s S)")
    return False


def fly_fleet_cmd(grid: str, fleet: dict[str, Any], *, seed: int, objective: str | None,
                  speedup: float | None, as_json: bool, quiet: bool, unsupported: list[str],
                  options: Any) -> None:
    """Plan the fleet, fly it on the emulated fleet and print the report."""
    from mavsurv.flight.fleet_fly import fly_fleet
    from mavsurv.flight.fleet_replan import replanner
    from mavsurv.planning.fleet.plan import plan_fleet
    from mavsurv.survey.fleet_spec import FleetSpec
    from mavsurv.survey.survey_map import SurveyMap

    if unsupported:
        raise click.UsageError(f"{', '.join(unsupported)} not available for a fleet flight")
    smap = SurveyMap.from_yaml(grid, objective=objective)
    drones, endurance = fleet["drones"], fleet["endurance_s"]
    if smap.fleet is not None:
        spec = smap.fleet.with_overrides(drones=drones, endurance_s=endurance)
    elif endurance is None:
        raise click.UsageError(f"--drones needs --endurance-s: the map {grid} has no fleet: block")
    else:
        spec = FleetSpec(drones=drones, endurance_s=endurance)
    hours = fleet["hours"] or 1.0
    fail = fleet["fail_drone"]
    if fail is not None:  # checked before the planning, not after it
        if fail[0] not in spec.sysids():
            raise click.UsageError(f"--fail-drone {fail[0]}@{fail[1]:g}: no vehicle {fail[0]} in a fleet of "
                                   f"{spec.vehicles} (system ids 1..{spec.vehicles})")
        if fail[1] >= hours * 3600.0:
            raise click.UsageError(f"--fail-drone {fail[0]}@{fail[1]:g}: the time must lie within the "
                                   f"--hours flown ({hours * 3600.0:g} s)")
        if spec.vehicles < 2:
            raise click.UsageError("--fail-drone needs a fleet of 2 vehicles or more")
    speed = options.speed_m_s if options.speed_m_s is not None else 5.0
    hold = options.hold_s if options.hold_s is not None else 5.0
    say = None if (quiet or as_json) else (lambda m: click.echo(f"mavsurv: {m}", err=True))
    plan = plan_fleet(smap, spec, seed=seed, speed_m_s=speed, hold_s=hold, method=fleet["fleet_method"] or "improved")
    if say is not None:
        spares = f"{spec.spares} spare{'' if spec.spares == 1 else 's'}"
        say(f"planned {spec.drones} drones + {spares} by {plan.solver}: worst weighted time lag "
            f"{plan.worst_weighted_time_lag_s:.1f} s (lower bound {plan.lower_bound:.1f} s)")
    report = fly_fleet(plan, smap, hours=hours, speedup=speedup or FLEET_SPEEDUP,
                       port_per_vehicle=bool(fleet["port_per_vehicle"]), fail=fail,
                       replan=replanner(smap, speed_m_s=speed, hold_s=hold, seed=seed,
                                        method=fleet["replan_method"] or "split"),
                       mission_options=options, status=say)
    if as_json:
        echo_json({"plan": plan.to_dict(), **report.to_json()})
    else:
        click.echo(report.summary())
