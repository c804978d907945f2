"""rtl, pause, resume, goto-item, status and params against the emulator (both flavours), library and CLI."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.errors import CommandRejected, LinkTimeout, VerifyError
from mavsurv.link import LinkParams, VehicleLink
from mavsurv.link import vehicle_commands as vc

from .conftest import HOME

CRUISE = {"px4": ("MPC_XY_CRUISE", 10.0), "ardupilot": ("WPNAV_SPEED", 1000.0)}  # ArduPilot: cm/s


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_status_and_params(emulator, autopilot) -> None:
    with emulator(autopilot=autopilot, speedup=10) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", params=LinkParams()) as link:
        st = vc.status(link)
        assert (st.autopilot, st.armed) == (autopilot, False)
        assert st.mode == ("LOITER" if autopilot == "px4" else "STABILIZE")
        assert abs(st.lat_deg - HOME[0]) < 1e-7 and abs(st.lon_deg - HOME[1]) < 1e-7 and st.rel_alt_m == 0.0
        assert (st.gps_fix, st.satellites, st.battery_pct, st.voltage_v) == ("3D fix", 12, 100, 12.6)
        assert st.mission_total is None  # nothing uploaded
        name, default = CRUISE[autopilot]
        assert vc.get_param(link, name) == default
        assert vc.set_param(link, name, default * 0.75) == default * 0.75
        assert emu.nav.params.cruise_speed_m_s == 7.5  # the vehicle really took it
        with pytest.raises(VerifyError, match=f"{name} read back from .* as {default * 0.75:g}, not -1"):
            vc.set_param(link, name, -1.0)  # the emulator, like an autopilot, keeps its value
        with pytest.raises(LinkTimeout, match="the vehicle has no parameter NO_SUCH_PARAM"):
            vc.get_param(link, "NO_SUCH_PARAM")


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_pause_resume_goto_rtl_during_a_mission(emulator, make_mission, autopilot) -> None:
    mission = make_mission(autopilot, n_waypoints=6)
    with emulator(autopilot=autopilot, speedup=20) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", params=LinkParams()) as link:
        link.upload(mission)
        link.start(arm_timeout_s=10)
        first_wp = 2 if autopilot == "ardupilot" else 1
        emu.wait_until(lambda s: s.current_seq == first_wp + 1 and s.rel_alt_m > 15, timeout_s=30)
        vc.pause(link)
        s = emu.wait_until(lambda s: s.ground_speed_m_s < 0.2, timeout_s=20)
        held_seq = s.current_seq
        assert s.mode == "LOITER" and s.armed and not s.landed
        assert vc.status(link).current_seq == held_seq
        # goto-item while paused: the mission's current item changes, the vehicle still holds
        assert vc.goto_item(link, first_wp + 4) == first_wp + 4
        vc.resume(link)
        s = emu.wait_until(lambda s: s.mode == ("MISSION" if autopilot == "px4" else "AUTO"), timeout_s=5)
        emu.wait_until(lambda s: first_wp + 4 in s.reached_seqs, timeout_s=30)
        assert first_wp + 3 not in emu.snapshot().reached_seqs  # skipped by goto-item
        vc.rtl(link)
        s = emu.wait_until(lambda s: s.landed and not s.armed, timeout_s=60)
        assert s.mode == "RTL"
        assert abs(s.lat_deg - HOME[0]) < 2e-5 and abs(s.lon_deg - HOME[1]) < 2e-5  # home, within ~2 m


def test_refusals_are_errors(emulator) -> None:
    with emulator(autopilot="px4") as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", params=LinkParams()) as link:
        with pytest.raises(CommandRejected, match="set mode MISSION with MAV_RESULT_DENIED"):
            vc.resume(link)  # no mission
        with pytest.raises(CommandRejected, match="go to item 3"):
            vc.goto_item(link, 3)


def test_control_cli_results_and_exit_codes(emulator, make_mission) -> None:
    with emulator(autopilot="ardupilot", speedup=20) as emu:
        res = _invoke("status", "--udp", emu.address, "--json", "-q")
        assert res.exit_code == 0, res.stderr
        doc = json.loads(res.stdout)
        assert (doc["mode"], doc["armed"], doc["gps_fix"], doc["battery_pct"]) == ("STABILIZE", False, "3D fix", 100)
        res = _invoke("status", "--udp", emu.address, "-q")
        assert res.stdout.splitlines()[1:] == [
            "  mode STABILIZE, disarmed (ardupilot)",
            "  position 47.3977420 8.5455940, 0.0 m above home",
            "  current item 1",
            "  battery 100 %, 12.60 V",
            "  GPS 3D fix, 12 satellites",
        ]
        res = _invoke("params", "set", "WPNAV_RADIUS=350", "RTL_ALT=2500", "--udp", emu.address, "-q")
        assert res.exit_code == 0, res.stderr
        assert res.stdout.splitlines() == ["WPNAV_RADIUS = 350 (read back)", "RTL_ALT = 2500 (read back)"]
        assert emu.nav.params.acceptance_radius_m == 3.5 and emu.nav.params.rtl_alt_m == 25.0
        res = _invoke("params", "get", "WPNAV_RADIUS", "--udp", emu.address, "-q")
        assert res.stdout == "WPNAV_RADIUS = 350\n"
        res = _invoke("params", "set", "WPNAV_RADIUS", "--udp", emu.address)
        assert res.exit_code == 2 and "is not NAME=VALUE" in res.stderr
        res = _invoke("resume", "--udp", emu.address, "-q")
        assert res.exit_code == 1
        assert res.stderr.strip() == "mavsurv: error: vehicle refused set mode AUTO with MAV_RESULT_DENIED"
        res = _invoke("rtl", "--udp", emu.address, "-q")  # disarmed on the ground: refused
        assert res.exit_code == 1 and "refused return to launch" in res.stderr
        res = _invoke("goto-item", "-1", "--udp", emu.address)
        assert res.exit_code == 2
        res = _invoke("pause", "--udp", emu.address, "-q")
        assert res.exit_code == 0 and res.stdout == f"paused: ardupilot at udp {emu.address} is in LOITER\n"
