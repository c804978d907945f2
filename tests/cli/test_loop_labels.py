"""Every loop plan names what produced its value, in text and JSON, and says where it is proved optimal.

Issue 17 items 8 and 10, issue 18 item 2: no ``rtdp+polish`` label when nothing was
polished, an exhaustive patrol reads "optimal (exhaustive within N passes per loop)",
and a broken bound is an internal error (one line, exit 1), never ``gap 0.00 %``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.planning import plan_loop
from mavsurv.planning.patrol import lp_bound as lp_mod
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
HARBOUR = ROOT / "missions" / "harbour-patrol-12x12.yaml"
CAMPUS = ROOT / "missions" / "campus-10x10.yaml"


def _plan(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(main, ["plan", *args])
    return res.exit_code, res.output


def _json(*args: str) -> dict[str, object]:
    code, out = _plan(*args, "--json", "-q")
    assert code == 0, out
    return json.loads(out)  # type: ignore[no-any-return]


def test_tour_by_held_karp_is_labelled_and_optimal() -> None:
    doc = _json("--grid", str(HARBOUR), "--objective", "tour")
    assert doc["solver"] == "heldkarp" and doc["optimality"] == "optimal (Held-Karp)"
    assert doc["lower_bound_source"] == "held-karp (exact)" and doc["gap"] == pytest.approx(0.0, abs=1e-12)
    code, out = _plan("--grid", str(HARBOUR), "--objective", "tour", "-q")
    assert code == 0 and "method improved (heldkarp)" in out
    assert "loop length 597.99 m by heldkarp: optimal (Held-Karp)" in out


def test_harbour_patrol_is_proved_optimal_over_every_loop() -> None:
    doc = _json("--grid", str(HARBOUR), "--objective", "patrol")
    assert doc["solver"] == "exact" and doc["method"] == "improved"  # the default up to 6 targets (measured)
    assert doc["optimality"] == "optimal over every loop (the lower bound is met)"
    assert doc["lower_bound"] == pytest.approx(doc["objective_value"], rel=1e-9)
    code, out = _plan("--grid", str(HARBOUR), "-q")
    assert code == 0
    assert "worst weighted time lag 358.71 s by exact: optimal over every loop (the lower bound is met)" in out
    assert "lower bound 358.71 s" in out and "gap 0.00 %" in out


def test_exact_patrol_says_optimal_within_its_search_space(tmp_path: Path) -> None:
    # seed 0: on seed 3 (all weights 2) the pass-rate LP now meets the exact loop, so the gap is 0 there
    smap = random_patrol_map(0, rows=12, cols=12, n_targets=5, n_blocks=3, max_block=3, objective="patrol",
                             weighted=True)
    p = tmp_path / "weighted.yaml"
    p.write_text(yaml.safe_dump(smap.to_dict()))
    doc = _json("--grid", str(p), "--method", "exact")
    assert doc["solver"] == "exact" and doc["stats"]["complete"] is True  # type: ignore[index]
    assert doc["optimality"] == "optimal (exhaustive within 10 passes per loop)"
    assert float(doc["gap"]) > 1e-4  # type: ignore[arg-type]  # the bound over every loop is not met here (7.1 %)
    code, out = _plan("--grid", str(p), "--method", "exact", "-q")
    assert code == 0
    assert "by exact: optimal (exhaustive within 10 passes per loop)" in out
    assert "(at most this far above the optimum)" in out  # the gap is to a bound over every loop


def test_learned_patrol_is_credited_to_the_learner_only_when_it_beat_the_tour() -> None:
    lp = plan_loop(SurveyMap.from_yaml(HARBOUR), patrol_solver="learner")
    assert lp.stats["learned_value_s"] < lp.stats["tour_value_s"]  # it improved on the tour it started from
    assert lp.solver == "learner" and lp.stats["converged"] is True
    tour_only = plan_loop(SurveyMap.from_yaml(HARBOUR), patrol_solver="insertion")
    assert tour_only.solver in ("heldkarp", "heldkarp+insertion")  # no learning: not credited to a learner


def test_forty_target_tour_is_lkh_with_a_1tree_bound(tmp_path: Path) -> None:
    data = yaml.safe_load(CAMPUS.read_text())
    data["rows"] = data["cols"] = 20
    data["targets"] = [{"name": f"T{i}", "cell": [2 + i // 8 * 3, 2 + i % 8 * 2]} for i in range(40)]
    data["no_fly"] = []
    p = tmp_path / "big.yaml"
    p.write_text(yaml.safe_dump(data))
    doc = _json("--grid", str(p), "--objective", "tour")
    assert doc["solver"] == "lkh" and doc["optimality"] is None
    assert str(doc["lower_bound_source"]).startswith("1-tree")
    assert 0.0 <= float(doc["gap"]) < 0.1  # type: ignore[arg-type]


def test_learner_labels_follow_what_the_polish_did() -> None:
    smap = SurveyMap.from_yaml(ROOT / "missions" / "estate-50x50.yaml")
    raw = plan_loop(smap, tour_solver="learner", polish=False)
    assert raw.solver in ("learner", "fallback-exact")
    assert raw.stats["learned_length_m"] == raw.stats["learner_length_m"]
    polished = plan_loop(smap, tour_solver="learner")
    improved = polished.stats["learner_length_m"] < polished.stats["learned_length_m"]
    assert polished.solver == ("learner+polish" if improved else "learner") or polished.solver == "fallback-exact"
    if polished.solver == "fallback-exact":  # Held-Karp's tour was shorter than the learner's: it flies that
        assert polished.value < polished.stats["learner_length_m"]


def test_cli_turns_an_invalid_bound_into_one_line_and_exit_1(monkeypatch: pytest.MonkeyPatch) -> None:
    # A deliberately broken bound (10x too high) must surface, never print as "gap 0.00 %".
    real = lp_mod.patrol_bound  # the combinatorial bound behind every plan's reported one (lp_bound.plan_bounds)
    monkeypatch.setattr(lp_mod, "patrol_bound", lambda *a, **kw: 10.0 * real(*a, **kw))
    res = CliRunner().invoke(main, ["plan", "--grid", str(HARBOUR), "--method", "exact", "-q"])
    assert res.exit_code == 1, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("mavsurv: error: internal error: lower bound"), res.output
