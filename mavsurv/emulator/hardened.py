"""The emulator's security and failure plumbing: MAVLink 2 signing, SETUP_SIGNING, reboots,
replies from a wrong system id.

* Signing (``Emulator(signing_key=...)``): every peer's parser shares one
  signing state, so the replay window (per stream timestamps) is the same
  whichever address a frame comes from; unsigned frames, frames with a wrong
  signature and frames whose timestamp is not newer than the stream's last are
  rejected (pymavlink turns them into BAD_DATA, counted as
  ``signature_rejects``); everything we send is signed.  As on ArduPilot
  (``libraries/GCS_MAVLink/GCS_Signing.cpp``), SETUP_SIGNING installs a new key
  and an all-zero key switches signing off; with a key in place only a signed
  SETUP_SIGNING is ever parsed, so only a key holder can change the key.
* ``answer_sysid``: MISSION_* messages are packed with another system id.
* :func:`reboot`: silence, a new boot time, disarmed, an empty mission.
"""

from __future__ import annotations

from typing import Any

from mavsurv.emulator.fault_modes import FaultModes, FaultyMissionServer
from mavsurv.emulator.handlers import COMPID, Addr, Dispatcher, Peer, VehicleHost
from mavsurv.emulator.sockets import pack_next
from mavsurv.wire.dialect import mavlink
from mavsurv.wire.signing import fingerprint, install


class HardenedDispatcher(Dispatcher):
    """A :class:`~mavsurv.emulator.handlers.Dispatcher` with signing and the sysid fault."""

    def __init__(self, emu: VehicleHost, *, key: bytes | None, modes: FaultModes | None) -> None:
        super().__init__(emu)
        self._signing_state = mavlink.MAVLinkSigning()
        self.key = key
        install(self._packer, key, state=None)
        self._alt_packer: Any = None
        if modes is not None and modes.answer_sysid is not None:
            self._alt_packer = mavlink.MAVLink(None, srcSystem=modes.answer_sysid, srcComponent=COMPID)
            install(self._alt_packer, key)
        self._handlers["SETUP_SIGNING"] = self._setup_signing

    def add_peer(self, addr: Addr) -> Peer:
        """Register a peer; its parser checks signatures when we hold a key."""
        new = addr not in self.peers
        peer = super().add_peer(addr)
        if new:
            self._secure(peer.parser)
        return peer

    def _secure(self, parser: Any) -> None:
        install(parser, self.key, sign_outgoing=False, state=self._signing_state)

    def datagram(self, data: bytes, addr: Addr, now_s: float) -> None:
        """Parse and dispatch (a parser replaced after an exception gets the key again)."""
        peer = self.peers.get(addr)
        before = peer.parser if peer is not None else None
        super().datagram(data, addr, now_s)
        peer = self.peers.get(addr)
        if peer is not None and before is not None and peer.parser is not before:
            self._secure(peer.parser)

    def pack(self, msg: Any) -> bytes:
        """Serialise; mission messages from ``answer_sysid`` when that fault is on."""
        if self._alt_packer is not None and msg.get_type().startswith("MISSION_"):
            return pack_next(msg, self._alt_packer)
        return pack_next(msg, self._packer)

    def _setup_signing(self, msg: Any, addr: Addr, now_s: float) -> None:
        """SETUP_SIGNING: install the new key (all zeros: signing off) on every parser and packer."""
        if msg.target_system != self.sysid:
            return
        raw = bytes(msg.secret_key)
        key = None if not any(raw) else raw
        self.key = key
        self._signing_state.stream_timestamps.clear()
        self._signing_state.timestamp = max(self._signing_state.timestamp, int(msg.initial_timestamp))
        for packer in (self._packer, self._alt_packer):
            if packer is not None:
                install(packer, key)
        for peer in self.peers.values():
            self._secure(peer.parser)
        self.emu.log_event("signing_setup", enabled=key is not None,
                           key_id=fingerprint(key) if key is not None else None)


def reboot(emu: Any, now_s: float) -> None:
    """The vehicle reboots: silent for ``reboot_gap_s``, then a new boot time, disarmed, no mission."""
    server = emu.server
    gap = server.modes.reboot_gap_s if isinstance(server, FaultyMissionServer) else 2.0
    emu.muted_until_s = now_s + gap
    if isinstance(server, FaultyMissionServer):
        server.wipe()
    nav = emu.nav
    nav.arm(False, force=True)
    nav.set_mission(server.plan(0))
    nav.events.clear()
    # A new boot: simulated time (and so time_boot_ms) starts again from 0 when it is back.
    emu.clock.steps = 0
    nav.sim_time_s = 0.0
    emu.clock.sim_s, emu.clock.real_s = 0.0, now_s + gap
    for st in emu.telemetry.streams.values():
        st.next_sim_s = st.next_real_s = 0.0
    emu.log_event("reboot", gap_s=gap)


__all__ = ["HardenedDispatcher", "reboot"]
