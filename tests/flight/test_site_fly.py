"""The bundled Hofmatt site flies its patrol on the emulator, real-shape fence enabled, and every track
point keeps the margin from the real area and zones (issue 20, "done when")."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import shapely
from click.testing import CliRunner
from shapely.geometry import shape

from mavsurv.cli import main
from mavsurv.survey import SurveyMap
from mavsurv.survey.site_cells import to_grid_frame

SITE = Path(__file__).resolve().parents[2] / "missions" / "sites"
pytestmark = pytest.mark.timeout(300)


def test_the_bundled_site_flies_its_patrol_keeping_the_margin(tmp_path):
    grid = tmp_path / "hofmatt.yaml"
    res = CliRunner().invoke(main, [
        "site", "build", "--area", str(SITE / "hofmatt-area.kml"), "--no-fly", str(SITE / "hofmatt-farmyard.geojson"),
        "--no-fly", str(SITE / "hofmatt-mast.plan"), "--targets", str(SITE / "hofmatt-targets.csv"),
        "--cell-size-m", "20", "--name", "hofmatt", "-o", str(grid)])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(main, ["fly", "--grid", str(grid), "--speedup", "100", "--out", str(tmp_path / "fly")])
    assert res.exit_code == 0, res.output
    assert "21 fence items" in res.stderr and "269 items reached" in res.stdout
    m = SurveyMap.from_yaml(grid)
    feats = json.loads((tmp_path / "fly" / "hofmatt-track.geojson").read_text())["features"]
    track = next(to_grid_frame(shapely.force_2d(shape(f["geometry"])), m.grid) for f in feats
                 if f["geometry"]["type"] == "LineString")
    assert len(track.coords) > 100
    area = to_grid_frame(m.shapes.area_lonlat(), m.grid)
    assert area.covers(track) and area.boundary.distance(track) >= m.no_fly_margin_m
    for z in m.shapes.zones:
        keep = m.no_fly_margin_m + (z.circle[2] if z.circle is not None else 0.0)
        assert to_grid_frame(z.lonlat(), m.grid).distance(track) >= keep
