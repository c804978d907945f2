"""The emulated camera and gimbal: mission payload items, and what the vehicle reports about them.

Pure state driven by mission execution (:func:`mavsurv.emulator.execution.mission_target`):

* DO_SET_ROI_LOCATION (195) stores the region of interest; while one is set the
  reported heading (GLOBAL_POSITION_INT.hdg, ATTITUDE.yaw) faces it and the
  gimbal pitch looks down at it, as ArduPilot's and PX4's vehicle-yaw ROI modes
  do (ArduCopter ``mode_auto.cpp`` ``do_roi``, PX4 ``navigator/mission_block.cpp``
  ROI handling, inferred).  DO_SET_ROI_NONE (197) clears it.
* IMAGE_START_CAPTURE (2000, p3 images, 0 = until stopped: one here) and
  DO_DIGICAM_CONTROL (203) with p5 shoot = 1 take a photo: the capture counter
  goes up and a CAMERA_IMAGE_CAPTURED message (common.xml) carries where it was
  taken.  ArduPilot's own camera library sends that message from the autopilot
  component, so the emulator does too.
* VIDEO_START_CAPTURE / VIDEO_STOP_CAPTURE (2500/2501) switch recording.
* DO_GIMBAL_MANAGER_PITCHYAW (1000) p1 pitch and DO_MOUNT_CONTROL (205) p1 pitch
  set the gimbal pitch (degrees, negative = down) used when no ROI is set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mavsurv.mission.items import MavCmd, MissionItem

_PHOTO_ONE = (MavCmd.IMAGE_START_CAPTURE, MavCmd.DO_DIGICAM_CONTROL)


@dataclass(frozen=True, slots=True)
class Captured:
    """A photo was taken: its 1-based index, the mission item that took it, and where."""

    index: int
    seq: int
    e_m: float
    n_m: float
    u_m: float


@dataclass(slots=True)
class Payload:
    """Camera and gimbal state.

    Attributes:
        roi: region of interest (east, north, up) in metres from home, or None.
        photos: photos taken since boot.
        recording: video running.
        gimbal_pitch_deg: commanded pitch when no ROI is set (0 = level, negative = down).
        events: captures to report (drained by the socket layer).
    """

    roi: tuple[float, float, float] | None = None
    photos: int = 0
    recording: bool = False
    gimbal_pitch_deg: float = 0.0
    events: list[Captured] = field(default_factory=list)

    def run(self, it: MissionItem, roi_enu: tuple[float, float, float] | None,
            here: tuple[float, float, float]) -> bool:
        """Execute a payload item (``roi_enu``: the item's location; ``here``: the vehicle); False if not one."""
        cmd = it.command
        if cmd == MavCmd.DO_SET_ROI_LOCATION:
            self.roi = roi_enu
        elif cmd == MavCmd.DO_SET_ROI_NONE:
            self.roi = None
        elif cmd == MavCmd.IMAGE_START_CAPTURE:
            # p3 = total images; 1 is one shot.  Interval capture (p3 != 1) is not emulated: one shot too.
            self._shoot(it.seq, here)
        elif cmd == MavCmd.DO_DIGICAM_CONTROL:
            if it.x == 1:  # p5 "shoot" (ArduPilot: AP_Camera control(), any non-zero shoot value)
                self._shoot(it.seq, here)
        elif cmd == MavCmd.VIDEO_START_CAPTURE:
            self.recording = True
        elif cmd == MavCmd.VIDEO_STOP_CAPTURE:
            self.recording = False
        elif cmd in (MavCmd.DO_GIMBAL_MANAGER_PITCHYAW, MavCmd.DO_MOUNT_CONTROL):
            if math.isfinite(it.param1):
                self.gimbal_pitch_deg = max(-90.0, min(90.0, it.param1))
        else:
            return False
        return True

    def _shoot(self, seq: int, here: tuple[float, float, float]) -> None:
        self.photos += 1
        self.events.append(Captured(self.photos, seq, *here))

    def heading_rad(self, here: tuple[float, float, float]) -> float | None:
        """Yaw (radians from north, clockwise) facing the ROI, or None without one (or on top of it)."""
        if self.roi is None:
            return None
        de, dn = self.roi[0] - here[0], self.roi[1] - here[1]
        if math.hypot(de, dn) < 0.5:
            return None
        return math.atan2(de, dn)

    def pitch_deg(self, here: tuple[float, float, float]) -> float:
        """Gimbal pitch: down at the ROI when one is set, else the commanded pitch."""
        if self.roi is None:
            return self.gimbal_pitch_deg
        de, dn, du = self.roi[0] - here[0], self.roi[1] - here[1], self.roi[2] - here[2]
        return math.degrees(math.atan2(du, math.hypot(de, dn)))
