"""The web server: the page's files and one WebSocket per page, on aiohttp in its own thread.

The ground station's MAVLink loop never waits for a browser. It hands each new document to
:meth:`WebServer.publish` (thread-safe, returns at once); every page has its own sender task
and a one-document slot that a newer document overwrites, so a slow page skips documents and a
closed one is dropped, while the MAVLink side pays the same one ``json.dumps`` whatever the
number of pages. Replies to one page (errors, previews, recorded frames) go through a short
queue of its own.

What a page sends is parsed by :mod:`groundstation.web.protocol`; a malformed message gets
``{"type": "error"}`` back and reaches nothing else. Only pages served by this server may open
the WebSocket (the Origin must be this host): another site open in the same browser cannot
drive the swarm through it. Every asset comes from ``static/`` (no CDN; the Content Security
Policy forbids loading anything from elsewhere).
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TypedDict
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from groundstation.web import protocol

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).resolve().parent / "static"
CONTENT_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css",
                 ".svg": "image/svg+xml"}
CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
       "connect-src 'self'; frame-ancestors 'none'")
REPLIES_KEPT = 32  # per page: older replies are dropped if a page does not read them
WS_HEARTBEAT_S = 10.0  # a page that stops answering pings is closed
SEND_TIMEOUT_S = 10.0


class _Started(TypedDict, total=False):
    """What the server's thread reports once it listens, or why it could not."""

    address: tuple[str, int]
    error: OSError


class Face(Protocol):
    """What the server serves: the live ground station or a recording."""

    def hello(self) -> dict[str, Any]:
        """The first message to a new page (what does not change: mode, parameters)."""

    def request(self, page: int, req: protocol.Request) -> dict[str, Any] | None:
        """Act on a checked request of `page`; a reply now, or None (one comes later through
        :meth:`WebServer.send_to`). Called in a worker thread: it may take a while."""


@dataclass
class _Page:
    ws: web.WebSocketResponse
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    document: str | None = None
    replies: deque[str] = field(default_factory=lambda: deque(maxlen=REPLIES_KEPT))


