"""``mavsurv upload``, ``download``, ``clear`` and ``fly``: missions on real vehicles and on the emulator.

Thin: options are parsed here, the work is done by :mod:`mavsurv.link.vehicle_link`
(or :mod:`mavsurv.link.mavsdk_backend`) and :mod:`mavsurv.flight.fly`; library errors become one
line and an exit code in :mod:`mavsurv.cli`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import click

from mavsurv.cli import main
from mavsurv.cli.check import offline_preflight, pop_preflight, preflight, preflight_flags
from mavsurv.cli.common import (
    FiniteFloat,
    LiveLine,
    OutputDir,
    OutputFile,
    Progress,
    echo_json,
    echo_notes,
    flight_progress,
    plural,
    signing_key_from_context,
    signing_options,
)
from mavsurv.cli.files import MISSION_SUFFIXES, options_from_flags, require_expressible_loop
from mavsurv.cli.fleet_fly import fleet_fly_options, fly_fleet_cmd, is_fleet, pop_fleet
from mavsurv.cli.fleet_upload import fleet_upload_options, refuse_fleet_only
from mavsurv.cli.grid_options import (
    AUTOPILOT_NUMBERING,
    check_source,
    grid_options,
    numbering,
    options_autopilot,
    plan_grid,
)
from mavsurv.cli.link_options import (
    UPLOAD_TIMEOUT_HELP,
    address,
    address_options,
    link_options,
    link_params,
    one_udp,
    open_link,
)

if TYPE_CHECKING:
    from mavsurv.mission.items import Autopilot


@main.command("upload")
@click.argument("mission_file", required=False, type=click.Path(dir_okay=False))
@click.option("--grid", type=click.Path(dir_okay=False), help="Plan over this map.yaml and upload the result.")
@click.option("--fleet", "fleet_dir", type=click.Path(), default=None,
              help="A fleet's plan --out DIR (or its fleet.json): the relief schedule on real vehicles: each "
                   "sortie's mission to its sysid once it is on the ground, verified, started on time, for --hours "
                   "(docs/fleet.md). Exit 10 + N when N vehicles fail.")
@fleet_upload_options
@address_options(udp_multiple=True)
@click.option("--autopilot", type=AUTOPILOT_NUMBERING, default="auto", show_default=True,
              help="Mission numbering; auto = from the vehicle's HEARTBEAT (12 PX4, 3 ArduPilot).")
@click.option("--fence", is_flag=True, help="Also upload the geofence and rally points.")
@click.option("--fence-enable", is_flag=True,
              help="With --fence: arm the fence on the vehicle (ArduPilot FENCE_ENABLE=1, PX4 GF_ACTION), read back.")
@click.option("--fence-action", type=click.Choice(["rtl", "hold"]), default="rtl", show_default=True,
              help="With --fence-enable: what a breach does.")
@click.option("--start", is_flag=True, help="Arm and start the mission after the upload.")
@click.option("--start-at", type=click.Choice(["nearest"]), default=None,
              help="Replace the mission of a vehicle in flight and fly on from the new mission's waypoint "
                   "nearest to it (GLOBAL_POSITION_INT; MISSION_SET_CURRENT after the upload): no landing, "
                   "no return to item 0 (docs/replan.md).")
@click.option("--no-verify", is_flag=True, help="Do not read the mission back (success = the vehicle's ACK).")
@click.option("--backend", type=click.Choice(["pymavlink", "mavsdk"]), default="pymavlink", show_default=True)
@click.option("--ready-timeout-s", default=120.0, show_default=True, type=FiniteFloat(0.0, 3600),
              help="With --start: wait this long for the vehicle to be ready to arm (a fresh PX4 needs ~35 s).")
@click.option("--set-param", "set_params", multiple=True, metavar="NAME=VALUE",
              help="Set a vehicle parameter before the upload, checked by read-back (repeatable), "
                   "e.g. WPNAV_RADIUS=375 (ArduCopter's waypoint radius, cm).")
@grid_options
@preflight_flags
@link_options(timeout_help=UPLOAD_TIMEOUT_HELP)
def upload_cmd(mission_file: str | None, grid: str | None, fleet_dir: str | None, no_start: bool,
               start_partial: bool, time_scale: float, udp: tuple[str, ...], udpin: str | None, tcp: str | None,
               serial: str | None, target_sysid: int | None, target_compid: int | None,
               autopilot: str, fence: bool, fence_enable: bool, fence_action: str, start: bool, start_at: str | None,
               no_verify: bool,
               backend: str, method: str, seed: int, objective: str | None, timeout_s: float, retries: int, quiet: bool,
               ready_timeout_s: float, set_params: tuple[str, ...],
               **flags: Any) -> None:
    """Upload a mission to a vehicle and verify it.

    A mission file, or the plan over --grid MAP; --start then arms and starts it.
    Exit 0 only after a verified upload (with --no-verify: an acknowledged one).
    With --fleet DIR: every vehicle of a fleet plan, started on its schedule (see --fleet).
    """
    from mavsurv.mission.builder import convert_autopilot

    pre = pop_preflight(flags)
    if fleet_dir is not None:
        from mavsurv.cli.fleet_upload import checked_fleet_upload

        refused = {"--udpin": udpin, "--tcp": tcp, "--serial": serial, "--target-sysid": target_sysid,
                   "--target-compid": target_compid, "--fence-enable": fence_enable or None,
                   "--backend mavsdk": backend == "mavsdk" or None, "--set-param": set_params or None,
                   "--start-at": start_at}
        checked_fleet_upload(fleet_dir, mission_file, grid, udp, no_start, start_partial, time_scale, fence,
                             no_verify, timeout_s, retries, ready_timeout_s, quiet, pre, refused, flags)
        return
    refuse_fleet_only(no_start, start_partial, time_scale, flags)
    udp = one_udp(udp)  # type: ignore[assignment]
    check_source(mission_file, grid)
    if fence_enable and not fence:
        raise click.UsageError("--fence-enable needs --fence (the fence must be on the vehicle to be enabled)")
    if start_at is not None and (start or backend == "mavsdk"):
        raise click.UsageError("--start-at nearest replaces a mission in flight: not with --start or --backend mavsdk")
    if start_at is not None:
        pre["force"] = True  # replacing the mission of a flying vehicle is what was asked for
    link_opts = {"udp": udp, "udpin": udpin, "tcp": tcp, "serial": serial, "target_sysid": target_sysid,
                 "target_compid": target_compid}
    addr = address(link_opts)
    if backend == "mavsdk" and (addr.kind == "serial" or addr.ipv6 or target_sysid is not None):
        raise click.UsageError("--serial, IPv6 addresses and --target-sysid work with --backend pymavlink only")
    param_values = _parse_set_params(set_params)
    grid_plan: Any = None
    if grid is not None:
        # Check the builder flags before learning; the numbering follows the vehicle once connected.
        options = options_from_flags(options_autopilot(autopilot), **flags)
        require_expressible_loop(options, autopilot)  # --autopilot px4 --loop forever: refused before planning
        grid_plan = plan_grid(grid, method, seed, objective, options)
    else:
        from mavsurv.mission import formats

        mission = formats.read(str(mission_file))
    params = link_params(timeout_s, retries)
    if backend == "mavsdk":
        from mavsurv.link.mavsdk_backend import MavsdkLink

        if signing_key_from_context() is not None:
            raise click.UsageError("--backend mavsdk does not sign (MAVSDK-Python has no signing API); use pymavlink")
        link: Any = MavsdkLink.connect(addr, timeout_s=timeout_s, params=params)
    else:
        link = open_link(addr, link_opts, timeout_s=timeout_s, retries=retries, quiet=quiet, defer_discovery=True)
    with link:
        flavour = link.autopilot if autopilot == "auto" else autopilot
        if grid_plan is not None:
            mission = grid_plan.mission(numbering(autopilot, link.autopilot))
        elif flavour in ("px4", "ardupilot"):
            mission = convert_autopilot(mission, cast("Autopilot", flavour))
        echo_notes(mission)
        # Exits 1 before anything (parameters included) is changed; --set-param values count as set.
        planned = mission
        facts = preflight(link, planned, "upload", pre, dict(param_values))
        for name, value in param_values:
            if name in facts.missing:  # read twice by the pre-flight checks, never answered: no 9 s more
                from mavsurv.errors import LinkTimeout

                raise LinkTimeout(f"parameter {name}", link.address,
                                  detail=f"no PARAM_VALUE: the vehicle has no parameter {name}")
            got = link.set_param(name, value)
            click.echo(f"mavsurv: set {name} = {got:g} (read back)", err=True)
        mission = _keepable(mission, flavour, {name for name, _ in param_values})
        from mavsurv.link.vehicle_commands import nearest_item_in_flight

        nearest = nearest_item_in_flight(link, mission, facts) if start_at is not None else None
        n = len(mission.items) + (len(mission.fence) + len(mission.rally) if fence else 0)
        with Progress("uploading", n * (1 if no_verify else 2), quiet) as bar:
            res = link.upload(mission, fence=fence, verify=not no_verify, progress=None if bar.quiet else bar)
        fenced = ""
        if fence_enable:
            from mavsurv.link.vehicle_commands import enable_fence

            if backend == "mavsdk":
                raise click.UsageError("--fence-enable works with --backend pymavlink only")
            fence_params = enable_fence(link, fence_action)
            fenced = "; fence enabled (" + ", ".join(f"{k}={v:g}" for k, v in fence_params.items()) + ")"
        started = ""
        if nearest is not None:
            from mavsurv.link.vehicle_commands import goto_item

            goto_item(link, nearest.seq)  # confirmed by MISSION_CURRENT
            started = (f"; flying on from item {nearest.seq}, the waypoint nearest to the vehicle "
                       f"({nearest.distance_m:.0f} m)")
        if start:
            preflight(link, planned, "start", pre, reuse=facts)  # again: home or state may have changed
            status = lambda m: click.echo(f"mavsurv: {m}", err=True)  # noqa: E731
            if backend == "mavsdk":
                link.start(arm_timeout_s=ready_timeout_s, status=status)
            else:  # the vehicle must still hold what was uploaded (a mission lost meanwhile is refused)
                link.start(arm_timeout_s=ready_timeout_s, status=status, expect_items=len(mission.items))
            started = "; armed and started"
    click.echo(f"uploaded {res.summary()} to {mission.autopilot} at {addr}{fenced}{started}")


def _parse_set_params(given: tuple[str, ...]) -> list[tuple[str, float]]:
    """``NAME=VALUE`` options -> (name, value), checked before connecting."""
    import math

    out: list[tuple[str, float]] = []
    for text in given:
        name, sep, raw = text.partition("=")
        name = name.strip()
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not sep or not name or not math.isfinite(value) or len(name) > 16 or not name.isascii():
            raise click.BadParameter(f"{text!r}: expected NAME=VALUE (a name of up to 16 characters, a finite number)",
                                     param_hint="--set-param")
        out.append((name, value))
    return out


def _keepable(mission: Any, flavour: str, params_set: set[str]) -> Any:
    """Leave out what the autopilot cannot keep (ArduCopter: a waypoint's acceptance radius), with a note."""
    from dataclasses import replace

    from mavsurv.mission.storage import dropped_fields, without_dropped

    dropped = dropped_fields(mission.items, flavour)
    if not dropped:
        return mission
    radius = [d for d in dropped if d.command == 16 and d.field == "param2"]
    if radius and "WPNAV_RADIUS" not in params_set:
        cm = round(radius[0].value * 100)
        click.echo(f"mavsurv: note: ArduCopter keeps no acceptance radius per waypoint (param2 of {len(radius)} "
                   f"waypoints not sent); its WPNAV_RADIUS parameter governs it: --set-param WPNAV_RADIUS={cm} "
                   f"for {radius[0].value:g} m", err=True)
    others = sorted({(d.command, d.field) for d in dropped if d not in radius})
    if others:
        what = ", ".join(f"{field} of command {cmd}" for cmd, field in others)
        click.echo(f"mavsurv: note: ArduPilot does not keep {what}; not sent", err=True)
    return replace(mission, items=tuple(without_dropped(it, flavour) for it in mission.items))


@main.command("download")
@address_options
@click.option("-o", "--output", "output", required=True, type=OutputFile(MISSION_SUFFIXES),
              help="Write here; format from the suffix (.plan, .waypoints, .geojson, .kml).")
@click.option("--fence", is_flag=True, help="Also download the geofence and rally points.")
@link_options
def download_cmd(udp: str | None, udpin: str | None, tcp: str | None, serial: str | None,
                 target_sysid: int | None, target_compid: int | None, output: str, fence: bool,
                 timeout_s: float, retries: int, quiet: bool) -> None:
    """Download the vehicle's mission into a file.

    The format follows the suffix; the file is written atomically.
    """
    from dataclasses import replace

    from mavsurv.mission import formats

    if fence and formats.format_for(output) == "wpl":
        # Refused rather than written beside the file: one command, one file (docs/flying.md).
        raise click.UsageError(f"--fence: {output} cannot hold a fence (QGC WPL has no place for one); "
                               "write a .plan, or drop --fence")
    link_opts = {"udp": udp, "udpin": udpin, "tcp": tcp, "serial": serial, "target_sysid": target_sysid,
                 "target_compid": target_compid}
    addr = address(link_opts)
    with open_link(addr, link_opts, timeout_s=timeout_s, retries=retries, quiet=quiet) as link, \
            Progress("downloading", 1, quiet) as bar:
        mission = link.download(fence=fence, progress=None if bar.quiet else bar)
    mission = replace(mission, name=Path(output).stem)
    formats.write(output, mission)
    items = plural(len(mission.items), "mission item")
    if fence:
        rally = plural(len(mission.rally), "rally item")
        items = f"{len(mission.items)} mission + {len(mission.fence)} fence + {rally}"
    click.echo(f"downloaded {items} from {mission.autopilot} at {addr} to {output}")


@main.command("clear")
@address_options
@click.option("--force", is_flag=True, help="Clear even an armed or flying vehicle's mission.")
@link_options
def clear_cmd(udp: str | None, udpin: str | None, tcp: str | None, serial: str | None,
              target_sysid: int | None, target_compid: int | None, timeout_s: float, retries: int,
              quiet: bool, force: bool = False) -> None:
    """Clear the vehicle's mission, geofence and rally points."""
    link_opts = {"udp": udp, "udpin": udpin, "tcp": tcp, "serial": serial, "target_sysid": target_sysid,
                 "target_compid": target_compid}
    addr = address(link_opts)
    with open_link(addr, link_opts, timeout_s=timeout_s, retries=retries, quiet=quiet) as link:
        preflight(link, None, "clear", {"force": force})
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
@click.option("--out", "out_dir", type=OutputDir(),
              help="Write the flown track (GeoJSON) and a planned-vs-flown PNG here.")
@click.option("--max-sim-s", default=3600.0, show_default=True, type=FiniteFloat(1, 1e6),
              help="Stop following the flight after this many simulated seconds.")
@grid_options
@preflight_flags(force_help=None)
@click.option("-q", "--quiet", is_flag=True, help="No status lines on stderr.")
@click.option("--progress", "progress_lines", is_flag=True,
              help="Report the current item and sim time on stderr even when it is not a terminal "
                   "(on a terminal a live line shows them anyway).")
@click.option("--view", is_flag=True,
              help="Serve the live map page (mavsurv watch's) of the flight on a free loopback port; "
                   "its address is printed, and a browser is opened where there is a display.")
@click.option("--view-hold-s", default=30.0, show_default=True, type=FiniteFloat(0, 86400),
              help="With --view: keep the page up this long after the flight (Ctrl-C ends it sooner).")
@signing_options
@fleet_fly_options
def fly_cmd(mission_file: str | None, grid: str | None, autopilot: str | None, speedup: float, as_json: bool,
            out_dir: str | None, max_sim_s: float, method: str, seed: int, objective: str | None, quiet: bool,
            progress_lines: bool, view: bool, view_hold_s: float, **flags: Any) -> None:
    """Fly a mission on the bundled emulator and report on it.

    A mission file, or the plan over --grid MAP; the report gives flight time and time lags.
    Targets are the map's (with --grid); for a MISSION_FILE the waypoints that
    hold (param1 > 0), or every waypoint when none holds, named wp<seq>.
    """
    from mavsurv.cli.watch import FlightPage
    from mavsurv.flight.fly import fly, mission_targets
    from mavsurv.mission.builder import convert_autopilot

    check_source(mission_file, grid)
    fleet = pop_fleet(flags)
    pre = pop_preflight(flags)
    if is_fleet(grid, fleet, objective):
        assert grid is not None
        ctx = click.get_current_context()
        given = ctx.get_parameter_source("speedup") == click.core.ParameterSource.COMMANDLINE
        if ctx.get_parameter_source("method") == click.core.ParameterSource.COMMANDLINE:
            raise click.UsageError("--method is the one-drone planner's; a fleet is planned by --fleet-method")
        fly_fleet_cmd(grid, fleet, seed=seed, objective=objective,
                      speedup=speedup if given else None, as_json=as_json, quiet=quiet,
                      unsupported=[f for f, on in (("--view", view), ("--out", out_dir is not None),
                                                   ("--autopilot ardupilot", autopilot == "ardupilot")) if on],
                      options=options_from_flags("px4", **flags))
        return
    if flags.get("loop") == -1:
        raise click.BadParameter("fly needs a finite loop count (--loop N, N >= 0)", param_hint="--loop")
    targets = None
    lp = None
    route = None
    if grid is not None:
        options = options_from_flags(autopilot or "px4", **flags)
        grid_plan = plan_grid(grid, method, seed, objective, options)
        lp = grid_plan.loop
        mission = grid_plan.mission(numbering(autopilot, None))
        route = grid_plan.route
        smap = route.survey_map
        targets = {t.name: smap.grid.cell_to_latlon(t.cell) for t in smap.targets}
    else:
        from mavsurv.cli.files import require_wpl_autopilot
        from mavsurv.mission import formats

        require_wpl_autopilot(str(mission_file), autopilot, "fly (the emulated autopilot)")
        mission = formats.read(str(mission_file))
        if autopilot is not None:
            mission = convert_autopilot(mission, cast("Autopilot", autopilot))
        targets = mission_targets(mission)
    if not as_json:
        echo_notes(mission)
    offline_preflight(mission, pre)  # the emulator's home is the mission's planned home
    say = None if (quiet or as_json) else (lambda m: click.echo(f"mavsurv: {m}", err=True))
    key = signing_key_from_context()
    page = FlightPage(mission, route, targets, lp.evaluation.time_lags_s if lp is not None else None) \
        if view else None
    try:
        with LiveLine(quiet or as_json, lines=progress_lines, every_s=0.5 if not progress_lines else 0.25) as live:
            report = fly(mission, targets=targets, speedup=speedup, max_sim_s=max_sim_s, status=say,
                         emulator_options={"signing_key": key} if key is not None else None,
                         progress=flight_progress(live, mission), on_emulator=page.start if page else None)
        _fly_outputs(report, mission, targets, lp, out_dir, as_json)
        if page is not None:
            page.hold(view_hold_s)
    finally:
        if page is not None:
            page.close()


def _fly_outputs(report: Any, mission: Any, targets: Any, lp: Any, out_dir: str | None, as_json: bool) -> None:
    """``fly``'s report (text or JSON), its files and the loop revisits."""
    from mavsurv.flight.fly import write_flight_outputs

    written = write_flight_outputs(out_dir, report, mission, targets) if out_dir is not None else []
    loops = None
    if lp is not None:
        from mavsurv.flight.loop_lags import loop_report

        loops = loop_report(report, mission, lp.evaluation.time_lags_s)
        if out_dir is not None:
            from mavsurv.flight.loop_lags import plot_revisits

            png = Path(out_dir) / "patrol.png"
            plot_revisits(report, mission, lp.evaluation.time_lags_s, png)
            written.append(png)
    if as_json:
        doc = report.to_json()
        if loops is not None:
            doc["loops"] = loops
        echo_json(doc)
        return
    click.echo(report.summary())
    if loops is not None:
        click.echo(f"loops flown: {loops['count']}; over the loops after the first:")
        for name, row in cast("dict[str, Any]", loops["targets"]).items():
            got = "n/a" if row["max_revisit_s"] is None else f"{row['max_revisit_s']:.1f} s"
            click.echo(f"  {name}: worst revisit {got}, planned time lag {row['planned_time_lag_s']:.1f} s")
    for p in written:
        click.echo(f"wrote {p}")
