"""The HMI's HTTP API, WebSocket status stream and operator page (FastAPI; API version 1).

Routes (OpenAPI at /api/v1/openapi.json, interactive docs at /api/docs):

    GET  /api/v1/info | status | alarms | plan | log | diagnostics
    POST /api/v1/commands/<name>       one route per command (jumboctl.hmi._commands)
    WS   /api/v1/ws                    hello -> welcome, then status at stream_hz; commands
    GET  /                             the operator page (jumboctl/hmi/static)

Security (jumboctl.hmi._auth): bearer tokens with roles; a viewer may only read and press the
e-stop; every other command needs the operator role, and the motion commands an active,
enabled rig (the program refuses them otherwise, and nothing moves). The Host header must be
one the server answers to (against DNS rebinding onto loopback); a browser's Origin must be the
page's own or one given with --allow-origin, on the WebSocket and on every command. Commands
are rate-limited per client (token bucket; the stops are exempt) and logged to the status
memory with who sent them, refusals included. The WebSocket's token travels in its first
message, never in a URL, and no secret is logged.
"""

import asyncio
import contextlib
import itertools
import json
import threading
import time
from importlib import resources
from typing import Annotated, Any

from fastapi import Depends, FastAPI, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ValidationError
from starlette.middleware.trustedhost import TrustedHostMiddleware

import jumboctl
from jumboctl.hmi._auth import WILDCARDS, Identity, RateLimiter, Role, TokenStore, is_loopback
from jumboctl.hmi._commands import COMMANDS, UNLIMITED
from jumboctl.hmi._service import CommandError, RigService

API = 1
PREFIX = f"/api/v{API}"
_PLAN_MAX = 8 * 2**20  # bytes of an uploaded drill plan
#: the page loads nothing but its own files and talks only to its own server
_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
)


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


class _Gate:
    """Authentication, origin check and rate limit (shared by HTTP and WebSocket)."""

    def __init__(self, svc: RigService, tokens: TokenStore | None) -> None:
        self.svc = svc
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
        self._last_refusal_log: dict[str, float] = {}
        self._log_lock = threading.Lock()

    def allow(self, name: str, who: Identity) -> bool:
        """The rate limit of command ``name`` for ``who`` (the stops are never limited)."""
        if name in UNLIMITED:
            return True
        if name == "jog":
            return self.jog_limiter.allow(who.source)
        return self.limiter.allow(who.source)

    def identify(self, token: str | None) -> Identity | None:
        if token:
            return self.tokens.authenticate(token)
        return self.anonymous

    def origin_ok(self, origin: str | None, host: str | None) -> bool:
        if origin is None:  # not a browser (a script, a SCADA client): the token decides
            return True
        o = origin.rstrip("/")
        if o in self.origins:
            return True
        return host is not None and o in (f"http://{host}", f"https://{host}")

    def log_refusal(self, who: str, text: str) -> None:
        """A refused command into the status memory, written by the rig thread (never waits;
        at most one line per client per second, so a flood cannot flood the memory)."""
        now = time.monotonic()
        with self._log_lock:
            if now - self._last_refusal_log.get(who, -1e9) < 1.0:
                return
            self._last_refusal_log[who] = now
            if len(self._last_refusal_log) > 10_000:
                self._last_refusal_log.clear()
        self.svc.submit(lambda s: s.log_event("command", who, text))


def _bearer(request: Request) -> str | None:
    h = request.headers.get("authorization")
    if not h:
        return None
    scheme, _, tok = h.partition(" ")
    if scheme.lower() != "bearer" or not tok.strip():
        raise HTTPException(401, "Authorization header must be 'Bearer <token>'")
    return tok.strip()


