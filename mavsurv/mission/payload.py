"""Surveillance payload items: point the camera at each target, take photos, record video, set the gimbal.

Pure: builds :class:`~mavsurv.mission.items.MissionItem` records; the builder
places them around the waypoints (see :func:`mavsurv.mission.builder.build_mission`).

Camera modes (``MissionOptions.camera``):

* ``none``: no payload item.
* ``roi``: DO_SET_ROI_LOCATION (195) on the target just before its waypoint (the
  vehicle and gimbal turn to it while approaching), DO_SET_ROI_NONE (197) after it.
* ``photo``: ``roi`` plus one photo on arrival: IMAGE_START_CAPTURE (2000, one
  image) on PX4, DO_DIGICAM_CONTROL (203, shoot) on ArduPilot.
* ``video``: ``roi`` plus VIDEO_START_CAPTURE (2500) after the take-off and
  VIDEO_STOP_CAPTURE (2501) before the landing.

Parameter meanings are MAVLink's ``common.xml`` (facts file §1.7/§1.6a); the
DO items use frame MISSION (2), the ROI location the mission's altitude frame.
"""

from __future__ import annotations

import math
from typing import Literal

from mavsurv.mission.items import MavCmd, MavFrame, MissionItem

Camera = Literal["none", "roi", "photo", "video"]
CAMERAS: tuple[str, ...] = ("none", "roi", "photo", "video")
GimbalCommand = Literal["manager", "mount"]
GIMBAL_COMMANDS: tuple[str, ...] = ("manager", "mount")

#: MAV_MOUNT_MODE_MAVLINK_TARGETING: DO_MOUNT_CONTROL angles come from MAVLink.
MOUNT_MODE_MAVLINK_TARGETING = 2
#: DO_DIGICAM_CONTROL param5 value that triggers one shot.
DIGICAM_SHOOT = 1

#: Commands that carry payload actions (for exports and the emulator).
PAYLOAD_COMMANDS = frozenset(
    {
        MavCmd.DO_SET_ROI_LOCATION, MavCmd.DO_SET_ROI_NONE, MavCmd.IMAGE_START_CAPTURE,
        MavCmd.DO_DIGICAM_CONTROL, MavCmd.VIDEO_START_CAPTURE, MavCmd.VIDEO_STOP_CAPTURE,
        MavCmd.DO_GIMBAL_MANAGER_PITCHYAW, MavCmd.DO_MOUNT_CONTROL,
    }
)
#: Commands that take a photo.
PHOTO_COMMANDS = frozenset({MavCmd.IMAGE_START_CAPTURE, MavCmd.DO_DIGICAM_CONTROL})


def _do(command: int, **kw: float | int) -> MissionItem:
    return MissionItem(seq=0, frame=MavFrame.MISSION, command=command, **kw)  # type: ignore[arg-type]


def roi_location(x: int, y: int, z: float, frame: int = MavFrame.GLOBAL_RELATIVE_ALT_INT) -> MissionItem:
    """DO_SET_ROI_LOCATION at (x, y) degE7, altitude ``z`` in ``frame``; param1 0 = every gimbal."""
    return MissionItem(seq=0, frame=frame, command=MavCmd.DO_SET_ROI_LOCATION, x=x, y=y, z=z)


def roi_none() -> MissionItem:
    """DO_SET_ROI_NONE: back to the autopilot's own heading and gimbal control."""
    return _do(MavCmd.DO_SET_ROI_NONE)


def photo(autopilot: str, sequence: int) -> MissionItem:
    """One photo: IMAGE_START_CAPTURE (p3 one image, p4 the capture sequence number) or, on ArduPilot,
    DO_DIGICAM_CONTROL with p5 (``x``) = shoot and p6 (``y``) = a command identity.
    """
    if autopilot == "ardupilot":
        return _do(MavCmd.DO_DIGICAM_CONTROL, x=DIGICAM_SHOOT, y=sequence)
    return _do(MavCmd.IMAGE_START_CAPTURE, param3=1.0, param4=float(sequence))


def video_start() -> MissionItem:
    """VIDEO_START_CAPTURE of every stream (p1 0), no status messages (p2 0)."""
    return _do(MavCmd.VIDEO_START_CAPTURE)


def video_stop() -> MissionItem:
    """VIDEO_STOP_CAPTURE of every stream."""
    return _do(MavCmd.VIDEO_STOP_CAPTURE)


def gimbal_pitch(pitch_deg: float, command: str = "manager", autopilot: str = "px4") -> MissionItem:
    """Point the gimbal ``pitch_deg`` (negative = down), yaw straight ahead.

    ``manager``: DO_GIMBAL_MANAGER_PITCHYAW (1000), flags 0 (yaw follows the
    vehicle), gimbal id 0 (primary); rates NaN ("use the default", common.xml) on
    PX4, 0 on ArduPilot, which refuses NaN in any param of this command
    (``AP_Mission::sanity_check_params``; with the angles given it does not use the rates).  ``mount``:
    DO_MOUNT_CONTROL (205, for ArduPilot before the gimbal manager), p1 pitch,
    p2 roll 0, p3 yaw 0, p7 MAV_MOUNT_MODE_MAVLINK_TARGETING.
    """
    if not (math.isfinite(pitch_deg) and -90.0 <= pitch_deg <= 90.0):
        raise ValueError(f"gimbal pitch {pitch_deg} not understood (-90 .. 90 degrees).")
    if command == "mount":
        return _do(MavCmd.DO_MOUNT_CONTROL, param1=pitch_deg, z=float(MOUNT_MODE_MAVLINK_TARGETING))
    if command != "manager":
        raise ValueError(f"gimbal command {command!r} not understood (manager or mount).")
    rate = 0.0 if autopilot == "ardupilot" else math.nan
    return _do(MavCmd.DO_GIMBAL_MANAGER_PITCHYAW, param1=pitch_deg, param2=0.0, param3=rate, param4=rate)
