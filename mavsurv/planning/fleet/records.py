"""The fleet plan's records, and ``fleet.json`` (their mapping form, also the keys of ``plan --json``).

A fleet plan has one **loop slot** per drone flying at once (``drones``), each a closed cell
loop over its share of the targets, and a **relief schedule**: the sorties that keep every slot
flown.  A sortie is one vehicle on one battery: take off at ``base``, fly to the slot's loop
(``join_index``), fly the loop, leave it (``leave_index``), land at ``base``.  ``sorties``
cover one steady-state period of ``schedule_period_s`` that then repeats; times are seconds
from the fleet's start.  Vehicle system ids are 1..drones+spares (:class:`FleetSpec.sysids`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.grid import Cell

FLEET_JSON_VERSION = 1
SORTIE_ROLES = ("primary", "spare")


def _cells(val: Any, key: str) -> tuple[Cell, ...]:
    if not isinstance(val, list) or not all(isinstance(c, list) and len(c) == 2 for c in val):
        raise ValueError(f"{key}: expected a list of [row, col]")
    return tuple((int(c[0]), int(c[1])) for c in val)


@dataclass(frozen=True, slots=True, kw_only=True)
class DroneLoop:
    """One loop slot: the loop a drone flies and the targets it watches.

    Attributes:
        slot: 1-based slot number (``NAME-d<slot>`` in file names).
        sysid: the vehicle that flies it first (slot ``k`` starts with system id ``k``).
        loop: the loop's cells, first == last.
        loop_length_m: its length.
        loop_time_s: one lap at the plan's speed, holds included.
        targets: the names of the targets on it, in flying order.
    """

    slot: int
    sysid: int
    loop: tuple[Cell, ...]
    loop_length_m: float
    loop_time_s: float
    targets: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.slot < 1 or self.sysid < 1:
            raise ValueError(f"slot={self.slot}, sysid={self.sysid} not understood (>= 1).")
        if len(self.loop) < 2 or self.loop[0] != self.loop[-1]:
            raise ValueError("loop not understood: it needs 2 cells or more, first == last.")
        if not (math.isfinite(self.loop_length_m) and self.loop_length_m >= 0):
            raise ValueError(f"loop_length_m={self.loop_length_m} not understood.")
        if not (math.isfinite(self.loop_time_s) and self.loop_time_s >= 0):
            raise ValueError(f"loop_time_s={self.loop_time_s} not understood.")

    def to_dict(self) -> dict[str, Any]:
        """The ``drones[i]`` entry of ``fleet.json``."""
        return {"slot": self.slot, "sysid": self.sysid, "loop": [list(c) for c in self.loop],
                "loop_length_m": round(self.loop_length_m, 6), "loop_time_s": round(self.loop_time_s, 6),
                "targets": list(self.targets)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DroneLoop:
        """Read a ``drones[i]`` entry back."""
        return cls(slot=int(d["slot"]), sysid=int(d["sysid"]), loop=_cells(d["loop"], "loop"),
                   loop_length_m=float(d["loop_length_m"]), loop_time_s=float(d["loop_time_s"]),
                   targets=tuple(str(t) for t in d["targets"]))


@dataclass(frozen=True, slots=True, kw_only=True)
class Sortie:
    """One vehicle on one battery flying one slot (see the module docstring).

    Times are seconds from the fleet's start: ``takeoff_s <= join_s <= leave_s <= land_s``,
    and ``land_s - takeoff_s`` never exceeds the fleet's ``endurance_s``.
    """

    sysid: int
    slot: int
    role: str
    takeoff_s: float
    join_s: float
    leave_s: float
    land_s: float
    join_index: int
    leave_index: int

    def __post_init__(self) -> None:
        if self.role not in SORTIE_ROLES:
            raise ValueError(f"role={self.role!r} not understood ({', '.join(SORTIE_ROLES)}).")
        times = (self.takeoff_s, self.join_s, self.leave_s, self.land_s)
        if not all(math.isfinite(t) for t in times) or list(times) != sorted(times):
            raise ValueError(f"sortie times {times} not understood (take-off <= join <= leave <= land).")
        if self.join_index < 0 or self.leave_index < 0:
            raise ValueError("join_index and leave_index must be >= 0.")

    @property
    def duration_s(self) -> float:
        """Take-off to landing: what the battery must last."""
        return self.land_s - self.takeoff_s

    def to_dict(self) -> dict[str, Any]:
        """The ``relief.sorties[i]`` entry of ``fleet.json``."""
        return {"sysid": self.sysid, "slot": self.slot, "role": self.role,
                "takeoff_s": round(self.takeoff_s, 6), "join_s": round(self.join_s, 6),
                "leave_s": round(self.leave_s, 6), "land_s": round(self.land_s, 6),
                "join_index": self.join_index, "leave_index": self.leave_index}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Sortie:
        """Read a sortie back."""
        return cls(sysid=int(d["sysid"]), slot=int(d["slot"]), role=str(d["role"]),
                   takeoff_s=float(d["takeoff_s"]), join_s=float(d["join_s"]), leave_s=float(d["leave_s"]),
                   land_s=float(d["land_s"]), join_index=int(d["join_index"]), leave_index=int(d["leave_index"]))


@dataclass(frozen=True, slots=True, kw_only=True)
class FleetPlan:
    """A planned fleet patrol and its certificate.

    Attributes:
        map_name: the map's ``name``.
        objective: "tour" or "patrol" (the fleet-wide worst weighted time lag is the value).
        spec: the fleet (after command-line overrides).
        base: the cell sorties start and end at (``spec.base`` or the map's start).
        drones: the loop slots, slot 1 first.
        sorties: the relief schedule over one steady-state period.
        schedule_period_s: the period after which ``sorties`` repeat.
        time_lags_s: per target, the longest interval between two passes by any vehicle,
            relief included, in steady state.
        worst_weighted_time_lag_s: the largest ``weight * time lag``: the plan's value.
        lower_bound: a proven lower bound on the optimum of that value; ``bound_source`` says how.
        solver: what produced the value (e.g. ``learner``, ``ortools-minmax``, ``split``).
        speed_m_s, hold_s: the prediction's cruise speed and hold per target pass.
        stats: planner figures (time, baselines' values in the same run, ...).
        pads: each vehicle's take-off and landing cell, system id 1 first
            (:mod:`mavsurv.planning.fleet.pads`); empty in a plan made before pads (all use ``base``).
    """

    map_name: str
    objective: str
    spec: FleetSpec
    base: Cell
    drones: tuple[DroneLoop, ...]
    sorties: tuple[Sortie, ...]
    schedule_period_s: float
    time_lags_s: Mapping[str, float]
    worst_weighted_time_lag_s: float
    lower_bound: float
    bound_source: str
    solver: str
    speed_m_s: float
    hold_s: float
    stats: Mapping[str, Any] = field(default_factory=dict, compare=False)
    pads: tuple[Cell, ...] = ()

    def __post_init__(self) -> None:
        if self.pads and (len(self.pads) != self.spec.vehicles or len(set(self.pads)) != len(self.pads)):
            raise ValueError(f"pads: {len(self.pads)} cells ({len(set(self.pads))} distinct) for "
                             f"{self.spec.vehicles} vehicles.")
        if len(self.drones) != self.spec.drones:
            raise ValueError(f"{len(self.drones)} loops for a fleet of {self.spec.drones} drones.")
        if [d.slot for d in self.drones] != list(range(1, self.spec.drones + 1)):
            raise ValueError("drones must be slots 1..N in order.")
        ids = set(self.spec.sysids())
        for s in self.sorties:
            if s.sysid not in ids or not 1 <= s.slot <= self.spec.drones:
                raise ValueError(f"sortie of sysid {s.sysid} on slot {s.slot} is not in this fleet.")
            if s.duration_s > self.spec.endurance_s * (1 + 1e-9):
                raise ValueError(f"sortie of sysid {s.sysid} lasts {s.duration_s:.1f} s, more than the "
                                 f"endurance of {self.spec.endurance_s:g} s.")
        if not (math.isfinite(self.worst_weighted_time_lag_s) and self.worst_weighted_time_lag_s > 0):
            raise ValueError(f"worst_weighted_time_lag_s={self.worst_weighted_time_lag_s} not understood.")
        if not (math.isfinite(self.lower_bound) and self.lower_bound >= 0):
            raise ValueError(f"lower_bound={self.lower_bound} not understood.")

    def pad_of(self, sysid: int) -> Cell:
        """Vehicle ``sysid``'s take-off and landing cell (``base`` in a plan without pads)."""
        return self.pads[sysid - 1] if self.pads else self.base

    @property
    def gap(self) -> float:
        """``value / lower_bound - 1``: how far above the optimum the plan can at most be."""
        return self.worst_weighted_time_lag_s / self.lower_bound - 1 if self.lower_bound > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        """``fleet.json``, and the fleet keys of ``plan --json``."""
        return {
            "fleet_json_version": FLEET_JSON_VERSION,
            "map": self.map_name,
            "objective": self.objective,
            "fleet": self.spec.to_dict(),
            "base": list(self.base),
            "pads": [{"sysid": i + 1, "cell": list(c)} for i, c in enumerate(self.pads)],
            "drones": [d.to_dict() for d in self.drones],
            "relief": {"schedule_period_s": round(self.schedule_period_s, 6),
                       "sorties": [s.to_dict() for s in self.sorties]},
            "time_lags_s": {k: round(v, 6) for k, v in self.time_lags_s.items()},
            "worst_weighted_time_lag_s": round(self.worst_weighted_time_lag_s, 6),
            "lower_bound": round(self.lower_bound, 6),
            "lower_bound_source": self.bound_source,
            "gap": round(self.gap, 6) if math.isfinite(self.gap) else None,
            "solver": self.solver,
            "speed_m_s": self.speed_m_s,
            "hold_s": self.hold_s,
            "stats": dict(self.stats),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FleetPlan:
        """Read ``fleet.json`` back (raises ValueError/KeyError/TypeError on a malformed one)."""
        if d.get("fleet_json_version") != FLEET_JSON_VERSION:
            raise ValueError(f"fleet_json_version {d.get('fleet_json_version')!r} is not {FLEET_JSON_VERSION}")
        f = d["fleet"]
        spec = FleetSpec(drones=int(f["drones"]), endurance_s=float(f["endurance_s"]),
                         swap_s=float(f.get("swap_s", 0.0)), spares=int(f.get("spares", 0)),
                         base=(int(f["base"][0]), int(f["base"][1])) if f.get("base") is not None else None,
                         layer_m=float(f.get("layer_m", 5.0)))
        relief = d["relief"]
        return cls(
            map_name=str(d["map"]), objective=str(d["objective"]), spec=spec,
            base=(int(d["base"][0]), int(d["base"][1])),
            drones=tuple(DroneLoop.from_dict(x) for x in d["drones"]),
            sorties=tuple(Sortie.from_dict(x) for x in relief["sorties"]),
            schedule_period_s=float(relief["schedule_period_s"]),
            time_lags_s={str(k): float(v) for k, v in d["time_lags_s"].items()},
            worst_weighted_time_lag_s=float(d["worst_weighted_time_lag_s"]),
            lower_bound=float(d["lower_bound"]), bound_source=str(d["lower_bound_source"]),
            solver=str(d["solver"]), speed_m_s=float(d["speed_m_s"]), hold_s=float(d["hold_s"]),
            stats=dict(d.get("stats", {})),
            pads=tuple((int(p["cell"][0]), int(p["cell"][1])) for p in sorted(d.get("pads", []),
                                                                              key=lambda p: int(p["sysid"]))),
        )
