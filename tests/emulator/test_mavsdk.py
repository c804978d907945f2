"""MAVSDK-Python 4.x (the C++ MAVSDK through ctypes) as a client of the emulator over loopback."""

from __future__ import annotations

import threading
import time

import pytest

from mavsurv.mission.storage import stored_item

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem as RawItem  # noqa: E402
from mavsdk.plugins.mission_raw import MissionRaw  # noqa: E402

pytestmark = pytest.mark.timeout(90)


def to_raw(it, current: int) -> RawItem:
    return RawItem(**{**it.wire_fields(), "current": current})


def raw_fields(r: RawItem) -> tuple:
    return (
        r.seq,
        r.frame,
        r.command,
        r.autocontinue,
        r.x,
        r.y,
        r.mission_type,
        *(("nan" if v != v else round(float(v), 5)) for v in (r.param1, r.param2, r.param3, r.param4, r.z)),
    )


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mavsdk_connects_uploads_downloads_and_flies_the_mission(autopilot, emulator, square):
    emu = emulator(autopilot=autopilot, speedup=50)
    items = square(autopilot, hold_s=1.0)
    raw = [to_raw(it, 1 if i == 0 else 0) for i, it in enumerate(items)]
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as drone:
        drone.add_any_connection(f"udpout://{emu.address}")
        system = drone.first_autopilot(10.0)
        assert system is not None
        mission = MissionRaw(system)
        mission.upload_mission(raw)
        stored = emu.mission()
        assert len(stored) == len(items)
        back = mission.download_mission()
        assert len(back) == len(raw)
        first = 1 if autopilot == "ardupilot" else 0
        # what the autopilot keeps of each item (mission/storage.py: ArduPilot's packing, PX4's positional params)
        kept = [to_raw(stored_item(it, autopilot), 0) for it in items]
        assert [raw_fields(r) for r in back[first:]] == [raw_fields(r) for r in kept[first:]]
        if autopilot == "ardupilot":  # home replaces seq 0, as ArduPilot does
            assert back[0].x == stored[0].x and back[0].frame == 0
        progress: list[tuple[int, int]] = []
        lock = threading.Lock()

        def on_progress(p, _ud) -> None:
            with lock:
                progress.append((p.current, p.total))

        mission.subscribe_mission_progress(on_progress)
        Action(system).arm()
        mission.start_mission()
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline:
            with lock:
                done = bool(progress) and progress[-1][0] == progress[-1][1] == len(items)
            if done:
                break
            time.sleep(0.05)
        with lock:
            seen = list(progress)
        assert seen and seen[-1] == (len(items), len(items)), seen
        currents = [c for c, _ in seen]
        assert currents == sorted(currents)  # progress only moves forward
        assert mission.is_mission_finished()
        emu.wait_until(lambda s: s.landed and not s.armed, timeout_s=20)
    assert emu.snapshot().reached_seqs == tuple(range(first, len(items)))
    assert emu.errors == 0


@pytest.mark.parametrize("seed", [3, 4])
def test_mavsdk_upload_with_15_percent_inbound_loss_completes(emulator, square, seed):
    # Loss on what the vehicle receives: its 250 ms re-requests recover every lost item.
    # (Loss of the final MISSION_ACK is not recoverable with MAVSDK: it does not re-send
    # the last item, so it times out although the vehicle stored the mission.)
    emu = emulator(autopilot="px4", speedup=10, loss=0.15, seed=seed, fault_direction="in")
    items = square("px4") + square("px4")[1:]
    items = [it.with_seq(i) for i, it in enumerate(items)]
    raw = [to_raw(it, 1 if i == 0 else 0) for i, it in enumerate(items)]
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as drone:
        drone.add_any_connection(f"udpout://{emu.address}")
        system = drone.first_autopilot(10.0)
        assert system is not None
        MissionRaw(system).upload_mission(raw)
    assert len(emu.mission()) == len(items)
    assert emu.faults_in.dropped > 0  # the faults really happened


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mavsdk_geofence_round_trip_and_clear(autopilot, emulator, square):
    emu = emulator(autopilot=autopilot, speedup=10)
    lat, lon = 473977420, 85455940
    fence = [
        RawItem(i, 5, 5001, 0, 1, 4.0, 0.0, 0.0, 0.0, lat + dy, lon + dx, 0.0, 1)
        for i, (dy, dx) in enumerate([(-10000, -10000), (-10000, 10000), (10000, 10000), (10000, -10000)])
    ]
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as drone:
        drone.add_any_connection(f"udpout://{emu.address}")
        system = drone.first_autopilot(10.0)
        assert system is not None
        mission = MissionRaw(system)
        mission.upload_geofence(fence)
        assert len(emu.mission(1)) == 4
        back = mission.download_geofence()
        assert [raw_fields(r) for r in back] == [raw_fields(r) for r in fence]
        items = square(autopilot)
        mission.upload_mission([to_raw(it, int(i == 0)) for i, it in enumerate(items)])
        mission.clear_mission()  # ArduPilot flavour: MAVSDK uploads one empty item instead
        stored = emu.mission()
        assert len(stored) == (1 if autopilot == "ardupilot" else 0)
        assert len(emu.mission(1)) == 4  # clearing the mission leaves the fence
