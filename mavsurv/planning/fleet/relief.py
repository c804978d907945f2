"""The relief model: how sorties keep every loop slot flown, and the time lags that result.

Each slot ``k`` flies a closed loop of lap time ``T_k`` (holds included) and is handed over
at one fixed point of its loop, its **handover point** ``p_k`` (chosen by :mod:`.plan`: the
loop cell with the quickest take-off leg + return leg, or a target's cell where that is
better). All slots share one **handover cycle** ``H``: every ``H`` seconds a vehicle joins
slot ``k`` at ``p_k``, flies ``m_k`` whole laps (``m_k T_k <= H``, and take-off leg + ``m_k
T_k`` + return leg ``<= endurance_s``) and leaves from ``p_k`` for base. For the remaining
``W_k = H - m_k T_k`` no vehicle flies the slot's loop: the loop *pauses* at ``p_k`` and the
interval that spans ``p_k`` grows by ``W_k``. The slots' handovers are staggered by ``H /
N``.

Vehicles (``drones + spares`` of them) fly the handovers in turn: handover ``j`` (slot
``j mod N``) is flown by vehicle ``j mod V``, which next flies handover ``j + V``, ``V H / N``
later.  It must have landed and swapped its battery by then: ``V H / N >= m_k T_k + back_k +
swap_s + out_k'`` for every slot ``k`` and the slot ``k'`` of handover ``j + V``.  With
enough spares this holds with ``W_k = 0`` (a spare meets the loop's vehicle at ``p_k`` as it
leaves: no gap); without spares (``V = N``) it forces ``W_k >= out_k + back_k + swap_s``: the
slot's targets wait while its vehicle returns, swaps and flies out, and the wait counts.

:func:`best_cycle` tries every step ``b = m T_k`` (``b >= max T_k``): the laps that fit ``b``,
at the smallest ``H >= b`` the vehicles' turn allows, and keeps the one with the smallest
worst weighted lag (ties: the smaller sum of weighted lags, then the longer cycle); the
schedule then repeats every ``lcm(N, V)`` handovers.

**Take-off clearance.**  The flight holds a take-off while another vehicle could be over the
climbing vehicle's pad below its layer (:mod:`.clearance`); :func:`mavsurv.planning.fleet.tracks.clear_takeoffs`
moves the take-offs of these sorties that the rule would hold earlier, on their planned tracks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from mavsurv.planning.fleet.records import Sortie
from mavsurv.survey.fleet_spec import FleetSpec

_EPS = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class SlotTiming:
    """What the relief model needs of one slot's loop.

    Attributes:
        lap_s: one lap, holds included (> 0).
        out_s: take-off at base to arrival at the handover point.
        back_s: arrival at the handover point to landing at base (its hold included when it is a target).
        passes: target key -> arrival times at it within one lap, from the handover point.
        weights: target key -> weight.
    """

    lap_s: float
    out_s: float
    back_s: float
    passes: Mapping[str, Sequence[float]]
    weights: Mapping[str, float]

    def max_laps(self, endurance_s: float) -> int:
        """Whole laps one battery flies (0: not even one)."""
        return math.floor((endurance_s - self.out_s - self.back_s) / self.lap_s + _EPS)

    def lags(self, laps: int, cycle_s: float) -> dict[str, float]:
        """Per target, the longest interval between passes with ``laps`` laps per ``cycle_s``.

        The handover point's own target (offset 0) is passed once more as the vehicle arrives to leave.
        """
        out: dict[str, float] = {}
        for key, offs in self.passes.items():
            times = sorted(o + r * self.lap_s for r in range(laps) for o in offs)
            if 0.0 in offs and laps * self.lap_s < cycle_s - _EPS:
                times.append(laps * self.lap_s)
            if not times:
                out[key] = math.inf
                continue
            gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
            gaps.append(cycle_s - times[-1] + times[0])
            out[key] = max(gaps)
        return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Cycle:
    """The chosen handover cycle and what it gives.

    Attributes:
        cycle_s: ``H``.
        laps: per slot, ``m_k``.
        lags_s: target key -> time lag (s).
        value: the largest weighted lag.
    """

    cycle_s: float
    laps: tuple[int, ...]
    lags_s: dict[str, float]
    value: float


class ReliefError(ValueError):
    """A slot whose loop plus its legs to and from base does not fit one battery."""


def _succ(k: int, n: int, v: int) -> int:
    return (k + v) % n


def _feasible_cycle(slots: Sequence[SlotTiming], laps: Sequence[int], spec: FleetSpec) -> float:
    """The smallest ``H`` at which the vehicles' turn (module text) works with these laps."""
    n, v = len(slots), spec.drones + spec.spares
    return max(n * (laps[k] * s.lap_s + s.back_s + spec.swap_s + slots[_succ(k, n, v)].out_s) / v
               for k, s in enumerate(slots))


