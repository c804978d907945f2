"""``plan_fleet``: partition the targets into loop slots, plan each slot's loop and the relief schedule.

Steps: leg times (:mod:`.costs`); candidate partitions from every solver of the method
(:mod:`.baselines`, :mod:`.learner`), each valued the same way -- a loop per slot (LKH-3
tour, plus extra passes of heavy targets on a ``patrol`` map), the relief cycle of
:mod:`.relief` -- and the best kept; its cell loops, the vehicles' take-off pads away from
them (:mod:`.pads`, the legs re-timed from them), handover points and sorties, the take-offs
the flight's rule would hold moved earlier (:mod:`.tracks`); the work-rate lower bound
(:mod:`.bound`).  ``solver`` names what produced the value and ``stats["solvers"]`` every
solver's value in the same run.

Methods: ``improved`` (every solver below, the best kept), or one solver alone: ``split``
(the best single loop cut into N equal-time arcs), ``ortools`` (OR-Tools min-max routing),
``pyvrp`` (PyVRP, bisected route cap), ``learner`` (the partition learner, started from the
split).  ``docs/fleet.md`` has the model and the measured choices.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from mavsurv.errors import InputError
from mavsurv.planning.fleet.baselines import Partition, ortools_partition, pyvrp_partition, split_partition
from mavsurv.planning.fleet.bound import BOUND_SOURCE, fleet_lower_bound
from mavsurv.planning.fleet.costs import FleetCosts, loop_timing, sequence_loop, sequence_timing, slot_sequence
from mavsurv.planning.fleet.pads import fleet_pads
from mavsurv.planning.fleet.records import DroneLoop, FleetPlan
from mavsurv.planning.fleet.relief import ReliefError, best_cycle, sorties_for
from mavsurv.planning.fleet.tracks import clear_takeoffs
from mavsurv.planning.patrol.bounds import check_bound
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.survey_map import SurveyMap

FLEET_METHODS = ("improved", "split", "ortools", "pyvrp", "learner")
class FleetEvaluator:
    """Values a partition by the search model: a loop per slot over its targets, handover at a target."""

    def __init__(self, costs: FleetCosts, spec: FleetSpec, patrol: bool) -> None:
        self.costs, self.spec, self.patrol = costs, spec, patrol
        self._cache: dict[tuple[int, ...], tuple[list[int], Any]] = {}
        self.evaluations = 0

    def slot(self, members: list[int]) -> tuple[list[int], Any]:
        """The visit sequence and relief timing of one slot (cached)."""
        key = tuple(sorted(members))
        hit = self._cache.get(key)
        if hit is None:
            seq = slot_sequence(self.costs, key, self.patrol)
            hit = (seq, sequence_timing(self.costs, seq)[0])
            self._cache[key] = hit
        return hit

    def __call__(self, parts: Partition) -> float:
        """The fleet value (worst weighted lag, relief included); inf when a slot is empty or too long."""
        self.evaluations += 1
        if any(not p for p in parts):
            return math.inf
        try:
            return best_cycle([self.slot(p)[1] for p in parts], self.spec).value
        except ReliefError:
            return math.inf


def check_fleet_inputs(costs: FleetCosts, spec: FleetSpec) -> None:
    """Refuse, before any search, a fleet that cannot work at all (one line, exit 2)."""
    smap = costs.survey_map
    if spec.drones > smap.n_targets:
        raise InputError(f"the fleet has {spec.drones} drones for {smap.n_targets} targets: each drone needs a "
                         "target of its own (fewer --drones)")
    for i, t in enumerate(smap.targets):
        out, back = costs.target_out_back(i)
        if not (math.isfinite(out) and math.isfinite(back)):
            raise InputError(f"target {t.name} is unreachable from base {list(costs.base)}")
        need = out + back
        if need > spec.endurance_s:
            raise InputError(f"target {t.name} is {out:.0f} s out and {back:.0f} s back from base at "
                             f"{costs.speed_m_s:g} m/s, climb and descent included: a sortie of at least {need:.0f} s, "
                             "more than the endurance "
                             f"of {spec.endurance_s:g} s")


def fleet_costs(survey_map: SurveyMap, spec: FleetSpec, speed_m_s: float, hold_s: float) -> FleetCosts:
    """The leg times of a fleet map, after the checks of :func:`check_fleet_inputs` (call it before long work)."""
    if survey_map.objective not in ("tour", "patrol"):
        raise InputError(f"a fleet patrols a loop: the map's objective is {survey_map.objective}, not tour or patrol")
    if not (math.isfinite(speed_m_s) and speed_m_s > 0 and math.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"speed_m_s={speed_m_s}, hold_s={hold_s} not understood.")
    base = spec.base if spec.base is not None else survey_map.start
    try:
        pads = fleet_pads(survey_map, base, spec.vehicles)
    except ValueError as exc:
        raise InputError(f"the fleet's take-off pads: {exc}") from None
    costs = FleetCosts.build(survey_map, base, speed_m_s, hold_s,
                             top_alt_m=spec.altitude_m(spec.vehicles, survey_map.altitude_m), pads=pads)
    check_fleet_inputs(costs, spec)
    return costs


def plan_fleet(survey_map: SurveyMap, spec: FleetSpec | None = None, *, seed: int = 0, speed_m_s: float = 5.0,
               hold_s: float = 5.0, method: str = "improved", time_limit_s: float | None = None,
               progress: Callable[[int, int], None] | None = None, costs: FleetCosts | None = None) -> FleetPlan:
    """Plan a fleet patrol of ``survey_map`` (module text).

    Args:
        survey_map: a ``tour`` or ``patrol`` map.
        spec: the fleet (None: the map's ``fleet:`` block).
        seed: the learner's and PyVRP's seed; same seed, same plan (with ``time_limit_s`` None).
        speed_m_s: cruise speed of the missions (the time lags' clock).
        hold_s: hover at every pass over a target cell.
        method: one of :data:`FLEET_METHODS`.
        time_limit_s: the wall-clock budget of each search solver (OR-Tools, PyVRP, the learner);
            None = work budgets instead (OR-Tools' solution count, PyVRP's iterations, the learner's
            episodes), so that the same seed gives the same plan on any machine.
        progress: ``progress(done, total)`` after each solver.
        costs: the map's :func:`fleet_costs` at this speed and hold, if already made (checked).

    Raises:
        InputError: no fleet, a map objective without loops, a fleet that cannot work.
        ValueError: an unknown method or a bad speed/hold.
    """
    spec = spec if spec is not None else survey_map.fleet
    if spec is None:
        raise InputError(f"map {survey_map.name} has no fleet: block (give --drones and --endurance-s)")
    if method not in FLEET_METHODS:
        raise ValueError(f"method={method!r} not understood for a fleet ({', '.join(FLEET_METHODS)}).")
    t0 = time.perf_counter()
    if costs is None or (costs.speed_m_s, costs.hold_s) != (speed_m_s, hold_s):
        costs = fleet_costs(survey_map, spec, speed_m_s, hold_s)
    base = costs.base
    evaluator = FleetEvaluator(costs, spec, survey_map.objective == "patrol")
    n = spec.drones
    runs: dict[str, Callable[[], Partition | None]] = {
        "split": lambda: split_partition(costs, n, evaluator),
        "ortools-minmax": lambda: ortools_partition(costs, n, spec.endurance_s, time_limit_s),
        "pyvrp": lambda: pyvrp_partition(costs, n, spec.endurance_s, time_limit_s, seed),
    }
    wanted = {"improved": list(runs), "split": ["split"], "ortools": ["ortools-minmax"], "pyvrp": ["pyvrp"],
              "learner": ["split"]}[method]
    results: dict[str, tuple[Partition, float, float]] = {}
    steps = len(wanted) + (method in ("improved", "learner"))
    for name in wanted:
        ts = time.perf_counter()
        parts = runs[name]()
        if parts is not None:
            results[name] = (parts, evaluator(parts), time.perf_counter() - ts)
        if progress is not None:
            progress(len(results), steps)
    start_v = min((r[1] for r in results.values()), default=math.inf)
    if method in ("improved", "learner") and math.isfinite(start_v):  # nothing to learn from where nothing fits
        from mavsurv.planning.fleet.learner import learn_partition

        start = min(results.values(), key=lambda r: r[1])[0]
        ts = time.perf_counter()
        learned = learn_partition(evaluator, start, seed=seed, time_limit_s=time_limit_s, cost=costs.cost)
        results[learned.label] = (learned.parts, learned.value, time.perf_counter() - ts)
        if progress is not None:
            progress(steps, steps)
    if not results:
        raise InputError("no solver found routes within the endurance (a longer --endurance-s or more --drones)")
    built: dict[str, FleetPlan | None] = {}
    for name, (parts, model_v, _dt) in results.items():  # every candidate as flown: cell loops, their handovers
        try:
            ok = math.isfinite(model_v)
            built[name] = _build(survey_map, spec, costs, evaluator, parts, name, base) if ok else None
        except ReliefError:  # a lone target's hop that crosses another target's cell can outgrow a tight battery
            built[name] = None
    final = {name: p.worst_weighted_time_lag_s if p is not None else math.inf for name, p in built.items()}
    solver = min(final, key=lambda name: (final[name], list(final).index(name)))
    plan = built[solver]
    if plan is None:
        raise InputError("no partition fits the endurance: every slot's loop plus its legs to and from base must "
                         "fit one battery (a longer --endurance-s or more --drones)")
    stats: dict[str, Any] = {
        "solvers": {name: {"value_s": round(final[name], 6) if math.isfinite(final[name]) else None,
                           "model_value_s": round(v, 6) if math.isfinite(v) else None, "time_s": round(dt, 4)}
                    for name, (_p, v, dt) in results.items()},
        "evaluations": evaluator.evaluations, "plan_time_s": round(time.perf_counter() - t0, 4),
        "handover_cycle_s": plan.stats["handover_cycle_s"], "laps": plan.stats["laps"],
    }
    return replace(plan, stats=stats)


def _build(smap: SurveyMap, spec: FleetSpec, costs: FleetCosts, evaluator: FleetEvaluator, parts: Partition,
           solver: str, base: tuple[int, int]) -> FleetPlan:
    """The cell loops, relief schedule and lags of a partition (legs timed from pads away from the loops)."""
    seqs = [evaluator.slot(p)[0] for p in parts]
    cell_loops = [sequence_loop(costs, seq) for seq in seqs]
    try:
        pads = fleet_pads(smap, base, spec.vehicles, avoid={c for lp in cell_loops for c in lp})
    except ValueError:  # no room away from the loops: the pads near the base (the flight holds what it must)
        pads = costs.pads
    near_base = costs
    if pads != costs.pads:
        costs = FleetCosts.build(smap, base, costs.speed_m_s, costs.hold_s,
                                 top_alt_m=spec.altitude_m(spec.vehicles, smap.altitude_m), pads=pads)
    loops, timings, handover, lengths = [], [], [], []
    for p, loop in zip(parts, cell_loops, strict=True):
        timing, idx, length = loop_timing(costs, loop, p)
        loops.append(loop)
        timings.append(timing)
        handover.append(idx)
        lengths.append(length)
    cycle = best_cycle(timings, spec)
    # the handover cell moves the pause: one pass of slot-by-slot descent over the targets' cells
    for k, (loop, p) in enumerate(zip(loops, parts, strict=True)):
        own = {smap.targets[i].cell for i in p}
        for q in sorted({loop.index(c) for c in own} - {handover[k]}):
            timing = loop_timing(costs, loop, p, handover=q)[0]
            if timing.max_laps(spec.endurance_s) < 1:
                continue
            trial = best_cycle([*timings[:k], timing, *timings[k + 1:]], spec)
            if trial.value < cycle.value * (1 - 1e-9):
                timings[k], handover[k], cycle = timing, q, trial
    sorties, period = sorties_for(timings, cycle, spec, handover)
    names = [t.name for t in smap.targets]
    drones = []
    for k, (loop, timing, length, seq) in enumerate(zip(loops, timings, lengths, seqs, strict=True)):
        order = list(dict.fromkeys(names[i] for i in seq))
        drones.append(DroneLoop(slot=k + 1, sysid=k + 1, loop=loop, loop_length_m=length, loop_time_s=timing.lap_s,
                                targets=tuple(order)))
    lags = {name: cycle.lags_s[name] for name in names}
    # valid for this plan's pads, and no more than the map's bound with the pads nearest the base
    lower = check_bound(min(fleet_lower_bound(costs, spec), fleet_lower_bound(near_base, spec)), cycle.value,
                        BOUND_SOURCE)
    plan = FleetPlan(map_name=smap.name, objective=smap.objective, spec=spec, base=base, drones=tuple(drones),
                     sorties=sorties, schedule_period_s=period, time_lags_s=lags,
                     worst_weighted_time_lag_s=cycle.value, lower_bound=lower, bound_source=BOUND_SOURCE,
                     solver=solver, speed_m_s=costs.speed_m_s, hold_s=costs.hold_s,
                     stats={"handover_cycle_s": round(cycle.cycle_s, 6), "laps": list(cycle.laps)}, pads=costs.pads)
    return replace(plan, sorties=clear_takeoffs(plan, smap))
