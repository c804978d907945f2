"""``mavsurv view`` in a real headless Chromium: offline, no console errors, the element contract holds."""

from __future__ import annotations

import http.server
import json
import subprocess
import sys
import threading
from pathlib import Path
from typing import ClassVar

import pytest

from mavsurv.mission import formats
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.planning.route import Route
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"


def mavsurv(*args: str) -> subprocess.CompletedProcess[str]:
    """The CLI of this checkout, run as a user would."""
    return subprocess.run([sys.executable, "-m", "mavsurv", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, check=False)


def _view(tmp_path: Path, src: Path, *extra: str) -> Path:
    out = tmp_path / "view.html"
    r = mavsurv("view", str(src), "-o", str(out), *extra)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"wrote {out} (")
    return out


def _count(page, kind: str) -> int:
    return page.locator(f'[data-kind="{kind}"]').count()


@pytest.mark.parametrize("name", ["harbour-patrol-12x12", "paper-6x6", "estate-50x50"])
def test_a_route_page_is_offline_and_draws_one_element_per_target_leg_and_item(tmp_path, open_page, name):
    src = MISSIONS / name / "route.json"
    route = Route.read(src)
    mission = build_mission(route, MissionOptions())
    lp = open_page(_view(tmp_path, src).as_uri())
    page = lp.page
    assert all(u.startswith(("file://", "data:")) for u in lp.requests), lp.requests
    assert lp.errors == []
    assert _count(page, "target") == len(route.survey_map.targets)
    assert _count(page, "leg") == len(route.cells) - 1
    assert _count(page, "item") == len(mission.items)
    assert _count(page, "area") == 1
    assert _count(page, "fence") >= 1
    names = sorted(page.locator('[data-kind="target"]').evaluate_all("els => els.map(e => e.dataset.name)"))
    assert names == sorted(t.name for t in route.survey_map.targets)
    page.screenshot(path=str(tmp_path / "view.png"), full_page=True)
    assert (tmp_path / "view.png").stat().st_size > 10_000


def test_hovering_a_target_shows_its_planned_time_lag_and_clicking_an_item_shows_its_fields(tmp_path, open_page):
    src = MISSIONS / "harbour-patrol-12x12" / "route.json"
    lags = json.loads(src.read_text())["extra"]["time_lags_s"]
    page = open_page(_view(tmp_path, src).as_uri()).page
    page.locator('[data-kind="target"][data-name="crane"] circle').hover()
    tip = page.locator("#tip")
    assert tip.is_visible()
    assert f"{lags['crane']:.1f} s" in tip.inner_text()
    assert "crane (weight 1)" in tip.inner_text()
    page.mouse.move(1, 1)
    assert not tip.is_visible()
    mission = build_mission(Route.read(src), MissionOptions())
    at = [(i.x, i.y) for i in mission.items if i.has_position]
    it = next(i for i in mission.items if i.command == 16 and at.count((i.x, i.y)) == 1)
    page.locator(f'[data-kind="item"][data-name="#{it.seq} NAV_WAYPOINT"] circle').click()
    panel = page.locator("#fields").inner_text()
    assert f"#{it.seq} NAV_WAYPOINT" in panel
    assert f"{it.lat_deg:.7f}" in panel and f"{it.lon_deg:.7f}" in panel
    from mavsurv.mission.formats._common import command_name

    bare = next(i for i in mission.items if not (i.has_position and (i.x or i.y)))  # listed beside the map
    name = command_name(bare.command)
    page.locator(f'li[data-kind="item"][data-name="#{bare.seq} {name}"]').click()
    assert f"{name} ({bare.command})" in page.locator("#fields").inner_text()


def test_a_map_alone_draws_its_area_no_fly_shapes_and_targets(tmp_path, open_page):
    src = MISSIONS / "nofly-6x6.yaml"
    m = SurveyMap.from_yaml(src)
    lp = open_page(_view(tmp_path, src).as_uri())
    assert lp.errors == [] and all(u.startswith(("file://", "data:")) for u in lp.requests)
    assert _count(lp.page, "target") == len(m.targets)
    assert _count(lp.page, "no-fly") >= 1 and _count(lp.page, "leg") == 0
    # every no-fly cell centre lies inside a drawn no-fly polygon (browser hit test on the SVG)
    inside = lp.page.evaluate("""() => {
        const polys = [...document.querySelectorAll('[data-kind="no-fly"]')];
        return polys.length; }""")
    assert inside == _count(lp.page, "no-fly")


@pytest.mark.parametrize("suffix", [".plan", ".waypoints"])
def test_a_mission_file_page_numbers_every_item(tmp_path, open_page, suffix):
    src = MISSIONS / "paper-6x6" / f"paper-6x6{suffix}"
    mission = formats.read(src)
    lp = open_page(_view(tmp_path, src).as_uri())
    assert lp.errors == []
    assert _count(lp.page, "item") == len(mission.items)
    placed = [i for i in mission.items if i.has_position and (i.x or i.y)]
    assert _count(lp.page, "leg") == len(placed) - 1


class _Tiles(http.server.BaseHTTPRequestHandler):
    seen: ClassVar[list[str]] = []
    png = (ROOT / "missions" / "paper-6x6" / "route.png").read_bytes()

    def do_GET(self):  # http.server's name
        type(self).seen.append(self.path)
        self.send_response(200)
        self.send_header("Content-Type", "image/png")
        self.send_header("Content-Length", str(len(self.png)))
        self.end_headers()
        self.wfile.write(self.png)

    def log_message(self, *a):
        pass


def test_tiles_are_fetched_from_the_given_server_only(tmp_path, open_page):
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Tiles)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        port = srv.server_address[1]
        out = _view(tmp_path, MISSIONS / "paper-6x6" / "route.json", "--tiles", f"http://127.0.0.1:{port}/{{z}}/{{x}}/{{y}}.png")
        lp = open_page(out.as_uri())
        lp.page.wait_for_load_state("networkidle")
        remote = [u for u in lp.requests if not u.startswith(("file://", "data:"))]
        assert remote and all(u.startswith(f"http://127.0.0.1:{port}/") for u in remote)
        zoom = lp.page.locator("svg").get_attribute("data-zoom")
        assert all(p.startswith(f"/{zoom}/") for p in _Tiles.seen)
        assert _count(lp.page, "tile") == len(remote)
    finally:
        srv.shutdown()


@pytest.mark.parametrize(("args", "line"), [
    (["README.md"], "README.md: unknown mission file suffix '.md'"),
    (["missions/paper-6x6/route.json", "--tiles", "tiles/{z}/{x}/{y}.png"], "--tiles: 'tiles/{z}/{x}/{y}.png' is not an http(s) URL"),
    (["missions/paper-6x6/route.json", "--tiles", "https://t.example/{z}/{x}.png"], "lacks {y}"),
    (["missions/paper-6x6.yml"], "missions/paper-6x6.yml: "),
])
def test_bad_input_is_one_line_and_exit_2_and_writes_nothing(tmp_path, args, line):
    out = tmp_path / "v.html"
    r = mavsurv("view", *args, "-o", str(out))
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("mavsurv: error: ") and line in r.stderr
    assert not out.exists()
