"""The report of a fleet flight: per target measured vs planned, per drone, separation (``fly --json``).

A **phase** is the steady state of one plan: the fleet's plan until a loss, the re-plan's after
it (:mod:`mavsurv.flight.fleet_fly` says where each window starts).  Per target it gives the
measured worst revisit by any vehicle (:class:`~mavsurv.flight.fleet_measure.TargetRevisit`),
the plan's time lag and their ratio; ``within_5pct`` is ``|ratio - 1| <= 0.05`` for every target
(issue 19, item 6), and ``covers_period`` whether the window was long enough to hold one whole
schedule period plus the plan's worst time lag (shorter windows may miss the worst interval).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mavsurv.flight.fleet_measure import (
    BatterySample,
    FleetSample,
    Separation,
    SortieFlown,
    TargetRevisit,
    fleet_revisits,
    min_separation,
    steady_start_s,
    vehicle_sorties,
)
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.survey.survey_map import SurveyMap

#: Measured time lags count as matching the plan within this share (issue 19, item 6).
LAG_TOLERANCE = 0.05


@dataclass(frozen=True, slots=True, kw_only=True)
class PhaseReport:
    """One plan's steady state, measured (see the module text)."""

    name: str
    solver: str
    from_s: float
    to_s: float
    planned_worst_weighted_s: float
    covers_period: bool
    targets: Mapping[str, dict[str, Any]]

    @classmethod
    def measure(cls, name: str, plan: FleetPlan, revisits: Mapping[str, TargetRevisit],
                from_s: float, to_s: float) -> PhaseReport:
        """Compare the measured revisits with ``plan.time_lags_s``."""
        rows: dict[str, dict[str, Any]] = {}
        for tname, rv in revisits.items():
            planned = plan.time_lags_s.get(tname)
            ratio = None if rv.worst_s is None or not planned else rv.worst_s / planned
            rows[tname] = {**rv.to_dict(), "planned_time_lag_s": None if planned is None else round(planned, 3),
                           "ratio": None if ratio is None else round(ratio, 4)}
        worst_plan = max(plan.time_lags_s.values(), default=0.0)
        return cls(name=name, solver=plan.solver, from_s=from_s, to_s=to_s,
                   planned_worst_weighted_s=plan.worst_weighted_time_lag_s,
                   covers_period=to_s - from_s >= plan.schedule_period_s + worst_plan, targets=rows)

    @property
    def worst_ratio(self) -> float | None:
        """The largest measured / planned ratio (None when no target has one)."""
        rs = [r["ratio"] for r in self.targets.values() if r["ratio"] is not None]
        return max(rs) if rs else None

    @property
    def within_tolerance(self) -> bool:
        """Every target measured, each within :data:`LAG_TOLERANCE` of its planned time lag."""
        rs = [r["ratio"] for r in self.targets.values()]
        return bool(rs) and all(r is not None and abs(r - 1.0) <= LAG_TOLERANCE for r in rs)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form."""
        return {"name": self.name, "solver": self.solver, "from_s": round(self.from_s, 3),
                "to_s": round(self.to_s, 3), "covers_period": self.covers_period,
                "planned_worst_weighted_time_lag_s": round(self.planned_worst_weighted_s, 3),
                "worst_ratio": self.worst_ratio, "within_5pct": self.within_tolerance,
                "targets": dict(self.targets)}


def drone_rows(sorties: Mapping[int, Sequence[SortieFlown]], late_s: Mapping[int, Sequence[float]],
               down: int | None) -> tuple[dict[str, Any], ...]:
    """Per vehicle: its sorties, battery at each landing, distance, late starts, and whether it was lost."""
    rows = []
    for sid in sorted(sorties):
        ss = sorties[sid]
        late = list(late_s.get(sid, ()))
        rows.append({"sysid": sid, "sorties": len(ss), "distance_m": round(sum(s.distance_m for s in ss), 3),
                     "battery_at_landing_pct": [s.battery_at_landing_pct for s in ss if s.land_s is not None],
                     "late_start_max_s": round(max(late), 3) if late else None,
                     "lost": sid == down, "flights": [s.to_dict() for s in ss]})
    return tuple(rows)


@dataclass(frozen=True, slots=True, kw_only=True)
class FleetFlightReport:
    """What a fleet flight on the emulator measured."""

    map_name: str
    hours: float
    start_s: float
    sim_end_s: float
    effective_speedup: float
    wall_s: float
    acceptance_radius_m: float
    phases: tuple[PhaseReport, ...]
    drones: tuple[dict[str, Any], ...]
    separation: Separation
    fail: tuple[int, float] | None
    replan: Mapping[str, Any] | None
    tracks: Mapping[int, Sequence[FleetSample]] = field(default_factory=dict, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The ``fly --json`` object of a fleet flight."""
        return {"map": self.map_name, "hours": self.hours, "start_s": round(self.start_s, 3),
                "sim_end_s": round(self.sim_end_s, 3),
                "effective_speedup": round(self.effective_speedup, 3), "wall_s": round(self.wall_s, 3),
                "acceptance_radius_m": self.acceptance_radius_m,
                "phases": [p.to_dict() for p in self.phases],
                "targets": dict(self.phases[-1].targets),
                "drones": list(self.drones), "separation": self.separation.to_dict(),
                "fail_drone": None if self.fail is None else {"sysid": self.fail[0], "at_s": self.fail[1]},
                "replan": None if self.replan is None else dict(self.replan)}

    def summary(self) -> str:
        """A few human-readable lines."""
        flown_h = (self.sim_end_s - self.start_s) / 3600.0
        out = [f"{self.map_name}: {flown_h:.2f} h flown (sim) in {self.wall_s:.1f} s at {self.effective_speedup:g}x"]
        for ph in self.phases:
            worst = ph.worst_ratio
            out.append(f"{ph.name} ({ph.solver}), steady state {ph.from_s:.0f}-{ph.to_s:.0f} s: worst measured/planned "
                       f"{'n/a' if worst is None else f'{worst:.3f}'}"
                       f"{', within 5 %' if ph.within_tolerance else ', NOT within 5 %'}"
                       f"{'' if ph.covers_period else ' (window shorter than a period + the worst lag)'}")
            for name, r in ph.targets.items():
                got = "n/a" if r["worst_revisit_s"] is None else f"{r['worst_revisit_s']:.1f} s"
                out.append(f"  {name}: worst revisit {got}, planned {r['planned_time_lag_s']} s")
        for d in self.drones:
            bat = ", ".join(f"{p:g} %" for p in d["battery_at_landing_pct"] if p is not None) or "-"
            n = d["sorties"]
            out.append(f"  drone {d['sysid']}: {n} sortie{'' if n == 1 else 's'}, {d['distance_m']:.0f} m, "
                       f"battery at landing {bat}{' (lost)' if d['lost'] else ''}")
        s = self.separation
        hz = "n/a" if s.min_horizontal_m is None else f"{s.min_horizontal_m:.1f} m"
        vt = "n/a" if s.min_vertical_m is None else f"{s.min_vertical_m:.2f} m"
        if s.separated:  # the two minima come from different instants: say so, or they read as a near miss
            out.append(f"separation: at every instant >= {s.layer_m:g} m vertically or >= {s.horizontal_min_m:g} m "
                       f"horizontally (closest {hz} horizontally and {vt} vertically, never both at once)")
        else:
            out.append(f"separation: NOT kept: {s.min_horizontal_within_layer_m:.1f} m apart horizontally within "
                       f"{s.layer_m:g} m vertically (vehicles {s.closest_pair} at {s.closest_at_s:.1f} s)")
        if self.replan is not None:
            out.append(f"re-plan after losing vehicle {self.fail[0] if self.fail else '?'}: "
                       f"{self.replan['wall_s']:.2f} s wall ({self.replan['solver']})"
                       f"{'' if self.replan['within_5_s'] else ', MORE than 5 s'}")
        return "\n".join(out)


