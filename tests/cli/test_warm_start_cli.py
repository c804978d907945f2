"""``mavsurv plan --warm-start``: a re-plan from route.json, one warning line for an unusable one, exit 2 for a
file that is not a route.json (checked before any planning)."""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from click.testing import CliRunner

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
HARBOUR = ROOT / "missions" / "harbour-patrol-12x12.yaml"


def _run(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def _maps(tmp_path: Path) -> tuple[Path, Path]:
    data = yaml.safe_load(HARBOUR.read_text())
    data["objective"] = "tour"
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump(data))
    data["targets"].append({"name": "slipway", "cell": [9, 5]})
    data["no_fly"].append([6, 8])
    new = tmp_path / "new.yaml"
    new.write_text(yaml.safe_dump(data))
    return old, new


def test_replan_from_route_json_names_what_it_reused_and_equals_a_cold_plan(tmp_path) -> None:
    old, new = _maps(tmp_path)
    res = _run("plan", "--grid", str(old), "--out", str(tmp_path / "o"), "-q")
    assert res.exit_code == 0, res.stderr
    doc = json.loads((tmp_path / "o" / "route.json").read_text())
    rec = doc["extra"]["warm_start"]
    assert rec["visits"][0] in {"fuel-pier", "crane", "lock-gate", "warehouse", "quay"}
    assert len(rec["leg_costs"]) == 5 + 2 and rec["leg_hold_m"] == 0.0
    warm = _run("plan", "--grid", str(new), "--warm-start", str(tmp_path / "o" / "route.json"), "--json")
    cold = _run("plan", "--grid", str(new), "--json")
    assert warm.exit_code == cold.exit_code == 0 and warm.stderr == ""
    w, c = json.loads(warm.stdout), json.loads(cold.stdout)
    assert w["objective_value"] == c["objective_value"] and w["lower_bound"] == c["lower_bound"]
    assert w["solver"].startswith(("warm-start", "fallback-exact")) and c["solver"] == "heldkarp"
    assert w["stats"]["warm_start"]["added"] == ["slipway"]
    text = _run("plan", "--grid", str(new), "--warm-start", str(tmp_path / "o" / "route.json"))
    assert text.exit_code == 0
    assert ("re-planned from " + str(tmp_path / "o" / "route.json") + ": 1 added (slipway), 0 dropped, 0 moved; "
            "work: ") in text.stdout


def test_an_old_plan_of_another_grid_is_one_warning_and_a_cold_plan(tmp_path) -> None:
    old, new = _maps(tmp_path)
    assert _run("plan", "--grid", str(old), "--out", str(tmp_path / "o"), "-q").exit_code == 0
    data = yaml.safe_load(new.read_text())
    data["cell_size_m"] = 25
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data))
    res = _run("plan", "--grid", str(other), "--warm-start", str(tmp_path / "o" / "route.json"))
    assert res.exit_code == 0
    assert res.stderr.splitlines() == [
        f"mavsurv: warning: --warm-start {tmp_path / 'o' / 'route.json'} not used: its grid differs (cell size 20 in "
        "the old plan, 25 in the new map); planning cold"]
    assert res.stdout == _run("plan", "--grid", str(other)).stdout
    # a route objective's plan cannot seed a loop either
    paper = ROOT / "missions" / "paper-6x6" / "route.json"
    res = _run("plan", "--grid", str(new), "--warm-start", str(paper))
    assert res.exit_code == 0 and len(res.stderr.splitlines()) == 1
    assert res.stderr.startswith(f"mavsurv: warning: --warm-start {paper} not used: it is a plan of the route")


def test_a_file_that_is_not_a_route_json_is_exit_2_before_planning(tmp_path) -> None:
    _, new = _maps(tmp_path)
    junk = tmp_path / "junk.json"
    junk.write_text('{"hello": 1}')
    res = _run("plan", "--grid", str(new), "--warm-start", str(junk), "--out", str(tmp_path / "x"))
    assert res.exit_code == 2 and res.stdout == ""
    assert res.stderr.splitlines() == [f"mavsurv: error: {junk}: not a mavsurv route file (file_type != "
                                       "'mavsurv-route')"]
    assert not (tmp_path / "x").exists()
    res = _run("plan", "--grid", str(new), "--warm-start", str(new))  # the map given by mistake
    assert res.exit_code == 2 and res.stderr.startswith(f"mavsurv: error: {new}: not valid JSON")
    res = _run("plan", "--grid", str(new), "--warm-start", str(tmp_path / "nope.json"))
    assert res.exit_code == 2 and len(res.stderr.splitlines()) == 1 and "no such file" in res.stderr
