"""``mavsurv view``'s input: a route, fleet, map or mission file read into a :class:`~.scene.Scene`."""

from __future__ import annotations

import json
from pathlib import Path

from mavsurv.errors import InputError
from mavsurv.mission import formats
from mavsurv.planning.route import Route
from mavsurv.survey.survey_map import SurveyMap
from mavsurv.view.fleet_scene import load_fleet_scene
from mavsurv.view.scene import MAP_SUFFIXES, Scene, scene_from_map, scene_from_mission, scene_from_route


def load_scene(path: str | Path) -> Scene:
    """A scene from a ``route.json``, a ``fleet.json``, a ``map.yaml`` or a mission file (``.plan``, ...).

    Raises:
        InputError: an unreadable or unknown file, in one line naming it.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in MAP_SUFFIXES:
        return scene_from_map(SurveyMap.from_yaml(p))
    if suffix == ".json":
        try:
            head = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{p}: cannot read: {exc}") from None
        kind = head.get("file_type") if isinstance(head, dict) else None
        if kind == "mavsurv-route":
            return scene_from_route(Route.read(p))
        if isinstance(head, dict) and "fleet_json_version" in head:
            return load_fleet_scene(p)
        raise InputError(f"{p}: not a route.json (file_type {kind!r}, expected 'mavsurv-route')")
    mission = formats.read(p)
    return scene_from_mission(mission, p.stem)