def create_app(svc: RigService, tokens: TokenStore | None = None) -> FastAPI:
    """The FastAPI application for a rig service (module docstring)."""
    gate = _Gate(svc, tokens)
    app = FastAPI(
        title="jumboctl HMI",
        version=f"{API}.0 (jumboctl {jumboctl.__version__})",
        description="Operator HMI of the jumboctl rig: status, commands, alarms, plan, log.",
        openapi_url=f"{PREFIX}/openapi.json",
        docs_url="/api/docs",
        redoc_url=None,
    )
    app.state.service = svc
    app.state.gate = gate
    hosts = ["127.0.0.1", "localhost", "::1", "[::1]", "testserver", *svc.cfg.allow_hosts]
    if not is_loopback(svc.cfg.host) and svc.cfg.host not in WILDCARDS:
        hosts.append(svc.cfg.host)  # a wildcard bind answers to --allow-host names only
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=hosts)

    @app.middleware("http")
    async def _headers(request: Request, call_next: Any) -> Any:
        resp = await call_next(request)
        resp.headers.setdefault("X-Content-Type-Options", "nosniff")
        resp.headers.setdefault("X-Frame-Options", "DENY")
        resp.headers.setdefault("Referrer-Policy", "no-referrer")
        resp.headers.setdefault("Cache-Control", "no-store")
        if not request.url.path.startswith("/api/docs"):  # Swagger UI loads its own assets
            resp.headers.setdefault("Content-Security-Policy", _CSP)
        return resp

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        name = request.url.path.rsplit("/", 1)[-1]
        who = getattr(request.state, "who", "unknown")
        text = f"{name}: refused (invalid: {_one_line(exc)})"
        gate.log_refusal(who, text)
        return JSONResponse({"detail": f"{name}: {_one_line(exc)}"}, status_code=422)

    async def reader(request: Request) -> Identity:  # the dependency of every route
        tok = _bearer(request)
        who = gate.identify(tok)
        if who is None:
            raise HTTPException(401, "a valid token is needed (Authorization: Bearer <token>)")
        request.state.who = who.source
        if request.method == "GET" and not gate.read_limiter.allow(who.source):
            raise HTTPException(429, "rate limit: 100 reads/s (bursts of 200) per client")
        return who

    Who = Annotated[Identity, Depends(reader)]

    # ---- reads ----------------------------------------------------------------------------
    @app.get(f"{PREFIX}/info", tags=["status"])
    async def info(who: Who) -> dict[str, Any]:
        """The rig, its actuators and joints, the speed, and who you are (role, station)."""
        i = svc.info()
        return {
            "api": API, "version": jumboctl.__version__, "rig": i["rig"],
            "actuators": i["actuators"], "joints": i["joints"], "speed": i["speed"],
            "supervision_period_s": i["supervision_period_s"], "role": who.role.value,
            "name": who.name, "station": who.station, "deadman_s": i["deadman_s"],
            "stream_hz": svc.cfg.stream_hz, "control_timeout_s": i["control_timeout_s"],
        }  # fmt: skip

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

    @app.put(f"{PREFIX}/plan", tags=["plan"])
    async def put_plan(request: Request, who: Who, format: str = "xml") -> dict[str, Any]:
        """Load a drill plan (operator): the request body is an IREDES DRPPlan XML, a JSON or a
        CSV plan (``format`` = xml | json | csv), at most 8 MiB; refused while a round runs."""
        if format not in ("xml", "json", "csv"):
            raise HTTPException(422, f"format: {format!r}; allowed: xml, json, csv")
        if not gate.origin_ok(request.headers.get("origin"), request.headers.get("host")):
            gate.log_refusal(who.source, "plan: refused (origin)")
            raise HTTPException(403, "origin not allowed")
        if not gate.limiter.allow(who.source):
            gate.log_refusal(who.source, "plan: refused (rate)")
            raise HTTPException(429, "rate limit")
        if who.role != Role.OPERATOR:
            gate.log_refusal(who.source, "plan: refused (viewer)")
            raise HTTPException(403, f"plan: needs the operator role (you are {who.role.value})")
        data = bytearray()
        async for chunk in request.stream():
            data += chunk
            if len(data) > _PLAN_MAX:
                gate.log_refusal(who.source, "plan: refused (too large)")
                raise HTTPException(413, f"plan: larger than {_PLAN_MAX} bytes")
        try:  # parsed and prepared in the plan worker (IK and LKH take 0.1-2 s)
            return await svc.aload_plan(bytes(data), format, who)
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
    async def run_command(request: Request, name: str, args: BaseModel, who: Identity,
                          client: str) -> dict[str, Any]:  # fmt: skip
        need = COMMANDS[name][1]
        origin = request.headers.get("origin")
        if not gate.origin_ok(origin, request.headers.get("host")):
            gate.log_refusal(who.source, f"{name}: refused (origin)")
            raise HTTPException(403, f"origin {origin!r} not allowed")
        if not gate.allow(name, who):
            gate.log_refusal(who.source, f"{name}: refused (rate)")
            raise HTTPException(
                429, f"rate limit: {svc.cfg.command_rate:g} commands/s "
                f"(bursts of {svc.cfg.command_burst:g}) per client",
            )  # fmt: skip
        if need == "operator" and who.role != Role.OPERATOR:
            gate.log_refusal(who.source, f"{name}: refused (viewer)")
            raise HTTPException(403, f"{name}: needs the operator role (you are {who.role.value})")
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
            return await run_command(request, name, body, who, f"http:{who.name}")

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
            await sock.close(code=4403, reason="origin not allowed")
            return
        await sock.accept()
        client = f"ws-{next(counter)}"
        try:
            hello = json.loads(await asyncio.wait_for(sock.receive_text(), 5.0))
        except (TimeoutError, ValueError, WebSocketDisconnect):
            await _close(sock, 4400, "first message must be hello")
            return
        if not isinstance(hello, dict) or hello.get("type") != "hello":
            await _close(sock, 4400, "first message must be hello")
            return
        tok = hello.get("token")
        who = gate.identify(tok if isinstance(tok, str) else None)
        if who is None:
            await _close(sock, 4401, "a valid token is needed")
            return
        rate = hello.get("rate_hz", svc.cfg.stream_hz)
        if not isinstance(rate, int | float) or not 1 <= rate <= 50:
            rate = svc.cfg.stream_hz
        await sock.send_text(json.dumps({
            "type": "welcome", "role": who.role.value, "name": who.name, "api": API,
            "rate_hz": rate, "client": client, "deadman_s": svc.cfg.deadman,
            "station": who.station,
        }))  # fmt: skip
        svc.clients += 1
        sender = asyncio.create_task(_stream(sock, svc, float(rate)))
        try:
            while True:
                msg = await sock.receive_text()
                reply = await _ws_message(msg, sock, who, client, gate, svc)
                if reply is not None:
                    await sock.send_text(json.dumps(reply, default=str))
        except WebSocketDisconnect:
            pass
        finally:
            sender.cancel()
            svc.clients -= 1
            svc.drop_client(client)  # a frame to the runtime: it stops this client's jogs

    # ---- the page ---------------------------------------------------------------------------
    static = resources.files("jumboctl.hmi") / "static"

    @app.get("/", include_in_schema=False)
    async def root() -> RedirectResponse:
        return RedirectResponse("/index.html")

    app.mount("/", StaticFiles(directory=str(static), html=True), name="page")
    return app


