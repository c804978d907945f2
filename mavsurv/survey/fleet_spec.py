"""The ``fleet:`` block of ``map.yaml`` (issue 19): how many drones patrol the site at once.

``FleetSpec`` is the validated record; :func:`read_fleet` reads it from the map's mapping and
raises one :class:`~mavsurv.errors.MapError` naming the field.  ``docs/fleet.md`` has the model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from mavsurv.errors import MapError
from mavsurv.survey.grid import Cell, GeoGrid
from mavsurv.survey.map_fields import cell_field, int_field, num_field

MAX_DRONES = 16
"""Most drones flying at once (system ids 1..drones+spares must stay below 255 with room for a GCS)."""
MAX_SPARES = 16
CLIMB_M_S = 3.0
"""Climb rate sorties and the pre-flight mission-time estimate are timed with (PX4 MPC_Z_V_AUTO_UP's default)."""
DESCEND_M_S = 1.0
"""Descent rate of the same estimates (PX4's MPC_Z_V_AUTO_DN default; MPC_LAND_SPEED is 0.7 m/s near the ground)."""
HORIZONTAL_SEPARATION_M = 10.0
"""Two vehicles at least this far apart horizontally are separated whatever their altitudes (else ``layer_m``
vertically): the fleet flight's measure and take-off hold, and the planner's base clearance, use this one figure."""
FLEET_FIELDS = ("drones", "endurance_s", "swap_s", "spares", "base", "layer_m")


@dataclass(frozen=True, slots=True, kw_only=True)
class FleetSpec:
    """A fleet of identical multicopters patrolling one map.

    Attributes:
        drones: how many fly at once (each flies its own loop slot).
        endurance_s: the longest sortie on one battery, take-off to landing, seconds.
        swap_s: time on the ground between two sorties of one vehicle (battery swap), seconds.
        spares: extra vehicles that take over a loop while its vehicle swaps its battery.
        base: the cell where every sortie starts and ends (None: the map's ``start``).
        layer_m: vertical separation between the altitudes of two vehicles, metres.
    """

    drones: int
    endurance_s: float
    swap_s: float = 0.0
    spares: int = 0
    base: Cell | None = None
    layer_m: float = 5.0

    def __post_init__(self) -> None:
        if isinstance(self.drones, bool) or not 1 <= self.drones <= MAX_DRONES:
            raise ValueError(f"drones={self.drones} not understood (1 to {MAX_DRONES}).")
        if isinstance(self.spares, bool) or not 0 <= self.spares <= MAX_SPARES:
            raise ValueError(f"spares={self.spares} not understood (0 to {MAX_SPARES}).")
        if not (math.isfinite(self.endurance_s) and self.endurance_s > 0):
            raise ValueError(f"endurance_s={self.endurance_s} not understood (a time > 0).")
        if not (math.isfinite(self.swap_s) and self.swap_s >= 0):
            raise ValueError(f"swap_s={self.swap_s} not understood (a time >= 0).")
        if not (math.isfinite(self.layer_m) and self.layer_m >= 0):
            raise ValueError(f"layer_m={self.layer_m} not understood (a height >= 0).")

    @property
    def vehicles(self) -> int:
        """Physical vehicles: the drones flying at once plus the spares."""
        return self.drones + self.spares

    def sysids(self) -> tuple[int, ...]:
        """System ids 1..vehicles: 1..drones fly the loops first, the rest are the spares."""
        return tuple(range(1, self.vehicles + 1))

    def altitude_m(self, sysid: int, base_alt_m: float) -> float:
        """Vehicle ``sysid``'s flight altitude: its own layer, ``layer_m`` above the previous one."""
        if not 1 <= sysid <= self.vehicles:
            raise ValueError(f"sysid={sysid} not understood (1 to {self.vehicles}).")
        return base_alt_m + (sysid - 1) * self.layer_m

    def with_overrides(self, *, drones: int | None = None, endurance_s: float | None = None) -> FleetSpec:
        """The same fleet with the command line's ``--drones`` / ``--endurance-s`` applied."""
        return replace(self, drones=self.drones if drones is None else drones,
                       endurance_s=self.endurance_s if endurance_s is None else endurance_s)

    def to_dict(self) -> dict[str, Any]:
        """The mapping form, as in ``map.yaml``."""
        return {
            "drones": self.drones, "endurance_s": self.endurance_s, "swap_s": self.swap_s,
            "spares": self.spares, **({"base": list(self.base)} if self.base is not None else {}),
            "layer_m": self.layer_m,
        }


def read_fleet(data: Mapping[str, Any], grid: GeoGrid, path: str | None) -> FleetSpec | None:
    """The map's ``fleet:`` block, or None when it has none."""
    raw = data.get("fleet")
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise MapError("fleet", "expected a mapping {drones, endurance_s, swap_s, spares, base, layer_m}", path)
    unknown = sorted(set(map(str, raw)) - set(FLEET_FIELDS))
    if unknown:
        raise MapError(f"fleet.{unknown[0]}", "unknown field", path)
    try:
        drones = int_field(raw, "drones", path)
        spares = int_field(raw, "spares", path, default=0)
    except MapError as exc:
        raise MapError(f"fleet.{exc.field}", exc.message, path) from None
    endurance = num_field(raw, "endurance_s", path, prefix="fleet.")
    swap = num_field(raw, "swap_s", path, prefix="fleet.", default=0.0)
    layer = num_field(raw, "layer_m", path, prefix="fleet.", default=5.0)
    base = cell_field(raw["base"], "fleet.base", grid, path) if raw.get("base") is not None else None
    for key, ok, want in (
        ("drones", 1 <= drones <= MAX_DRONES, f"a whole number from 1 to {MAX_DRONES}"),
        ("spares", 0 <= spares <= MAX_SPARES, f"a whole number from 0 to {MAX_SPARES}"),
        ("endurance_s", endurance > 0, "a time > 0"),
        ("swap_s", swap >= 0, "a time >= 0"),
        ("layer_m", layer >= 0, "a height >= 0"),
    ):
        if not ok:
            raise MapError(f"fleet.{key}", f"expected {want}, got {raw[key]!r}", path)
    return FleetSpec(drones=drones, endurance_s=endurance, swap_s=swap, spares=spares, base=base, layer_m=layer)
