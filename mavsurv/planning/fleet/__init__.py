"""Fleet planning (issue 19): several drones patrol one map, with battery relief.

:mod:`.records` holds the plan (``FleetPlan``: one loop per drone slot, the relief
schedule, the fleet-wide time lags and a lower bound); ``docs/fleet.md`` has the model.
"""

from mavsurv.planning.fleet.records import DroneLoop, FleetPlan, Sortie

__all__ = ["DroneLoop", "FleetPlan", "Sortie"]
