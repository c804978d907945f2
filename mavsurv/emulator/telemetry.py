"""Telemetry messages built from the navigator's state (pymavlink message objects).

The stream scheduler lives here too.  Message rates are given in SIMULATED
time (a 5 Hz position stream is 5 messages per simulated second).

* Position-bearing streams (:data:`POSITION_STREAMS`) are sampled in simulated
  time: the emulator sends one after the physics step that reaches each
  sample instant, so a client sees the same track at every speed-up.  They
  are never thinned; instead their real-time ceiling
  (:data:`POSITION_MAX_REAL_HZ`) bounds the speed-up (:meth:`Telemetry.max_speedup`)
  and the emulator slows its simulated clock to it.
* The other streams (status, attitude, mode) are scheduled in real time and
  capped there, so at 1000x a client is not flooded with 1000 SYS_STATUS a second.
* HEARTBEAT goes out once per REAL second whatever the speed-up, because
  clients time the link out on it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from mavsurv.emulator.battery import Battery
from mavsurv.emulator.commands import (
    MSG_ATTITUDE,
    MSG_AUTOPILOT_VERSION,
    MSG_BATTERY_STATUS,
    MSG_EXTENDED_SYS_STATE,
    MSG_GLOBAL_POSITION_INT,
    MSG_GPS_RAW_INT,
    MSG_HEARTBEAT,
    MSG_HOME_POSITION,
    MSG_MISSION_CURRENT,
    MSG_SYS_STATUS,
)
from mavsurv.emulator.modes import Behaviour, custom_mode_of
from mavsurv.emulator.navigator import Navigator
from mavsurv.emulator.payload import Captured
from mavsurv.mission.items import deg_to_e7
from mavsurv.wire.dialect import mavlink

#: Default stream rates in Hz of simulated time.
DEFAULT_RATES_HZ = {
    MSG_SYS_STATUS: 1.0,
    MSG_GPS_RAW_INT: 1.0,
    MSG_GLOBAL_POSITION_INT: 5.0,
    MSG_ATTITUDE: 2.0,
    MSG_EXTENDED_SYS_STATE: 1.0,
    MSG_MISSION_CURRENT: 1.0,
    MSG_HOME_POSITION: 0.5,
}
#: Streams that carry the position: sampled in simulated time, never thinned.
POSITION_STREAMS = frozenset({MSG_GLOBAL_POSITION_INT})
#: Real-time ceiling of one position stream in Hz: what a Python client (and the emulator
#: sharing its process, as in ``mavsurv fly``) digests without starving the mission
#: protocol.  5 Hz simulated then allows 200x;
#: beyond it the simulated clock is slowed (see :meth:`Telemetry.max_speedup`).
POSITION_MAX_REAL_HZ = 1000.0
#: Real-time caps in Hz of the other streams.
MAX_REAL_HZ = {MSG_ATTITUDE: 10.0}
DEFAULT_MAX_REAL_HZ = 10.0
HEARTBEAT_REAL_S = 1.0
#: BATTERY_STATUS rate with a battery: PX4 ``mavlink_main.cpp`` ``configure_streams`` (normal mode)
#: streams it at 0.5 Hz; ArduPilot sends it in its EXTRA3 stream (``GCS_Mavlink.cpp STREAM_EXTRA3_msgs``).
BATTERY_STATUS_HZ = 0.5

# MAV_PROTOCOL_CAPABILITY bits (common.xml).
_CAPS = (
    1 | 2 | 4 | 8 | 8192 | 16384 | 32768
)  # MISSION_FLOAT, PARAM_FLOAT, MISSION_INT, COMMAND_INT, MAVLINK2, FENCE, RALLY
_CAP_PARAM_BYTEWISE = 16
_CAP_PARAM_C_CAST = 131072
#: Sensors reported present, enabled and healthy: gyro, accel, mag, baro, GPS, motors.
_SENSORS = 1 | 2 | 4 | 8 | 32 | 0x8000
#: MAV_SYS_STATUS_PREARM_CHECK: healthy when the vehicle would arm (measured on PX4 SITL, facts §1.6b;
#: ArduPilot sending it too is assumed, not measured).
_PREARM_CHECK = 0x10000000


@dataclass(slots=True)
class Stream:
    """One periodic message: its simulated-time rate and its next due time.

    Position streams use ``next_sim_s`` (simulated time), the others
    ``next_real_s`` (real time, capped).
    """

    msg_id: int
    rate_hz: float
    next_real_s: float = 0.0
    next_sim_s: float = 0.0

    @property
    def in_sim_time(self) -> bool:
        """Whether this stream is sampled in simulated time (a position stream)."""
        return self.msg_id in POSITION_STREAMS

    def real_interval_s(self, speedup: float) -> float:
        """Real seconds between two messages at this speed-up (inf when off)."""
        if self.rate_hz <= 0:
            return math.inf
        cap = MAX_REAL_HZ.get(self.msg_id, DEFAULT_MAX_REAL_HZ)
        return max(1.0 / (self.rate_hz * speedup), 1.0 / cap)


class Telemetry:
    """Builds telemetry messages for one vehicle.

    Args:
        nav: the navigator whose state is reported.
        speedup: the effective simulated seconds per real second (for the real-time caps);
            the emulator keeps it up to date.
    """

    def __init__(self, nav: Navigator, speedup: float) -> None:
        self.nav = nav
        self.speedup = speedup
        #: Whether the pre-arm checks pass (set by the emulator from its readiness).
        self.prearm_ok: Callable[[], bool] = lambda: True
        self.streams = {mid: Stream(mid, hz) for mid, hz in DEFAULT_RATES_HZ.items()}
        self.next_heartbeat_s = 0.0
        self.mav_type = mavlink.MAV_TYPE_QUADROTOR  #: HEARTBEAT.type (the emulator's airframe)
        self.battery: Battery | None = None

    def set_battery(self, battery: Battery | None) -> None:
        """Report this battery (SYS_STATUS, and a BATTERY_STATUS stream); None: a full one, no BATTERY_STATUS."""
        self.battery = battery
        if battery is not None:
            self.streams.setdefault(MSG_BATTERY_STATUS, Stream(MSG_BATTERY_STATUS, BATTERY_STATUS_HZ))

    def set_interval(self, msg_id: int, interval_us: float) -> None:
        """SET_MESSAGE_INTERVAL: µs of simulated time; -1 stops, 0 restores the default."""
        if msg_id == MSG_HEARTBEAT:
            return  # always 1 Hz real time
        if interval_us == 0:
            hz = DEFAULT_RATES_HZ.get(msg_id, 0.0)
        elif interval_us < 0:
            hz = 0.0
        else:
            hz = 1e6 / interval_us
        st = self.streams.setdefault(msg_id, Stream(msg_id, hz))
        st.rate_hz = hz
        st.next_real_s = 0.0
        st.next_sim_s = 0.0

    def max_speedup(self) -> float:
        """The largest speed-up at which every position stream fits its real-time ceiling (inf if none runs)."""
        rates = [st.rate_hz for st in self.streams.values() if st.in_sim_time and st.rate_hz > 0]
        return POSITION_MAX_REAL_HZ / max(rates) if rates else math.inf

    def position_real_hz(self) -> float:
        """Position messages per real second at the current speed-up (all position streams)."""
        return sum(st.rate_hz for st in self.streams.values() if st.in_sim_time and st.rate_hz > 0) * self.speedup

    def due(self, now_s: float) -> list[int]:
        """Real-time-scheduled message ids due at real time ``now_s`` (and reschedule them)."""
        out: list[int] = []
        if now_s >= self.next_heartbeat_s:
            out.append(MSG_HEARTBEAT)
            self.next_heartbeat_s = now_s + HEARTBEAT_REAL_S
        for st in self.streams.values():
            if not st.in_sim_time and now_s >= st.next_real_s and st.rate_hz > 0:
                out.append(st.msg_id)
                st.next_real_s = now_s + st.real_interval_s(self.speedup)
        return out

    def due_sim(self, sim_s: float) -> list[int]:
        """Position stream ids whose sample instant ``sim_s`` (simulated time) has reached (and reschedule them)."""
        out: list[int] = []
        for st in self.streams.values():
            # (the epsilon absorbs float rounding of the step grid, not a whole step)
            if st.in_sim_time and st.rate_hz > 0 and sim_s + 1e-9 >= st.next_sim_s:
                out.append(st.msg_id)
                # The next instant on the grid of whole intervals since boot: the same
                # instants whatever the speed-up or when a client set the rate.
                interval = 1.0 / st.rate_hz
                st.next_sim_s = (math.floor(sim_s / interval + 1e-9) + 1) * interval
        return out

    def next_due_s(self) -> float:
        """Real time of the next real-time-scheduled message."""
        times = [st.next_real_s for st in self.streams.values() if st.rate_hz > 0 and not st.in_sim_time]
        return min([self.next_heartbeat_s, *times])

    def next_position_real_s(self, clock_real_s: float, clock_sim_s: float, dt_s: float, steps: int) -> float:
        """Real time at which the physics step reaching the next position sample is due (inf if none).

        The simulated clock reads ``clock_sim_s`` at real ``clock_real_s`` and runs at :attr:`speedup`;
        ``steps`` steps of ``dt_s`` are done (a sample is taken after a step, so the next step at the earliest).
        """
        sim_s = min((st.next_sim_s for st in self.streams.values() if st.in_sim_time and st.rate_hz > 0),
                    default=math.inf)
        if not math.isfinite(sim_s):
            return math.inf
        step_s = max(math.ceil(sim_s / dt_s - 1e-9), steps + 1) * dt_s
        # (+ 0.1 ms: woken a hair early, the loop would find the step not yet due and spin until it is)
        return clock_real_s + (step_s - clock_sim_s) / self.speedup + 1e-4

    # ------------------------------------------------------------ builders
    def build(self, msg_id: int) -> mavlink.MAVLink_message | None:
        """The message for ``msg_id`` from the current state, or None if not sendable."""
        builder = _BUILDERS.get(msg_id)
        return builder(self) if builder else None

    @property
    def time_boot_ms(self) -> int:
        """Simulated time since boot in ms (uint32 wraps)."""
        return int(self.nav.sim_time_s * 1000.0) % (2**32)

    def heartbeat(self) -> mavlink.MAVLink_message:
        """HEARTBEAT: the airframe (a quadrotor unless set), PX4 or ArduPilot, custom mode and armed bit."""
        nav = self.nav
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if nav.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        b = nav.behaviour
        if b is not Behaviour.HOLD or nav.flavour == "px4":
            base |= mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if b in (Behaviour.MISSION, Behaviour.RTL, Behaviour.LAND, Behaviour.TAKEOFF):
            base |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
        status = mavlink.MAV_STATE_ACTIVE if nav.armed else mavlink.MAV_STATE_STANDBY
        autopilot = mavlink.MAV_AUTOPILOT_PX4 if nav.flavour == "px4" else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        return mavlink.MAVLink_heartbeat_message(
            type=self.mav_type,
            autopilot=autopilot,
            base_mode=base,
            custom_mode=custom_mode_of(nav.flavour, nav.mode),
            system_status=status,
            mavlink_version=3,
        )

    def sys_status(self) -> mavlink.MAVLink_message:
        """SYS_STATUS with healthy sensors and the battery (full without one: 12.6 V, 100 %, current unknown)."""
        bat = self.battery
        return mavlink.MAVLink_sys_status_message(
            onboard_control_sensors_present=_SENSORS | _PREARM_CHECK,
            onboard_control_sensors_enabled=_SENSORS | _PREARM_CHECK,
            onboard_control_sensors_health=_SENSORS | (_PREARM_CHECK if self.prearm_ok() else 0),
            load=100,
            voltage_battery=12600 if bat is None else round(bat.voltage_v * 1000.0),
            current_battery=-1 if bat is None else round(bat.current_a * 100.0),
            battery_remaining=100 if bat is None else bat.remaining_pct,
            drop_rate_comm=0,
            errors_comm=0,
            errors_count1=0,
            errors_count2=0,
            errors_count3=0,
            errors_count4=0,
        )

    def battery_status(self) -> mavlink.MAVLink_message | None:
        """BATTERY_STATUS of the battery (None without one), the fields PX4's and ArduPilot's senders fill.

        PX4 ``mavlink/streams/BATTERY_STATUS.hpp`` and ArduPilot ``GCS_Common.cpp send_battery_status()``:
        cell voltages in mV (unused cells UINT16_MAX), current in cA, mAh consumed, remaining %,
        time_remaining s, charge_state; temperature unknown (INT16_MAX), energy unknown (-1).
        """
        bat = self.battery
        if bat is None:
            return None
        cells = [round(bat.cell_v * 1000.0)] * bat.spec.cells + [65535] * (10 - bat.spec.cells)
        return mavlink.MAVLink_battery_status_message(
            id=0, battery_function=mavlink.MAV_BATTERY_FUNCTION_ALL, type=mavlink.MAV_BATTERY_TYPE_LIPO,
            temperature=32767, voltages=cells[:10], current_battery=round(bat.current_a * 100.0),
            current_consumed=round(bat.used_mah), energy_consumed=-1, battery_remaining=bat.remaining_pct,
            time_remaining=round(bat.time_remaining_s), charge_state=bat.charge_state,
            voltages_ext=[0, 0, 0, 0], mode=0, fault_bitmask=0,
        )

    def global_position_int(self) -> mavlink.MAVLink_message:
        """GLOBAL_POSITION_INT, time_boot_ms in SIMULATED time."""
        nav = self.nav
        body = nav.body
        lat, lon = nav.geo.to_latlon(body.e_m, body.n_m)
        roi_yaw = nav.payload.heading_rad((body.e_m, body.n_m, body.u_m))
        hdg = _heading_cdeg(body.ve_m_s, body.vn_m_s) if roi_yaw is None else _cdeg(roi_yaw)
        return mavlink.MAVLink_global_position_int_message(
            time_boot_ms=self.time_boot_ms,
            lat=deg_to_e7(lat),
            lon=deg_to_e7(lon),
            alt=round((nav.geo.alt_m + body.u_m) * 1000.0),
            relative_alt=round(body.u_m * 1000.0),
            vx=round(body.vn_m_s * 100.0),
            vy=round(body.ve_m_s * 100.0),
            vz=round(-body.vu_m_s * 100.0),
            hdg=hdg,
        )

    def attitude(self) -> mavlink.MAVLink_message:
        """ATTITUDE: level, yaw facing the camera's ROI if one is set, else along the velocity."""
        b = self.nav.body
        yaw = self.nav.payload.heading_rad((b.e_m, b.n_m, b.u_m))
        if yaw is None:
            yaw = math.atan2(b.ve_m_s, b.vn_m_s) if b.ground_speed_m_s > 0.1 else 0.0
        return mavlink.MAVLink_attitude_message(
            time_boot_ms=self.time_boot_ms, roll=0.0, pitch=0.0, yaw=yaw, rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0
        )

    def gps_raw_int(self) -> mavlink.MAVLink_message:
        """GPS_RAW_INT: a 3D fix (type 3) with 12 satellites at the vehicle's position."""
        nav = self.nav
        b = nav.body
        lat, lon = nav.geo.to_latlon(b.e_m, b.n_m)
        return mavlink.MAVLink_gps_raw_int_message(
            time_usec=int(nav.sim_time_s * 1e6), fix_type=3, lat=deg_to_e7(lat), lon=deg_to_e7(lon),
            alt=round((nav.geo.alt_m + b.u_m) * 1000.0), eph=80, epv=120,
            vel=round(b.ground_speed_m_s * 100.0), cog=_heading_cdeg(b.ve_m_s, b.vn_m_s), satellites_visible=12,
        )

    def camera_image_captured(self, cap: Captured) -> mavlink.MAVLink_message:
        """CAMERA_IMAGE_CAPTURED for one photo: where (AMSL and relative), its index, success."""
        nav = self.nav
        lat, lon = nav.geo.to_latlon(cap.e_m, cap.n_m)
        return mavlink.MAVLink_camera_image_captured_message(
            time_boot_ms=self.time_boot_ms, time_utc=0, camera_id=0, lat=deg_to_e7(lat), lon=deg_to_e7(lon),
            alt=round((nav.geo.alt_m + cap.u_m) * 1000.0), relative_alt=round(cap.u_m * 1000.0),
            q=[1.0, 0.0, 0.0, 0.0], image_index=cap.index, capture_result=1, file_url=b"",
        )

    def extended_sys_state(self) -> mavlink.MAVLink_message:
        """EXTENDED_SYS_STATE: the landed state."""
        return mavlink.MAVLink_extended_sys_state_message(vtol_state=0, landed_state=self.nav.landed_state)

    def mission_current(self) -> mavlink.MAVLink_message:
        """MISSION_CURRENT: seq, total (ArduPilot's home excluded; 65535 = no mission), state, mode."""
        nav = self.nav
        total = nav.mission_total
        return mavlink.MAVLink_mission_current_message(
            seq=nav.current_seq,
            total=total if total else 65535,
            mission_state=nav.mission_state,
            mission_mode=1 if nav.behaviour is Behaviour.MISSION else 2,
        )

    def home_position(self) -> mavlink.MAVLink_message:
        """HOME_POSITION at the ENU origin."""
        g = self.nav.geo
        return mavlink.MAVLink_home_position_message(
            latitude=deg_to_e7(g.lat_deg),
            longitude=deg_to_e7(g.lon_deg),
            altitude=round(g.alt_m * 1000.0),
            x=0.0,
            y=0.0,
            z=0.0,
            q=[1.0, 0.0, 0.0, 0.0],
            approach_x=0.0,
            approach_y=0.0,
            approach_z=0.0,
            time_usec=int(self.nav.sim_time_s * 1e6),
        )

    def autopilot_version(self) -> mavlink.MAVLink_message:
        """AUTOPILOT_VERSION with the capabilities the emulator really has."""
        px4 = self.nav.flavour == "px4"
        caps = _CAPS | (_CAP_PARAM_BYTEWISE if px4 else _CAP_PARAM_C_CAST)
        version = (1 << 24) | (14 << 16) | (0 << 8) | 255 if px4 else (4 << 24) | (5 << 16) | (0 << 8) | 255
        return mavlink.MAVLink_autopilot_version_message(
            capabilities=caps,
            flight_sw_version=version,
            middleware_sw_version=0,
            os_sw_version=0,
            board_version=0,
            flight_custom_version=[0] * 8,
            middleware_custom_version=[0] * 8,
            os_custom_version=[0] * 8,
            vendor_id=0,
            product_id=0,
            uid=0x6D617673,  # "mavs"
            uid2=[0] * 18,
        )


def _cdeg(yaw_rad: float) -> int:
    return round(math.degrees(yaw_rad) % 360.0 * 100.0) % 36000


def _heading_cdeg(ve: float, vn: float) -> int:
    if math.hypot(ve, vn) < 0.1:
        return 65535  # unknown
    return round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0) % 36000


_BUILDERS = {
    MSG_HEARTBEAT: Telemetry.heartbeat,
    MSG_SYS_STATUS: Telemetry.sys_status,
    MSG_GPS_RAW_INT: Telemetry.gps_raw_int,
    MSG_GLOBAL_POSITION_INT: Telemetry.global_position_int,
    MSG_ATTITUDE: Telemetry.attitude,
    MSG_EXTENDED_SYS_STATE: Telemetry.extended_sys_state,
    MSG_MISSION_CURRENT: Telemetry.mission_current,
    MSG_HOME_POSITION: Telemetry.home_position,
    MSG_AUTOPILOT_VERSION: Telemetry.autopilot_version,
    MSG_BATTERY_STATUS: Telemetry.battery_status,
}
