"""The rig behind the HMI: a client of the control runtime, which runs in its own process.

`RigService` is what the HTTP API and the page use. It starts a runtime
(`jumboctl.runtime.start_runtime`: the rig program, its runtime, the simulated rig or the bus,
the status memory and the round, in a process that does nothing else) or attaches to a running
one (``runtime_dir``), and talks to it only as a client: the status snapshot off the shared
board, commands as frames on the runtime's socket, the e-stop as the board's e-stop word (no
queue in between), drill plans parsed and prepared in a worker process (only the prepared plan
crosses over). Whatever the server does or is sent, the runtime's loop runs in another
process: a large request, a flood or a busy event loop here cannot make it miss a tick.

``runtime_mode='thread'`` runs the same runtime host on a thread of this process (the same
socket, board and commands; for fast tests only: it shares this interpreter).

The touch screen's e-stop is the program's safe-stop command (`RigProgram.request_safe_stop`),
not a safety-rated stop: on a machine the e-stop is the hard-wired circuit (ISO 13850,
ISO 13849-1), which the simulated cab's panel models (di ``estop_ok``).
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from jumboctl.errors import ParameterError
from jumboctl.runtime import CommandError, RuntimeConfig
from jumboctl.runtime._host import MAX_HOLES

T = TypeVar("T")
__all__ = ["MAX_HOLES", "CommandError", "HMIConfig", "RigService"]
_log = logging.getLogger("jumboctl.hmi")


@dataclass(frozen=True)
class HMIConfig:
    """What `jumboctl serve` runs (SI; the plan is a file path, 'example' or None).

    runtime_dir: attach to the runtime running there (None: start one); runtime_mode:
    'process' (the deployment) or 'thread' (fast tests); rt_priority, cpus, mlock: the
    runtime's real-time measures (jumboctl.runtime.RuntimeConfig); cab: anonymous clients on
    loopback are the cab's operator (a kiosk); carrier, allocation: N booms on one carrier
    (RuntimeConfig.carrier: the runtime's carrier mode)."""

    host: str = "127.0.0.1"
    port: int = 8750
    speed: float = 1.0
    rig: str = "default"
    controller: str | None = None
    plan: str | None = "example"
    db: str | None = "out/hmi/hmi.db"
    seed: int = 0
    publish_hz: float = 50.0
    stream_hz: float = 20.0
    deadman: float = 0.5
    command_rate: float = 20.0
    command_burst: float = 40.0
    allow_origins: tuple[str, ...] = ()
    allow_hosts: tuple[str, ...] = ()
    anonymous: str | None = "auto"
    drill_time_scale: float = 1.0
    drill_model: str = "rig"
    rt_priority: int = 0
    bus: str | None = None
    runtime_dir: str | None = None
    runtime_mode: str = "process"
    cpus: tuple[int, ...] = ()
    mlock: bool = False
    cab: bool = False
    control_timeout: float = 10.0
    carrier: str | None = None
    allocation: str = "ortools"

    def __post_init__(self) -> None:
        # the rig's settings are the runtime's, checked there (speed, deadman, bus, db, ...)
        self.runtime_config()
        v = self.stream_hz
        if not (isinstance(v, int | float) and math.isfinite(v) and 1.0 <= v <= 50.0):
            raise ParameterError("stream_hz", v, "1 <= stream_hz <= 50")
        if not (isinstance(self.port, int) and 0 <= self.port <= 65535):
            raise ParameterError("port", self.port, "0..65535 (0: any free port)")
        if self.anonymous not in (None, "auto", "viewer", "operator"):
            raise ParameterError("anonymous", self.anonymous, "auto | viewer | operator | none")
        if self.runtime_mode not in ("process", "thread"):
            raise ParameterError("runtime_mode", self.runtime_mode, "process | thread")

    def runtime_config(self) -> RuntimeConfig:
        """The runtime this HMI starts."""
        return RuntimeConfig(
            speed=self.speed, rig=self.rig, controller=self.controller, plan=self.plan,
            db=self.db, seed=self.seed, publish_hz=self.publish_hz, deadman=self.deadman,
            drill_time_scale=self.drill_time_scale, drill_model=self.drill_model,
            rt_priority=self.rt_priority, cpus=tuple(self.cpus), mlock=self.mlock, bus=self.bus,
            control_timeout=self.control_timeout, carrier=self.carrier,
            allocation=self.allocation,
        )  # fmt: skip


class RigService:
    """The HMI's rig: a runtime client, and the runtime it started (module docstring)."""

    def __init__(self, cfg: HMIConfig) -> None:
        self.cfg = cfg
        self.handle: Any = None
        self.client: Any = None
        self.clients = 0  # WebSocket clients of this server
        self._started = False

    # ---- life ---------------------------------------------------------------------------------
    def start(self) -> None:
        """Start the runtime (or attach to ``runtime_dir``'s) and connect (idempotent)."""
        if self._started:
            return
        from jumboctl.runtime import RuntimeClient, start_runtime

        if self.cfg.runtime_dir is not None:
            self.client = RuntimeClient(self.cfg.runtime_dir)
        else:
            self.handle = start_runtime(self.cfg.runtime_config(), mode=self.cfg.runtime_mode)
            self.client = self.handle.client()
        self.client.warm_worker()  # the plan worker loads in the background
        self._started = True

    def stop(self, timeout: float = 15.0) -> None:
        """Disconnect; stop the runtime if this service started it."""
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.handle is not None:
            self.handle.stop(timeout)
            self.handle = None
        self._started = False

    @property
    def host(self) -> Any:
        """The runtime host itself in runtime_mode='thread' (white-box tests), else None."""
        return None if self.handle is None else self.handle.host

    def _c(self) -> Any:
        if self.client is None:
            raise CommandError(503, "the rig service is not started")
        return self.client

    @property
    def error(self) -> str | None:
        """The runtime loop's error (it stopped, the rig in safe stop), or None."""
        return self.snapshot_data.get("error")

    @property
    def running(self) -> bool:
        """True while the runtime's loop runs and answers."""
        return self.client is not None and self.client.running

    # ---- reads --------------------------------------------------------------------------------
    @property
    def snapshot(self) -> tuple[int, float, dict[str, Any], str]:
        """(seq, wall time, data, JSON text) of the newest status."""
        if self.client is None:
            return (0, 0.0, {}, "")
        return self._c().snapshot  # type: ignore[no-any-return]

    @property
    def snapshot_data(self) -> dict[str, Any]:
        """The newest status data."""
        return self.snapshot[2]

    @property
    def seq(self) -> int:
        """Sequence number of the newest snapshot."""
        return self.snapshot[0]

    def info(self) -> dict[str, Any]:
        """The rig's static description (GET /api/v1/info without the caller)."""
        return self._c().info()  # type: ignore[no-any-return]

    def plan_view(self) -> dict[str, Any]:
        """The loaded plan's holes in the face (tunnel) and boom base frames."""
        return self._c().plan_view()  # type: ignore[no-any-return]

    def mwd_index(self) -> dict[str, Any]:
        """The round's drilled holes with their MWD summaries (RuntimeClient.mwd_index)."""
        return self._c().mwd_index()  # type: ignore[no-any-return]

    def mwd_hole(self, hole_id: str) -> Any | None:
        """A drilled hole's MWD log, None if none (RuntimeClient.mwd_hole)."""
        return self._c().mwd_hole(hole_id)

    def diagnostics(self, last: int | None = None) -> dict[str, Any]:
        """The runtime's scan time and lateness, ticks, overruns; this server's clients."""
        return {**self._c().diagnostics(last), "clients": self.clients}

    def read_log(self, limit: int = 100) -> list[dict[str, Any]]:
        """The newest events of the runtime's run on disk (read-only)."""
        return self._c().read_log(limit)  # type: ignore[no-any-return]

    # ---- commands -----------------------------------------------------------------------------
    async def aexecute(self, name: str, args: Any, who: Any, client: str) -> dict[str, Any]:
        """Run a command in the runtime for ``who`` (an Identity) from ``client``; the ack.
        An e-stop is written to the board's e-stop word first (no queue can delay it)."""
        c = self._c()
        try:
            return await c.aexecute(name, args, who.wire(), client)  # type: ignore[no-any-return]
        except CommandError:
            if name != "estop":
                raise
            why = "e-stop written to the runtime's board; the rig takes it at its next tick"
            return {"command": name, "accepted": True, "move_id": None, "reason": why}

    def request_estop(self, reason: str) -> None:
        """An e-stop that waits on nothing (the board's word; seen at the next tick)."""
        self._c().request_estop(reason, "hmi")

    def heartbeat(self, client: str, who: Any = None) -> None:
        """The page's heartbeat: its jogs' dead-man, its holder's presence."""
        if self.client is not None:
            self.client.heartbeat(client, None if who is None else who.wire())

    def drop_client(self, client: str) -> None:
        """A client's connection closed: the runtime stops its jogs."""
        if self.client is not None:
            self.client.drop_client(client)

    def log_event(self, kind: str, source: str, text: str) -> None:
        """A record in the runtime's status memory (never waits)."""
        if self.client is not None:
            self.client.log_event(kind, source, text)

    def submit(self, fn: Callable[[RigService], Any]) -> None:
        """fn(self) now (the calls it makes only send frames; kept for callers of the
        in-process service of earlier versions)."""
        fn(self)

    async def aload_plan(self, data: bytes, fmt: str, who: Any) -> dict[str, Any]:
        """Parse and prepare an uploaded plan in the worker process, then install it in the
        runtime; {plan_id, holes, reachable, findings}. CommandError 422 / 409."""
        from jumboctl.runtime._plans import PlanRefusedError

        c = self._c()
        try:
            prep = await asyncio.to_thread(c.prepare_plan, data, fmt)
        except PlanRefusedError as exc:
            raise CommandError(422, f"plan: {exc}") from None
        res = await asyncio.to_thread(c.install_plan, prep, who.wire())
        return {"plan_id": res["plan_id"], "holes": res["holes"],
                "reachable": res["reachable"], "findings": prep["findings"]}  # fmt: skip
