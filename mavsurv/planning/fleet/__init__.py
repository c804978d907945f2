"""Fleet planning (issue 19): several drones patrol one map, with battery relief.

:mod:`.records` holds the plan (``FleetPlan``: one loop per drone slot, the relief
schedule, the fleet-wide time lags and a lower bound); :func:`.plan.plan_fleet` makes it
(:mod:`.costs`, :mod:`.relief`, :mod:`.baselines`, :mod:`.learner`, :mod:`.bound`), and
:func:`.sortie_path.sortie_cells` gives the cells a sortie flies.  ``docs/fleet.md`` has
the model.
"""

from mavsurv.planning.fleet.plan import FLEET_METHODS, plan_fleet
from mavsurv.planning.fleet.records import DroneLoop, FleetPlan, Sortie
from mavsurv.planning.fleet.sortie_path import sortie_cells

__all__ = ["FLEET_METHODS", "DroneLoop", "FleetPlan", "Sortie", "plan_fleet", "sortie_cells"]
