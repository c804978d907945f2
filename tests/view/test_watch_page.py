"""``mavsurv watch`` against the bundled emulator, in a real headless Chromium.

The watch runs as a user would run it (a subprocess of this checkout's CLI); the
vehicles are real emulators speaking MAVLink 2 over loopback; the page is loaded
from the watch's own web server with every request recorded.
"""

from __future__ import annotations

import contextlib
import re
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from mavsurv.emulator import Emulator
from mavsurv.planning.route import Route

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6" / "route.json"


def _home(route_json: Path) -> tuple[float, float, float]:
    m = Route.read(route_json).survey_map
    lat, lon = m.grid.cell_to_latlon(m.start)
    return lat, lon, m.grid.alt_m


@contextlib.contextmanager
def watch(*args: str, http: str = "127.0.0.1:0") -> Iterator[tuple[subprocess.Popen[str], str]]:
    """``mavsurv watch ARGS --http HTTP``; yields the process and the page's URL."""
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "watch", *args, "--http", http], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        deadline = time.monotonic() + 90
        while url is None and time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line:
                break
            m = re.search(r"at (http://127\.0\.0\.1:\d+/\S*)", line)
            url = m.group(1) if m else None
        assert url is not None, f"watch gave no address (exit {proc.poll()}): {proc.stderr.read()}"
        yield proc, url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def _until(page, expression: str, timeout_s: float) -> None:
    """Poll a page expression from the test (the page's CSP forbids the eval behind wait_for_function)."""
    deadline = time.monotonic() + timeout_s
    while not page.evaluate(expression):
        assert time.monotonic() < deadline, f"not true within {timeout_s:g} s: {expression}"
        page.wait_for_timeout(100)


def _vehicle(page, sysid: int):
    return page.locator(f'[data-kind="vehicle"][data-sysid="{sysid}"]')


def _position(page, sysid: int) -> tuple[float, float] | None:
    el = _vehicle(page, sysid)
    if el.count() == 0 or el.get_attribute("data-lat") is None:
        return None
    return float(el.get_attribute("data-lat")), float(el.get_attribute("data-lon"))


def _since(page, name: str) -> float:
    return float(page.locator(f'[data-kind="lag"][data-name="{name}"]').get_attribute("data-since-s"))


def test_one_vehicle_moves_passes_targets_and_is_lost_when_its_emulator_dies(open_page):
    emu = Emulator(home=_home(PAPER), speedup=10.0).__enter__()
    try:
        with watch("--udp", emu.address, "--plan", str(PAPER)) as (_proc, url):
            lp = open_page(url)
            page = lp.page
            page.wait_for_selector('[data-kind="vehicle"][data-sysid="1"][data-lat]', timeout=20_000)
            names = page.locator('[data-kind="lag"]').evaluate_all("els => els.map(e => e.dataset.name)")
            assert sorted(names) == sorted(t.name for t in Route.read(PAPER).survey_map.targets)
            before = {n: _since(page, n) for n in names}
            start = _position(page, 1)
            up = subprocess.run([sys.executable, "-m", "mavsurv", "upload", str(PAPER), "--udp", emu.address,
                                 "--start", "-q"], cwd=ROOT, capture_output=True, text=True, timeout=120)
            assert up.returncode == 0, up.stderr
            seen = {start}
            reset: set[str] = set()
            deadline = time.monotonic() + 90
            while (len(seen) < 5 or len(reset) < len(names)) and time.monotonic() < deadline:
                page.wait_for_timeout(200)
                seen.add(_position(page, 1))
                for n in names:
                    now = _since(page, n)
                    if now < before[n]:  # the bar went back: the target was passed
                        reset.add(n)
                    before[n] = now
            assert len(seen) >= 5, "the vehicle element did not move"
            assert reset == set(names), f"bars that never reset: {set(names) - reset}"
            assert page.locator("#conn").get_attribute("data-state") == "open"
            assert lp.errors == []
            assert all(u.startswith((url.rsplit("/", 1)[0], "ws://127.0.0.1:", "data:")) for u in lp.requests), \
                lp.requests
            emu.__exit__(None, None, None)
            killed = time.monotonic()
            page.wait_for_selector('[data-kind="vehicle"][data-sysid="1"][data-lost="true"]', timeout=6_000)
            assert time.monotonic() - killed <= 6.0
            assert "lost" in (_vehicle(page, 1).text_content() or "")
    finally:
        with contextlib.suppress(Exception):
            emu.__exit__(None, None, None)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_fleet_of_three_on_one_link_each_shown_and_one_lost_alone(open_page):
    port = _free_udp_port()
    with watch("--udpin", f"127.0.0.1:{port}", "--grid", str(ROOT / "missions" / "paper-6x6.yaml")) as (_p, url):
        emus = [Emulator(home=_home(PAPER), sysid=i, remote=("127.0.0.1", port)).__enter__() for i in (1, 2, 3)]
        try:
            page = open_page(url).page
            for i in (1, 2, 3):
                page.wait_for_selector(f'[data-kind="vehicle"][data-sysid="{i}"][data-lat]', timeout=20_000)
            emus[1].__exit__(None, None, None)
            page.wait_for_selector('[data-kind="vehicle"][data-sysid="2"][data-lost="true"]', timeout=6_000)
            assert _vehicle(page, 1).get_attribute("data-lost") == "false"
            assert _vehicle(page, 3).get_attribute("data-lost") == "false"
            frames = page.evaluate("window.mavsurvFrames")
            assert frames > 10
        finally:
            for e in emus:
                with contextlib.suppress(Exception):
                    e.__exit__(None, None, None)


