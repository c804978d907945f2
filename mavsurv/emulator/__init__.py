"""A bundled point-mass autopilot that speaks MAVLink 2 over UDP (``mavsurv emulate``).

Pure parts: :mod:`~mavsurv.emulator.dynamics` (point mass), :mod:`~mavsurv.emulator.protocol`
(mission-protocol state machine), :mod:`~mavsurv.emulator.navigator` (modes, manoeuvres)
with :mod:`~mavsurv.emulator.execution` (mission items), :mod:`~mavsurv.emulator.commands`
(commands and parameters), :mod:`~mavsurv.emulator.radio` (link profiles) and
:mod:`~mavsurv.emulator.fault_modes` (failing vehicles); signing and reboots in
:mod:`~mavsurv.emulator.hardened`.  The thin UDP loop is :mod:`~mavsurv.emulator.vehicle`.
Nothing here imports the planner.
"""

from __future__ import annotations

from mavsurv.emulator.fault_modes import FaultModes
from mavsurv.emulator.radio import PRESETS, LinkProfile
from mavsurv.emulator.state import VehicleState
from mavsurv.emulator.vehicle import DEFAULT_HOME, Emulator

__all__ = ["DEFAULT_HOME", "PRESETS", "Emulator", "FaultModes", "LinkProfile", "VehicleState"]
