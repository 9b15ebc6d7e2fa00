"""The HMI's HTTP API, WebSocket status stream and operator page (FastAPI; API version 1).

Routes (OpenAPI at /api/v1/openapi.json, the API's page at /api/docs, served from this
server: Swagger UI from the fastapi-offline package, nothing from the network):

    GET  /api/v1/info | status | alarms | plan | log | diagnostics
    POST /api/v1/commands/<name>       one route per command (jumboctl.hmi._commands)
    WS   /api/v1/ws                    hello -> welcome, then status at stream_hz; commands
    GET  /                             the operator page (jumboctl/hmi/static)

Security (jumboctl.hmi._auth): bearer tokens with roles; a viewer may only read and press the
e-stop; every other command needs the operator role, and the motion commands an active,
enabled rig (the program refuses them otherwise, and nothing moves).

`_Guard`, a pure ASGI layer outside everything else, decides from the request line and the
headers alone, before one byte of a body is read: the Host header must be one the server
answers to (against DNS rebinding onto loopback); the token must be valid (401) and of the
role the route needs (403); a browser's Origin must be the page's own or one given with
--allow-origin (403); a body may be 16 KiB (a plan 8 MiB): a larger Content-Length is 413 at
once, and a body is counted as it arrives (413 when it passes the limit, 408 when it comes
too slowly). A refused request is answered with ``Connection: close``, so an unread body is
never read. At most 128 requests in progress and 128 WebSockets (503 beyond), the e-stop
never refused; the connection-level limits are jumboctl.hmi._server's.

Commands are rate-limited per client (token bucket: per token holder; an anonymous client
per connection on loopback, per address from the network; the stops are exempt) and
recorded in the status memory with who sent them, refusals and 401s included: a repeated
record (a flood of refusals, a held-down e-stop) is written once per second with the count
of its repeats. The WebSocket's token travels in its
first message, never in a URL, and no secret is logged.
"""

import asyncio
import contextlib
import itertools
import json
import time
from collections.abc import AsyncIterator
from importlib import resources
from typing import Annotated, Any

from fastapi import Depends, FastAPI, HTTPException, Request, WebSocket
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ValidationError

import jumboctl
from jumboctl.hmi._auth import (
    Identity,
    RateLimiter,
    Role,
    Throttle,
    TokenStore,
    canonical_host,
    check_allow_hosts,
    is_loopback,
    is_wildcard,
)
from jumboctl.hmi._commands import COMMANDS, UNLIMITED
from jumboctl.hmi._server import Limits
from jumboctl.hmi._service import CommandError, RigService

API = 1
PREFIX = f"/api/v{API}"
#: the page loads nothing but its own files and talks only to its own server
_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
)
#: Swagger UI styles its elements inline; its scripts and data are still this server's
_CSP_DOCS = _CSP.replace("style-src 'self'", "style-src 'self' 'unsafe-inline'")
_SECURITY_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"cache-control", b"no-store"),
]
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1", "[::1]")


class AckOut(BaseModel):
    """A command's answer: accepted or refused by the rig, with the reason."""

    command: str
    accepted: bool
    reason: str = ""
    move_id: int | None = None


def _one_line(exc: ValidationError | RequestValidationError) -> str:
    parts = []
    for e in exc.errors():
        loc = ".".join(str(x) for x in e.get("loc", ()) if x not in ("body",))
        parts.append(f"{loc or 'body'}: {e.get('msg', 'invalid')}")
    return "; ".join(parts)


def _record(svc: RigService, source: str, text: str) -> None:
    """An event (kind ``command``) into the status memory; never waits (the one place the app
    writes the memory itself)."""
    svc.submit(lambda s: s.log_event("command", source, text))


def _info(svc: RigService, who: Identity) -> dict[str, Any]:
    """GET /api/v1/info: the rig, its actuators and joints, the speed, and the caller."""
    i = svc.info()
    return {
        "api": API, "version": jumboctl.__version__, "rig": i["rig"],
        "actuators": i["actuators"], "joints": i["joints"], "speed": i["speed"],
        "supervision_period_s": i["supervision_period_s"], "role": who.role.value,
        "name": who.name, "station": who.station, "deadman_s": i["deadman_s"],
        "stream_hz": svc.cfg.stream_hz, "control_timeout_s": i["control_timeout_s"],
    }  # fmt: skip


