"""The HMI server under the attacks of issue 19 (a live uvicorn server on loopback, raw sockets
and the `websockets` client library): each attack is refused cheaply, the server keeps
serving, and an e-stop sent during the attack is served and taken by the rig. No timings are
asserted (benchmarks/bench_hmi.py --attacks measures the e-stop latency)."""

from __future__ import annotations

import json
import logging
import socket
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from contextlib import ExitStack, closing
from typing import Any

import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect as ws_connect

from jumboctl.hmi._app import estop_request
from jumboctl.hmi._server import EstopListener, Limits, bind_socket

from .conftest import OP_TOKEN, TOKENS, VIEW_TOKEN, Server, wait

OP = {"Authorization": f"Bearer {OP_TOKEN}"}
MB = 2**20


def _http(url: str, path: str, body: dict[str, Any] | None = None,
          headers: dict[str, str] | None = None) -> tuple[int, Any]:  # fmt: skip
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"{url}/api/v1/{path}", data=data,
                                 headers={"Content-Type": "application/json", **(headers or OP)},
                                 method="GET" if body is None else "POST")  # fmt: skip
    try:
        with urllib.request.urlopen(req, timeout=20) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"null")


def _armed(s: Server) -> None:
    """The rig out of safe stop (reset), so that an e-stop has something to stop."""
    assert _http(s.url, "commands/reset", {})[0] == 200
    assert wait(lambda: s.service.snapshot_data["state"] != "safe_stop")


def _estop_is_served(s: Server, headers: dict[str, str] | None = None) -> None:
    """The server still answers a read, and an e-stop is accepted and taken by the rig."""
    code, st = _http(s.url, "status", headers=headers)
    assert code == 200 and st["running"]
    code, ack = _http(s.url, "commands/estop", {}, headers)
    assert code == 200 and ack["accepted"], ack
    assert wait(lambda: s.service.snapshot_data["state"] == "safe_stop")
    assert s.service.running
    # the runtime is another process: no attack on the server makes it miss a tick
    assert s.service.diagnostics()["overruns"] == 0, s.service.diagnostics()


def _raw(url: str) -> socket.socket:
    host, port = url.removeprefix("http://").split(":")
    return socket.create_connection((host, int(port)), timeout=20)


def _read_reply(sock: socket.socket) -> tuple[int, bytes]:
    """The status and head of an HTTP reply; then waits for the server to close."""
    buf = b""
    while b"\r\n\r\n" not in buf:
        chunk = sock.recv(65536)
        if not chunk:
            break
        buf += chunk
    status = int(buf.split(b" ", 2)[1])
    return status, buf


def _closed_by_server(sock: socket.socket) -> bool:
    """True once the server has closed the connection (EOF or reset; within the socket's
    timeout)."""
    try:
        while sock.recv(65536):
            pass
    except (ConnectionResetError, BrokenPipeError):
        return True
    except TimeoutError:
        return False
    return True


