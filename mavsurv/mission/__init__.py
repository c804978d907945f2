"""Missions: the item model (= MISSION_ITEM_INT), route -> mission building, geofences,
the file formats (.plan, .waypoints, GeoJSON, KML) and the mission plot.

Nothing here speaks MAVLink on a wire; :mod:`mavsurv.link` and :mod:`mavsurv.emulator` do.
"""

from __future__ import annotations

from mavsurv.mission import formats as formats
from mavsurv.mission.builder import LOOP_FOREVER as LOOP_FOREVER
from mavsurv.mission.builder import MissionOptions as MissionOptions
from mavsurv.mission.builder import build_mission as build_mission
from mavsurv.mission.builder import convert_autopilot as convert_autopilot
from mavsurv.mission.fence import fence_items as fence_items
from mavsurv.mission.items import AUTOPILOTS as AUTOPILOTS
from mavsurv.mission.items import Autopilot as Autopilot
from mavsurv.mission.items import MavCmd as MavCmd
from mavsurv.mission.items import MavFrame as MavFrame
from mavsurv.mission.items import MavMissionResult as MavMissionResult
from mavsurv.mission.items import Mission as Mission
from mavsurv.mission.items import MissionItem as MissionItem
from mavsurv.mission.items import MissionType as MissionType