class WebServer:
    def __init__(self, face: Face) -> None:
        self.face = face
        self._pages: dict[int, _Page] = {}
        self._ids = itertools.count(1)
        self._latest: str | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._thread: threading.Thread | None = None
        self.address: tuple[str, int] | None = None
        self.pages_served = 0
        self.errors_sent = 0
        self.sender_failures = 0  # pages whose sender task failed (each also logged)
        self._files = {p.name: p for p in STATIC_DIR.iterdir() if p.suffix in CONTENT_TYPES}

    # -- life cycle ------------------------------------------------------------------------
    def start(self, host: str, port: int) -> tuple[str, int]:
        """Listen on (host, port) (port 0: any free one); OSError if it cannot."""
        loop = asyncio.new_event_loop()
        started: _Started = {}
        ready = threading.Event()

        def main() -> None:
            asyncio.set_event_loop(loop)
            try:
                started["address"] = loop.run_until_complete(self._listen(host, port))
            except OSError as exc:
                started["error"] = exc
                ready.set()
                return
            ready.set()
            loop.run_forever()
            loop.run_until_complete(self._shutdown())
            loop.close()

        self._loop = loop
        self._thread = threading.Thread(target=main, name="gcs-web", daemon=True)
        self._thread.start()
        ready.wait()
        if "error" in started:
            self._thread.join()
            raise started["error"]
        self.address = started["address"]
        return started["address"]

    async def _listen(self, host: str, port: int) -> tuple[str, int]:
        app = web.Application()
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/ws", self._websocket)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, host, port, reuse_address=True)
        try:
            await site.start()
        except OSError:
            await self._runner.cleanup()
            raise
        sock = site._server.sockets[0]  # type: ignore[union-attr]  # set once the site started
        addr = sock.getsockname()
        return str(addr[0]), int(addr[1])

    async def _shutdown(self) -> None:
        for page in list(self._pages.values()):
            # A page whose connection already broke cannot be closed cleanly, and nobody is
            # left to tell: shutting down goes on with the others.
            with contextlib.suppress(Exception):
                await page.ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    def stop(self) -> None:
        if self._loop is not None and self._thread is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(10.0)

    # -- from the ground station (any thread) ----------------------------------------------
    def publish(self, document: dict[str, Any]) -> None:
        """The new state for every page (returns at once; older unsent states are dropped)."""
        self._call(self._set_latest, json.dumps(document, separators=(",", ":")))

    def send_to(self, page: int, reply: dict[str, Any]) -> None:
        self._call(self._queue_reply, page, json.dumps(reply, separators=(",", ":")))

    def _call(self, fn: Callable[..., None], *args: Any) -> None:
        if self._loop is not None and not self._loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop is shutting down
                self._loop.call_soon_threadsafe(fn, *args)

    @property
    def page_count(self) -> int:
        return len(self._pages)

    @property
    def pending_bytes(self) -> int:
        """What waits to be sent to all pages (at most one document each, and a few
        replies): what a slow page can cost."""
        return sum(len(p.document or "") + sum(map(len, p.replies))
                   for p in list(self._pages.values()))

    # -- in the server's loop --------------------------------------------------------------
    def _set_latest(self, text: str) -> None:
        self._latest = text
        for page in self._pages.values():
            page.document = text
            page.wake.set()

    def _queue_reply(self, page_id: int, text: str) -> None:
        page = self._pages.get(page_id)
        if page is not None:
            page.replies.append(text)
            page.wake.set()

    def _headers(self) -> dict[str, str]:
        return {"Content-Security-Policy": CSP, "Cache-Control": "no-cache",
                "X-Content-Type-Options": "nosniff"}

    async def _index(self, request: web.Request) -> web.StreamResponse:
        self.pages_served += 1
        return web.FileResponse(STATIC_DIR / "index.html", headers={
            **self._headers(), "Content-Type": CONTENT_TYPES[".html"]})

    async def _static(self, request: web.Request) -> web.StreamResponse:
        path = self._files.get(request.match_info["name"])  # only the files shipped
        if path is None:
            raise web.HTTPNotFound(text="no such file")
        return web.FileResponse(path, headers={**self._headers(),
                                               "Content-Type": CONTENT_TYPES[path.suffix]})

    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        origin = request.headers.get("Origin")
        if origin is not None and urlsplit(origin).netloc != request.host:
            raise web.HTTPForbidden(text=f"origin {origin} is not this ground station")
        ws = web.WebSocketResponse(heartbeat=WS_HEARTBEAT_S,
                                   max_msg_size=4 * protocol.MAX_MESSAGE_BYTES)
        await ws.prepare(request)
        page_id = next(self._ids)
        page = _Page(ws)
        page.replies.append(json.dumps({**self.face.hello(), "page": page_id}))
        page.document = self._latest
        page.wake.set()
        self._pages[page_id] = page
        sender = asyncio.ensure_future(self._sender(page))
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    await self._on_text(page_id, msg.data)
                elif msg.type == WSMsgType.BINARY:
                    self._error(page_id, "binary messages are not understood: send JSON text")
                elif msg.type == WSMsgType.ERROR:
                    break
        finally:
            del self._pages[page_id]
            sender.cancel()
            try:
                await sender
            except asyncio.CancelledError:
                pass  # cancelled just above: the page went away
            except Exception as exc:  # a failed sender must not take the server down: told
                self.sender_failures += 1
                log.warning("web page %d: sending stopped: %s: %s", page_id,
                            type(exc).__name__, exc)
        return ws

    def _error(self, page_id: int, text: str) -> None:
        self.errors_sent += 1
        self._queue_reply(page_id, json.dumps({"type": "error", "error": text}))

    async def _on_text(self, page_id: int, text: str) -> None:
        try:
            req = protocol.parse(text)
        except protocol.ProtocolError as exc:
            self._error(page_id, str(exc))
            return
        loop = asyncio.get_running_loop()
        reply = await loop.run_in_executor(None, self.face.request, page_id, req)
        if reply is not None:
            self._queue_reply(page_id, json.dumps(reply, separators=(",", ":")))

    async def _sender(self, page: _Page) -> None:
        """Replies first, then the newest document; never more than one document behind.
        A page that takes SEND_TIMEOUT_S to take one message is closed."""
        try:
            while not page.ws.closed:
                await page.wake.wait()
                page.wake.clear()
                while page.replies:
                    await asyncio.wait_for(page.ws.send_str(page.replies.popleft()),
                                           SEND_TIMEOUT_S)
                if page.document is not None:
                    text, page.document = page.document, None
                    await asyncio.wait_for(page.ws.send_str(text), SEND_TIMEOUT_S)
        except (TimeoutError, ConnectionError):
            await page.ws.close()
