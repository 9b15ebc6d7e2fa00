"""OPC UA server of the rig: the rig as mine systems and SCADA reach it (asyncua).

`RigOpcServer` serves one rig service (a client of the rig runtime: `make_service`) with an
OPC 40001-1 machine identification, the rig's state, joints, pump, round, alarms as OPC UA
Alarms & Conditions, and its commands as methods. `serve_opcua` runs both until interrupted
(`jumboctl opcua`).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from jumboctl.hmi._auth import Identity, TokenStore
from jumboctl.hmi._service import HMIConfig
from jumboctl.opcua._rig import make_service, rig_info
from jumboctl.opcua._security import load_user_certificates, server_certificate
from jumboctl.opcua._server import (
    APP_URI,
    DI_NS,
    MACHINERY_NS,
    RIG_NS,
    SEVERITY,
    UNITS,
    OpcUaConfig,
    RigOpcServer,
    eu_information,
    unit_id,
)

__all__ = [
    "APP_URI", "DI_NS", "MACHINERY_NS", "RIG_NS", "SEVERITY", "UNITS", "OpcUaConfig",
    "RigOpcServer", "eu_information", "load_user_certificates", "make_service", "rig_info",
    "serve_opcua", "server_certificate", "unit_id",
]  # fmt: skip


def serve_opcua(
    rig: HMIConfig,
    cfg: OpcUaConfig,
    tokens: TokenStore | None = None,
    user_certificates: dict[bytes, Identity] | None = None,
    on_ready: Callable[[RigOpcServer], None] | None = None,
    stop: asyncio.Event | None = None,
) -> None:
    """Run the rig service and its OPC UA server until interrupted, SIGTERM or ``stop``."""
    import contextlib
    import signal
    import sys

    sys.setswitchinterval(0.001)  # the rig thread waits at most 1 ms for the GIL
    svc = make_service(rig)
    svc.start()

    async def main() -> None:
        done = stop if stop is not None else asyncio.Event()
        with contextlib.suppress(NotImplementedError, RuntimeError):  # SIGTERM: a clean stop
            asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, done.set)
        srv = RigOpcServer(svc, cfg, tokens, user_certificates)
        await srv.init()
        await srv.start()
        try:
            if on_ready is not None:
                on_ready(srv)
            await done.wait()
        finally:
            await srv.stop()

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass
    finally:
        svc.stop()


