"""Flying a mission on the emulator (:func:`fly`) and measuring each target's time lag."""

from __future__ import annotations

from mavsurv.flight.fly import FlightReport as FlightReport
from mavsurv.flight.fly import fly as fly
from mavsurv.flight.timelag import TargetVisits as TargetVisits
from mavsurv.flight.timelag import time_lags as time_lags
