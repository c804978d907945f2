"""Shapefile and GeoPackage through pyogrio (GDAL), reprojected to WGS-84 with pyproj.

pyogrio is the optional extra ``gis`` (``pip install 'mavsurv[gis]'``); without it
a Shapefile or GeoPackage is refused with one line naming the extra.  A layer
without a CRS (a Shapefile without its ``.prj``) is taken as WGS-84 only when its
coordinates are degrees; projected coordinates without a ``.prj`` are refused.
"""

from __future__ import annotations

import math
from typing import Any

import shapely

from mavsurv.survey.geodata.features import Feature, GeodataError, parse_radius, parse_weight


def read_gis(path: str) -> list[Feature]:
    """Every feature of the file's first layer, in lon/lat."""
    try:
        import pyogrio
    except ModuleNotFoundError:
        raise GeodataError(f"{path}: reading Shapefile/GeoPackage needs pyogrio: "
                           "pip install 'mavsurv[gis]'") from None
    try:
        meta, _fids, wkb, field_data = pyogrio.raw.read(path)
    except Exception as exc:  # pyogrio raises DataSourceError, DataLayerError, ... (GDAL's messages)
        raise GeodataError(f"{path}: cannot read: {str(exc).splitlines()[0]}") from None
    geoms = shapely.from_wkb(wkb)
    fields = [str(f).lower() for f in meta["fields"]]
    crs = meta.get("crs")
    if len(geoms) and crs is None:
        x0, y0, x1, y1 = shapely.total_bounds(geoms)
        if not (x0 >= -180 and x1 <= 180 and y0 >= -90 and y1 <= 90):
            raise GeodataError(f"{path}: feature 0: coordinates ({x0:.0f}, {y0:.0f}) are projected but the file "
                               "has no CRS (a Shapefile without its .prj); put the .prj beside it")
    elif len(geoms) and crs is not None:
        geoms = _to_wgs84(geoms, crs, path)

    def value(key: str, i: int) -> Any:
        return field_data[fields.index(key)][i] if key in fields else None

    out: list[Feature] = []
    for i, geom in enumerate(geoms):
        if geom is None or geom.is_empty or geom.geom_type not in ("Polygon", "MultiPolygon", "Point"):
            continue
        name_val = value("name", i)
        name = "" if name_val is None or (isinstance(name_val, float) and math.isnan(name_val)) else str(name_val)
        where = f"{path}: feature {i}" + (f" '{name}'" if name else "")
        out.append(Feature(source=path, index=i, name=name, geometry=geom,
                           weight=parse_weight(value("weight", i), where),
                           radius_m=parse_radius(value("radius_m", i), where)))
    return out


def _to_wgs84(geoms: Any, crs: str, path: str) -> Any:
    import pyproj

    try:
        source = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as exc:
        raise GeodataError(f"{path}: its CRS is not understood ({exc})") from None
    target = pyproj.CRS.from_epsg(4326)
    if source == target:
        return geoms
    tr = pyproj.Transformer.from_crs(source, target, always_xy=True)
    return shapely.transform(geoms, lambda xy: _stack(tr.transform(xy[:, 0], xy[:, 1])))


def _stack(xy: Any) -> Any:
    import numpy as np

    return np.column_stack(xy)
