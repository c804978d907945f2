"""Mission files: exact degE7 round trips, QGC's layout, and one clear error per bad file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from mavsurv.errors import PlanFormatError
from mavsurv.mission import formats
from mavsurv.mission.items import MavCmd, MavFrame, MissionType

DATA = Path(__file__).resolve().parent / "data"


def test_plan_round_trip_is_exact(missions):
    for label, m in missions:
        text = formats.dumps(m, "plan")
        back = formats.loads(text, "plan")
        assert back.autopilot == m.autopilot, label
        assert back.items == m.items, label
        assert back.fence == m.fence, label
        assert (back.home_lat_deg, back.home_lon_deg, back.home_alt_m) == (m.home_lat_deg, m.home_lon_deg, m.home_alt_m)
        assert back.cruise_speed_m_s == m.cruise_speed_m_s
        assert formats.dumps(back, "plan") == text, label  # plan -> items -> plan, byte for byte


def test_plan_wpl_plan_round_trip_is_exact(missions):
    for label, m in missions:
        plan = formats.loads(formats.dumps(m, "plan"), "plan")
        wpl_text = formats.dumps(plan, "wpl")
        via = formats.loads(wpl_text, "wpl", autopilot=m.autopilot)
        assert via.items == m.items, label
        assert formats.dumps(via, "wpl") == wpl_text, label


def test_plan_layout(paper_route):
    from mavsurv.mission.builder import MissionOptions, build_mission

    for ap, fw, first_id in (("px4", 12, 0), ("ardupilot", 3, 1)):
        m = build_mission(paper_route, MissionOptions(autopilot=ap, loop=2))
        doc = json.loads(formats.dumps(m, "plan"))
        assert (doc["fileType"], doc["version"], doc["groundStation"]) == ("Plan", 1, "mavsurv")
        mis = doc["mission"]
        assert (mis["version"], mis["firmwareType"], mis["vehicleType"], mis["globalPlanAltitudeMode"]) == (2, fw, 2, 1)
        assert mis["cruiseSpeed"] == mis["hoverSpeed"] == 5.0
        assert mis["plannedHomePosition"] == [m.home_lat_deg, m.home_lon_deg, 488.0]
        items = mis["items"]
        assert len(items) == len(m.items) - first_id  # ArduPilot's home slot is plannedHomePosition, not an item
        assert [it["doJumpId"] for it in items] == list(range(first_id, first_id + len(items)))
        assert {it["frame"] for it in items} == {3, 2}  # non-INT frames in files
        take = items[0]
        assert take["command"] == 22 and take["params"][3] is None  # NaN yaw -> null
        assert take["params"][4] == pytest.approx(47.3977420, abs=1e-7)
        jump = next(it for it in items if it["command"] == 177)
        target = next(it for it in items if it["doJumpId"] == jump["params"][0])
        assert target["command"] == 16 and target["params"][4:6] == take["params"][4:6]
        assert doc["geoFence"]["version"] == 2 and len(doc["geoFence"]["polygons"]) == 1
        assert doc["geoFence"]["polygons"][0]["inclusion"] is True
        assert doc["rallyPoints"] == {"points": [], "version": 2}


def test_wpl_layout(paper_route):
    from mavsurv.mission.builder import MissionOptions, build_mission

    m = build_mission(paper_route, MissionOptions(autopilot="px4", loop=2))
    lines = formats.dumps(m, "wpl").splitlines()
    assert lines[0] == "QGC WPL 110"
    rows = [ln.split("\t") for ln in lines[1:]]
    assert all(len(r) == 12 for r in rows) and len(rows) == len(m.items) + 1
    assert rows[0][:4] == ["0", "0", "0", "16"] and rows[0][8:11] == ["47.3977420", "8.5461239", "488.0"]
    assert rows[1][3] == "22" and rows[1][2] == "3"
    assert all(len(r[8].split(".")[1]) >= 7 for r in rows if r[2] in ("0", "3"))
    jump = next(r for r in rows if r[3] == "177")
    assert jump[4] == "3.0"  # PX4 seq 2, +1 for the home row


def test_reads_a_plan_laid_out_like_qgroundcontrol():
    m = formats.read(DATA / "qgc-layout.plan")
    assert m.autopilot == "px4" and m.cruise_speed_m_s == 15.0 and m.name == "qgc-layout"
    assert [it.command for it in m.items] == [22, 178, 16, 16, 16, 16, 177, 20]
    assert [it.seq for it in m.items] == list(range(8))
    assert m.items[2].x == -353629123 and m.items[2].y == 1491649781  # 8 decimals rounded to degE7
    assert m.items[2].param1 == 4.0 and math.isnan(m.items[2].param4)
    assert m.items[0].frame == MavFrame.GLOBAL_RELATIVE_ALT_INT  # file frame 3 -> model frame 6
    assert m.items[6].param1 == 2.0 and m.items[6].param2 == 2.0  # doJumpId 3 -> seq 2 (PX4)
    assert (m.home_lat_deg, m.home_lon_deg, m.home_alt_m) == (-35.3632621, 149.1652374, 584.09)
    assert [it.command for it in m.fence] == [5002] * 3 + [5003, 5000]
    assert m.fence[3].param1 == 250.5 and m.fence[4].z == 40.0
    assert m.fence[0].param1 == 3.0
    assert [(it.command, it.mission_type, it.z) for it in m.rally] == [(MavCmd.NAV_RALLY_POINT, MissionType.RALLY, 30.0)]
    ap = formats.read(DATA / "qgc-layout.plan", autopilot="ardupilot")
    assert ap.items[0].command == 16 and ap.items[0].z == 584.09 and ap.items[7].param1 == 3.0
    # and what we write from it reads back the same
    assert formats.loads(formats.dumps(m, "plan"), "plan").items == m.items
    assert formats.loads(formats.dumps(m, "plan"), "plan").fence == m.fence
    assert formats.loads(formats.dumps(m, "plan"), "plan").rally == m.rally


def _plan_doc(paper_route, **kw):
    from mavsurv.mission.builder import MissionOptions, build_mission

    return json.loads(formats.dumps(build_mission(paper_route, MissionOptions(loop=1, **kw)), "plan"))


def _bad_plans(route):
    good = json.dumps(_plan_doc(route), indent=4)
    yield "truncated", good[: len(good) // 2], "not valid JSON", None
    yield "garbage", "\x00\x01PK", "not valid JSON", None
    d = _plan_doc(route); d["version"] = 2
    yield "plan-version", json.dumps(d), "plan version 2 not supported", None
    d = _plan_doc(route); d["mission"]["version"] = 1
    yield "mission-version", json.dumps(d), "mission version 1 not supported", None
    d = _plan_doc(route); d["mission"]["items"][3]["command"] = 31337
    yield "unknown-command", json.dumps(d), "unknown command 31337", "mission.items[3]"
    d = _plan_doc(route); d["mission"]["items"][4]["params"][4] = 91.5
    yield "lat-range", json.dumps(d), "latitude 91.5 is not in", "mission.items[4]"
    d = _plan_doc(route); d["mission"]["items"][4]["params"][5] = -181.0
    yield "lon-range", json.dumps(d), "longitude -181.0 is not in", "mission.items[4]"
    d = _plan_doc(route); d["mission"]["items"][5]["params"][4] = None
    yield "lat-null", json.dumps(d), "latitude/longitude missing", "mission.items[5]"
    text = json.dumps(_plan_doc(route)).replace("47.3981018", "NaN", 1)
    yield "lat-nan", text, "NaN is not valid JSON", None
    d = _plan_doc(route)
    jump = next(i for i, it in enumerate(d["mission"]["items"]) if it["command"] == 177)
    d["mission"]["items"][jump]["params"][0] = 99
    yield "jump-missing", json.dumps(d), "DO_JUMP to doJumpId 99, which no item has", f"mission.items[{jump}]"
    d = _plan_doc(route); d["mission"]["items"][2] = {"type": "ComplexItem", "complexItemType": "StructureScan"}
    yield "complex", json.dumps(d), "ComplexItem 'StructureScan' not supported", "mission.items[2]"
    d = _plan_doc(route); d["mission"]["firmwareType"] = 99
    yield "firmware", json.dumps(d), "firmwareType 99 not supported", None
    d = _plan_doc(route); d["mission"]["items"][1]["params"] = [1, 2, 3]
    yield "params", json.dumps(d), "list of 7", "mission.items[1]"
    d = _plan_doc(route); d["fileType"] = "GeoFence"
    yield "filetype", json.dumps(d), "not a QGC plan", None
    d = _plan_doc(route); d["mission"]["items"][3]["frame"] = 1
    yield "local-frame", json.dumps(d), "frame 1 not supported", "mission.items[3]"


def _bad_wpls(route):
    from mavsurv.mission.builder import MissionOptions, build_mission

    good = formats.dumps(build_mission(route, MissionOptions(loop=1)), "wpl")
    lines = good.splitlines()

    def swap(row, col, value):
        out = list(lines)
        cols = out[row + 1].split("\t")
        cols[col] = value
        out[row + 1] = "\t".join(cols)
        return "\n".join(out) + "\n"

    yield "truncated", good[: len(good) // 2], "12 tab-separated columns expected", None
    yield "version", good.replace("QGC WPL 110", "QGC WPL 120"), "WPL version 120 not supported", None
    yield "header", "0\t1\t0\t16\n", "not a waypoint file", None
    yield "empty", "", "empty file", None
    yield "unknown-command", swap(4, 3, "4242"), "unknown command 4242", 4
    yield "lat-nan", swap(5, 8, "nan"), "latitude nan is not in", 5
    yield "lat-range", swap(5, 8, "-90.0000001"), "latitude -90.0000001 is not in", 5
    yield "lon-text", swap(6, 9, "east"), "'east' is not a number", 6
    jump = next(i for i, ln in enumerate(lines[1:]) if ln.split("\t")[3] == "177")
    yield "jump-missing", swap(jump, 4, "77.0"), "DO_JUMP to row 77, which does not exist", jump
    yield "index-gap", swap(3, 0, "9"), "index 9, expected 3", 3


@pytest.mark.parametrize("case", range(15))
def test_bad_plan_files(case, paper_route, tmp_path):
    cases = list(_bad_plans(paper_route))
    name, text, message, item = cases[case]
    path = tmp_path / f"{name}.plan"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(PlanFormatError) as err:
        formats.read(path)
    line = str(err.value)
    assert message in line and str(path) in line and "\n" not in line
    assert err.value.item == item
    if item is not None:
        assert f"(item {item})" in line


@pytest.mark.parametrize("case", range(10))
def test_bad_wpl_files(case, paper_route, tmp_path):
    cases = list(_bad_wpls(paper_route))
    name, text, message, item = cases[case]
    path = tmp_path / f"{name}.waypoints"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(PlanFormatError) as err:
        formats.read(path)
    line = str(err.value)
    assert message in line and str(path) in line and "\n" not in line
    if item is not None:
        assert err.value.item == item and f"(item {item})" in line


def test_case_counts_match(paper_route):
    assert len(list(_bad_plans(paper_route))) == 15 and len(list(_bad_wpls(paper_route))) == 10


def test_jump_to_home_is_refused():
    from mavsurv.errors import InputError
    from mavsurv.mission.builder import convert_autopilot, home_item
    from mavsurv.mission.items import Mission, MissionItem

    text = "QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t47.1\t8.1\t400\t1\n1\t0\t2\t177\t0\t2\t0\t0\t0\t0\t0\t1\n"
    with pytest.raises(PlanFormatError, match="DO_JUMP to row 0 \\(home\\) not supported"):
        formats.loads(text, "wpl", path="x.waypoints")
    m = Mission(items=(home_item(47.1, 8.1, 400.0), MissionItem(seq=1, frame=2, command=177, param1=0.0, param2=2.0)),
                autopilot="ardupilot", home_lat_deg=47.1, home_lon_deg=8.1)
    with pytest.raises(InputError, match="DO_JUMP to the home slot"):
        convert_autopilot(m, "px4")


def test_writes_are_atomic(missions, tmp_path, monkeypatch):
    _label, m = missions[0]
    target = tmp_path / "keep.plan"
    target.write_text("old", encoding="utf-8")
    import mavsurv.mission.formats as fm

    def boom(*_a, **_k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(fm.qgc_plan, "dumps", boom)
    with pytest.raises(RuntimeError):
        formats.write(target, m)
    assert target.read_text(encoding="utf-8") == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.plan"]


def test_export_all(missions, tmp_path):
    _, m = missions[0]
    paths = formats.export_all(m, tmp_path / "out", "paper")
    assert [p.name for p in paths] == ["paper.plan", "paper.waypoints", "paper.geojson", "paper.kml"]
    assert formats.read(paths[0]).items == m.items
    assert formats.read(paths[1], autopilot=m.autopilot).items == m.items
    assert not list((tmp_path / "out").glob(".*.tmp"))


def test_read_route_json_builds_with_defaults(paper_route, tmp_path):
    from mavsurv.mission.builder import MissionOptions, build_mission

    p = tmp_path / "route.json"
    p.write_text(paper_route.to_json(), encoding="utf-8")
    assert formats.read(p).items == build_mission(paper_route, MissionOptions()).items
    assert formats.read(p, autopilot="ardupilot").items[0].command == MavCmd.NAV_WAYPOINT
