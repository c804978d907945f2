"""Failing vehicles (emulator fault modes): each reported by upload, read-back, start and fly, never as success.

After every failed upload the vehicle still holds its previous mission (devguide, facts §1.2),
except where the fault itself loses it (a reboot, a lost mission).
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from mavsurv.emulator.fault_modes import FaultModes
from mavsurv.errors import LinkError, LinkTimeout, MissionRejected, VerifyError
from mavsurv.link.records import LinkParams
from mavsurv.link.vehicle_link import VehicleLink
from mavsurv.link.verify import mission_differences

pytestmark = pytest.mark.timeout(120)


def _holds(emu, mission) -> bool:
    return not mission_differences(mission.items, emu.mission(0), home_slot=False, ardupilot=False)


def _with_previous(emulator, make_mission, faults: FaultModes, **kw):
    """An emulator with ``faults`` that already holds a 2-item mission (uploaded before item 2 can fault)."""
    emu_cm = emulator(speedup=10, faults=faults, **kw)
    emu = emu_cm.__enter__()
    link = VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10, params=kw.pop("params", None))
    previous = make_mission(n_waypoints=0)  # take-off + land: seqs 0 and 1 only
    link.upload(previous, verify=True)
    assert _holds(emu, previous)
    return emu_cm, emu, link, previous


def test_nack_at_item_k_names_the_upload_and_the_item_and_keeps_the_old_mission(emulator, make_mission):
    cm, emu, link, previous = _with_previous(emulator, make_mission, FaultModes(nack_at=3))
    try:
        with pytest.raises(MissionRejected, match=r"rejected mission upload with MAV_MISSION_ERROR: at item 3"):
            link.upload(make_mission(), verify=True)
        assert _holds(emu, previous)
    finally:
        link.close()
        cm.__exit__(None, None, None)


def test_silence_from_item_k_is_a_timeout_at_the_last_item_answered(emulator, make_mission):
    cm, emu, link, previous = _with_previous(emulator, make_mission, FaultModes(silent_from=4))
    try:
        t0 = time.monotonic()
        with pytest.raises(LinkTimeout, match=r"timeout during mission upload .*\(item 3\): the vehicle stopped"):
            link.upload(make_mission(), verify=True)
        assert time.monotonic() - t0 < 10
        emu.wait_until(lambda s: not emu.server.uploading, timeout_s=10)  # its own timeout cancels quietly
        assert _holds(emu, previous) and emu.server.silenced > 0
    finally:
        link.close()
        cm.__exit__(None, None, None)


def test_reboot_mid_upload_is_reported_with_the_reboot_and_leaves_an_empty_vehicle(emulator, make_mission):
    cm, emu, link, _previous = _with_previous(emulator, make_mission, FaultModes(reboot_at=3, reboot_gap_s=1.0))
    try:
        time.sleep(0.3)  # some simulated seconds of boot time to go back from
        with pytest.raises(LinkTimeout, match=r"mission upload.*\(item 3\).*the vehicle rebooted"):
            link.upload(make_mission(), verify=True)
        assert emu.mission(0) == () and not emu.snapshot().armed
    finally:
        link.close()
        cm.__exit__(None, None, None)


def test_a_mission_lost_after_acceptance_fails_the_read_back_naming_it(emulator, make_mission):
    with emulator(speedup=10, faults=FaultModes(lose_after_s=0.0)) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10) as link, \
            pytest.raises(VerifyError, match=r"mission read back .* differs: count 8 -> 0"):
        link.upload(make_mission(), verify=True)


def test_a_mission_lost_before_start_is_refused_before_arming(emulator, make_mission):
    with emulator(speedup=10, faults=FaultModes(lose_after_s=1.0)) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        m = make_mission()
        res = link.upload(m, verify=True)  # read back within the second: it is still there
        assert res.verified
        emu.wait_until(lambda s: emu.mission(0) == (), timeout_s=10)
        with pytest.raises(LinkError, match=r"start: the vehicle .* holds 0 mission items, not the 8 uploaded"):
            link.start(arm_timeout_s=5, expect_items=len(m.items))
        assert not emu.snapshot().armed


def test_replies_from_another_sysid_are_named_in_the_timeout(emulator, make_mission):
    params = LinkParams(timeout_s=0.3, retries=2)
    with emulator(speedup=10, faults=FaultModes(answer_sysid=7)) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10, params=params) as link:
        with pytest.raises(LinkTimeout, match=r"mission upload.*came from sysid 7/1, not from the vehicle 1/1"):
            link.upload(make_mission(), verify=True)
        assert emu.mission(0) == ()


def test_a_rival_ground_station_gets_denied_named(emulator, make_mission):
    with emulator(speedup=10, faults=FaultModes(rival_gcs=True)) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10) as link, \
            pytest.raises(MissionRejected, match=r"MAV_MISSION_DENIED.*another ground station"):
        link.upload(make_mission(), verify=True)


def test_two_ground_stations_uploading_at_once_never_both_think_they_won_wrongly(emulator, make_mission):
    m1, m2 = make_mission(n_waypoints=30), make_mission(n_waypoints=31)
    outcome: dict[int, object] = {}
    with emulator(speedup=10) as emu:
        links = [VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10) for _ in range(2)]
        go = threading.Barrier(2)

        def run(i: int, m) -> None:
            go.wait()
            try:
                outcome[i] = links[i].upload(m, verify=False)
            except MissionRejected as exc:
                outcome[i] = exc

        threads = [threading.Thread(target=run, args=(i, m)) for i, m in enumerate((m1, m2))]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        for link in links:
            link.close()
        won = [m for i, m in enumerate((m1, m2)) if not isinstance(outcome[i], Exception)]
        lost = [o for o in outcome.values() if isinstance(o, Exception)]
        assert won, outcome
        assert all("MAV_MISSION_DENIED" in str(e) for e in lost)
        # The vehicle holds what the (last) winner sent; a loser's mission is nowhere.
        assert any(_holds(emu, m) for m in won)


def test_fly_reports_a_nacking_vehicle(make_mission):
    from mavsurv.flight.fly import fly

    with pytest.raises(MissionRejected, match="mission upload with MAV_MISSION_ERROR: at item 2"):
        fly(make_mission(), speedup=50, emulator_options={"faults": FaultModes(nack_at=2)})


def test_cli_names_the_read_back_phase(emulator, make_mission, tmp_path):
    from mavsurv.mission import formats

    path = tmp_path / "m.plan"
    formats.write(str(path), make_mission())
    with emulator(speedup=10, faults=FaultModes(lose_after_s=0.0)) as emu:
        p = subprocess.run([sys.executable, "-m", "mavsurv", "upload", str(path), "--udp", emu.address, "-q"],
                           capture_output=True, text=True, timeout=60)
    assert p.returncode == 1
    assert p.stderr.startswith("mavsurv: error: mission read back from udp ") and "differs" in p.stderr
    assert "download" not in p.stderr and "Traceback" not in p.stderr


def test_fault_modes_validate_and_describe():
    assert not FaultModes().any and FaultModes(lose_after_s=0.0).any and FaultModes(nack_at=0).any
    assert FaultModes(nack_at=3, rival_gcs=True).describe() == "nack_at=3, rival_gcs"
    for bad in ({"nack_at": -1}, {"nack_result": 0}, {"answer_sysid": 0}, {"lose_after_s": float("nan")}):
        with pytest.raises(ValueError, match="not understood"):
            FaultModes(**bad)


def test_emulate_options_reach_the_vehicle():
    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "mavsurv", "emulate", "--udpin", "0", "--duration-s", "0.3",
                               *args], capture_output=True, text=True, timeout=60)

    p = run("--link", "sik-57600", "--burst-loss", "0.1", "--nack-at", "3", "--rival-gcs")
    assert p.returncode == 0, p.stderr
    assert "link: latency 30 ms, jitter 10 ms, 57600 bit/s, burst loss 10 %; faults: nack_at=3, rival_gcs" in p.stderr
    assert "listening on 127.0.0.1:" in p.stderr and "warning" not in p.stderr
    p = run("--bind", "0.0.0.0", "--allow-remote")
    assert p.returncode == 0 and "listening on 0.0.0.0:" in p.stderr
    assert "warning: listening on 0.0.0.0, beyond loopback" in p.stderr
    for bad, why in ((("--link", "sik-9600"), "sik-9600"), (("--burst-loss", "1.5"), "burst_loss=1.5"),
                     (("--answer-sysid", "0"), "answer_sysid=0")):
        p = run(*bad)
        assert p.returncode == 2 and p.stderr.startswith("mavsurv: error:") and why in p.stderr, p.stderr
