"""Point-mass flight dynamics in a local East-North-Up frame (metres), plus the geodesy around it.

Pure and deterministic: :func:`step` maps a :class:`Body` and a target to the
next :class:`Body` after ``dt_s`` seconds.  Horizontal and vertical motion are
limited separately (speed, acceleration, climb and descent rate), which is how
multicopter position controllers behave at the level a mission test needs.
The controller brakes along a ``sqrt(v_end^2 + 2 a d)`` profile: it stops on the
target (``v_end`` = 0) instead of overshooting it, or passes it at ``v_end`` when
the mission flies through the waypoint (the corner speed of
:func:`~mavsurv.emulator.execution.corner_speed_m_s`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymap3d


@dataclass(frozen=True, slots=True, kw_only=True)
class Limits:
    """Kinematic limits of the vehicle.

    Args:
        max_speed_m_s: horizontal speed ceiling (commanded speeds are clipped to it).
        accel_m_s2: horizontal acceleration and braking limit.
        climb_m_s: maximum climb rate.
        descend_m_s: maximum descent rate (positive number).
        vert_accel_m_s2: vertical acceleration limit.
    """

    max_speed_m_s: float = 20.0
    accel_m_s2: float = 3.0
    climb_m_s: float = 3.0
    descend_m_s: float = 1.5
    vert_accel_m_s2: float = 2.0

    def __post_init__(self) -> None:
        for name in ("max_speed_m_s", "accel_m_s2", "climb_m_s", "descend_m_s", "vert_accel_m_s2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v} not understood.")


@dataclass(frozen=True, slots=True, kw_only=True)
class Body:
    """Position (m, ENU from home) and velocity (m/s) of the point mass."""

    e_m: float = 0.0
    n_m: float = 0.0
    u_m: float = 0.0
    ve_m_s: float = 0.0
    vn_m_s: float = 0.0
    vu_m_s: float = 0.0

    @property
    def ground_speed_m_s(self) -> float:
        """Horizontal speed."""
        return math.hypot(self.ve_m_s, self.vn_m_s)

    def horizontal_distance_m(self, e_m: float, n_m: float) -> float:
        """Horizontal distance to a point."""
        return math.hypot(e_m - self.e_m, n_m - self.n_m)


def _approach(v: float, v_des: float, dv_max: float) -> float:
    """Move ``v`` toward ``v_des`` by at most ``dv_max``."""
    dv = v_des - v
    if dv > dv_max:
        return v + dv_max
    if dv < -dv_max:
        return v - dv_max
    return v_des


def _approach_h(ve: float, vn: float, ve_des: float, vn_des: float, dv_max: float) -> tuple[float, float]:
    """Move the horizontal velocity toward the wanted one by at most ``dv_max`` along the wanted
    direction and ``dv_max`` across it.

    In that frame, not east/north: per-axis limits in a fixed frame would bend the acceleration
    toward a diagonal whenever both axes saturate, pushing the vehicle off its leg in a turn.
    """
    sp = math.hypot(ve_des, vn_des)
    if sp > 1e-9:
        ux, uy = ve_des / sp, vn_des / sp
    else:
        s = math.hypot(ve, vn)
        if s < 1e-12:
            return ve_des, vn_des
        ux, uy = ve / s, vn / s
    de, dn = ve_des - ve, vn_des - vn
    along = _approach(0.0, de * ux + dn * uy, dv_max)
    across = _approach(0.0, -de * uy + dn * ux, dv_max)
    return ve + along * ux - across * uy, vn + along * uy + across * ux


def step(
    body: Body,
    target: tuple[float, float, float] | None,
    speed_m_s: float,
    dt_s: float,
    limits: Limits,
    *,
    ground_u_m: float = 0.0,
    pass_m_s: float = 0.0,
    pass_at_m: float = 0.0,
) -> Body:
    """Advance the point mass by ``dt_s`` toward ``target`` (e, n, u in metres), or brake if None.

    Args:
        body: the current state.
        target: where to go, ENU metres from home; None brakes to a hover.
        speed_m_s: wanted horizontal cruise speed (clipped to ``limits.max_speed_m_s``).
        dt_s: step length in seconds (> 0).
        limits: kinematic limits.
        ground_u_m: the ground height; the body never goes below it.
        pass_m_s: horizontal speed wanted ``pass_at_m`` before the target (0 = stop on it; > 0 =
            fly through it: the caller switches to the next target there or inside the acceptance radius).
        pass_at_m: where ``pass_m_s`` applies, metres before the target.

    Returns:
        The state after the step.
    """
    speed = min(max(speed_m_s, 0.1), limits.max_speed_m_s)
    dv_h = limits.accel_m_s2 * dt_s
    dv_v = limits.vert_accel_m_s2 * dt_s
    if target is None:
        de = dn = du = 0.0
        ve_des = vn_des = vu_des = 0.0
    else:
        de, dn, du = target[0] - body.e_m, target[1] - body.n_m, target[2] - body.u_m
        dist_h = math.hypot(de, dn)
        if dist_h > 1e-9:
            if pass_m_s > 0:
                # Fly-through: never faster than what still slows to the corner speed at the target.
                ahead_m = max(0.0, dist_h - pass_at_m)
                v_mag = min(speed, math.sqrt(pass_m_s * pass_m_s + 2.0 * limits.accel_m_s2 * ahead_m))
            else:
                # Braking profile: never faster than what still lets us stop at the target,
                # nor faster than what reaches it within this step (no overshoot).
                v_mag = min(speed, math.sqrt(2.0 * limits.accel_m_s2 * dist_h), dist_h / dt_s)
            ve_des, vn_des = v_mag * de / dist_h, v_mag * dn / dist_h
        else:
            ve_des = vn_des = 0.0
        if du >= 0:
            vu_des = min(limits.climb_m_s, math.sqrt(2.0 * limits.vert_accel_m_s2 * du), du / dt_s)
        else:
            vu_des = -min(limits.descend_m_s, math.sqrt(-2.0 * limits.vert_accel_m_s2 * du), -du / dt_s)
    ve, vn = _approach_h(body.ve_m_s, body.vn_m_s, ve_des, vn_des, dv_h)
    vu = _approach(body.vu_m_s, vu_des, dv_v)
    e = body.e_m + ve * dt_s
    n = body.n_m + vn * dt_s
    u = body.u_m + vu * dt_s
    if target is not None:
        # Snap when the remaining error is below what one step at cruise would be
        # noise-level; avoids endless micro-approach with float rounding.
        if abs(target[0] - e) < 1e-6 and abs(target[1] - n) < 1e-6:
            e, n = target[0], target[1]
        if abs(target[2] - u) < 1e-6:
            u = target[2]
    if u <= ground_u_m:
        u = ground_u_m
        vu = max(vu, 0.0)
        if target is None and vu == 0.0:
            # Parked on the ground: no sliding.  (With a target it may skim along at 0 m.)
            ve = vn = 0.0
            e, n = body.e_m, body.n_m
    return Body(e_m=e, n_m=n, u_m=u, ve_m_s=ve, vn_m_s=vn, vu_m_s=vu)


@dataclass(frozen=True, slots=True, kw_only=True)
class Geo:
    """The local tangent plane at home: ENU metres <-> WGS-84 (pymap3d).

    Args:
        lat_deg: home latitude.
        lon_deg: home longitude.
        alt_m: home altitude AMSL (the ground is flat at this height).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90 <= self.lat_deg <= 90):
            raise ValueError(f"home latitude {self.lat_deg} not understood.")
        if not (math.isfinite(self.lon_deg) and -180 <= self.lon_deg <= 180):
            raise ValueError(f"home longitude {self.lon_deg} not understood.")
        if not math.isfinite(self.alt_m):
            raise ValueError(f"home altitude {self.alt_m} not understood.")

    def to_enu(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """Latitude/longitude -> (east, north) metres from home."""
        e, n, _u = pymap3d.geodetic2enu(lat_deg, lon_deg, self.alt_m, self.lat_deg, self.lon_deg, self.alt_m)
        return float(e), float(n)

    def to_latlon(self, e_m: float, n_m: float) -> tuple[float, float]:
        """(east, north) metres from home -> latitude/longitude in degrees."""
        lat, lon, _h = pymap3d.enu2geodetic(e_m, n_m, 0.0, self.lat_deg, self.lon_deg, self.alt_m)
        return float(lat), float(lon)
