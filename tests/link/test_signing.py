"""MAVLink 2 signing: the emulator with a key refuses unsigned, wrongly signed and replayed frames
and accepts correctly signed ones — proved with pymavlink's own signing as a second client —
and mavsurv signs when given a key (or installs one with SETUP_SIGNING)."""

from __future__ import annotations

import hashlib
import os
import socket
import subprocess
import sys
import time

import pytest

from mavsurv.errors import InputError, LinkTimeout
from mavsurv.link.records import LinkParams
from mavsurv.link.signing import setup_signing
from mavsurv.link.vehicle_link import VehicleLink
from mavsurv.wire import signing
from mavsurv.wire.dialect import mavlink, mavutil

pytestmark = pytest.mark.timeout(120)
KEY = hashlib.sha256(b"correct horse battery staple").digest()
OTHER = hashlib.sha256(b"wrong").digest()


def _client(emu, key: bytes | None, link_id: int = 1, initial_timestamp: int | None = None):
    conn = mavutil.mavlink_connection(f"udpout:{emu.address}", source_system=250, source_component=190)
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True, link_id=link_id, initial_timestamp=initial_timestamp)
    return conn


def _answered(conn, timeout_s: float = 3.0) -> bool:
    """Send MISSION_REQUEST_LIST (up to 3 times: UDP on a loaded machine); whether a MISSION_COUNT comes back."""
    while conn.recv_match(blocking=False) is not None:
        pass  # telemetry queued meanwhile
    for _ in range(3):
        conn.mav.mission_request_list_send(1, 1, 0)
        if conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=timeout_s / 3) is not None:
            return True
    return False


def test_unsigned_wrong_key_and_replayed_frames_are_refused_signed_ones_accepted(emulator):
    with emulator(speedup=5, signing_key=KEY) as emu:
        good = _client(emu, KEY)
        assert _answered(good)
        hb = good.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
        assert hb is not None and good.mav.signing.goodsig_count > 0  # the vehicle signs what it sends

        before = emu.snapshot().signature_rejects
        unsigned = _client(emu, None)
        assert not _answered(unsigned)
        wrong = _client(emu, OTHER, link_id=2)
        assert not _answered(wrong)
        assert emu.snapshot().signature_rejects >= before + 2
        assert emu.snapshot().parse_errors >= emu.snapshot().signature_rejects

        # A replay: the very bytes of a signed frame, once from its sender, then again from elsewhere.
        frame = mavlink.MAVLink_mission_request_list_message(1, 1, 0).pack(good.mav)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.settimeout(1.5)
        host, port = emu.address.split(":")
        sock.sendto(frame, (host, int(port)))
        assert _reply_count(sock)
        rejects = emu.snapshot().signature_rejects
        sock2 = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock2.settimeout(1.0)
        sock2.sendto(frame, (host, int(port)))
        assert not _reply_count(sock2)
        assert emu.snapshot().signature_rejects == rejects + 1

        # A new stream that starts two minutes in the past: a frame recorded earlier, played back.
        recorder = mavlink.MAVLink(None, srcSystem=250, srcComponent=190)
        signing.install(recorder, KEY)
        recorder.signing.link_id = 9
        recorder.signing.timestamp = signing.now_timestamp() - 120 * 100_000
        sock2.sendto(mavlink.MAVLink_mission_request_list_message(1, 1, 0).pack(recorder), (host, int(port)))
        assert not _reply_count(sock2)
        assert emu.snapshot().signature_rejects == rejects + 2
        assert _answered(good)  # and the genuine client is unharmed by all this
        for c in (good, unsigned, wrong):
            c.close()
        sock.close()
        sock2.close()


def _reply_count(sock: socket.socket) -> bool:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    deadline = time.monotonic() + 1.5
    while time.monotonic() < deadline:
        try:
            data, _ = sock.recvfrom(4096)
        except OSError:
            return False
        for m in parser.parse_buffer(data) or []:
            if m.get_type() == "MISSION_COUNT":
                return True
    return False


