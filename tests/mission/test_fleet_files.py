"""A fleet's --out files (issue 19 item 2): every sortie in every format, fleet.json, route.png, `show fleet.json`."""

from __future__ import annotations

import io
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fleet_hand import hand_plan

from mavsurv.cli import main
from mavsurv.errors import InputError, PlanFormatError
from mavsurv.mission import formats
from mavsurv.mission.fleet_files import read_fleet_file, write_fleet_outputs
from mavsurv.mission.fleet_missions import fleet_missions
from mavsurv.mission.fleet_plot import render_fleet_png, slot_colour


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    smap, plan = hand_plan()
    out = tmp_path_factory.mktemp("fleet")
    return smap, plan, out, write_fleet_outputs(plan, smap, out)


def test_one_mission_per_sortie_in_every_format(written):
    smap, plan, out, paths = written
    names = sorted(p.name for p in out.iterdir())
    stems = ["yard-d1", "yard-d2", "yard-s1-d1"]
    assert names == sorted([f"{s}{x}" for s in stems for x in (".plan", ".waypoints", ".geojson", ".kml")]
                           + ["fleet.json", "route.png"])
    assert sorted(p.name for p in paths) == names
    for sm in fleet_missions(plan, smap):
        back = formats.read(out / f"{sm.name}.plan")
        assert back.items == sm.mission.items and back.fence == sm.mission.fence
        wpl = formats.read(out / f"{sm.name}.waypoints", autopilot="px4")
        assert [it.command for it in wpl.items] == [it.command for it in sm.mission.items]
        gj = json.loads((out / f"{sm.name}.geojson").read_text())
        assert gj["type"] == "FeatureCollection"
        assert "<kml" in (out / f"{sm.name}.kml").read_text()


def test_fleet_json_reads_back_to_the_plan_with_its_map_and_mission_names(written):
    smap, plan, out, _ = written
    ff = read_fleet_file(out / "fleet.json")
    assert ff.plan.to_dict() == plan.to_dict() and ff.survey_map == smap  # times rounded to 1 µs
    assert [m["name"] for m in ff.missions] == ["yard-d1", "yard-d2", "yard-s1-d1"]
    assert [m["altitude_m"] for m in ff.missions] == [20.0, 25.0, 30.0]
    assert ff.mission_path(2) == out / "yard-s1-d1.plan"
    doc = json.loads((out / "fleet.json").read_text())
    assert {k: v for k, v in doc.items() if k not in ("missions", "survey_map")} == plan.to_dict()  # no wall times


def test_fleet_json_keeps_no_wall_time(tmp_path):
    smap, plan = hand_plan()
    timed = replace(plan, stats={"plan_time_s": 1.23, "solvers": {"split": {"value_s": 58.0, "time_s": 0.1}},
                                 "laps": [3, 3]})
    write_fleet_outputs(timed, smap, tmp_path, png=False)
    doc = json.loads((tmp_path / "fleet.json").read_text())
    assert doc["stats"] == {"solvers": {"split": {"value_s": 58.0}}, "laps": [3, 3]}


def test_a_sortie_that_makes_no_mission_writes_nothing(tmp_path):
    smap, plan = hand_plan()
    s = plan.sorties[2]
    bad = replace(plan, sorties=(*plan.sorties[:2], replace(s, leave_s=s.leave_s + 19, land_s=s.land_s + 19)))
    with pytest.raises(InputError, match="sortie of sysid 3 on slot 1"):
        write_fleet_outputs(bad, smap, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "fleet.json").write_text("old\n")
    with pytest.raises(InputError):
        write_fleet_outputs(bad, smap, tmp_path / "old")
    assert [p.name for p in (tmp_path / "old").iterdir()] == ["fleet.json"]
    assert (tmp_path / "old" / "fleet.json").read_text() == "old\n"