def _boom_geometry(svc: RigService) -> dict[str, Any]:
    """GET /api/v1/boom/geometry: the runtime's rig data set (its name from /info's config)
    read here for its ``boom`` key, that boom's chain and shapes (jumboctl.boom.urdf's
    geometry_view). One boom today, in its own base frame B: the frame of the plan view's
    ``collar_base_m``. The TOML is read directly: importing jumboctl.rig (the control
    program, python-control) would cost this process seconds (the runtime validated it)."""
    from pathlib import Path

    from jumboctl._config import load_toml
    from jumboctl.boom import load_boom
    from jumboctl.boom.urdf import geometry_view

    info = svc.info()
    if info.get("carrier"):
        return _carrier_geometry(info["carrier"])
    rig = str((info.get("config") or {}).get("rig") or svc.cfg.rig)
    path = Path(rig)
    if not path.suffix and not path.exists():  # a bundled name, as jumboctl.rig.load_rig
        path = Path(jumboctl.__file__).parent / "rig" / "data" / f"{rig}.toml"
    name = load_toml(path).get("boom", "default")
    boom = load_boom(None if name == "default" else name)
    return {
        "frame": "the base frame B of boom 0 (x toward the face, y left, z up, at the boom "
                 "pivot): the frame of the plan view's collar_base_m / toe_base_m",
        "joint_values": "status snapshot: q_measured (7, rad | m) and travel_measured_m "
                        "(the drill_travel joint); a status with a list 'booms' gives boom i's "
                        "in booms[i]",
        "booms": [geometry_view(boom, "boom")],
    }  # fmt: skip


def _carrier_geometry(car: dict[str, Any]) -> dict[str, Any]:
    """GET /api/v1/boom/geometry of a carrier runtime (its info's ``carrier`` block): every
    boom's chain and shapes placed by its mount, and the carrier body box, all in boom 0's base
    frame B0 (the plan view's frame): boom i's base_T = T_B0<-R · T_R<-Bi."""
    import numpy as np

    from jumboctl.boom import load_boom
    from jumboctl.boom.urdf import geometry_view

    booms = car["booms"]
    T0inv = np.linalg.inv(np.asarray(booms[0]["base_T"], float))
    views = []
    for b in booms:
        name = b["boom"]
        model = load_boom(None if name == "default" else name)
        views.append(geometry_view(model, b["name"], T0inv @ np.asarray(b["base_T"], float)))
    body = car.get("body")
    body_view = None
    if body:
        T = T0inv.copy()
        T[:3, 3] = T0inv[:3, :3] @ np.asarray(body["center_m"], float) + T0inv[:3, 3]
        body_view = {"size_m": list(body["size_m"]), "T": T.tolist()}
    return {
        "frame": "the base frame B of boom 0 (x toward the face, y left, z up, at its pivot): "
                 "the frame of the plan view's collar_base_m / toe_base_m; each boom placed "
                 "by its mount on the carrier",
        "joint_values": "status snapshot: booms[i].q_measured (7, rad | m) and "
                        "booms[i].travel_measured_m (the drill_travel joint) for boom i",
        "carrier": {"name": car["name"], "body": body_view,
                    "floor_z_m": float(T0inv[2, 3])},
        "booms": views,
    }  # fmt: skip


