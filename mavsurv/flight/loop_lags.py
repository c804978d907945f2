"""Revisit intervals of a flown patrol loop, measured over the loops after the first (issue 9).

A tour/patrol mission (:func:`mavsurv.mission.builder.build_mission` with a
route's ``loop_span``) flies the take-off leg, then the loop block that ends with
the waypoint before the DO_JUMP, repeated, then the return leg.  The times at
which that last loop waypoint is reached (MISSION_ITEM_REACHED) split the flight
into loops ``L_1 … L_n``.  A target's measured revisit intervals are the times
between its consecutive visits (entries into the acceptance circle, as in
:mod:`.timelag`) whose later visit falls in loops 2 … n: the first loop's own
passes start the clock, the take-off and return legs are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

from mavsurv.flight.fly import FlightReport
from mavsurv.mission.items import MavCmd, Mission

_SLACK_S = 0.1
"""A visit of the last loop waypoint's own target precedes its MISSION_ITEM_REACHED slightly."""


@dataclass(frozen=True, slots=True, kw_only=True)
class LoopRevisits:
    """One target's revisit intervals over the loops after the first.

    Args:
        intervals: ``(time of the later visit, interval)`` pairs, in time order (s).
        max_revisit_s: the largest interval (None without one).
    """

    intervals: tuple[tuple[float, float], ...]
    max_revisit_s: float | None


def loop_boundaries(report: FlightReport, mission: Mission) -> list[float]:
    """Track times at which each loop ended (the last loop waypoint was reached); [] without a loop."""
    jumps = [it for it in mission.items if it.command == MavCmd.DO_JUMP]
    if not jumps:
        return []
    last_seq = jumps[0].seq - 1
    return [t for s, t in zip(report.reached_seqs, report.reached_times_s, strict=False) if s == last_seq]


def loop_revisits(report: FlightReport, mission: Mission) -> dict[str, LoopRevisits]:
    """Each target's revisit intervals whose later visit lies in loops 2 … n (see the module text)."""
    ends = loop_boundaries(report, mission)
    out: dict[str, LoopRevisits] = {}
    for name, tv in report.targets.items():
        pairs: list[tuple[float, float]] = []
        if len(ends) >= 2:
            lo, hi = ends[0] + _SLACK_S, ends[-1] + _SLACK_S
            times = tv.entry_times_s
            for a, b in zip(times, times[1:], strict=False):
                if lo < b <= hi:
                    pairs.append((b, b - a))
        out[name] = LoopRevisits(intervals=tuple(pairs), max_revisit_s=max((d for _, d in pairs), default=None))
    return out


def loop_report(report: FlightReport, mission: Mission, planned_s: dict[str, float]) -> dict[str, object]:
    """The ``fly --json`` ``loops`` object: loop count and, per target, measured vs planned time lag."""
    rev = loop_revisits(report, mission)
    rows: dict[str, object] = {}
    for name, r in rev.items():
        plan_s = planned_s.get(name)
        meas = r.max_revisit_s
        rows[name] = {
            "max_revisit_s": None if meas is None else round(meas, 3),
            "planned_time_lag_s": None if plan_s is None else round(plan_s, 3),
            "ratio": None if meas is None or not plan_s else round(meas / plan_s, 4),
            "intervals": len(r.intervals),
        }
    return {"count": len(loop_boundaries(report, mission)), "targets": rows}


def plot_revisits(report: FlightReport, mission: Mission, planned_s: dict[str, float], path: str | object) -> None:
    """``patrol.png``: each target's revisit intervals over flight time, with its planned time lag dashed."""
    import os

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mavsurv.atomic import write_with

    fig = Figure(figsize=(8.0, 4.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ends = loop_boundaries(report, mission)
    for k, (name, tv) in enumerate(report.targets.items()):
        times = tv.entry_times_s
        xs = list(times[1:])
        ys = [b - a for a, b in zip(times, times[1:], strict=False)]
        color = f"C{k % 10}"
        ax.plot(xs, ys, "o-", color=color, ms=4, lw=1, label=name)
        if name in planned_s:
            ax.axhline(planned_s[name], color=color, ls="--", lw=0.8)
    for t in ends:
        ax.axvline(t, color="0.6", lw=0.6, ls=":")
    ax.set_xlabel("flight time of the later visit (s, sim); dotted: loop ends")
    ax.set_ylabel("revisit interval (s)")
    ax.set_title(f"{mission.name}: revisit intervals (dashed: planned time lag)", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    write_with(os.fspath(path), lambda p: fig.savefig(p, format="png", dpi=110))  # type: ignore[arg-type]
