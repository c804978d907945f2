"""``mavsurv view``: a route, map or mission file drawn as one offline HTML page."""

from __future__ import annotations

import click

from mavsurv.cli import main
from mavsurv.cli.common import OutputFile


@main.command("view", short_help="Draw a route, fleet, map or mission as one offline HTML page.")
@click.argument("input_file", metavar="INPUT", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, type=OutputFile((".html", ".htm")),
              help="The HTML file to write (self-contained: no script, style or font from the network).")
@click.option("--tiles", default=None, metavar="URL_TEMPLATE",
              help="Draw Web-Mercator XYZ base-map tiles under the plan, e.g. "
                   "'https://tile.example.org/{z}/{x}/{y}.png' (the page then fetches them; default: none).")
def view(input_file: str, output: str, tiles: str | None) -> None:
    """Draw INPUT (a route.json, a fleet.json, a map.yaml or a .plan/.waypoints mission) as one HTML page.

    The page shows the grid, the area and no-fly shapes, the targets with names and weights, the
    route's legs in flying order, the mission items with their numbers and the geofence.  Hover a
    target for its planned time lag; click an item for its fields.  A fleet.json (plan --out DIR) draws
    each slot's loop in its own colour and lists the schedule.  Element contract: docs/view.md.
    """
    from mavsurv.atomic import write_text
    from mavsurv.view import load_scene, render_html
    from mavsurv.view.html import tile_origin

    if tiles is not None:
        try:
            tile_origin(tiles)
        except ValueError as exc:
            raise click.UsageError(f"--tiles: {exc}") from None
    scene = load_scene(input_file)
    write_text(output, render_html(scene, tiles=tiles))
    counts = {k: len(scene.of_kind(k)) for k in ("target", "leg", "item", "no-fly", "fence")}
    parts = ", ".join([f"{v} {k}" for k, v in counts.items() if v]
                      + ([f"{len(scene.schedule)} sortie"] if scene.schedule else []))
    click.echo(f"wrote {output} ({parts})")