class _Gate:
    """Authentication, origin check, rate limits and the throttled records (shared by HTTP
    and WebSocket)."""

    def __init__(self, svc: RigService, tokens: TokenStore | None, limits: Limits) -> None:
        self.svc = svc
        self.limits = limits
        self.tokens = tokens or TokenStore()
        anon = svc.cfg.anonymous
        if anon == "auto":
            anon = None if len(self.tokens) else "operator"
        self.anonymous = None if anon is None else Identity("anonymous", Role(anon))
        if svc.cfg.cab:  # a cab kiosk on loopback: the anonymous client is the cab's operator
            self.anonymous = Identity("cab", Role.OPERATOR, "cab")
        self.origins = {o.rstrip("/") for o in svc.cfg.allow_origins}
        self.limiter = RateLimiter(svc.cfg.command_rate, svc.cfg.command_burst)
        # a held jog refreshes 10 times a second: its own bucket, not the commands'
        self.jog_limiter = RateLimiter(40.0, 40.0)
        self.read_limiter = RateLimiter(100.0, 200.0)
        self.records = Throttle(lambda src, text: _record(svc, src, text))
        self.estops = Throttle(lambda src, text: _record(svc, src, text), max_keys=256)
        hosts = {*LOOPBACK_HOSTS, *check_allow_hosts(svc.cfg.allow_hosts)}
        bound = canonical_host(svc.cfg.host)
        if not is_loopback(bound) and not is_wildcard(bound):
            hosts.add(f"[{bound}]" if ":" in bound else bound)  # a wildcard: --allow-host only
        self.hosts = frozenset(hosts)
        self.requests = 0  # HTTP requests in progress
        self.websockets = 0  # open WebSockets

    def allow(self, name: str, bucket: str) -> bool:
        """The rate limit of command ``name`` for a client's bucket (stops never limited)."""
        if name in UNLIMITED:
            return True
        if name == "jog":
            return self.jog_limiter.allow(bucket)
        return self.limiter.allow(bucket)

    def identify(self, token: str | None) -> Identity | None:
        if token:
            return self.tokens.authenticate(token)
        return self.anonymous

    def bucket(self, who: Identity, peer: str, conn: str) -> str:
        """The rate-limit key: a token holder's name; an anonymous client's connection
        (``conn``) on loopback, where every client is its own (the cab's page, its scripts),
        and its address (``peer``) from the network (a new connection is no new bucket)."""
        if who.name != "anonymous":
            return who.source
        return f"{who.source}@{conn if is_loopback(peer) else peer}"

    def host_ok(self, host: str | None) -> bool:
        if not host:
            return False
        h = host.strip().lower()
        name = h[: h.index("]") + 1] if h.startswith("[") and "]" in h else h.partition(":")[0]
        return name.rstrip(".") in self.hosts

    def origin_ok(self, origin: str | None, host: str | None) -> bool:
        if origin is None:  # not a browser (a script, a SCADA client): the token decides
            return True
        o = origin.rstrip("/")
        if o in self.origins:
            return True
        return host is not None and o in (f"http://{host}", f"https://{host}")

    def log_refusal(self, who: str, text: str) -> None:
        """A refused command into the status memory (never waits): every one is on record,
        a repeat within a second as a count on the next line (Throttle)."""
        self.records.note(f"{who}|{text}", who, text)

    def log_unauthenticated(self, peer: str, what: str) -> None:
        """A request or socket without a valid token (401), per peer address, throttled."""
        self.records.note(f"401|{peer}", f"hmi:{peer}(no token)",
                          f"{what}: refused (no valid token)")  # fmt: skip

    async def estop(self, who: Identity, args: BaseModel, client: str,
                    bucket: str) -> dict[str, Any]:  # fmt: skip
        """An e-stop: never refused, never waiting in a queue. The first of a client's second
        is executed and recorded as a command; a repeat within that second is counted (one
        record a second with the count) and requested past the queue again, unless the
        newest status (at most half a second old) shows the rig in safe stop already, the
        state an e-stop brings: then it is in effect and is not requested once more."""
        if self.estops.note(bucket, who.source, "estop: accepted", write_first=False):
            return await self.svc.aexecute("estop", args, who, client)
        _seq, t_wall, data, _text = self.svc.snapshot
        if data.get("state") != "safe_stop" or abs(time.time() - t_wall) > 0.5:
            self.svc.request_estop(f"e-stop ({who.source})")
        return {"command": "estop", "accepted": True, "move_id": None,
                "reason": "e-stop requested (repeated within 1 s: counted)"}  # fmt: skip

    def flush(self) -> None:
        self.records.flush()
        self.estops.flush()


async def estop_request(gate: _Gate, method: str, path: str, headers: dict[str, str],
                        peer: tuple[str, int]) -> tuple[int, dict[str, Any]]:  # fmt: skip
    """One request to the e-stop listener (jumboctl.hmi._server.EstopListener): the same
    Host, token and origin checks as the API, then the e-stop (`_Gate.estop`); returns the
    HTTP status and the JSON answer. Only ``POST /api/v1/commands/estop`` is served there."""
    if path != f"{PREFIX}/commands/estop":
        return 404, {"detail": f"only POST {PREFIX}/commands/estop is served on this port"}
    if method != "POST":
        return 405, {"detail": "method not allowed: POST"}
    if not gate.host_ok(headers.get("host")):
        return 400, {"detail": "Invalid host header"}
    tok = _bearer(headers.get("authorization"))
    who = None if tok is False else gate.identify(tok)
    if who is None:
        gate.log_unauthenticated(peer[0], f"POST {_printable(path)} (e-stop port)")
        return 401, {"detail": "a valid token is needed (Authorization: Bearer <token>)"}
    origin = headers.get("origin")
    if not gate.origin_ok(origin, headers.get("host")):
        gate.log_refusal(who.source, "estop: refused (origin)")
        return 403, {"detail": f"origin {origin!r} not allowed"}
    bucket = gate.bucket(who, peer[0], f"estop:{peer[0]}:{peer[1]}")
    return 200, await gate.estop(who, COMMANDS["estop"][0](), f"estop-port:{who.name}", bucket)


def _http_reply(status: int, detail: str, close: bool = True) -> tuple[dict, dict]:
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
               *_SECURITY_HEADERS]  # fmt: skip
    if close:
        headers.append((b"connection", b"close"))
    return ({"type": "http.response.start", "status": status, "headers": headers},
            {"type": "http.response.body", "body": body, "more_body": False})  # fmt: skip


class _RefusedError(Exception):
    def __init__(self, status: int, detail: str) -> None:
        self.status, self.detail = status, detail


