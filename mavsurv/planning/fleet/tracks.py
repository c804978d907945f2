"""The schedule's planned tracks, and take-offs moved clear of the flight's hold (:mod:`.clearance`).

A sortie's **planned track** (:func:`sortie_track`) is where its vehicle is meant to be: on its
pad from ``takeoff_s``, climbing at :data:`CLIMB_M_S` to its layer; then the cells of
:func:`~.sortie_path.sortie_cells` at ``speed_m_s``, with ``hold_s`` on every target cell it
leaves (the missions' clock); at the join point until ``join_s``; the laps and the return leg on
the same clock; over its pad, descending at :data:`DESCEND_M_S`, to touchdown.  Positions are
grid metres (row, column times the cell size), linear between the breakpoints.

:func:`clear_takeoffs` evaluates :func:`~.clearance.takeoff_clear` on the others' planned tracks
(the schedule repeats every ``schedule_period_s``: the neighbouring periods count) at each
take-off, every second over :data:`~.clearance.CHECK_WINDOW_S` either side; a take-off the rule
would hold moves to the latest earlier second where it is clear, if the vehicle has landed and
swapped its battery by then and the sortie stays within the endurance (else it keeps its time,
and the flight will hold it).  Two passes, in take-off order (a moved take-off changes its own
track only before its join).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from mavsurv.planning.fleet.clearance import (
    AT_PAD_M,
    CHECK_WINDOW_S,
    CLEAR_RADIUS_M,
    Neighbour,
    blocking,
    climb_window_s,
    closest_ahead_m,
)
from mavsurv.planning.fleet.records import FleetPlan, Sortie
from mavsurv.planning.fleet.relief import first_at_zero
from mavsurv.planning.fleet.sortie_path import sortie_cells
from mavsurv.planning.patrol.graph import move_length_m
from mavsurv.survey.fleet_spec import CLIMB_M_S, DESCEND_M_S
from mavsurv.survey.survey_map import SurveyMap

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Track:
    """One sortie's planned track (module text): breakpoints and its landing times."""

    sysid: int
    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    z_m: FloatArray
    landing_from_s: float  # over its pad on the way back: descending from here on
    land_s: float  # touchdown

    def shifted(self, dt_s: float) -> Track:
        """The same track ``dt_s`` later (another period)."""
        return replace(self, t_s=self.t_s + dt_s, landing_from_s=self.landing_from_s + dt_s,
                       land_s=self.land_s + dt_s)

    def at(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
        """(x, y, z, active) at the times ``t_s``."""
        x = np.interp(t_s, self.t_s, self.x_m)
        y = np.interp(t_s, self.t_s, self.y_m)
        z = np.interp(t_s, self.t_s, self.z_m)
        return x, y, z, (t_s >= self.t_s[0]) & (t_s <= self.land_s)


def sortie_track(plan: FleetPlan, survey_map: SurveyMap, sortie: Sortie) -> Track:
    """The sortie's planned track (module text)."""
    cells, (first, _last) = sortie_cells(survey_map, plan, sortie)
    size = survey_map.grid.cell_size_m
    targets = frozenset(survey_map.target_cells)
    alt = plan.spec.altitude_m(sortie.sysid, survey_map.altitude_m)
    pts: list[tuple[float, float, float, float]] = [(sortie.takeoff_s, *cells[0], 0.0)]
    t = sortie.takeoff_s + alt / CLIMB_M_S
    pts.append((t, *cells[0], alt))
    for i, (a, b) in enumerate(zip(cells, cells[1:], strict=False)):
        if i == first:  # at the join point: wait for join_s
            t = max(t, sortie.join_s)
            pts.append((t, *a, alt))
        if a in targets:
            t += plan.hold_s
            pts.append((t, *a, alt))
        t += move_length_m(a, b, size) / plan.speed_m_s
        pts.append((t, *b, alt))
    over_pad = t
    t += alt / DESCEND_M_S
    pts.append((t, *cells[-1], 0.0))
    arr = np.asarray(pts, dtype=np.float64)
    return Track(sysid=sortie.sysid, t_s=arr[:, 0], x_m=arr[:, 1] * size, y_m=arr[:, 2] * size, z_m=arr[:, 3],
                 landing_from_s=over_pad, land_s=t)


def _route_ahead(tr: Track, t_s: float, limit: int = 64) -> list[tuple[float, float]]:
    """The track's next breakpoints after ``t_s`` (x, y), repeats dropped."""
    k = int(np.searchsorted(tr.t_s, t_s, side="right"))
    out: list[tuple[float, float]] = []
    for x, y in zip(tr.x_m[k:k + limit], tr.y_m[k:k + limit], strict=True):
        if not out or out[-1] != (x, y):
            out.append((float(x), float(y)))
    return out


def _blocked(plan: FleetPlan, survey_map: SurveyMap, s: Sortie, others: list[Track],
             times: FloatArray) -> npt.NDArray[np.bool_]:
    """Per time, whether the rule (:func:`.clearance.blocking`) holds ``s``'s take-off then."""
    size = survey_map.grid.cell_size_m
    pad = plan.pad_of(s.sysid)
    pxy = (pad[0] * size, pad[1] * size)
    climb = plan.spec.altitude_m(s.sysid, survey_map.altitude_m)
    reach = plan.speed_m_s * climb_window_s(climb)
    layer = plan.spec.layer_m
    out = np.zeros(times.shape, dtype=bool)
    mine = sortie_track(plan, survey_map, s)
    my_route = _route_ahead(mine, float(mine.t_s[0]))
    for tr in others:
        if tr.t_s[0] > times[-1] or tr.land_s < times[0]:
            continue
        x, y, z, active = tr.at(times)
        opad = (float(tr.x_m[0]), float(tr.y_m[0]))  # its own pad: where its track starts
        pad_from_route = closest_ahead_m(opad, pxy, my_route, reach)
        near = active & (z < climb + layer) & (np.hypot(x - pxy[0], y - pxy[1]) < CLEAR_RADIUS_M + reach)
        if pad_from_route < CLEAR_RADIUS_M:  # my route passes its pad: its vertical moves count too
            near |= active & (np.hypot(x - opad[0], y - opad[1]) < AT_PAD_M + reach)
        for k in np.flatnonzero(near & ~out):
            t = float(times[k])
            here = (float(x[k]), float(y[k]))
            route = _route_ahead(tr, t)
            out[k] = blocking(climb, layer, Neighbour(closest_ahead_m(pxy, here, route, reach), float(z[k]), True,
                                                      closest_ahead_m(opad, here, route, reach), pad_from_route))
    return out


def clear_takeoffs(plan: FleetPlan, survey_map: SurveyMap, passes: int = 2) -> tuple[Sortie, ...]:
    """``plan.sorties`` with each take-off the flight would hold moved earlier (module text)."""
    period, spec = plan.schedule_period_s, plan.spec
    sorties = list(plan.sorties)
    tracks = [sortie_track(plan, survey_map, s) for s in sorties]
    reps = (-1, 0, 1)
    for _ in range(passes):
        moved = False
        for i in sorted(range(len(sorties)), key=lambda j: sorties[j].takeoff_s):
            s = sorties[i]
            others = [tr.shifted(r * period) for tr in tracks if tr.sysid != s.sysid
                      for r in reps]
            ready = max((o.land_s + r * period for o in sorties for r in reps
                         if o.sysid == s.sysid and o.land_s + r * period <= s.takeoff_s + 1e-9),
                        default=-math.inf) + spec.swap_s
            earliest = max(ready, s.land_s - spec.endurance_s)
            w = int(CHECK_WINDOW_S)
            n = max(0, math.floor(s.takeoff_s - earliest + 1e-9))  # whole seconds it may move earlier
            times = s.takeoff_s + np.arange(-(n + w), w + 1, dtype=np.float64)
            held = _blocked(plan, survey_map, s, others, times)
            if not held[n:].any():
                continue  # clear at its time
            ok = [k for k in range(w, n + w) if not held[k - w:k + w + 1].any()]
            if not ok:
                continue  # nowhere it may go: the flight will hold it
            sorties[i] = replace(s, takeoff_s=float(times[ok[-1]]))
            tracks[i] = sortie_track(plan, survey_map, sorties[i])
            moved = True
        if not moved:
            break
    return first_at_zero(sorties)
