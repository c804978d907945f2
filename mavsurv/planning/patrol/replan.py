"""Re-planning a ``tour``/``patrol`` loop after the site changed, from the old plan (:mod:`.warm`).

:func:`replan_loop` is :func:`.plan.plan_loop` started from an old plan:

1. **Repair** the old visit order on the new map (:func:`.warm.repaired_sequence`:
   removed targets dropped, added ones at their cheapest place, moved ones kept in
   place; the new leg costs re-route every leg around new no-fly cells).
2. **Polish** it with 2-opt/Or-opt (:mod:`.polish`) on the new legs; a patrol
   then adds or drops passes (:func:`.patrol_learner.insert_passes`) from both the
   old sequence (its extra passes) and the polished tour, and keeps the better.
3. **Certify** it with the cold plan's kind of bound: Held–Karp up to
   :data:`.plan.HELD_KARP_TARGETS` targets (the very bound of a cold plan), else
   the 1-tree bound started from the old plan's multipliers
   (:mod:`.multipliers`), which is what makes the re-plan fast; a patrol's bound
   (:func:`.bounds.patrol_bound`) is built on that tour bound as in a cold plan.
   Up to :data:`.exact_patrol.MAX_TARGETS` the exhaustive patrol search (and up
   to :data:`.patrol_learner.TREE_TARGETS` the patrol learner) runs as in a cold
   plan, from the repaired sequence as its incumbent.
4. **Compare** where that is cheap: when the bound does not prove the repaired
   loop optimal, the cold plan's sequence planner (LKH-3 beyond Held–Karp's
   size) runs too and the better loop is flown; the plan's ``solver`` names the one
   that produced it (``warm-start+polish`` or ``lkh (warm start 0.41 % longer)``),
   never hiding a warm start that did worse.
5. **Reuse legs**: a leg of the old loop whose cells are still legal moves and
   whose length is the new shortest one is flown as before; only the others run
   Dijkstra.

The work is counted in ``stats`` (``polish_rounds``, ``bound_steps``: minimum
spanning trees, ``dijkstra_sources``) so that it can be compared with a cold
plan (``benchmarks/bench_warm_start.py``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import dijkstra

from mavsurv.planning.patrol.baselines import lkh_tour
from mavsurv.planning.patrol.bounds import check_bound
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.planning.patrol.loop import evaluate_loop, rotate_for_legs, sequence_length
from mavsurv.planning.patrol.lp_bound import PLAN_BOUND_SOURCE, plan_bounds
from mavsurv.planning.patrol.multipliers import WARM_PATIENCE, WARM_SETTLE_RTOL, lagrangian_one_tree
from mavsurv.planning.patrol.plan import (
    _HK_SRC,
    _ONE_TREE,
    BOUND_MEMORY_KEY,
    DEFAULT_EXACT_PATROL_S,
    HELD_KARP_TARGETS,
    MULTIPLIERS_KEY,
    PASS_MEMORY_KEY,
    LoopPlan,
    _Planned,
    _route,
)
from mavsurv.planning.patrol.polish import counted_polish
from mavsurv.planning.patrol.warm import WarmStart, repaired_sequence
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap

FloatArray = npt.NDArray[np.float64]
SOLVER = "warm-start"
_EPS = 1e-9


def replan_loop(survey_map: SurveyMap, warm: WarmStart, *, objective: str | None = None, seed: int = 0,
                speed_m_s: float = 5.0, hold_s: float = 5.0) -> LoopPlan:
    """Plan ``survey_map``'s tour or patrol from the old plan ``warm`` (usable: ``warm.problem_for`` is "").

    Raises:
        ValueError: ``warm`` cannot seed this plan (the caller checks :meth:`.WarmStart.problem_for` first).
        InvalidBoundError: a lower bound above the value it certifies (a defect, exit 1).
    """
    goal = objective or survey_map.objective
    problem = warm.problem_for(survey_map, goal)
    if problem:
        raise ValueError(f"warm start not usable: {problem}")
    t0 = time.perf_counter()
    k = survey_map.n_targets
    g = survey_map.grid
    term_start, term_end = g.index(survey_map.start), g.index(survey_map.end)
    dist_graph = MoveGraph.build(survey_map)
    if goal == "tour":
        graph = dist_graph
        tdist, sources = _distances(graph, warm)
        dist = tdist
        out = _tour(dist[:k, :k], warm, survey_map)
    else:
        graph = MoveGraph.build(survey_map, hold_m=hold_s * speed_m_s)
        tdist, sources = _distances(graph, warm)
        cost = tdist[:k, :k] / speed_m_s
        dist = _start_end_distances(dist_graph, term_start, term_end)  # rotation and legs: two rows suffice
        ret = np.full(k, 2.0 * g.cell_size_m / speed_m_s + hold_s)
        weights = np.array([t.weight for t in survey_map.targets])
        out = _patrol(cost, weights, ret, warm, survey_map, seed)
        sources += 2
    seq = rotate_for_legs(out.seq, dist, k, k + 1)
    loop, dijkstra_sources = _cells_reusing(graph, seq, warm, tdist)
    ev = evaluate_loop(survey_map, loop, speed_m_s, hold_s)
    value = ev.length_m if goal == "tour" else ev.worst_weighted_lag_s
    route = _route(dist_graph, loop, "improved", seed)
    stats = {**out.stats, "dijkstra_sources": sources + dijkstra_sources + 2,
             "plan_time_s": round(time.perf_counter() - t0, 4)}
    multipliers, memory, bounds = (stats.pop(x, None) for x in (MULTIPLIERS_KEY, PASS_MEMORY_KEY, BOUND_MEMORY_KEY))
    lower = check_bound(out.lower_bound, value, out.bound_source)
    words = out.optimality
    if goal == "patrol" and lower >= value * (1 - 1e-9):
        words = "optimal over every loop (the lower bound is met)"
    return LoopPlan(route=route, loop=loop, evaluation=ev, objective=goal, method="improved", solver=out.solver,
                    value=value, lower_bound=lower, bound_source=out.bound_source, optimality=words,
                    speed_m_s=speed_m_s, hold_s=hold_s, stats=stats, visits=tuple(seq), multipliers=multipliers,
                    leg_costs=tdist, pass_memory=memory, bound_memory=bounds)


def _distances(graph: MoveGraph, warm: WarmStart) -> tuple[FloatArray, int]:
    """The graph's terminal distances (and the Dijkstra runs): from the old plan's where it saved them."""
    from mavsurv.planning.patrol.leg_reuse import reused_distances

    if warm.leg_costs is None or warm.old_map is None or warm.leg_hold_m != graph.hold_m:
        return graph.terminal_distances(), len(graph.terminals)
    return reused_distances(warm.old_map, graph, warm.leg_costs, warm.old_rows(graph.survey_map))


def _start_end_distances(graph: MoveGraph, start: int, end: int) -> FloatArray:
    """A terminal matrix with only the start and end rows and columns filled (moves are symmetric)."""
    k = graph.n_targets
    idx = np.asarray(graph.terminals, dtype=np.int64)
    rows = np.atleast_2d(dijkstra(graph.matrix, directed=True, indices=[start, end]))[:, idx]
    out = np.full((k + 2, k + 2), np.inf)
    out[k:, :] = rows
    out[:, k:] = rows.T
    return out


def _repaired_tour(cost: FloatArray, warm: WarmStart, smap: SurveyMap,
                   unit: str) -> tuple[list[int], float, str, dict[str, Any]]:
    """The repaired old tour, polished unless its bound already proves it optimal; the bound and its stats."""
    rep = repaired_sequence(warm, smap, cost, once=True)
    repaired = sequence_length(rep.seq, cost)
    lb, src, stats = _tour_bound(cost, list(rep.seq), warm, smap, unit)
    seq, rounds = list(rep.seq), 0
    if lb < repaired * (1 - _EPS):
        seq, rounds = counted_polish(rep.seq, cost)
    polished = sequence_length(seq, cost)
    stats.update({"warm_start": {**rep.to_dict(), "from": warm.path}, "polish_rounds": rounds,
                  "repaired_value": round(repaired, 6), "polished": polished < repaired - _EPS * repaired})
    return seq, lb, src, stats


def _tour_bound(cost: FloatArray, seq: list[int], warm: WarmStart, smap: SurveyMap,
                unit: str) -> tuple[float, str, dict[str, Any]]:
    """The cold plan's kind of tour bound: Held–Karp up to its size, else the 1-tree from the old multipliers."""
    k = cost.shape[0]
    if k <= HELD_KARP_TARGETS:
        hk = held_karp(cost)
        return hk.length, _HK_SRC, {"states": hk.states, "_hk_order": list(hk.order)}
    pi0 = warm.multipliers_for(smap, unit)
    ot = lagrangian_one_tree(cost, sequence_length(seq, cost), pi0=pi0, patience=10 if pi0 is None else WARM_PATIENCE,
                            settle_rtol=0.0 if pi0 is None else WARM_SETTLE_RTOL)
    src = _ONE_TREE + (", started from the old plan's multipliers" if pi0 is not None else "")
    return ot.bound, src, {"bound_steps": ot.steps, MULTIPLIERS_KEY: ot.pi}


