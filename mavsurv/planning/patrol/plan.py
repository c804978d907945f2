"""``plan_loop``: the entry point of the ``tour`` and ``patrol`` planners.

It builds the legal-move graph (:mod:`.graph`), the leg costs between targets, runs the chosen planner
over visit sequences, expands the best sequence into a cell loop, rotates it so that take-off leg +
return leg are shortest, evaluates the revisit intervals as the mission flies them
(:func:`.loop.evaluate_loop`) and certifies the result with a lower bound (:mod:`.bounds`, :mod:`.lp_bound`).

Methods: ``"improved"`` (default, the RL learners: :mod:`.learner`, :mod:`.patrol_learner`) and ``"exact"``
(the baselines: Held–Karp up to :data:`HELD_KARP_TARGETS` targets, OR-Tools beyond, for ``tour``;
:mod:`.exact_patrol` for ``patrol``).

Units: ``tour`` values are metres of loop; ``patrol`` values are seconds of
weighted time lag at ``speed_m_s`` with ``hold_s`` at every pass over a target.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from mavsurv.errors import InputError
from mavsurv.planning.patrol.baselines import lkh_tour, nn_polish, restarts_polish
from mavsurv.planning.patrol.bounds import check_bound, one_tree_bound
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.planning.patrol.learner import TourLearnerParams, learn_tour
from mavsurv.planning.patrol.loop import LoopEvaluation, evaluate_loop, rotate_for_legs, sequence_cells, sequence_length
from mavsurv.planning.patrol.lp_bound import PLAN_BOUND_SOURCE, plan_bounds
from mavsurv.planning.route import Route
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap

LOOP_METHODS: tuple[str, ...] = ("improved", "exact")
TOUR_SOLVERS: tuple[str, ...] = ("learner", "heldkarp", "lkh", "nn", "restarts")
"""Tour planners ``method="improved"`` can be forced to (``tour_solver``; the benchmark compares them)."""
PATROL_SOLVERS: tuple[str, ...] = ("exact", "learner", "insertion", "passes")
"""Patrol planners ``method="improved"`` can be forced to (``patrol_solver``)."""
HELD_KARP_TARGETS = 16
"""``tour --method exact`` runs Held–Karp up to this many targets, OR-Tools above."""
DEFAULT_EXACT_PATROL_S = 120.0
"""Wall-clock cap of the exhaustive patrol search when it is the default (up to 6 targets)."""
DEFAULT_ORTOOLS_S = 10.0
"""OR-Tools' default search budget (``benchmarks/bench_patrol.py`` gives it 60 s)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class LoopPlan:
    """A planned patrol loop and its certificate.

    Attributes:
        route: take-off leg + one loop + return leg, with ``loop_span`` set.
        loop: the loop's cells, first == last.
        evaluation: its revisit intervals at ``speed_m_s`` with holds.
        objective: "tour" or "patrol".
        method: the planner ("improved" or "exact") and ``solver`` the algorithm behind it.
        value: the objective reached (tour: ``loop_length_m``; patrol: worst weighted lag, s).
        lower_bound: a proven lower bound on the optimum of ``value``.
        bound_source: how the bound was obtained.
        optimality: "" or the words that say where the loop is proved optimal (e.g. "optimal
            (exhaustive within 10 passes per loop)": the patrol search space, not every walk).
        speed_m_s: cruise speed of the prediction.
        hold_s: hold at each target pass.
        stats: planner figures (trials, states, time, learned value before polishing, ...).
        visits: the visit sequence flown (target indices, from the loop's entry).
        multipliers: the 1-tree bound's node multipliers (None: no 1-tree ran), kept for a
            re-plan (:mod:`.replan`).
        leg_costs: the move graph's terminal distances the loop was planned on (targets, start,
            end; metres, holds included for a patrol), kept for a re-plan.
        pass_memory: what the pass-count learner learned (None: it did not run), kept for a re-plan.
        bound_memory: a patrol bound's cut sets and multipliers (:class:`.lp_bound.BoundMemory`), likewise.
    """

    route: Route
    loop: tuple[Cell, ...]
    evaluation: LoopEvaluation
    objective: str
    method: str
    solver: str
    value: float
    lower_bound: float
    bound_source: str
    optimality: str
    speed_m_s: float
    hold_s: float
    stats: dict[str, Any] = field(default_factory=dict, compare=False)
    visits: tuple[int, ...] = field(default=(), compare=False)
    multipliers: tuple[float, ...] | None = field(default=None, compare=False, repr=False)
    leg_costs: npt.NDArray[np.float64] | None = field(default=None, compare=False, repr=False)
    pass_memory: Any = field(default=None, compare=False, repr=False)
    bound_memory: Any = field(default=None, compare=False, repr=False)

    @property
    def gap(self) -> float:
        """``value / lower_bound − 1``: how far from optimal the loop can at most be."""
        return self.value / self.lower_bound - 1.0 if self.lower_bound > 0 else math.inf

    def _gap_pct(self) -> float:
        """The gap in percent for the text: float noise within :data:`.bounds.BOUND_RTOL` prints as 0.00."""
        return 0.0 if abs(self.gap) < 5e-7 else self.gap * 100

    def summary_lines(self) -> list[str]:
        """The text report of ``mavsurv plan`` for a loop."""
        ev = self.evaluation
        unit = "m" if self.objective == "tour" else "s"
        what = "loop length" if self.objective == "tour" else "worst weighted time lag"
        order = [t for c in self.loop[:-1] for t in self.route.survey_map.targets if t.cell == c]
        return [
            f"loop ({len(self.loop) - 1} moves, {ev.length_m:.1f} m, {ev.period_s:.1f} s at {self.speed_m_s:g} m/s"
            f" with {self.hold_s:g} s holds): visits {' -> '.join(t.name for t in order)} -> {order[0].name}",
            "time lags: " + ", ".join(f"{k} {v:.1f} s" for k, v in ev.time_lags_s.items()),
            f"{what} {self.value:.2f} {unit} by {self.solver}" + (f": {self.optimality}" if self.optimality else ""),
            f"lower bound {self.lower_bound:.2f} {unit} ({self.bound_source})  gap {self._gap_pct():.2f} %"
            + ("" if self.gap < 5e-5 else " (at most this far above the optimum)"),
        ]

    def to_dict(self) -> dict[str, Any]:
        """The loop keys of ``plan --json`` (issue 9)."""
        ev = self.evaluation
        return {
            "objective": self.objective,
            "solver": self.solver,
            "loop": [list(c) for c in self.loop],
            "loop_length_m": round(ev.length_m, 6),
            "loop_time_s": round(ev.period_s, 6),
            "time_lags_s": {k: round(v, 6) for k, v in ev.time_lags_s.items()},
            "passes": ev.passes,
            "worst_time_lag_s": round(ev.worst_time_lag_s, 6),
            "worst_weighted_time_lag_s": round(ev.worst_weighted_lag_s, 6),
            "objective_value": round(self.value, 6),
            "lower_bound": round(self.lower_bound, 6),
            "lower_bound_source": self.bound_source,
            "optimality": self.optimality or None,
            "gap": round(self.gap, 6) if math.isfinite(self.gap) else None,
            "speed_m_s": self.speed_m_s,
            "hold_s": self.hold_s,
            "stats": self.stats,
        }


