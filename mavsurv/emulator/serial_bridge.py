"""A serial line in front of the emulator: bytes from a serial device (or a pseudo-terminal) go to
the emulator's UDP port, the emulator's datagrams go back down the line.

The emulator speaks UDP; a telemetry radio or USB link is a byte stream.  The
bridge is one thread with one UDP socket, so the emulator sees it as one peer
(and parses its stream with one parser, which reassembles frames split across
reads).  MAVLink frames stay intact because the emulator sends whole frames
per datagram and the bridge writes each datagram in full.

Test set-up (tests/link/test_serial.py): ``os.openpty()`` gives a master and a
slave end; the bridge holds the master, the ground station opens the slave's
path (``os.ttyname``) as a serial port.  On the command line,
``socat -d -d pty,raw,echo=0 pty,raw,echo=0`` makes such a pair and
``mavsurv emulate --serial /dev/pts/N`` attaches the emulator to one end.
The baud rate of a pseudo-terminal does not limit its speed.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import threading
import tty


class SerialBridge:
    """Forward between a serial file descriptor and an emulator at ``(host, port)`` (UDP).

    Args:
        fd: an open serial device or pseudo-terminal (master) file descriptor; not closed by the bridge
            unless ``own_fd``.
        emulator_addr: the emulator's UDP ``(host, port)``.
        own_fd: close ``fd`` on :meth:`stop`.
    """

    def __init__(self, fd: int, emulator_addr: tuple[str, int], *, own_fd: bool = False) -> None:
        self.fd = fd
        os.set_blocking(fd, False)
        self.emulator_addr = emulator_addr
        self.own_fd = own_fd
        family = socket.AF_INET6 if ":" in emulator_addr[0] else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        self._sock.connect(emulator_addr)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.bytes_in = 0
        self.bytes_out = 0

    @classmethod
    def open(cls, path: str, emulator_addr: tuple[str, int]) -> SerialBridge:
        """Open a serial device or pty end by path in raw mode (no echo, no line editing).

        Raises:
            OSError: it cannot be opened.
        """
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        try:
            if os.isatty(fd):
                tty.setraw(fd)
        except OSError:
            os.close(fd)
            raise
        return cls(fd, emulator_addr, own_fd=True)

    def start(self) -> SerialBridge:
        """Start forwarding in a background thread."""
        self._thread = threading.Thread(target=self._run, name="serial-bridge", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread; close the socket (and the fd if owned)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._sock.close()
        if self.own_fd:
            with contextlib.suppress(OSError):
                os.close(self.fd)

    def __enter__(self) -> SerialBridge:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        sock = self._sock
        sock_fd = sock.fileno()
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.fd, sock_fd], [], [], 0.1)
            except (OSError, ValueError):
                return
            if self.fd in ready:
                try:
                    data = os.read(self.fd, 4096)
                except BlockingIOError:
                    data = b""
                except OSError:  # the other end of a pty closed (EIO): wait for it to come back
                    data = b""
                    self._stop.wait(0.05)
                if data:
                    self.bytes_in += len(data)
                    with contextlib.suppress(OSError):
                        sock.send(data)
            if sock_fd in ready:
                try:
                    data = sock.recv(65535)
                except OSError:  # ICMP refused while the emulator is not up yet
                    continue
                self._write_all(data)

    def _write_all(self, data: bytes) -> None:
        view = memoryview(data)
        while view and not self._stop.is_set():
            try:
                n = os.write(self.fd, view)
            except OSError:
                # The line's buffer is full (nobody reads the other end) or it is closed: the rest
                # is lost, as on a radio link; the reader's parser skips the broken frame.
                return
            self.bytes_out += n
            view = view[n:]
