"""`mavsurv plan --out DIR` on a fleet map (issue 19 item 2): the planner's plan, every sortie's mission file.

The bundled estate-fleet-50x50 (two drones and a spare) is planned by plan_fleet and written by
write_fleet_outputs; a plan whose sortie missions outlast the battery is refused with nothing written.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.mission import formats
from mavsurv.mission.fleet_files import read_fleet_file
from mavsurv.mission.items import MavCmd
from mavsurv.mission.preflight import mission_time_s
from mavsurv.survey.fleet_spec import DESCEND_M_S

ROOT = Path(__file__).resolve().parents[2]
ESTATE = ROOT / "missions" / "estate-fleet-50x50.yaml"
YARD = ROOT / "tests" / "data" / "fleet" / "yard-fleet-10x10.yaml"


@pytest.fixture(scope="module")
def estate(tmp_path_factory):
    out = tmp_path_factory.mktemp("estate")
    res = CliRunner().invoke(main, ["plan", "--grid", str(ESTATE), "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    return out, res.stdout


def test_every_sortie_has_its_mission_in_every_format_and_fleet_json_names_them(estate):
    out, stdout = estate
    ff = read_fleet_file(out / "fleet.json")
    names = [m["name"] for m in ff.missions]
    assert len(names) == len(ff.plan.sorties) == len(set(names))
    assert names[:3] == ["estate-fleet-50x50-d1", "estate-fleet-50x50-d2", "estate-fleet-50x50-s1-d1"]
    for n in names:
        for suffix in (".plan", ".waypoints", ".geojson", ".kml"):
            assert (out / f"{n}{suffix}").is_file()
            assert f"wrote {out / (n + suffix)}" in stdout
    assert (out / "route.png").read_bytes()[:4] == b"\x89PNG"
    assert f"wrote {out / 'fleet.json'}" in stdout


def test_each_mission_flies_its_sortie_on_its_layer_within_the_endurance(estate):
    out, _ = estate
    ff = read_fleet_file(out / "fleet.json")
    smap = ff.survey_map
    for i, s in enumerate(ff.plan.sorties):
        base = smap.grid.cell_to_latlon(ff.plan.pad_of(s.sysid))  # its vehicle's own pad
        m = formats.read(ff.mission_path(i))
        takeoff, land = m.items[0], m.items[-1]
        assert takeoff.command == MavCmd.NAV_TAKEOFF and land.command == MavCmd.NAV_LAND
        assert (round(takeoff.lat_deg, 6), round(takeoff.lon_deg, 6)) == tuple(round(v, 6) for v in base)
        assert (round(land.lat_deg, 6), round(land.lon_deg, 6)) == tuple(round(v, 6) for v in base)
        assert takeoff.z == smap.altitude_m + (s.sysid - 1) * ff.plan.spec.layer_m
        # the flown mission (climb and descent included) lasts the schedule's sortie, which is timed at the
        # fleet's top layer and from the farthest pad: a lower vehicle descends for less, one on a nearer pad
        # flies a shorter return leg (pads are a few cells apart), and every one lands within the battery
        spec = ff.plan.spec
        top_m, own_m = spec.altitude_m(spec.vehicles, smap.altitude_m), spec.altitude_m(s.sysid, smap.altitude_m)
        t = mission_time_s(m)
        assert s.duration_s - (top_m - own_m) / DESCEND_M_S - 15.0 <= t <= s.duration_s - (top_m - own_m) / DESCEND_M_S + 1.0
        assert t <= spec.endurance_s
        jumps = [it for it in m.items if it.command == MavCmd.DO_JUMP]
        laps = ff.missions[i]["laps"]
        assert [it.param2 for it in jumps] == ([laps - 1] if laps > 1 else [])


def test_fleet_json_is_the_plan_json_plus_missions_and_map(estate):
    out, _ = estate
    doc = json.loads((out / "fleet.json").read_text())
    res = CliRunner().invoke(main, ["plan", "--grid", str(ESTATE), "--json", "-q"])
    plan_doc = json.loads(res.stdout)
    for key in ("drones", "relief", "time_lags_s", "worst_weighted_time_lag_s", "lower_bound", "solver"):
        assert doc[key] == plan_doc[key], key
    assert set(doc) - set(plan_doc) == {"missions", "survey_map"}


def test_a_sortie_mission_above_the_ceiling_refuses_the_plan_and_writes_nothing(tmp_path):
    yard = tmp_path / "yard.yaml"
    yard.write_text(YARD.read_text().replace("layer_m: 5", "layer_m: 60"))  # sysid 3 at 20 + 2 * 60 = 140 m
    res = CliRunner().invoke(main, ["plan", "--grid", str(yard), "--out", str(tmp_path / "out"), "-q"])
    assert res.exit_code == 2
    assert res.stdout == ""
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mavsurv: error: yard-s1-d1 (sortie of sysid 3 on slot 1 (take-off ")
    assert "): altitude: item 0 at 140 m relative to home is above 120 m (and " in err[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [["check"], ["upload", "--udp", "127.0.0.1:9"]])
def test_check_and_upload_refuse_a_fleet_map_as_one_drone(command):
    """check --grid and upload --grid plan one drone's loop: a fleet map is refused, nothing is sent."""
    res = CliRunner().invoke(main, [*command, "--grid", "missions/estate-fleet-50x50.yaml"])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert lines[-1].startswith("Error: ") or lines[-1].startswith("mavsurv: error: "), res.output
    assert "has a fleet: block" in res.output and "upload --fleet DIR" in res.output
    assert "Traceback" not in res.output
