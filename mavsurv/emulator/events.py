"""Turning the navigator's queued events into MAVLink messages and log lines (for the emulator loop)."""

from __future__ import annotations

from typing import Any

from mavsurv.emulator import protocol as proto
from mavsurv.emulator.nav_state import CurrentChanged, Reached, StateChanged
from mavsurv.emulator.payload import Captured
from mavsurv.wire.dialect import mavlink


def drain_events(emu: Any) -> None:
    """Send what the navigator of ``emu`` (an :class:`~mavsurv.emulator.Emulator`) queued."""
    events, emu.nav.events = emu.nav.events, []
    sent_current = False
    for ev in events:
        if isinstance(ev, Reached):
            emu.send(mavlink.MAVLink_mission_item_reached_message(seq=ev.seq))
            emu.log_event("reached", seq=ev.seq)
        elif isinstance(ev, CurrentChanged):
            if not sent_current:
                emu.send(emu.telemetry.mission_current())
                sent_current = True
            emu.log_event("current", seq=emu.nav.current_seq, state=emu.nav.mission_state)
        elif isinstance(ev, StateChanged):
            emu.send(emu.telemetry.heartbeat())
            if ev.what == "landed":
                emu.send(emu.telemetry.extended_sys_state())
            emu.log_event(ev.what, value=ev.value)
        elif isinstance(ev, Captured):
            emu.send(emu.telemetry.camera_image_captured(ev))
            emu.log_event("capture", index=ev.index, seq=ev.seq)
        elif isinstance(ev, proto.Note):
            emu.dispatcher.statustext(ev.text, ev.severity) if emu.dispatcher else None
            emu.log_event(ev.event, text=ev.text)


__all__ = ["drain_events"]
