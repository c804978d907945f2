"""The surveyed area: a geo-referenced grid of cells and the ``map.yaml`` that describes it.

:mod:`~mavsurv.survey.grid` maps cells to WGS-84 (pymap3d's tangent plane);
:mod:`~mavsurv.survey.survey_map` loads and validates ``map.yaml``;
:mod:`~mavsurv.survey.random_maps` makes seeded random maps for tests and benchmarks.
"""

from __future__ import annotations

from mavsurv.survey.grid import KING_MOVES as KING_MOVES
from mavsurv.survey.grid import Cell as Cell
from mavsurv.survey.grid import GeoGrid as GeoGrid
from mavsurv.survey.grid import king_distance_grid as king_distance_grid
from mavsurv.survey.grid import king_distances as king_distances
from mavsurv.survey.grid import move_allowed as move_allowed
from mavsurv.survey.grid import move_table as move_table
from mavsurv.survey.grid import reachable as reachable
from mavsurv.survey.random_maps import random_map as random_map
from mavsurv.survey.survey_map import SurveyMap as SurveyMap
from mavsurv.survey.survey_map import Target as Target
