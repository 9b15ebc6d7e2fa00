"""The rig behind the HMI: one simulated rig run in real time (or faster) on its own thread.

`RigService` owns a `jumboctl.rig` control program, its runtime, the simulated rig (the I/O
provider), the status memory and the drilling round (`jumboctl.plan.RoundRunner`). Its thread
is the PLC's executive: per supervision period it runs the commands queued since the last
tick, one `Runtime.tick` (paced to wall time t / speed), the round's state machine, and every
``1 / publish_hz`` s of wall time publishes a status snapshot (a JSON text, shared by every
client). Commands from other threads (`call`, `acall`) are queued and run on the rig thread
between ticks, so the program is never touched by two threads and a command's effect starts
with the next tick (≤ one supervision period of rig time).

The remote jog is a dead-man twice over: the program stops a jog whose refreshes stop
(`RigProgram.jog`, ``hold`` s of rig time), and the service stops it when ``deadman`` s of
WALL time pass without a refresh from its client, or at once when that client's connection
closes (`drop_client`).

The touch screen's e-stop is the program's safe-stop command (`RigProgram.request_safe_stop`):
all joints off (valves neutral from the next fast cycle), the pump tripped, SAFE_STOP until a
reset. It is not a safety-rated stop: on a machine the e-stop is the hard-wired circuit
(ISO 13850, ISO 13849-1), which the simulated cab's panel models (di ``estop_ok``).

Scan statistics (`diagnostics`): the scan time of each tick (program + plant, without the
wait) and its lateness (how long after its due wall time the tick started), over the last
4096 ticks.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import json
import logging
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from jumboctl.errors import ParameterError

T = TypeVar("T")
#: the most holes a plan served by the HMI may have (a round of a large face has 150-250)
MAX_HOLES = 500
_log = logging.getLogger("jumboctl.hmi")
_RING = 4096


class CommandError(Exception):
    """A command the HMI refuses before the program sees it (HTTP status, one-line detail)."""

    def __init__(self, status: int, detail: str) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail


@dataclass(frozen=True)
class HMIConfig:
    """What `jumboctl serve` runs (SI; the plan is a file path, 'example' or None)."""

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
    rt_priority: int = 0
    bus: str | None = None

    def __post_init__(self) -> None:
        checks: list[tuple[str, float, float, float]] = [
            ("speed", self.speed, 0.1, 20.0),
            ("publish_hz", self.publish_hz, 1.0, 200.0),
            ("stream_hz", self.stream_hz, 1.0, 50.0),
            ("deadman", self.deadman, 0.05, 5.0),
            ("drill_time_scale", self.drill_time_scale, 0.001, 1.0),
        ]
        for key, v, lo, hi in checks:
            if not (isinstance(v, int | float) and math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(key, v, f"{lo} <= {key} <= {hi}")
        if self.bus not in (None, "virtual"):
            raise ParameterError("bus", self.bus, "none | virtual (CANopen on a virtual channel)")
        if not (isinstance(self.rt_priority, int) and 0 <= self.rt_priority <= 99):
            raise ParameterError("rt_priority", self.rt_priority, "0 (normal) .. 99 (SCHED_FIFO)")
        if not (isinstance(self.port, int) and 0 <= self.port <= 65535):
            raise ParameterError("port", self.port, "0..65535 (0: any free port)")
        if 2.0 * self.deadman * self.speed > 60.0:
            why = (f"<= {30.0 / self.speed:g} s at speed {self.speed:g} (the program's jog "
                   "hold, 2 x deadman x speed, is at most 60 s)")
            raise ParameterError("deadman", self.deadman, why)
        if self.plan is not None and self.plan != "none" and self.db is None:
            raise ParameterError("db", None, "a status memory file when a plan is loaded (the "
                                 "round records every hole there)")  # fmt: skip
        if self.anonymous not in (None, "auto", "viewer", "operator"):
            raise ParameterError("anonymous", self.anonymous, "auto | viewer | operator | none")


class RigService:
    """The simulated rig, its program and its round, on a thread (module docstring)."""

    def __init__(self, cfg: HMIConfig) -> None:
        from jumboctl.rig import (
            AlarmManager,
            RigProgram,
            Runtime,
            SimulatedRig,
            StatusMemory,
            load_rig,
            with_controller,
        )

        self.cfg = cfg
        rcfg, _ = load_rig(cfg.rig)
        if cfg.controller is not None:
            rcfg = with_controller(rcfg, cfg.controller)
        self.rig_cfg = rcfg
        self.memory = None
        if cfg.db is not None:
            db = Path(cfg.db)
            db.parent.mkdir(parents=True, exist_ok=True)
            self.memory = StatusMemory(
                db, rig=rcfg.name,
                config={"command": "serve", "speed": cfg.speed, "plan": cfg.plan,
                        "controller": cfg.controller, "seed": cfg.seed},
                snapshot_period=max(rcfg.timing.snapshot_period, 5.0),
            )  # fmt: skip
        self.sim = SimulatedRig(rcfg, seed=cfg.seed)
        self.program = RigProgram(rcfg, memory=self.memory, alarms=AlarmManager())
        self.master: Any = None
        if cfg.bus is None:
            self.runtime = Runtime(self.program, self.sim, record=False)
        else:  # the same program and plant, the process image over CANopen nodes
            from jumboctl.bus import open_bus_rig

            _, self.runtime, self.master = open_bus_rig(
                rcfg, sim=self.sim, program=self.program, record=False
            )
        self.runtime.speed = cfg.speed
        self.runtime.overrun_limit = rcfg.timing.watchdog_factor * rcfg.timing.supervision_period
        # warm-up, unpaced: the first input image (the measured joints are known) and every
        # compiled kernel of a tick loaded, so that the paced ticks start on time
        for _ in range(5):
            self.runtime.tick()
        self.runtime.realtime = True
        self.plan: Any = None
        self.runner: Any = None
        self.selected_hole: str | None = None
        self._plan_view: dict[str, Any] = _plan_view(None, None)
        plan = _load_plan(cfg.plan)
        if plan is not None:
            self._install(plan, *self._build_runner(plan))
        # command queue (rig thread) and snapshot (any thread)
        self._queue: list[tuple[Callable[[RigService], Any], concurrent.futures.Future[Any]]] = []
        self._qlock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._thread_id: int | None = None
        #: the newest published snapshot: (seq, wall time, data, JSON text), replaced whole
        self.snapshot: tuple[int, float, dict[str, Any], str] = (0, 0.0, {}, "")
        self._seq = 0
        self._last_publish = -math.inf
        self._estop: str | None = None  # an e-stop request that bypasses the command queue
        self._started = False
        # dead-man: actuator -> (client id, wall time of the last refresh)
        self._jogs: dict[str, tuple[str, float]] = {}
        # scan statistics
        self._scan = np.zeros(_RING)
        self._late = np.zeros(_RING)
        self._k = 0
        self.clients = 0
        self.scheduling = "normal"
        self.error: BaseException | None = None
        self._publish(time.time())

    # ---- the round ------------------------------------------------------------------------------
    def _build_runner(self, plan: Any) -> tuple[Any, dict[str, Any]]:
        """A prepared RoundRunner for ``plan`` and its plan view (any thread: laser positioning,
        IK of every hole and LKH sequencing take 0.1-2 s, which must not stall the rig thread;
        it reads the measured joints, nothing else of the rig)."""
        from jumboctl.plan import RoundRunner, RoundSettings

        if len(plan.holes) > MAX_HOLES:
            raise ParameterError("plan.holes", len(plan.holes), f"at most {MAX_HOLES} holes")
        settings = RoundSettings(seed=self.cfg.seed, controller=self.cfg.controller or "fuzzy")
        runner = RoundRunner(
            plan, settings, program=self.program, runtime=self.runtime, sim=self.sim,
            memory=self.memory, operator="hmi", drill_in_rig_time=True,
            drill_time_scale=self.cfg.drill_time_scale,
        )  # fmt: skip
        ok, why = runner.prepare()
        if not ok:
            raise ParameterError("plan", plan.plan_id, f"a plan the rig can prepare ({why})")
        return runner, _plan_view(plan, runner)

    def _install(self, plan: Any, runner: Any, view: dict[str, Any]) -> None:
        """Make a prepared plan and round current (rig thread, or before the thread starts)."""
        self.plan, self.runner, self._plan_view = plan, runner, view
        self.selected_hole = None

    async def aexecute(self, name: str, args: Any, who: Any, client: str) -> dict[str, Any]:
        """`execute` from the event loop: an e-stop is also requested past the command queue
        (it acts before the next tick even if the queue is stuck), and a round started after
        the last one ended is prepared afresh off the rig thread first."""
        if name == "estop":
            self.request_estop(f"HMI e-stop ({who.name})")
            try:
                return await self.acall(lambda s: s.execute(name, args, who, client), 2.0)
            except CommandError:
                why = "e-stop requested; the rig takes it before its next tick"
                return {"command": name, "accepted": True, "move_id": None, "reason": why}
        rn = self.runner
        if name == "round_start" and rn is not None and rn.ended:
            runner, view = await asyncio.to_thread(self._build_runner, self.plan)
            await self.acall(lambda s: s._install(s.plan, runner, view) if s.runner is rn else None)
        return await self.acall(lambda s: s.execute(name, args, who, client))

    # ---- thread -----------------------------------------------------------------------------
    def start(self) -> None:
        """Start the rig thread (idempotent)."""
        if self._thread is not None:
            return
        self._started = True
        self._thread = threading.Thread(target=self._loop, name="jumboctl-rig", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the rig thread and close the status memory (commits what it holds)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        self._fail_pending("the rig service stopped")
        if self.memory is not None:
            self.memory.close()
            self.memory = None
        if self.master is not None:
            self.master.close()
            if self.master.nodes is not None:
                self.master.nodes.close()
            self.master = None

    @property
    def running(self) -> bool:
        """True while the rig thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def _loop(self) -> None:
        self._thread_id = threading.get_ident()
        self._set_scheduling()
        rt = self.runtime
        rt._wall0 = None  # the wall clock starts with the thread
        try:
            while not self._stop.is_set():
                w0 = time.perf_counter()
                due = None if rt._wall0 is None else rt._wall0 + rt.t / rt.speed
                late = 0.0 if due is None else max(0.0, w0 - due)
                self._take_estop()
                self._run_queue()
                self._deadman(time.monotonic())
                busy0 = rt.wall_fast + rt.wall_super
                q_work = time.perf_counter() - w0  # commands and the dead-man, in the scan
                rt.tick()
                if self.runner is not None:
                    self.runner.on_tick()
                if self.memory is not None:
                    self.memory.maybe_commit(rt.t)
                scan = rt.wall_fast + rt.wall_super - busy0 + q_work
                now = time.time()
                if now - self._last_publish >= 1.0 / self.cfg.publish_hz:
                    p0 = time.perf_counter()
                    self._publish(now)
                    scan += time.perf_counter() - p0
                k = self._k % _RING
                self._scan[k] = scan
                self._late[k] = late
                self._k += 1
        except Exception as exc:  # the rig thread must not die silently: safe state, logged
            self.error = exc
            _log.exception("rig thread stopped by an error; the rig is in safe stop")
            self.program.request_safe_stop(f"rig thread error: {type(exc).__name__}: {exc}")
            self._publish(time.time())
            self._fail_pending(f"the rig thread stopped: {type(exc).__name__}: {exc}")

    def _set_scheduling(self) -> None:
        """SCHED_FIFO for the rig thread when rt_priority > 0 (Linux; needs CAP_SYS_NICE).
        Refused: the thread runs under normal scheduling, and the memory says why."""
        self.scheduling = "normal"
        p = self.cfg.rt_priority
        if p <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(p))  # this thread only
            self.scheduling = f"SCHED_FIFO {p}"
        except (AttributeError, OSError) as exc:
            self.scheduling = f"normal (SCHED_FIFO {p} refused: {exc})"
        self.log_event("event", "hmi", f"rig thread scheduling: {self.scheduling}")

    def _run_queue(self) -> None:
        with self._qlock:
            todo, self._queue = self._queue, []
        for fn, fut in todo:
            if not fut.set_running_or_notify_cancel():  # its caller gave up before it ran
                continue
            try:  # running: a caller's timeout can no longer cancel it
                fut.set_result(fn(self))
            except Exception as exc:
                fut.set_exception(exc)

    def _fail_pending(self, why: str) -> None:
        with self._qlock:
            todo, self._queue = self._queue, []
        for _, fut in todo:
            if fut.set_running_or_notify_cancel():
                fut.set_exception(CommandError(503, why))

    def request_estop(self, reason: str) -> None:
        """An e-stop that does not wait in the command queue (any thread): the rig thread
        takes it before its next tick; with the rig thread stopped, at once."""
        self._estop = reason
        if self._started and not self.running:
            self._take_estop()

    def _take_estop(self) -> None:
        reason, self._estop = self._estop, None
        if reason is not None:
            self.log_event("safety", "hmi", f"e-stop taken: {reason}")
            self.jog_stop(None)
            rn = self.runner
            if rn is not None and rn.state == "running":
                rn.pause(reason)
            self.program.request_safe_stop(reason)

    def _dead(self) -> CommandError | None:
        if self._started and not self.running:
            why = "stopped" if self.error is None else f"stopped on an error: {self.error}"
            return CommandError(503, f"the rig thread {why}; restart jumboctl serve")
        return None

    def call(self, fn: Callable[[RigService], T], timeout: float = 5.0) -> T:
        """Run fn(service) on the rig thread and return its result (directly when not started
        or when called from the rig thread)."""
        if threading.get_ident() == self._thread_id or not self._started:
            return fn(self)
        fut = self._enqueue(fn)
        try:
            return fut.result(timeout)
        except concurrent.futures.TimeoutError:
            raise CommandError(503, f"rig busy: no answer within {timeout:g} s") from None

    def _enqueue(self, fn: Callable[[RigService], T]) -> concurrent.futures.Future[T]:
        """fn queued for the rig thread; CommandError 503 if that thread has stopped."""
        dead = self._dead()
        if dead is not None:
            raise dead
        fut: concurrent.futures.Future[T] = concurrent.futures.Future()
        with self._qlock:
            self._queue.append((fn, fut))
        return fut

    def submit(self, fn: Callable[[RigService], Any]) -> concurrent.futures.Future[Any]:
        """Queue fn(service) for the rig thread without waiting (it runs even if nobody
        waits: a connection's clean-up)."""
        fut: concurrent.futures.Future[Any] = concurrent.futures.Future()
        if not self._started:
            try:
                fut.set_result(fn(self))
            except Exception as exc:
                fut.set_exception(exc)
            return fut
        if self._dead() is not None:  # nothing left to clean up on a stopped rig
            fut.set_exception(self._dead())  # type: ignore[arg-type]
            return fut
        with self._qlock:
            self._queue.append((fn, fut))
        return fut

    async def acall(self, fn: Callable[[RigService], T], timeout: float = 5.0) -> T:
        """`call` from an event loop without blocking it (CommandError 503 when the rig thread
        does not answer in time or has stopped)."""
        if not self._started:
            return fn(self)
        fut = self._enqueue(fn)
        try:
            return await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(fut)), timeout)
        except TimeoutError:
            fut.cancel()  # not run yet: it never will; running: it finishes, unobserved
            raise CommandError(503, f"rig busy: no answer within {timeout:g} s") from None

    # ---- commands (rig thread) ----------------------------------------------------------------
    def execute(self, name: str, args: Any, who: Any, client: str) -> dict[str, Any]:
        """Run one validated command (jumboctl.hmi._commands) for ``who`` (an Identity) from
        ``client``; the program's records carry who sent it. Returns the Ack as a dict;
        CommandError for a command that names what does not exist."""
        pg = self.program
        old = pg.command_source
        pg.command_source = who.source
        try:
            ack = self._dispatch(name, args, who, client)
        except ParameterError as exc:  # the rig layer names the key, value and allowed range
            self.log_event("command", who.source, f"{name}: refused (invalid: {exc})")
            raise CommandError(422, f"{name}: {exc}") from None
        finally:
            pg.command_source = old
        # the answer names the command sent (the program's own name may differ: 'move')
        return {"command": name, "accepted": ack.accepted, "reason": ack.reason,
                "move_id": ack.move_id}  # fmt: skip

    def _ack(self, command: str, ok: bool, reason: str = "") -> Any:
        from jumboctl.rig import Ack

        self.log_event("command", self.program.command_source,
                       f"{command}: {'accepted' if ok else 'refused'}"
                       + (f" ({reason})" if reason else ""))  # fmt: skip
        return Ack(command, ok, reason)

    def log_event(self, kind: str, source: str, text: str) -> None:
        """An event record in the status memory at the rig's time (rig thread)."""
        if self.memory is not None:
            self.memory.event(self.runtime.t, kind, source, text)

    def _actuator(self, name: str | None, allow_enc: bool = False) -> None:
        names = list(self.program.names)
        if allow_enc:
            names += [f"enc.{e.joint}" for e in self.rig_cfg.encoders]
        if name is not None and name not in names:
            raise CommandError(422, f"actuator: {name!r} is not one of {', '.join(names)}")

    def _hole(self, hole_id: str | None) -> None:
        if hole_id is None:
            return
        if self.plan is None:
            raise CommandError(409, "no drill plan loaded (jumboctl serve --plan FILE)")
        if hole_id not in {h.hole_id for h in self.plan.holes}:
            raise CommandError(404, f"hole_id: {hole_id!r} is not in plan {self.plan.plan_id}")

    def _dispatch(self, name: str, a: Any, who: Any, client: str) -> Any:
        pg = self.program
        rn = self.runner
        round_busy = rn is not None and rn.state == "running"
        if name == "reset":
            return pg.reset()
        if name == "acknowledge":
            return pg.acknowledge(a.code, a.source)
        if name == "pump_start":
            return pg.pump_start()
        if name == "pump_stop":
            return pg.pump_stop()
        if name == "operation":
            if round_busy and a.mode == "manual":
                return self._ack("operation", False, "a round is running; pause it first")
            return pg.set_operation(a.mode)
        if name == "stop":
            if round_busy:
                rn.pause(f"stop command ({who.name})")
            self.jog_stop(None)
            return pg.stop()
        if name == "estop":
            self.jog_stop(None)
            if rn is not None and rn.state == "running":
                rn.pause(f"e-stop ({who.name})")
            return pg.request_safe_stop(f"HMI e-stop ({who.name})")
        if name == "estop_release":
            self.sim.set_panel(estop_ok=True)
            return self._ack("estop_release", True, "cab e-stop released; reset to restart")
        if name == "enable":
            self.sim.set_panel(enable=a.on)
            return self._ack("enable", True, "enabling device " + ("held" if a.on else "released"))
        if name == "jog":
            self._actuator(a.actuator)
            return self.jog(client, a.actuator, a.lever)
        if name == "jog_stop":
            self._actuator(a.actuator)
            return self.jog_stop(a.actuator)
        if name in ("move_to_hole", "move_joints") and round_busy:
            return self._ack(name, False, "a round is running; pause or abort it first")
        if name == "move_to_hole":
            self._hole(a.hole_id)
            q = rn.targets_q(a.hole_id)
            if q is None:
                why = rn.skipped_ik.get(a.hole_id, "no joint target")
                return self._ack("move_to_hole", False, f"hole {a.hole_id}: {why}")
            self.selected_hole = a.hole_id
            ack = pg.move_joints(q, mode=a.mode)
            from jumboctl.rig import Ack

            return Ack("move_to_hole", ack.accepted, ack.reason, ack.move_id)
        if name == "move_joints":
            return pg.move_joints(a.q, mode=a.mode, travel=a.travel_m)
        if name == "select_hole":
            self._hole(a.hole_id)
            self.selected_hole = a.hole_id
            return self._ack("select_hole", True, a.hole_id or "none")
        if name.startswith("round_"):
            if rn is None:
                raise CommandError(409, "no drill plan loaded (jumboctl serve --plan FILE)")
            if name == "round_start":
                ok, why = rn.start()  # an ended round is renewed first (aexecute)
            elif name == "round_pause":
                ok, why = rn.pause(f"operator ({who.name})")
            elif name == "round_resume":
                ok, why = rn.resume()
            else:
                ok, why = rn.abort(f"operator ({who.name})")
            return self._ack(name, ok, why)
        if name == "inject_fault":
            self._actuator(a.actuator, allow_enc=True)
            self.sim.inject_fault(a.actuator, a.kind, self.runtime.t + a.delay_s)
            return self._ack("inject_fault", True, f"{a.kind} on {a.actuator} "
                             f"at t = {self.runtime.t + a.delay_s:.2f} s")  # fmt: skip
        raise CommandError(404, f"unknown command {name!r}")

    # ---- plan and log -------------------------------------------------------------------------
    def plan_view(self) -> dict[str, Any]:
        """The plan's holes in the face (tunnel) frame and the boom base frame (any thread:
        built when the plan is installed)."""
        return self._plan_view

    def parse_plan(self, data: bytes, fmt: str) -> tuple[Any, Any, dict[str, Any], list[Any]]:
        """A drill plan sent by a client (any thread): IREDES XML, JSON or CSV bytes parsed as
        a file named upload.<fmt> (safe XML: no entities, no network; errors name the line),
        then prepared (`_build_runner`). Returns (plan, runner, view, findings); CommandError
        422 for a file that does not parse or a plan the rig cannot prepare."""
        import tempfile

        from jumboctl.errors import ConfigFormatError
        from jumboctl.plan import load_plan, validate_plan

        with tempfile.TemporaryDirectory(prefix="jumboctl-plan-") as tmp:
            path = Path(tmp) / f"upload.{fmt}"
            path.write_bytes(data)
            try:
                plan = load_plan(path)
                runner, view = self._build_runner(plan)
            except (ConfigFormatError, ParameterError, ValueError) as exc:
                text = str(exc).replace(str(path.parent) + "/", "")
                raise CommandError(422, f"plan: {text}") from None
        return plan, runner, view, [f.to_dict() for f in validate_plan(plan)]

    def install_plan(self, plan: Any, runner: Any, view: dict[str, Any], who: Any) -> None:
        """Make an uploaded plan current (rig thread); CommandError 409 while a round runs or
        is paused."""
        rn = self.runner
        if rn is not None and rn.state in ("running", "paused"):
            raise CommandError(409, f"a round is {rn.state}; abort it before loading a plan")
        self._install(plan, runner, view)
        self.log_event("command", who.source,
                       f"plan: accepted ({plan.plan_id}, {len(plan.holes)} holes)")  # fmt: skip

    def read_log(self, limit: int = 100) -> list[dict[str, Any]]:
        """The newest ``limit`` events of this run that are on disk (any thread: a read-only
        connection; the rig commits every commit_period of rig time)."""
        from jumboctl.rig import MemoryReader

        if self.cfg.db is None or self.memory is None:
            return []
        run = self.memory.run_id
        with MemoryReader(self.cfg.db) as rd:  # what is committed (every commit_period)
            rows = rd.query("events", run=run, limit=limit, newest=True)
        return [
            {"t_s": r["t"], "kind": r["kind"], "source": r["source"], "text": r["text"]}
            for r in rows
        ]

    # ---- dead-man -----------------------------------------------------------------------------
    def jog(self, client: str, actuator: str, lever: float) -> Any:
        """A remote jog from ``client`` (rig thread): the program's jog + the wall dead-man."""
        # the program's own dead-man (rig time) backs up the service's (wall time) at 2x
        hold = min(60.0, max(2.0 * self.cfg.deadman * self.cfg.speed, 2 * self.program.ts))
        ack = self.program.jog(actuator, lever, hold=hold)
        if ack.accepted and lever != 0.0:
            self._jogs[actuator] = (client, time.monotonic())
        else:
            self._jogs.pop(actuator, None)
        return ack

    def heartbeat(self, client: str) -> None:
        """The page's heartbeat (rig thread): refreshes the dead-man of every jog ``client``
        holds (the wall clock here, the program's hold by re-issuing the same lever)."""
        now = time.monotonic()
        live = self.program.jogging()
        for act, (c, _) in list(self._jogs.items()):
            if c == client and act in live:
                self.jog(client, act, live[act])
                self._jogs[act] = (client, now)

    def jog_stop(self, actuator: str | None) -> Any:
        """End a remote jog (rig thread)."""
        if actuator is None:
            self._jogs.clear()
        else:
            self._jogs.pop(actuator, None)
        return self.program.jog_stop(actuator)

    def _deadman(self, now: float) -> None:
        if not self._jogs:
            return
        live = self.program.jogging()
        for act, (client, t_last) in list(self._jogs.items()):
            if act not in live:
                del self._jogs[act]
            elif now - t_last > self.cfg.deadman:
                del self._jogs[act]
                self._jog_stop_as(act, f"hmi:dead-man({client})")
                if self.memory is not None:
                    self.memory.event(self.runtime.t, "safety", client,
                                      f"jog of {act} stopped: no refresh for "
                                      f"{self.cfg.deadman:.2f} s (dead-man)")  # fmt: skip

    def _jog_stop_as(self, actuator: str, source: str) -> None:
        pg = self.program
        old, pg.command_source = pg.command_source, source
        try:
            pg.jog_stop(actuator)
        finally:
            pg.command_source = old

    def drop_client(self, client: str) -> None:
        """A client's connection closed: stop every jog it holds (rig thread)."""
        for act, (c, _) in list(self._jogs.items()):
            if c == client:
                del self._jogs[act]
                self._jog_stop_as(act, f"hmi:connection({client})")
                if self.memory is not None:
                    self.memory.event(self.runtime.t, "safety", client,
                                      f"jog of {act} stopped: connection lost")  # fmt: skip

    # ---- status -----------------------------------------------------------------------------
    def _publish(self, now: float) -> None:
        data = self.status()
        self._seq += 1
        msg = {"type": "status", "seq": self._seq, "t_wall": now, "data": data}
        try:  # the common case: plain JSON (a NaN or a numpy value makes it fail)
            text = json.dumps(msg, separators=(",", ":"), allow_nan=False)
        except (ValueError, TypeError):
            data = _clean(data)
            msg["data"] = data
            text = json.dumps(msg, separators=(",", ":"), allow_nan=False, default=_json_default)
        self.snapshot = (self._seq, now, data, text)  # one assignment: readers see one snapshot
        self._last_publish = now

    @property
    def seq(self) -> int:
        """Sequence number of the newest snapshot."""
        return self.snapshot[0]

    @property
    def snapshot_data(self) -> dict[str, Any]:
        """The newest snapshot's data (JSON-safe)."""
        return self.snapshot[2]

    def status(self) -> dict[str, Any]:
        """The program's status with the boom's frame origins, the round, the panel (rig
        thread; other threads read `snapshot_data`, the published copy made JSON-safe)."""
        from jumboctl.boom import frames_nb

        pg = self.program
        out = pg.status()
        geo = pg.layout.boom.params.geo
        # compiled frames, unchecked: a measured pose may sit a hair outside the joint limits
        R, o = frames_nb(np.asarray(pg.q_meas, float), geo)
        cradle = o[6] - geo[1] * R[6][:, 2]  # the feed cradle, a_f below the wrist
        collar, u = o[7], R[7][:, 0]
        # base, boom root, boom tip (wrist), feed cradle, collar (feed front)
        pts = np.stack([o[0], o[1], o[3], cradle, collar])
        out["boom"] = {
            "points_base_m": _finite(pts).tolist(),
            "collar_base_m": _finite(collar).tolist(),
            "direction": _finite(u).tolist(),
            "bit_base_m": _finite(collar + max(0.0, pg.travel_meas) * u).tolist(),
        }
        out["round"] = None if self.runner is None else self.runner.status()
        out["selected_hole"] = self.selected_hole
        out["jog"] = pg.jogging()
        di = self.sim.inputs
        out["panel"] = {"estop_ok": di.get("estop_ok") >= 0.5, "enable": di.get("enable") >= 0.5}
        out["speed"] = self.cfg.speed
        out["error"] = None if self.error is None else str(self.error)
        return out

    def diagnostics(self, last: int | None = None) -> dict[str, Any]:
        """Scan time and lateness over the last ``last`` ticks (s; default: up to 4096),
        ticks, overruns, clients."""
        n = min(self._k, _RING) if last is None else min(self._k, _RING, max(1, int(last)))

        def stats(a: np.ndarray) -> dict[str, float] | None:
            if n == 0:
                return None
            k = self._k % _RING
            idx = (np.arange(k - n, k)) % _RING  # the newest n entries of the ring
            v = a[idx]
            return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)),
                    "max": float(v.max()), "mean": float(v.mean())}  # fmt: skip

        return {
            "ticks": int(self.runtime.ticks), "window": n, "overruns": int(self.runtime.overruns),
            "period_s": self.program.ts / self.cfg.speed, "speed": self.cfg.speed,
            "scan_s": stats(self._scan), "lateness_s": stats(self._late),
            "clients": self.clients, "rig_time_s": self.runtime.t,
            "scheduling": self.scheduling, "state": self.program.state,
        }  # fmt: skip


