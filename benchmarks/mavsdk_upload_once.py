"""One MAVSDK-Python upload of a QGC .plan as a whole process: the anchor of ``bench_upload.py --startup``.

Plain MAVSDK (no mavsurv import): connect, wait for the autopilot, import the plan
(``MissionRaw.import_qgroundcontrol_mission``), upload it (to the vehicle's final
ACK), exit.  MAVSDK neither reads the mission back nor runs pre-flight checks.

    python benchmarks/mavsdk_upload_once.py udpout://127.0.0.1:14580 missions/paper-6x6/paper-6x6.plan
"""

from __future__ import annotations

import sys

import mavsdk
from mavsdk.plugins.mission_raw import MissionRaw


def main(url: str, plan: str) -> int:
    cfg = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    sdk = mavsdk.Mavsdk(cfg)
    try:
        if sdk.add_any_connection(url) != mavsdk.ConnectionResult.SUCCESS:
            print(f"cannot open {url}", file=sys.stderr)
            return 1
        system = sdk.first_autopilot(10.0)
        if system is None:
            print(f"no autopilot at {url}", file=sys.stderr)
            return 1
        mission = MissionRaw(system)
        mission.upload_mission(mission.import_qgroundcontrol_mission(plan).mission_items)
        mission.destroy()
    finally:
        sdk.destroy()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
