"""The old plan a re-plan starts from (``mavsurv plan --warm-start OLD/route.json``): reading, checking, repairing.

A ``tour``/``patrol`` ``route.json`` (written by ``plan --out``) carries, besides
the loop, a ``warm_start`` record (:func:`warm_record`): the visit order by
target *name* (repeats included: the patrol's extra passes), the 1-tree bound's
node multipliers ``π`` by name (:mod:`.multipliers`; metres for a tour,
seconds for a patrol) and the loop's legs.  A file without the record (an older
mavsurv) still gives its visit order, read off the loop's cells.

:func:`read_warm_start` sorts what it is given into three cases (``docs/replan.md``):

* not a ``route.json`` at all (not JSON, no ``file_type: mavsurv-route``, another
  version, a damaged embedded map): :class:`~mavsurv.errors.PlanFormatError`, an
  input error (exit 2), raised before any planning;
* a ``route.json`` that cannot be *used* (it cannot be read from disk, it is a
  ``route`` objective's file, or its grid differs: size, cell size, origin or
  rotation): :attr:`WarmStart.problem` says why in one sentence; the planner
  plans cold and the CLI says so on one ``mavsurv: warning:`` line;
* a usable one: :func:`repaired_sequence` maps its visit order onto the new
  map's targets by name (a moved target keeps its place in the order, a removed
  one is dropped, an added one goes in at its cheapest place) and :mod:`.replan`
  plans from it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from mavsurv.errors import PlanFormatError
from mavsurv.planning.route import Route
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap

if TYPE_CHECKING:
    from mavsurv.planning.patrol.lp_bound import BoundMemory
    from mavsurv.planning.patrol.plan import LoopPlan

FloatArray = npt.NDArray[np.float64]
RECORD_KEY = "warm_start"
"""The key of the warm-start record inside ``route.json``'s ``extra``."""


@dataclass(frozen=True, slots=True, kw_only=True)
class WarmStart:
    """What a re-plan can reuse of an old plan.

    Args:
        path: the file read.
        problem: "" when usable, else why not (one sentence, for the warning line).
        old_map: the map the old plan was made for (None when the file could not be read).
        objective: the old plan's objective.
        visits: its visit order, target names (repeats: extra patrol passes).
        multipliers: 1-tree multipliers by target name ({} when none were saved).
        multipliers_unit: "m" (a tour's legs) or "s" (a patrol's leg times).
        legs: old loop legs, (from cell, to cell) -> the cells flown (ends included).
        leg_costs: the old move graph's terminal distances (None when not saved), rows in
            the old map's order: targets, start, end.
        leg_hold_m: the hold (metres) those distances carry on every move into a target.
        pass_record: what the old plan's pass-count learner learned (:func:`.pass_seed.read_record`),
            None when the file has none; ``pass_note`` then says why, for the line that the re-plan
            learns its passes cold.
        bound_memory: the old patrol bound's cut sets and window multipliers by target name
            (:func:`bound_record`; None: none saved).
    """

    path: str
    problem: str = ""
    old_map: SurveyMap | None = None
    objective: str = ""
    visits: tuple[str, ...] = ()
    multipliers: dict[str, float] = field(default_factory=dict)
    multipliers_unit: str = ""
    legs: dict[tuple[Cell, Cell], tuple[Cell, ...]] = field(default_factory=dict, repr=False)
    leg_costs: FloatArray | None = field(default=None, repr=False)
    leg_hold_m: float = 0.0
    pass_record: dict[str, Any] | None = field(default=None, repr=False)
    pass_note: str = "it has no pass-learner record (the old plan ran none, or an older mavsurv wrote it)"
    bound_memory: dict[str, Any] | None = field(default=None, repr=False)

    def old_rows(self, survey_map: SurveyMap) -> list[int]:
        """Per terminal of ``survey_map`` (targets, start, end), its row in :attr:`leg_costs` (-1: none).

        A target keeps its row when a target of the same name stood on the same cell.
        """
        assert self.old_map is not None
        old = self.old_map
        k = old.n_targets
        at = {(t.name, t.cell): i for i, t in enumerate(old.targets)}
        rows = [at.get((t.name, t.cell), -1) for t in survey_map.targets]
        rows.append(k if survey_map.start == old.start else -1)
        rows.append(k + 1 if survey_map.end == old.end else -1)
        return rows

    def problem_for(self, survey_map: SurveyMap, objective: str) -> str:
        """Why this old plan cannot seed a plan of ``survey_map``'s ``objective`` ("" when it can)."""
        if self.problem:
            return self.problem
        assert self.old_map is not None
        if objective not in ("tour", "patrol"):
            return f"--warm-start re-plans the tour and patrol objectives, not {objective}"
        old, new = self.old_map.grid, survey_map.grid
        for what, a, b in (("rows", old.rows, new.rows), ("cols", old.cols, new.cols),
                           ("cell size", old.cell_size_m, new.cell_size_m),
                           ("origin latitude", old.lat_deg, new.lat_deg),
                           ("origin longitude", old.lon_deg, new.lon_deg),
                           ("origin altitude", old.alt_m, new.alt_m),
                           ("rotation", old.rotation_deg, new.rotation_deg)):
            if a != b:
                return f"its grid differs ({what} {a:g} in the old plan, {b:g} in the new map)"
        names = {t.name for t in survey_map.targets}
        if not any(v in names for v in self.visits):
            return "none of its targets is on the new map"
        return ""

    def bound_memory_for(self, survey_map: SurveyMap) -> BoundMemory | None:
        """The old patrol bound's memory on ``survey_map``'s targets (by name; None when none was saved).

        A cut set keeps the targets still on the map (a moved one too; an added one is in none); a
        window level keeps its weight's multipliers, an added target's at 0.  Any of this only starts
        the bound elsewhere: every cut set and every multiplier gives a valid bound.
        """
        from mavsurv.planning.patrol.lp_bound import BoundMemory

        if self.bound_memory is None:
            return None
        idx = {t.name: i for i, t in enumerate(survey_map.targets)}
        sets = tuple(frozenset(idx[n] for n in names if n in idx) for names in self.bound_memory["cut_sets"])
        windows = {}
        for lev in self.bound_memory["windows"]:
            pi = np.zeros(len(idx) + 1)
            pi[0] = lev["dummy"]
            for name, x in lev["multipliers"].items():
                if name in idx:
                    pi[1 + idx[name]] = x
            windows[float(lev["weight"])] = pi
        return BoundMemory(cut_sets=sets, windows=windows)

    def multipliers_for(self, survey_map: SurveyMap, unit: str) -> FloatArray | None:
        """Start multipliers for ``survey_map``'s targets, None when none were saved in ``unit``.

        A target keeps its multiplier by name (a moved one too: measured on 5 seeds × 2 objectives,
        starting a moved target at 0 instead left one bound 0.04 % below the cold one, keeping it
        none below 0.005 %); an added one starts at 0.
        """
        if not self.multipliers or self.multipliers_unit != unit:
            return None
        return np.array([self.multipliers.get(t.name, 0.0) for t in survey_map.targets], dtype=np.float64)