def test_a_forged_future_timestamp_does_not_lock_out_the_genuine_stream(emulator):
    """pymavlink records a stream's timestamp before checking the signature; our check does not."""
    with emulator(speedup=5, signing_key=KEY) as emu:
        good = _client(emu, KEY, link_id=3)
        assert _answered(good)
        forger = mavlink.MAVLink(None, srcSystem=250, srcComponent=190)
        forger.signing.secret_key = OTHER
        forger.signing.sign_outgoing = True
        forger.signing.link_id = 3
        forger.signing.timestamp = signing.now_timestamp() + 10**12
        frame = mavlink.MAVLink_mission_request_list_message(1, 1, 0).pack(forger)
        host, port = emu.address.split(":")
        good.port.sendto(frame, (host, int(port)))  # from the genuine client's own address
        time.sleep(0.1)
        assert _answered(good)
        good.close()


def test_mavsurv_uploads_with_a_key_and_times_out_without(emulator, make_mission):
    m = make_mission()
    with emulator(speedup=5, signing_key=KEY) as emu:
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10, signing_key=KEY) as link:
            assert link.upload(m, verify=True).verified
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10,
                                 params=LinkParams(timeout_s=0.2, retries=1)) as link, \
                pytest.raises(LinkTimeout, match="no item request after MISSION_COUNT"):
            link.upload(m, verify=False)


def test_key_files_must_be_private_and_32_bytes(tmp_path):
    path = tmp_path / "key"
    signing.write_key_file(path, KEY)
    assert (path.stat().st_mode & 0o777) == 0o600 and signing.read_key_file(path) == KEY
    path.chmod(0o644)
    with pytest.raises(InputError, match=r"permissions 0644 let others read it; chmod 600"):
        signing.read_key_file(path)
    short = tmp_path / "short"
    short.write_bytes(b"x" * 16)
    short.chmod(0o600)
    with pytest.raises(InputError, match="expected 32 bytes"):
        signing.read_key_file(short)
    hexfile = tmp_path / "hex"
    hexfile.write_text(KEY.hex() + "\n")
    hexfile.chmod(0o600)
    assert signing.read_key_file(hexfile) == KEY
    assert signing.key_from_passphrase("correct horse battery staple") == KEY  # MAVProxy: sha256(passphrase)


def test_setup_signing_installs_a_key_on_the_vehicle(emulator):
    with emulator(speedup=5) as emu:
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
            key_id = setup_signing(link, KEY)
        assert key_id == signing.fingerprint(KEY)
        unsigned = _client(emu, None)
        assert not _answered(unsigned)
        good = _client(emu, KEY, link_id=4)
        assert _answered(good)
        unsigned.close()
        good.close()


def test_cli_signing_passphrase_and_key_file(emulator, make_mission, tmp_path):
    from mavsurv.mission import formats

    plan = tmp_path / "m.plan"
    formats.write(str(plan), make_mission())
    key = tmp_path / "vehicle.key"
    env = {k: v for k, v in os.environ.items() if not k.startswith("MAVSURV_")}

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "mavsurv", *args], capture_output=True, text=True,
                              timeout=60, env=env)

    p = run("signing", "keygen", str(key))
    assert p.returncode == 0 and "mode 0600" in p.stdout and len(key.read_bytes()) == 32
    assert run("signing", "keygen", str(key)).returncode == 2  # never overwrites a key
    with emulator(speedup=5, signing_key=signing.read_key_file(key)) as emu:
        p = run("upload", str(plan), "--udp", emu.address, "-q", "--signing-key", str(key))
        assert p.returncode == 0 and "verified" in p.stdout, p.stderr
        p = run("clear", "--udp", emu.address, "--signing-key", str(key))
        assert p.returncode == 0, p.stderr
        p = run("upload", str(plan), "--udp", emu.address, "-q", "--signing-key", str(key),
                "--signing-passphrase", "x")
        assert p.returncode == 2 and "not both" in p.stderr
        assert KEY.hex() not in p.stderr + p.stdout
    with emulator(speedup=5, signing_key=KEY) as emu:
        p = run("upload", str(plan), "--udp", emu.address, "-q", "--signing-passphrase",
                "correct horse battery staple")
        assert p.returncode == 0, p.stderr
        p = run("signing", "setup", "--udp", emu.address, "--signing-passphrase", "correct horse battery staple",
                "--new-key", str(key))
        assert p.returncode == 0 and "installed" in p.stdout, p.stderr
        p = run("download", "--udp", emu.address, "-o", str(tmp_path / "back.plan"), "-q", "--signing-key", str(key))
        assert p.returncode == 0, p.stderr
