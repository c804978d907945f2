"""The battery model (pure): drain per flight second, idle and parked draw, levels and failsafe texts, swap."""

from __future__ import annotations

import pytest

from mavsurv.emulator.battery import Battery, BatterySpec
from mavsurv.emulator.modes import Behaviour


def _fly(b: Battery, seconds: float, *, armed: bool = True, landed: bool = False, flavour: str = "px4") -> list:
    out = []
    for _ in range(round(seconds / 0.05)):
        out += b.step(0.05, armed=armed, landed=landed, flavour=flavour)
    return out


def test_a_full_pack_lasts_the_endurance_in_flight():
    b = Battery(BatterySpec(endurance_s=600.0, action="warn"))
    _fly(b, 300.0)
    assert b.share == pytest.approx(0.5, abs=1e-9) and b.remaining_pct == 50
    assert b.time_remaining_s == pytest.approx(300.0)
    assert b.current_a == pytest.approx(5.0 * 3600 / 600)  # 5000 mAh in 600 s: 30 A
    _fly(b, 300.0)
    assert b.share == 0.0 and b.remaining_pct == 0


def test_armed_on_the_ground_draws_a_tenth_and_parked_nothing():
    b = Battery(BatterySpec(endurance_s=100.0))
    _fly(b, 10.0, landed=True)
    assert b.share == pytest.approx(0.99)
    _fly(b, 50.0, armed=False, landed=True)
    assert b.share == pytest.approx(0.99) and b.current_a == 0.0


def test_the_voltage_falls_with_the_charge_and_sags_under_load():
    b = Battery(BatterySpec(endurance_s=100.0))
    assert b.voltage_v == pytest.approx(16.8)  # 4S at 4.2 V, no load
    _fly(b, 50.0)
    assert b.voltage_v == pytest.approx(4 * (3.5 + 0.7 * 0.5 - 0.15))


@pytest.mark.parametrize(
    ("action", "expected"),
    [
        ("rtl", [("Low battery level! Return advised", None),
                 ("Critical battery level!, executing RTL", Behaviour.RTL),
                 ("Dangerous battery level!, landing", Behaviour.LAND),
                 ("Battery empty, landing", Behaviour.LAND)]),
        ("land", [("Low battery level! Return advised", None),
                  ("Critical battery level!, landing", Behaviour.LAND),
                  ("Dangerous battery level!, landing", Behaviour.LAND),
                  ("Battery empty, landing", Behaviour.LAND)]),
        ("warn", [("Low battery level! Return advised", None),
                  ("Critical battery level!, landing advised", None),
                  ("Dangerous battery level!, please land!", None),
                  ("Battery empty, landing", Behaviour.LAND)]),
    ],
)
def test_px4_levels_say_and_do_once_each_in_order(action, expected):
    b = Battery(BatterySpec(endurance_s=100.0, action=action))
    reports = _fly(b, 101.0)
    assert [(r.text, r.act) for r in reports] == expected


def test_ardupilot_says_low_and_critical_with_volts_and_mah():
    b = Battery(BatterySpec(endurance_s=100.0))
    reports = _fly(b, 94.0, flavour="ardupilot")
    assert [r.text.split(" ")[3] for r in reports] == ["low", "critical"]
    assert reports[0].text.startswith("Battery 1 is low 13.") and reports[0].text.endswith(" mAh")
    assert reports[1].act is Behaviour.RTL


def test_a_swap_after_swap_s_landed_and_disarmed_fills_it():
    b = Battery(BatterySpec(endurance_s=100.0, swap_s=30.0))
    _fly(b, 50.0)
    assert _fly(b, 29.0, armed=False, landed=True) == []
    assert [r.text for r in _fly(b, 2.0, armed=False, landed=True)] == ["Battery swapped"]
    assert b.share == 1.0 and b.swaps == 1 and b.level == 0


@pytest.mark.parametrize(
    ("kw", "needle"),
    [({"endurance_s": 0.0}, "endurance_s"), ({"endurance_s": 1.0, "swap_s": -1.0}, "swap_s"),
     ({"endurance_s": 1.0, "action": "pray"}, "action"), ({"endurance_s": 1.0, "cells": 0}, "cells"),
     ({"endurance_s": 1.0, "start_share": 0.0}, "start_share")],
)
def test_a_bad_spec_is_refused_naming_the_field(kw, needle):
    with pytest.raises(ValueError, match=needle):
        BatterySpec(**kw)


def test_one_emulator_without_a_battery_reports_full_and_sends_no_battery_status(emulator, gcs):
    g = gcs(emulator(speedup=10.0).address)
    ss = g.recv("SYS_STATUS", timeout_s=5.0)
    assert ss.battery_remaining == 100 and ss.voltage_battery == 12600 and ss.current_battery == -1
    assert g.recv("BATTERY_STATUS", timeout_s=3.0) is None


def test_one_emulator_with_a_battery_reports_it(emulator, gcs):
    emu = emulator(speedup=10.0, battery=BatterySpec(endurance_s=900.0, start_share=0.5))
    g = gcs(emu.address)
    bs = g.recv("BATTERY_STATUS", timeout_s=5.0)
    assert bs.battery_remaining == 50 and bs.time_remaining == 450 and bs.charge_state == 1
    ss = g.recv("SYS_STATUS", timeout_s=5.0)
    assert ss.battery_remaining == 50 and ss.voltage_battery == round(4 * (3.5 + 0.7 * 0.5) * 1000)
    assert emu.snapshot().battery_pct == 50
