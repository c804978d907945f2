"""A battery per emulated vehicle: it drains with flight time, and its failsafe lands or returns the vehicle.

Pure and stepped by the emulator with the navigator, in simulated time.

The draw model (ours, not an autopilot's; the autopilots measure the battery, they do not model it):

* airborne (not landed), whatever the speed, the vehicle draws the *flight* current, sized so
  that a full battery lasts ``endurance_s`` of flight (the fleet planner's ``endurance_s``).
  A multicopter at survey speeds draws about what it draws hovering, so one figure serves both;
* armed on the ground (motors at idle) it draws ``idle_share`` of that (10 %);
* disarmed it draws nothing (the avionics' draw is left out).

The pack is a 4S LiPo: its voltage falls linearly from 4.2 V to 3.5 V per cell with the charge
used, minus a load sag (``sag_v`` per cell at the flight current).  ``battery_remaining`` is the
charge left in percent, ``time_remaining`` the flight time left at the flight current.

Warning levels and the failsafe (the default is PX4's ``COM_LOW_BAT_ACT=3``):

* PX4 ``src/lib/battery/battery_params*.c``: ``BAT_LOW_THR`` 0.15, ``BAT_CRIT_THR`` 0.07,
  ``BAT_EMERGEN_THR`` 0.05 (remaining share);
* PX4 ``src/modules/commander/commander_params.c`` ``COM_LOW_BAT_ACT``: 0 Warning (its
  default), 2 Land, 3 Return at critical level and land at emergency level; the texts
  are those of PX4's ``battery_failsafe()`` (``commander/state_machine_helper.cpp``):
  "Low battery level! Return advised", "Critical battery level!, executing RTL",
  "Dangerous battery level!, landing";
* ArduPilot ``libraries/AP_BattMonitor/AP_BattMonitor_Params.cpp``: ``BATT_FS_LOW_ACT`` and
  ``BATT_FS_CRT_ACT`` default 0 (None); Copter 1 Land, 2 RTL.  ``AP_BattMonitor::check_failsafes()``
  says "Battery 1 is low 13.82V used 4250 mAh" (and "critical").  ArduPilot triggers on voltage or
  mAh (``BATT_LOW_VOLT``/``BATT_CRT_MAH``); the emulator uses PX4's remaining shares for both.

Both autopilots leave the failsafe off by default, and a vehicle whose battery runs out falls.
The emulator's default ``action="rtl"`` is PX4's ``COM_LOW_BAT_ACT=3`` (ArduPilot: critical →
RTL, ``BATT_FS_CRT_ACT=2``; then land at the emergency share); ``"land"`` lands at critical
(``COM_LOW_BAT_ACT=2``, ``BATT_FS_CRT_ACT=1``); ``"warn"`` only warns (the autopilots' default) —
and when the charge reaches 0 % the emulator lands the vehicle whatever the action, instead of
dropping it.  ArduPilot has no third level: with "rtl" the emulator lands an ArduPilot vehicle at
PX4's emergency share too.  The texts "Battery 1 is critical, landing" (that landing),
"Battery empty, landing" and "Battery swapped" are the emulator's own, no autopilot's.

Swapping: the autopilots do not swap batteries, an operator does.  The emulator models it as:
landed and disarmed for ``swap_s`` of simulated time, the battery is full again
("Battery swapped" status text; 0 = never).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mavsurv.emulator.modes import Behaviour

#: PX4 BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR defaults (src/lib/battery/battery_params*.c).
LOW_SHARE, CRITICAL_SHARE, EMERGENCY_SHARE = 0.15, 0.07, 0.05
ACTIONS = ("rtl", "land", "warn")
#: MAV_SEVERITY
_EMERGENCY, _CRITICAL, _WARNING, _INFO = 0, 2, 4, 6
#: MAV_BATTERY_CHARGE_STATE: OK, LOW, CRITICAL, EMERGENCY
CHARGE_OK, CHARGE_LOW, CHARGE_CRITICAL, CHARGE_EMERGENCY = 1, 2, 3, 4


@dataclass(frozen=True, slots=True, kw_only=True)
class BatterySpec:
    """One vehicle's battery.

    Args:
        endurance_s: flight time on a full battery at the flight current (> 0).
        swap_s: landed and disarmed this long (simulated s), the battery is full again (0 = never).
        action: failsafe: "rtl" (return at critical, land at emergency), "land" or "warn".
        capacity_mah: charge of a full pack.
        cells: cells in series.
        idle_share: share of the flight current drawn armed on the ground.
        start_share: charge at start (1 = full).
    """

    endurance_s: float
    swap_s: float = 0.0
    action: str = "rtl"
    capacity_mah: float = 5000.0
    cells: int = 4
    idle_share: float = 0.1
    start_share: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.endurance_s) and self.endurance_s > 0):
            raise ValueError(f"endurance_s={self.endurance_s} not understood (a duration > 0).")
        if not (math.isfinite(self.swap_s) and self.swap_s >= 0):
            raise ValueError(f"swap_s={self.swap_s} not understood (a duration >= 0).")
        if self.action not in ACTIONS:
            raise ValueError(f"action={self.action!r} not understood ({', '.join(ACTIONS)}).")
        if not (math.isfinite(self.capacity_mah) and self.capacity_mah > 0):
            raise ValueError(f"capacity_mah={self.capacity_mah} not understood (> 0).")
        if not 1 <= self.cells <= 14:
            raise ValueError(f"cells={self.cells} not understood (1 .. 14).")
        if not 0 <= self.idle_share <= 1:
            raise ValueError(f"idle_share={self.idle_share} not understood (0 .. 1).")
        if not 0 < self.start_share <= 1:
            raise ValueError(f"start_share={self.start_share} not understood (0 < share <= 1).")

    @property
    def flight_current_a(self) -> float:
        """The flight current: a full pack lasts ``endurance_s``."""
        return self.capacity_mah / 1000.0 * 3600.0 / self.endurance_s


@dataclass(frozen=True, slots=True)
class BatteryReport:
    """What the failsafe says and does after a step."""

    text: str
    severity: int
    event: str
    act: Behaviour | None = None


_V_FULL, _V_EMPTY, _SAG_V = 4.2, 3.5, 0.15  # per cell


class Battery:
    """The battery's state, stepped with the vehicle (simulated time)."""

    def __init__(self, spec: BatterySpec) -> None:
        self.spec = spec
        self.used_mah = spec.capacity_mah * (1.0 - spec.start_share)
        self.current_a = 0.0
        self.level = 0  # warning levels announced: 0 none, 1 low, 2 critical, 3 emergency, 4 empty
        self.ground_s = 0.0
        self.swaps = 0

    @property
    def share(self) -> float:
        """Charge left, 0 .. 1."""
        return max(0.0, 1.0 - self.used_mah / self.spec.capacity_mah)

    @property
    def remaining_pct(self) -> int:
        """battery_remaining as the autopilots report it (whole percent)."""
        return math.ceil(self.share * 100.0 - 1e-9)

    @property
    def cell_v(self) -> float:
        """One cell's voltage under the present load."""
        sag = _SAG_V * self.current_a / self.spec.flight_current_a
        return _V_EMPTY + (_V_FULL - _V_EMPTY) * self.share - sag

    @property
    def voltage_v(self) -> float:
        """The pack voltage."""
        return self.cell_v * self.spec.cells

    @property
    def time_remaining_s(self) -> float:
        """Flight time left at the flight current."""
        return self.share * self.spec.endurance_s

    @property
    def charge_state(self) -> int:
        """MAV_BATTERY_CHARGE_STATE."""
        s = self.share
        return (CHARGE_EMERGENCY if s <= EMERGENCY_SHARE else CHARGE_CRITICAL if s <= CRITICAL_SHARE
                else CHARGE_LOW if s <= LOW_SHARE else CHARGE_OK)

    def swap(self) -> None:
        """A fresh pack."""
        self.used_mah, self.level, self.ground_s = 0.0, 0, 0.0
        self.swaps += 1

    def step(self, dt_s: float, *, armed: bool, landed: bool, flavour: str) -> list[BatteryReport]:
        """Drain for ``dt_s`` simulated seconds; the failsafe's texts and actions (usually none)."""
        spec = self.spec
        flying = armed and not landed
        self.current_a = spec.flight_current_a * (1.0 if flying else spec.idle_share if armed else 0.0)
        self.used_mah = min(spec.capacity_mah, self.used_mah + self.current_a * dt_s / 3.6)
        out: list[BatteryReport] = []
        if not armed and landed:
            self.ground_s += dt_s
            if spec.swap_s > 0 and self.ground_s >= spec.swap_s and self.used_mah > 0:
                self.swap()
                out.append(BatteryReport("Battery swapped", _INFO, "battery_swap"))
            return out
        self.ground_s = 0.0
        s = self.share
        new = 4 if s <= 0 else 3 if s <= EMERGENCY_SHARE else 2 if s <= CRITICAL_SHARE else 1 if s <= LOW_SHARE else 0
        while self.level < new:
            self.level += 1
            r = self._report(self.level, flavour)
            if r is not None:
                out.append(r)
        return out

    def _report(self, level: int, flavour: str) -> BatteryReport | None:
        action = self.spec.action
        rtl, land = Behaviour.RTL, Behaviour.LAND
        if level == 4:
            return BatteryReport("Battery empty, landing", _EMERGENCY, "battery_empty", land)
        if flavour == "ardupilot":
            if level == 3:  # ArduPilot has two levels; the emergency share lands when "rtl"
                return BatteryReport("Battery 1 is critical, landing", _EMERGENCY, "battery_emergency",
                                     land) if action == "rtl" else None
            kind = "low" if level == 1 else "critical"
            act = None if level == 1 or action == "warn" else rtl if action == "rtl" else land
            text = f"Battery 1 is {kind} {self.voltage_v:.2f}V used {self.used_mah:.0f} mAh"
            return BatteryReport(text, _WARNING, f"battery_{kind}", act)
        if level == 1:
            return BatteryReport("Low battery level! Return advised", _CRITICAL, "battery_low")
        if level == 2:
            if action == "warn":
                return BatteryReport("Critical battery level!, landing advised", _CRITICAL, "battery_critical")
            if action == "rtl":
                return BatteryReport("Critical battery level!, executing RTL", _CRITICAL, "battery_critical", rtl)
            return BatteryReport("Critical battery level!, landing", _EMERGENCY, "battery_critical", land)
        if action == "warn":
            return BatteryReport("Dangerous battery level!, please land!", _EMERGENCY, "battery_emergency")
        return BatteryReport("Dangerous battery level!, landing", _EMERGENCY, "battery_emergency", land)


__all__ = ["ACTIONS", "Battery", "BatteryReport", "BatterySpec"]
