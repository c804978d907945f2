"""The surveillance map: a geo-referenced grid with start, end, targets and no-fly cells.

``SurveyMap.from_yaml(path)`` reads and validates a ``map.yaml`` (format in
``docs/map-format.md``); every problem raises :class:`~mavsurv.errors.MapError`
naming the field.  ``to_dict()`` gives back a plain mapping (the form embedded
in ``route.json``) that ``from_dict`` reads again.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from mavsurv.errors import MapError
from mavsurv.survey.fleet_spec import FleetSpec, read_fleet
from mavsurv.survey.grid import Cell, GeoGrid, king_distance_grid, reachable
from mavsurv.survey.map_fields import (
    OBJECTIVES,
    DuplicateKeyError,
    StrictLoader,
    cell_field,
    get_field,
    int_field,
    num_field,
    read_objective,
    read_weight,
)
from mavsurv.survey.site_shapes import SiteShapes, read_shapes

DEFAULT_HORIZON = 30
"""The paper's N_TS (Table I)."""
DEFAULT_NO_FLY_MARGIN_M = 2.0
"""How far every flown segment stays outside every no-fly cell (``no_fly_margin_m``), metres."""

_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")

MIN_CELL_SIZE_M = 0.5
"""Smallest cell: finer than a GNSS fix can tell apart (and than the 1e-7 degree of a waypoint makes sense)."""
MAX_GRID_EXTENT_M = 50_000.0
"""Longest grid side: beyond it the flat tangent-plane grid and a small drone's range both stop making sense."""
MAX_CELLS = 12_500_000
"""Most cells in a map: half the route planner's state limit (mavsurv.planning.limits.MAX_STATES, each cell
is at least 2 states), so a larger map could never be planned; refused before its arrays are allocated."""


