"""The operator HMI (seed Figure 6's touch screen): HTTP API, WebSocket status stream, page.

    HMIConfig(host, port, speed, rig, controller, plan, db, ...)   what `jumboctl serve` runs
    RigService(cfg)      the HMI's rig: a client of the control runtime, which it starts in a
                         process of its own or attaches to (jumboctl.runtime)
    create_app(service, tokens) -> FastAPI app          routes: jumboctl.hmi._app
    TokenStore, Identity, Role, check_bind, token_digest, new_token    jumboctl.hmi._auth
    COMMANDS             the commands: name -> (pydantic model, role) (jumboctl.hmi._commands)
    serve(cfg, tokens)   run the service and the app under uvicorn until interrupted

The API contract (routes, messages, the status snapshot) is in docs/hmi_api.md.
"""

from collections.abc import Callable

from jumboctl.hmi._auth import (
    Identity,
    Role,
    TokenStore,
    check_bind,
    is_loopback,
    new_token,
    token_digest,
)
from jumboctl.hmi._commands import COMMANDS
from jumboctl.hmi._service import CommandError, HMIConfig, RigService

__all__ = [
    "COMMANDS",
    "CommandError",
    "HMIConfig",
    "Identity",
    "RigService",
    "Role",
    "TokenStore",
    "check_bind",
    "create_app",
    "is_loopback",
    "new_token",
    "serve",
    "token_digest",
]


def create_app(service: RigService, tokens: TokenStore | None = None):  # type: ignore[no-untyped-def]
    """The FastAPI app of a rig service (imports FastAPI on first use)."""
    from jumboctl.hmi._app import create_app as _create

    return _create(service, tokens)


def serve(
    cfg: HMIConfig,
    tokens: TokenStore | None = None,
    *,
    log_level: str = "warning",
    on_ready: Callable[[str], None] | None = None,
    tls: tuple[str, str] | None = None,
) -> None:
    """Start (or attach to) the runtime, serve its app under uvicorn until interrupted, then
    stop the runtime it started. on_ready(url) is called once the socket is bound (port 0
    picks a free port); tls: (certificate, key) PEM files for https."""
    import socket

    import uvicorn

    check_bind(cfg.host, tokens, cfg.anonymous, cfg.allow_hosts)
    fam = socket.AF_INET6 if ":" in cfg.host else socket.AF_INET
    sock = socket.socket(fam, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((cfg.host, cfg.port))
    sock.listen(2048)  # connections wait in the backlog until uvicorn accepts them
    port = sock.getsockname()[1]
    svc = RigService(cfg)
    app = create_app(svc, tokens)
    server = uvicorn.Server(uvicorn.Config(
        app, log_level=log_level, access_log=False, ws_ping_interval=5.0, ws_ping_timeout=5.0,
        ws_per_message_deflate=False,  # loopback / LAN: compression would cost the CPU
        limit_concurrency=128,  # connections and requests at once; beyond: 503 (a flood)
        ssl_certfile=None if tls is None else tls[0], ssl_keyfile=None if tls is None else tls[1],
    ))  # fmt: skip
    svc.start()
    host = f"[{cfg.host}]" if ":" in cfg.host else cfg.host
    if on_ready is not None:
        on_ready(f"{'https' if tls else 'http'}://{host}:{port}/")
    try:
        server.run(sockets=[sock])
    finally:
        svc.stop()
        sock.close()
