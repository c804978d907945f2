"""Fly a mission on the bundled emulator and measure what the patrol achieved.

:func:`fly` starts :class:`mavsurv.emulator.Emulator` on an ephemeral loopback
port, uploads the mission through the very same :class:`~mavsurv.link.vehicle_link.VehicleLink`
used for real vehicles, arms, starts, and follows the telemetry until the vehicle
has landed and disarmed.  The flown track is GLOBAL_POSITION_INT, timed by its
``time_boot_ms``, which the emulator stamps in *simulated* time and samples at
fixed simulated instants: flight time and visit times are sim seconds whatever
the speed-up.

The flight is cut from the telemetry itself, not from when the commands were
answered (at 200x a round trip of 5 ms is a simulated second): it starts at the
last sample on the ground before lift-off and ends at the first sample at rest
on the ground after touchdown.  If the samples in that window are too sparse
to see a pass through the acceptance circle (two samples further apart than
the acceptance radius at the speed flown), :func:`fly` raises
:class:`~mavsurv.errors.LinkError` instead of reporting missed visits.

Photos: every CAMERA_IMAGE_CAPTURED the vehicle sends counts for the target
nearest to where it was taken, if that is within the acceptance radius
(``targets[name].photos`` in ``--json``); others count in ``photos_elsewhere``.

Targets: with a map, its targets; for a bare mission file, the waypoints that
hold (NAV_WAYPOINT with param1 > 0), or every NAV_WAYPOINT when none holds,
named ``wp<seq>`` (see :func:`mission_targets`).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavsurv.atomic import write_text, write_with
from mavsurv.errors import LinkError, LinkTimeout
from mavsurv.flight.timelag import (
    TargetVisits,
    TrackPoint,
    normalise_track,
    time_lags,
    track_distance_m,
)
from mavsurv.link import LinkParams, VehicleLink
from mavsurv.mission.items import MavCmd, Mission
from mavsurv.survey.grid import horizontal_distance_m

StatusFn = Callable[[str], None]
DEFAULT_ACCEPTANCE_RADIUS_M = 2.0
#: Above this height (m) or ground speed (m/s) the vehicle counts as flying.
_AIRBORNE_ALT_M = 0.05
_MOVING_M_S = 0.05

_Sample = tuple[float, float, float, float, float]
"""(t_s, lat_deg, lon_deg, rel_alt_m, ground_speed_m_s) from one GLOBAL_POSITION_INT."""


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightReport:
    """The outcome of an emulated flight.

    Args:
        flight_time_s: sim seconds from mission start to landed-and-disarmed (or the end of the track).
        distance_m: horizontal length of the flown track.
        items_reached: number of distinct mission items reported by MISSION_ITEM_REACHED.
        reached_seqs: MISSION_ITEM_REACHED seqs in the order they came (repeats in loops).
        targets: target name -> visits (first visit, count, worst revisit interval = time lag).
        track: (t_s, lat_deg, lon_deg, rel_alt_m), t from mission start.
        acceptance_radius_m: the radius used for visits.
        landed: the vehicle landed and disarmed at the end.
        photos: target name -> photos taken within the acceptance radius of it.
        photos_elsewhere: photos taken near no target.
        reached_times_s: track time of each ``reached_seqs`` entry (the position sample last
            received before the MISSION_ITEM_REACHED; NaN before any).
    """

    flight_time_s: float
    distance_m: float
    items_reached: int
    reached_seqs: tuple[int, ...]
    targets: dict[str, TargetVisits]
    track: tuple[TrackPoint, ...] = field(repr=False)
    acceptance_radius_m: float
    landed: bool
    photos: dict[str, int] = field(default_factory=dict)
    photos_elsewhere: int = 0
    reached_times_s: tuple[float, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object: flight_time_s, distance_m, items_reached, targets (with photos)."""
        return {
            "flight_time_s": round(self.flight_time_s, 3),
            "distance_m": round(self.distance_m, 3),
            "items_reached": self.items_reached,
            "targets": {
                name: {**{k: (round(v, 3) if isinstance(v, float) else v) for k, v in tv.to_dict().items()},
                       "photos": self.photos.get(name, 0)}
                for name, tv in self.targets.items()
            },
            "photos_elsewhere": self.photos_elsewhere,
        }

    def summary(self) -> str:
        """A few human-readable lines."""
        lines = [
            f"flight time {self.flight_time_s:.1f} s (sim), distance {self.distance_m:.1f} m, "
            f"{self.items_reached} item{'' if self.items_reached == 1 else 's'} reached"
            f"{'' if self.landed else ', NOT landed'}"
        ]
        for name, tv in self.targets.items():
            first = "never visited" if tv.first_visit_s is None else f"first visit {tv.first_visit_s:.1f} s"
            lag = "" if tv.max_revisit_s is None else f", worst revisit (time lag) {tv.max_revisit_s:.1f} s"
            shots = self.photos.get(name, 0)
            photo = f", {shots} photo{'s' if shots != 1 else ''}" if shots else ""
            lines.append(f"  {name}: {first}, {tv.visits} visit{'s' if tv.visits != 1 else ''}{lag}{photo}")
        if self.photos_elsewhere:
            lines.append(f"  {self.photos_elsewhere} photos away from every target")
        return "\n".join(lines)


