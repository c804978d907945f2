"""map.yaml keeps the real shapes: they round-trip, give the no-fly cells, and a hand edit re-plans."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from mavsurv.errors import MapError
from mavsurv.survey import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
SITE = ROOT / "missions" / "sites"


@pytest.fixture(scope="module")
def built(hofmatt_yaml):
    return hofmatt_yaml


def test_the_built_map_keeps_the_shapes_and_no_cell_list(built):
    data = yaml.safe_load(built.read_text())
    assert "no_fly" not in data
    assert len(data["area"]["polygon"]) == 6 and "holes" not in data["area"]
    yard, mast = data["no_fly_zones"]
    assert len(yard["polygon"]) == 4 and len(yard["holes"]) == 1
    assert mast == {"name": "hofmatt-mast.plan feature 0",
                    "circle": {"lat_deg": 46.9354262, "lon_deg": 7.4820915, "radius_m": 45.0}}
    m = SurveyMap.from_yaml(built)
    assert len(m.no_fly) == 198 and m.shapes is not None and len(m.shapes.zones) == 2
    again = SurveyMap.from_dict(m.to_dict())
    assert again == m


def test_a_hand_edit_of_a_zone_changes_the_no_fly_cells(built, tmp_path):
    data = yaml.safe_load(built.read_text())
    m = SurveyMap.from_dict(data)
    data["no_fly_zones"] = data["no_fly_zones"][:1]  # the mast is taken down
    edited = SurveyMap.from_dict(data)
    freed = m.no_fly - edited.no_fly
    assert freed and not (edited.no_fly - m.no_fly)
    centre = m.grid.latlon_to_grid(46.9354262, 7.4820915)
    for r, c in freed:  # every freed cell lies within radius + margin + a cell diagonal of the mast
        assert ((r - centre[0]) ** 2 + (c - centre[1]) ** 2) ** 0.5 * 20 < 45 + 3 + 20 * 2 ** 0.5 / 2 + 1e-6
    data["no_fly_zones"][0]["polygon"] = data["no_fly_zones"][0]["polygon"][:2]
    with pytest.raises(MapError, match=r"field 'no_fly_zones\[0\]\.polygon': expected a list of 3 or more"):
        SurveyMap.from_dict(data)


@pytest.mark.parametrize(("edit", "line"), [
    (lambda d: d["no_fly_zones"][1]["circle"].update(radius_m=-1),
     "field 'no_fly_zones[1].circle': expected {lat_deg, lon_deg, radius_m > 0}"),
    (lambda d: d["area"]["polygon"][2].__setitem__(0, 95.0),
     "field 'area.polygon[2]': expected [lat, lon] in degrees, got [95.0, 7.4854608]"),
    (lambda d: d["area"]["polygon"][2].reverse(),
     "field 'area': not a valid polygon (Self-intersection[7.48471908754804 46.9355961639695])"),
    (lambda d: d.pop("area"), "field 'no_fly_zones': needs 'area' (the zones are judged against the area)"),
    (lambda d: d["no_fly_zones"].append({"name": "x"}),
     "field 'no_fly_zones[2]': expected {name, polygon: [[lat, lon], ...]} or {name, circle: {...}}"),
])
def test_bad_shapes_name_their_field(built, edit, line):
    data = yaml.safe_load(built.read_text())
    edit(data)
    with pytest.raises(MapError) as exc:
        SurveyMap.from_dict(data)
    assert str(exc.value) == line
