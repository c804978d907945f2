"""mavsurv: a MAVLink mission-planning bridge for surveillance drones.

One package per concept, layered top to bottom (enforced by import-linter, see
``pyproject.toml``): :mod:`~mavsurv.cli` > :mod:`~mavsurv.flight` >
:mod:`~mavsurv.link` | :mod:`~mavsurv.emulator` > :mod:`~mavsurv.wire` >
:mod:`~mavsurv.mission` > :mod:`~mavsurv.planning` > :mod:`~mavsurv.survey`.
The pure core (survey, planning, mission) imports neither pymavlink, mavsdk nor click.
"""

from __future__ import annotations

from mavsurv.errors import MavsurvError as MavsurvError
from mavsurv.mission.items import Mission as Mission
from mavsurv.mission.items import MissionItem as MissionItem
from mavsurv.planning.route import Route as Route
from mavsurv.survey.grid import GeoGrid as GeoGrid
from mavsurv.survey.survey_map import SurveyMap as SurveyMap
from mavsurv.survey.survey_map import Target as Target

__version__ = "0.1.0"
