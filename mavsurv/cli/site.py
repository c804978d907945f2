"""``mavsurv site build``: a ``map.yaml`` from an area, no-fly zones and targets drawn in GIS tools."""

from __future__ import annotations

import math

import click

from mavsurv.cli import main
from mavsurv.cli.common import FiniteFloat, OutputFile


class _Rotation(click.ParamType):  # type: ignore[type-arg]  # generic only in click's stubs
    name = "auto|DEG"

    def convert(self, value: object, param: click.Parameter | None, ctx: click.Context | None) -> float | None:
        if value is None or value == "auto":
            return None
        try:
            deg = float(str(value))
        except ValueError:
            self.fail(f"{value!r} is neither 'auto' nor a number of degrees", param, ctx)
        if not math.isfinite(deg):
            self.fail(f"{value!r} is not a finite number of degrees", param, ctx)
        return deg


class _LatLon(click.ParamType):  # type: ignore[type-arg]
    name = "LAT,LON"

    def convert(self, value: object, param: click.Parameter | None, ctx: click.Context | None) -> tuple[float, float]:
        if isinstance(value, tuple):
            return value
        try:
            lat, lon = (float(v) for v in str(value).split(","))
        except ValueError:
            self.fail(f"{value!r} is not LAT,LON in degrees (e.g. 47.3977,8.5456)", param, ctx)
        if not (math.isfinite(lat) and math.isfinite(lon) and -90 < lat < 90 and -180 <= lon <= 180):
            self.fail(f"{value!r} is not a latitude in (-90, 90), longitude in [-180, 180]", param, ctx)
        return (lat, lon)


@main.group("site")
def site_group() -> None:
    """Maps from real sites: GIS and ground-station files.

    Areas, no-fly zones and targets drawn in Google Earth, QGIS or QGroundControl
    become a map.yaml (docs/sites.md).
    """


@site_group.command("build")
@click.option("--area", "area_path", required=True, type=click.Path(dir_okay=False),
              help="The site boundary: GeoJSON, KML/KMZ, Shapefile, GeoPackage or a QGC .plan (inclusion fence).")
@click.option("--no-fly", "no_fly_paths", multiple=True, type=click.Path(dir_okay=False),
              help="No-fly zones (polygons, circles); may be given several times.")
@click.option("--targets", "targets_path", type=click.Path(dir_okay=False),
              help="Targets: GeoJSON/KML points, CSV lat,lon[,name,weight] or QGC rally points.")
@click.option("--cell-size-m", required=True, type=FiniteFloat(0.5, 50_000), help="Cell edge, metres.")
@click.option("--rotation-deg", default="auto", show_default=True, type=_Rotation(),
              help="Grid rotation clockwise; auto lines it up with the area's minimum-area rectangle.")
@click.option("--altitude-m", default=40.0, show_default=True, type=FiniteFloat(0.1, 10_000),
              help="Flight altitude above home.")
@click.option("--margin-m", default=3.0, show_default=True, type=FiniteFloat(0.0, 10_000),
              help="Distance kept from every zone and inside the area's edge (below half a cell).")
@click.option("--name", default=None, help="The map's name (default: the area file's name).")
@click.option("--start", "start", type=_LatLon(), default=None,
              help="Take-off and landing near this point (default: the area's centroid).")
@click.option("--objective", type=click.Choice(["tour", "patrol", "route"]), default="patrol", show_default=True,
              help="The map's objective.")
@click.option("--fix", is_flag=True, help="Repair self-intersecting polygons with shapely.make_valid.")
@click.option("-o", "--output", "output", required=True, type=OutputFile((".yaml", ".yml")),
              help="The map.yaml to write.")
@click.option("--png", "png_path", type=OutputFile((".png",)), default=None,
              help="Also draw the grid over the shapes (no-fly cells grey, targets labelled) to this PNG.")
def build_cmd(area_path: str, no_fly_paths: tuple[str, ...], targets_path: str | None, cell_size_m: float,
              rotation_deg: float | None, altitude_m: float, margin_m: float, name: str | None,
              start: tuple[float, float] | None, objective: str, fix: bool, output: str,
              png_path: str | None) -> None:
    """Write a map.yaml from an area, zones and targets.

    A cell is flyable when its square lies inside the area shrunk by the margin and
    keeps the margin from every no-fly zone (docs/sites.md).  Every problem gets one
    line naming the file and the feature, exit 2, and nothing is written.
    """
    import yaml

    from mavsurv.atomic import write_text
    from mavsurv.errors import InputError
    from mavsurv.survey.geodata import GeodataErrors, SiteOptions, build_site

    if not margin_m < cell_size_m / 2:
        raise InputError(f"--margin-m {margin_m:g} must be below half a cell ({cell_size_m / 2:g} m)")
    opts = SiteOptions(cell_size_m=cell_size_m, rotation_deg=rotation_deg, altitude_m=altitude_m,
                       margin_m=margin_m, name=name, start_latlon=start, objective=objective, fix=fix)
    try:
        site = build_site(area_path, list(no_fly_paths), targets_path, opts)
    except GeodataErrors as exc:
        for line in exc.lines:
            click.echo(f"mavsurv: error: {line}", err=True)
        raise SystemExit(2) from None
    g = site.survey_map.grid
    png = None
    if png_path is not None:  # drawn before anything is written
        from mavsurv.survey.site_plot import render_site_png

        png = render_site_png(site.survey_map)
    write_text(output, yaml.safe_dump(site.data, sort_keys=False, default_flow_style=None, width=120))
    n = g.rows * g.cols
    click.echo(f"{site.survey_map.name}: {g.rows} x {g.cols} cells of {g.cell_size_m:g} m, rotation "
               f"{g.rotation_deg:g} deg; {site.flyable} flyable, {n - site.flyable} no-fly")
    click.echo(f"start [{site.survey_map.start[0]}, {site.survey_map.start[1]}], "
               f"{site.survey_map.n_targets} targets, objective {site.survey_map.objective}; wrote {output}")
    if png is not None and png_path is not None:
        from mavsurv.atomic import write_bytes

        write_bytes(png_path, png)
        click.echo(f"wrote {png_path}")
