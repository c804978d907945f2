"""reproduce() and tune(): small budgets, real runs."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import yaml

from mavsurv.planning.reproduce import reproduce
from mavsurv.planning.trials import trial_seed
from mavsurv.planning.tune import tune
from mavsurv.survey.survey_map import SurveyMap

TINY_MAP = {
    "name": "tiny-3x3", "origin": {"lat_deg": 47.4, "lon_deg": 8.5, "alt_m": 400.0},
    "cell_size_m": 10, "rows": 3, "cols": 3, "altitude_m": 20,
    "start": [0, 0], "end": [0, 2], "targets": [{"name": "a", "cell": [2, 1]}], "horizon": 6,
}  # tests/planning/conftest.py's tiny map, as a file for the CLI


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


def test_reproduce_with_tune_reports_a_budget_stop(paper_map: SurveyMap) -> None:
    res = reproduce(paper_map, trials=3, methods=("paper",), tune=True, tune_trials_per_eval=2,
                    tune_max_evaluations=4, workers=2)
    assert res.tuned is not None and res.tune_evaluations == 4
    assert res.tune_converged is False
    md = res.to_markdown()
    assert "tuned by Nelder-Mead: 4 evaluations of 2 trials; stopped at its budget of 4 evaluations " \
           "without converging; its 2 trial seeds are disjoint from the 3 evaluation seeds." in md
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["tune"] == {"converged": False, "evaluations": 4, "max_evaluations": 4, "trials_per_eval": 2,
                         "seeds_disjoint_from_evaluation": True}


def test_reproduce_with_tune_reports_convergence(tiny_map: SurveyMap) -> None:
    # on the 3x3 map every trial reaches the optimum, so the simplex shrinks within 60 evaluations
    res = reproduce(tiny_map, trials=2, methods=("paper",), tune=True, tune_trials_per_eval=2,
                    tune_max_evaluations=60, workers=1)
    assert res.tune_converged is True and res.tune_evaluations < 60
    assert "converged within its tolerances" in res.to_markdown()
    assert res.to_dict()["tune"]["converged"] is True


def test_reproduce_without_tune_reports_no_tuning(tiny_map: SurveyMap) -> None:
    res = reproduce(tiny_map, trials=2, methods=("paper",), workers=1)
    assert res.tune_converged is None and res.tune_seeds == () and res.to_dict()["tune"] is None
    assert "Nelder-Mead" not in res.to_markdown()


def test_tuning_seeds_are_the_tune_stream_and_disjoint_from_evaluation(paper_map: SurveyMap) -> None:
    res = reproduce(paper_map, trials=5, seed=3, methods=("paper",), tune=True, tune_trials_per_eval=3,
                    tune_max_evaluations=2, workers=2)
    # the seeds the runs actually used come from trial_seed's two streams ...
    assert res.seeds == tuple(trial_seed(3, i) for i in range(5))
    assert res.tune_seeds == tuple(trial_seed(3, i, stream="tune") for i in range(3))
    assert res.tune_seeds_disjoint
    # ... so for the defaults of `mavsurv reproduce --tune` (500 evaluation trials, 40 tuning
    # trials per evaluation) and any base seed, the two sets share no seed.
    for seed in (0, 1, 2, 42):
        evaluation = {trial_seed(seed, i) for i in range(500)}
        tuning = {trial_seed(seed, i, stream="tune") for i in range(40)}
        assert len(evaluation) == 500 and len(tuning) == 40
        assert not evaluation & tuning, seed



def test_cli_reproduce_tune_reports_convergence_in_text_and_json(tmp_path: Path) -> None:
    grid = tmp_path / "tiny.yaml"
    grid.write_text(yaml.safe_dump(TINY_MAP), encoding="utf-8")
    cmd = [sys.executable, "-m", "mavsurv", "reproduce", "--grid", str(grid), "--trials", "2", "--tune",
           "--workers", "1", "-q", "--out", str(tmp_path / "out")]
    text = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True).stdout
    # 40 trials per evaluation keep the simplex from meeting the tolerances within 60 evaluations
    assert "; stopped at its budget of 60 evaluations without converging; its 40 trial seeds are " \
           "disjoint from the 2 evaluation seeds." in text
    doc = json.loads((tmp_path / "out" / "table.json").read_text(encoding="utf-8"))
    assert doc["tune"] == {"converged": False, "evaluations": doc["tune_evaluations"], "max_evaluations": 60,
                           "trials_per_eval": 40, "seeds_disjoint_from_evaluation": True}