def read_warm_start(path: str) -> WarmStart:
    """Read an old ``route.json`` (see the module text for what is an error and what a warning).

    Raises:
        PlanFormatError: the file is not a mavsurv ``route.json`` (exit 2).
    """
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise PlanFormatError(path, "no such file (--warm-start takes the route.json of `plan --out DIR`)") from None
    except OSError as exc:
        return WarmStart(path=path, problem=f"it cannot be read ({exc.strerror or exc})")
    except UnicodeDecodeError:
        raise PlanFormatError(path, "not a mavsurv route.json (not UTF-8 text)") from None
    return warm_from_text(text, path)


def warm_from_plan(lp: LoopPlan, path: str = "(the plan in memory)") -> WarmStart:
    """The warm start a ``route.json`` of ``lp`` gives (the same JSON round trip as ``plan --out``)."""
    doc = lp.route.to_dict()
    doc["extra"] = {**lp.to_dict(), RECORD_KEY: warm_record(lp)}
    return warm_from_text(json.dumps(doc, allow_nan=False), path)


def warm_from_text(text: str, path: str) -> WarmStart:
    """:func:`read_warm_start` of a file's text."""
    route = Route.from_json(text, path=path)  # PlanFormatError: not a route.json at all
    extra = route.extra if isinstance(route.extra, dict) else {}
    objective = str(extra.get("objective") or route.survey_map.objective)
    if objective not in ("tour", "patrol") or route.loop_span is None:
        return WarmStart(path=path, problem=f"it is a plan of the {objective} objective, not a loop",
                         old_map=route.survey_map, objective=objective)
    i0, i1 = route.loop_span
    loop = route.cells[i0:i1 + 1]
    rec = extra.get(RECORD_KEY)
    try:
        visits, mult, unit = _record(rec) if isinstance(rec, dict) else (_visits_of(route.survey_map, loop), {}, "")
        legs = _split_legs(route.survey_map, loop, visits)
        costs, hold_m = _leg_costs(rec, route.survey_map.n_targets + 2) if isinstance(rec, dict) else (None, 0.0)
        passes = _pass_record(rec, route.survey_map)
        bounds = _bound_record(rec.get("bound_memory") if isinstance(rec, dict) else None)
    except (TypeError, ValueError, KeyError) as exc:
        return WarmStart(path=path, problem=f"its warm-start record is damaged ({exc})", old_map=route.survey_map,
                         objective=objective)
    return WarmStart(path=path, old_map=route.survey_map, objective=objective, visits=visits, multipliers=mult,
                     multipliers_unit=unit, legs=legs, leg_costs=costs, leg_hold_m=hold_m, bound_memory=bounds,
                     **passes)


