"""A planned route over a survey map, and its ``route.json`` file form.

``route.json`` is self-contained: it embeds the map (in its ``map.yaml``
mapping form) so that ``mavsurv export route.json`` needs nothing else.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

from mavsurv.errors import MapError, PlanFormatError
from mavsurv.survey.grid import Cell, move_allowed
from mavsurv.survey.survey_map import SurveyMap

ROUTE_FILE_VERSION = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class Route:
    """An ordered walk of grid cells from the map's start to (ideally) its end.

    Args:
        survey_map: the map the route belongs to.
        cells: visited cells in order, ``cells[0] == survey_map.start``; consecutive
            cells are a king move apart.
        method: the planner that produced it ("proposed", "paper", "scheduled", "exact", ...).
        seed: the seed used, or None.
        reward: the paper's episode reward earned by this route.
        optimal_reward: the exact optimum on this map, when known.
        iterations: learner environment steps used.
        extra: free-form metadata (e.g. learner history summary).
        loop_span: for a ``tour``/``patrol`` plan, ``(i0, i1)`` with ``cells[i0] == cells[i1]``:
            ``cells[i0..i1]`` is the patrol loop, flown after the take-off leg ``cells[..i0]``
            and before the return leg ``cells[i1..]`` (the mission repeats it with DO_JUMP).
    """

    survey_map: SurveyMap
    cells: tuple[Cell, ...]
    method: str = "unknown"
    seed: int | None = None
    reward: float = math.nan
    optimal_reward: float = math.nan
    iterations: int = 0
    extra: dict[str, Any] = field(default_factory=dict, compare=False)
    loop_span: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if not self.cells:
            raise ValueError("an empty route not understood.")
        if self.loop_span is not None:
            i0, i1 = self.loop_span
            if not (0 <= i0 < i1 < len(self.cells)) or self.cells[i0] != self.cells[i1]:
                raise ValueError(f"loop_span={self.loop_span} is not a closed stretch of the route.")
        if self.cells[0] != self.survey_map.start:
            raise ValueError(f"route starts at {self.cells[0]}, not at the map's start {self.survey_map.start}.")
        g = self.survey_map.grid
        for i, c in enumerate(self.cells):
            if not g.contains(c):
                raise ValueError(f"route cell {i} {c} is outside the grid.")
            if c in self.survey_map.no_fly:
                raise ValueError(f"route cell {i} {c} is a no-fly cell.")
            if not i:
                continue
            prev = self.cells[i - 1]
            move = (c[0] - prev[0], c[1] - prev[1])
            if max(abs(move[0]), abs(move[1])) != 1:
                raise ValueError(f"route cells {i - 1} and {i} are not a king move apart.")
            if not move_allowed(g, self.survey_map.no_fly, prev, move):
                raise ValueError(f"route cells {i - 1} {prev} and {i} {c}: the diagonal clips a no-fly cell's corner.")

    @property
    def reaches_end(self) -> bool:
        """Whether the route ends on the map's destination."""
        return self.cells[-1] == self.survey_map.end

    @property
    def targets_visited(self) -> tuple[str, ...]:
        """Names of the targets in order of first visit."""
        seen: list[str] = []
        for c in self.cells:
            t = self.survey_map.target_at(c)
            if t is not None and t.name not in seen:
                seen.append(t.name)
        return tuple(seen)

    @property
    def waypoints_latlon(self) -> list[tuple[float, float]]:
        """Cell centres (lat_deg, lon_deg) along the route."""
        g = self.survey_map.grid
        return [g.cell_to_latlon(c) for c in self.cells]

    @property
    def gap(self) -> float:
        """Relative gap to the optimum, ``1 - reward / optimal_reward``."""
        if not (math.isfinite(self.optimal_reward) and self.optimal_reward > 0):
            return math.nan
        return 1.0 - self.reward / self.optimal_reward

    # -- file form ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The JSON object written as ``route.json`` (and printed by ``plan --json``)."""
        return {
            "file_type": "mavsurv-route",
            "version": ROUTE_FILE_VERSION,
            "method": self.method,
            "seed": self.seed,
            "route": [list(c) for c in self.cells],
            "waypoints": [[lat, lon] for lat, lon in self.waypoints_latlon],
            "targets_visited": list(self.targets_visited),
            "reaches_end": self.reaches_end,
            "reward": _finite_or_none(self.reward),
            "optimal_reward": _finite_or_none(self.optimal_reward),
            "gap": _finite_or_none(self.gap),
            "iterations": self.iterations,
            "map": self.survey_map.to_dict(),
            **({"extra": self.extra} if self.extra else {}),
            **({"loop_span": list(self.loop_span)} if self.loop_span is not None else {}),
        }

    def to_json(self) -> str:
        """``route.json`` text."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_json(cls, text: str, path: str = "route.json") -> Route:
        """Parse ``route.json`` text; raises :class:`PlanFormatError`."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            msg = exc.msg.removesuffix(" at")  # json's "Unterminated string starting at"
            raise PlanFormatError(path, f"not valid JSON ({msg} at line {exc.lineno})") from None
        except RecursionError:
            raise PlanFormatError(path, "not a mavsurv route file (JSON nested too deeply)") from None
        if not isinstance(data, dict) or data.get("file_type") != "mavsurv-route":
            raise PlanFormatError(path, "not a mavsurv route file (file_type != 'mavsurv-route')")
        if data.get("version") != ROUTE_FILE_VERSION:
            raise PlanFormatError(path, f"route file version {data.get('version')!r} not supported")
        try:
            smap = SurveyMap.from_dict(data.get("map"), path=path)
        except MapError as exc:
            raise PlanFormatError(path, f"embedded map: field '{exc.field}': {exc.message}") from None
        cells_raw = data.get("route")
        if not isinstance(cells_raw, list) or not cells_raw:
            raise PlanFormatError(path, "'route' missing or empty")
        cells: list[Cell] = []
        for i, c in enumerate(cells_raw):
            if not (isinstance(c, list) and len(c) == 2 and all(isinstance(v, int) for v in c)):
                raise PlanFormatError(path, f"route cell {c!r} is not [row, col]", item=i)
            cells.append((c[0], c[1]))

        def num(key: str) -> float:
            v = data.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise PlanFormatError(path, f"'{key}' {v!r} is not a number or null")
            return math.nan if v is None else float(v)

        iterations = data.get("iterations", 0)
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
            raise PlanFormatError(path, f"'iterations' {iterations!r} is not a whole number >= 0")

        span = data.get("loop_span")
        if span is not None and not (
                isinstance(span, list) and len(span) == 2 and all(isinstance(v, int) for v in span)):
            raise PlanFormatError(path, f"'loop_span' {span!r} is not [first, last]")
        try:
            return cls(
                loop_span=None if span is None else (span[0], span[1]),
                survey_map=smap,
                cells=tuple(cells),
                method=str(data.get("method", "unknown")),
                seed=data.get("seed"),
                reward=num("reward"),
                optimal_reward=num("optimal_reward"),
                iterations=iterations,
                extra=data.get("extra", {}) or {},
            )
        except (ValueError, TypeError, OverflowError) as exc:
            raise PlanFormatError(path, str(exc).rstrip(".")) from None

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> Route:
        """Read a ``route.json`` file."""
        p = os.fspath(path)
        try:
            with open(p, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            raise PlanFormatError(p, f"cannot read: {exc.strerror or exc}") from None
        except UnicodeDecodeError as exc:
            raise PlanFormatError(p, f"not UTF-8 text at byte {exc.start} (corrupt?)") from None
        return cls.from_json(text, path=p)


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None
