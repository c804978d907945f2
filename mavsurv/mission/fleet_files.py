"""``plan --out DIR`` for a fleet: every sortie's mission in every format, ``fleet.json`` and ``route.png``.

:func:`write_fleet_outputs` builds and checks every mission first (:func:`.fleet_missions`), renders
every file in memory, and only then writes them, each atomically: a sortie that makes no mission
leaves ``DIR`` as it was.  Files:

* ``NAME-d<slot>.plan|.waypoints|.geojson|.kml`` and the relief roles' ``NAME-s<j>-d<slot>.*``
  (names: :mod:`mavsurv.mission.fleet_missions`);
* ``fleet.json``: :meth:`FleetPlan.to_dict` (its ``stats`` without wall times; each of its ``pads``
  with its lat/lon, where an operator places that vehicle) plus two keys of its own, ``missions``
  (per sortie, in ``relief.sorties`` order: its file stem, laps, altitude, join wait) and
  ``survey_map`` (the map in its ``map.yaml`` form, so that ``show``, ``view`` and ``upload
  --fleet`` need nothing else);
* ``route.png``: each slot's loop in its own colour (:mod:`mavsurv.mission.fleet_plot`).

:func:`read_fleet_file` reads ``fleet.json`` back; :func:`schedule_lines` is ``mavsurv show fleet.json``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mavsurv import atomic
from mavsurv.errors import MapError, PlanFormatError
from mavsurv.mission import formats
from mavsurv.mission.builder import MissionOptions
from mavsurv.mission.fleet_missions import SortieMission, fleet_missions
from mavsurv.mission.preflight import Limits
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap

FLEET_FILE = "fleet.json"
#: Suffixes written per mission (the formats' own table).
MISSION_SUFFIXES: tuple[str, ...] = tuple(formats.FORMATS.values())


@dataclass(frozen=True, slots=True, kw_only=True)
class FleetFile:
    """``fleet.json`` read back.

    Attributes:
        plan: the fleet plan.
        survey_map: the embedded map (None in a ``plan --json`` document, which has none).
        missions: the ``missions`` entries (file stem per sortie), empty when absent.
        path: the file.
    """

    plan: FleetPlan
    survey_map: SurveyMap | None
    missions: tuple[dict[str, Any], ...]
    path: Path

    def mission_path(self, index: int, suffix: str = ".plan") -> Path:
        """The mission file of ``plan.sorties[index]`` beside ``fleet.json``."""
        for m in self.missions:
            if m.get("sortie") == index:
                return self.path.parent / f"{m['name']}{suffix}"
        raise PlanFormatError(str(self.path), f"no mission file recorded for sortie {index}")


def fleet_document(plan: FleetPlan, survey_map: SurveyMap, missions: list[SortieMission]) -> dict[str, Any]:
    """``fleet.json``'s content (see the module text)."""
    doc = plan.to_dict()
    doc["stats"] = reproducible_stats(doc["stats"])
    doc["missions"] = [
        {"sortie": i, "name": m.name, "sysid": m.sortie.sysid, "slot": m.sortie.slot, "role": m.sortie.role,
         "laps": m.laps, "altitude_m": m.altitude_m, "join_wait_s": round(m.wait_s, 3),
         "items": len(m.mission.items), "autopilot": m.mission.autopilot}
        for i, m in enumerate(missions)]
    doc["survey_map"] = survey_map.to_dict()
    for pad in doc["pads"]:  # where an operator places each vehicle
        pad["lat_deg"], pad["lon_deg"] = (round(x, 7) for x in survey_map.grid.cell_to_latlon(tuple(pad["cell"])))
    return doc


def reproducible_stats(stats: dict[str, Any]) -> dict[str, Any]:
    """The plan's stats without its wall times (``*time_s`` keys, also per solver): the file is reproducible."""
    def keep(d: Any) -> Any:
        if isinstance(d, dict):
            return {k: keep(v) for k, v in d.items() if not (isinstance(k, str) and k.endswith("time_s"))}
        return d

    return dict(keep(stats))