class _Errors(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@pytest.fixture
def hmi(live_server: Callable[..., Server]) -> Iterator[Callable[..., Server]]:
    """A live HMI with tokens; the server's log (uvicorn, asyncio) must stay free of errors
    and tracebacks whatever the attack (a disconnect is no error). The rig at speed 1: its
    watchdog deadline is the rig's own, 60 ms (at speed 5 it is 12 ms, which on CI's two shared
    cores tests the machine, not the process structure)."""
    errors = _Errors()
    loggers = [logging.getLogger(n) for n in ("uvicorn.error", "asyncio")]

    def make(**kw: Any) -> Server:
        kw.setdefault("speed", 1.0)  # the rig's own 60 ms deadline (3 supervision periods)
        s = live_server(plan=None, tokens=TOKENS, **kw)
        for lg in loggers:  # after uvicorn has configured its logging
            lg.addHandler(errors)
        return s

    yield make
    for lg in loggers:
        lg.removeHandler(errors)
    bad = [r for r in errors.records if r.levelno >= logging.ERROR or r.exc_info]
    assert not bad, [r.getMessage() for r in bad]


def test_a_large_body_is_refused_before_it_is_read(hmi: Callable[..., Server]) -> None:
    s = hmi()
    _armed(s)
    # no token, 50 MB announced: 401 from the headers, the connection closed, the body unread
    with closing(_raw(s.url)) as c:
        c.sendall(b"POST /api/v1/commands/reset HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n" % (50 * MB))
        c.sendall(b"[" * 65536)
        status, head = _read_reply(c)
        assert status == 401 and b"connection: close" in head.lower()
        assert _closed_by_server(c)
    # a viewer's token: 403 (its role), also before the body
    with closing(_raw(s.url)) as c:
        c.sendall(b"POST /api/v1/commands/pump_start HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Authorization: Bearer %s\r\nContent-Length: %d\r\n\r\n"
                  % (VIEW_TOKEN.encode(), 50 * MB))  # fmt: skip
        assert _read_reply(c)[0] == 403
    # an operator's token and 12 MB announced: 413 from the Content-Length alone
    with closing(_raw(s.url)) as c:
        c.sendall(b"POST /api/v1/commands/reset HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Authorization: Bearer %s\r\nContent-Length: %d\r\n\r\n"
                  % (OP_TOKEN.encode(), 12 * MB))  # fmt: skip
        status, head = _read_reply(c)
        assert status == 413 and b"connection: close" in head.lower()
    # no Content-Length (chunked): counted while it arrives, 413 past 16 KiB
    with closing(_raw(s.url)) as c:
        c.sendall(b"PUT /api/v1/plan HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Authorization: Bearer %s\r\nTransfer-Encoding: chunked\r\n\r\n"
                  % OP_TOKEN.encode())  # fmt: skip
        chunk = b"x" * 65536
        refused_early = False
        try:
            for _ in range(200):  # 12.5 MB, more than the plan's 8 MiB
                c.sendall(b"%x\r\n%s\r\n" % (len(chunk), chunk))
            c.sendall(b"0\r\n\r\n")
        except OSError:  # the server answered and closed while this was still sending
            refused_early = True
        try:
            status, _ = _read_reply(c)
            assert status == 413
        except (OSError, IndexError):  # the reset took the answer with it
            assert refused_early
    _estop_is_served(s)


def test_a_large_websocket_message_is_refused(hmi: Callable[..., Server]) -> None:
    s = hmi()
    _armed(s)
    ws_url = s.url.replace("http://", "ws://") + "/api/v1/ws"
    with ws_connect(ws_url, max_size=None) as ws:
        ws.send(json.dumps({"type": "hello", "token": VIEW_TOKEN}))
        assert json.loads(ws.recv(10))["type"] == "welcome"
        with pytest.raises(ConnectionClosed) as ei:
            ws.send("[" * (12 * MB))
            for _ in range(400):  # 20 s of status messages at most; an answer fails the test
                assert json.loads(ws.recv(10))["type"] == "status"
        # closed by the server: 1009 (message too big), or cut before the close frame arrived
        assert ei.value.rcvd is None or ei.value.rcvd.code == 1009
    # a binary first message and a deep nesting: refused in words, nobody crashes
    with ws_connect(ws_url) as ws:
        ws.send(b"\x00\x01binary")
        with pytest.raises(ConnectionClosed) as ei:
            ws.recv(10)
        assert ei.value.rcvd is not None and ei.value.rcvd.code == 4400
    _estop_is_served(s)


def test_an_idle_connection_flood_cannot_block_the_estop(hmi: Callable[..., Server]) -> None:
    lim = Limits(header_timeout_s=2.0, max_idle=64)
    s = hmi(limits=lim)
    _armed(s)
    with ExitStack() as stack:
        idle = [stack.enter_context(closing(_raw(s.url))) for _ in range(300)]
        slow = stack.enter_context(closing(_raw(s.url)))
        slow.sendall(b"GET /api/v1/status HTTP/1.1\r\n")  # slowloris: headers never end
        _estop_is_served(s)  # 300 idle connections > max_idle: the oldest were closed
        for _ in range(4):  # a byte now and then does not extend the header deadline
            time.sleep(0.5)
            try:
                slow.sendall(b"X-Pad: 1\r\n")
            except OSError:
                break
        for c in (*idle[-8:], slow):  # closed at the header deadline, the server's doing
            c.settimeout(20.0)
            assert _closed_by_server(c)
        assert _http(s.url, "status")[0] == 200


def test_a_websocket_flood_beyond_the_limit(hmi: Callable[..., Server]) -> None:
    lim = Limits(max_websockets=8)
    s = hmi(limits=lim)
    _armed(s)
    ws_url = s.url.replace("http://", "ws://") + "/api/v1/ws"
    with ExitStack() as stack:
        socks = [stack.enter_context(ws_connect(ws_url)) for _ in range(lim.max_websockets)]
        for ws in socks:
            ws.send(json.dumps({"type": "hello", "token": VIEW_TOKEN}))
            assert json.loads(ws.recv(10))["type"] == "welcome"
        for _ in range(4):  # beyond the limit: refused at the handshake
            with pytest.raises(InvalidStatus) as ei:
                stack.enter_context(ws_connect(ws_url))
            assert ei.value.response.status_code == 503
        _estop_is_served(s)
        _armed(s)
        # the e-stop through a socket already open works too
        socks[0].send(json.dumps({"type": "command", "id": 1, "name": "estop", "args": {}}))
        m = json.loads(socks[0].recv(10))
        while m["type"] == "status":
            m = json.loads(socks[0].recv(10))
        assert (m["type"], m["id"], m["accepted"]) == ("ack", 1, True)
        assert wait(lambda: s.service.snapshot_data["state"] == "safe_stop")


def test_requests_in_progress_are_bounded_but_never_the_estop(
    hmi: Callable[..., Server],
) -> None:
    lim = Limits(max_requests=4, body_idle_s=30.0)
    s = hmi(limits=lim)
    _armed(s)
    with ExitStack() as stack:
        for _ in range(lim.max_requests):  # requests whose bodies never come
            c = stack.enter_context(closing(_raw(s.url)))
            c.sendall(b"POST /api/v1/commands/reset HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                      b"Authorization: Bearer %s\r\nContent-Length: 100\r\n\r\n"
                      % OP_TOKEN.encode())  # fmt: skip
        assert wait(lambda: s.server.server_state.tasks and len(s.server.server_state.tasks)
                    >= lim.max_requests)  # fmt: skip
        assert _http(s.url, "status")[0] == 503  # busy: beyond the limit
        code, ack = _http(s.url, "commands/estop", {})
        assert code == 200 and ack["accepted"]
        assert wait(lambda: s.service.snapshot_data["state"] == "safe_stop")


def _listener(s: Server) -> EstopListener:
    gate = s.server.config.app.state.gate
    lst = EstopListener(bind_socket("127.0.0.1", 0),
                        lambda m, p, h, peer: estop_request(gate, m, p, h, peer))  # fmt: skip
    lst.start()
    return lst


def _post(url: str, headers: dict[str, str], body: bytes = b"{}",
          method: str = "POST") -> tuple[int, Any]:  # fmt: skip
    req = urllib.request.Request(url, data=body if method == "POST" else None, method=method,
                                 headers=headers)  # fmt: skip
    try:
        with urllib.request.urlopen(req, timeout=20) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"null")