def plan_loop(
    survey_map: SurveyMap,
    *,
    objective: str | None = None,
    method: str = "improved",
    seed: int = 0,
    speed_m_s: float = 5.0,
    hold_s: float = 5.0,
    time_limit_s: float | None = None,
    polish: bool = True,
    tour_solver: str | None = None,
    patrol_solver: str | None = None,
) -> LoopPlan:
    """Plan a ``tour`` or ``patrol`` loop over ``survey_map``.

    Args:
        survey_map: the map (its targets and weights).
        objective: "tour" or "patrol"; None = the map's own.
        method: "improved" (the default planner: the learner where it was measured to pay,
            else the best classical baseline, labelled) or "exact" (the baselines).
        seed: seed of the learner's and the restarts' generators; same seed, same loop.
        speed_m_s: cruise speed of the mission (the time lags' clock).
        hold_s: hover at every pass over a target cell.
        time_limit_s: None = the learners' trial budgets (same seed, same loop on any machine)
            and OR-Tools' default budget; a number = a wall-clock budget for the learner or the
            restarts (the result then depends on the machine) or for OR-Tools.
        polish: let the tour learner polish its best tours by 2-opt/Or-opt.
        tour_solver: force the tour planner of ``method="improved"``, one of
            :data:`TOUR_SOLVERS` (the benchmark's comparisons); None = the default choice.
        patrol_solver: force the patrol planner of ``method="improved"``, one of
            :data:`PATROL_SOLVERS`; None = exact up to 6 targets, the learner up to 8, the
            pass-count learner against tour + pass insertion above (measured: docs/patrol.md).

    Raises:
        ValueError: an unknown objective, method or tour solver.
        InvalidBoundError: a lower bound above the value it certifies (a defect, exit 1).
    """
    goal = objective or survey_map.objective
    if goal not in ("tour", "patrol"):
        raise ValueError(f"objective={goal!r} not understood (tour or patrol).")
    if method not in LOOP_METHODS:
        raise ValueError(f"method={method!r} not understood for objective {goal} ({', '.join(LOOP_METHODS)}).")
    if patrol_solver is not None and patrol_solver not in PATROL_SOLVERS:
        raise ValueError(f"patrol_solver={patrol_solver!r} not understood ({', '.join(PATROL_SOLVERS)}).")
    if tour_solver is not None and tour_solver not in TOUR_SOLVERS:
        raise ValueError(f"tour_solver={tour_solver!r} not understood ({', '.join(TOUR_SOLVERS)}).")
    if not (math.isfinite(speed_m_s) and speed_m_s > 0 and math.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"speed_m_s={speed_m_s}, hold_s={hold_s} not understood.")
    t0 = time.perf_counter()
    k = survey_map.n_targets
    dist_graph = MoveGraph.build(survey_map)
    dist = dist_graph.terminal_distances()
    if goal == "tour":
        graph, legs = dist_graph, dist
        out = _tour(dist[:k, :k], method, seed, time_limit_s, polish, tour_solver)
    else:
        graph = MoveGraph.build(survey_map, hold_m=hold_s * speed_m_s)
        legs = graph.terminal_distances()
        cost = legs[:k, :k] / speed_m_s
        ret = np.full(k, 2.0 * survey_map.grid.cell_size_m / speed_m_s + hold_s)
        weights = np.array([t.weight for t in survey_map.targets])
        out = _patrol(cost, weights, ret, method, seed, time_limit_s, tour_solver, patrol_solver)
    seq = rotate_for_legs(out.seq, dist, k, k + 1)
    loop = sequence_cells(graph, seq)
    ev = evaluate_loop(survey_map, loop, speed_m_s, hold_s)
    value = ev.length_m if goal == "tour" else ev.worst_weighted_lag_s
    if out.floor is not None:  # the heuristic floor, compared as flown (a cell loop may pass a target between entries)
        alt_loop = sequence_cells(graph, rotate_for_legs(out.floor[0], dist, k, k + 1))
        alt_ev = evaluate_loop(survey_map, alt_loop, speed_m_s, hold_s)
        if alt_ev.worst_weighted_lag_s <= value:
            out = replace(out, solver=out.floor[1], stats={**out.stats, "floor_won_as_flown": True})
            loop, ev, value = alt_loop, alt_ev, alt_ev.worst_weighted_lag_s
    route = _route(dist_graph, loop, method, seed)
    stats = {**out.stats, "plan_time_s": round(time.perf_counter() - t0, 4)}
    multipliers, memory, bounds = (stats.pop(x, None) for x in (MULTIPLIERS_KEY, PASS_MEMORY_KEY, BOUND_MEMORY_KEY))
    lower = check_bound(out.lower_bound, value, out.bound_source)
    words = out.optimality
    if goal == "patrol" and lower >= value * (1 - 1e-9):  # the bound over every loop is met
        words = "optimal over every loop (the lower bound is met)"
    return LoopPlan(route=route, loop=loop, evaluation=ev, objective=goal, method=method, solver=out.solver,
                    value=value, lower_bound=lower, bound_source=out.bound_source, optimality=words,
                    speed_m_s=speed_m_s, hold_s=hold_s, stats=stats, visits=tuple(seq), multipliers=multipliers,
                    leg_costs=legs, pass_memory=memory, bound_memory=bounds)