class _Guard:
    """The pure ASGI layer in front of the app (module docstring): Host, token, role, origin,
    request and WebSocket counts, and the body limit, all before a body is read."""

    def __init__(self, app: Any, gate: _Gate) -> None:
        self.app = app
        self.gate = gate

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        kind = scope["type"]
        if kind == "http":
            await self._http(scope, receive, send)
        elif kind == "websocket":
            await self._websocket(scope, receive, send)
        else:
            await self.app(scope, receive, send)

    async def _websocket(self, scope: dict, receive: Any, send: Any) -> None:
        g = self.gate
        headers = _headers(scope)
        refuse = None
        if not g.host_ok(headers.get("host")):
            refuse = (400, "Invalid host header")
        elif g.websockets >= g.limits.max_websockets:
            refuse = (503, f"at most {g.limits.max_websockets} WebSockets at once")
        if refuse is not None:
            await receive()  # websocket.connect
            if "websocket.http.response" in scope.get("extensions", {}):
                start, body = _http_reply(*refuse)
                await send({**start, "type": "websocket.http.response.start"})
                await send({**body, "type": "websocket.http.response.body"})
            else:
                await send({"type": "websocket.close", "code": 1013 if refuse[0] == 503 else 1008})
            return
        g.websockets += 1
        try:
            await self.app(scope, receive, send)
        finally:
            g.websockets -= 1

    async def _http(self, scope: dict, receive: Any, send: Any) -> None:
        g = self.gate
        path: str = scope["path"]
        method: str = scope["method"]
        is_estop = path == f"{PREFIX}/commands/estop"
        started = False

        async def send_h(msg: dict) -> None:
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
                have = {k.lower() for k, _ in msg.get("headers", [])}
                extra = [(k, v) for k, v in _SECURITY_HEADERS if k not in have]
                if b"content-security-policy" not in have:
                    csp = _CSP_DOCS if path.startswith("/api/docs") else _CSP
                    extra.append((b"content-security-policy", csp.encode()))
                msg = {**msg, "headers": [*msg.get("headers", []), *extra]}
            await send(msg)

        if not is_estop and g.requests >= g.limits.max_requests:
            await self._refuse(send, 503, f"busy: more than {g.limits.max_requests} requests "
                               "at once; retry")  # fmt: skip
            return
        g.requests += 1
        try:
            try:
                body = await self._check(scope, receive, path, method)
            except _RefusedError as r:
                await self._refuse(send, r.status, r.detail)
                return
            replayed = False

            async def replay() -> dict:
                nonlocal replayed
                if not replayed:
                    replayed = True
                    return {"type": "http.request", "body": body, "more_body": False}
                return await receive()

            await self.app(scope, replay, send_h)
        except OSError:  # the client went away mid-answer: nothing to answer, nothing to log
            if not started:
                raise
        finally:
            g.requests -= 1

    async def _refuse(self, send: Any, status: int, detail: str) -> None:
        start, body = _http_reply(status, detail)
        with contextlib.suppress(OSError):
            await send(start)
            await send(body)

    async def _check(self, scope: dict, receive: Any, path: str, method: str) -> bytes:
        """Host, token, role and origin from the headers, then the body within its limit
        (returned); _RefusedError otherwise."""
        g = self.gate
        headers = _headers(scope)
        if not g.host_ok(headers.get("host")):
            raise _RefusedError(400, "Invalid host header")
        state = scope.setdefault("state", {})
        peer = scope.get("client") or ("?", 0)
        api = path.startswith(f"{PREFIX}/") and path != f"{PREFIX}/openapi.json"
        limit, total = g.limits.command_body, g.limits.body_total_s
        if api:
            tok = _bearer(headers.get("authorization"))
            who = None if tok is False else g.identify(tok)
            if who is None:
                g.log_unauthenticated(str(peer[0]), f"{method} {_printable(path)}")
                if tok is False:
                    raise _RefusedError(401, "Authorization header must be 'Bearer <token>'")
                raise _RefusedError(401, "a valid token is needed (Authorization: Bearer <token>)")
            state["identity"] = who
            state["source"] = who.source
            state["bucket"] = g.bucket(who, str(peer[0]), f"{peer[0]}:{peer[1]}")
            name = None
            if method == "POST" and path.startswith(f"{PREFIX}/commands/"):
                name = path.rsplit("/", 1)[-1]
                need = COMMANDS[name][1] if name in COMMANDS else None
            elif method == "PUT" and path == f"{PREFIX}/plan":
                name, need = "plan", "operator"
                limit, total = g.limits.plan_body, g.limits.plan_total_s
            if name is not None and need is not None:
                origin = headers.get("origin")
                if not g.origin_ok(origin, headers.get("host")):
                    g.log_refusal(who.source, f"{name}: refused (origin)")
                    raise _RefusedError(403, f"origin {origin!r} not allowed")
                if need == "operator" and who.role != Role.OPERATOR:
                    g.log_refusal(who.source, f"{name}: refused (viewer)")
                    raise _RefusedError(403, f"{name}: needs the operator role (you are "
                                   f"{who.role.value})")  # fmt: skip
        return await self._body(receive, headers, limit, total)

    async def _body(self, receive: Any, headers: dict[str, str], limit: int,
                    total: float) -> bytes:  # fmt: skip
        """The request body, at most ``limit`` bytes, each piece within body_idle_s and the
        whole within ``total`` s."""
        lim = self.gate.limits
        cl = headers.get("content-length")
        if cl is not None:
            if not cl.strip().isdigit():
                raise _RefusedError(400, f"Content-Length {cl[:20]!r} is not a number")
            if int(cl) > limit:
                raise _RefusedError(413, f"body of {int(cl)} bytes: larger than {limit} bytes")
        data = bytearray()
        t_end = time.monotonic() + total
        while True:
            wait = min(lim.body_idle_s, t_end - time.monotonic())
            try:
                msg = await asyncio.wait_for(receive(), max(0.0, wait))
            except TimeoutError:
                raise _RefusedError(408, "the request body came too slowly") from None
            if msg["type"] == "http.disconnect":
                raise _RefusedError(400, "the client went away")
            data += msg.get("body", b"")
            if len(data) > limit:
                raise _RefusedError(413, f"body larger than {limit} bytes")
            if not msg.get("more_body", False):
                return bytes(data)


