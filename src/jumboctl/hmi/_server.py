"""The HMI's HTTP server: uvicorn with the connection limits a control room needs.

    Limits(...)                      the numbers (defaults below; docs/hmi_api.md)
    make_server(app, limits, ...)    a uvicorn.Server running ``app`` with them
    bind_socket(host, port)          the listening socket (backlog 2048)
    EstopListener(sock, handle)      the e-stop's own port, on its own thread and event loop

uvicorn's h11 protocol holds a fresh connection that sends nothing forever (its keep-alive
timer starts only after a first response, and any byte cancels it), and its
``limit_concurrency`` counts those idle connections, so a flood of them makes every request
503, the e-stop included. `protocol_class` subclasses uvicorn's H11Protocol so that:

- a connection must complete its request headers within ``header_timeout_s`` of opening (or
  of its last response): a byte at a time does not extend it (slowloris), the connection is
  closed at the deadline;
- connections without a request in progress (waiting for headers, or kept alive between
  requests) are at most ``max_idle``: beyond, the one idle the longest is closed, so a new
  connection (the e-stop's) always gets in and open files stay bounded;
- uvicorn's own ``limit_concurrency`` is not used: requests in progress and open WebSockets
  are limited by the app (jumboctl.hmi._app, which always lets the e-stop through).

WebSocket messages are limited to ``ws_message`` bytes by the websockets protocol itself
(``ws_max_size``: a larger frame is refused from its header, close 1009, before its payload
is read).

A flood of connects (an attacker re-opening each connection the server closes, ~1500 a
second on loopback) keeps the server's event loop busy accepting and closing, and every
request on it waits its turn. So the e-stop has a port of its own as well
(`EstopListener`, `jumboctl serve --estop-port`, by default the HMI's port + 1): its own
thread, its own event loop, its own few connections; it serves ``POST
/api/v1/commands/estop`` only, with the same Host, token and origin checks, and the e-stop
it requests never waits on a queue (RigService.request_estop).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import threading
from collections import OrderedDict
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

from jumboctl.hmi._auth import canonical_host


@dataclass(frozen=True)
class Limits:
    """How much the HMI server takes from its clients (bytes, seconds, counts)."""

    header_timeout_s: float = 5.0  # complete request headers within this of connecting
    keep_alive_s: float = 5.0  # an idle kept-alive connection is closed after this
    max_idle: int = 256  # connections without a request in progress; the oldest is closed
    max_requests: int = 128  # HTTP requests in progress at once (the e-stop is never refused)
    max_websockets: int = 128  # open WebSockets at once
    command_body: int = 16 * 2**10  # bytes of a command's (or any non-plan request's) body
    plan_body: int = 8 * 2**20  # bytes of an uploaded drill plan
    ws_message: int = 64 * 2**10  # bytes of one WebSocket message from a client
    body_idle_s: float = 5.0  # longest wait for the next piece of a request body
    body_total_s: float = 10.0  # longest time to receive a whole (non-plan) request body
    plan_total_s: float = 60.0  # longest time to receive an uploaded plan


class _Idle:
    """The connections of one server without a request in progress, oldest first."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.conns: OrderedDict[Any, None] = OrderedDict()

    def add(self, proto: Any) -> None:
        self.conns.pop(proto, None)
        self.conns[proto] = None
        while len(self.conns) > self.limit:
            old, _ = self.conns.popitem(last=False)
            old._close_idle()

    def discard(self, proto: Any) -> None:
        self.conns.pop(proto, None)


def protocol_class(limits: Limits) -> type[H11Protocol]:
    """uvicorn's H11Protocol with a header deadline and the idle-connection bound of
    ``limits`` (module docstring); one class per server (it holds that server's idle set)."""
    idle = _Idle(limits.max_idle)

    class HMIProtocol(H11Protocol):
        _deadline: asyncio.TimerHandle | None = None

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self._wait_headers(limits.header_timeout_s)

        def _wait_headers(self, timeout: float) -> None:
            self._cancel_deadline()
            self._deadline = self.loop.call_later(timeout, self._close_idle)
            idle.add(self)

        def _cancel_deadline(self) -> None:
            if self._deadline is not None:
                self._deadline.cancel()
                self._deadline = None

        def _close_idle(self) -> None:
            """The deadline passed, or the connection was idle the longest: close it."""
            self._cancel_deadline()
            idle.discard(self)
            if self.transport is not None and not self.transport.is_closing():
                self.transport.close()

        def _busy(self) -> None:
            self._cancel_deadline()
            idle.discard(self)

        def handle_events(self) -> None:
            super().handle_events()
            if self.cycle is not None and not self.cycle.response_complete:
                self._busy()  # the request headers are in: a request is in progress

        def handle_websocket_upgrade(self, event: Any) -> None:
            self._busy()  # the WebSocket protocol takes the connection over
            super().handle_websocket_upgrade(event)

        def on_response_complete(self) -> None:
            if not self.transport.is_closing():
                self._wait_headers(limits.keep_alive_s)  # before: a pipelined request clears it
            super().on_response_complete()

        def connection_lost(self, exc: Exception | None) -> None:
            self._busy()
            super().connection_lost(exc)

    return HMIProtocol


#: connections the kernel queues for accept() (bind_socket)
LISTEN_BACKLOG = 2048
#: connections asyncio accepts in one turn of the event loop: a flood of connects is taken
#: in small bites between the other connections' events (asyncio uses the listen backlog)
ACCEPT_BATCH = 16


class _Server(uvicorn.Server):
    """uvicorn.Server whose listening sockets keep the kernel's long queue (LISTEN_BACKLOG)
    while asyncio accepts ACCEPT_BATCH connections a turn (it re-listens with its backlog)."""

    async def startup(self, sockets: list[socket.socket] | None = None) -> None:
        await super().startup(sockets)
        for s in sockets or ():
            with contextlib.suppress(OSError):
                s.listen(LISTEN_BACKLOG)