@dataclass(frozen=True, slots=True, kw_only=True)
class _Planned:
    """What a planner returns to :func:`plan_loop` (before the cell loop is built)."""

    seq: list[int]
    solver: str
    stats: dict[str, Any]
    lower_bound: float
    bound_source: str
    optimality: str = ""
    floor: tuple[list[int], str] | None = None
    """A heuristic loop and its label that the plan flies instead if it is at least as good as flown."""


_ONE_TREE = "1-tree (Held-Karp Lagrangian)"
MULTIPLIERS_KEY, PASS_MEMORY_KEY, BOUND_MEMORY_KEY = "_multipliers", "_pass_memory", "_bound_memory"
"""Keys of what a planner's stats keep for a re-plan (moved to the LoopPlan): multipliers, pass and bound memory."""
_HK_SRC = "held-karp (exact)"


def _default_tour_solver(k: int) -> str:
    """The tour planner of ``method="improved"`` for ``k`` targets (measured: docs/patrol.md)."""
    return "heldkarp" if k <= HELD_KARP_TARGETS else "lkh"


def _tour(cost: npt.NDArray[np.float64], method: str, seed: int, time_limit_s: float | None,
          polish: bool, tour_solver: str | None) -> _Planned:
    """Best visit order, what produced it, and a lower bound for a tour."""
    k = cost.shape[0]
    if method == "exact":
        if k <= HELD_KARP_TARGETS:
            hk = held_karp(cost)
            return _Planned(seq=list(hk.order), solver="heldkarp", stats={"states": hk.states},
                            lower_bound=hk.length, bound_source=_HK_SRC, optimality="optimal (Held-Karp)")
        from mavsurv.planning.patrol.ortools_tour import ortools_tour

        ort = ortools_tour(cost, DEFAULT_ORTOOLS_S if time_limit_s is None else time_limit_s, seed)
        return _Planned(seq=list(ort.order), solver="ortools", stats={"time_limit_s": ort.time_limit_s},
                        lower_bound=one_tree_bound(cost, ort.length), bound_source=_ONE_TREE)
    solver = tour_solver or _default_tour_solver(k)
    if solver == "learner":
        return _learned_tour(cost, seed, time_limit_s, polish)
    if solver == "heldkarp" and k <= HELD_KARP_TARGETS:
        hk = held_karp(cost)
        return _Planned(seq=list(hk.order), solver="heldkarp", stats={"states": hk.states},
                        lower_bound=hk.length, bound_source=_HK_SRC, optimality="optimal (Held-Karp)")
    if solver == "nn":
        res = nn_polish(cost)
    elif solver == "restarts":
        res = restarts_polish(cost, seed, time_limit_s=1.0 if time_limit_s is None else time_limit_s,
                              max_restarts=32 if time_limit_s is None else 10**9)
    else:
        res = lkh_tour(cost)
    lb, src, pi = _tour_bound(cost, res.length)
    return _Planned(seq=list(res.order), solver=res.label, stats={"restarts": res.restarts, MULTIPLIERS_KEY: pi},
                    lower_bound=lb, bound_source=src,
                    optimality="optimal (Held-Karp)" if lb >= res.length * (1 - 1e-12) else "")