def _pass_record(rec: Any, smap: SurveyMap) -> dict[str, Any]:
    """The ``pass_record``/``pass_note`` fields of a warm-start record ({}: it has none)."""
    from mavsurv.planning.patrol.pass_seed import RECORD_KEY as PASS_KEY
    from mavsurv.planning.patrol.pass_seed import read_record

    if not isinstance(rec, dict) or PASS_KEY not in rec:
        return {}
    got, note = read_record(rec[PASS_KEY])
    if got is not None and set(got["passes"]) != {t.name for t in smap.targets}:
        raise ValueError("the pass-learner record's targets are not the old map's")
    return {"pass_record": got, "pass_note": note}


def _bound_record(raw: Any) -> dict[str, Any] | None:
    """A ``bound_memory`` record checked (ValueError: damaged; None: there is none)."""
    if raw is None:
        return None
    sets, windows = raw["cut_sets"], raw["windows"]
    if not isinstance(sets, list) or not all(isinstance(s, list) and all(isinstance(n, str) for n in s) for s in sets):
        raise ValueError("'cut_sets' is not a list of lists of target names")
    if not isinstance(windows, list) or not all(isinstance(lev, dict) and isinstance(lev.get("multipliers"), dict)
                                                 for lev in windows):
        raise ValueError("'windows' is not a list of window levels")
    for lev in windows:
        nums = [lev["weight"], lev["dummy"], *lev["multipliers"].values()]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in nums):
            raise ValueError("a window level of 'bound_memory' is not numbers")
    return {"cut_sets": sets, "windows": windows}


def bound_record(memory: BoundMemory, names: Sequence[str]) -> dict[str, Any]:
    """A plan's :class:`.lp_bound.BoundMemory` as JSON, by target name (read by :meth:`WarmStart.bound_memory_for`)."""
    return {"cut_sets": [sorted(names[i] for i in s) for s in memory.cut_sets],
            "windows": [{"weight": theta, "dummy": float(pi[0]),
                         "multipliers": {n: float(pi[1 + i]) for i, n in enumerate(names) if pi[1 + i] != 0.0}}
                        for theta, pi in sorted(memory.windows.items())]}


def _leg_costs(rec: dict[str, Any], n: int) -> tuple[FloatArray | None, float]:
    raw = rec.get("leg_costs")
    if raw is None:
        return None, 0.0
    arr = np.asarray(raw, dtype=np.float64)  # ValueError/TypeError: damaged
    hold = rec.get("leg_hold_m", 0.0)
    if arr.shape != (n, n) or not np.all(np.isfinite(arr)) or np.any(arr < 0) or not isinstance(hold, (int, float)):
        raise ValueError("'leg_costs' is not the terminals' distance matrix")
    return arr, float(hold)


def _record(rec: dict[str, Any]) -> tuple[tuple[str, ...], dict[str, float], str]:
    visits = rec["visits"]
    if not isinstance(visits, list) or not visits or not all(isinstance(v, str) for v in visits):
        raise ValueError("'visits' is not a list of target names")
    mult = rec.get("multipliers") or {}
    if not isinstance(mult, dict) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                             and math.isfinite(v) for v in mult.values()):
        raise ValueError("'multipliers' is not a name -> number table")
    unit = str(rec.get("multipliers_unit", ""))
    return tuple(visits), {str(k): float(v) for k, v in mult.items()}, unit


def _visits_of(smap: SurveyMap, loop: Sequence[Cell]) -> tuple[str, ...]:
    """The visit order read off a loop's cells (every pass over a target cell)."""
    by_cell = {t.cell: t.name for t in smap.targets}
    return tuple(by_cell[c] for c in loop[:-1] if c in by_cell)