def mission_targets(mission: Mission) -> dict[str, tuple[float, float]]:
    """Targets of a mission without a map: ``target_seqs`` if known, else holding waypoints, else all waypoints.

    Names are the ``target_seqs`` names, or ``wp<seq>`` (seq in the mission's own numbering).
    """
    items = {it.seq: it for it in mission.items}
    if mission.target_seqs:
        return {name: (items[s].lat_deg, items[s].lon_deg) for name, s in mission.target_seqs.items() if s in items}
    wps = [it for it in mission.items if it.command == MavCmd.NAV_WAYPOINT and it.has_position]
    if mission.autopilot == "ardupilot":
        wps = [it for it in wps if it.seq != 0]  # the home slot is not a target
    holding = [it for it in wps if it.param1 > 0]
    chosen = holding or wps
    out: dict[str, tuple[float, float]] = {}
    for it in chosen:
        out.setdefault(f"wp{it.seq}", (it.lat_deg, it.lon_deg))
    return out


def mission_acceptance_radius_m(mission: Mission) -> float:
    """The waypoint acceptance radius the mission asks for (largest param2 of its waypoints), or 2 m."""
    radii = [it.param2 for it in mission.items if it.command == MavCmd.NAV_WAYPOINT and math.isfinite(it.param2)]
    best = max((r for r in radii if r > 0), default=0.0)
    return best if best > 0 else DEFAULT_ACCEPTANCE_RADIUS_M


