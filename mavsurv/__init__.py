"""mavsurv: a MAVLink mission-planning bridge for surveillance drones.

The pure core (grid, map, MDP, learners, mission model, file formats) imports
neither pymavlink, mavsdk nor click; MAVLink I/O lives in ``mavsurv.link`` and
``mavsurv.emulator``; the CLI is ``mavsurv.cli``.
"""

from __future__ import annotations

from mavsurv.errors import MavsurvError as MavsurvError
from mavsurv.grid import GeoGrid as GeoGrid
from mavsurv.mission import Mission as Mission
from mavsurv.mission import MissionItem as MissionItem
from mavsurv.route import Route as Route
from mavsurv.survey_map import SurveyMap as SurveyMap
from mavsurv.survey_map import Target as Target

__version__ = "0.1.0"
