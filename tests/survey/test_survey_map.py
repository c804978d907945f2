"""Map loading and validation: every bad input names its field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from mavsurv.errors import MapError
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]

BASE = {
    "name": "t",
    "origin": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0},
    "cell_size_m": 20,
    "rows": 6,
    "cols": 6,
    "altitude_m": 30,
    "start": [0, 2],
    "end": [0, 0],
    "targets": [{"name": "gate", "cell": [2, 5]}, {"name": "yard", "cell": [4, 5]}],
    "horizon": 30,
}


def _with(**changes):
    d = yaml.safe_load(yaml.safe_dump(BASE))
    for k, v in changes.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


def test_all_bundled_maps_load() -> None:
    paths = sorted((ROOT / "missions").glob("*.yaml"))
    assert paths
    for p in paths:
        m = SurveyMap.from_yaml(p)
        assert m.n_targets >= 1
        assert SurveyMap.from_dict(m.to_dict()) == m


def test_paper_map_fields(paper_map) -> None:
    assert paper_map.grid.rows == paper_map.grid.cols == 6
    assert paper_map.start == (0, 2) and paper_map.end == (0, 0)
    assert paper_map.target_cells == ((2, 5), (4, 5), (4, 1))
    assert paper_map.horizon == 30


def test_target_by_latlon_snaps_to_nearest_cell() -> None:
    m = SurveyMap.from_dict(BASE)
    lat, lon = m.grid.grid_to_latlon(3.3, 1.8)
    d = _with(targets=[{"name": "tower", "lat_deg": lat, "lon_deg": lon}])
    assert SurveyMap.from_dict(d).targets[0].cell == (3, 2)


BAD = [
    ("missing origin", _with(origin=None), "origin"),
    ("missing rows", _with(rows=None), "rows"),
    ("string cell size", _with(cell_size_m="big"), "cell_size_m"),
    ("zero cell size", _with(cell_size_m=0), "cell_size_m"),
    ("negative rows", _with(rows=-2), "rows"),
    ("zero cols", _with(cols=0), "cols"),
    ("negative altitude", _with(altitude_m=-5), "altitude_m"),
    ("start equals end", _with(end=[0, 2]), "end"),
    ("target outside", _with(targets=[{"name": "x", "cell": [6, 1]}]), "targets[0].cell"),
    ("target latlon outside", _with(targets=[{"name": "x", "lat_deg": 47.5, "lon_deg": 8.6}]), "targets[0]"),
    ("target on no-fly", _with(no_fly=[[2, 5]]), "targets[0]"),
    ("unreachable target", _with(no_fly=[[1, 4], [1, 5], [2, 4], [3, 4], [3, 5]]), "targets[0]"),
    ("horizon too short", _with(horizon=1), "horizon"),
    ("zero horizon", _with(horizon=0), "horizon"),
    ("empty targets", _with(targets=[]), "targets"),
    ("bad start", _with(start=[0]), "start"),
    ("unknown field", _with(colour="red"), "colour"),
    ("latitude out of range", _with(origin={"lat_deg": 95.0, "lon_deg": 8.0}), "origin.lat_deg"),
    ("no-fly outside", _with(no_fly=[[9, 9]]), "no_fly[0]"),
    ("duplicate target cell", _with(targets=[{"name": "a", "cell": [2, 5]}, {"name": "b", "cell": [2, 5]}]),
     "targets[1]"),
]


@pytest.mark.parametrize(("label", "data", "field"), BAD, ids=[b[0] for b in BAD])
def test_bad_map_names_field(label: str, data: dict, field: str, tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(MapError) as info:
        SurveyMap.from_yaml(p)
    assert info.value.field == field, label
    assert f"field '{field}'" in str(info.value)
    assert str(p) in str(info.value)


def test_malformed_yaml(tmp_path: Path) -> None:
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\nrows: 3\n")
    with pytest.raises(MapError) as info:
        SurveyMap.from_yaml(p)
    assert info.value.field == "yaml"
    assert "line" in str(info.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(MapError, match="cannot read"):
        SurveyMap.from_yaml(tmp_path / "nope.yaml")