def write_fleet_outputs(plan: FleetPlan, survey_map: SurveyMap, out_dir: str | os.PathLike[str], *,
                        options: MissionOptions | None = None, limits: Limits | None = None,
                        png: bool = True, note: Callable[[str], None] | None = None) -> list[Path]:
    """Write the fleet's mission files, ``fleet.json`` and ``route.png`` into ``out_dir``; return the paths.

    ``note``: told each mission's builder notes (e.g. acceptance radii capped for the no-fly margin),
    as ``NAME: note``.

    Raises:
        InputError: a sortie that makes no mission (nothing is written).
    """
    missions = fleet_missions(plan, survey_map, options=options, limits=limits)
    if note is not None:
        for m in missions:
            for text in m.mission.notes:
                note(f"{m.name}: {text}")
    files: list[tuple[Path, str | bytes]] = []
    out = Path(out_dir)
    for m in missions:
        for fmt, suffix in formats.FORMATS.items():
            files.append((out / f"{m.name}{suffix}", formats.dumps(m.mission, fmt, survey_map)))
    doc = fleet_document(plan, survey_map, missions)
    files.append((out / FLEET_FILE, json.dumps(doc, indent=2, allow_nan=False) + "\n"))
    if png:
        from mavsurv.mission.fleet_plot import render_fleet_png

        files.append((out / "route.png", render_fleet_png(plan, survey_map, missions)))
    out.mkdir(parents=True, exist_ok=True)
    for path, data in files:
        if isinstance(data, bytes):
            atomic.write_bytes(path, data)
        else:
            atomic.write_text(path, data)
    return [p for p, _ in files]


def is_fleet_document(doc: Any) -> bool:
    """Whether a parsed JSON document is a fleet plan (``fleet.json`` or ``plan --json`` of a fleet)."""
    return isinstance(doc, dict) and "fleet_json_version" in doc


def read_fleet_file(path: str | os.PathLike[str]) -> FleetFile:
    """Read ``fleet.json`` (its map, when embedded, validated).

    Raises:
        PlanFormatError: unreadable, not a fleet file, or malformed (one line naming the file).
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise PlanFormatError(str(p), f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise PlanFormatError(str(p), f"not UTF-8 text at byte {exc.start}") from None
    except json.JSONDecodeError as exc:
        raise PlanFormatError(str(p), f"not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not is_fleet_document(doc):
        raise PlanFormatError(str(p), "not a fleet file (no fleet_json_version)")
    try:
        plan = FleetPlan.from_dict(doc)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        what = f"missing key {exc}" if isinstance(exc, KeyError) else str(exc)
        raise PlanFormatError(str(p), f"malformed fleet plan: {what}") from None
    smap = None
    if doc.get("survey_map") is not None:
        try:
            smap = SurveyMap.from_dict(doc["survey_map"], path=str(p))
        except MapError as exc:
            raise PlanFormatError(str(p), f"embedded map: field '{exc.field}': {exc.message}") from None
        _check_fits(p, plan, smap)
    raw = doc.get("missions") or []
    if not isinstance(raw, list) or not all(isinstance(m, dict) and isinstance(m.get("name"), str) for m in raw):
        raise PlanFormatError(str(p), "'missions' must be a list of {sortie, name, ...}")
    for m in raw:
        if Path(m["name"]).name != m["name"] or m["name"].startswith("."):
            raise PlanFormatError(str(p), f"mission name {m['name']!r} is not a plain file name")
    return FleetFile(plan=plan, survey_map=smap, missions=tuple(raw), path=p)


def _check_fits(p: Path, plan: FleetPlan, smap: SurveyMap) -> None:
    """Every loop and the base lie on the embedded map's grid, off its no-fly cells."""
    cells: list[tuple[str, Cell]] = [("base", plan.base), *((f"pads[{i}]", c) for i, c in enumerate(plan.pads))]
    cells += [(f"drones[{d.slot - 1}].loop", c) for d in plan.drones for c in d.loop]
    for what, c in cells:
        if not smap.grid.contains(c) or c in smap.no_fly:
            raise PlanFormatError(str(p), f"{what}: cell {list(c)} is off the map's grid or a no-fly cell")


def _where(smap: SurveyMap | None, cell: Cell) -> str:
    if smap is None:
        return f"[{cell[0]},{cell[1]}]"
    lat, lon = smap.grid.cell_to_latlon(cell)
    return f"[{cell[0]},{cell[1]}] ({lat:.7f}, {lon:.7f})"


