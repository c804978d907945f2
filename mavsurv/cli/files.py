"""``mavsurv export`` and ``mavsurv show``: convert and inspect mission files.

Also the mission-builder flags (``--hold-s``, ``--speed-m-s``, ``--loop N|forever``,
``--simplify``, ``--finish``, ``--no-fence``, ...) as one decorator,
:func:`builder_flags`, for every command that builds a mission from a route.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from mavsurv.cli import main
from mavsurv.cli.common import FiniteFloat, OutputFile, check_output_file, plural

AUTOPILOT_CHOICE = click.Choice(["px4", "ardupilot"])
FORMAT_CHOICE = click.Choice(["plan", "wpl", "geojson", "kml"])
#: Suffix written for each format (mavsurv.mission.formats.FORMATS; a test checks they agree).
FORMAT_SUFFIX = {"plan": ".plan", "wpl": ".waypoints", "geojson": ".geojson", "kml": ".kml"}
MISSION_SUFFIXES = tuple(FORMAT_SUFFIX.values())
BUILDER_KEYS = (
    "hold_s", "cell_hold_s", "acceptance_radius_m", "speed_m_s", "altitude_m",
    "finish", "loop", "simplify", "no_fence", "fence_margin_m",
    "camera", "gimbal_pitch_deg", "gimbal_command", "altitude_frame",
)


class LoopParam(click.ParamType):  # type: ignore[type-arg]  # generic only in click's stubs
    """``--loop N`` (repeats after the first pass, N >= 0) or ``--loop forever`` (the value -1).

    A negative count, ``-1`` included, is refused: it reads as a typo, not as "forever".
    """

    name = "N|forever"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> int:
        """``forever``/``inf`` -> -1, else a non-negative integer."""
        if isinstance(value, int):
            return value
        text = str(value).strip().lower()
        if text in ("forever", "inf"):
            return -1
        try:
            n = int(text)
        except ValueError:
            self.fail(f"{value!r} is not a whole number or 'forever'", param, ctx)
        if n < 0:
            self.fail(f"{n} is negative: give a repeat count N >= 0, or 'forever' for an endless patrol "
                      "(ArduPilot only)", param, ctx)
        return n


def builder_flags(f: Callable[..., Any]) -> Callable[..., Any]:
    """Add the mission-builder options to a click command (all default to None = MissionOptions' default)."""
    opts = [
        click.option("--hold-s", type=FiniteFloat(min=0), default=None,
                     help="Hover time at target cells [s] (default 5)."),
        click.option("--cell-hold-s", type=FiniteFloat(min=0), default=None,
                     help="Hover time at ordinary cells [s] (default 0: fly through)."),
        click.option("--acceptance-radius-m", type=FiniteFloat(min=0, min_open=True), default=None,
                     help="Waypoint acceptance radius [m] (default a quarter of the cell size)."),
        click.option("--speed-m-s", type=FiniteFloat(min=0, min_open=True), default=None,
                     help="Cruise ground speed [m/s] (default 5)."),
        click.option("--altitude-m", type=FiniteFloat(min=0, min_open=True), default=None,
                     help="Flight altitude above home [m] (default the map's altitude_m)."),
        click.option("--finish", type=click.Choice(["land", "rtl"]), default=None,
                     help="Land at the end cell (default) or return to launch."),
        click.option("--loop", type=LoopParam(), default=None,
                     help="Patrol loop: repeat the route N more times, or 'forever' (ArduPilot only)."),
        click.option("--simplify", is_flag=True, default=None,
                     help="Merge straight runs of cells (targets, start and end are kept)."),
        click.option("--no-fence", is_flag=True, default=None, help="No geofence."),
        click.option("--fence-margin-m", type=FiniteFloat(min=0), default=None,
                     help="Inclusion fence distance beyond the grid edge [m] (default the map's no_fly_margin_m)."),
        click.option("--camera", type=click.Choice(["none", "roi", "photo", "video"]), default=None,
                     help="Payload: roi points the camera at each target while approaching it (default); "
                          "photo also takes one photo there; video records the whole mission; none."),
        click.option("--gimbal-pitch-deg", type=FiniteFloat(-90, 90), default=None,
                     help="Gimbal pitch between targets [deg], negative = down (default: no gimbal item)."),
        click.option("--gimbal-command", type=click.Choice(["manager", "mount"]), default=None,
                     help="Gimbal item: manager = DO_GIMBAL_MANAGER_PITCHYAW (default), "
                          "mount = DO_MOUNT_CONTROL (older ArduPilot)."),
        click.option("--altitude-frame", type=click.Choice(["relative", "amsl", "terrain"]), default=None,
                     help="Altitudes relative to home (default), above mean sea level, or above terrain "
                          "(ArduPilot only)."),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


def options_from_flags(autopilot: str, **flags: Any) -> Any:
    """A MissionOptions from :func:`builder_flags` values (None = default)."""
    from mavsurv.mission.builder import MissionOptions

    kw: dict[str, Any] = {"autopilot": autopilot}
    for key in ("hold_s", "cell_hold_s", "acceptance_radius_m", "speed_m_s", "altitude_m",
                "finish", "loop", "fence_margin_m", "camera", "gimbal_pitch_deg", "gimbal_command",
                "altitude_frame"):
        if flags.get(key) is not None:
            kw[key] = flags[key]
    if flags.get("simplify"):
        kw["simplify"] = True
    if flags.get("no_fence"):
        if flags.get("fence_margin_m") is not None:
            # Refused, not warned: a margin for a fence that is not written would be ignored silently,
            # and the operator who typed it expects a fence (docs/bad-input.md: contradictory options).
            raise click.UsageError("--fence-margin-m sets the geofence that --no-fence leaves out; give one of them")
        kw["fence"] = False
    try:
        return MissionOptions(**kw)
    except ValueError as exc:
        raise click.UsageError(f"mission options: {exc}".rstrip(".")) from None


def require_expressible_loop(options: Any, autopilot: str) -> None:
    """Refuse ``--loop forever`` for PX4 numbering before any planning (its DO_JUMP needs a count)."""
    from mavsurv.mission.builder import LOOP_FOREVER

    if options.loop == LOOP_FOREVER and autopilot == "px4":
        raise click.UsageError("--loop forever cannot be expressed for PX4: its DO_JUMP needs a repeat count "
                               "(use e.g. --loop 1000, or --autopilot ardupilot)")


def _given_builder_flags(flags: dict[str, Any]) -> list[str]:
    return ["--" + k.replace("_", "-") for k in BUILDER_KEYS if flags.get(k) not in (None, False)]


def require_wpl_autopilot(path: str, autopilot: str | None, what: str) -> None:
    """Refuse to guess the autopilot of a ``.waypoints`` file where the result depends on it.

    ``QGC WPL 110`` has no place for it: QGroundControl refuses any line that is not
    the 3-word header or a 12-column row (MissionController::_loadTextMissionFile,
    MissionItem::load), so no comment can carry it; PX4 and ArduPilot files look alike.
    """
    if autopilot is None and Path(path).suffix.lower() in (".waypoints", ".txt"):
        raise click.UsageError(
            f"{path}: a .waypoints file does not record its autopilot; {what} needs "
            "--autopilot px4 or --autopilot ardupilot"
        )


def load_mission(path: str, autopilot: str | None, flags: dict[str, Any]) -> Any:
    """A route.json (built with the flags) or a mission file (flags refused) as a Mission."""
    from mavsurv.mission import formats
    from mavsurv.mission.builder import build_mission
    from mavsurv.planning.route import Route

    if Path(path).suffix.lower() == ".json":
        from mavsurv.cli.common import echo_notes

        mission = build_mission(Route.read(path), options_from_flags(autopilot or "px4", **flags))
        echo_notes(mission)  # e.g. acceptance radii capped to keep the no-fly margin
        return mission
    given = _given_builder_flags(flags)
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        raise click.UsageError(f"{', '.join(given)} only {verb} to a route.json input, not to {path}")
    return formats.read(path, autopilot=autopilot)  # type: ignore[arg-type]


@main.command("export")
@click.argument("input_path", metavar="INPUT", type=click.Path(dir_okay=False))
@click.option("--format", "fmt", type=FORMAT_CHOICE, required=True, help="Output format.")
@click.option("--autopilot", type=AUTOPILOT_CHOICE, default=None,
              help="Numbering of the output (default: the input's; px4 for route.json).")
@click.option("-o", "--output", "output", type=OutputFile(allow_dash=True), default=None,
              help="Output file, '-' for stdout (default: INPUT's name with the format's suffix, beside it).")
@builder_flags
def export_cmd(input_path: str, fmt: str, autopilot: str | None, output: str | None, **flags: Any) -> None:
    """Convert a route.json or mission file to another format.

    Inputs: route.json, .plan, .waypoints.
    A route.json is built into a mission with the builder options below (its
    GeoJSON and KML also hold the map's area, no-fly zones and targets); a
    mission file is converted item for item (--autopilot renumbers it).
    """
    from mavsurv.mission import formats

    src = Path(input_path)
    if output != "-":
        # Checked before the input is read: a wrong suffix would be read back as another format.
        target = Path(output) if output else src.with_name(src.stem + FORMAT_SUFFIX[fmt])
        check_output_file(target, "-o/--output", (FORMAT_SUFFIX[fmt],))
    if fmt != "wpl":
        require_wpl_autopilot(input_path, autopilot, f"export --format {fmt}")
    mission = load_mission(input_path, autopilot, flags)
    site = _site_of(input_path, fmt)
    text = formats.dumps(mission, fmt, site)
    if output == "-":
        click.echo(text, nl=False)
        return
    from mavsurv.atomic import write_text

    write_text(target, text)
    fence = plural(len(mission.fence), "fence item") if fmt != "wpl" else "no fence: WPL holds none"
    if site is not None:
        zones = f"area, {plural(len(site.shapes.zones), 'no-fly zone')}, " if site.shapes is not None else ""
        fence += f"; site: {zones}{plural(site.n_targets, 'target')}"
    click.echo(f"wrote {target} ({mission.autopilot}, {plural(len(mission.items), 'item')}, {fence})", err=True)


def _site_of(input_path: str, fmt: str) -> Any:
    """The map a route.json embeds, for a GeoJSON or KML export (its area, zones and targets); else None."""
    if fmt not in ("geojson", "kml") or Path(input_path).suffix.lower() != ".json":
        return None
    from mavsurv.planning.route import Route

    return Route.read(input_path).survey_map


def _num(v: float, fmt: str = "{:g}") -> str:
    return "nan" if math.isnan(v) else fmt.format(v)


def item_table(items: Any, title: str) -> list[str]:
    """Rows of a fixed-width table of mission items."""
    from mavsurv.mission.formats._common import GLOBAL_FRAME_INTS, command_name

    items = list(items)
    w = max([34] + [len(f"{command_name(it.command)} ({it.command})") for it in items])
    lines = [title, f"{'seq':>4}  {'command':<{w}} {'frame':>5}  {'p1':>7} {'p2':>7} {'p3':>7} {'p4':>7}  "
                    f"{'lat/x':>12} {'lon/y':>12} {'alt/z':>8}"]
    for it in items:
        glob = it.frame in GLOBAL_FRAME_INTS
        x = f"{it.lat_deg:.7f}" if glob else str(it.x)
        y = f"{it.lon_deg:.7f}" if glob else str(it.y)
        name = f"{command_name(it.command)} ({it.command})"
        lines.append(
            f"{it.seq:>4}  {name:<{w}} {it.frame:>5}  {_num(it.param1):>7} {_num(it.param2):>7} "
            f"{_num(it.param3):>7} {_num(it.param4):>7}  {x:>12} {y:>12} {_num(it.z):>8}"
        )
    return lines


@main.command("show")
@click.argument("mission_path", metavar="MISSION_FILE", type=click.Path(dir_okay=False))
@click.option("--autopilot", type=AUTOPILOT_CHOICE, default=None,
              help="Show in this numbering (default: the file's).")
@click.option("--png", "png_path", type=OutputFile((".png",)), default=None,
              help="Also render the mission (path, waypoints, fence) to this PNG.")
def show_cmd(mission_path: str, autopilot: str | None, png_path: str | None) -> None:
    """Print a mission file as a table of items.

    A .plan, .waypoints or route.json file; a fleet.json prints the fleet's schedule instead.
    """
    if _is_fleet_json(mission_path):
        _show_fleet(mission_path, autopilot, png_path)
        return
    mission = load_mission(mission_path, autopilot, {})
    unrecorded = autopilot is None and Path(mission_path).suffix.lower() in (".waypoints", ".txt")
    flavour = "rows as in the file (autopilot not recorded)" if unrecorded else mission.autopilot
    out = [
        f"{mission_path}: {flavour}, {plural(len(mission.items), 'mission item')}, "
        f"{plural(len(mission.fence), 'fence item')}, {plural(len(mission.rally), 'rally point')}",
        f"home {mission.home_lat_deg:.7f} {mission.home_lon_deg:.7f} {mission.home_alt_m:g} m AMSL, "
        f"cruise {mission.cruise_speed_m_s:g} m/s",
        "",
        *item_table(mission.items, "mission:"),
    ]
    if mission.fence:
        out += ["", *item_table(mission.fence, "fence:")]
    if mission.rally:
        out += ["", *item_table(mission.rally, "rally:")]
    click.echo("\n".join(out))
    if png_path:
        from mavsurv.mission.plot import write_png

        write_png(png_path, mission)
        click.echo(f"wrote {png_path}", err=True)


def _is_fleet_json(path: str) -> bool:
    """A ``.json`` whose top level has ``fleet_json_version`` (fleet.json, or ``plan --json`` of a fleet)."""
    if Path(path).suffix.lower() != ".json":
        return False
    import json

    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        return False  # the route.json reader says what is wrong with it
    return isinstance(doc, dict) and "fleet_json_version" in doc


def _show_fleet(path: str, autopilot: str | None, png_path: str | None) -> None:
    """``show fleet.json``: the schedule (who flies what, from when, the handover points); --png: route.png."""
    from mavsurv.mission.fleet_files import read_fleet_file, schedule_lines

    if autopilot is not None:
        raise click.UsageError("--autopilot renumbers a mission file; a fleet.json has none (show NAME-d1.plan)")
    ff = read_fleet_file(path)
    click.echo("\n".join(schedule_lines(ff)))
    if png_path:
        if ff.survey_map is None:
            raise click.UsageError(f"--png: {path} embeds no map (write it with plan --out DIR)")
        from mavsurv import atomic
        from mavsurv.mission.fleet_plot import render_fleet_png

        atomic.write_bytes(png_path, render_fleet_png(ff.plan, ff.survey_map))
        click.echo(f"wrote {png_path}", err=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
