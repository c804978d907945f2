"""Seeded random survey maps, for testing the planners on maps they have never seen."""

from __future__ import annotations

import numpy as np

from mavsurv.errors import MapError
from mavsurv.survey.survey_map import SurveyMap

_ORIGIN = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0}


def random_map(
    seed: int, *, rows: int = 6, cols: int = 6, n_targets: int = 3, max_no_fly: int = 4,
    horizon: int = 30, cell_size_m: float = 20.0,
) -> SurveyMap:
    """A valid random map: distinct start, end and targets, up to ``max_no_fly`` no-fly cells.

    Draws again (from the same generator) until the map validates, e.g. until
    every target is reachable.
    """
    rng = np.random.default_rng(seed)
    n_cells = rows * cols
    for _ in range(1000):
        n_nf = int(rng.integers(0, max_no_fly + 1))
        cells = rng.choice(n_cells, size=2 + n_targets + n_nf, replace=False)
        rc = [[int(c // cols), int(c % cols)] for c in cells]
        data = {
            "name": f"random-{rows}x{cols}-{seed}",
            "origin": dict(_ORIGIN), "cell_size_m": cell_size_m, "rows": rows, "cols": cols,
            "altitude_m": 30.0, "start": rc[0], "end": rc[1],
            "targets": [{"name": f"T{i + 1}", "cell": rc[2 + i]} for i in range(n_targets)],
            "no_fly": rc[2 + n_targets:], "horizon": horizon,
        }
        try:
            return SurveyMap.from_dict(data)
        except MapError:
            continue
    raise RuntimeError(f"no valid random map found for seed {seed}")  # pragma: no cover
