"""Take-off and landing pads: one cell per vehicle near the fleet's base (issue 19, item 6).

Every vehicle climbs and descends vertically over its own pad, so two vehicles' vertical
moves are never closer than the pads' spacing: with one shared base cell a vehicle climbing
and one descending there met at the same point (the 0 m event of docs/performance.md, "Fleet
flight").  :func:`fleet_pads` picks them: the base itself where it can be one (vehicle 1), then
the nearest cells to it (Euclidean, row-major on ties) that are

* inside the grid, neither no-fly nor a target cell, and with no no-fly cell among their
  eight neighbours (a pad's centre keeps at least a cell from every no-fly cell, more than
  the map's ``no_fly_margin_m``, which is below half a cell);
* reachable from the base over legal moves;
* at least :data:`PAD_SPACING_M` from every pad chosen before, and from every cell of ``avoid``
  (the plan passes its loops' cells: a vehicle looping past a pad while another lands there
  would meet its descent, and a landing cannot be held).

Pads are listed in ``fleet.json`` (``pads``, by system id) so that an operator places each real
drone on its own; the missions take off from and land at their vehicle's pad, and the
emulated fleet homes each vehicle there.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from mavsurv.survey.fleet_spec import HORIZONTAL_SEPARATION_M
from mavsurv.survey.grid import Cell, king_neighbours, reachable
from mavsurv.survey.survey_map import SurveyMap

PAD_SPACING_M = 2.0 * HORIZONTAL_SEPARATION_M
"""Least distance between two pads' centres: twice the horizontal separation, so that a vehicle
descending over its pad a few metres off centre (an autopilot's landing drift) stays separated."""


def pad_ok(survey_map: SurveyMap, cell: Cell) -> bool:
    """Whether ``cell`` can be a pad (module text: free, not a target, no no-fly neighbour)."""
    g = survey_map.grid
    if not g.contains(cell) or cell in survey_map.no_fly or cell in survey_map.target_cells:
        return False
    return not any(n in survey_map.no_fly for n in king_neighbours(cell) if g.contains(n))


def fleet_pads(survey_map: SurveyMap, base: Cell, vehicles: int, spacing_m: float = PAD_SPACING_M,
               avoid: Iterable[Cell] = ()) -> tuple[Cell, ...]:
    """One pad per vehicle (system id 1 first), the nearest to the base first (module text).

    Raises:
        ValueError: fewer than ``vehicles`` pads fit the map.
    """
    g = survey_map.grid
    size = g.cell_size_m
    reach = reachable(g, base, survey_map.no_fly)
    away = np.array(sorted(set(avoid)), dtype=np.float64).reshape(-1, 2)

    def far(c: Cell) -> bool:
        return not len(away) or float(np.hypot(away[:, 0] - c[0], away[:, 1] - c[1]).min()) * size >= spacing_m - 1e-9

    candidates = sorted((c for c in g.cells() if reach[c] and pad_ok(survey_map, c) and far(c)),
                        key=lambda c: (math.hypot(c[0] - base[0], c[1] - base[1]), c))
    pads: list[Cell] = []
    for c in candidates:
        if all(math.hypot(c[0] - p[0], c[1] - p[1]) * size >= spacing_m - 1e-9 for p in pads):
            pads.append(c)
            if len(pads) == vehicles:
                return tuple(pads)
    raise ValueError(f"only {len(pads)} take-off pads {spacing_m:g} m apart fit around base {list(base)} for "
                     f"{vehicles} vehicles")