def test_the_page_reconnects_after_the_server_goes_away_and_comes_back(open_page):
    emu = Emulator(home=_home(PAPER)).__enter__()
    try:
        with watch("--udp", emu.address, "--plan", str(PAPER)) as (proc, url):
            page = open_page(url).page
            page.wait_for_selector('#conn[data-state="open"]', timeout=20_000)
            proc.terminate()
            proc.wait(timeout=10)
            page.wait_for_selector('#conn[data-state="closed"]', timeout=20_000)
        page.evaluate("() => { window.mavsurvFrames = 0; }")
        with watch("--udp", emu.address, "--plan", str(PAPER), http=url.split("//")[1].rstrip("/")):
            page.wait_for_selector('#conn[data-state="open"]', timeout=30_000)
            _until(page, "window.mavsurvFrames > 3", 20.0)
    finally:
        emu.__exit__(None, None, None)


def _get(url: str, headers: dict[str, str] | None = None) -> int:
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {}), timeout=10) as r:
            return int(r.status)
    except urllib.error.HTTPError as exc:
        return int(exc.code)


def test_allow_remote_requires_the_token_on_every_request_and_socket(open_page):
    emu = Emulator(home=_home(PAPER)).__enter__()
    try:
        with watch("--udp", emu.address, "--allow-remote") as (_p, url):
            assert "?token=" in url
            base, token = url.split("?token=")
            assert _get(base) == 403 and _get(base + "state.json") == 403
            assert _get(base + "?token=wrong") == 403
            assert _get(url) == 200 and _get(base + "state.json?token=" + token) == 200
            assert _get(base + "state.json", {"Authorization": f"Bearer {token}"}) == 200
            page = open_page(base).page  # no token: refused, and no socket opens
            assert "a valid token is required" in page.content()
            page = open_page(url).page
            page.wait_for_selector('[data-kind="vehicle"][data-sysid="1"]', timeout=20_000)
    finally:
        emu.__exit__(None, None, None)


