"""The HMI's HTTP server: uvicorn with the connection limits a control room needs.

    Limits(...)                      the numbers (defaults below; docs/hmi_api.md)
    make_server(app, limits, ...)    a uvicorn.Server running ``app`` with them
    bind_socket(host, port)          the listening socket (backlog 2048)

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
"""

from __future__ import annotations

import asyncio
import socket
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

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
    body_total_s: float = 60.0  # longest time to receive one whole request body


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


def make_server(app: Any, limits: Limits | None = None, *, log_level: str = "warning",
                **extra: Any) -> uvicorn.Server:  # fmt: skip
    """A uvicorn server for ``app`` with ``limits`` (the h11 protocol of `protocol_class`,
    WebSocket messages at most ``limits.ws_message`` bytes, pings every 5 s)."""
    lim = limits or Limits()
    cfg = uvicorn.Config(
        app, http=protocol_class(lim), ws="websockets-sansio", log_level=log_level,
        access_log=False, ws_max_size=lim.ws_message,
        ws_ping_interval=5.0, ws_ping_timeout=5.0,
        ws_per_message_deflate=False,  # loopback / LAN: compression would only cost CPU
        timeout_keep_alive=max(1, int(lim.keep_alive_s)), **extra,
    )  # fmt: skip
    return uvicorn.Server(cfg)


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host`` (any spelling, canonical_host) and ``port`` (0: any
    free port); connections wait in its backlog of 2048 until the server accepts them."""
    h = canonical_host(host)
    fam = socket.AF_INET6 if ":" in h else socket.AF_INET
    sock = socket.socket(fam, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((h, port))
    sock.listen(2048)
    return sock