def _printable(text: str, n: int = 80) -> str:
    """A client's text as it may go into a record: at most n characters, printable only."""
    return "".join(c if c.isprintable() else "?" for c in text[:n])


def _headers(scope: dict) -> dict[str, str]:
    """The request headers by lower-case name (the first of a repeated name)."""
    out: dict[str, str] = {}
    for k, v in scope.get("headers", ()):
        out.setdefault(k.decode("latin-1").lower(), v.decode("latin-1"))
    return out


def _bearer(h: str | None) -> str | bool | None:
    """The token of an Authorization header; None without one; False if it is not
    'Bearer <token>'."""
    if not h:
        return None
    scheme, _, tok = h.partition(" ")
    if scheme.lower() != "bearer" or not tok.strip():
        return False
    return tok.strip()


class _HMIApp(FastAPI):
    """FastAPI with `_Guard` outside its whole middleware stack (errors included)."""

    guard_gate: _Gate

    def build_middleware_stack(self) -> Any:
        return _Guard(super().build_middleware_stack(), self.guard_gate)


_DOCS_HTML = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>jumboctl HMI API</title>
<link rel="icon" href="/api/docs/assets/favicon.png">
<link rel="stylesheet" href="/api/docs/assets/swagger-ui.css"></head>
<body><div id="swagger-ui"></div>
<script src="/api/docs/assets/swagger-ui-bundle.js"></script>
<script src="/api/docs/init.js"></script></body></html>
"""
_DOCS_JS = (
    f'window.ui = SwaggerUIBundle({{url: "{PREFIX}/openapi.json", dom_id: "#swagger-ui", '
    "deepLinking: true, validatorUrl: null});\n"
)


def create_app(svc: RigService, tokens: TokenStore | None = None,
               limits: Limits | None = None) -> FastAPI:  # fmt: skip
    """The FastAPI application for a rig service (module docstring); ``limits`` the body,
    message and count limits (jumboctl.hmi._server.Limits; the defaults if None)."""
    lim = limits or Limits()
    gate = _Gate(svc, tokens, lim)

    @contextlib.asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        async def flusher() -> None:  # the counts of repeated records, once a period ends
            while True:
                await asyncio.sleep(0.25)
                gate.flush()

        task = asyncio.create_task(flusher())
        try:
            yield
        finally:
            task.cancel()
            gate.flush()

    app = _HMIApp(
        title="jumboctl HMI",
        version=f"{API}.0 (jumboctl {jumboctl.__version__})",
        description="Operator HMI of the jumboctl rig: status, commands, alarms, plan, log.",
        openapi_url=f"{PREFIX}/openapi.json",
        docs_url=None,
        redoc_url=None,
        lifespan=lifespan,
    )
    app.guard_gate = gate
    app.state.service = svc
    app.state.gate = gate

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        name = request.url.path.rsplit("/", 1)[-1]
        who = request.scope.get("state", {}).get("source", "unknown")
        text = f"{name}: refused (invalid: {_one_line(exc)})"
        gate.log_refusal(who, text)
        return JSONResponse({"detail": f"{name}: {_one_line(exc)}"}, status_code=422)

    async def reader(request: Request) -> Identity:  # the dependency of every route
        st = request.scope.get("state", {})
        who = st.get("identity")
        if who is None:  # the guard authenticates every /api/v1 request; this is a backstop
            raise HTTPException(401, "a valid token is needed (Authorization: Bearer <token>)")
        if request.method == "GET" and not gate.read_limiter.allow(st["bucket"]):
            raise HTTPException(429, "rate limit: 100 reads/s (bursts of 200) per client")
        return who

    Who = Annotated[Identity, Depends(reader)]
    geometry: dict[str, dict[str, Any]] = {}  # GET /boom/geometry, built on its first call

    # ---- reads ----------------------------------------------------------------------------
    @app.get(f"{PREFIX}/info", tags=["status"])
    async def info(who: Who) -> dict[str, Any]:
        """The rig, its actuators and joints, the speed, and who you are (role, station)."""
        return _info(svc, who)

    @app.get(f"{PREFIX}/status", tags=["status"])
    async def status(who: Who) -> dict[str, Any]:
        """The latest status snapshot (what the WebSocket streams), with its sequence number
        and wall time."""
        seq, wall, data, _ = svc.snapshot
        return {"seq": seq, "t_wall": wall, "data": data, "running": svc.running}

    @app.get(f"{PREFIX}/alarms", tags=["status"])
    async def alarms(who: Who) -> dict[str, Any]:
        """The alarm list (priority, state, text, action, first-out)."""
        return {"alarms": svc.snapshot_data.get("alarms", [])}

    @app.get(f"{PREFIX}/plan", tags=["plan"])
    async def plan(who: Who) -> dict[str, Any]:
        """The loaded drill plan: holes in the face (tunnel) and boom base frames."""
        return svc.plan_view()

    @app.get(f"{PREFIX}/boom/geometry", tags=["status"])
    async def boom_geometry(who: Who) -> dict[str, Any]:
        """The boom(s) as the page's 3D view draws them (static; read once): per boom its
        joint chain (origin, axis, type, limits: the URDF's, jumboctl.boom.urdf), its primitive
        shapes and its base transform in the view frame; the joint values are the status
        snapshot's (``q_measured``, ``travel_measured_m`` for the joint ``drill_travel``). A
        carrier runtime: every boom placed by its mount in boom 0's base frame, the carrier
        body and the floor (``carrier``), boom i's joints in the snapshot's ``booms[i]``."""
        if "geometry" not in geometry:
            geometry["geometry"] = await asyncio.to_thread(_boom_geometry, svc)
        return geometry["geometry"]

    @app.get(f"{PREFIX}/mwd", tags=["mwd"])
    async def mwd(who: Who) -> dict[str, Any]:
        """Measure while drilling: the round's drilled holes, each with its summary (samples,
        rate in Hz, depth, mean penetration rate, peak pressures, as-drilled end point)."""
        return svc.mwd_index()

    @app.get(f"{PREFIX}/mwd/{{hole_id}}", tags=["mwd"])
    async def mwd_hole(who: Who, hole_id: str) -> dict[str, Any]:
        """A drilled hole's MWD log: the columns (jumboctl.plan.mwd.MWD_FIELDS, SI; null for
        a value not measured), their units, the end point, status and reason."""
        from jumboctl.plan.mwd import PHASES, UNITS

        h = await asyncio.to_thread(svc.mwd_hole, hole_id)
        if h is None:
            raise HTTPException(404, f"no MWD for hole {_printable(hole_id)!r} in this round")
        cols = {k: [None if x != x else x for x in v.tolist()] for k, v in h.columns.items()}
        return {"hole_id": h.hole_id, "status": h.status, "reason": h.reason,
                "end_point_m": None if h.end_point is None else h.end_point.tolist(),
                "rate_hz": h.rate_hz(), "units": UNITS, "phases": list(PHASES),
                "columns": cols}  # fmt: skip

    @app.put(f"{PREFIX}/plan", tags=["plan"])
    async def put_plan(request: Request, who: Who, format: str = "xml") -> dict[str, Any]:
        """Load a drill plan (operator): the request body is an IREDES DRPPlan XML, a JSON or a
        CSV plan (``format`` = xml | json | csv), at most 8 MiB; refused while a round runs."""
        if format not in ("xml", "json", "csv"):
            raise HTTPException(422, f"format: {format!r}; allowed: xml, json, csv")
        if not gate.limiter.allow(request.scope["state"]["bucket"]):
            gate.log_refusal(who.source, "plan: refused (rate)")
            raise HTTPException(429, "rate limit")
        data = await request.body()  # read by the guard already, within its limit
        try:  # parsed and prepared in the plan worker (IK and LKH take 0.1-2 s)
            return await svc.aload_plan(data, format, who)
        except CommandError as exc:
            gate.log_refusal(who.source, f"plan: refused ({exc.detail})")
            raise HTTPException(exc.status, exc.detail) from None

    @app.get(f"{PREFIX}/log", tags=["status"])
    async def log(who: Who, limit: int = 100) -> dict[str, Any]:
        """The newest events of this run from the status memory (commands, safety, modes)."""
        if not 1 <= limit <= 1000:
            raise HTTPException(422, f"limit: {limit} outside 1..1000")
        return {"records": await asyncio.to_thread(svc.read_log, limit)}

    @app.get(f"{PREFIX}/diagnostics", tags=["status"])
    async def diagnostics(who: Who, last: int | None = None) -> dict[str, Any]:
        """The control loop's scan time and lateness (jitter) over the last ``last`` ticks
        (default 4096), overruns, clients."""
        if last is not None and not 1 <= last <= 4096:
            raise HTTPException(422, f"last: {last} outside 1..4096")
        return svc.diagnostics(last)

    # ---- commands ---------------------------------------------------------------------------
    async def run_command(request: Request, name: str, args: BaseModel,
                          who: Identity) -> dict[str, Any]:  # fmt: skip
        # the token, role and origin were checked by the guard, before the body was read
        bucket = request.scope["state"]["bucket"]
        client = f"http:{who.name}"
        if name == "estop":
            return await gate.estop(who, args, client, bucket)
        if not gate.allow(name, bucket):
            gate.log_refusal(who.source, f"{name}: refused (rate)")
            raise HTTPException(
                429, f"rate limit: {svc.cfg.command_rate:g} commands/s "
                f"(bursts of {svc.cfg.command_burst:g}) per client",
            )  # fmt: skip
        try:
            return await svc.aexecute(name, args, who, client)
        except CommandError as exc:
            raise HTTPException(exc.status, exc.detail) from None

    def _route(name: str, model: type[BaseModel]) -> None:
        async def handler(request: Request, who: Who,
                          body: model = None) -> dict[str, Any]:  # type: ignore[valid-type]  # fmt: skip
            if body is None:  # no body: only a command without required fields is complete
                try:
                    body = model()
                except ValidationError as exc:
                    gate.log_refusal(who.source, f"{name}: refused (no body)")
                    raise HTTPException(422, f"{name}: {_one_line(exc)} (no body sent)") from None
            return await run_command(request, name, body, who)

        handler.__doc__ = (model.__doc__ or name).strip()
        app.post(f"{PREFIX}/commands/{name}", response_model=AckOut, tags=["commands"],
                 name=name, summary=name.replace("_", " "))(handler)  # fmt: skip

    for name, (model, _need) in COMMANDS.items():
        _route(name, model)

    # ---- WebSocket -------------------------------------------------------------------------
    counter = itertools.count(1)

    @app.websocket(f"{PREFIX}/ws")
    async def ws(sock: WebSocket) -> None:
        origin = sock.headers.get("origin")
        if not gate.origin_ok(origin, sock.headers.get("host")):
            await _close(sock, 4403, "origin not allowed")
            return
        try:
            await sock.accept()
        except (OSError, RuntimeError):  # gone before the handshake ended
            return
        client = f"ws-{next(counter)}"
        peer = sock.client.host if sock.client else "?"
        try:
            first = await asyncio.wait_for(_receive(sock, lim.ws_message), 5.0)
        except TimeoutError:
            first = None
        if first is _GONE:
            return
        hello = _parse(first) if isinstance(first, str) else None
        if not isinstance(hello, dict) or hello.get("type") != "hello":
            await _close(sock, 4400, "first message must be hello (a JSON text message)")
            return
        tok = hello.get("token")
        who = gate.identify(tok if isinstance(tok, str) else None)
        if who is None:
            gate.log_unauthenticated(peer, "WebSocket hello")
            await _close(sock, 4401, "a valid token is needed")
            return
        rate = hello.get("rate_hz", svc.cfg.stream_hz)
        if not isinstance(rate, int | float) or isinstance(rate, bool) or not 1 <= rate <= 50:
            rate = svc.cfg.stream_hz
        welcome = {"type": "welcome", "role": who.role.value, "name": who.name, "api": API,
                   "rate_hz": rate, "client": client, "deadman_s": svc.cfg.deadman,
                   "station": who.station}  # fmt: skip
        if not await _send(sock, json.dumps(welcome)):
            return
        svc.clients += 1
        sender = asyncio.create_task(_stream(sock, svc, float(rate)))
        bucket = gate.bucket(who, peer, client)
        try:
            while True:
                msg = await _receive(sock, lim.ws_message)
                if msg is _GONE:
                    break
                if msg is _TOO_LARGE:
                    await _close(sock, 1009, f"message larger than {lim.ws_message} bytes")
                    break
                reply = await _ws_message(msg, who, client, bucket, gate, svc)
                if reply is not None and not await _send(sock, json.dumps(reply, default=str)):
                    break
        finally:
            sender.cancel()
            svc.clients -= 1
            svc.drop_client(client)  # a frame to the runtime: it stops this client's jogs

    # ---- the API's own page (Swagger UI, from this server only) ------------------------------
    try:  # Swagger UI's files as the fastapi-offline package ships them
        assets: str | None = str(resources.files("fastapi_offline") / "static")
    except ModuleNotFoundError:  # pragma: no cover - a runtime dependency; the JSON stays
        assets = None
    if assets is not None:

        @app.get("/api/docs", include_in_schema=False)
        async def docs() -> HTMLResponse:
            return HTMLResponse(_DOCS_HTML)

        @app.get("/api/docs/init.js", include_in_schema=False)
        async def docs_js() -> Response:
            return Response(_DOCS_JS, media_type="text/javascript")

        app.mount("/api/docs/assets", StaticFiles(directory=assets), name="docs-assets")

    # ---- the page ---------------------------------------------------------------------------
    static = resources.files("jumboctl.hmi") / "static"

    @app.get("/", include_in_schema=False)
    async def root() -> RedirectResponse:
        return RedirectResponse("/index.html")

    app.mount("/", StaticFiles(directory=str(static), html=True), name="page")
    return app


_GONE = object()  # the client closed the socket
_TOO_LARGE = object()  # a message over the limit (only without uvicorn's ws_max_size)


async def _receive(sock: WebSocket, limit: int) -> Any:
    """The next message: its text, bytes for a binary one, _GONE or _TOO_LARGE."""
    try:
        msg = await sock.receive()
    except (OSError, RuntimeError):
        return _GONE
    if msg["type"] == "websocket.disconnect":
        return _GONE
    data = msg.get("text")
    if data is None:
        data = msg.get("bytes") or b""
    return _TOO_LARGE if len(data) > limit else data


async def _send(sock: WebSocket, text: str) -> bool:
    """Send a text message; False if the client has gone (never raises on a lost client)."""
    try:
        await sock.send_text(text)
    except Exception:  # every way a send can fail: OSError, RuntimeError, a disconnect
        return False
    return True


async def _close(sock: WebSocket, code: int, reason: str) -> None:
    with contextlib.suppress(Exception):
        await sock.close(code=code, reason=reason)


def _parse(text: str) -> Any:
    """JSON, or None for anything that is not (too deep a nesting included)."""
    try:
        return json.loads(text)
    except (ValueError, RecursionError):
        return None


async def _stream(sock: WebSocket, svc: RigService, rate: float) -> None:
    """Send the newest snapshot at ``rate`` Hz (a slow client skips snapshots, never queues)."""
    period = 1.0 / rate
    last = -1
    nxt = time.monotonic()
    with contextlib.suppress(Exception):
        while True:
            seq, _, _, text = svc.snapshot  # one snapshot, read whole
            if seq != last:
                last = seq
                await sock.send_text(text)
            nxt += period
            delay = nxt - time.monotonic()
            if delay < -period:  # fell behind (a slow client): start afresh
                nxt = time.monotonic()
                delay = 0.0
            await asyncio.sleep(max(0.0, delay))


async def _ws_message(
    msg: Any, who: Identity, client: str, bucket: str, gate: _Gate, svc: RigService
) -> dict[str, Any] | None:
    if not isinstance(msg, str):
        return {"type": "error", "id": None, "detail": "message is not JSON text (binary)"}
    try:
        m = json.loads(msg)
    except ValueError:
        return {"type": "error", "id": None, "detail": "message is not JSON"}
    except RecursionError:
        return {"type": "error", "id": None, "detail": "message is not JSON (nested too deep)"}
    if not isinstance(m, dict):
        return {"type": "error", "id": None, "detail": "message must be a JSON object"}
    kind = m.get("type")
    mid = m.get("id")
    if kind == "heartbeat":  # keeps this client's jogs alive (the dead-man)
        svc.heartbeat(client, who)
        return None
    if kind != "command":
        return {"type": "error", "id": mid, "detail": f"unknown message type {str(kind)[:40]!r}"}
    name = m.get("name")
    if not isinstance(name, str) or name not in COMMANDS:
        gate.log_refusal(who.source, f"{_printable(str(name), 40)}: refused (unknown command)")
        detail = f"unknown command {str(name)[:40]!r}; allowed: {', '.join(COMMANDS)}"
        return {"type": "error", "id": mid, "status": 404, "detail": detail}
    model, need = COMMANDS[name]
    try:
        args = model.model_validate(m.get("args") or {})
    except ValidationError as exc:
        gate.log_refusal(who.source, f"{name}: refused (invalid)")
        return {"type": "error", "id": mid, "status": 422, "detail": f"{name}: {_one_line(exc)}"}
    if name == "estop":
        return {"type": "ack", "id": mid, **await gate.estop(who, args, client, bucket)}
    if not gate.allow(name, bucket):
        gate.log_refusal(who.source, f"{name}: refused (rate)")
        detail = f"rate limit: {svc.cfg.command_rate:g} commands/s per client"
        return {"type": "error", "id": mid, "status": 429, "detail": detail}
    if need == "operator" and who.role != Role.OPERATOR:
        gate.log_refusal(who.source, f"{name}: refused (viewer)")
        detail = f"{name}: needs the operator role (you are {who.role.value})"
        return {"type": "error", "id": mid, "status": 403, "detail": detail}
    try:
        ack = await svc.aexecute(name, args, who, client)
    except CommandError as exc:
        return {"type": "error", "id": mid, "status": exc.status, "detail": exc.detail}
    return {"type": "ack", "id": mid, **ack}
