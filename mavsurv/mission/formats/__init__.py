"""Mission files: QGC ``.plan``, ``QGC WPL 110`` (``.waypoints``), GeoJSON and KML.

Every format is a pure text transform (``dumps``/``loads``); :func:`write` and
:func:`read` add the file, chosen by suffix, and every write is atomic.
``.plan`` and ``.waypoints`` read back; GeoJSON and KML are exports.
``read`` also takes a ``route.json``, built into a mission with default
:class:`~mavsurv.mission.builder.MissionOptions`.
"""

from __future__ import annotations

import os
from pathlib import Path

from mavsurv.atomic import write_text
from mavsurv.errors import InputError, PlanFormatError
from mavsurv.mission.items import AUTOPILOTS, Autopilot, Mission
from mavsurv.survey.survey_map import SurveyMap

from . import geojson, kml, qgc_plan, wpl

FORMATS: dict[str, str] = {"plan": ".plan", "wpl": ".waypoints", "geojson": ".geojson", "kml": ".kml"}
"""Format name -> file suffix written."""
READABLE = ("plan", "wpl")
_SUFFIX_FORMAT = {".plan": "plan", ".waypoints": "wpl", ".txt": "wpl", ".geojson": "geojson", ".kml": "kml"}
#: Suffixes written: Mission Planner's ``.txt`` is read as WPL but never written (too easily another file).
_WRITE_FORMAT = {suffix: fmt for fmt, suffix in FORMATS.items()}


def format_for(path: str | os.PathLike[str]) -> str:
    """The format of a file name by its suffix.

    Raises:
        InputError: for a suffix mavsurv does not write.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in _SUFFIX_FORMAT:
        known = ", ".join(sorted(_SUFFIX_FORMAT))
        raise InputError(f"{os.fspath(path)}: unknown mission file suffix {suffix!r} (one of {known})")
    return _SUFFIX_FORMAT[suffix]


def dumps(mission: Mission, fmt: str, site: SurveyMap | None = None) -> str:
    """``mission`` as text in ``fmt`` ("plan", "wpl", "geojson", "kml").

    ``site``: the map the mission flies over; GeoJSON and KML then also hold its
    area, no-fly zones and targets (:mod:`.site_shapes`); the other formats ignore it.
    """
    if fmt == "plan":
        return qgc_plan.dumps(mission)
    if fmt == "wpl":
        return wpl.dumps(mission)
    if fmt == "geojson":
        return geojson.dumps(mission, site)
    if fmt == "kml":
        return kml.dumps(mission, site)
    raise InputError(f"format {fmt!r} not supported (one of {', '.join(FORMATS)})")


def loads(text: str, fmt: str, path: str = "<string>", autopilot: Autopilot | None = None) -> Mission:
    """Parse ``text`` in ``fmt`` ("plan" or "wpl").

    Args:
        text: the file's text.
        fmt: "plan" or "wpl".
        path: the file name, for messages.
        autopilot: numbering of the result; None keeps a .plan's own firmware and
            reads a .waypoints as ArduPilot (home at seq 0, as in the file).

    Raises:
        PlanFormatError: for a file that cannot be read.
    """
    if autopilot is not None and autopilot not in AUTOPILOTS:
        raise InputError(f"autopilot {autopilot!r} not supported (px4 or ardupilot)")
    if fmt == "plan":
        mission = qgc_plan.loads(text, path=path)
        if autopilot is not None:
            from mavsurv.mission.builder import convert_autopilot

            try:
                mission = convert_autopilot(mission, autopilot)
            except ValueError as exc:
                raise PlanFormatError(path, str(exc).rstrip(".")) from None
        return mission
    if fmt == "wpl":
        return wpl.loads(text, path=path, autopilot=autopilot or "ardupilot")
    raise PlanFormatError(path, f"{fmt} is an export format; mavsurv reads .plan, .waypoints and route.json")


def write(path: str | os.PathLike[str], mission: Mission, fmt: str | None = None,
          site: SurveyMap | None = None) -> Path:
    """Write ``mission`` to ``path`` atomically, in ``fmt`` or the format of its suffix (``site``: see :func:`dumps`).

    Raises:
        InputError: for a suffix that is not one of :data:`FORMATS` (``.txt`` included).
    """
    if fmt is None:
        suffix = Path(path).suffix.lower()
        if suffix not in _WRITE_FORMAT:
            known = ", ".join(_WRITE_FORMAT)
            raise InputError(f"{os.fspath(path)}: unknown mission file suffix {suffix!r} (one of {known})")
        fmt = _WRITE_FORMAT[suffix]
    text = dumps(mission, fmt, site)
    write_text(path, text)
    return Path(path)


def read(path: str | os.PathLike[str], autopilot: Autopilot | None = None) -> Mission:
    """Read a .plan, .waypoints (or .txt) or ``route.json`` file into a mission.

    Raises:
        PlanFormatError: for a file that cannot be read.
    """
    p = os.fspath(path)
    if Path(p).suffix.lower() == ".json":
        from mavsurv.mission.builder import MissionOptions, build_mission
        from mavsurv.planning.route import Route

        return build_mission(Route.read(p), MissionOptions(autopilot=autopilot or "px4"))
    fmt = format_for(p)
    try:
        with open(p, encoding="utf-8") as fh:
            text = fh.read()
    except UnicodeDecodeError as exc:
        raise PlanFormatError(p, f"not UTF-8 text at byte {exc.start} (corrupt?)") from None
    except OSError as exc:
        raise PlanFormatError(p, f"cannot read: {exc.strerror or exc}") from None
    try:
        return loads(text, fmt, path=p, autopilot=autopilot)
    except PlanFormatError:
        raise
    except InputError as exc:  # e.g. a renumbering the target autopilot cannot express
        raise PlanFormatError(p, str(exc).removeprefix(f"{p}: ")) from None


def export_all(mission: Mission, out_dir: str | os.PathLike[str], name: str,
               site: SurveyMap | None = None) -> list[Path]:
    """Write ``<name>.plan``, ``.waypoints``, ``.geojson`` and ``.kml`` into ``out_dir``; return the paths.

    ``site``: the map flown, whose area, zones and targets the GeoJSON and KML also hold.
    """
    out = Path(out_dir)
    return [write(out / f"{name}{suffix}", mission, fmt, site) for fmt, suffix in FORMATS.items()]


__all__ = ["FORMATS", "READABLE", "dumps", "export_all", "format_for", "loads", "read", "write"]
