"""``mavsurv upload``, ``download``, ``clear`` and ``fly``: missions on real vehicles and on the emulator.

Thin: options are parsed here, the work is done by :mod:`mavsurv.link.vehicle_link`
(or :mod:`mavsurv.link.mavsdk_backend`) and :mod:`mavsurv.flight.fly`; library errors become one
line and an exit code in :mod:`mavsurv.cli`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import click
from click.core import ParameterSource

from mavsurv.cli import main
from mavsurv.cli.common import FiniteFloat, Progress, echo_json, signing_key_from, signing_options
from mavsurv.cli.files import BUILDER_KEYS, builder_flags, options_from_flags
from mavsurv.cli.plan import METHOD_NAMES

if TYPE_CHECKING:
    from mavsurv.mission.items import Autopilot



def _address_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    fn = click.option("--tcp", metavar="HOST:PORT",
                      help="Connect to a TCP server (ArduPilot SITL: 127.0.0.1:5760).")(fn)
    fn = click.option("--udpin", metavar="[HOST:]PORT",
                      help="Listen for a vehicle that sends to us (PX4 SITL: 14540; sim_vehicle.py: 14550).")(fn)
    return click.option("--udp", metavar="HOST:PORT",
                        help="Send to a vehicle that listens (mavsurv emulate, PX4 SITL: 127.0.0.1:14580).")(fn)


def _link_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    fn = signing_options(fn)
    fn = click.option("-q", "--quiet", is_flag=True, help="No progress bar.")(fn)
    fn = click.option("--retries", default=5, show_default=True, type=click.IntRange(0, 100),
                      help="Re-sends of one protocol message before giving up.")(fn)
    return click.option("--timeout-s", default=15.0, show_default=True, type=FiniteFloat(0.1, 3600),
                        help="Wait for the vehicle's HEARTBEAT, and keep retrying a refused arm, this long.")(fn)


def _params(timeout_s: float, retries: int) -> Any:
    from mavsurv.link.records import LinkParams

    return LinkParams(retries=retries, ready_timeout_s=min(timeout_s, 10.0))


def _builder_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The planner flags plus the mission-builder flags of ``export``/``plan`` (all with --grid only)."""
    fn = builder_flags(fn)
    fn = click.option("--seed", default=0, show_default=True, type=int, help="Planner seed (with --grid).")(fn)
    return click.option("--method", default="improved", show_default=True, type=click.Choice(METHOD_NAMES),
                        help="Planner method (with --grid).")(fn)


def _planned_route(grid: str, method: str, seed: int) -> Any:
    """The route the planner learns over a map (``route.survey_map`` is the map)."""
    from mavsurv.planning.planner import plan
    from mavsurv.survey.survey_map import SurveyMap

    return plan(SurveyMap.from_yaml(grid), method=method, seed=seed).route


# Named in this order in the refusal message (the commonest first).
_GRID_ONLY = ("loop", "hold_s", "method", "seed", *(k for k in BUILDER_KEYS if k not in ("loop", "hold_s")))
_GIVEN = (ParameterSource.COMMANDLINE, ParameterSource.ENVIRONMENT)


def _source(mission_file: str | None, grid: str | None) -> None:
    """Exactly one mission source; the planner/builder flags only with --grid (a file is used as it is)."""
    if (mission_file is None) == (grid is None):
        raise click.UsageError("give either a MISSION_FILE or --grid MAP (exactly one)")
    if mission_file is None:
        return
    ctx = click.get_current_context()
    # Given on the command line (or by an env var), even when equal to the default: still ignored, so refused.
    given = [f"--{name.replace('_', '-')}" for name in _GRID_ONLY
             if ctx.get_parameter_source(name) in _GIVEN]
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        raise click.UsageError(f"{', '.join(given)} only {verb} to --grid, not to a MISSION_FILE ({mission_file}), "
                               "which is used as it is")


@main.command("upload")
@click.argument("mission_file", required=False, type=click.Path(dir_okay=False))
@click.option("--grid", type=click.Path(dir_okay=False), help="Plan over this map.yaml and upload the result.")
@_address_options
@click.option("--autopilot", type=click.Choice(["auto", "px4", "ardupilot"]), default="auto", show_default=True,
              help="Mission numbering; auto = from the vehicle's HEARTBEAT (12 PX4, 3 ArduPilot).")