def make_server(app: Any, limits: Limits | None = None, *, log_level: str = "warning",
                **extra: Any) -> uvicorn.Server:  # fmt: skip
    """A uvicorn server for ``app`` with ``limits`` (the h11 protocol of `protocol_class`,
    WebSocket messages at most ``limits.ws_message`` bytes, pings every 5 s, connections
    accepted ACCEPT_BATCH a turn of the event loop)."""
    lim = limits or Limits()
    cfg = uvicorn.Config(
        app, http=protocol_class(lim), ws="websockets-sansio", log_level=log_level,
        backlog=ACCEPT_BATCH,
        access_log=False, ws_max_size=lim.ws_message,
        ws_ping_interval=5.0, ws_ping_timeout=5.0,
        ws_per_message_deflate=False,  # loopback / LAN: compression would only cost CPU
        timeout_keep_alive=max(1, int(lim.keep_alive_s)), **extra,
    )  # fmt: skip
    return _Server(cfg)


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host`` (any spelling, canonical_host) and ``port`` (0: any
    free port); connections wait in its backlog of 2048 until the server accepts them."""
    h = canonical_host(host)
    fam = socket.AF_INET6 if ":" in h else socket.AF_INET
    sock = socket.socket(fam, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((h, port))
    sock.listen(LISTEN_BACKLOG)
    return sock


#: handle(method, path, headers by lower-case name, peer) -> (HTTP status, JSON answer)
EstopHandler = Callable[[str, str, dict[str, str], tuple[str, int]],
                        Awaitable[tuple[int, dict[str, Any]]]]  # fmt: skip


class EstopListener:
    """The e-stop's own port (module docstring): a thread with its own asyncio loop, serving
    one request per connection with h11 (headers at most 8 KiB within ``header_timeout_s``,
    a body of at most 1 KiB, which is not used); at most ``max_conns`` connections at once,
    the oldest closed for a new one. ``handle`` decides and acts (jumboctl.hmi._app)."""

    def __init__(self, sock: socket.socket, handle: EstopHandler, *,
                 header_timeout_s: float = 2.0, max_conns: int = 32) -> None:  # fmt: skip
        self.sock = sock
        self.handle = handle
        self.header_timeout_s = header_timeout_s
        self.max_conns = max_conns
        self.port: int = sock.getsockname()[1]
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._conns: OrderedDict[asyncio.StreamWriter, None] = OrderedDict()

    def start(self) -> None:
        """Serve on the thread ``jumboctl-estop`` until stop()."""
        self._thread = threading.Thread(target=self._run, name="jumboctl-estop", daemon=True)
        self._thread.start()
        self._ready.wait(10.0)

    def stop(self) -> None:
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._loop.stop)
        if self._thread is not None:
            self._thread.join(5.0)
        self.sock.close()

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        server = loop.run_until_complete(
            asyncio.start_server(self._serve, sock=self.sock, backlog=256, limit=8192)
        )
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            server.close()
            for w in list(self._conns):
                w.transport.abort()
            loop.run_until_complete(asyncio.sleep(0))
            loop.close()

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._conns[writer] = None
        while len(self._conns) > self.max_conns:
            old, _ = self._conns.popitem(last=False)
            old.transport.abort()
        try:
            await asyncio.wait_for(self._one(reader, writer), self.header_timeout_s + 5.0)
        except (TimeoutError, OSError, h11.ProtocolError):
            pass
        finally:
            self._conns.pop(writer, None)
            writer.close()

    async def _one(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        conn = h11.Connection(h11.SERVER, max_incomplete_event_size=8192)
        req = None
        body = 0
        t_end = asyncio.get_running_loop().time() + self.header_timeout_s
        while True:
            ev = conn.next_event()
            if ev is h11.NEED_DATA:
                left = t_end - asyncio.get_running_loop().time()
                data = await asyncio.wait_for(reader.read(4096), max(0.0, left))
                conn.receive_data(data)
                continue
            if isinstance(ev, h11.Request):
                req = ev
                t_end += 2.0  # the body's time
            elif isinstance(ev, h11.Data):
                body += len(ev.data)
                if body > 1024:
                    await self._reply(writer, conn, 413, {"detail": "body larger than 1 KiB"})
                    return
            elif isinstance(ev, h11.EndOfMessage | h11.ConnectionClosed):
                break
        if req is None:
            return
        headers: dict[str, str] = {}
        for k, v in req.headers:
            headers.setdefault(k.decode("latin-1").lower(), v.decode("latin-1"))
        peer = writer.get_extra_info("peername") or ("?", 0)
        status, answer = await self.handle(req.method.decode("ascii", "replace"),
                                           req.target.decode("ascii", "replace"), headers,
                                           (str(peer[0]), int(peer[1])))  # fmt: skip
        await self._reply(writer, conn, status, answer)

    async def _reply(self, writer: asyncio.StreamWriter, conn: h11.Connection, status: int,
                     answer: dict[str, Any]) -> None:  # fmt: skip
        body = json.dumps(answer).encode()
        head = [("content-type", "application/json"), ("content-length", str(len(body))),
                ("connection", "close"), ("cache-control", "no-store"),
                ("x-content-type-options", "nosniff")]  # fmt: skip
        with contextlib.suppress(h11.LocalProtocolError):
            writer.write(conn.send(h11.Response(status_code=status, headers=head)))
            writer.write(conn.send(h11.Data(data=body)))
            writer.write(conn.send(h11.EndOfMessage()))
        with contextlib.suppress(OSError):
            await writer.drain()
