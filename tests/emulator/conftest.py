"""Fixtures for emulator tests: emulators on ephemeral ports and a small pymavlink ground station.

The ground station here is deliberately independent of ``mavsurv.link.vehicle_link`` (written
by another part of the project): it is a plain pymavlink client with the
devguide's retry rules, so the emulator is checked against a second,
separate implementation of the protocol.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, deg_to_e7

HOME = (47.397742, 8.545594, 488.0)


def square_items(
    autopilot: str = "px4", side_m: float = 40.0, alt_m: float = 15.0, hold_s: float = 0.0, finish: str = "rtl"
) -> list[MissionItem]:
    """Takeoff, four corners of a square east/north of home, then RTL or LAND; wire numbering."""
    from mavsurv.emulator.dynamics import Geo

    geo = Geo(lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2])
    items: list[MissionItem] = []
    if autopilot == "ardupilot":
        items.append(MissionItem(seq=0, frame=MavFrame.GLOBAL, x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=HOME[2]))
    items.append(
        MissionItem(
            seq=len(items),
            command=MavCmd.NAV_TAKEOFF,
            x=deg_to_e7(HOME[0]),
            y=deg_to_e7(HOME[1]),
            z=alt_m,
            param4=math.nan,
        )
    )
    for e, n in ((side_m, 0.0), (side_m, side_m), (0.0, side_m), (0.0, 0.0)):
        lat, lon = geo.to_latlon(e, n)
        items.append(
            MissionItem(seq=len(items), x=deg_to_e7(lat), y=deg_to_e7(lon), z=alt_m, param1=hold_s, param4=math.nan)
        )
    if finish == "rtl":
        items.append(MissionItem(seq=len(items), frame=MavFrame.MISSION, command=MavCmd.NAV_RETURN_TO_LAUNCH))
    else:
        items.append(
            MissionItem(seq=len(items), command=MavCmd.NAV_LAND, x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=0.0)
        )
    return items


def same_item(a: MissionItem, b: MissionItem, *, ignore_current: bool = True) -> bool:
    """Field equality with NaN == NaN (float32 rounding allowed for params)."""
    for name in ("seq", "frame", "command", "autocontinue", "x", "y", "mission_type"):
        if getattr(a, name) != getattr(b, name):
            return False
    if not ignore_current and a.current != b.current:
        return False
    for name in ("param1", "param2", "param3", "param4", "z"):
        u, v = float(getattr(a, name)), float(getattr(b, name))
        if math.isnan(u) and math.isnan(v):
            continue
        if not math.isclose(u, v, rel_tol=1e-6, abs_tol=1e-6):
            return False
    return True


class Gcs:
    """A minimal pymavlink ground station with devguide retries (independent of mavsurv.link.vehicle_link)."""

    def __init__(self, address: str, source_system: int = 255, timeout_s: float = 5.0) -> None:
        from mavsurv.wire.dialect import mavutil

        self.conn = mavutil.mavlink_connection(f"udpout:{address}", source_system=source_system, source_component=190)
        self.mav = self.conn.mav
        self.timeout_s = timeout_s
        self.heartbeat()
        self.hb = self.recv("HEARTBEAT", timeout_s=timeout_s)
        assert self.hb is not None, "no HEARTBEAT from the emulator"

    def close(self) -> None:
        self.conn.close()

    def heartbeat(self) -> None:
        self.mav.heartbeat_send(6, 8, 0, 0, 0)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID

    def recv(
        self, types: str | list[str], timeout_s: float | None = None, cond: Callable[[Any], bool] | None = None
    ) -> Any:
        """The next message of ``types`` (and ``cond``), or None after ``timeout_s``."""
        deadline = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(type=types, blocking=True, timeout=min(left, 0.05))
            if m is not None and (cond is None or cond(m)):
                return m

    def drain(self) -> None:
        while self.conn.recv_match(blocking=False) is not None:
            pass

    # ----------------------------------------------------------- mission
    def send_item(self, it: MissionItem, seq: int | None = None, mission_type: int | None = None) -> None:
        fields = it.wire_fields()
        if seq is not None:
            fields["seq"] = seq
        if mission_type is not None:
            fields["mission_type"] = mission_type
        self.mav.mission_item_int_send(1, 1, **fields)

    def upload(self, items: list[MissionItem], mission_type: int = 0, retries: int = 10, timeout_s: float = 1.5) -> int:
        """Upload; returns the MISSION_ACK result.  Re-sends MISSION_COUNT if no request comes."""
        self.drain()
        self.mav.mission_count_send(1, 1, len(items), mission_type)
        tries = 0
        while True:
            m = self.recv(
                ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                timeout_s=timeout_s,
                cond=lambda m: m.mission_type == mission_type,
            )
            if m is None:
                tries += 1
                if tries > retries:
                    raise TimeoutError("upload: the vehicle went silent")
                # Either our COUNT or an item was lost and the vehicle gave up: start over.
                self.mav.mission_count_send(1, 1, len(items), mission_type)
                continue
            if m.get_type() == "MISSION_ACK":
                return int(m.type)
            if 0 <= m.seq < len(items):
                self.send_item(items[m.seq], mission_type=mission_type)

    def download(self, mission_type: int = 0, legacy: bool = False, retries: int = 10) -> list[MissionItem]:
        self.drain()
        for _ in range(retries):
            self.mav.mission_request_list_send(1, 1, mission_type)
            m = self.recv("MISSION_COUNT", timeout_s=0.5, cond=lambda m: m.mission_type == mission_type)
            if m is not None:
                break
        else:
            raise TimeoutError("download: no MISSION_COUNT")
        out: list[MissionItem] = []
        for seq in range(m.count):
            for _ in range(retries):
                send = self.mav.mission_request_send if legacy else self.mav.mission_request_int_send
                send(1, 1, seq, mission_type)
                it = self.recv("MISSION_ITEM_INT", timeout_s=0.5, cond=lambda m, s=seq: m.seq == s)
                if it is not None:
                    break
            else:
                raise TimeoutError(f"download: item {seq}")
            out.append(MissionItem.from_wire(it))
        self.mav.mission_ack_send(1, 1, 0, mission_type)
        return out

    def command(self, command: int, *params: float, retries: int = 5) -> int:
        """COMMAND_LONG with up to 7 params (missing = 0); returns the COMMAND_ACK result."""
        p = [*params, *([0.0] * (7 - len(params)))]
        for _ in range(retries):
            self.mav.command_long_send(1, 1, command, 0, *p)
            ack = self.recv("COMMAND_ACK", timeout_s=0.5, cond=lambda m: m.command == command)
            if ack is not None:
                return int(ack.result)
        raise TimeoutError(f"no COMMAND_ACK for {command}")


@pytest.fixture
def emulator() -> Iterator[Callable[..., Any]]:
    """A factory of running emulators on ephemeral loopback ports; stopped at teardown."""
    from mavsurv.emulator import Emulator

    started: list[Any] = []

    def make(**kw: Any) -> Any:
        kw.setdefault("home", HOME)
        emu = Emulator(**kw)
        emu.start()
        started.append(emu)
        return emu

    yield make
    for emu in started:
        emu.stop()


@pytest.fixture
def gcs() -> Iterator[Callable[..., Gcs]]:
    """A factory of pymavlink ground stations connected to an emulator address."""
    made: list[Gcs] = []

    def make(address: str, **kw: Any) -> Gcs:
        g = Gcs(address, **kw)
        made.append(g)
        return g

    yield make
    for g in made:
        g.close()


@pytest.fixture
def square() -> Callable[..., list[MissionItem]]:
    """square_items(autopilot, side_m, alt_m, hold_s, finish)."""
    return square_items


@pytest.fixture
def same() -> Callable[..., bool]:
    """same_item(a, b): field equality with NaN == NaN."""
    return same_item


CMD_ARM, CMD_TAKEOFF = 400, 22


class FleetGcs(Gcs):
    """The conftest ground station, talking to one system id and hearing only it."""

    def __init__(self, address: str, target: int, **kw: Any) -> None:
        self.target = target
        super().__init__(address, **kw)

    def recv(self, types: Any, timeout_s: float | None = None, cond: Any = None) -> Any:
        def mine(m: Any) -> bool:
            return bool(m.get_srcSystem() == self.target and (cond is None or cond(m)))

        return super().recv(types, timeout_s=timeout_s, cond=mine)

    def send_item(self, it: Any, seq: int | None = None, mission_type: int | None = None) -> None:
        fields = it.wire_fields()
        if mission_type is not None:
            fields["mission_type"] = mission_type
        self.mav.mission_item_int_send(self.target, 1, **fields)

    def upload(self, items: list[Any], mission_type: int = 0, retries: int = 10, timeout_s: float = 1.5) -> int:
        self.drain()
        self.mav.mission_count_send(self.target, 1, len(items), mission_type)
        for _ in range(200 * (retries + 1)):
            m = self.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout_s=timeout_s)
            if m is None:
                self.mav.mission_count_send(self.target, 1, len(items), mission_type)
                continue
            if m.get_type() == "MISSION_ACK":
                return int(m.type)
            self.send_item(items[m.seq], mission_type=mission_type)
        raise TimeoutError("upload: no ACK")

    def command(self, command: int, *params: float, retries: int = 5) -> int:
        p = [*params, *([0.0] * (7 - len(params)))]
        for _ in range(retries):
            self.mav.command_long_send(self.target, 1, command, 0, *p)
            ack = self.recv("COMMAND_ACK", timeout_s=1.0, cond=lambda m: m.command == command)
            if ack is not None:
                return int(ack.result)
        raise TimeoutError(f"no COMMAND_ACK for {command}")

    def takeoff(self, alt_m: float = 10.0) -> None:
        assert self.command(CMD_ARM, 1.0) == 0
        assert self.command(CMD_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt_m) == 0

    def texts(self, timeout_s: float, until: str) -> list[str]:
        """STATUSTEXTs from the target until one contains ``until`` (all of them returned)."""
        out: list[str] = []
        while (m := self.recv("STATUSTEXT", timeout_s=timeout_s)) is not None:
            out.append(m.text)
            if until in m.text:
                break
        return out