def schedule_lines(ff: FleetFile) -> list[str]:
    """``mavsurv show fleet.json``: the fleet, its loops and who flies what, from when, handing over where."""
    plan, smap = ff.plan, ff.survey_map
    spec = plan.spec
    names = {int(m["sortie"]): m for m in ff.missions if isinstance(m.get("sortie"), int)}
    spares = f" + {spec.spares} spare{'s' if spec.spares != 1 else ''}" if spec.spares else ""
    gap = f"gap at most {plan.gap * 100:.1f} %" if math.isfinite(plan.gap) else "no finite gap"
    lines = [
        f"{ff.path}: {plan.map_name}, {plan.objective}, {spec.drones} drone{'s' if spec.drones != 1 else ''}"
        f"{spares}, endurance {spec.endurance_s:g} s, swap {spec.swap_s:g} s, layers {spec.layer_m:g} m apart",
        f"base {_where(smap, plan.base)}; speed {plan.speed_m_s:g} m/s, hold {plan.hold_s:g} s per target pass",
        *([f"take-off pads: {', '.join(f'sysid {i} {_where(smap, plan.pad_of(i))}' for i in spec.sysids())}"]
          if plan.pads else []),
        f"value: worst weighted time lag {plan.worst_weighted_time_lag_s:.1f} s by {plan.solver}; "
        f"lower bound {plan.lower_bound:.1f} s ({plan.bound_source}), {gap}",
        "",
        "loops:",
    ]
    for d in plan.drones:
        lines.append(f"  slot {d.slot}: {len(d.loop) - 1} moves, {d.loop_length_m:.0f} m, {d.loop_time_s:.1f} s "
                     f"per lap; targets {', '.join(d.targets) or 'none'}")
    lines += ["", f"schedule (one period of {plan.schedule_period_s:.1f} s, then it repeats):"]
    order = sorted(range(len(plan.sorties)), key=lambda i: (plan.sorties[i].takeoff_s, i))
    for i in order:
        s = plan.sorties[i]
        loop = plan.drones[s.slot - 1].loop
        n = len(loop) - 1
        m = names.get(i)
        what = _mission_words(m) if m else "no mission file"
        lines.append(f"  sysid {s.sysid} ({s.role}) slot {s.slot}: take-off {s.takeoff_s:.1f} s, "
                     f"land {s.land_s:.1f} s ({s.duration_s:.0f} s on the battery); {what}")
        lines.append(f"    joins at {s.join_s:.1f} s at loop index {s.join_index}: "
                     f"{_where(smap, loop[s.join_index % n])}")
        lines.append(f"    leaves at {s.leave_s:.1f} s at loop index {s.leave_index}: "
                     f"{_where(smap, loop[s.leave_index % n])}")
    handovers = _handovers(plan)
    if handovers:
        lines += ["", "handovers (one vehicle leaves a loop, the next joins it):"]
        for a, b in handovers:
            loop = plan.drones[a.slot - 1].loop
            cell = loop[a.leave_index % (len(loop) - 1)]
            lines.append(f"  slot {a.slot}: sysid {a.sysid} -> sysid {b.sysid} at {b.join_s:.1f} s, "
                         f"{_where(smap, cell)}")
    return lines


def _mission_words(m: dict[str, Any]) -> str:
    """``NAME, 2 laps at 35 m`` for a ``missions`` entry."""
    laps, alt = m.get("laps"), m.get("altitude_m")
    words = str(m["name"])
    if isinstance(laps, int):
        words += f", {laps} lap{'' if laps == 1 else 's'}"
    if isinstance(alt, (int, float)):
        words += f" at {alt:g} m"
    return words


def _handovers(plan: FleetPlan) -> list[tuple[Any, Any]]:
    """Consecutive sorties of one slot, the second joining where (and about when) the first leaves."""
    out = []
    for d in plan.drones:
        own = sorted((s for s in plan.sorties if s.slot == d.slot), key=lambda s: s.join_s)
        for a, b in zip(own, own[1:], strict=False):
            out.append((a, b))
    return out