def _tour_bound(cost: npt.NDArray[np.float64], upper: float) -> tuple[float, str, tuple[float, ...] | None]:
    """Held–Karp's optimum where it runs, else the 1-tree bound (and its multipliers, kept for a re-plan)."""
    if cost.shape[0] <= HELD_KARP_TARGETS:
        return held_karp(cost).length, _HK_SRC, None
    from mavsurv.planning.patrol.multipliers import lagrangian_one_tree

    ot = lagrangian_one_tree(cost, upper)  # the steps of one_tree_bound, the same bound
    return ot.bound, _ONE_TREE, ot.pi


def _learned_tour(cost: npt.NDArray[np.float64], seed: int, time_limit_s: float | None, polish: bool) -> _Planned:
    """The RL tour learner, labelled by what produced the value (learner, its polish, or a fallback)."""
    k = cost.shape[0]
    defaults = TourLearnerParams()
    params = TourLearnerParams(polish_top=defaults.polish_top if polish else 0,
                               time_limit_s=defaults.time_limit_s if time_limit_s is None else time_limit_s,
                               max_trials=None if time_limit_s is None else 10**9)
    res = learn_tour(cost, seed, params)
    stats: dict[str, Any] = {"trials": res.trials, "states": res.states, "converged": res.converged,
                             "learned_length_m": round(res.learned_length, 6), "learner_length_m": round(res.length, 6)}
    label = "learner+polish" if res.length < res.learned_length - 1e-9 * res.learned_length else "learner"
    if res.converged:
        return _Planned(seq=list(res.order), solver=label, stats=stats, lower_bound=res.lower_bound,
                        bound_source="learner value V(0,{0}) (converged)",
                        optimality="optimal (learner converged: V(0,{0}) met)")
    if k <= HELD_KARP_TARGETS:
        hk = held_karp(cost)
        if hk.length < res.length - 1e-9 * hk.length:  # the bound's own tour is shorter: fly it, and say so
            return _Planned(seq=list(hk.order), solver="fallback-exact", stats=stats, lower_bound=hk.length,
                            bound_source=_HK_SRC, optimality="optimal (Held-Karp)")
        return _Planned(seq=list(res.order), solver=label, stats=stats, lower_bound=hk.length, bound_source=_HK_SRC,
                        optimality="optimal (equals Held-Karp)")
    lb = max(one_tree_bound(cost, res.length), res.lower_bound)
    return _Planned(seq=list(res.order), solver=label, stats=stats, lower_bound=lb, bound_source=_ONE_TREE)