def _tour(cost: FloatArray, warm: WarmStart, smap: SurveyMap) -> _Planned:
    seq, lb, src, stats = _repaired_tour(cost, warm, smap, "m")
    length = sequence_length(seq, cost)
    hk_order = stats.pop("_hk_order", None)
    label = SOLVER + ("+polish" if stats["polished"] else "")
    if lb >= length * (1 - _EPS):
        return _Planned(seq=seq, solver=label, stats=stats, lower_bound=lb, bound_source=src,
                        optimality="optimal (the lower bound is met)")
    # not proved: the cold plan's own sequence planner is cheap here; never fly a worse warm start
    alt = list(hk_order) if hk_order is not None else list(lkh_tour(cost).order)
    alt_len = sequence_length(alt, cost)
    stats["cold_check_value"] = round(alt_len, 6)
    if alt_len < length * (1 - _EPS):
        name = "fallback-exact" if hk_order is not None else "lkh"
        label = f"{name} (warm start {100 * (length / alt_len - 1):.2f} % longer)"
        seq, length = alt, alt_len
    words = "optimal (the lower bound is met)" if lb >= length * (1 - _EPS) else ""
    return _Planned(seq=seq, solver=label, stats=stats, lower_bound=lb, bound_source=src, optimality=words)


def _patrol(cost: FloatArray, weights: FloatArray, ret: FloatArray, warm: WarmStart, smap: SurveyMap,
            seed: int) -> _Planned:
    from mavsurv.planning.patrol.exact_patrol import MAX_TARGETS, exact_patrol
    from mavsurv.planning.patrol.patrol_learner import TREE_TARGETS, insert_passes, learn_patrol, model_for
    from mavsurv.planning.patrol.patrol_learner import objective as value_of

    k = cost.shape[0]
    tour, tour_low, _, stats = _repaired_tour(cost, warm, smap, "s")
    tour_len = sequence_length(tour, cost)
    stats.pop("_hk_order", None)
    old_bound = warm.bound_memory_for(smap)
    floor, lp, stats[BOUND_MEMORY_KEY] = plan_bounds(cost, weights, ret, tour_low, tour_len, old_bound)
    stats.update(lp_solves=stats[BOUND_MEMORY_KEY].lp_solves,
                 lp_seed_sets=0 if old_bound is None else len(old_bound.cut_sets))
    model = model_for(cost, weights, ret, floor, 2 * k)
    stats.update(tour_value_s=round(value_of(tour, model), 6), max_passes=model.max_passes,
                 combinatorial_bound_s=floor, rate_lp_bound_s=lp)
    floor, src = max(floor, lp), PLAN_BOUND_SOURCE  # as in a cold plan
    old = repaired_sequence(warm, smap, cost, once=False).seq
    if k > TREE_TARGETS and warm.pass_record is not None:  # the pass learner, seeded: no insertion runs here
        from mavsurv.planning.patrol.pass_seed import seeded_passes

        rounds = _rounds(cost, tour, tour_low, tour_len)
        seq, label = seeded_passes(cost, weights, rounds, old, warm, smap, seed, stats)
        stats["repaired_value"] = round(value_of(old, model), 6)
        return _Planned(seq=list(seq), solver=label, stats=stats, lower_bound=floor, bound_source=src)
    cands = [(value_of(s, model), i, s) for i, s in enumerate((insert_passes(old, model),
                                                               insert_passes(tuple(tour), model)))]
    best_value, which, best = min(cands)
    stats["repaired_value"] = round(value_of(old, model), 6)
    label = SOLVER + ("+insertion" if which == 0 else "+polish+insertion")
    if k <= MAX_TARGETS:  # as a cold plan: the exhaustive search, from the repaired sequence
        ex = exact_patrol(model, best, DEFAULT_EXACT_PATROL_S)
        stats.update(nodes=ex.nodes, complete=ex.complete)
        words = (f"optimal (exhaustive within {model.max_passes} passes per loop)" if ex.complete
                 else f"not proved: the exhaustive search was cut at {ex.nodes:,} nodes by its time limit")
        return _Planned(seq=list(ex.seq), solver="exact (from the warm start)", stats=stats, lower_bound=floor,
                        bound_source=src, optimality=words)
    if k <= TREE_TARGETS:  # as a cold plan: the patrol learner, from the repaired sequence
        pl = learn_patrol(model, seed, time_limit_s=60.0, max_trials=20000, incumbent=best)
        stats.update(trials=pl.trials, states=pl.states, converged=pl.converged)
        if pl.value < best_value * (1 - _EPS):
            best, label = pl.seq, "learner (from the warm start)"
        words = (f"optimal within {model.max_passes} passes per loop (learner converged)" if pl.converged
                 else f"not proved: the learner stopped at its cap ({pl.trials:,} trials) before converging")
        return _Planned(seq=list(best), solver=label, stats=stats, lower_bound=floor, bound_source=src,
                        optimality=words)
    rounds = list(tour)
    if tour_low < tour_len * (1 - _EPS):  # the tour is not proved: compare with the cold plan's, cheap here
        cold_tour = list(held_karp(cost).order if k <= HELD_KARP_TARGETS else lkh_tour(cost).order)
        alt = insert_passes(tuple(cold_tour), model)
        alt_value = value_of(alt, model)
        stats["cold_check_value"] = round(alt_value, 6)
        if sequence_length(cold_tour, cost) < tour_len * (1 - _EPS):
            rounds = cold_tour  # the pass learner's rounds follow the shorter tour, as in a cold plan
        if alt_value < best_value * (1 - _EPS):
            name = "heldkarp" if k <= HELD_KARP_TARGETS else "lkh"
            label = f"{name}+insertion (warm start {100 * (best_value / alt_value - 1):.2f} % worse)"
            best, best_value = alt, alt_value
    # the old file kept no pass-learner record (e.g. an older mavsurv wrote it): the pass-count learner learns
    # afresh, as a cold plan does, against the best tour + insertion loop; the warm start saves the legs and bound
    from mavsurv.planning.patrol.pass_learner import against_heuristic

    stats["pass_learner"] = f"cold: {warm.pass_note}"
    learned, learned_label, stats[PASS_MEMORY_KEY] = against_heuristic(cost, weights, rounds, seed, None,
                                                                        (tuple(best), best_value, label), stats)
    if learned_label != label:
        best, label = learned, learned_label + (" (from the warm start)" if rounds == list(tour) else " (re-plan)")
    return _Planned(seq=list(best), solver=label, stats=stats, lower_bound=floor, bound_source=src)


