"""Every loop bound against brute force on small random maps (issue 17 item 5, issue 18 item 4).

No bound is clamped to the value it certifies any more, so each assertion below can
fail: the tour bounds (Held–Karp, the 1-tree, the learner's V(0,{0}), the plan's) are
compared with the optimum over every visit order; the patrol bounds (the map-wide
:func:`patrol_bound`, the prefix bound at the root, the plan's) with the best cell loop
over every cyclic visit sequence of up to ``2K`` passes, measured by ``evaluate_loop``
(an upper figure for the optimum over all walks, so a valid bound must stay below it).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mavsurv.planning import evaluate_loop, plan_loop
from mavsurv.planning.patrol.bounds import (
    InvalidBoundError,
    check_bound,
    one_tree_bound,
    patrol_bound,
    triple_bound,
)
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.planning.patrol.learner import TourLearnerParams, learn_tour
from mavsurv.planning.patrol.patrol_learner import model_for
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.survey_map import SurveyMap

SPEED_M_S, HOLD_S = 5.0, 5.0
MAPS = range(32)


def _small(seed: int, objective: str) -> SurveyMap:
    k = 3 + seed % 3 if objective == "tour" else 3 + seed % 2
    return random_patrol_map(seed, rows=7, cols=7, n_targets=k, n_blocks=2, max_block=2, objective=objective,
                             weighted=objective == "patrol")


def _brute_tour(c: np.ndarray) -> float:
    k = c.shape[0]
    return min(sum(c[s[i], s[(i + 1) % k]] for i in range(k)) for s in ((0, *q) for q in itertools.permutations(range(1, k))))


def _cyclic_sequences(k: int, max_len: int) -> list[tuple[int, ...]]:
    """Every cyclic visit sequence from target 0 over all ``k`` targets, no pass repeated back to back."""
    out = []
    for n in range(k, max_len + 1):
        for rest in itertools.product(range(k), repeat=n - 1):
            seq = (0, *rest)
            if all(seq[i] != seq[(i + 1) % n] for i in range(n)) and len(set(seq)) == k:
                out.append(seq)
    return out


def _brute_patrol(smap: SurveyMap) -> float:
    """Smallest worst weighted lag, as flown (``evaluate_loop``), over every sequence of ≤ 2K passes."""
    k = smap.n_targets
    graph = MoveGraph.build(smap, hold_m=HOLD_S * SPEED_M_S)
    term = graph.terminals
    legs = graph.paths([(term[a], term[b]) for a in range(k) for b in range(k) if a != b])
    start = smap.grid.cell(term[0])
    best = np.inf
    for seq in _cyclic_sequences(k, 2 * k):
        cells = [start]
        for i in range(len(seq)):
            cells.extend(legs[(term[seq[i]], term[seq[(i + 1) % len(seq)]])][1:])
        best = min(best, evaluate_loop(smap, cells, SPEED_M_S, HOLD_S).worst_weighted_lag_s)
    return float(best)


@pytest.mark.parametrize("seed", MAPS)
def test_every_tour_bound_is_below_the_brute_force_optimum(seed: int) -> None:
    smap = _small(seed, "tour")
    k = smap.n_targets
    c = MoveGraph.build(smap).terminal_distances()[:k, :k]
    opt = _brute_tour(c)
    assert held_karp(c).length == pytest.approx(opt, rel=1e-12)
    one_tree = one_tree_bound(c, opt)
    assert one_tree <= opt * (1 + 1e-9)
    assert one_tree >= 0.9 * opt  # and not vacuous
    learned = learn_tour(c, seed, TourLearnerParams(max_trials=3, polish_top=0))  # a few trials: not converged
    assert learned.lower_bound <= opt * (1 + 1e-9)
    for solver in ("learner", "lkh"):
        lp = plan_loop(smap, objective="tour", tour_solver=solver, seed=seed)
        assert lp.lower_bound <= opt * (1 + 1e-9)
        assert opt <= lp.value * (1 + 1e-9)


@pytest.mark.parametrize("seed", MAPS)
def test_every_patrol_bound_is_below_the_brute_force_optimum(seed: int) -> None:
    smap = _small(seed, "patrol")
    k = smap.n_targets
    graph = MoveGraph.build(smap, hold_m=HOLD_S * SPEED_M_S)
    c = graph.terminal_distances()[:k, :k] / SPEED_M_S
    w = np.array([t.weight for t in smap.targets], dtype=float)
    ret = np.full(k, 2.0 * smap.grid.cell_size_m / SPEED_M_S + HOLD_S)
    hk = held_karp(c)
    best = _brute_patrol(smap)
    assert triple_bound(c, w) <= best * (1 + 1e-9)
    floor = patrol_bound(c, w, ret, hk.length, hk.length)
    assert floor <= best * (1 + 1e-9)
    model = model_for(c, w, ret, floor, 2 * k)
    assert model.bound(model.root()) <= best * (1 + 1e-9)
    lp = plan_loop(smap, objective="patrol", method="exact", seed=seed)
    assert lp.lower_bound <= best * (1 + 1e-9)
    assert best <= lp.value * (1 + 1e-9)
    assert lp.value == pytest.approx(best, rel=1e-9)  # the exhaustive search finds the brute-force loop


def test_a_bound_above_the_value_is_an_internal_error() -> None:
    assert check_bound(1.0, 1.0, "equal") == 1.0
    with pytest.raises(InvalidBoundError, match=r"lower bound 2\.000000 \(test\) exceeds the value 1\.000000"):
        check_bound(2.0, 1.0, "test")
    with pytest.raises(InvalidBoundError):
        check_bound(float("nan"), 1.0, "nan")
