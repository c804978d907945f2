"""Failing vehicles: fault modes of the emulated autopilot's mission service.

Each mode makes the vehicle misbehave the way real ones have been seen to, so
that the ground-station side can be checked to report it, never as a success
(``docs/reliability.md`` lists what each one tests):

* ``nack_at=k``: the vehicle answers item k with a MISSION_ACK error
  (``nack_result``, MAV_MISSION_ERROR by default) and drops the upload — the
  devguide's "any request may be answered by a MISSION_ACK error" (facts §1.2);
* ``nack_after_uploads=n``: ``nack_at`` strikes only once ``n`` mission uploads were accepted (a
  vehicle that takes its first sortie and refuses the next; 0, the default: every upload);
* ``silent_from=k``: from the request for item k on, the mission service says
  nothing more (no request, no ACK, no cancellation); heartbeats go on;
* ``reboot_at=k``: when item k arrives the vehicle reboots: silent for
  ``reboot_gap_s`` (no heartbeat), then back with a new boot time, disarmed and
  with an empty mission (the issue's model of a brown-out; real PX4/ArduPilot
  keep a stored mission across a reboot, but not one half uploaded);
* ``lose_after_s=t``: an upload is accepted (MISSION_ACK ACCEPTED) and the
  stored mission is lost ``t`` real seconds later (0 = at once);
* ``answer_sysid=n``: mission replies come from system id ``n`` while the
  heartbeat says 1 (a misrouted link, or two vehicles with mixed-up ids);
* ``rival_gcs``: another ground station holds the upload: every MISSION_COUNT
  is answered MAV_MISSION_DENIED, downloads too, as ArduPilot does to a second
  uploader (facts §1.6, ``MissionItemProtocol.cpp``).

After any failed upload the previous mission is kept (the devguide's "restore
the mission to its previous state", facts §1.2), except where the mode itself
loses it (reboot, lose_after_s).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, fields

from mavsurv.emulator import protocol as proto
from mavsurv.mission.items import MavMissionResult

R = MavMissionResult
#: Fields that tune a fault rather than turn one on.
_SETTINGS = ("nack_result", "reboot_gap_s", "nack_after_uploads")


@dataclass(frozen=True, slots=True, kw_only=True)
class FaultModes:
    """Which faults the emulated vehicle has (all off by default).

    Args:
        nack_at: answer item k with ``nack_result`` (and drop the upload).
        nack_result: the MAV_MISSION_RESULT of that NACK.
        nack_after_uploads: the NACK strikes only after this many accepted mission uploads.
        silent_from: from the request for item k on, the mission service is silent.
        reboot_at: reboot when item k arrives (once).
        reboot_gap_s: silence of a reboot, real seconds.
        lose_after_s: lose an accepted mission this long after accepting it.
        answer_sysid: send mission replies from this system id.
        rival_gcs: another ground station holds the upload (DENIED).
    """

    nack_at: int | None = None
    nack_result: int = int(R.MAV_MISSION_ERROR)
    nack_after_uploads: int = 0
    silent_from: int | None = None
    reboot_at: int | None = None
    reboot_gap_s: float = 2.0
    lose_after_s: float | None = None
    answer_sysid: int | None = None
    rival_gcs: bool = False

    def __post_init__(self) -> None:
        for name in ("nack_at", "silent_from", "reboot_at"):
            v = getattr(self, name)
            if v is not None and not 0 <= v < 65535:
                raise ValueError(f"{name}={v} not understood (an item seq).")
        if not 0 <= self.nack_after_uploads < 65535:
            raise ValueError(f"nack_after_uploads={self.nack_after_uploads} not understood (a count >= 0).")
        if self.nack_result not in {int(r) for r in R} or self.nack_result == 0:
            raise ValueError(f"nack_result={self.nack_result} not understood (a MAV_MISSION_RESULT error).")
        if not (math.isfinite(self.reboot_gap_s) and 0 <= self.reboot_gap_s <= 60):
            raise ValueError(f"reboot_gap_s={self.reboot_gap_s} not understood (0 .. 60 s).")
        if self.lose_after_s is not None and not (math.isfinite(self.lose_after_s) and self.lose_after_s >= 0):
            raise ValueError(f"lose_after_s={self.lose_after_s} not understood (>= 0 s).")
        if self.answer_sysid is not None and not 1 <= self.answer_sysid <= 255:
            raise ValueError(f"answer_sysid={self.answer_sysid} not understood (1 .. 255).")

    @property
    def any(self) -> bool:
        """Whether any fault is on."""
        return any(getattr(self, f.name) is not None and getattr(self, f.name) is not False for f in fields(self)
                   if f.name not in _SETTINGS)

    def describe(self) -> str:
        """``nack_at=3, rival_gcs`` (for the start-up line and the log)."""
        out = []
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in _SETTINGS or v is None or v is False:
                continue
            out.append(f.name if v is True else f"{f.name}={v:g}" if isinstance(v, float) else f"{f.name}={v}")
        return ", ".join(out)


class FaultyMissionServer(proto.MissionServer):
    """A :class:`~mavsurv.emulator.protocol.MissionServer` with :class:`FaultModes`.

    ``on_reboot(now_s)`` is called when a reboot is due (the emulator wires it to
    :func:`reboot`); ``silenced`` counts the replies swallowed by ``silent_from``.
    """

    def __init__(self, modes: FaultModes, **kwargs: object) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]
        self.modes = modes
        self.on_reboot: Callable[[float], None] | None = None
        self._rebooted = False
        self._silent = False
        self._lose_at_s: float | None = None
        self.silenced = 0
        self.accepted_uploads = 0

    # -------------------------------------------------------------- helpers
    def _filter(self, replies: list[proto.Reply]) -> list[proto.Reply]:
        """Swallow mission-service output once ``silent_from`` has struck (notes and changes pass)."""
        k = self.modes.silent_from
        out: list[proto.Reply] = []
        for r in replies:
            if k is not None and isinstance(r, proto.Request) and r.seq >= k:
                self._silent = True
            if self._silent and isinstance(r, proto.Request | proto.Ack):
                self.silenced += 1
                continue
            out.append(r)
        return out

    def _accepted(self, replies: list[proto.Reply], now_s: float) -> None:
        if any(isinstance(r, proto.Ack) and r.mission_type == 0 and r.result == R.MAV_MISSION_ACCEPTED
               for r in replies):
            self.accepted_uploads += 1
        if self.modes.lose_after_s is None:
            return
        if any(isinstance(r, proto.Changed) and r.mission_type == 0 for r in replies) and self.plan(0):
            self._lose_at_s = now_s + self.modes.lose_after_s

    # ------------------------------------------------------------- handlers
    def on_count(self, peer: Hashable, count: int, mission_type: int, now_s: float) -> list[proto.Reply]:
        """MISSION_COUNT, denied while the rival holds the upload."""
        if self.modes.rival_gcs and mission_type in (0, 1, 2):
            return [proto.Ack(peer, R.MAV_MISSION_DENIED, mission_type),
                    proto.Note("upload denied: another ground station is uploading", 4, "denied")]
        self._silent = False
        out = self._filter(super().on_count(peer, count, mission_type, now_s))
        self._accepted(out, now_s)
        return out

    def on_item(self, peer: Hashable, fields_: Mapping[str, float | int], mission_type: int,
                now_s: float) -> list[proto.Reply]:
        """MISSION_ITEM(_INT), with the NACK, reboot and silence modes."""
        up = self._upload
        seq = int(fields_["seq"])
        ours = up is not None and up.peer == peer and up.mission_type == mission_type and seq == len(up.items)
        m = self.modes
        if ours and m.reboot_at == seq and not self._rebooted and self.on_reboot is not None:
            self._rebooted = True
            self.on_reboot(now_s)
            return []
        if ours and m.nack_at == seq and self.accepted_uploads >= m.nack_after_uploads:
            self._upload = None
            result = R(m.nack_result)
            return [proto.Ack(peer, result, mission_type),
                    proto.Note(f"upload failed: item {seq}: {result.name.removeprefix('MAV_MISSION_')}", 4)]
        if self._silent:
            super().on_item(peer, fields_, mission_type, now_s)  # keep the state machine honest, say nothing
            self.silenced += 1
            return []
        out = self._filter(super().on_item(peer, fields_, mission_type, now_s))
        self._accepted(out, now_s)
        return out

    def on_request_list(self, peer: Hashable, mission_type: int) -> list[proto.Reply]:
        """MISSION_REQUEST_LIST, denied while the rival holds the upload."""
        if self.modes.rival_gcs and mission_type in (0, 1, 2):
            return [proto.Ack(peer, R.MAV_MISSION_DENIED, mission_type)]
        return super().on_request_list(peer, mission_type)

    def tick(self, now_s: float) -> list[proto.Reply]:
        """Re-requests (silenced when due) and the loss of an accepted mission."""
        out = self._filter(super().tick(now_s))
        if self._lose_at_s is not None and now_s >= self._lose_at_s:
            self._lose_at_s = None
            self._plans[0] = ()
            out += [proto.Changed(0), proto.Note("mission storage lost", 3, "mission_lost")]
        return out

    def wipe(self) -> None:
        """Forget every plan and the upload in progress (a reboot)."""
        self._upload = None
        self._last_done = None
        self._lose_at_s = None
        for t in (0, 1, 2):
            self._plans[t] = ()


__all__ = ["FaultModes", "FaultyMissionServer"]
