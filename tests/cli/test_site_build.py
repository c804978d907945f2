"""`mavsurv site build` on the bundled Hofmatt site and on made-up sites: a map that plans, and keeps the margin."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from click.testing import CliRunner
from shapely.geometry import LineString, Point

from mavsurv.cli import main
from mavsurv.survey import SurveyMap, move_table
from mavsurv.survey.geodata import read_features
from mavsurv.survey.site_cells import to_grid_frame

ROOT = Path(__file__).resolve().parents[2]
SITE = ROOT / "missions" / "sites"
HOFMATT = ["--area", str(SITE / "hofmatt-area.kml"), "--no-fly", str(SITE / "hofmatt-farmyard.geojson"),
           "--no-fly", str(SITE / "hofmatt-mast.plan"), "--targets", str(SITE / "hofmatt-targets.csv")]


def build(args, out):
    return CliRunner().invoke(main, ["site", "build", *args, "-o", str(out)])


def test_the_bundled_site_builds_a_map_whose_legs_keep_the_margin_to_the_real_shapes(tmp_path):
    out = tmp_path / "hofmatt.yaml"
    res = build([*HOFMATT, "--cell-size-m", "20"], out)
    assert res.exit_code == 0, res.output
    m = SurveyMap.from_yaml(out)
    assert (m.objective, m.n_targets, m.no_fly_margin_m, m.grid.rotation_deg) == ("patrol", 12, 3.0, 58.0)
    assert {t.name: t.weight for t in m.targets}["gate"] == 3.0
    area = to_grid_frame(read_features(SITE / "hofmatt-area.kml")[0].geometry, m.grid)
    yard = to_grid_frame(read_features(SITE / "hofmatt-farmyard.geojson")[0].geometry, m.grid)
    (mast,) = read_features(SITE / "hofmatt-mast.plan")
    mast_xy = to_grid_frame(mast.geometry, m.grid)
    cs = m.grid.cell_size_m
    table = move_table(m.grid, m.no_fly)
    legs = 0
    for i in range(m.grid.n_cells):
        if m.grid.cell(i) in m.no_fly:
            continue
        r, c = m.grid.cell(i)
        for j in table[i][table[i] >= 0]:
            r2, c2 = m.grid.cell(int(j))
            leg = LineString([(c * cs, r * cs), (c2 * cs, r2 * cs)])
            assert area.covers(leg) and area.boundary.distance(leg) >= 3.0 - 1e-6
            assert yard.distance(leg) >= 3.0 - 1e-6
            assert mast_xy.distance(leg) >= mast.radius_m + 3.0 - 1e-6
            legs += 1
    assert legs > 300
    # every target sits in the cell its point lies in
    for f, t in zip(read_features(SITE / "hofmatt-targets.csv"), m.targets, strict=True):
        p = to_grid_frame(f.geometry, m.grid)
        assert (round(p.y / cs), round(p.x / cs)) == t.cell and f.name == t.name


def _thin_site(tmp_path, heading_deg=30.0, length_m=400.0, width_m=40.0):
    h = np.radians(heading_deg)
    def ll(x, y):
        e = x * np.sin(h) - y * np.cos(h)
        n = x * np.cos(h) + y * np.sin(h)
        lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, 47.0, 8.0, 0.0)
        return [float(lon), float(lat)]
    ring = [ll(x, y) for x, y in [(0, 0), (length_m, 0), (length_m, width_m), (0, width_m), (0, 0)]]
    area = tmp_path / "strip.geojson"
    area.write_text(json.dumps({"type": "Polygon", "coordinates": [ring]}))
    targets = tmp_path / "t.csv"
    targets.write_text("lat,lon,name\n" + "".join(f"{ll(x, 20)[1]:.8f},{ll(x, 20)[0]:.8f},p{x}\n"
                                                   for x in (50, 200, 350)))
    return area, targets


def test_auto_rotation_lines_a_long_thin_site_up(tmp_path):
    area, targets = _thin_site(tmp_path)
    auto, north = tmp_path / "auto.yaml", tmp_path / "north.yaml"
    assert build(["--area", str(area), "--targets", str(targets), "--cell-size-m", "10", "--margin-m", "1"],
                 auto).exit_code == 0
    res = build(["--area", str(area), "--targets", str(targets), "--cell-size-m", "10", "--margin-m", "1",
                 "--rotation-deg", "0", "--objective", "tour"], north)
    a = SurveyMap.from_yaml(auto)
    assert (a.grid.rows * a.grid.cols, a.grid.rotation_deg) in {(40 * 4, 30.0), (4 * 40, 30.0)}
    assert a.grid.n_cells - len(a.no_fly) == 38 * 2  # the 40 m strip keeps 2 rows of cells clear of the 1 m margin
    assert res.exit_code == 0, res.output
    n = SurveyMap.from_yaml(north)
    assert n.objective == "tour" and n.grid.n_cells > 5 * a.grid.n_cells


def test_start_is_the_flyable_cell_nearest_the_point_and_must_be_in_the_area(tmp_path):
    area, targets = _thin_site(tmp_path)
    h = np.radians(30)
    e, n = 100 * np.sin(h) - 20 * np.cos(h), 100 * np.cos(h) + 20 * np.sin(h)  # 100 m along the strip's middle
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0, 47, 8, 0)
    out = tmp_path / "m.yaml"
    assert build(["--area", str(area), "--targets", str(targets), "--cell-size-m", "10", "--margin-m", "1",
                  "--start", f"{lat:.8f},{lon:.8f}", "--objective", "route"], out).stderr == ""
    m = SurveyMap.from_yaml(out)
    start = Point(*m.grid.latlon_to_enu(*m.grid.cell_to_latlon(m.start)))
    want = Point(*m.grid.latlon_to_enu(lat, lon))
    assert start.distance(want) <= 10 * np.sqrt(2) / 2 + 1e-6  # within half a cell's diagonal
    assert m.objective == "route" and max(abs(m.end[0] - m.start[0]), abs(m.end[1] - m.start[1])) == 1
    res = build(["--area", str(area), "--targets", str(targets), "--cell-size-m", "10",
                 "--start", "47.1,8.1"], tmp_path / "x.yaml")
    assert (res.exit_code, res.stderr) == (2, "mavsurv: error: --start 47.1000000,8.1000000 lies outside the area\n")
    assert not (tmp_path / "x.yaml").exists()


@pytest.mark.parametrize(("value", "line"), [
    ("north", "mavsurv: error: Invalid value for '--rotation-deg': 'north' is neither 'auto' nor a number of degrees\n"),
    ("nan", "mavsurv: error: Invalid value for '--rotation-deg': 'nan' is not a finite number of degrees\n"),
])
def test_a_bad_rotation_is_one_line(tmp_path, value, line):
    area, _targets = _thin_site(tmp_path)
    res = build(["--area", str(area), "--cell-size-m", "10", "--rotation-deg", value], tmp_path / "x.yaml")
    assert (res.exit_code, res.stderr) == (2, line)


def test_circles_from_csv_and_kml_mark_their_cells_and_a_bare_point_is_no_zone(tmp_path):
    area, targets = _thin_site(tmp_path)
    h = np.radians(30)
    # a mast 200 m along the 40 m strip, 5 m from its edge: radius 8 + margin 1 reaches 2 cells of the near lane
    lat, lon, _ = pymap3d.enu2geodetic(200 * np.sin(h) - 35 * np.cos(h), 200 * np.cos(h) + 35 * np.sin(h), 0, 47, 8, 0)
    csv_zone = tmp_path / "mast.csv"
    csv_zone.write_text(f"lat,lon,name,radius_m\n{lat:.8f},{lon:.8f},mast,8\n")
    kml_zone = tmp_path / "mast.kml"
    kml_zone.write_text(f'<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><name>mast</name><ExtendedData>'
                        f'<Data name="radius_m"><value>8</value></Data></ExtendedData><Point><coordinates>'
                        f'{lon:.8f},{lat:.8f}</coordinates></Point></Placemark></kml>')
    other = tmp_path / "t2.csv"
    other.write_text("".join(targets.read_text().splitlines(keepends=True)[:2]) +
                     "".join(targets.read_text().splitlines(keepends=True)[3:]))  # drop the target at the mast
    maps = []
    for zone in (csv_zone, kml_zone):
        out = tmp_path / f"{zone.suffix[1:]}.yaml"
        res = build(["--area", str(area), "--no-fly", str(zone), "--targets", str(other), "--cell-size-m", "10",
                     "--margin-m", "1"], out)
        assert res.exit_code == 0, res.output
        maps.append(SurveyMap.from_yaml(out))
    assert maps[0].no_fly == maps[1].no_fly
    assert len(maps[0].no_fly) == maps[0].grid.n_cells - 38 * 2 + 2
    bare = tmp_path / "bare.csv"
    bare.write_text(f"lat,lon,name\n{lat:.8f},{lon:.8f},mast\n")
    res = build(["--area", str(area), "--no-fly", str(bare), "--targets", str(other), "--cell-size-m", "10"],
                tmp_path / "x.yaml")
    assert (res.exit_code, res.stderr) == (2, f"mavsurv: error: {bare}: feature 0 'mast' (line 2): a point is no "
                                              "no-fly zone (give it a radius_m to make a circle)\n")
