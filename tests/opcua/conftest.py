"""Fixtures of the OPC UA tests: a rig service with its OPC UA server on a loopback port (its
own thread and event loop), and asyncua clients (the independent peer) that connect to it."""

from __future__ import annotations

import asyncio
import os
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from asyncua import Client, ua
from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256

from jumboctl.hmi import HMIConfig, TokenStore
from jumboctl.opcua import OpcUaConfig, RigOpcServer, make_service

OP_TOKEN = "operator-token-0123456789"
VIEW_TOKEN = "viewer-token-0123456789ab"
TOKENS = {"cab": ("operator", OP_TOKEN), "office": ("viewer", VIEW_TOKEN)}
CLIENT_URI = "urn:jumboctl:test:client"


def wait(pred: Callable[[], bool], timeout: float = 20.0) -> bool:
    """Poll pred() every 20 ms until it holds or ``timeout`` s of wall time pass."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


async def await_until(pred: Callable[[], bool], timeout: float = 20.0) -> bool:
    """Async `wait`."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        await asyncio.sleep(0.02)
    return pred()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Rig:
    """A live OPC UA server on loopback and the rig service behind it."""

    url: str
    svc: Any
    srv: RigOpcServer
    pki: Path
    client_cert: Path
    client_key: Path
    loop: asyncio.AbstractEventLoop
    thread: threading.Thread
    done: asyncio.Event
    owns_service: bool = True

    def stop(self) -> None:
        self.loop.call_soon_threadsafe(self.done.set)
        self.thread.join(15.0)
        if self.owns_service:
            self.svc.stop()


def client_certificate(tmp: Path) -> tuple[Path, Path]:
    """A client application certificate made by asyncua's own generator (not ours)."""
    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from cryptography.x509.oid import ExtendedKeyUsageOID

    key, cert = tmp / "client_key.pem", tmp / "client_cert.der"
    if key.exists() and cert.exists():
        return cert, key
    asyncio.run(setup_self_signed_certificate(
        key, cert, CLIENT_URI, "localhost", [ExtendedKeyUsageOID.CLIENT_AUTH],
        {"organizationName": "jumboctl tests"},
    ))  # fmt: skip
    return cert, key


def start_rig(
    tmp: Path,
    *,
    speed: float = 5.0,
    plan: str | None = "example",
    tokens: dict[str, tuple[str, str]] | None = TOKENS,
    certs: dict[bytes, Any] | None = None,
    svc: Any = None,
    **opc: Any,
) -> Rig:
    """A started rig service and its OPC UA server on a free loopback port (``svc``: one
    more server on a rig service that is already running, which its owner stops)."""
    sys.setswitchinterval(0.001)
    own = svc is None
    if svc is None:
        svc = make_service(HMIConfig(
            speed=speed, plan=plan, db=str(tmp / "hmi.db"),
            rt_priority=20 if os.geteuid() == 0 else 0, drill_time_scale=0.05, drill_model="side",
        ))  # fmt: skip
        svc.start()
    port = free_port()
    opc.setdefault("pki", str(tmp / "pki"))
    cfg = OpcUaConfig(port=port, **opc)
    store = TokenStore.from_tokens(tokens) if tokens else None
    srv = RigOpcServer(svc, cfg, store, certs)
    ready = threading.Event()
    box: dict[str, Any] = {}

    def run() -> None:
        async def main() -> None:
            box["loop"] = asyncio.get_running_loop()
            box["done"] = asyncio.Event()
            try:
                await srv.init()
                await srv.start()
            except BaseException as exc:
                box["error"] = exc
                ready.set()
                raise
            ready.set()
            await box["done"].wait()
            await srv.stop()

        asyncio.run(main())

    th = threading.Thread(target=run, name="opcua-test-server", daemon=True)
    th.start()
    if not ready.wait(90.0) or "error" in box:  # a loaded machine: asyncua takes seconds
        if own:
            svc.stop()
        raise RuntimeError(f"the OPC UA server did not start: {box.get('error')!r}")
    cert, key = client_certificate(tmp)
    return Rig(cfg.endpoint, svc, srv, Path(cfg.pki), cert, key, box["loop"], th, box["done"],
               own)  # fmt: skip


async def connect(
    rig: Rig,
    user: str | None = None,
    password: str | None = None,
    secure: bool = True,
    cert_user: tuple[Path, Path] | None = None,
    app_cert: tuple[Path, Path] | None = None,
) -> Client:
    """An asyncua client session (Basic256Sha256 SignAndEncrypt unless secure=False)."""
    c = Client(rig.url, timeout=10)
    c.application_uri = CLIENT_URI
    cert, key = app_cert or (rig.client_cert, rig.client_key)
    if secure:
        await c.set_security(
            SecurityPolicyBasic256Sha256, str(cert), str(key),
            server_certificate=str(rig.pki / "server_cert.der"),
            mode=ua.MessageSecurityMode.SignAndEncrypt,
        )  # fmt: skip
    if user is not None:
        c.set_user(user)
        c.set_password(password or "")
    if cert_user is not None:
        await c.load_client_certificate(str(cert_user[0]))
        await c.load_private_key(cert_user[1])
    await c.connect()
    return c


@pytest.fixture(scope="session")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    """One rig and server shared by the OPC UA tests (the rig starts in safe stop; an asyncua
    server takes seconds to build, so the tests share it)."""
    r = start_rig(tmp_path_factory.mktemp("opcua"))
    yield r
    r.stop()


@pytest.fixture
def make_rig(tmp_path: Path) -> Iterator[Callable[..., Rig]]:
    """Factory of rigs with their own options; stopped at teardown."""
    made: list[Rig] = []

    def make(**kw: Any) -> Rig:
        r = start_rig(tmp_path, **kw)
        made.append(r)
        return r

    yield make
    for r in made:
        r.stop()


class Changes:
    """An asyncua subscription handler that keeps every data change and event."""

    def __init__(self) -> None:
        self.values: list[Any] = []
        self.events: list[Any] = []

    def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
        self.values.append(val)

    def event_notification(self, event: Any) -> None:
        self.events.append(event)

    def alarm(self, condition: str, source: str, acked: bool) -> Any:
        """The first alarm event kept of that condition and source in that acknowledged state
        (None if there is none)."""
        for e in self.events:
            f = e.get_event_props_as_fields_dict()
            if (f["ConditionName"].Value == condition and f["SourceName"].Value == source
                    and f["AckedState/Id"].Value is acked):  # fmt: skip
                return e
        return None


async def alarm_events(client: Client) -> tuple[Changes, Any]:
    """A subscription to the server's alarm events (AlarmConditionType) and its handler,
    after 0.3 s for the subscription to start."""
    h = Changes()
    sub = await client.create_subscription(100, h)
    await sub.subscribe_events(client.nodes.server,
                               client.get_node(ua.NodeId(ua.ObjectIds.AlarmConditionType)))
    await asyncio.sleep(0.3)
    return h, sub