def test_the_estop_port_serves_the_estop_through_a_flood(hmi: Callable[..., Server]) -> None:
    s = hmi(limits=Limits(max_idle=64))
    lst = _listener(s)
    try:
        base = f"http://127.0.0.1:{lst.port}"
        url = f"{base}/api/v1/commands/estop"
        vw = {"Authorization": f"Bearer {VIEW_TOKEN}"}
        assert _post(url, {})[0] == 401
        assert _post(url, {"Authorization": "Bearer nope-nope-nope-nope"})[0] == 401
        assert _post(f"{base}/api/v1/commands/reset", {**OP})[0] == 404  # the e-stop only
        assert _post(url, vw, method="GET")[0] == 405
        assert _post(url, {**vw, "Host": "rebind.example"})[0] == 400
        assert _post(url, {**vw, "Origin": "http://evil.example"})[0] == 403
        assert _post(url, vw, body=b"x" * 2000)[0] == 413
        _armed(s)
        with ExitStack() as stack:  # the HMI's port flooded with idle connections
            for _ in range(300):
                stack.enter_context(closing(_raw(s.url)))
            code, ack = _post(url, vw)
            assert code == 200 and ack["accepted"] and ack["command"] == "estop"
            assert wait(lambda: s.service.snapshot_data["state"] == "safe_stop")
            with ExitStack() as flood:  # and the e-stop's port too: the newest get in
                for _ in range(100):
                    flood.enter_context(closing(_raw(base)))
                _armed(s)
                assert _post(url, vw)[0] == 200
                assert wait(lambda: s.service.snapshot_data["state"] == "safe_stop")
        texts = [r["text"] for r in _http(s.url, "log?limit=1000")[1]["records"]]
        assert any("e-stop port" in t and "no valid token" in t for t in texts)
    finally:
        lst.stop()


def test_a_500_hole_plan_upload_does_not_stall_the_rig(hmi: Callable[..., Server]) -> None:
    """The plan is parsed, solved and sequenced in the worker process (in the background): during
    the upload the runtime keeps its ticks and an e-stop is served (the runtime starts without
    a plan, so its first round is built here: nothing it imports may hold the GIL for long)."""
    import threading

    from jumboctl.hmi._load import big_plan_json

    s = hmi()
    _armed(s)
    data = big_plan_json(500)
    box: dict[str, Any] = {}

    def upload() -> None:
        req = urllib.request.Request(f"{s.url}/api/v1/plan?format=json", data=data,
                                     headers={**OP, "Content-Type": "application/json"},
                                     method="PUT")  # fmt: skip
        try:
            with urllib.request.urlopen(req, timeout=300) as r:
                box["reply"] = (r.status, json.loads(r.read()))
        except urllib.error.HTTPError as exc:
            box["reply"] = (exc.code, exc.read())

    th = threading.Thread(target=upload)
    th.start()
    time.sleep(0.5)  # the upload is in the worker now
    _estop_is_served(s)
    th.join(300)
    code, body = box["reply"]
    assert code == 200 and body["holes"] == 500, box["reply"]
    assert wait(lambda: s.service.plan_view()["plan_id"] == "BIG-500")
    assert s.service.diagnostics()["overruns"] == 0, s.service.diagnostics()


def test_a_body_that_does_not_come_is_given_up(hmi: Callable[..., Server]) -> None:
    s = hmi(limits=Limits(body_idle_s=0.5))
    with closing(_raw(s.url)) as c:  # headers, then 10 of the 100 bytes announced, then nothing
        c.sendall(b"POST /api/v1/commands/acknowledge HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Authorization: Bearer %s\r\nContent-Length: 100\r\n\r\n{\"code\": "
                  % OP_TOKEN.encode())  # fmt: skip
        status, head = _read_reply(c)
        assert status == 408 and b"connection: close" in head.lower()
        assert _closed_by_server(c)
    _armed(s)
    _estop_is_served(s)