@click.option("--fence", is_flag=True, help="Also upload the geofence and rally points.")
@click.option("--start", is_flag=True, help="Arm and start the mission after the upload.")
@click.option("--no-verify", is_flag=True, help="Do not read the mission back (success = the vehicle's ACK).")
@click.option("--backend", type=click.Choice(["pymavlink", "mavsdk"]), default="pymavlink", show_default=True)
@_builder_options
@_link_options
def upload_cmd(mission_file: str | None, grid: str | None, udp: str | None, udpin: str | None, tcp: str | None,
               autopilot: str, fence: bool, start: bool, no_verify: bool, backend: str, method: str, seed: int,
               timeout_s: float, retries: int, quiet: bool, signing_key_file: str | None,
               signing_passphrase: str | None, **flags: Any) -> None:
    """Upload a mission file (or a plan over --grid MAP) to a vehicle, verify it, optionally start it.

    Exit 0 only after a verified upload (with --no-verify: an acknowledged one).
    """
    from dataclasses import replace

    from mavsurv.link.address import from_options
    from mavsurv.mission.builder import build_mission, convert_autopilot

    _source(mission_file, grid)
    addr = from_options(udp, udpin, tcp)
    key = signing_key_from(signing_key_file, signing_passphrase)
    route = None
    if grid is not None:
        # Check the builder flags before learning; the numbering follows the vehicle once connected.
        options = options_from_flags("ardupilot" if autopilot == "auto" else autopilot, **flags)
        route = _planned_route(grid, method, seed)
    else:
        from mavsurv.mission import formats

        mission = formats.read(str(mission_file))
    params = _params(timeout_s, retries)
    if backend == "mavsdk":
        from mavsurv.link.mavsdk_backend import MavsdkLink

        if key is not None:
            raise click.UsageError("--backend mavsdk does not sign (MAVSDK-Python has no signing API); use pymavlink")
        link: Any = MavsdkLink.connect(addr, timeout_s=timeout_s, params=params)
    else:
        from mavsurv.link.vehicle_link import VehicleLink

        link = VehicleLink.connect(addr, timeout_s=timeout_s, params=params, signing_key=key)
    with link:
        flavour = link.autopilot if autopilot == "auto" else autopilot
        if route is not None:
            numbering = flavour if flavour in ("px4", "ardupilot") else "px4"
            mission = build_mission(route, replace(options, autopilot=numbering))
        elif flavour in ("px4", "ardupilot"):
            mission = convert_autopilot(mission, cast("Autopilot", flavour))
        n = len(mission.items) + (len(mission.fence) + len(mission.rally) if fence else 0)
        with Progress("uploading", n * (1 if no_verify else 2), quiet) as bar:
            res = link.upload(mission, fence=fence, verify=not no_verify, progress=None if bar.quiet else bar)
        started = ""
        if start:
            say = lambda m: click.echo(f"mavsurv: {m}", err=True)  # noqa: E731
            if backend == "mavsdk":
                link.start(arm_timeout_s=timeout_s, status=say)
            else:
                link.start(arm_timeout_s=timeout_s, status=say, expect_items=len(mission.items))
            started = "; armed and started"
    click.echo(f"uploaded {res.summary()} to {mission.autopilot} at {addr}{started}")


@main.command("download")
@_address_options
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False),
              help="Write here; format from the suffix (.plan, .waypoints, .geojson, .kml).")
@click.option("--fence", is_flag=True, help="Also download the geofence and rally points.")
@_link_options
def download_cmd(udp: str | None, udpin: str | None, tcp: str | None, output: str, fence: bool,
                 timeout_s: float, retries: int, quiet: bool, signing_key_file: str | None,
                 signing_passphrase: str | None) -> None:
    """Download the vehicle's mission into a file (written atomically)."""
    from dataclasses import replace

    from mavsurv.link.address import from_options
    from mavsurv.link.vehicle_link import VehicleLink
    from mavsurv.mission import formats

    addr = from_options(udp, udpin, tcp)
    key = signing_key_from(signing_key_file, signing_passphrase)
    with VehicleLink.connect(addr, timeout_s=timeout_s, params=_params(timeout_s, retries), signing_key=key) as link, \
            Progress("downloading", 1, quiet) as bar:
        mission = link.download(fence=fence, progress=None if bar.quiet else bar)
    mission = replace(mission, name=Path(output).stem)
    formats.write(output, mission)
    extra = f" + {len(mission.fence)} fence + {len(mission.rally)} rally" if fence else ""
    click.echo(f"downloaded {len(mission.items)} mission{extra} items from {mission.autopilot} at {addr} to {output}")


