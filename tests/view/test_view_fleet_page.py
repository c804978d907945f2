"""``mavsurv view fleet.json`` (issue 19 with issue 21's view) in a real headless Chromium.

The page is offline, has no console error, draws one ``leg`` per move of every slot's loop in that
slot's colour (the colours of route.png), one ``target`` per target with its fleet-wide planned lag,
and lists one ``sortie`` row per sortie of the schedule.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fleet_hand import hand_plan

from mavsurv.mission.fleet_files import write_fleet_outputs
from mavsurv.mission.fleet_plot import slot_colour

ROOT = Path(__file__).resolve().parents[2]


def mavsurv(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mavsurv", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, check=False)


def _rgb(hex_colour: str) -> str:
    r, g, b = (int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
    return f"rgb({r}, {g}, {b})"


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    smap, plan = hand_plan()
    out = tmp_path_factory.mktemp("fleet")
    write_fleet_outputs(plan, smap, out, png=False)
    return smap, plan, out


def test_the_fleet_page_draws_each_slot_in_its_colour_and_lists_the_schedule(tmp_path, open_page, fleet):
    smap, plan, out = fleet
    html = tmp_path / "view.html"
    r = mavsurv("view", str(out / "fleet.json"), "-o", str(html))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"wrote {html} (4 target, 20 leg, 1 no-fly, 2 fence, 3 sortie)"
    lp = open_page(html.as_uri())
    page = lp.page
    assert all(u.startswith(("file://", "data:")) for u in lp.requests), lp.requests
    assert lp.errors == []
    for d in plan.drones:
        legs = page.locator(f'[data-kind="leg"][data-slot="{d.slot}"]')
        assert legs.count() == len(d.loop) - 1
        strokes = set(legs.evaluate_all("els => els.map(e => getComputedStyle(e).stroke)"))
        assert strokes == {_rgb(slot_colour(d.slot))}
    assert page.locator('[data-kind="leg"]').count() == sum(len(d.loop) - 1 for d in plan.drones)
    assert page.locator('[data-kind="target"]').count() == len(smap.targets)
    assert not plan.pads and page.locator('[data-kind="base"]').count() == 1  # a plan without pads: the base only
    rows = page.locator('[data-kind="sortie"]')
    assert rows.count() == len(plan.sorties)
    got = rows.evaluate_all("els => els.map(e => [e.dataset.sysid, e.dataset.slot, e.dataset.role, e.innerText])")
    assert [g[:3] for g in got] == [["1", "1", "primary"], ["2", "2", "primary"], ["3", "1", "spare"]]
    assert "yard-s1-d1" in got[2][3] and "132.7 s" in got[2][3] and "[3,5]" in got[2][3]
    page.locator('[data-kind="target"][data-name="tank"] circle').hover()
    assert f"planned time lag {plan.time_lags_s['tank']:.1f} s" in page.locator("#tip").inner_text()
    page.screenshot(path=str(tmp_path / "fleet.png"), full_page=True)
    assert (tmp_path / "fleet.png").stat().st_size > 10_000


def test_each_vehicles_pad_is_drawn_where_the_plan_puts_it(tmp_path, open_page, fleet):
    from dataclasses import replace

    from mavsurv.planning.fleet.pads import fleet_pads

    smap, plan, _ = fleet
    padded = replace(plan, pads=fleet_pads(smap, plan.base, plan.spec.vehicles))
    out = tmp_path / "padded"
    write_fleet_outputs(padded, smap, out, png=False)
    html = tmp_path / "view.html"
    r = mavsurv("view", str(out / "fleet.json"), "-o", str(html))
    assert r.returncode == 0, r.stderr
    page = open_page(html.as_uri()).page
    assert page.locator('[data-kind="base"]').count() == 1 + plan.spec.vehicles  # the base and a pad each
    spots = page.locator('[data-kind="base"][data-name^="pad "] circle').evaluate_all(
        "els => els.map(e => e.getAttribute('cx') + ',' + e.getAttribute('cy'))")
    assert len(set(spots)) == len(spots) == plan.spec.vehicles, spots  # each pad drawn at its own place
    for sid in padded.spec.sysids():
        pad = page.locator(f'[data-kind="base"][data-name="pad {sid}"]')
        assert pad.count() == 1
        cell = padded.pad_of(sid)  # its fields, as a click shows them (pads 20 m apart overlap their labels)
        assert json.loads(pad.get_attribute("data-info")) == {"cell": f"[{cell[0]},{cell[1]}]",
                                                               "role": f"take-off and landing of vehicle {sid}"}


def test_a_fleet_json_without_its_map_is_one_line(tmp_path, fleet):
    _, plan, _ = fleet
    bare = tmp_path / "plan.json"
    bare.write_text(json.dumps(plan.to_dict()))  # what plan --json prints: no embedded map
    r = mavsurv("view", str(bare), "-o", str(tmp_path / "v.html"))
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"mavsurv: error: {bare}: no map embedded (a plan --json document?); view the fleet.json that "
        "plan --out DIR writes"]
    assert not (tmp_path / "v.html").exists()