def fly(
    mission: Mission,
    *,
    targets: Mapping[str, tuple[float, float]] | None = None,
    acceptance_radius_m: float | None = None,
    speedup: float = 20.0,
    max_sim_s: float = 3600.0,
    stall_timeout_s: float = 10.0,
    status: StatusFn | None = None,
    emulator_options: Mapping[str, Any] | None = None,
    progress: Callable[[int, float], None] | None = None,
    on_emulator: Callable[[str], None] | None = None,
) -> FlightReport:
    """Fly ``mission`` on the bundled emulator and report flight time, distance and target visits.

    Args:
        mission: the mission in its autopilot's numbering (the emulator takes that flavour).
        targets: name -> (lat_deg, lon_deg); None = :func:`mission_targets`.
        acceptance_radius_m: visit radius; None = :func:`mission_acceptance_radius_m`.
        speedup: emulator time factor (sim seconds per wall second).
        max_sim_s: give up (report not landed) after this much simulated flight.
        stall_timeout_s: wall seconds without telemetry before the flight counts as lost.
        status: progress lines ("uploaded ...", "armed", ...).
        emulator_options: extra :class:`~mavsurv.emulator.Emulator` keyword arguments.
        progress: told ``(current mission seq, sim seconds since the start)`` while flying, after
            every telemetry read (several times a wall second: the caller throttles).  The seq is
            the vehicle's MISSION_CURRENT, or the item after the last one reached if that came later.
        on_emulator: told the emulator's ``HOST:PORT`` once it listens, before the upload (e.g. to
            watch the flight with ``mavsurv fly --view``).

    Raises:
        LinkError: upload, start or telemetry failed.
    """
    from mavsurv.emulator import Emulator  # the emulator is needed only here

    say = status or (lambda _msg: None)
    tgt = dict(targets) if targets is not None else mission_targets(mission)
    radius = acceptance_radius_m if acceptance_radius_m is not None else mission_acceptance_radius_m(mission)
    home = (mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_m)
    samples: list[_Sample] = []
    reached: list[int] = []
    shots: dict[int, tuple[float, float]] = {}  # image_index -> where (repeats are duplicated packets)
    reached_at: list[float] = []
    current = [-1]  # the vehicle's current mission item, as it last said

    def listen(msg: Any) -> None:
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            samples.append((msg.time_boot_ms / 1000.0, msg.lat / 1e7, msg.lon / 1e7, msg.relative_alt / 1000.0,
                            math.hypot(msg.vx, msg.vy) / 100.0))
        elif kind == "CAMERA_IMAGE_CAPTURED" and msg.capture_result == 1:
            shots.setdefault(msg.image_index, (msg.lat / 1e7, msg.lon / 1e7))
        elif kind == "MISSION_ITEM_REACHED" and (not reached or reached[-1] != msg.seq):
            reached.append(msg.seq)  # (a repeat of the last seq is a duplicated packet, not an arrival)
            reached_at.append(samples[-1][0] if samples else math.nan)
            current[0] = min(msg.seq + 1, len(mission.items) - 1)
        elif kind == "MISSION_CURRENT":
            current[0] = msg.seq

    opts = dict(emulator_options or {})
    with Emulator(autopilot=mission.autopilot, speedup=speedup, home=home, **opts) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10.0, params=LinkParams(),
                                signing_key=opts.get("signing_key")) as link:
        if on_emulator is not None:
            on_emulator(emu.address)
        res = link.upload(mission, fence=bool(mission.fence or mission.rally), verify=True)
        say(f"uploaded {res.summary()}")
        if emu.effective_speedup < speedup:
            say(f"speed-up {speedup:g} limited to {emu.effective_speedup:g} by the emulator's position telemetry")
        link.add_listener(listen)
        pre_start = len(samples)
        link.start(arm_timeout_s=30.0, status=say, expect_items=len(mission.items))
        say("armed and started")
        start_index = len(samples)
        t_start = samples[-1][0] if samples else None
        was_armed = False  # becomes True on the first armed HEARTBEAT after the start
        landed = False
        last_count, last_progress = len(samples), time.monotonic()
        while True:
            link.recv(None, timeout_s=0.5)
            if len(samples) != last_count:
                last_count, last_progress = len(samples), time.monotonic()
            elif time.monotonic() - last_progress > stall_timeout_s:
                raise LinkTimeout("flight telemetry", link.address,
                                  detail=f"no GLOBAL_POSITION_INT for {stall_timeout_s:g} s")
            if t_start is None and samples:
                t_start = samples[start_index][0] if len(samples) > start_index else samples[0][0]
            if progress is not None and t_start is not None and samples:
                progress(current[0], max(0.0, samples[-1][0] - t_start))
            if link.armed:
                was_armed = True
            elif was_armed and len(samples) > start_index + 1:
                landed = True
                break
            if t_start is not None and samples and samples[-1][0] - t_start > max_sim_s:
                break
        # drain the last position report after disarming
        link.recv(["GLOBAL_POSITION_INT"], timeout_s=0.3)
        link.remove_listener(listen)
    if t_start is None:
        raise LinkError("the emulator sent no position telemetry")
    flown = flight_window(samples[pre_start:], landed=landed)
    if flown:
        check_sampling(flown, radius)
        t_start = flown[0][0]
    else:
        flown = [s for s in samples if s[0] >= t_start]
    track = normalise_track([s[:4] for s in flown], t0_s=t_start)
    visits = time_lags(track, tgt, radius)
    photos, elsewhere = photos_per_target(list(shots.values()), tgt, radius)
    return FlightReport(
        flight_time_s=track[-1][0] if track else 0.0,
        distance_m=track_distance_m(track),
        items_reached=len(set(reached)),
        reached_seqs=tuple(reached),
        targets=visits,
        track=tuple(track),
        acceptance_radius_m=radius,
        landed=landed,
        photos=photos,
        photos_elsewhere=elsewhere,
        reached_times_s=tuple(t - t_start for t in reached_at),
    )


def photos_per_target(
    shots: list[tuple[float, float]], targets: Mapping[str, tuple[float, float]], radius_m: float
) -> tuple[dict[str, int], int]:
    """Count photos (lat_deg, lon_deg) for the nearest target within ``radius_m``; return (counts, the rest)."""
    counts = dict.fromkeys(targets, 0)
    elsewhere = 0
    for lat, lon in shots:
        near = [(horizontal_distance_m(lat, lon, t[0], t[1]), name) for name, t in targets.items()]
        best = min(near, default=None)
        if best is not None and best[0] <= radius_m:
            counts[best[1]] += 1
        else:
            elsewhere += 1
    return counts, elsewhere


def flight_window(samples: list[_Sample], *, landed: bool) -> list[_Sample]:
    """The samples of the flight proper, sorted, repeats dropped ([] if the vehicle never flew).

    From the last sample on the ground before the first airborne or moving one;
    when ``landed``, up to the first sample at rest on the ground after the last
    airborne or moving one (the time the emulator keeps reporting the parked
    vehicle depends on the speed-up, not on the flight).
    """
    ordered: list[_Sample] = []
    for smp in sorted(samples, key=lambda x: x[0]):
        if not ordered or smp[0] != ordered[-1][0]:
            ordered.append(smp)
    flying = [i for i, smp in enumerate(ordered) if smp[3] > _AIRBORNE_ALT_M or smp[4] > _MOVING_M_S]
    if not flying:
        return []
    first = max(flying[0] - 1, 0)
    last = min(flying[-1] + 1, len(ordered) - 1) if landed else len(ordered) - 1
    return ordered[first:last + 1]


