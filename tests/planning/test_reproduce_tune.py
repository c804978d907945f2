"""reproduce() and tune(): small budgets, real runs."""

from __future__ import annotations

import json
import math

from mavsurv.planning.reproduce import reproduce
from mavsurv.planning.trials import trial_seed
from mavsurv.planning.tune import tune
from mavsurv.survey.survey_map import SurveyMap


def test_reproduce_small_table(paper_map: SurveyMap) -> None:
    ticks: list[tuple[int, int]] = []
    res = reproduce(paper_map, trials=6, seed=2, workers=2, progress=lambda d, t: ticks.append((d, t)))
    assert set(res.methods) == {"paper", "scheduled", "improved"}
    assert res.optimum == 42.0
    assert res.methods["improved"].share_optimal == 1.0 and res.methods["improved"].mean_reward == 42.0
    assert res.methods["scheduled"].mean_iterations == 320_000
    assert 30.0 < res.methods["paper"].mean_reward <= 42.0
    assert ticks[-1] == (18, 18) and len(ticks) == 18
    md = res.to_markdown()
    for text in ("39.0", "2.82", "250,853", "38.7", "4.12", "320,000", "0.891", "Ours: improved"):
        assert text in md
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["methods"]["paper"]["trials"] == 6 and d["paper"]["paper"]["mean_reward"] == 39.0


def test_reproduce_is_deterministic_across_worker_counts(paper_map: SurveyMap) -> None:
    a = reproduce(paper_map, trials=4, seed=9, methods=("paper",), workers=1)
    b = reproduce(paper_map, trials=4, seed=9, methods=("paper",), workers=2)
    assert a.methods["paper"].rewards == b.methods["paper"].rewards
    assert a.methods["paper"].iterations == b.methods["paper"].iterations
    assert trial_seed(9, 0) != trial_seed(9, 1) != trial_seed(10, 1)


def test_tune_runs_a_few_nelder_mead_steps(tiny_map: SurveyMap) -> None:
    ticks: list[int] = []
    res = tune(tiny_map, trials_per_eval=3, seed=0, max_evaluations=6, workers=2,
               progress=lambda d, t: ticks.append(d))
    assert res.n_evaluations == 6 and ticks == [1, 2, 3, 4, 5, 6]
    assert all(math.isfinite(v) for v in res.x) and 0.0 < res.x[0] < 1.0
    assert res.x0 == (0.85, 5.0, 5.0) and res.history[0].x == (0.85, 5.0, 5.0)
    assert res.objective == max(e.mean_reward for e in res.history)


def test_reproduce_with_tune(tiny_map: SurveyMap) -> None:
    res = reproduce(tiny_map, trials=3, methods=("paper",), tune=True, tune_trials_per_eval=2,
                    tune_max_evaluations=4, workers=2)
    assert res.tuned is not None and res.tune_evaluations == 4
    assert "tuned by Nelder-Mead" in res.to_markdown()
