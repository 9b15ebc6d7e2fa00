"""The operator HMI (seed Figure 6's touch screen): HTTP API, WebSocket status stream, page.

    HMIConfig(host, port, speed, rig, controller, plan, db, ...)   what `jumboctl serve` runs
    RigService(cfg)      the HMI's rig: a client of the control runtime, which it starts in a
                         process of its own or attaches to (jumboctl.runtime)
    create_app(service, tokens) -> FastAPI app          routes: jumboctl.hmi._app
    TokenStore, Identity, Role, check_bind, token_digest, new_token    jumboctl.hmi._auth
    COMMANDS             the commands: name -> (pydantic model, role) (jumboctl.hmi._commands)
    serve(cfg, tokens)   run the service and the app under uvicorn until interrupted, with
                         the limits of jumboctl.hmi._server and the e-stop's own port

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


def create_app(service: RigService, tokens: TokenStore | None = None, limits=None):  # type: ignore[no-untyped-def]
    """The FastAPI app of a rig service (imports FastAPI on first use); ``limits`` a
    jumboctl.hmi._server.Limits (None: the defaults)."""
    from jumboctl.hmi._app import create_app as _create

    return _create(service, tokens, limits)


def serve(
    cfg: HMIConfig,
    tokens: TokenStore | None = None,
    *,
    log_level: str = "warning",
    on_ready: Callable[[str], None] | None = None,
    tls: tuple[str, str] | None = None,
    estop_port: int | None = None,
    on_estop: Callable[[str], None] | None = None,
) -> None:
    """Start (or attach to) the runtime, serve its app under uvicorn until interrupted, then
    stop the runtime it started. on_ready(url) is called once the socket is bound (port 0
    picks a free port); tls: (certificate, key) PEM files for https. With ``estop_port``
    (0: any free port) the e-stop is also served on that port, on its own thread
    (jumboctl.hmi._server.EstopListener); on_estop(url) is called with its URL."""

    from jumboctl.hmi._app import estop_request
    from jumboctl.hmi._server import EstopListener, bind_socket, make_server

    check_bind(cfg.host, tokens, cfg.anonymous, cfg.allow_hosts)
    sock = bind_socket(cfg.host, cfg.port)  # any spelling of the address, canonical
    port = sock.getsockname()[1]
    svc = RigService(cfg)
    app = create_app(svc, tokens)
    # connection, request, body and message limits: jumboctl.hmi._server.Limits
    tls_kw = {} if tls is None else {"ssl_certfile": tls[0], "ssl_keyfile": tls[1]}
    server = make_server(app, log_level=log_level, **tls_kw)
    estop = None
    if estop_port is not None:
        gate = app.state.gate
        estop = EstopListener(bind_socket(cfg.host, estop_port),
                              lambda m, p, h, peer: estop_request(gate, m, p, h, peer))  # fmt: skip
    svc.start()
    bound = sock.getsockname()[0]
    host = f"[{bound}]" if ":" in bound else bound
    if estop is not None:
        estop.start()
        if on_estop is not None:
            on_estop(f"http://{host}:{estop.port}/api/v1/commands/estop")
    if on_ready is not None:
        on_ready(f"{'https' if tls else 'http'}://{host}:{port}/")
    import signal

    def _term(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    # uvicorn shuts down on SIGTERM, then raises the signal again under the handler it found:
    # with this one, that ends here as SystemExit and the runtime is stopped below
    old = signal.signal(signal.SIGTERM, _term)
    try:
        server.run(sockets=[sock])
    finally:
        signal.signal(signal.SIGTERM, old)
        if estop is not None:
            estop.stop()
        svc.stop()
        sock.close()
