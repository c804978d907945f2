"""``mavsurv watch``: a live map page of every vehicle on a link, with each target's time since its last pass."""

from __future__ import annotations

import secrets
import threading
import time
from typing import Any

import click

from mavsurv.cli import main
from mavsurv.cli.link_options import address, address_options


def _http(text: str) -> tuple[str, int]:
    host, sep, port = text.strip().rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise click.UsageError(f"--http {text!r} not understood (HOST:PORT, e.g. 127.0.0.1:8765)")
    return host, int(port)


def watched_targets(points: dict[str, tuple[float, float]], lags_s: Any,
                    weights: dict[str, float] | None = None) -> tuple[Any, ...]:
    """The live page's targets: name -> (lat, lon), with their planned time lags and weights where known."""
    from mavsurv.view.tracker import WatchedTarget

    lags = lags_s or {}
    return tuple(WatchedTarget(name=n, lat_deg=lat, lon_deg=lon, weight=(weights or {}).get(n, 1.0),
                               planned_lag_s=float(lags[n]) if n in lags else None)
                 for n, (lat, lon) in points.items())


def _map_points(m: Any) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
    return {t.name: m.grid.cell_to_latlon(t.cell) for t in m.targets}, {t.name: t.weight for t in m.targets}


def _scene_and_targets(grid: str | None, plan: str | None) -> tuple[Any, tuple[Any, ...], float]:
    """The drawing, the watched targets and the pass radius for ``--grid``/``--plan`` (or neither).

    With a plan the pass radius is its mission's acceptance radius, the rule of ``mavsurv fly``'s
    time lags; with a map alone (no mission) a quarter of a cell, the builder's default.
    """
    from mavsurv.flight.fly import mission_acceptance_radius_m
    from mavsurv.mission.builder import MissionOptions, build_mission
    from mavsurv.planning.route import Route
    from mavsurv.survey.survey_map import SurveyMap
    from mavsurv.view.scene import Scene, scene_from_map, scene_from_route

    if plan is not None:
        route = Route.read(plan)
        mission = build_mission(route, MissionOptions())
        points, weights = _map_points(route.survey_map)
        return (scene_from_route(route, mission=mission),
                watched_targets(points, (route.extra or {}).get("time_lags_s"), weights),
                mission_acceptance_radius_m(mission))
    if grid is not None:
        m = SurveyMap.from_yaml(grid)
        points, weights = _map_points(m)
        return scene_from_map(m), watched_targets(points, None, weights), m.grid.cell_size_m / 4
    return Scene(title="live", shapes=()), (), 5.0


def _controller(opts: dict[str, Any]) -> Any:
    """Pause, resume, RTL and goto-item through the same functions as the CLI commands."""
    from mavsurv.cli.link_options import open_link
    from mavsurv.link import vehicle_commands as vc

    def run(action: str, sysid: int, seq: int) -> str:
        o = {**opts, "target_sysid": sysid, "target_compid": None}
        with open_link(address(o), o, timeout_s=5.0, retries=3, quiet=True) as link:
            if action == "pause":
                vc.pause(link)
            elif action == "resume":
                vc.resume(link)
            elif action == "rtl":
                vc.rtl(link)
            else:
                return f"vehicle {sysid}: current item now {vc.goto_item(link, seq)}"
        return f"vehicle {sysid}: {action} accepted"

    return run