def _has_colour(png: bytes, hex_colour: str) -> int:
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png), format="png")[..., :3]
    want = np.array([int(hex_colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
    return int((np.abs(img - want).max(axis=2) < 0.02).sum())


def test_route_png_draws_each_slot_in_its_own_colour(written):
    smap, plan, out, _ = written
    png = (out / "route.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert slot_colour(1) != slot_colour(2)
    assert _has_colour(png, slot_colour(1)) > 200 and _has_colour(png, slot_colour(2)) > 200
    one = replace(plan, drones=(plan.drones[0], replace(plan.drones[1], loop=plan.drones[0].loop)))
    # the colour is the slot's: with slot 2 drawn over slot 1's loop, far less of slot 1's colour shows
    assert _has_colour(render_fleet_png(one, smap), slot_colour(1)) < _has_colour(png, slot_colour(1)) / 2


def test_show_fleet_json_prints_the_schedule_and_handovers(written):
    smap, _, out, _ = written
    res = CliRunner().invoke(main, ["show", str(out / "fleet.json")])
    assert res.exit_code == 0, res.output
    text = res.output
    assert "yard, tour, 2 drones + 1 spare, endurance 600 s" in text
    assert "sysid 3 (spare) slot 1: take-off 132.7 s" in text and "yard-s1-d1, 2 laps at 30 m" in text
    lat, lon = smap.grid.cell_to_latlon((3, 5))
    assert f"leaves at 262.3 s at loop index 4: [3,5] ({lat:.7f}, {lon:.7f})" in text
    assert "slot 1: sysid 1 -> sysid 3 at 152.3 s, [2,2]" in text
    res = CliRunner().invoke(main, ["show", str(out / "fleet.json"), "--png", str(out / "again.png")])
    assert res.exit_code == 0 and (out / "again.png").read_bytes()[:4] == b"\x89PNG"
    (out / "again.png").unlink()


def test_a_broken_fleet_json_is_one_line(tmp_path, written):
    _, _, out, _ = written
    doc = json.loads((out / "fleet.json").read_text())
    del doc["relief"]
    bad = tmp_path / "fleet.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(PlanFormatError, match="malformed fleet plan: missing key 'relief'"):
        read_fleet_file(bad)
    res = CliRunner().invoke(main, ["show", str(bad)])
    assert res.exit_code == 2
    assert res.output.strip().splitlines() == [f"mavsurv: error: {bad}: malformed fleet plan: missing key 'relief'"]
    doc = json.loads((out / "fleet.json").read_text())
    doc["missions"][0]["name"] = "../etc/passwd"
    bad.write_text(json.dumps(doc))
    with pytest.raises(PlanFormatError, match="not a plain file name"):
        read_fleet_file(bad)


def test_builder_notes_are_told_per_mission(tmp_path):
    from fleet_hand import MAP

    from mavsurv.mission.builder import MissionOptions
    from mavsurv.survey.survey_map import SurveyMap

    near = tmp_path / "near.yaml"  # a no-fly cell beside slot 2's loop at [7,4]
    near.write_text(MAP.read_text().replace("no_fly: [[5, 5], [5, 6]]", "no_fly: [[6, 4]]"))
    smap, plan = hand_plan(SurveyMap.from_yaml(near))
    notes: list[str] = []
    write_fleet_outputs(plan, smap, tmp_path / "out", options=MissionOptions(acceptance_radius_m=9.5),
                        note=notes.append, png=False)
    assert notes == ["yard-d2: acceptance radius capped at 1 waypoint (from 9.5 m, down to 7.97 m at item 13, "
                     "cell [7, 4]) so that corner cutting keeps the 2 m no-fly margin"]
    held = formats.read(tmp_path / "out" / "yard-d2.plan")
    assert [it.param2 for it in held.items if it.seq == 13] == [pytest.approx(7.97, abs=0.01)]


def test_show_of_a_plan_json_without_its_map_gives_cells_only(tmp_path):
    _, plan = hand_plan()
    bare = tmp_path / "plan.json"
    bare.write_text(json.dumps(plan.to_dict()))  # plan --json's fleet keys: no map, no mission names
    res = CliRunner().invoke(main, ["show", str(bare)])
    assert res.exit_code == 0, res.output
    assert "base [0,1]; speed 5 m/s" in res.stdout
    assert "    leaves at 262.3 s at loop index 4: [3,5]\n" in res.stdout
    assert "sysid 3 (spare) slot 1: take-off 132.7 s, land 313.3 s (181 s on the battery); no mission file" in res.stdout
    res = CliRunner().invoke(main, ["show", str(bare), "--png", str(tmp_path / "x.png")])
    assert res.exit_code == 2 and "embeds no map" in res.stderr and not (tmp_path / "x.png").exists()
