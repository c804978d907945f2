"""The one place pymavlink is imported.

pymavlink picks its wire version from the ``MAVLINK20`` environment variable
at import time; mission_type (fences, rally) needs MAVLink 2, so it is set here
before the import.  ``mavsurv.link.vehicle_link`` and ``mavsurv.emulator`` import pymavlink
only through this module.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

mavlink = mavlink2

__all__ = ["mavlink", "mavlink2", "mavutil"]
