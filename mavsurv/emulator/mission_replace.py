"""Which item a vehicle flies on from when its mission is replaced *in flight* (``upload`` during a mission).

Taken from the autopilots' source, not measured:

* **PX4** — an upload ends in ``MavlinkMissionManager::handle_mission_item_both``
  (``src/modules/mavlink/mavlink_mission.cpp``), which publishes the new mission
  with ``current_seq`` = the seq of the uploaded item flagged ``current = 1``, or
  -1 when none was (``_transfer_current_seq``, reset to -1 by
  ``handle_mission_count``).  ``MissionBase::updateMavlinkMission``
  (``src/modules/navigator/mission_base.cpp``) keeps the *old* index, constrained
  to the new mission, for -1; ``MissionBase::onMissionUpdate`` then, while the
  mission is active, resets the setpoint triplets and sets the mission items
  from that index: the vehicle flies on, it neither lands nor goes back to item 0.
* **ArduPilot** — the upload writes each item to storage
  (``MissionItemProtocol_Waypoints::append_item`` / ``replace_item`` ->
  ``AP_Mission::add_cmd`` / ``replace_cmd``, ``libraries/AP_Mission/AP_Mission.cpp``:
  "replacing the current active command will have no effect until the command is
  restarted"); the running nav command keeps its index.  The emulator flies the
  *new* item at that index at once (ArduPilot would finish the in-memory command
  first); ``upload --start-at nearest`` sends MISSION_SET_CURRENT right after the
  upload, which restarts the command anyway (``AP_Mission::set_current_cmd``), so
  the difference lasts one round trip.

On the ground, or outside a mission mode, a new mission starts from its first
item as before (PX4 ``MissionBase::on_activation`` -> ``checkMissionRestart``).
"""

from __future__ import annotations

from collections.abc import Sequence

from mavsurv.mission.items import MissionItem


def current_after_replace(flavour: str, items: Sequence[MissionItem], old_seq: int) -> int:
    """The current item after a mission replaced in flight (see the module text); ``items`` is not empty."""
    if flavour == "px4":
        flagged = [it.seq for it in items if it.current == 1]
        if flagged:
            return flagged[0]
    seq = min(max(old_seq, 0), len(items) - 1)
    if flavour == "ardupilot" and seq == 0 and len(items) > 1:
        seq = 1  # ArduPilot never flies the home slot
    return seq