def _plan_view(plan: Any, rn: Any) -> dict[str, Any]:
    """The plan's holes in the face (tunnel) frame and in the boom base frame, the contour,
    the drilling order (JSON-able)."""
    if plan is None or rn is None:
        return {"plan_id": None, "holes": [], "profile_face_m": [], "order": []}
    from jumboctl.boom._placement import transform_points

    T = np.asarray(rn.base_from_tunnel, float)  # T_B<-N, from the laser-estimated rig pose
    holes = []
    for h in plan.holes:
        q = rn.targets_q(h.hole_id)
        holes.append({
            "hole_id": h.hole_id, "type": str(h.hole_type),
            "collar_face_m": [float(h.collar[1]), float(h.collar[2])],
            "collar_base_m": transform_points(T, h.collar).tolist(),
            "toe_base_m": transform_points(T, h.toe).tolist(),
            "reachable": q is not None,
            "reason": "" if q is not None else rn.skipped_ik.get(h.hole_id, ""),
        })  # fmt: skip
    prof = plan.profile
    contour = prof.outline(91) if prof is not None else np.zeros((0, 2))
    face_x = float(transform_points(T, plan.holes[0].collar)[0]) if holes else 0.0
    return _clean({
        "plan_id": plan.plan_id, "holes": holes,
        "profile_face_m": np.asarray(contour).tolist(), "face_x_base_m": face_x,
        "order": list(rn.order),
    })  # fmt: skip


def _load_plan(spec: str | None) -> Any:
    if spec is None or spec == "none":
        return None
    from jumboctl.plan import example_plan, load_plan

    return example_plan() if spec == "example" else load_plan(spec)


def _finite(a: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(a), a, 0.0)


def _clean(obj: Any) -> Any:
    """JSON-safe copy: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, float | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray | np.generic):
        return _clean(o)
    return str(o)
