"""Reading ``map.yaml``: a YAML loader that refuses duplicate keys, and typed field readers
that raise one :class:`~mavsurv.errors.MapError` naming the field.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

import yaml

from mavsurv.errors import MapError
from mavsurv.survey.grid import Cell, GeoGrid

_YAML12_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


class DuplicateKeyError(Exception):
    """A mapping key given twice (raised by :class:`StrictLoader`)."""

    def __init__(self, key: str, first_line: int, line: int) -> None:
        super().__init__(key)
        self.key, self.first_line, self.line = key, first_line, line


class StrictLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader, refusing a key given twice in one mapping (SafeLoader keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        """A mapping, after checking that no key repeats (names both lines)."""
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":  # '<<' merges may override, as YAML says
                continue
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                first = seen.get(key)
            except TypeError:  # unhashable key: SafeLoader reports it below
                continue
            if first is not None:
                raise DuplicateKeyError(str(key), first, line)
            seen[key] = line
        return super().construct_mapping(node, deep=deep)

OBJECTIVES: tuple[str, ...] = ("route", "tour", "patrol")
"""``route``: the paper's one pass start -> end; ``tour``: the shortest closed loop over the
targets; ``patrol``: the closed loop with the smallest largest weighted time lag (issue 9)."""


def read_objective(data: Mapping[str, Any], override: str | None, path: str | None) -> str:
    """The map's objective (or ``override``), checked."""
    val = data.get("objective", "route") if override is None else override
    if not isinstance(val, str) or val not in OBJECTIVES:
        raise MapError("objective", f"{val!r} is not one of {', '.join(OBJECTIVES)}", path)
    return val


def read_weight(t: Mapping[str, Any], key: str, path: str | None) -> float:
    """A target's ``weight`` (default 1), a finite number > 0."""
    val = t.get("weight", 1.0)
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
        raise MapError(f"{key}.weight", f"expected a number > 0, got {val!r}", path)
    return float(val)


def get_field(data: Mapping[str, Any], key: str, typ: type, path: str | None) -> Any:
    """A required field of type ``typ``."""
    if key not in data or data[key] is None:
        raise MapError(key, "missing", path)
    val = data[key]
    if not isinstance(val, typ):
        raise MapError(key, f"expected {typ.__name__}, got {val!r}", path)
    return val


def num_field(
    data: Mapping[str, Any], key: str, path: str | None, *, prefix: str = "", default: float | None = None
) -> float:
    """A finite number field (``1e7`` written as text is read as YAML 1.2 does)."""
    if key not in data or data[key] is None:
        if default is not None:
            return default
        raise MapError(prefix + key, "missing", path)
    val = data[key]
    if isinstance(val, str) and _YAML12_FLOAT.fullmatch(val.strip()):
        val = float(val)  # YAML 1.2 reads 1e7 as a number; PyYAML (YAML 1.1) as text
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise MapError(prefix + key, f"expected a finite number, got {val!r}", path)
    return float(val)


def int_field(data: Mapping[str, Any], key: str, path: str | None, *, default: int | None = None) -> int:
    """A whole-number field (not a bool)."""
    if key not in data or data[key] is None:
        if default is not None:
            return default
        raise MapError(key, "missing", path)
    val = data[key]
    if isinstance(val, bool) or not isinstance(val, int):
        raise MapError(key, f"expected a whole number, got {val!r}", path)
    return val


def cell_field(val: Any, key: str, grid: GeoGrid, path: str | None) -> Cell:
    """A ``[row, col]`` on the grid."""
    if val is None:
        raise MapError(key, "missing", path)
    if (
        not isinstance(val, (list, tuple))
        or len(val) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in val)
    ):
        raise MapError(key, f"expected [row, col], got {val!r}", path)
    cell = (int(val[0]), int(val[1]))
    if not grid.contains(cell):
        raise MapError(key, f"cell {list(cell)} is outside the {grid.rows}x{grid.cols} grid", path)
    return cell
