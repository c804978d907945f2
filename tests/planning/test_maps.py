"""The bundled maps validate and have the advertised properties."""

from __future__ import annotations

from mavsurv.survey.survey_map import SurveyMap


def test_bundled_maps(bundled_maps: dict[str, SurveyMap]) -> None:
    assert {"paper-6x6", "nofly-6x6", "campus-10x10", "harbour-8x8"} <= set(bundled_maps)
    for name, m in bundled_maps.items():
        assert m.name == name
    assert bundled_maps["nofly-6x6"].no_fly
    campus = bundled_maps["campus-10x10"]
    assert (campus.grid.rows, campus.grid.cols, campus.n_targets) == (10, 10, 5)
    harbour = bundled_maps["harbour-8x8"]
    assert harbour.grid.rotation_deg == 30 and harbour.target_at((5, 7)) is not None
