"""Fixtures of the HMI tests: a rig service with its app, and a live server on loopback."""

from __future__ import annotations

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

from jumboctl.hmi import HMIConfig, RigService, TokenStore, create_app

OP_TOKEN = "operator-token-0123456789"
VIEW_TOKEN = "viewer-token-0123456789ab"
TOKENS = {"cab": ("operator", OP_TOKEN), "office": ("viewer", VIEW_TOKEN)}


def wait(pred: Callable[[], bool], timeout: float = 20.0) -> bool:
    """Poll pred() every 20 ms until it holds or ``timeout`` s of wall time pass."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


@dataclass
class Server:
    """A live HMI on loopback: url, the service (rig thread) and the uvicorn server."""

    url: str
    service: RigService
    server: Any
    thread: threading.Thread

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(10.0)
        self.service.stop()


def start_server(
    tmp: Path,
    *,
    speed: float = 5.0,
    tokens: dict[str, tuple[str, ...]] | None = None,
    plan: str | None = "example",
    limits: Any = None,
    **cfg: Any,
) -> Server:
    """Start a rig service and uvicorn on a free loopback port (in this process)."""
    from jumboctl.hmi._server import Limits, make_server

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    # as `jumboctl serve` does: a 1 ms GIL switch interval; and the rig thread under
    # SCHED_FIFO where allowed (root, as in CI), as on a rig PC (README)
    sys.setswitchinterval(0.001)
    cfg.setdefault("rt_priority", 20 if os.geteuid() == 0 else 0)
    cfg.setdefault("runtime_mode", "process")  # the deployment's structure: a runtime process
    svc = RigService(HMIConfig(speed=speed, plan=plan, db=str(tmp / "hmi.db"), port=port, **cfg))
    store = TokenStore.from_tokens(tokens) if tokens else None
    app = create_app(svc, store, limits)
    server = make_server(app, limits or Limits())  # the limits `jumboctl serve` runs with
    th = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    svc.start()
    th.start()
    t_end = time.monotonic() + 20.0
    while not server.started:
        if time.monotonic() > t_end or not th.is_alive():
            svc.stop()
            raise RuntimeError("the HMI server did not start")
        time.sleep(0.02)
    return Server(f"http://127.0.0.1:{port}", svc, server, th)


@pytest.fixture
def live_server(tmp_path: Path) -> Iterator[Callable[..., Server]]:
    """Factory: live_server(speed=5.0, tokens=None, plan='example', **HMIConfig fields)."""
    started: list[Server] = []

    def make(**kw: Any) -> Server:
        s = start_server(tmp_path, **kw)
        started.append(s)
        return s

    yield make
    for s in started:
        s.stop()


@pytest.fixture
def service(tmp_path: Path) -> Iterator[Callable[..., RigService]]:
    """Factory of rig services (not started unless the test starts them); stopped at teardown."""
    made: list[RigService] = []

    def make(**kw: Any) -> RigService:
        kw.setdefault("db", str(tmp_path / "hmi.db"))
        sys.setswitchinterval(0.001)
        kw.setdefault("rt_priority", 20 if os.geteuid() == 0 else 0)
        kw.setdefault("runtime_mode", "thread")  # white-box: svc.host is the runtime host
        s = RigService(HMIConfig(**kw))
        made.append(s)
        return s

    yield make
    for s in made:
        s.stop()
