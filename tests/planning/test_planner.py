"""plan(): the API the CLI calls, and the improved method's quality on unseen maps."""

from __future__ import annotations

import pytest

from mavsurv.planning.learners import paper_params
from mavsurv.planning.planner import METHODS, PlanResult, plan
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap


@pytest.mark.parametrize("method", METHODS)
def test_plan_every_method_on_the_paper_map(paper_map: SurveyMap, method: str) -> None:
    res = plan(paper_map, method=method, seed=1)
    assert isinstance(res, PlanResult)
    r = res.route
    assert r.method == method and r.seed == 1
    assert r.optimal_reward == pytest.approx(42.0)
    assert r.cells[0] == paper_map.start
    assert 0.0 < r.reward <= 42.0 + 1e-9
    if method == "exact":
        assert res.history is None and r.iterations == 0 and r.reward == pytest.approx(42.0)
    else:
        assert res.history is not None and r.iterations > 0
        assert len(res.history.dv) == len(res.history.dv_iterations) == len(res.history.avg_pct)
    if method == "improved":
        assert r.reward == pytest.approx(42.0) and r.reaches_end
        assert r.targets_visited == ("gate", "yard", "tower")


def test_plan_reports_progress_and_rejects_bad_input(paper_map: SurveyMap) -> None:
    calls: list[tuple[int, int]] = []
    res = plan(paper_map, method="improved", progress=lambda d, t: calls.append((d, t)))
    # the RTDP learner reports backups done against its cap, from 0 to where it stopped
    cap = res.params.max_steps if res.params is not None else 0
    assert calls[0] == (0, cap) and calls[-1] == (res.route.iterations, cap) and len(calls) >= 2
    calls.clear()
    plan(paper_map, method="paper", params=paper_params(max_steps=5000),
         progress=lambda d, t: calls.append((d, t)))
    assert calls == [(0, 5000), (5000, 5000)]  # steps against the cap, after each chunk (capped here)
    with pytest.raises(ValueError, match="method"):
        plan(paper_map, method="sarsa")
    with pytest.raises(ValueError, match="params"):
        plan(paper_map, params={"c_lr": 0.9})


def test_route_json_roundtrip(paper_map: SurveyMap) -> None:
    from mavsurv.planning.route import Route

    r = plan(paper_map, seed=0).route
    back = Route.from_json(r.to_json())
    assert back.cells == r.cells and back.reward == r.reward and back.iterations == r.iterations


# The docs (README, docs/reproduction.md, docs/ablation.md) say the default method reaches
# the exact optimum in every trial (std 0), so these assert equality with the DP optimum.
# Rewards are sums of multiples of 0.1 (5.0 - k/10, 10 n - k/10), so two routes differ by at
# least 0.1; the 1e-9 allows only the float rounding of summing the same terms in another
# order (42.599999999999994 vs 42.6), never a worse route.
EXACT = 1e-9


def _assert_optimal(m: SurveyMap, seeds: range, label: object) -> None:
    for seed in seeds:
        r = plan(m, method="improved", seed=seed).route
        assert abs(r.reward - r.optimal_reward) <= EXACT, (label, seed, r.reward, r.optimal_reward)


@pytest.mark.parametrize("name", ["paper-6x6", "nofly-6x6", "harbour-8x8", "campus-10x10"])
def test_improved_reaches_the_exact_optimum_on_bundled_maps(bundled_maps: dict[str, SurveyMap], name: str) -> None:
    _assert_optimal(bundled_maps[name], range(5), name)


def test_every_bundled_map_is_checked(bundled_maps: dict[str, SurveyMap]) -> None:
    assert set(bundled_maps) == {"paper-6x6", "nofly-6x6", "harbour-8x8", "campus-10x10"}


def test_improved_reaches_the_exact_optimum_on_60_unseen_random_maps() -> None:
    for map_seed in range(2000, 2060):  # 2000-2011 were never used while designing the method
        _assert_optimal(random_map(map_seed), range(3), map_seed)


def test_improved_reaches_the_exact_optimum_on_a_random_10x10_map_with_5_targets() -> None:
    m = random_map(77, rows=10, cols=10, n_targets=5, max_no_fly=8, horizon=40)
    _assert_optimal(m, range(2), "random 10x10")