async def _close(sock: WebSocket, code: int, reason: str) -> None:
    with contextlib.suppress(Exception):
        await sock.close(code=code, reason=reason)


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
    msg: str, sock: WebSocket, who: Identity, client: str, gate: _Gate, svc: RigService
) -> dict[str, Any] | None:
    try:
        m = json.loads(msg)
    except ValueError:
        return {"type": "error", "id": None, "detail": "message is not JSON"}
    if not isinstance(m, dict):
        return {"type": "error", "id": None, "detail": "message must be a JSON object"}
    kind = m.get("type")
    mid = m.get("id")
    if kind == "heartbeat":  # keeps this client's jogs alive (the dead-man)
        svc.heartbeat(client, who)
        return None
    if kind != "command":
        return {"type": "error", "id": mid, "detail": f"unknown message type {kind!r}"}
    name = m.get("name")
    if name not in COMMANDS:
        gate.log_refusal(who.source, f"{str(name)[:40]}: refused (unknown command)")
        return {"type": "error", "id": mid, "status": 404,
                "detail": f"unknown command {name!r}; allowed: {', '.join(COMMANDS)}"}  # fmt: skip
    model, need = COMMANDS[name]
    try:
        args = model.model_validate(m.get("args") or {})
    except ValidationError as exc:
        gate.log_refusal(who.source, f"{name}: refused (invalid)")
        return {"type": "error", "id": mid, "status": 422, "detail": f"{name}: {_one_line(exc)}"}
    if not gate.allow(name, who):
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
