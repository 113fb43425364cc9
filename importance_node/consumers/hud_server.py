"""The HUD's web server: one page, its script, and a WebSocket on the same port.

Built on ``websockets`` (asyncio API): plain HTTP GETs for ``/`` and ``/hud.js`` are
answered from ``process_request`` with the files shipped in ``hud_static/`` (no CDN, no
external request), ``/ws`` upgrades to the WebSocket. The asyncio loop runs in its own
thread; :meth:`HudServer.send` may be called from any thread (ROS callbacks) and pushes
a message to every connected page without waiting (``websockets.broadcast``: a slow page
cannot hold up the node).
"""

from __future__ import annotations

import asyncio
import http
import threading
import time
from collections.abc import Callable
from importlib import resources
from typing import Any

from websockets.asyncio.server import Server, ServerConnection, broadcast, serve
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from importance_node.consumers.hud_frames import encode

STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/hud.js": ("hud.js", "text/javascript; charset=utf-8"),
}
WS_PATH = "/ws"
START_TIMEOUT_S = 10.0


def static_files() -> dict[str, tuple[bytes, str]]:
    """URL path -> (body, content type) of the page's files, read once from the package."""
    folder = resources.files("importance_node.consumers") / "hud_static"
    return {path: ((folder / name).read_bytes(), kind) for path, (name, kind) in STATIC.items()}


def _response(status: http.HTTPStatus, body: bytes, kind: str) -> Response:
    headers = Headers([("Content-Type", kind), ("Content-Length", str(len(body))),
                       ("Cache-Control", "no-store"), ("Connection", "close")])  # fmt: skip
    return Response(status.value, status.phrase, headers, body)


class HudServer:
    """Serve the page on ``host:port`` (port 0 = any free one; see :attr:`port`)."""

    def __init__(self, host: str, port: int, greeting: Callable[[], list[str]]) -> None:
        """:param greeting: messages for a page that just connected (called in the loop)."""
        self._files = static_files()
        self._greeting = greeting
        self._loop = asyncio.new_event_loop()
        self._clients: set[ServerConnection] = set()
        self._server: Server | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(host, port), daemon=True,
                                        name="hud-server")  # fmt: skip
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise RuntimeError(f"HUD server did not start on {host}:{port}")
        if self._error is not None:
            raise OSError(f"cannot serve the HUD on {host}:{port}: {self._error}")
        assert self._server is not None
        address = self._server.sockets[0].getsockname()
        self.host: str = str(address[0])
        self.port: int = int(address[1])

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    @property
    def clients(self) -> int:
        return len(self._clients)

    async def _serve(self, host: str, port: int) -> Server:
        return await serve(self._handler, host, port, process_request=self._http,
                           compression=None, max_size=2**16)  # fmt: skip

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(self._serve(host, port))
        except Exception as err:  # reported by the constructor, in the caller's thread
            self._error = err
            self._ready.set()
            return
        self._ready.set()
        self._loop.run_forever()
        self._server.close()
        self._loop.run_until_complete(self._server.wait_closed())
        self._loop.close()

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        if request.path == WS_PATH:
            return None  # the WebSocket handshake goes on
        path = request.path.split("?", 1)[0]
        if path in self._files:
            body, kind = self._files[path]
            return _response(http.HTTPStatus.OK, body, kind)
        return _response(http.HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")

    async def _handler(self, connection: ServerConnection) -> None:
        self._clients.add(connection)
        try:
            for text in self._greeting():
                await connection.send(text)
            await connection.wait_closed()  # the page only listens
        finally:
            self._clients.discard(connection)

    def send(self, text: str) -> None:
        """Push ``text`` to every page (thread-safe, never blocks on a page)."""
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._broadcast, text)

    def send_stamped(self, message: dict[str, Any], key: str = "sent_ms") -> None:
        """Push ``message`` with ``message[key]`` = the wall-clock time [ms] at which the
        loop encodes and writes it (the page's latency breakdown); thread-safe like :meth:`send`.
        ``message`` must not be changed by the caller afterwards."""
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._broadcast_stamped, message, key)

    def every(self, period_s: float, callback: Callable[[], None]) -> None:
        """Call ``callback`` every ``period_s`` in the server's loop thread, from now until
        :meth:`close` (an exception is logged by asyncio and the next call still comes)."""

        def tick() -> None:
            self._loop.call_later(period_s, tick)
            callback()

        self._loop.call_soon_threadsafe(tick)

    def _broadcast(self, text: str) -> None:
        broadcast(self._clients, text)

    def _broadcast_stamped(self, message: dict[str, Any], key: str) -> None:
        message[key] = time.time() * 1e3
        broadcast(self._clients, encode(message))

    def close(self) -> None:
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5.0)
