"""``mavsurv export`` and ``mavsurv show`` through click, with real files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.mission import formats
from mavsurv.mission.builder import MissionOptions, build_mission

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture()
def route_json(paper_route, tmp_path):
    p = tmp_path / "route.json"
    p.write_text(paper_route.to_json(), encoding="utf-8")
    return p


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_export_route_json_to_every_format(route_json, paper_route):
    for fmt, suffix in formats.FORMATS.items():
        res = _run("export", route_json, "--format", fmt)
        assert res.exit_code == 0, res.output
        out = route_json.with_name("route" + suffix)
        assert out.exists()
        assert f"wrote {out}" in res.stderr
    m = formats.read(route_json.with_name("route.plan"))
    assert m.items == build_mission(paper_route, MissionOptions()).items


def test_export_builder_flags(route_json, paper_route, tmp_path):
    out = tmp_path / "x.plan"
    res = _run("export", route_json, "--format", "plan", "--autopilot", "ardupilot", "-o", out, "--hold-s", "8",
               "--speed-m-s", "6.5", "--loop", "forever", "--simplify", "--finish", "rtl", "--no-fence")
    assert res.exit_code == 0, res.output
    want = build_mission(paper_route, MissionOptions(autopilot="ardupilot", hold_s=8.0, speed_m_s=6.5, loop=-1,
                                                     simplify=True, finish="rtl", fence=False))
    got = formats.read(out)
    assert got.items == want.items and got.fence == ()


def test_plan_wpl_plan_round_trip_via_cli(route_json, tmp_path):
    plan = tmp_path / "a.plan"
    assert _run("export", route_json, "--format", "plan", "--loop", "3", "-o", plan).exit_code == 0
    assert _run("export", plan, "--format", "wpl").exit_code == 0
    wpl = tmp_path / "a.waypoints"
    back = tmp_path / "b.plan"
    assert _run("export", wpl, "--format", "plan", "--autopilot", "px4", "-o", back).exit_code == 0
    assert formats.read(back).items == formats.read(plan).items


def test_export_to_stdout(route_json):
    res = _run("export", route_json, "--format", "geojson", "-o", "-")
    assert res.exit_code == 0
    assert json.loads(res.stdout)["type"] == "FeatureCollection"


def test_loop_forever_on_px4_is_one_line_exit_2(route_json):
    res = CliRunner().invoke(main, ["export", str(route_json), "--format", "plan", "--loop", "forever"])
    assert res.exit_code == 2
    assert res.stderr.strip().count("\n") == 0 and "PX4" in res.stderr and "Traceback" not in res.stderr


def test_builder_flags_refused_for_mission_files(tmp_path):
    res = CliRunner().invoke(main, ["export", str(DATA / "qgc-layout.plan"), "--format", "wpl", "--loop", "2",
                                    "-o", str(tmp_path / "q.waypoints")])
    assert res.exit_code == 2 and "route.json" in res.output


def test_bad_file_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "cut.plan"
    bad.write_text('{"fileType": "Plan", "version": 1, "mission": {"items": [', encoding="utf-8")
    for cmd in (["show", str(bad)], ["export", str(bad), "--format", "wpl"]):
        res = CliRunner().invoke(main, cmd)
        assert res.exit_code == 2
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"mavsurv: error: {bad}") and "not valid JSON" in lines[0]
    assert not (tmp_path / "cut.waypoints").exists()


def test_bad_item_names_the_item(tmp_path):
    text = (DATA / "qgc-layout.plan").read_text(encoding="utf-8").replace('"command": 178', '"command": 9999')
    bad = tmp_path / "cmd.plan"
    bad.write_text(text, encoding="utf-8")
    res = CliRunner().invoke(main, ["show", str(bad)])
    assert res.exit_code == 2
    assert res.stderr.strip() == f"mavsurv: error: {bad} (item mission.items[1]): unknown command 9999"


def test_show_table_and_png(route_json, tmp_path):
    plan = tmp_path / "s.plan"
    _run("export", route_json, "--format", "plan", "--autopilot", "ardupilot", "--loop", "2", "-o", plan)
    png = tmp_path / "s.png"
    res = _run("show", plan, "--png", png)
    assert res.exit_code == 0
    out = res.stdout.splitlines()
    assert out[0] == f"{plan}: ardupilot, 25 mission items, 4 fence items, 0 rally points"
    rows = [ln for ln in out if ln.strip() and ln.split()[0].isdigit()]
    assert rows[0].split()[1] == "NAV_WAYPOINT" and rows[1].split()[1] == "NAV_TAKEOFF"
    jump = next(r for r in rows if "DO_JUMP" in r)
    assert jump.split()[4:6] == ["3", "2"]
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_show_unknown_suffix(tmp_path):
    f = tmp_path / "mission.csv"
    f.write_text("x", encoding="utf-8")
    res = CliRunner().invoke(main, ["show", str(f)])
    assert res.exit_code == 2 and "unknown mission file suffix" in res.stderr