def _rounds(cost: FloatArray, tour: list[int], tour_low: float, tour_len: float) -> list[int]:
    """The pass learner's rounds: the repaired tour, or the cold plan's (cheap here) when not proved and shorter."""
    k = cost.shape[0]
    if tour_low >= tour_len * (1 - _EPS):
        return tour
    alt = list(held_karp(cost).order if k <= HELD_KARP_TARGETS else lkh_tour(cost).order)
    return alt if sequence_length(alt, cost) < tour_len * (1 - _EPS) else tour


def _cells_reusing(graph: MoveGraph, seq: Sequence[int], warm: WarmStart,
                   tdist: FloatArray) -> tuple[tuple[Cell, ...], int]:
    """The cell loop of ``seq``: old legs still legal and as short as the new shortest leg, Dijkstra for the others.

    ``tdist`` is the graph's terminal-distance matrix; returns the loop and the Dijkstra sources it ran.
    """
    g = graph.survey_map.grid
    term = graph.terminals
    m = graph.matrix
    n = len(seq)
    cand: dict[int, tuple[Cell, ...]] = {}
    for q in range(n):
        old = warm.legs.get((g.cell(term[seq[q]]), g.cell(term[seq[(q + 1) % n]])))
        if old is not None and len(old) > 1:
            cand[q] = old
    reused: dict[int, tuple[Cell, ...]] = {}
    if cand:
        flat = [[g.index(c) for c in path] for path in cand.values()]
        src = np.concatenate([f[:-1] for f in flat])
        dst = np.concatenate([f[1:] for f in flat])
        w = np.asarray(m[src, dst]).ravel()  # 0 = no such edge: the move is no longer legal
        ends = np.cumsum([len(f) - 1 for f in flat])
        for (q, path), seg in zip(cand.items(), np.split(w, ends[:-1]), strict=True):
            if np.all(seg > 0) and float(seg.sum()) <= tdist[seq[q], seq[(q + 1) % n]] * (1 + _EPS):
                reused[q] = path
    need = [(term[seq[q]], term[seq[(q + 1) % n]]) for q in range(n) if q not in reused]
    fresh = graph.paths(need) if need else {}
    out: list[Cell] = [g.cell(term[seq[0]])]
    for q in range(n):
        path = reused.get(q) or fresh[(term[seq[q]], term[seq[(q + 1) % n]])]
        out.extend(path[1:])
    return tuple(out), len({a for a, _ in need})