def _split_legs(smap: SurveyMap, loop: Sequence[Cell], visits: Sequence[str]) -> dict[tuple[Cell, Cell],
                                                                                     tuple[Cell, ...]]:
    """The loop's cells cut at the visits, in order: leg (from, to) -> its cells; {} when they do not align."""
    cell_of = {t.name: t.cell for t in smap.targets}
    if not visits or any(v not in cell_of for v in visits) or loop[0] != cell_of[visits[0]]:
        return {}
    legs: dict[tuple[Cell, Cell], tuple[Cell, ...]] = {}
    pos = 0
    for k in range(len(visits)):
        a, b = cell_of[visits[k]], cell_of[visits[(k + 1) % len(visits)]]
        try:
            end = loop.index(b, pos + 1)
        except ValueError:
            return {}
        legs.setdefault((a, b), tuple(loop[pos:end + 1]))
        pos = end
    return legs if pos == len(loop) - 1 else {}


def warm_record(lp: LoopPlan) -> dict[str, Any]:
    """The ``warm_start`` record of a plan: its visit order by name, its bound's multipliers, its leg costs.

    Floats are written in full (``json`` round-trips them exactly), so a re-plan of an
    unchanged map reuses exactly the costs a cold plan computes.
    """
    names = [t.name for t in lp.route.survey_map.targets]
    rec: dict[str, Any] = {"visits": [names[i] for i in lp.visits]}
    if lp.multipliers is not None:
        rec["multipliers"] = {n: float(p) for n, p in zip(names, lp.multipliers, strict=True)}
        rec["multipliers_unit"] = "m" if lp.objective == "tour" else "s"
    if lp.leg_costs is not None:
        rec["leg_hold_m"] = 0.0 if lp.objective == "tour" else lp.hold_s * lp.speed_m_s
        rec["leg_costs"] = [[float(x) for x in row] for row in lp.leg_costs]
    if lp.bound_memory is not None:
        rec["bound_memory"] = bound_record(lp.bound_memory, names)
    if lp.pass_memory is not None:
        from mavsurv.planning.patrol.pass_seed import RECORD_KEY as PASS_KEY
        from mavsurv.planning.patrol.pass_seed import memory_record

        rec[PASS_KEY] = memory_record(lp.pass_memory, names)
    return rec


@dataclass(frozen=True, slots=True, kw_only=True)
class Repair:
    """An old visit order mapped onto a new map (a moved target is re-inserted at its cheapest place).

    Args:
        seq: the new visit sequence (target indices of the new map, cyclic).
        kept: old targets still on the map; ``dropped``: removed ones; ``added``: new ones inserted.
        moved: targets on another cell than in the old plan.
    """

    seq: tuple[int, ...]
    kept: int
    dropped: tuple[str, ...]
    added: tuple[str, ...]
    moved: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """The ``stats.warm_start`` keys."""
        return {"kept": self.kept, "dropped": list(self.dropped), "added": list(self.added),
                "moved": list(self.moved)}


def repaired_sequence(warm: WarmStart, survey_map: SurveyMap, cost: FloatArray, *, once: bool) -> Repair:
    """The old visit order on the new map: removed targets dropped, added ones at their cheapest place.

    Args:
        warm: the old plan.
        survey_map: the new map.
        cost: the new map's ``K × K`` leg costs.
        once: keep only each target's first pass (a tour); else keep the repeats (a patrol).
    """
    assert warm.old_map is not None
    names = [t.name for t in survey_map.targets]
    index = {n: i for i, n in enumerate(names)}
    old_cells = {t.name: t.cell for t in warm.old_map.targets}
    moved = {i for i, t in enumerate(survey_map.targets) if t.name in old_cells and old_cells[t.name] != t.cell}
    seq: list[int] = []
    for v in warm.visits:
        i = index.get(v)
        if i is None or i in moved or (once and i in seq):
            continue
        if seq and seq[-1] == i:  # two passes in a row after a removal: one pass
            continue
        seq.append(i)
    while len(seq) > 1 and seq[-1] == seq[0]:
        seq.pop()
    present = set(seq)
    added = [i for i in range(len(names)) if i not in present]
    for a in added:  # cheapest insertion (added and moved targets), in file order
        if len(seq) < 2:
            seq.append(a)
            continue
        s = np.asarray(seq)
        nxt = np.roll(s, -1)
        delta = cost[s, a] + cost[a, nxt] - cost[s, nxt]
        p = int(np.argmin(delta))
        seq.insert(p + 1, a)
    z = seq.index(0)
    seq = seq[z:] + seq[:z]
    old_names = {t.name for t in warm.old_map.targets}
    return Repair(seq=tuple(seq), kept=sum(1 for n in names if n in old_names),
                  dropped=tuple(sorted(old_names - set(names))),
                  added=tuple(names[i] for i in added if i not in moved), moved=tuple(names[i] for i in sorted(moved)))

