"""Fixtures of the runtime tests: a runtime on a thread or in its own process, and a client."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from jumboctl.runtime import RuntimeClient, RuntimeConfig, RuntimeHandle, start_runtime

OP = {"name": "tester", "role": "operator", "station": "cab"}
REMOTE = {"name": "office1", "role": "operator", "station": "remote"}
VIEWER = {"name": "watcher", "role": "viewer", "station": "office"}


def wait(pred: Callable[[], bool], timeout: float = 30.0) -> bool:
    """Poll pred() every 20 ms until it holds or ``timeout`` s of wall time pass."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


@pytest.fixture
def runtime(tmp_path: Path) -> Iterator[Callable[..., tuple[RuntimeHandle, RuntimeClient]]]:
    """Factory: runtime(mode='thread', **RuntimeConfig fields) -> (handle, client)."""
    made: list[tuple[RuntimeHandle, RuntimeClient]] = []

    def make(mode: str = "thread", **kw: Any) -> tuple[RuntimeHandle, RuntimeClient]:
        kw.setdefault("db", str(tmp_path / f"rt{len(made)}.db"))
        kw.setdefault("plan", None)
        kw.setdefault("speed", 4.0)
        kw.setdefault("rt_priority", 20 if os.geteuid() == 0 else 0)
        h = start_runtime(RuntimeConfig(**kw), tmp_path / f"run{len(made)}", mode=mode)
        c = h.client()
        made.append((h, c))
        return h, c

    yield make
    for h, c in made:
        c.close()
        h.stop()


def activate(c: RuntimeClient, who: dict[str, str] = OP) -> None:
    """Reset, pump start, wait for ACTIVE."""
    assert c.execute("reset", {}, who)["accepted"]
    assert wait(lambda: c.snapshot_data["state"] != "safe_stop", 10.0), c.snapshot_data
    assert c.execute("pump_start", {}, who)["accepted"]
    assert wait(lambda: c.snapshot_data["state"] == "active"), c.snapshot_data["state_reason"]
