"""``mavsurv plan`` for a fleet: the JSON keys of issue 19, the overrides, fleet.json, and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.planning.fleet.records import FleetPlan

ROOT = Path(__file__).resolve().parents[2]
ROUTE_MAP = str(ROOT / "missions" / "paper-6x6.yaml")
TOUR_MAP = str(ROOT / "missions" / "harbour-patrol-12x12.yaml")

SMALL = """\
name: small-fleet
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
cell_size_m: 10
rows: 14
cols: 14
altitude_m: 30
objective: patrol
start: [0, 0]
targets:
  - {name: gate, cell: [2, 11], weight: 2}
  - {name: shed, cell: [11, 2]}
  - {name: pond, cell: [12, 12]}
  - {name: barn, cell: [6, 6]}
  - {name: mast, cell: [1, 6]}
no_fly: [[4, 4], [4, 5], [5, 4]]
fleet: {drones: 2, endurance_s: 600, swap_s: 60, spares: 1}
"""


@pytest.fixture
def small(tmp_path: Path) -> str:
    p = tmp_path / "small.yaml"
    p.write_text(SMALL)
    return str(p)


def _one_line(res, code: int = 2) -> str:
    assert res.exit_code == code, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("mavsurv: error: "), lines
    assert res.stdout == ""
    return lines[0]


def test_json_has_the_fleet_keys(small: str) -> None:
    res = CliRunner().invoke(main, ["plan", "--grid", small, "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [d["sysid"] for d in doc["drones"]] == [1, 2]
    for d in doc["drones"]:
        assert d["loop"][0] == d["loop"][-1] and d["loop_length_m"] > 0 and d["targets"]
    assert sorted(n for d in doc["drones"] for n in d["targets"]) == ["barn", "gate", "mast", "pond", "shed"]
    assert doc["relief"]["sorties"] and doc["relief"]["schedule_period_s"] > 0
    assert max(s["land_s"] - s["takeoff_s"] for s in doc["relief"]["sorties"]) <= 600
    assert {s["sysid"] for s in doc["relief"]["sorties"]} == {1, 2, 3}  # the spare flies too
    assert set(doc["time_lags_s"]) == {"gate", "shed", "pond", "barn", "mast"}
    worst = max(doc["time_lags_s"][n] * (2 if n == "gate" else 1) for n in doc["time_lags_s"])
    assert doc["worst_weighted_time_lag_s"] == pytest.approx(worst, abs=1e-5)
    assert 0 < doc["lower_bound"] <= doc["worst_weighted_time_lag_s"]
    assert doc["solver"] in doc["stats"]["solvers"]
    assert {"split", "ortools-minmax", "pyvrp"} <= set(doc["stats"]["solvers"])
    FleetPlan.from_dict(doc)  # the same keys as fleet.json


def test_text_names_drones_relief_value_bound_and_solver(small: str) -> None:
    res = CliRunner().invoke(main, ["plan", "--grid", small, "-q"])
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert lines[0].startswith("small-fleet: fleet of 2 drones + 1 spare (endurance 600 s")
    assert lines[1].startswith("drone 1 (sysid 1): loop ") and lines[2].startswith("drone 2 (sysid 2): loop ")
    assert lines[3].startswith("relief: 1 spare takes over at the handovers")
    assert any(line.startswith("worst weighted time lag ") and " by " in line for line in lines)
    assert any(line.startswith("lower bound ") and " gap " in line for line in lines)


def test_overrides_and_a_fleet_from_a_map_without_one(small: str, tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["plan", "--grid", small, "--drones", "3", "--endurance-s", "500", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert len(doc["drones"]) == 3 and doc["fleet"]["endurance_s"] == 500 and doc["fleet"]["spares"] == 1
    res = CliRunner().invoke(main, ["plan", "--grid", TOUR_MAP, "--drones", "2", "--endurance-s", "900", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert len(doc["drones"]) == 2 and doc["fleet"] == {"drones": 2, "endurance_s": 900.0, "swap_s": 0.0,
                                                        "spares": 0, "layer_m": 5.0}


def test_out_writes_fleet_json(small: str, tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["plan", "--grid", small, "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert f"wrote {out / 'fleet.json'}" in res.stdout
    plan = FleetPlan.from_dict(json.loads((out / "fleet.json").read_text()))
    assert plan.map_name == "small-fleet" and len(plan.drones) == 2


@pytest.mark.parametrize(("args", "want"), [
    (["--grid", ROUTE_MAP, "--drones", "2"], "--drones plans a fleet, which patrols a loop: map paper-6x6 has "
                                             "objective route"),
    (["--grid", TOUR_MAP, "--drones", "2"], "has no fleet: block, so a fleet needs both --drones and "
                                            "--endurance-s (--endurance-s missing)"),
    (["--grid", "{small}", "--endurance-s", "30"], "target gate is "),
    (["--grid", "{small}", "--drones", "6"], "the fleet has 6 drones for 5 targets"),
    (["--grid", "{small}", "--drones", "17"], "drones=17 not understood (1 to 16)"),
    (["--grid", "{small}", "--endurance-s", "0"], "--endurance-s"),
    (["--grid", "{small}", "--method", "exact"], "--method exact is not for a fleet"),
    (["--grid", str(ROOT / "missions" / "estate-fleet-50x50.yaml"), "--endurance-s", "260", "-q"],
     "no partition fits the endurance: every slot's loop plus its legs to and from base must fit one battery"),
])
def test_bad_fleet_input_is_one_line(small: str, args: list[str], want: str) -> None:
    res = CliRunner().invoke(main, ["plan", *(a.replace("{small}", small) for a in args)])
    assert want in _one_line(res)


def test_unreachable_sortie_names_target_and_times(small: str) -> None:
    res = CliRunner().invoke(main, ["plan", "--grid", small, "--endurance-s", "30"])
    line = _one_line(res)
    assert "s out and" in line and "s back from base at 5 m/s" in line and "endurance of 30 s" in line


def test_same_seed_same_plan_with_every_solver(small: str) -> None:
    docs = []
    for _ in range(2):
        res = CliRunner().invoke(main, ["plan", "--grid", small, "--json", "--seed", "3"])
        assert res.exit_code == 0, res.output
        doc = json.loads(res.stdout)
        for entry in doc["stats"]["solvers"].values():
            entry.pop("time_s")
        doc["stats"].pop("plan_time_s")
        docs.append(doc)
    assert docs[0] == docs[1]