def start_live_page(vehicle: str, scene: Any, targets: tuple[Any, ...], radius_m: float,
                    ready_timeout_s: float = 30.0) -> tuple[str, Any]:
    """Serve the live page of the vehicle at ``vehicle`` (``HOST:PORT``, we send to it) on a free
    loopback port, in background threads.  Returns the page's URL and a function that stops it all.
    """
    from mavsurv.errors import LinkError
    from mavsurv.link.address import parse_url
    from mavsurv.link.monitor import Monitor
    from mavsurv.view.html import render_html
    from mavsurv.view.live import LiveServer, serve
    from mavsurv.view.live_page import live_parts
    from mavsurv.view.tracker import Tracker

    lock = threading.Lock()
    tracker = Tracker(targets, time.monotonic(), pass_radius_m=radius_m)

    def feed(rec: Any) -> None:
        with lock:
            tracker.update(rec)

    server = LiveServer(render_html(scene, live=live_parts(control=False)), tracker, lock)
    monitor = Monitor(parse_url(f"udpout:{vehicle}"), feed).start()
    stop, up, url = threading.Event(), threading.Event(), [""]

    def ready(u: str) -> None:
        url[0] = u
        up.set()

    thread = threading.Thread(target=serve, args=(server, "127.0.0.1", 0, ready, stop), daemon=True,
                              name="mavsurv-live-page")
    thread.start()

    def close() -> None:
        stop.set()
        thread.join(timeout=5.0)
        monitor.close()

    if not up.wait(ready_timeout_s):
        close()
        raise LinkError("the live page did not start")
    return url[0], close


class FlightPage:
    """``fly --view``: the live page of the emulated flight, started once the emulator listens."""

    def __init__(self, mission: Any, route: Any, targets: Any, lags_s: Any) -> None:
        self.args = (mission, route, targets, lags_s)
        self._close: Any = None

    def start(self, emulator: str) -> None:
        """Serve the page for the emulator at ``emulator`` (HOST:PORT) and say where."""
        import os
        import webbrowser

        from mavsurv.flight.fly import mission_acceptance_radius_m
        from mavsurv.view.scene import scene_from_mission, scene_from_route

        mission, route, targets, lags = self.args
        scene = scene_from_route(route, mission=mission) if route is not None else \
            scene_from_mission(mission, mission.name)
        weights = _map_points(route.survey_map)[1] if route is not None else None
        watched = watched_targets(targets or {}, lags, weights)
        url, self._close = start_live_page(emulator, scene, watched, mission_acceptance_radius_m(mission))
        click.echo(f"mavsurv: live page at {url}", err=True)
        if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
            webbrowser.open(url)

    def hold(self, hold_s: float) -> None:
        """Keep the page up ``hold_s`` more seconds."""
        import time

        if hold_s > 0 and self._close is not None:
            click.echo(f"mavsurv: the live page stays up {hold_s:g} s (Ctrl-C ends it)", err=True)
            time.sleep(hold_s)

    def close(self) -> None:
        """Stop the page and its monitor."""
        if self._close is not None:
            self._close()
            self._close = None


@main.command("watch", short_help="Serve a live map page of the vehicles on a link.")
@address_options
@click.option("--grid", "grid", metavar="MAP", type=click.Path(dir_okay=False), help="Draw this map.yaml.")
@click.option("--plan", "plan", metavar="ROUTE_JSON", type=click.Path(dir_okay=False),
              help="Draw this plan (route.json) and show each target's wait against its planned time lag.")
@click.option("--fleet", "fleet", metavar="FLEET_JSON", type=click.Path(dir_okay=False),
              help="A fleet plan (fleet.json of plan --out DIR): with --replan-on-loss, re-plan when a vehicle "
                   "goes silent (the live page of a fleet is not supported yet).")
@click.option("--replan-on-loss", is_flag=True,
              help="With --fleet: a vehicle without HEARTBEAT for --heartbeat-timeout-s re-plans the fleet with one "
                   "vehicle fewer; the others get the new missions (in flight, or on the ground) and fly the new "
                   "schedule for --hours, then the command ends (docs/fleet.md).")
@click.option("--hours", "hours", default=None, type=click.FloatRange(0.001, 1000),
              help="With --replan-on-loss: how long the new schedule runs after a re-plan (default 8 h).")
@click.option("--time-scale", default=1.0, show_default=True, type=click.FloatRange(0.1, 1000),
              help="With --replan-on-loss: schedule seconds per wall second (an emulator at --speedup).")
@click.option("--heartbeat-timeout-s", default=5.0, show_default=True, type=click.FloatRange(0.5, 3600),
              help="With --replan-on-loss: the silence that counts as a lost vehicle.")
