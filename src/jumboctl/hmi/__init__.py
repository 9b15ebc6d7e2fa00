"""The operator HMI (seed Figure 6's touch screen): HTTP API, WebSocket status stream, page.

    HMIConfig(host, port, speed, rig, controller, plan, db, ...)   what `jumboctl serve` runs
    RigService(cfg)      the simulated rig, its program and its drilling round on a thread
                         (start, stop, call, execute, status, diagnostics)
    create_app(service, tokens) -> FastAPI app          routes: jumboctl.hmi._app
    TokenStore, Identity, Role, check_bind, token_digest, new_token    jumboctl.hmi._auth
    COMMANDS             the commands: name -> (pydantic model, role) (jumboctl.hmi._commands)
    serve(cfg, tokens)   run the service and the app under uvicorn until interrupted, with
                         the limits of jumboctl.hmi._server and the e-stop's own port

The API contract (routes, messages, the status snapshot) is in docs/hmi_api.md.
"""

from collections.abc import Callable

from jumboctl.hmi._auth import Identity, Role, TokenStore, check_bind, new_token, token_digest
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
    estop_port: int | None = None,
    on_estop: Callable[[str], None] | None = None,
) -> None:
    """Run the rig service and its app under uvicorn until interrupted, then stop the rig.
    on_ready(url) is called once the socket is bound (port 0 picks a free port). With
    ``estop_port`` (0: any free port) the e-stop is also served on that port, on its own
    thread (jumboctl.hmi._server.EstopListener); on_estop(url) is called with its URL."""
    import sys

    from jumboctl.hmi._app import estop_request
    from jumboctl.hmi._server import EstopListener, bind_socket, make_server

    check_bind(cfg.host, tokens, cfg.anonymous, cfg.allow_hosts)
    sock = bind_socket(cfg.host, cfg.port)  # any spelling of the address, canonical
    port = sock.getsockname()[1]
    svc = RigService(cfg)
    app = create_app(svc, tokens)
    # connection, request, body and message limits: jumboctl.hmi._server.Limits
    server = make_server(app, log_level=log_level)
    estop = None
    if estop_port is not None:
        gate = app.state.gate
        estop = EstopListener(bind_socket(cfg.host, estop_port),
                              lambda m, p, h, peer: estop_request(gate, m, p, h, peer))  # fmt: skip
    # the rig thread waits at most 1 ms (not CPython's 5 ms) for the GIL the server's thread holds
    sys.setswitchinterval(0.001)
    svc.start()
    bound = sock.getsockname()[0]
    host = f"[{bound}]" if ":" in bound else bound
    if estop is not None:
        estop.start()
        if on_estop is not None:
            on_estop(f"http://{host}:{estop.port}/api/v1/commands/estop")
    if on_ready is not None:
        on_ready(f"http://{host}:{port}/")
    try:
        server.run(sockets=[sock])
    finally:
        if estop is not None:
            estop.stop()
        svc.stop()
        sock.close()