def _patrol(cost: npt.NDArray[np.float64], weights: npt.NDArray[np.float64], ret: npt.NDArray[np.float64],
            method: str, seed: int, time_limit_s: float | None, tour_solver: str | None,
            patrol_solver: str | None) -> _Planned:
    """Best visit sequence, what produced it, and a lower bound for a patrol."""
    from mavsurv.planning.patrol.exact_patrol import MAX_TARGETS, exact_patrol
    from mavsurv.planning.patrol.patrol_learner import (
        TREE_TARGETS,
        insert_passes,
        learn_patrol,
        model_for,
        objective,
    )

    k = cost.shape[0]
    choice = patrol_solver or ("exact" if k <= MAX_TARGETS else "learner" if k <= TREE_TARGETS else "passes")
    if method == "improved" and choice == "exact":
        method = "exact"  # measured: the exhaustive search beats the learner at equal time up to 6 targets
        time_limit_s = DEFAULT_EXACT_PATROL_S if time_limit_s is None else time_limit_s
    if method == "exact":
        if k > MAX_TARGETS:
            raise InputError(f"the exact patrol search takes at most {MAX_TARGETS} targets, the map has {k} "
                             "(use --method improved)")
        hk = held_karp(cost)
        tour, tour_low, tour_name = list(hk.order), hk.length, "heldkarp"
        pi = None
    else:
        base = _tour(cost, "improved", seed, None, True, tour_solver)
        tour, tour_low, tour_name = base.seq, base.lower_bound, base.solver
        pi = base.stats.get(MULTIPLIERS_KEY)
    tour_len = sequence_length(tour, cost)
    floor, lp, stats_bounds = plan_bounds(cost, weights, ret, tour_low, tour_len)
    src = PLAN_BOUND_SOURCE
    model = model_for(cost, weights, ret, floor, 2 * k)
    tour_value = objective(tour, model)
    stats: dict[str, Any] = {"tour_value_s": round(tour_value, 6), "tour_solver": tour_name,
                             "max_passes": model.max_passes, "combinatorial_bound_s": floor, "rate_lp_bound_s": lp,
                             "lp_solves": stats_bounds.lp_solves, BOUND_MEMORY_KEY: stats_bounds}
    floor = max(floor, lp)
    if pi is not None:
        stats[MULTIPLIERS_KEY] = pi
    if method == "exact":
        ex = exact_patrol(model, tuple(tour), 600.0 if time_limit_s is None else time_limit_s)
        stats.update(nodes=ex.nodes, complete=ex.complete)
        words = (f"optimal (exhaustive within {model.max_passes} passes per loop)" if ex.complete
                 else f"not proved: the exhaustive search was cut at {ex.nodes:,} nodes by its time limit")
        return _Planned(seq=list(ex.seq), solver="exact", stats=stats, lower_bound=floor, bound_source=src,
                        optimality=words)
    if choice == "learner":
        pl = learn_patrol(model, seed, time_limit_s=60.0 if time_limit_s is None else time_limit_s,
                          max_trials=20000 if time_limit_s is None else 10**9, incumbent=tuple(tour))
        stats.update(trials=pl.trials, states=pl.states, converged=pl.converged,
                     learned_value_s=round(pl.value, 6))
        learned = pl.value < tour_value - 1e-9 * tour_value
        seq = pl.seq if pl.converged else insert_passes(pl.seq, model)
        inserted = objective(seq, model) < pl.value - 1e-9 * pl.value
        label = ("learner" if learned else tour_name) + ("+insertion" if inserted else "")
        words = (f"optimal within {model.max_passes} passes per loop (learner converged)" if pl.converged
                 else f"not proved: the learner stopped at its cap ({pl.trials:,} trials) before converging")
        if patrol_solver is None and not pl.converged:  # default: never worse than tour + insertion (measured)
            alt = insert_passes(tuple(tour), model)
            alt_value = objective(alt, model)
            stats["insertion_value_s"] = round(alt_value, 6)
            if alt_value < objective(seq, model) - 1e-9 * alt_value:
                alt_label = tour_name + ("+insertion" if alt_value < tour_value - 1e-9 * tour_value else "")
                return _Planned(seq=list(alt), solver=alt_label, stats=stats, lower_bound=floor, bound_source=src,
                                optimality=words.replace("not proved: the learner", "not proved: the learner, beaten "
                                                         "by the tour + insertion,"))
        return _Planned(seq=list(seq), solver=label, stats=stats, lower_bound=floor, bound_source=src,
                        optimality=words)
    seq = insert_passes(tuple(tour), model)
    seq_value = objective(seq, model)
    label = tour_name + ("+insertion" if seq_value < tour_value - 1e-9 * tour_value else "")
    if choice == "passes":
        from mavsurv.planning.patrol.pass_learner import against_heuristic

        best, best_label, stats[PASS_MEMORY_KEY] = against_heuristic(cost, weights, tour, seed, time_limit_s,
                                                                      (seq, seq_value, label), stats)
        if best != seq:
            return _Planned(seq=list(best), solver=best_label, stats=stats, lower_bound=floor, bound_source=src,
                            floor=(list(seq), label))
    return _Planned(seq=list(seq), solver=label, stats=stats, lower_bound=floor, bound_source=src)


def _route(graph: MoveGraph, loop: tuple[Cell, ...], method: str, seed: int) -> Route:
    """Take-off leg + the loop + return leg as one route with its ``loop_span``."""
    smap = graph.survey_map
    g = smap.grid
    entry, start, end = g.index(loop[0]), g.index(smap.start), g.index(smap.end)
    legs = graph.paths([(start, entry), (entry, end)])
    up, down = legs[(start, entry)], legs[(entry, end)]
    cells = (*up, *loop[1:], *down[1:])
    i0 = len(up) - 1
    return Route(survey_map=smap, cells=cells, method=method, seed=seed, loop_span=(i0, i0 + len(loop) - 1))
