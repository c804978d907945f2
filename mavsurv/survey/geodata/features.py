"""Geodata features as read from a file, and the errors that name the file and the feature.

A :class:`Feature` holds one shape in WGS-84 longitude/latitude (shapely's x = lon,
y = lat, as GeoJSON and KML write them): a polygon (with holes), a point (a target),
or a point with ``radius_m`` (a circle, for no-fly zones).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import shapely
from shapely.geometry.base import BaseGeometry

from mavsurv.errors import InputError


class GeodataError(InputError):
    """A geodata file (or one of its features) that cannot be used: exit 2, one line."""


class GeodataErrors(InputError):
    """Several problems, one line each (targets outside the area, sharing a cell, ...)."""

    def __init__(self, lines: list[str]) -> None:
        self.lines = list(lines)
        super().__init__("\n".join(self.lines))


@dataclass(frozen=True, slots=True, kw_only=True)
class Feature:
    """One shape of a geodata file.

    Args:
        source: the file it came from.
        index: its position among the file's features, counting from 0.
        name: its name (``name`` property, KML ``<name>``, CSV ``name`` column), or ``""``.
        geometry: the shape in lon/lat degrees (x = longitude, y = latitude).
        weight: a target's patrol weight (``weight`` property or ExtendedData), > 0.
        radius_m: a circle's radius (the geometry is then its centre point).
        inclusion: for QGC geofence shapes, whether it is an inclusion (area) or exclusion (no-fly).
        line: the line of the file it is on (CSV), for messages.
    """

    source: str
    index: int
    name: str
    geometry: BaseGeometry
    weight: float = 1.0
    radius_m: float | None = None
    inclusion: bool | None = None
    line: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.weight) and self.weight > 0):
            raise GeodataError(f"{self.label()}: weight {self.weight:g} must be a number > 0")
        if self.radius_m is not None and not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise GeodataError(f"{self.label()}: radius {self.radius_m:g} m must be a number > 0")

    def label(self) -> str:
        """``FILE: feature 3 'gate'`` (with the line, when known)."""
        name = f" '{self.name}'" if self.name else ""
        line = f" (line {self.line})" if self.line is not None else ""
        return f"{self.source}: feature {self.index}{name}{line}"

    @property
    def is_polygon(self) -> bool:
        """A polygon or multipolygon."""
        return self.geometry.geom_type in ("Polygon", "MultiPolygon")

    @property
    def is_circle(self) -> bool:
        """A point with a radius."""
        return self.geometry.geom_type == "Point" and self.radius_m is not None

    @property
    def is_point(self) -> bool:
        """A point without a radius (a target)."""
        return self.geometry.geom_type == "Point" and self.radius_m is None


def _positive(value: object, where: str, what: str) -> float | None:
    """A number > 0 from a property, ExtendedData or CSV cell (text or number); None when absent."""
    if value is None or value == "":
        return None
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise GeodataError(f"{where}: {what} {value!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise GeodataError(f"{where}: {what} {value!r} must be a number > 0")
    return v


def parse_weight(value: object, where: str) -> float:
    """A weight from a property, ExtendedData or CSV cell (text or number), default 1."""
    w = _positive(value, where, "weight")
    return 1.0 if w is None else w


def parse_radius(value: object, where: str) -> float | None:
    """A circle's ``radius_m`` property (None when absent)."""
    return _positive(value, where, "radius_m")


_WHERE = re.compile(r"\[\s*(-?[\d.eE+-]+)\s+(-?[\d.eE+-]+)\s*\]")


def check_valid(feature: Feature, *, fix: bool) -> Feature:
    """The feature, repaired with ``shapely.make_valid`` when ``fix``; else refused if invalid.

    A self-intersecting ring gets one line saying where (GEOS's reason gives the point).
    """
    geom = feature.geometry
    if shapely.is_valid(geom):
        return feature
    if fix:
        fixed = shapely.make_valid(geom)
        polys = [g for g in getattr(fixed, "geoms", [fixed]) if g.geom_type in ("Polygon", "MultiPolygon")]
        if not polys:
            raise GeodataError(f"{feature.label()}: --fix leaves no polygon")
        fixed = shapely.union_all(polys)
        return Feature(source=feature.source, index=feature.index, name=feature.name, geometry=fixed,
                       weight=feature.weight, radius_m=feature.radius_m, inclusion=feature.inclusion,
                       line=feature.line)
    reason = shapely.is_valid_reason(geom)
    m = _WHERE.search(reason)
    kind = reason.split("[", 1)[0].strip().lower()
    at = f" at ({float(m.group(2)):.7f}, {float(m.group(1)):.7f}) lat, lon" if m else ""
    what = "self-intersecting polygon" if kind == "self-intersection" else f"invalid polygon ({kind})"
    raise GeodataError(f"{feature.label()}: {what}{at}; --fix repairs it (shapely.make_valid)")
