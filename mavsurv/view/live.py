"""The live watch server (aiohttp): the page, a WebSocket of snapshots, and optional controls.

Routes: ``GET /`` the page, ``GET /state.json`` one snapshot, ``GET /ws`` a
WebSocket that pushes a snapshot every ``1 / rate_hz`` seconds, and, only when a
controller is given, ``POST /control/{action}`` (``pause``, ``resume``, ``rtl``,
``goto-item``; form fields ``sysid`` and ``seq``).  With a token every request,
the WebSocket included, must carry it (``?token=`` or ``Authorization: Bearer``),
else it gets 403.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import ipaddress
import json
import socket
import threading
import time
from collections.abc import Awaitable, Callable
from typing import Any

from aiohttp import WSMsgType, web

from mavsurv.errors import InputError
from mavsurv.view.tracker import Tracker

#: ``controller(action, sysid, seq) -> result line``; raises to refuse (its message is shown).
Controller = Callable[[str, int, int], str]


def check_bind(host: str, allow_remote: bool) -> None:
    """Refuse a non-loopback HTTP address without ``--allow-remote``.

    Raises:
        InputError: one line naming the address.
    """
    try:
        addrs = {str(info[4][0]) for info in socket.getaddrinfo(host, None)}
    except socket.gaierror as exc:
        raise InputError(f"--http {host}: cannot resolve: {exc.strerror}") from None
    loopback = all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addrs)
    if not loopback and not allow_remote:
        raise InputError(f"--http {host} is not a loopback address: the page would be open to the network; "
                         "add --allow-remote (a token is then required on every request)")


class LiveServer:
    """The web side of ``mavsurv watch``.

    Args:
        page_html: the page served at ``/``.
        tracker: the state, fed by the monitor's thread (guarded by ``lock``).
        lock: guards ``tracker``.
        token: required on every request when set.
        rate_hz: snapshots pushed per second on each WebSocket.
        controller: runs a control action; None = no control routes at all.
    """

    def __init__(self, page_html: str, tracker: Tracker, lock: threading.Lock, *, token: str | None = None,
                 rate_hz: float = 10.0, controller: Controller | None = None) -> None:
        if not 0 < rate_hz <= 50:
            raise ValueError(f"rate_hz={rate_hz} not understood.")
        self.page_html = page_html
        self.tracker = tracker
        self.lock = lock
        self.token = token
        self.period_s = 1.0 / rate_hz
        self.controller = controller
        self.app = web.Application(middlewares=[self._auth])
        self.app.add_routes([web.get("/", self._index), web.get("/state.json", self._state), web.get("/ws", self._ws)])
        if controller is not None:
            self.app.add_routes([web.post("/control/{action}", self._control)])

    @web.middleware
    async def _auth(self, request: web.Request,
                    handler: Callable[[web.Request], Awaitable[web.StreamResponse]]) -> web.StreamResponse:
        if self.token is not None:
            given = request.query.get("token") or request.headers.get("Authorization", "").removeprefix("Bearer ")
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                return web.Response(status=403, text="mavsurv watch: a valid token is required\n")
        return await handler(request)

    def snapshot(self) -> dict[str, Any]:
        """The tracker's state now."""
        with self.lock:
            return self.tracker.snapshot(time.monotonic())

    async def _index(self, _request: web.Request) -> web.Response:
        return web.Response(text=self.page_html, content_type="text/html",
                            headers={"Cache-Control": "no-store", "X-Content-Type-Options": "nosniff"})

    async def _state(self, _request: web.Request) -> web.Response:
        return web.json_response(self.snapshot())

    async def _ws(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)

        async def drain() -> None:  # the page sends nothing; read so that a close is noticed
            async for msg in ws:
                if msg.type == WSMsgType.ERROR:
                    return

        reader = asyncio.create_task(drain())
        try:
            while not ws.closed:
                await ws.send_str(json.dumps(self.snapshot(), separators=(",", ":")))
                await asyncio.sleep(self.period_s)
        except (ConnectionResetError, RuntimeError):  # the page went away mid-send
            pass
        finally:
            reader.cancel()
        return ws

    async def _control(self, request: web.Request) -> web.Response:
        assert self.controller is not None
        action = request.match_info["action"]
        form = await request.post()
        try:
            sysid = int(str(form.get("sysid", "")))
            seq = int(str(form.get("seq", "0") or 0))
        except ValueError:
            return web.Response(status=400, text="sysid and seq must be whole numbers\n")
        if action not in ("pause", "resume", "rtl", "goto-item") or not 1 <= sysid <= 255 or seq < 0:
            return web.Response(status=400, text=f"{action} for vehicle {sysid} not understood\n")
        try:
            line = await asyncio.get_running_loop().run_in_executor(None, self.controller, action, sysid, seq)
        except Exception as exc:  # a refusal or a link failure is shown on the page
            return web.Response(status=502, text=f"vehicle {sysid}: {action} failed: {exc}\n")
        return web.Response(text=line + "\n")


def serve(server: LiveServer, host: str, port: int, ready: Callable[[str], None],
          stop: threading.Event | None = None) -> None:
    """Serve until ``stop`` is set or Ctrl-C; ``ready(url)`` once listening (port 0 = a free one)."""

    async def main() -> None:
        runner = web.AppRunner(server.app, access_log=None, handle_signals=False)
        await runner.setup()
        site = web.TCPSite(runner, host, port)
        try:
            await site.start()
        except OSError as exc:
            await runner.cleanup()
            raise InputError(f"--http {host}:{port}: cannot listen: {exc.strerror or exc}") from None
        sockets = getattr(site._server, "sockets", None) or []  # the bound port when 0 was asked for
        bound = sockets[0].getsockname()[1] if sockets else port
        shown = f"[{host}]" if ":" in host else host
        ready(f"http://{shown}:{bound}/")
        try:
            while stop is None or not stop.is_set():
                await asyncio.sleep(0.2)
        finally:
            with contextlib.suppress(Exception):
                await runner.cleanup()

    asyncio.run(main())