@main.command("clear")
@_address_options
@_link_options
def clear_cmd(udp: str | None, udpin: str | None, tcp: str | None, timeout_s: float, retries: int,
              quiet: bool, signing_key_file: str | None, signing_passphrase: str | None) -> None:
    """Clear the vehicle's mission, geofence and rally points."""
    from mavsurv.link.address import from_options
    from mavsurv.link.vehicle_link import VehicleLink

    del quiet
    addr = from_options(udp, udpin, tcp)
    key = signing_key_from(signing_key_file, signing_passphrase)
    with VehicleLink.connect(addr, timeout_s=timeout_s, params=_params(timeout_s, retries), signing_key=key) as link:
        link.clear()
    click.echo(f"cleared mission, fence and rally points at {addr}")


@main.command("fly")
@click.argument("mission_file", required=False, type=click.Path(dir_okay=False))
@click.option("--grid", type=click.Path(dir_okay=False), help="Plan over this map.yaml and fly the result.")
@click.option("--autopilot", type=click.Choice(["px4", "ardupilot"]), default=None,
              help="Emulated autopilot (default: px4 with --grid, the file's numbering otherwise).")
@click.option("--speedup", default=20.0, show_default=True, type=FiniteFloat(0.1, 1000),
              help="Simulated seconds per wall second.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              help="Write the flown track (GeoJSON) and a planned-vs-flown PNG here.")
@click.option("--max-sim-s", default=3600.0, show_default=True, type=FiniteFloat(1, 1e6),
              help="Stop following the flight after this many simulated seconds.")
@_builder_options
@click.option("-q", "--quiet", is_flag=True, help="No status lines on stderr.")
@signing_options
def fly_cmd(mission_file: str | None, grid: str | None, autopilot: str | None, speedup: float, as_json: bool,
            out_dir: str | None, max_sim_s: float, method: str, seed: int, quiet: bool, **flags: Any) -> None:
    """Fly a mission (or a plan over --grid MAP) on the bundled emulator; report flight time and time lag.

    Targets are the map's (with --grid); for a MISSION_FILE the waypoints that
    hold (param1 > 0), or every waypoint when none holds, named wp<seq>.
    """
    from mavsurv.flight.fly import fly, mission_targets, write_flight_outputs
    from mavsurv.mission.builder import build_mission, convert_autopilot

    _source(mission_file, grid)
    key = signing_key_from(flags.pop("signing_key_file"), flags.pop("signing_passphrase"))
    if flags.get("loop") == -1:
        raise click.BadParameter("fly needs a finite loop count (--loop N, N >= 0)", param_hint="--loop")
    targets = None
    if grid is not None:
        options = options_from_flags(autopilot or "px4", **flags)
        route = _planned_route(grid, method, seed)
        mission = build_mission(route, options)
        smap = route.survey_map
        targets = {t.name: smap.grid.cell_to_latlon(t.cell) for t in smap.targets}
    else:
        from mavsurv.mission import formats

        mission = formats.read(str(mission_file))
        if autopilot is not None:
            mission = convert_autopilot(mission, cast("Autopilot", autopilot))
        targets = mission_targets(mission)
    say = None if (quiet or as_json) else (lambda m: click.echo(f"mavsurv: {m}", err=True))
    report = fly(mission, targets=targets, speedup=speedup, max_sim_s=max_sim_s, status=say,
                 emulator_options={"signing_key": key} if key is not None else None)
    written = write_flight_outputs(out_dir, report, mission, targets) if out_dir is not None else []
    if as_json:
        echo_json(report.to_json())
        return
    click.echo(report.summary())
    for p in written:
        click.echo(f"wrote {p}")
