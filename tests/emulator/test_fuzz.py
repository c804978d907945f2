"""Hostile input: >= 10k random and mutated frames, then a normal upload must still work."""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest

from mavsurv.wire.dialect import mavlink

pytestmark = pytest.mark.timeout(120)

N_FRAMES = 12_000
FLOATS = [0.0, 1.0, -1.0, math.nan, math.inf, -math.inf, 1e30, -2.0, 21196.0, 65535.0, 0.25]


def _pick(rng: np.random.Generator, seq):
    return seq[int(rng.integers(len(seq)))]


def _valid_message(rng: np.random.Generator):
    """A well-formed message with hostile content (counts, seqs, NaNs, unknown ids)."""
    f = lambda: _pick(rng, FLOATS) if rng.random() < 0.5 else float(rng.normal(0, 1e3))  # noqa: E731
    u16 = lambda: int(_pick(rng, [0, 1, 2, 3, 65535, 65534, int(rng.integers(0, 65536))]))  # noqa: E731
    target = int(_pick(rng, [1, 1, 1, 0, 2, 255]))
    mt = int(_pick(rng, [0, 0, 1, 2, 3, 255]))
    kind = int(rng.integers(12))
    if kind == 0:
        return mavlink.MAVLink_mission_count_message(target, 1, u16(), mt)
    if kind == 1:
        return mavlink.MAVLink_mission_item_int_message(
            target,
            1,
            u16(),
            int(rng.integers(0, 256)),
            int(_pick(rng, [16, 22, 177, 20, 21, 5001, 9999, u16()])),
            int(rng.integers(0, 256)),
            int(rng.integers(0, 256)),
            f(),
            f(),
            f(),
            f(),
            int(rng.integers(-(2**31), 2**31)),
            int(rng.integers(-(2**31), 2**31)),
            f(),
            mt,
        )
    if kind == 2:
        return mavlink.MAVLink_mission_item_message(
            target, 1, u16(), int(rng.integers(0, 256)), u16(), 0, 1, f(), f(), f(), f(), f(), f(), f(), mt
        )
    if kind == 3:
        return mavlink.MAVLink_mission_request_int_message(target, 1, u16(), mt)
    if kind == 4:
        return mavlink.MAVLink_mission_request_message(target, 1, u16(), mt)
    if kind == 5:
        return mavlink.MAVLink_mission_request_list_message(target, 1, mt)
    if kind == 6:
        return mavlink.MAVLink_mission_ack_message(target, 1, int(rng.integers(0, 256)), mt)
    if kind == 7:
        cmd = int(_pick(rng, [400, 176, 300, 22, 20, 21, 178, 224, 511, 512, 520, 410, u16()]))
        # Never arm-then-disarm-forced storms matter; any combination must be survivable.
        return mavlink.MAVLink_command_long_message(target, 1, cmd, 0, f(), f(), f(), f(), f(), f(), f())
    if kind == 8:
        return mavlink.MAVLink_command_int_message(
            target,
            1,
            int(rng.integers(0, 20)),
            u16(),
            0,
            0,
            f(),
            f(),
            f(),
            f(),
            int(rng.integers(-(2**31), 2**31)),
            int(rng.integers(-(2**31), 2**31)),
            f(),
        )
    if kind == 9:
        name = _pick(rng, [b"WPNAV_SPEED", b"MPC_XY_CRUISE", b"NAV_ACC_RAD", b"\xff\xfe", b"", b"X" * 16])
        return mavlink.MAVLink_param_set_message(target, 1, name, f(), int(rng.integers(0, 256)))
    if kind == 10:
        payload = [int(b) for b in rng.integers(0, 256, 251)]
        return mavlink.MAVLink_file_transfer_protocol_message(0, target, 1, payload)
    return mavlink.MAVLink_set_mode_message(target, int(rng.integers(0, 256)), int(rng.integers(0, 2**32)))


def hostile_datagrams(seed: int, n: int):
    """Yield ``n`` datagrams: random bytes, valid frames, and frames with flipped bits / cut / bad CRC."""
    rng = np.random.default_rng(seed)
    packer = mavlink.MAVLink(None, srcSystem=77, srcComponent=190)
    made = 0
    while made < n:
        r = rng.random()
        if r < 0.2:
            data = bytes(rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8))
        else:
            try:
                frame = bytes(_valid_message(rng).pack(packer))
            except (struct.error, OverflowError, ValueError, TypeError):
                continue
            if r < 0.55:
                data = frame
            elif r < 0.7:
                b = bytearray(frame)
                for _ in range(int(rng.integers(1, 4))):
                    b[int(rng.integers(len(b)))] ^= 1 << int(rng.integers(8))
                data = bytes(b)
            elif r < 0.8:
                data = frame[: int(rng.integers(1, len(frame)))]
            elif r < 0.9:
                data = frame[:-2] + bytes(rng.integers(0, 256, 2, dtype=np.uint8))  # wrong CRC
            else:
                data = frame + frame[: int(rng.integers(1, len(frame)))] + b"\xfd\xfe\x00"
        made += 1
        yield data


def test_emulator_survives_10k_hostile_frames_then_completes_an_upload(emulator, gcs, square, same):
    emu = emulator(speedup=10)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = 0
    try:
        for i, data in enumerate(hostile_datagrams(seed=1234, n=N_FRAMES)):
            sock.sendto(data, ("127.0.0.1", emu.port))
            sent += 1
            if i % 200 == 199:
                time.sleep(0.01)  # let the loop drain; we want frames parsed, not dropped by the kernel
    finally:
        sock.close()
    assert sent >= 10_000
    time.sleep(0.3)
    assert emu._thread is not None and emu._thread.is_alive()
    assert emu.frames_in > 5000  # most of them really went through the parser
    g = gcs(emu.address)
    items = square("px4")
    # A fuzzed upload from the other peer may still be pending: it times out within 1.5 s.
    deadline = time.monotonic() + 10
    result = g.upload(items)
    while result != 0 and time.monotonic() < deadline:
        time.sleep(0.3)
        result = g.upload(items)
    assert result == 0
    assert all(same(a, b) for a, b in zip(items, g.download(), strict=True))
    assert emu.snapshot().sim_time_s > 0
