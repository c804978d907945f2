"""The bad-geodata corpus (tests/data/bad-geodata/): each file gives exit 2, exactly its lines, and no map.yaml."""

from __future__ import annotations

from pathlib import Path

import pymap3d
import pytest
from click.testing import CliRunner

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
B = "tests/data/bad-geodata"
S = "tests/data/sites"

# (file, the other options, the exact stderr lines)
CASES = [
    ("self-intersecting.geojson", ["--area", f"{B}/self-intersecting.geojson"],
     [f"{B}/self-intersecting.geojson: feature 0 'bow tie': self-intersecting polygon at "
      "(47.0008995, 8.0013148) lat, lon; --fix repairs it (shapely.make_valid)"]),
    ("empty.geojson", ["--area", f"{B}/empty.geojson"], [f"{B}/empty.geojson: the file is empty"]),
    ("no-polygon.geojson", ["--area", f"{B}/no-polygon.geojson"],
     [f"{B}/no-polygon.geojson: no polygon for the area (the file holds 1 point)"]),
    ("projected.geojson", ["--area", f"{B}/projected.geojson"],
     [f"{B}/projected.geojson: feature 0 'utm field': coordinates (500000, 5.2e+06) are not longitude/latitude "
      "degrees (a projected CRS? give WGS-84, or a Shapefile with its .prj)"]),
    ("too-large.geojson", ["--area", f"{B}/too-large.geojson"],
     [f"{B}/too-large.geojson: feature 0 'valley': the polygon is 60.0 km across; at most 50 km"]),
    ("zone-covers-area.geojson", ["--area", f"{S}/area.geojson", "--no-fly", f"{B}/zone-covers-area.geojson"],
     [f"{B}/zone-covers-area.geojson: feature 0 'control zone': the no-fly zones cover the whole area"]),
    ("swapped.csv", ["--area", f"{S}/area.geojson", "--targets", f"{B}/swapped.csv"],
     [f"{B}/swapped.csv: feature 1 'flipped' (line 3): (8.0003944, 47.0003598) lies outside the area, inside it "
      "only with latitude and longitude swapped (the file gives them the wrong way round?)"]),
    ("walled-off.csv", ["--area", f"{S}/area.geojson", "--no-fly", f"{S}/ring-zone.geojson",
                        "--targets", f"{B}/walled-off.csv", "--start", "47.0000899,8.0001315"],
     [f"{B}/walled-off.csv: feature 1 'pond' (line 3): unreachable from the start [1, 1] "
      "(the no-fly cells wall it off)"]),
    ("three-bad-targets.csv", ["--area", f"{S}/area.geojson", "--no-fly", f"{S}/ring-zone.geojson",
                               "--targets", f"{B}/three-bad-targets.csv"],
     [f"{B}/three-bad-targets.csv: feature 0 'far away' (line 2): (47.0044974, 8.0065747) lies outside the area",
      f"{B}/three-bad-targets.csv: feature 1 'in the wall' (line 3): lies inside the no-fly zone "
      f"{S}/ring-zone.geojson: feature 0 'ring wall'",
      f"{B}/three-bad-targets.csv: feature 3 'B' (line 5): shares the cell [17, 3] with "
      f"{B}/three-bad-targets.csv: feature 2 'A' (line 4)"]),
    ("network-link.kml", ["--area", f"{B}/network-link.kml"],
     [f"{B}/network-link.kml: a KML with a NetworkLink (https://example.org/zones.kml); save the linked shapes "
      "into the file (Google Earth: Save Place As)"]),
    ("no-document.kmz", ["--area", f"{B}/no-document.kmz"], [f"{B}/no-document.kmz: a KMZ with no document (no .kml inside)"]),
]


def test_the_corpus_is_complete():
    assert {p.name for p in (ROOT / B).iterdir()} == {c[0] for c in CASES}


@pytest.mark.parametrize(("name", "args", "lines"), CASES, ids=[c[0] for c in CASES])
def test_bad_geodata_gives_exactly_its_lines(name, args, lines, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "map.yaml"
    if "--targets" not in args:
        args = [*args, "--targets", f"{S}/targets.csv"]  # good targets: the line is the area's or the zones'
    res = CliRunner().invoke(main, ["site", "build", *args, "--cell-size-m", "10", "-o", str(out)])
    assert isinstance(res.exception, SystemExit), res.exception  # not a traceback
    assert res.exit_code == 2
    assert res.stdout == ""
    assert res.stderr == "".join(f"mavsurv: error: {line}\n" for line in lines)
    assert not out.exists()


def test_fix_repairs_a_self_intersecting_area(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    targets = tmp_path / "t.csv"
    # the bow tie is two triangles meeting at (100, 100) m east/north of (47, 8): two targets in the east one
    rows = [pymap3d.enu2geodetic(e, 100.0, 0.0, 47.0, 8.0, 0.0)[:2] for e in (140.0, 170.0)]
    targets.write_text("lat,lon\n" + "".join(f"{lat:.8f},{lon:.8f}\n" for lat, lon in rows))
    out = tmp_path / "map.yaml"
    res = CliRunner().invoke(main, ["site", "build", "--area", f"{B}/self-intersecting.geojson", "--fix",
                                    "--targets", str(targets), "--cell-size-m", "10", "--rotation-deg", "0",
                                    "--margin-m", "0", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert out.exists()
    text = out.read_text()
    assert "start:" in text and "targets:" in text


def test_no_targets_is_one_line_before_any_file_is_read(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    res = CliRunner().invoke(main, ["site", "build", "--area", f"{B}/empty.geojson", "--cell-size-m", "10",
                                    "-o", str(tmp_path / "m.yaml")])
    assert (res.exit_code, res.stderr) == (2, "mavsurv: error: --targets: objective patrol needs targets; give "
                                              "--targets FILE (GeoJSON/KML points, CSV lat,lon[,name,weight], "
                                              "QGC rally points)\n")
    one = tmp_path / "one.csv"
    one.write_text("lat,lon\n47.0003,8.0004\n")
    res = CliRunner().invoke(main, ["site", "build", "--area", f"{S}/area.geojson", "--targets", str(one),
                                    "--cell-size-m", "10", "-o", str(tmp_path / "m.yaml")])
    assert (res.exit_code, res.stderr) == (2, f"mavsurv: error: {one}: objective patrol needs at least 2 targets "
                                              "to make a loop; the file holds 1\n")


def test_margin_of_half_a_cell_is_refused_first(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    res = CliRunner().invoke(main, ["site", "build", "--area", f"{S}/area.geojson", "--cell-size-m", "10",
                                    "--margin-m", "5", "-o", str(tmp_path / "m.yaml")])
    assert (res.exit_code, res.stderr) == (2, "mavsurv: error: --margin-m 5 must be below half a cell (5 m)\n")