def flight_report(plan: FleetPlan, smap: SurveyMap,
                  recorded: Mapping[int, tuple[Sequence[FleetSample], Sequence[BatterySample]]],
                  targets: Mapping[str, tuple[float, float]], radius: float, origin: float, end_s: float,
                  fail: tuple[int, float] | None, fail_at: tuple[int, float] | None,
                  replanned: Mapping[str, Any] | None, late_s: Mapping[int, Sequence[float]],
                  effective: float, wall_s: float) -> FleetFlightReport:
    """Measure a flown fleet: per vehicle its (track, battery) samples; the windows of :mod:`.fleet_fly`."""
    tracks = {sid: sorted(tr) for sid, (tr, _b) in recorded.items()}
    last = max((tr[-1][0] for tr in tracks.values() if tr), default=0.0)
    stop = min(end_s, last)
    first_end = min(fail_at[1] if fail_at is not None else stop, stop)
    lo = min(steady_start_s([(s.takeoff_s, s.land_s) for s in plan.sorties], plan.schedule_period_s, origin),
             first_end)
    phases = [PhaseReport.measure("plan", plan, fleet_revisits(tracks, targets, radius, lo, first_end), lo, first_end)]
    if replanned is not None:
        p2: FleetPlan = replanned["plan"]
        lo2 = min(replanned["start_s"] + max(s.land_s for s in p2.sorties), stop)
        phases.append(PhaseReport.measure("after-loss", p2, fleet_revisits(tracks, targets, radius, lo2, stop),
                                          lo2, stop))
    sep = min_separation(tracks, plan.spec.layer_m)
    drones = drone_rows({sid: vehicle_sorties(tracks[sid], bat) for sid, (_tr, bat) in recorded.items()},
                        late_s, down=fail[0] if fail is not None else None)
    return FleetFlightReport(map_name=smap.name, hours=(end_s - origin) / 3600.0, start_s=origin, sim_end_s=stop,
                             effective_speedup=effective, wall_s=wall_s, acceptance_radius_m=radius,
                             phases=tuple(phases), drones=drones, separation=sep, fail=fail, tracks=tracks,
                             replan=None if replanned is None else {
                                 "wall_s": round(replanned["wall_s"], 3), "start_s": round(replanned["start_s"], 3),
                                 "solver": replanned["plan"].solver, "within_5_s": replanned["wall_s"] <= 5.0,
                                 "sysid_of": {str(k): v for k, v in replanned["sysid_of"].items()},
                                 "flown_from_the_air": replanned["in_air"],
                                 "worst_weighted_time_lag_s": round(replanned["plan"].worst_weighted_time_lag_s, 3)})
