"""A short seeded slice of each fuzz target in ``benchmarks/fuzz_*.py`` (the full runs take 100k inputs each)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))
pytestmark = pytest.mark.timeout(300)


def _mod(name: str):
    return importlib.import_module(name)


def test_emulator_mavlink_handling_survives_and_counts_every_parse_error():
    fe = _mod("fuzz_emulator")
    fc = _mod("fuzz_common")
    h = fe.Harness()
    res = fc.run(h, fe.STRATEGY, 400, 12)
    assert res["inputs"] == 400 and res["crashes"] == 0, res
    snap = h.emu.snapshot()
    assert snap.parse_errors == h.emu.parse_errors > 0  # garbage was seen, counted and shown
    assert snap.errors == h.emu.errors
    assert h.check_still_works()


def test_link_receive_path_survives_a_hostile_vehicle():
    fl = _mod("fuzz_link")
    fc = _mod("fuzz_common")
    h = fl.Harness()
    try:
        res = fc.run(h, fl.STRATEGY, 400, 12)
    finally:
        h.close()
    assert res["inputs"] == 400 and res["crashes"] == 0, res


@pytest.mark.parametrize("target", ["plan", "waypoints", "geojson", "map"])
def test_file_parsers_accept_or_refuse_cleanly(target):
    fp = _mod("fuzz_parsers")
    fc = _mod("fuzz_common")
    res = fc.run(fp.loader(target), fp.strategy(target), 120, 12)
    assert res["inputs"] == 120 and res["crashes"] == 0, res


def test_emulator_parse_errors_reach_the_log(tmp_path):
    import json
    import socket

    from mavsurv.emulator import Emulator

    log = tmp_path / "emu.jsonl"
    with Emulator(speedup=5, log_path=log) as emu:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        host, port = emu.address.split(":")
        for _ in range(5):
            s.sendto(b"\xfd\x09\x00\x00\x00\xff\xbe\x2b\x00\x00garbage!!\x00\x00", (host, int(port)))  # a bad CRC
        emu.wait_until(lambda st: st.parse_errors >= 5, timeout_s=10)
        s.close()
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert sum(e["event"] == "parse_error" for e in events) >= 5
    stop = next(e for e in events if e["event"] == "stop")
    assert stop["parse_errors"] >= 5 and "signature_rejects" in stop