def check_sampling(samples: list[_Sample], acceptance_radius_m: float) -> None:
    """Raise if consecutive position samples are too far apart to see every pass through the acceptance circle.

    Between two samples the track is taken as straight; that is sound only while
    the vehicle moves less than the acceptance radius from one sample to the next
    (a gap longer than radius / speed, with the speed reported at either end or
    implied by the chord).

    Raises:
        LinkError: the first gap that is too long.
    """
    for a, b in zip(samples, samples[1:], strict=False):
        dt = b[0] - a[0]
        chord_m = horizontal_distance_m(a[1], a[2], b[1], b[2])
        reach_m = max(dt * max(a[4], b[4]), chord_m)
        if reach_m > acceptance_radius_m:
            raise LinkError(
                f"position telemetry too sparse to measure visits: {dt:.2f} s (sim) between GLOBAL_POSITION_INT "
                f"samples at t={a[0]:.2f} s covers {reach_m:.1f} m, more than the {acceptance_radius_m:g} m "
                "acceptance radius (samples lost or too slow a stream)"
            )


# -- outputs ---------------------------------------------------------------------
def track_geojson(report: FlightReport, mission: Mission, targets: Mapping[str, tuple[float, float]]) -> str:
    """The flown track as GeoJSON (RFC 7946: [lon, lat, alt]): a LineString, plus a Point per target."""
    feats: list[dict[str, Any]] = [{
        "type": "Feature",
        "properties": {"featureType": "flownTrack", "flight_time_s": round(report.flight_time_s, 3),
                       "distance_m": round(report.distance_m, 3), "mission": mission.name,
                       "altitude": "relative to home"},
        "geometry": {"type": "LineString",
                     "coordinates": [[round(lo, 8), round(la, 8), round(alt, 2)] for _t, la, lo, alt in report.track]},
    }]
    for name, (lat, lon) in targets.items():
        tv = report.targets.get(name)
        props: dict[str, Any] = {"featureType": "target", "name": name}
        if tv is not None:
            props.update(tv.to_dict())
        feats.append({"type": "Feature", "properties": props,
                      "geometry": {"type": "Point", "coordinates": [round(lon, 8), round(lat, 8)]}})
    return json.dumps({"type": "FeatureCollection", "features": feats}, indent=1, allow_nan=False) + "\n"


def write_flight_outputs(
    out_dir: str | os.PathLike[str], report: FlightReport, mission: Mission,
    targets: Mapping[str, tuple[float, float]],
) -> list[Path]:
    """Write ``<name>-track.geojson`` and ``<name>-flight.png`` (planned vs flown) atomically."""
    out = Path(out_dir)
    name = mission.name or "mission"
    geo = out / f"{name}-track.geojson"
    png = out / f"{name}-flight.png"
    write_text(geo, track_geojson(report, mission, targets))
    fig = _flight_figure(report, mission, targets)
    write_with(png, lambda p: fig.savefig(p, format="png", dpi=120))
    return [geo, png]


def _flight_figure(report: FlightReport, mission: Mission, targets: Mapping[str, tuple[float, float]]) -> Any:
    # Figure + Agg canvas directly: no global backend switch, no pyplot state.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 6.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    planned = [it for it in mission.items if it.has_position and not (mission.autopilot == "ardupilot" and it.seq == 0)]
    if planned:
        ax.plot([it.lon_deg for it in planned], [it.lat_deg for it in planned], "o--", color="tab:blue",
                ms=4, lw=1, label="planned")
    if report.track:
        ax.plot([p[2] for p in report.track], [p[1] for p in report.track], "-", color="tab:orange",
                lw=1.5, label="flown")
    for name, (lat, lon) in targets.items():
        ax.plot([lon], [lat], "*", color="tab:red", ms=12)
        tv = report.targets.get(name)
        first = "" if tv is None or tv.first_visit_s is None else f" {tv.first_visit_s:.0f} s"
        ax.annotate(f"{name}{first}", (lon, lat), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    ax.set_title(f"{mission.name}: {report.flight_time_s:.0f} s, {report.distance_m:.0f} m")
    # Equal metres on both axes at this latitude.
    lat0 = planned[0].lat_deg if planned else mission.home_lat_deg
    ax.set_aspect(1.0 / max(math.cos(math.radians(lat0)), 1e-6))
    ax.ticklabel_format(useOffset=False)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig
