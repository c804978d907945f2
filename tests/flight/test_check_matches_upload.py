"""``check --grid`` judges the mission ``upload --grid`` sends: same verdict, same mission, every bundled map.

Each map is checked offline (its planned home) and uploaded to the real bundled emulator
(home at the map's start cell, an ephemeral loopback port) with the same options.  When
upload refuses, its refusal lines are check's ERROR lines; when it uploads, the vehicle
holds as many items as check counted and their estimated mission time is the one check
printed.  Loop maps plan their own objective (estate-50x50 is a tour, not a route too
large for the route tables).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.emulator import Emulator
from mavsurv.mission.items import Mission
from mavsurv.mission.preflight import mission_time_s
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
MAPS = [p for p in sorted((ROOT / "missions").glob("*.yaml")) if SurveyMap.from_yaml(p).fleet is None]
FLEET_MAPS = [p for p in sorted((ROOT / "missions").glob("*.yaml")) if SurveyMap.from_yaml(p).fleet is not None]
HARBOUR_PATROL = ROOT / "missions" / "harbour-patrol-12x12.yaml"
REFUSED = "mavsurv: error: pre-flight check failed: "

# The default method everywhere, but exact for the patrol map's plain case (a third of the time);
# the harbour patrol over a 300 s battery is the case of issue 17: both must refuse it.
CASES = [(m, []) for m in MAPS if m != HARBOUR_PATROL] + [
    (HARBOUR_PATROL, ["--method", "exact"]),
    (HARBOUR_PATROL, ["--max-flight-s", "300"]),
]


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def _home(path: Path) -> tuple[float, float, float]:
    smap = SurveyMap.from_yaml(path)
    return (*smap.grid.cell_to_latlon(smap.start), smap.grid.alt_m)


def _checked(res) -> tuple[str, int, list[str], str]:
    """(autopilot, item count, ERROR lines, mission time shown) of a check's report."""
    lines = res.stdout.splitlines()
    head = next(ln for ln in lines if ln.startswith("pre-flight check of "))
    m = re.search(r"\((px4|ardupilot), (\d+) items\)", head)
    assert m, head
    errors = [ln.split("ERROR  ", 1)[1] for ln in lines if ln.startswith("  ERROR  ")]
    shown = next(ln for ln in lines if ln.startswith(("  ok     mission time: ", "  ERROR  mission time: ")))
    time_m = re.search(r"mission time: (about [\d,]+ s|endless)", shown)
    assert time_m, shown
    return m[1], int(m[2]), errors, time_m[1]


def _held_time(emu: Emulator, home: tuple[float, float, float], autopilot: str) -> str:
    held = Mission(items=emu.mission(0), home_lat_deg=home[0], home_lon_deg=home[1], home_alt_m=home[2],
                   autopilot=autopilot, name="held")  # type: ignore[arg-type]
    return f"about {mission_time_s(held):,.0f} s"


def _agree(check, upload, emu: Emulator, home: tuple[float, float, float], autopilot: str) -> None:
    assert check.exit_code in (0, 1), check.stderr
    assert upload.exit_code == check.exit_code, (check.stdout, upload.stderr)
    numbering, n_items, errors, shown = _checked(check)
    assert numbering == autopilot
    if check.exit_code == 1:
        refused = [ln[len(REFUSED):] for ln in upload.stderr.splitlines() if ln.startswith(REFUSED)]
        assert refused == errors and errors, (refused, errors)
        assert emu.mission(0) == ()  # nothing was uploaded
        return
    assert not errors
    assert re.search(rf"^uploaded {n_items} mission items\b", upload.stdout), upload.stdout
    assert len(emu.mission(0)) == n_items
    assert _held_time(emu, home, autopilot) == shown


@pytest.mark.parametrize(("path", "extra"), CASES,
                         ids=[f"{p.stem}{'-' + '-'.join(a).strip('-') if a else ''}" for p, a in CASES])
def test_check_and_upload_give_the_same_verdict_and_mission(path: Path, extra: list[str]) -> None:
    home = _home(path)
    check = _invoke("check", "--grid", str(path), *extra)
    with Emulator(autopilot="px4", home=home) as emu:
        upload = _invoke("upload", "--grid", str(path), "--udp", emu.address, "-q", *extra)
        _agree(check, upload, emu, home, "px4")


@pytest.mark.parametrize("path", FLEET_MAPS, ids=lambda p: p.stem)
def test_a_fleet_map_is_refused_alike_by_check_and_upload_and_nothing_reaches_the_vehicle(path: Path) -> None:
    """One drone's loop is not what a fleet flies: both refuse the map in one line, exit 2."""
    check = _invoke("check", "--grid", str(path))
    with Emulator(autopilot="px4", home=_home(path)) as emu:
        upload = _invoke("upload", "--grid", str(path), "--udp", emu.address, "-q")
        assert emu.mission() == ()
    assert check.exit_code == upload.exit_code == 2
    assert check.stderr == upload.stderr
    assert "has a fleet: block" in check.stderr and check.stderr.count("\n") == 1


def test_issue_17_cases() -> None:
    """The two contradictions of the issue, now settled the way upload settles them."""
    res = _invoke("check", "--grid", str(HARBOUR_PATROL), "--max-flight-s", "300")
    assert res.exit_code == 1
    assert "more than the battery budget 300 s (--max-flight-s)" in res.stdout
    estate = ROOT / "missions" / "estate-50x50.yaml"
    res = _invoke("check", "--grid", str(estate))
    assert res.exit_code == 0, res.stderr  # planned as its own objective (tour), not as a route
    assert res.stdout.splitlines()[-1] == "0 errors: ready to upload"


@pytest.mark.parametrize("path", [ROOT / "missions" / "nofly-6x6.yaml", ROOT / "missions" / "estate-50x50.yaml"],
                         ids=["nofly-6x6", "estate-50x50"])
def test_against_an_ardupilot_vehicle_check_numbers_as_upload_does(path: Path) -> None:
    """With --vehicle, check takes the vehicle's numbering, as upload --autopilot auto does (home slot)."""
    home = _home(path)
    with Emulator(autopilot="ardupilot", home=home) as emu:
        check = _invoke("check", "--grid", str(path), "--vehicle", emu.address)
        assert "  ok     vehicle state: disarmed and on the ground" in check.stdout.splitlines()
        offline = _invoke("check", "--grid", str(path), "--autopilot", "ardupilot")
        assert _checked(offline)[1:] == _checked(check)[1:]
        upload = _invoke("upload", "--grid", str(path), "--udp", emu.address, "-q")
        _agree(check, upload, emu, home, "ardupilot")
