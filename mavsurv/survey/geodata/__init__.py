"""Real sites: areas, no-fly zones and targets from GIS and ground-station files, turned into a grid map.

:mod:`~mavsurv.survey.geodata.readers` reads GeoJSON, KML/KMZ, CSV, QGC ``.plan``,
Shapefile and GeoPackage; :mod:`~mavsurv.survey.site_cells` holds the cell rule;
:mod:`~mavsurv.survey.geodata.build` makes the ``map.yaml`` (``mavsurv site build``).
"""

from __future__ import annotations

from mavsurv.survey.geodata.build import BuiltSite as BuiltSite
from mavsurv.survey.geodata.build import SiteOptions as SiteOptions
from mavsurv.survey.geodata.build import build_site as build_site
from mavsurv.survey.geodata.features import Feature as Feature
from mavsurv.survey.geodata.features import GeodataError as GeodataError
from mavsurv.survey.geodata.features import GeodataErrors as GeodataErrors
from mavsurv.survey.geodata.readers import read_features as read_features