@click.option("--max-replans", type=click.IntRange(1), default=None,
              help="With --replan-on-loss: re-plan at most this many times (a later loss is only reported; "
                   "default: every loss).")
@click.option("--http", "http", default="127.0.0.1:8765", show_default=True, metavar="HOST:PORT",
              help="Where the page is served (port 0: a free one).")
@click.option("--allow-remote", is_flag=True, help="Allow a non-loopback --http address; a token is then "
                                                   "printed and required on every request.")
@click.option("--control", is_flag=True, help="Show pause, resume, RTL and goto-item buttons (each asks for "
                                              "confirmation). Without it the page never commands a vehicle.")
@click.option("--rate-hz", default=10.0, show_default=True, type=click.FloatRange(0.5, 50),
              help="Snapshots pushed to the page per second.")
@click.option("-q", "--quiet", is_flag=True, help="Only the address line.")
def watch_cmd(grid: str | None, plan: str | None, fleet: str | None, replan_on_loss: bool, hours: float | None,
              time_scale: float, heartbeat_timeout_s: float, max_replans: int | None, http: str, allow_remote: bool,
              control: bool, rate_hz: float, quiet: bool, **opts: Any) -> None:
    """Listen to every vehicle on the link and serve a live page: positions, trails, modes, battery, GPS,
    and per target the time since it was last passed (amber from 80 % of its planned time lag, red when
    overdue).  A vehicle silent for 5 s is shown lost.  Stops with Ctrl-C.
    """
    from mavsurv.errors import InputError
    from mavsurv.link.monitor import Monitor
    from mavsurv.view.html import render_html
    from mavsurv.view.live import LiveServer, check_bind, serve
    from mavsurv.view.live_page import live_parts
    from mavsurv.view.tracker import Tracker

    if fleet is not None and replan_on_loss:
        from mavsurv.cli.fleet_watch import watch_fleet

        watch_fleet(fleet, address(opts), timeout_s=heartbeat_timeout_s, max_replans=max_replans, quiet=quiet,
                    hours=hours, time_scale=time_scale)
        return
    if hours is not None or time_scale != 1.0:
        raise click.UsageError("--hours and --time-scale go with --fleet --replan-on-loss")
    if replan_on_loss:
        raise click.UsageError("--replan-on-loss needs --fleet FLEET_JSON")
    if fleet is not None:
        raise InputError(f"--fleet {fleet}: the live page of a fleet is not supported yet; "
                         "use --replan-on-loss, or watch one plan with --plan")
    if grid is not None and plan is not None:
        raise click.UsageError("--grid and --plan: give one")
    host, port = _http(http)
    check_bind(host, allow_remote)
    addr = address(opts)
    scene, targets, radius_m = _scene_and_targets(grid, plan)
    page = render_html(scene, live=live_parts(control=control))
    lock = threading.Lock()
    tracker = Tracker(targets, time.monotonic(), pass_radius_m=radius_m)
    only = opts.get("target_sysid")

    def feed(rec: Any) -> None:
        if only is None or rec.sysid == only:
            with lock:
                tracker.update(rec)

    token = secrets.token_urlsafe(18) if allow_remote else None
    server = LiveServer(page, tracker, lock, token=token, rate_hz=rate_hz,
                        controller=_controller({**opts, "quiet": True}) if control else None)

    def ready(url: str) -> None:
        shown = f"{url}?token={token}" if token else url
        click.echo(f"mavsurv: watching {addr} at {shown}", err=True)
        if token and not quiet:
            click.echo(f"mavsurv: token {token} (required on every request)", err=True)
        if not quiet:
            click.echo("mavsurv: read-only" if not control else "mavsurv: --control: the page can command vehicles",
                       err=True)

    with Monitor(addr, feed):
        try:
            serve(server, host, port, ready)
        except KeyboardInterrupt:
            click.echo("mavsurv: stopped", err=True)