@pytest.mark.parametrize(("args", "line"), [
    (["--udp", "127.0.0.1:9", "--http", "0.0.0.0:0"], "--http 0.0.0.0 is not a loopback address"),
    (["--udp", "127.0.0.1:9", "--http", "nonsense"], "--http 'nonsense' not understood"),
    (["--udp", "127.0.0.1:9", "--fleet", "x.json"], "the live page of a fleet is not supported yet"),
])
def test_bad_watch_options_are_one_line_and_exit_2(args, line):
    r = subprocess.run([sys.executable, "-m", "mavsurv", "watch", *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("mavsurv: error: ") and line in r.stderr and r.stderr.count("\n") == 1


def test_the_page_keeps_up_with_200_targets_and_3_vehicles(open_page, tmp_path):
    """Frame time (ms to draw one snapshot of 3 vehicles and 200 lag bars) stays far under the 100 ms period."""
    targets = "\n".join(f"  - {{name: t{i:03d}, cell: [{2 + (i // 20) * 9}, {2 + (i % 20) * 5}], weight: {1 + i % 5}}}"
                        for i in range(200))
    grid = tmp_path / "big.yaml"
    grid.write_text(f"name: big\norigin: {{lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}}\ncell_size_m: 10\n"
                    f"rows: 100\ncols: 100\naltitude_m: 30\nobjective: patrol\nstart: [0, 0]\ntargets:\n{targets}\n")
    port = _free_udp_port()
    with watch("--udpin", f"127.0.0.1:{port}", "--grid", str(grid)) as (_p, url):
        emus = [Emulator(home=(47.397742, 8.545594, 488.0), sysid=i, remote=("127.0.0.1", port)).__enter__()
                for i in (1, 2, 3)]
        try:
            page = open_page(url).page
            for i in (1, 2, 3):
                page.wait_for_selector(f'[data-kind="vehicle"][data-sysid="{i}"][data-lat]', timeout=20_000)
            assert page.locator('[data-kind="lag"]').count() == 200
            assert page.locator('[data-kind="target"]').count() == 200
            page.evaluate("() => { window.mavsurvFrames = 0; window.mavsurvFrameMs.length = 0; }")
            page.wait_for_timeout(3_000)
            frames = page.evaluate("window.mavsurvFrames")
            ms = sorted(page.evaluate("window.mavsurvFrameMs"))
            print(f"frames in 3 s: {frames}, frame time median {ms[len(ms) // 2]:.2f} ms, max {ms[-1]:.2f} ms")
            assert frames >= 15  # the 10 Hz stream is drawn, not dropped behind
            assert ms[len(ms) // 2] < 50.0
        finally:
            for e in emus:
                with contextlib.suppress(Exception):
                    e.__exit__(None, None, None)


def test_fly_view_serves_the_live_page_of_the_emulated_flight(open_page):
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "fly", "--grid", "missions/harbour-patrol-12x12.yaml",
                             "--objective", "tour", "--speedup", "10", "--view", "--view-hold-s", "3"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        while url is None:
            line = proc.stderr.readline()
            assert line, f"fly gave no page (exit {proc.poll()})"
            m = re.search(r"live page at (http://127\.0\.0\.1:\d+/)", line)
            url = m.group(1) if m else None
        lp = open_page(url)
        page = lp.page
        page.wait_for_selector('[data-kind="vehicle"][data-sysid="1"][data-lat]', timeout=30_000)
        assert page.locator('[data-kind="lag"]').count() == 5
        planned = page.locator('[data-kind="lag"][data-name="crane"]').get_attribute("data-planned-s")
        assert planned and float(planned) > 0
        seen = set()
        for _ in range(30):
            seen.add(_position(page, 1))
            page.wait_for_timeout(200)
        assert len(seen) >= 5
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        assert "flight time" in out
        assert lp.errors == []
    finally:
        if proc.poll() is None:
            proc.kill()


def test_control_buttons_ask_first_and_use_the_vehicle_commands_only_with_control(open_page):
    emu = Emulator(home=_home(PAPER), speedup=2.0).__enter__()
    try:
        with watch("--udp", emu.address, "--plan", str(PAPER)) as (_p, url):
            assert _post(url + "control/pause", "sysid=1") == 404  # read-only: no control route at all
            page = open_page(url).page
            assert page.locator("#controls").count() == 0
        up = subprocess.run([sys.executable, "-m", "mavsurv", "upload", str(PAPER), "--udp", emu.address, "--start",
                             "-q"], cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert up.returncode == 0, up.stderr
        with watch("--udp", emu.address, "--plan", str(PAPER), "--control") as (_p, url):
            page = open_page(url).page
            page.wait_for_selector('[data-kind="vehicle"][data-sysid="1"][data-lat]', timeout=20_000)
            page.once("dialog", lambda d: d.dismiss())  # asked, and declined: nothing is sent
            page.locator('#controls button[data-action="pause"]').click()
            page.wait_for_timeout(1_000)
            assert page.locator("#ctl-result").inner_text() == ""
            assert emu.snapshot().mode != "LOITER"
            asked = []
            page.once("dialog", lambda d: (asked.append(d.message), d.accept()))
            page.locator('#controls button[data-action="pause"]').click()
            _until(page, "document.getElementById('ctl-result').textContent.length > 0", 30.0)
            assert asked == ['Send "pause" to vehicle 1?']
            assert page.locator("#ctl-result").inner_text().strip() == "vehicle 1: pause accepted"
            emu.wait_until(lambda s: s.mode == "LOITER", timeout_s=10)
    finally:
        emu.__exit__(None, None, None)


def _post(url: str, body: str) -> int:
    try:
        with urllib.request.urlopen(urllib.request.Request(url, data=body.encode(), method="POST"), timeout=10) as r:
            return int(r.status)
    except urllib.error.HTTPError as exc:
        return int(exc.code)
