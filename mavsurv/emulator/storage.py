"""Fault hooks on the emulator's mission storage: corrupt what the vehicle holds behind the protocol's back.

For tests of the ground station's read-back verification: a real vehicle may lose
or garble an item (flash wear, a firmware bug, an upload from another ground
station in between); the verifier must notice.  How items are *stored* in the first
place (ArduPilot's lossy packing, PX4's zeroed params of positional items) is
:mod:`mavsurv.mission.storage`, applied by :class:`~mavsurv.emulator.protocol.MissionServer`;
:func:`store_as_sent` turns that off (an exact echo).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from mavsurv.emulator.protocol import AS_SENT
from mavsurv.mission.items import MissionItem

Corruption = Callable[[tuple[MissionItem, ...]], tuple[MissionItem, ...]]


def corrupt_mission(emu: Any, corruption: Corruption, mission_type: int = 0) -> None:
    """Apply ``corruption`` to the items ``emu`` (a running :class:`~mavsurv.emulator.Emulator`) stores.

    The corrupted list is what later downloads return; seqs are renumbered 0..n-1.
    """
    with emu._lock:  # the emulator's own lock: the loop thread reads the plans under it
        server = emu.server
        items = server._plans.get(mission_type, ())
        changed = corruption(tuple(items))
        server.tamper(mission_type, tuple(replace(it, seq=i) for i, it in enumerate(changed)))


def corrupt_on_store(emu: Any, corruption: Corruption | None) -> None:
    """Make ``emu`` apply ``corruption`` to every item list it stores from now on (None: stop).

    The upload is still acknowledged: only a read-back can tell.
    """
    with emu._lock:
        emu.server.store_fault = corruption


def store_as_sent(emu: Any, on: bool = True) -> None:
    """Make ``emu`` keep every uploaded item exactly as it arrived (``on=False``: its autopilot's rules again).

    A vehicle that echoes uploads bit for bit (a pymavlink- or MAVProxy-based one) is not
    wrong: the read-back verifier must accept it, and the soak's judge relies on it.
    """
    with emu._lock:
        emu.server.storage = AS_SENT if on else emu.autopilot


def change_item(seq: int, **fields: Any) -> Corruption:
    """A corruption that changes fields of the item at ``seq`` (e.g. ``x=...``, ``param1=...``)."""
    def apply(items: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
        return tuple(replace(it, **fields) if it.seq == seq else it for it in items)
    return apply


def drop_item(seq: int) -> Corruption:
    """A corruption that loses the item at ``seq``."""
    def apply(items: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
        return tuple(it for it in items if it.seq != seq)
    return apply


__all__ = ["Corruption", "change_item", "corrupt_mission", "corrupt_on_store", "drop_item", "store_as_sent"]