MAX_ROUTE_TARGETS = 16
"""Targets the dense ``route`` table can hold (it has ``2^targets`` masks)."""
MAX_LOOP_TARGETS = 200
"""Targets a ``tour`` or ``patrol`` map may have."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Target:
    """A surveillance target snapped to a grid cell."""

    name: str
    cell: Cell
    weight: float = 1.0

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("target name '' not understood.")
        if not (math.isfinite(self.weight) and self.weight > 0):
            raise ValueError(f"target weight={self.weight} not understood.")


@dataclass(frozen=True, slots=True, kw_only=True)
class SurveyMap:
    """A validated surveillance map.

    Args:
        name: short name, used for output file names.
        grid: the geo-referenced grid.
        altitude_m: flight altitude above home.
        start: the start cell (take-off).
        end: the destination cell (landing).
        targets: targets in file order; the paper's visited mask has bit i for targets[i].
        no_fly: cells the drone may not enter.
        horizon: the episode length N_TS in actions.
        no_fly_margin_m: distance every flown segment keeps from every no-fly cell
            (and inside the grid edge), >= 0 and below half a cell.
        objective: "route" (default), "tour" or "patrol" (:data:`OBJECTIVES`).  For tour and
            patrol ``end`` may equal ``start`` (the map gave none: the drone lands where it
            took off) and ``horizon`` is not used.
    """

    name: str
    grid: GeoGrid
    altitude_m: float
    start: Cell
    end: Cell
    targets: tuple[Target, ...]
    no_fly: frozenset[Cell] = field(default_factory=frozenset)
    horizon: int = DEFAULT_HORIZON
    no_fly_margin_m: float = DEFAULT_NO_FLY_MARGIN_M
    source: str | None = field(default=None, compare=False)
    """The file it was read from, for error messages (None when built in code)."""
    objective: str = "route"
    shapes: SiteShapes | None = None
    """The real area and zones (``area``, ``no_fly_zones``); their cells are in ``no_fly``."""
    fleet: FleetSpec | None = None
    """The ``fleet:`` block (issue 19): several drones patrol the map; None for one drone."""

    def __post_init__(self) -> None:
        _validate(self, None)

    # -- derived ---------------------------------------------------------------
    @property
    def n_targets(self) -> int:
        """Number of targets (the paper's N_T)."""
        return len(self.targets)

    @property
    def target_cells(self) -> tuple[Cell, ...]:
        """Target cells in file order."""
        return tuple(t.cell for t in self.targets)

    def target_at(self, cell: Cell) -> Target | None:
        """The target on ``cell``, if any."""
        for t in self.targets:
            if t.cell == cell:
                return t
        return None

    # -- (de)serialisation ---------------------------------------------------------
    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str], *, objective: str | None = None) -> SurveyMap:
        """Read and validate a ``map.yaml`` (``objective`` overrides the file's)."""
        p = os.fspath(path)
        try:
            with open(p, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            raise MapError("file", f"cannot read: {exc.strerror or exc}", p) from None
        except UnicodeDecodeError as exc:
            raise MapError("file", f"not UTF-8 text (byte {exc.start})", p) from None
        return cls.from_yaml_text(text, path=p, objective=objective)

    @classmethod
    def from_yaml_text(cls, text: str, path: str | None = None, *, objective: str | None = None) -> SurveyMap:
        """Parse and validate map YAML text."""
        try:
            data = yaml.load(text, Loader=StrictLoader)  # a SafeLoader subclass: safe
        except DuplicateKeyError as exc:
            lines = f"on line {exc.line}" if exc.line == exc.first_line else f"lines {exc.first_line} and {exc.line}"
            raise MapError(exc.key, f"given twice ({lines})", path) from None
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            problem = getattr(exc, "problem", None)
            raise MapError("yaml", f"malformed YAML{where}" + (f": {problem}" if problem else ""), path) from None
        except RecursionError:
            raise MapError("yaml", "nested too deeply", path) from None
        return cls.from_dict(data, path=path, objective=objective)

    @classmethod
    def from_dict(cls, data: Any, path: str | None = None, *, objective: str | None = None) -> SurveyMap:
        """Build a map from the mapping form of ``map.yaml`` (``objective`` overrides its own)."""
        if data is None:
            raise MapError("(top level)", "the file is empty", path)
        if not isinstance(data, Mapping):
            raise MapError("(top level)", "expected a mapping of fields", path)
        known = {
            "name", "origin", "cell_size_m", "rows", "cols", "rotation_deg", "altitude_m",
            "start", "end", "targets", "no_fly", "horizon", "description", "objective",
            "no_fly_margin_m", "area", "no_fly_zones", "fleet",
        }
        unknown = sorted(set(map(str, data)) - known)
        if unknown:
            raise MapError(unknown[0], "unknown field", path)

        name = get_field(data, "name", str, path)
        origin = data.get("origin")
        if not isinstance(origin, Mapping):
            raise MapError("origin", "missing or not a mapping {lat_deg, lon_deg, alt_m}", path)
        lat = num_field(origin, "lat_deg", path, prefix="origin.")
        lon = num_field(origin, "lon_deg", path, prefix="origin.")
        alt = num_field(origin, "alt_m", path, prefix="origin.", default=0.0)
        if not -90.0 < lat < 90.0:
            raise MapError("origin.lat_deg", f"{lat} is not a latitude in (-90, 90)", path)
        if not -180.0 <= lon <= 180.0:
            raise MapError("origin.lon_deg", f"{lon} is not a longitude in [-180, 180]", path)
        cell_size = num_field(data, "cell_size_m", path)
        rows = int_field(data, "rows", path)
        cols = int_field(data, "cols", path)
        _check_size(cell_size, rows, cols, path)
        rotation = num_field(data, "rotation_deg", path, default=0.0)
        altitude = num_field(data, "altitude_m", path)
        if altitude <= 0:
            raise MapError("altitude_m", f"must be positive, got {altitude}", path)
        horizon = int_field(data, "horizon", path, default=DEFAULT_HORIZON)
        if horizon <= 0:
            raise MapError("horizon", f"must be positive, got {horizon}", path)
        margin = num_field(data, "no_fly_margin_m", path, default=DEFAULT_NO_FLY_MARGIN_M)
        grid = GeoGrid(
            lat_deg=lat, lon_deg=lon, alt_m=alt, cell_size_m=cell_size,
            rows=rows, cols=cols, rotation_deg=rotation,
        )
        goal = read_objective(data, objective, path)
        start = cell_field(data.get("start"), "start", grid, path)
        # A loop (tour, patrol) needs no end: the drone then lands where it took off.
        end = start if goal != "route" and data.get("end") is None else cell_field(data.get("end"), "end", grid, path)

        raw_targets = data.get("targets")
        if not isinstance(raw_targets, list) or not raw_targets:
            raise MapError("targets", "missing or empty list", path)
        targets: list[Target] = []
        for i, t in enumerate(raw_targets):
            key = f"targets[{i}]"
            if not isinstance(t, Mapping):
                raise MapError(key, "expected {name, cell} or {name, lat_deg, lon_deg}", path)
            tname = t.get("name", f"T{i + 1}")
            if not isinstance(tname, str) or not tname:
                raise MapError(f"{key}.name", "must be a non-empty string", path)
            if "cell" in t and ("lat_deg" in t or "lon_deg" in t):
                raise MapError(key, "give either 'cell' or 'lat_deg'/'lon_deg', not both", path)
            if "cell" in t:
                tcell = cell_field(t["cell"], f"{key}.cell", grid, path)
            elif "lat_deg" in t or "lon_deg" in t:
                tlat = num_field(t, "lat_deg", path, prefix=f"{key}.")
                tlon = num_field(t, "lon_deg", path, prefix=f"{key}.")
                try:
                    tcell = grid.latlon_to_cell(tlat, tlon)
                except ValueError as exc:
                    raise MapError(key, str(exc).rstrip("."), path) from None
            else:
                raise MapError(key, "needs 'cell' or 'lat_deg'/'lon_deg'", path)
            targets.append(Target(name=tname, cell=tcell, weight=read_weight(t, key, path)))

        raw_nofly = data.get("no_fly", []) or []
        if not isinstance(raw_nofly, list):
            raise MapError("no_fly", "expected a list of [row, col]", path)
        no_fly = frozenset(cell_field(c, f"no_fly[{i}]", grid, path) for i, c in enumerate(raw_nofly))
        shapes = read_shapes(data, path)
        if shapes is not None:  # the real shapes give the no-fly cells (docs/sites.md)
            if not 0 <= margin < cell_size / 2:
                raise MapError("no_fly_margin_m", f"{margin:g} m must be >= 0 and below half a cell "
                               f"({cell_size / 2:g} m)", path)
            no_fly = no_fly | shapes.no_fly_cells(grid, margin)
        fleet = read_fleet(data, grid, path)

        try:
            return cls(
                name=name, grid=grid, altitude_m=altitude, start=start, end=end,
                targets=tuple(targets), no_fly=no_fly, horizon=horizon, source=path, objective=goal,
                no_fly_margin_m=margin, shapes=shapes, fleet=fleet,
            )
        except MapError as exc:
            raise MapError(exc.field, exc.message, path) from None

    def to_dict(self) -> dict[str, Any]:
        """The mapping form (as in ``map.yaml``, targets given by cell)."""
        g = self.grid
        return {
            "name": self.name,
            "origin": {"lat_deg": g.lat_deg, "lon_deg": g.lon_deg, "alt_m": g.alt_m},
            "cell_size_m": g.cell_size_m,
            "rows": g.rows,
            "cols": g.cols,
            "rotation_deg": g.rotation_deg,
            "altitude_m": self.altitude_m,
            "start": list(self.start),
            "end": list(self.end),
            "targets": [{"name": t.name, "cell": list(t.cell), **({"weight": t.weight} if t.weight != 1.0 else {})}
                        for t in self.targets],
            "no_fly": [list(c) for c in sorted(self.no_fly)],
            "horizon": self.horizon,
            "no_fly_margin_m": self.no_fly_margin_m,
            **({"objective": self.objective} if self.objective != "route" else {}),
            **(self.shapes.to_dict() if self.shapes is not None else {}),
            **({"fleet": self.fleet.to_dict()} if self.fleet is not None else {}),
        }


# -- validation helpers ----------------------------------------------------------------
def _check_size(cell_size: float, rows: int, cols: int, path: str | None) -> None:
    if not cell_size >= MIN_CELL_SIZE_M:
        raise MapError("cell_size_m", f"{cell_size:g} m is below the minimum of {MIN_CELL_SIZE_M:g} m", path)
    for key, val in (("rows", rows), ("cols", cols)):
        if val <= 0:
            raise MapError(key, f"must be positive, got {val}", path)
    if rows * cols < 2:
        raise MapError("rows", "the grid needs at least 2 cells", path)
    side = max(rows, cols) * cell_size
    if side > MAX_GRID_EXTENT_M:
        raise MapError(
            "cell_size_m",
            f"{rows} x {cols} cells of {cell_size:g} m make a grid {side / 1000:g} km long; "
            f"at most {MAX_GRID_EXTENT_M / 1000:g} km",
            path,
        )
    if rows * cols > MAX_CELLS:
        raise MapError("rows", f"{rows} x {cols} = {rows * cols:,} cells; at most {MAX_CELLS:,}", path)


def _validate(m: SurveyMap, path: str | None) -> None:
    grid = m.grid
    _check_size(grid.cell_size_m, grid.rows, grid.cols, path)
    if not _NAME_RE.fullmatch(m.name):
        raise MapError("name", f"'{m.name}' is not a usable name (letters, digits, '.', '-', '_')", path)
    if not (math.isfinite(m.altitude_m) and m.altitude_m > 0):
        raise MapError("altitude_m", f"must be positive, got {m.altitude_m}", path)
    if m.horizon <= 0:
        raise MapError("horizon", f"must be positive, got {m.horizon}", path)
    half_cell_m = grid.cell_size_m / 2
    if not (math.isfinite(m.no_fly_margin_m) and 0 <= m.no_fly_margin_m < half_cell_m):
        # A leg between cell centres passes half a cell from the cells beside it
        # (docs/safety.md), so a margin of half a cell or more cannot be kept.
        raise MapError("no_fly_margin_m", f"{m.no_fly_margin_m:g} m must be >= 0 and below half a cell "
                       f"({half_cell_m:g} m)", path)
    for key, cell in (("start", m.start), ("end", m.end)):
        if not grid.contains(cell):
            raise MapError(key, f"cell {list(cell)} is outside the {grid.rows}x{grid.cols} grid", path)
        if cell in m.no_fly:
            raise MapError(key, f"cell {list(cell)} is a no-fly cell", path)
    if m.objective not in OBJECTIVES:
        raise MapError("objective", f"{m.objective!r} is not one of {', '.join(OBJECTIVES)}", path)
    loop = m.objective != "route"
    if m.start == m.end and not loop:
        raise MapError("end", f"start and end are the same cell {list(m.start)}", path)
    if not m.targets:
        raise MapError("targets", "at least one target is needed", path)
    if loop and len(m.targets) < 2:
        raise MapError("targets", f"objective {m.objective} needs at least 2 targets to make a loop", path)
    limit = MAX_LOOP_TARGETS if loop else MAX_ROUTE_TARGETS
    if len(m.targets) > limit:
        raise MapError("targets", f"{len(m.targets)} targets; at most {limit} are supported"
                       f"{'' if loop else ' for objective route (tour and patrol take up to 200)'}", path)
    seen_cells: dict[Cell, int] = {}
    seen_names: set[str] = set()
    for i, t in enumerate(m.targets):
        key = f"targets[{i}]"
        if not grid.contains(t.cell):
            raise MapError(key, f"cell {list(t.cell)} is outside the {grid.rows}x{grid.cols} grid", path)
        if t.cell in m.no_fly:
            raise MapError(key, f"'{t.name}' at {list(t.cell)} is on a no-fly cell", path)
        if t.cell in (m.start, m.end):
            raise MapError(key, f"'{t.name}' at {list(t.cell)} is on the start or end cell", path)
        if t.cell in seen_cells:
            raise MapError(key, f"'{t.name}' shares cell {list(t.cell)} with targets[{seen_cells[t.cell]}]", path)
        if t.name in seen_names:
            raise MapError(f"{key}.name", f"duplicate target name '{t.name}'", path)
        seen_cells[t.cell] = i
        seen_names.add(t.name)
    for i, c in enumerate(sorted(m.no_fly)):
        if not grid.contains(c):
            raise MapError(f"no_fly[{i}]", f"cell {list(c)} is outside the grid", path)

    if m.fleet is not None:
        if not loop:
            raise MapError("fleet", "a fleet patrols a loop: it needs objective tour or patrol", path)
        base = m.fleet.base
        if base is not None and (base in m.no_fly or m.target_at(base) is not None):
            raise MapError("fleet.base", f"cell {list(base)} is a no-fly or target cell", path)
    reach = reachable(grid, m.start, m.no_fly)  # fast on any grid size
    for i, t in enumerate(m.targets):
        if not reach[t.cell]:
            raise MapError(f"targets[{i}]", f"'{t.name}' at {list(t.cell)} is unreachable from the start", path)
    if not reach[m.end]:
        raise MapError("end", f"cell {list(m.end)} is unreachable from the start", path)
    if m.fleet is not None and m.fleet.base is not None and not reach[m.fleet.base]:
        raise MapError("fleet.base", f"cell {list(m.fleet.base)} is unreachable from the start", path)
    # Bounded search: at most `horizon` levels, so a huge grid costs no more than a small one.
    # A loop (tour, patrol) has no horizon.
    if not loop and king_distance_grid(grid, m.start, m.no_fly, max_distance=m.horizon)[m.end] < 0:
        need = king_distance_grid(grid, m.start, m.no_fly)[m.end] if grid.n_cells <= 1_000_000 else None
        raise MapError(
            "horizon",
            f"{m.horizon} action{'' if m.horizon == 1 else 's'} cannot reach the end (it needs "
            + (f"at least {need})" if need is not None else f"more than {m.horizon})"),
            path,
        )