def evaluate_cycle(slots: Sequence[SlotTiming], laps: Sequence[int], cycle_s: float) -> Cycle:
    """The lags of a given cycle and laps."""
    lags: dict[str, float] = {}
    value = 0.0
    for s, m in zip(slots, laps, strict=True):
        for key, lag in s.lags(m, cycle_s).items():
            lags[key] = lag
            value = max(value, s.weights[key] * lag)
    return Cycle(cycle_s=cycle_s, laps=tuple(laps), lags_s=lags, value=value)


def _better(a: Cycle, b: Cycle, slots: Sequence[SlotTiming]) -> bool:
    """Whether ``a`` goes before ``b``.

    A smaller worst weighted lag; on a tie, a smaller sum of weighted lags; then a longer
    cycle (fewer take-offs and battery swaps).
    """
    tol = 1e-9 * max(1.0, b.value)
    if abs(a.value - b.value) > tol:
        return a.value < b.value
    w = {k: v for s in slots for k, v in s.weights.items()}
    sa, sb = (sum(w[k] * x for k, x in c.lags_s.items()) for c in (a, b))
    if abs(sa - sb) > 1e-9 * max(1.0, sb):
        return sa < sb
    return a.cycle_s > b.cycle_s + tol


def best_cycle(slots: Sequence[SlotTiming], spec: FleetSpec) -> Cycle:
    """The handover cycle with the smallest worst weighted lag (module text).

    Raises:
        ReliefError: a slot cannot fly one lap on one battery.
    """
    caps = []
    for k, s in enumerate(slots):
        cap = s.max_laps(spec.endurance_s)
        if cap < 1:
            raise ReliefError(f"slot {k + 1}'s loop takes {s.lap_s:.0f} s plus {s.out_s:.0f} s out and "
                              f"{s.back_s:.0f} s back from base, more than the endurance of {spec.endurance_s:g} s")
        caps.append(cap)
    h_min = max(s.lap_s for s in slots)
    steps = sorted({m * s.lap_s for s, cap in zip(slots, caps, strict=True) for m in range(1, cap + 1)
                    if m * s.lap_s >= h_min - _EPS} | {h_min})
    best: Cycle | None = None
    for b in steps:
        # the laps that fit b, at the smallest cycle >= b the vehicles' turn allows (valid: m_k T_k <= b <= h)
        laps = [min(cap, math.floor(b / s.lap_s + _EPS)) for s, cap in zip(slots, caps, strict=True)]
        h = max(b, _feasible_cycle(slots, laps, spec))
        cyc = evaluate_cycle(slots, laps, h)
        if best is None or _better(cyc, best, slots):
            best = cyc
    assert best is not None  # steps is never empty
    return best


def sorties_for(slots: Sequence[SlotTiming], cycle: Cycle, spec: FleetSpec,
                handover_index: Sequence[int]) -> tuple[tuple[Sortie, ...], float]:
    """The sorties of one period of the schedule and the period (``lcm(N, V)`` handovers).

    ``handover_index[k]`` is slot ``k``'s handover point as an index of its loop's cells.
    Times start at 0 with the first take-off.
    """
    n, v = len(slots), spec.drones + spec.spares
    events = math.lcm(n, v)
    step = cycle.cycle_s / n
    t0 = max(s.out_s for s in slots)
    out: list[Sortie] = []
    for j in range(events):
        k = j % n
        s = slots[k]
        join = t0 + j * step
        leave = join + cycle.laps[k] * s.lap_s
        sysid = j % v + 1
        out.append(Sortie(sysid=sysid, slot=k + 1, role="primary" if sysid <= spec.drones else "spare",
                          takeoff_s=join - s.out_s, join_s=join, leave_s=leave, land_s=leave + s.back_s,
                          join_index=handover_index[k], leave_index=handover_index[k]))
    period = events * step
    return tuple(first_at_zero(out)), period


def first_at_zero(sorties: Sequence[Sortie]) -> tuple[Sortie, ...]:
    """The sorties shifted so that the first take-off is at 0."""
    shift = -min(s.takeoff_s for s in sorties)
    return tuple(Sortie(sysid=s.sysid, slot=s.slot, role=s.role, takeoff_s=s.takeoff_s + shift,
                        join_s=s.join_s + shift, leave_s=s.leave_s + shift, land_s=s.land_s + shift,
                        join_index=s.join_index, leave_index=s.leave_index) for s in sorties)
