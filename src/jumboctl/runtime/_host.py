"""The runtime host: the rig's control program, its I/O and its round, in a process of its own.

`RuntimeHost` owns a `jumboctl.rig.RigProgram`, its `Runtime`, the I/O provider (the simulated
rig, or CANopen nodes on a virtual bus), the status memory and the drilling round
(`jumboctl.plan.RoundRunner`). It does nothing else: every other part of jumboctl (the HMI, the
OPC UA server, the CLI, scripts) is a client that reads the status board and sends frames to
the command socket (`jumboctl.runtime.RuntimeClient`).

One thread, one loop, per supervision period Ts (wall period Ts / speed):

    lateness = now - due          a tick later than watchdog_factor * Ts trips the watchdog
    e-stop word on the board      -> safe stop (no queue in between)
    Runtime.tick                  supervision, the fused fast task and plant
    RoundRunner.on_tick, memory commit, status snapshot (every 1 / publish_hz wall s)
    idle until the next due time: the command socket is served (epoll), frames bounded in
    size (jumboctl.runtime._wire) and rate (a token bucket per connection), at most one
    frame at a time and never past the due time; the young GC generation collected when
    the slack allows (the collector is otherwise off in the loop, the start-up heap frozen)

Real-time measures (`RuntimeConfig`): CPU affinity (os.sched_setaffinity), SCHED_FIFO
(os.sched_setscheduler, needs CAP_SYS_NICE), mlockall (MCL_CURRENT | MCL_FUTURE, needs
CAP_IPC_LOCK or a memlock limit); what was granted or refused is in the snapshot's
``runtime`` block and in the status memory.

Control location: one station (cab, remote, office, opcua) holds control at a time. The first
operator command while nobody holds it takes control; a second station asks with
``control_take`` and gets it when the holder accepts (``control_accept``), or at once when the
holder has been silent for control_timeout; a request the holder does not answer lapses after
control_timeout. The stops (e-stop, stop, jog stop) work from every station.

The remote jog is a dead-man twice over: the program stops a jog whose refreshes stop (rig
time), and the host stops it when ``deadman`` s of wall time pass without a refresh from its
client, or at once when that client's session or connection ends.

The e-stop here is the program's safe-stop command (`RigProgram.request_safe_stop`): valves
neutral from the next fast cycle, the pump tripped, SAFE_STOP until a reset. On a machine the
e-stop is the hard-wired circuit (ISO 13850, ISO 13849-1), modelled by the simulated cab panel.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import ctypes
import ctypes.util
import gc
import json
import logging
import math
import os
import re
import selectors
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl.errors import ParameterError
from jumboctl.runtime import _wire as wire
from jumboctl.runtime._board import STATE_RUNNING, STATE_STOPPED, StatusBoard
from jumboctl.runtime._carrier import carrier_info
from jumboctl.runtime._config import RuntimeConfig

_log = logging.getLogger("jumboctl.runtime")
#: the most holes a plan served by the runtime may have (a round of a large face has 150-250)
MAX_HOLES = 500
#: the scan watchdog's limit (wall s) of a host run on a thread (tests), at least
THREAD_WATCHDOG = 0.5
#: commands any station may send, holding control or not
FREE = frozenset({"estop", "stop", "jog_stop", "control_take", "control_accept",
                  "control_refuse", "control_release"})  # fmt: skip
STATIONS = ("cab", "remote", "office", "opcua", "script")
_OUT_MAX = 4 * 2**20  # bytes queued for a client that does not read: beyond, it is dropped


class CommandError(Exception):
    """A command refused before the program sees it (HTTP-like status, one-line detail)."""

    def __init__(self, status: int, detail: str) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail


class Who:
    """The sender of a command as a client vouches for it: name, role, station, record source."""

    __slots__ = ("name", "role", "source", "station")

    def __init__(self, d: Any) -> None:
        if not isinstance(d, dict):
            raise CommandError(400, "who: an object {name, role, station, source}")
        self.name = str(d.get("name", "?"))[:64]
        self.role = d.get("role")
        if self.role not in ("viewer", "operator"):
            raise CommandError(400, f"who.role: {self.role!r}; allowed: viewer, operator")
        self.station = d.get("station", "remote")
        if self.station not in STATIONS:
            raise CommandError(400, f"who.station: {self.station!r}; allowed: {STATIONS}")
        self.source = str(d.get("source") or f"{self.station}:{self.name}({self.role})")[:96]

    @property
    def key(self) -> tuple[str, str]:
        """(station, name): who holds control."""
        return (self.station, self.name)


class _Conn:
    """One client connection: its input buffer, output queue and door bucket."""

    def __init__(self, sock: socket.socket, cid: int, cfg: RuntimeConfig) -> None:
        self.sock = sock
        self.cid = cid
        self.inbuf = bytearray()
        self.out = bytearray()
        self.bucket = wire.Bucket(cfg.door_rate, cfg.door_burst)
        self.refused = 0
        self.hold = False  # its turn ended with a command: the next frames wait for a tick
        self.watched = True  # registered with the selector


class RuntimeHost:
    """The rig and its loop (module docstring). `run()` blocks until `stop()` or a shutdown
    frame; `run_dir` holds the command socket ``cmd.sock``, the board ``board`` and
    ``info.json`` (the rig's static description)."""

    def __init__(self, cfg: RuntimeConfig, run_dir: str | Path, *, in_thread: bool = False,
                 parent: int | None = None, orphan_grace: float = 30.0) -> None:  # fmt: skip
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
        self.in_thread = in_thread
        self._looping = False  # True once run() has started the loop
        #: the starter's pid: when it is gone and no client has attached for orphan_grace s,
        #: the rig is stopped safe and the runtime ends (no runtime is left running unowned)
        self.parent = parent
        self.orphan_grace = orphan_grace
        self._orphan_since: float | None = None
        self._next_parent_check = 0.0
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True, mode=0o700)
        os.chmod(self.run_dir, 0o700)
        #: carrier mode (RuntimeConfig.carrier): the CarrierRig of N booms, else None
        self.crig: Any = None
        self.carrier: Any = None
        if cfg.carrier is not None:
            from jumboctl.rig import load_carrier

            self.carrier, _ = load_carrier(cfg.carrier)
            rcfg = self.carrier.rig_config(0)  # boom 0's: the top-level status and info
        else:
            rcfg, _ = load_rig(cfg.rig)
        if cfg.controller is not None:
            rcfg = with_controller(rcfg, cfg.controller)
        self.rig_cfg = rcfg
        self.memory: Any = None
        if cfg.db is not None:
            db = Path(cfg.db)
            db.parent.mkdir(parents=True, exist_ok=True)
            conf = {"command": "runtime", "speed": cfg.speed, "plan": cfg.plan,
                    "controller": cfg.controller, "seed": cfg.seed}  # fmt: skip
            if self.carrier is not None:
                conf["carrier"] = self.carrier.name
            self.memory = StatusMemory(
                db, rig=rcfg.name if self.carrier is None else self.carrier.name, config=conf,
                snapshot_period=max(rcfg.timing.snapshot_period, 5.0),
            )  # fmt: skip
        self.master: Any = None
        #: every boom's program and runtime (one boom: [program], [runtime])
        self.programs: list[Any]
        self.runtimes: list[Any]
        if self.carrier is not None:
            self._init_carrier(cfg)
        else:
            self.sim = SimulatedRig(rcfg, seed=cfg.seed)
            self.program = RigProgram(rcfg, memory=self.memory, alarms=AlarmManager())
            if cfg.bus is None:
                self.runtime = Runtime(self.program, self.sim, record=False)
            else:  # the same program and plant, the process image over CANopen nodes
                from jumboctl.bus import open_bus_rig

                _, self.runtime, self.master = open_bus_rig(
                    rcfg, sim=self.sim, program=self.program, record=False
                )
            self.programs, self.runtimes = [self.program], [self.runtime]
        for rt in self.runtimes:
            rt.speed = cfg.speed
            rt.realtime = False  # the host paces (it serves commands while it waits)
        self.limit = rcfg.timing.watchdog_factor * rcfg.timing.supervision_period
        if in_thread:  # a host on a thread shares its interpreter with a test: a looser watchdog
            self.limit = max(self.limit, THREAD_WATCHDOG)
        # warm-up, unpaced: the first input image and every compiled kernel of a tick loaded
        if self.crig is not None:
            for _ in range(5):
                self.crig.step()
            for mode in ("sync", "sequenced"):  # a move's path check (25 ms on a first call)
                q = self.programs[0].q_meas.copy()
                self.crig.path_clear(0, self.crig.direct_path(0, q, mode))
        else:
            for _ in range(5):
                self.runtime.tick()
            self.runtime.warm_drilling()  # and the drilling path's (the round drills on the rig)
        # and the MWD writer's imports (pandas inside pyarrow, ~0.4-1 s of held GIL): else a
        # runtime started without a plan took them on its plan-intake thread at the first
        # upload, beside the loop (a watchdog trip)
        _warm_mwd()
        self.plan: Any = None
        self.runner: Any = None
        self.plan_seq = 0
        self._mwd_pool: concurrent.futures.ThreadPoolExecutor | None = None
        self._mwd_index: dict[str, Any] = {}  # the MWD thread's (module `_mwd_write`)
        self._mwd_seq = 0
        self.selected_hole: str | None = None
        plan = _load_plan(cfg.plan)
        if plan is not None:
            self._install(plan, self._build_runner(plan), None)
        elif self.crig is not None:  # the carrier round's code (IK, allocation) loaded now,
            self._warm_carrier()  # not on the intake thread beside the loop at an upload
        # control location and sessions
        self.holder: tuple[str, str] | None = None
        self.request: tuple[tuple[str, str], float] | None = None  # (who, wall deadline)
        self._seen: dict[tuple[str, str], float] = {}  # (station, name) -> monotonic
        self._jogs: dict[str, tuple[str, float]] = {}  # actuator -> (session, monotonic)
        self._estops: dict[str, list[float]] = {}  # e-stop records: source -> [t0, count]
        self.scheduling = "normal"
        self.granted: dict[str, str] = {}
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._seq = 0
        self._last_publish = -math.inf
        self._conns: dict[int, _Conn] = {}
        self._held: list[_Conn] = []
        # plans are decoded, checked and built on a thread of normal priority (started here,
        # before the loop takes SCHED_FIFO); the loop only installs the result
        self._intake = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="plan-intake")
        self._intake.submit(lambda: None).result()
        self._plans: list[tuple[_Conn, int | None, concurrent.futures.Future[Any]]] = []
        self._prev_scan = 0.0
        self._io_work = 0.0
        self._next_cid = 1
        # the board, the socket, the rig's description
        self.board = StatusBoard.create(self.run_dir / "board")
        self.sock_path = self.run_dir / "cmd.sock"
        with contextlib.suppress(FileNotFoundError):
            self.sock_path.unlink()
        self.lsock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.lsock.bind(str(self.sock_path))
        os.chmod(self.sock_path, 0o600)
        self.lsock.listen(64)
        self.lsock.setblocking(False)
        self.sel = selectors.DefaultSelector()
        self.sel.register(self.lsock, selectors.EVENT_READ, None)
        _atomic_json(self.run_dir / "info.json", self.info())
        self._warm_up()

    def _init_carrier(self, cfg: RuntimeConfig) -> None:
        """Carrier mode: the CarrierRig (every boom's program and simulated rig, the proximity
        check, move replanning), on the true pose of the plan's round (the carrier stands
        where the round's laser positioning finds it; jumboctl.plan._carrier_round.true_pose).
        Boom 0's program, plant and runtime are also the host's ``program``, ``sim`` and
        ``runtime`` (the top-level status, the jog, the injected faults, the clock)."""
        from jumboctl.boom import RigPose
        from jumboctl.rig import CarrierRig

        pose = RigPose()
        plan = _load_plan(cfg.plan)
        if plan is not None:
            from jumboctl.plan import RoundSettings
            from jumboctl.plan._carrier_round import true_pose

            pose, _ = true_pose(plan, RoundSettings(seed=cfg.seed))
        self.crig = CarrierRig(self.carrier, rig_pose=pose, seed=cfg.seed,
                               memories=[self.memory] * self.carrier.n)  # fmt: skip
        self.programs = list(self.crig.programs)
        self.runtimes = list(self.crig.runtimes)
        self.program = self.programs[0]
        self.sim = self.crig.rigs[0]
        self.runtime = self.runtimes[0]
        self._spare: concurrent.futures.Future[Any] | None = None
        # T_B0<-Bi = T_B0<-R · T_R<-Bi of every boom: the 2D views' frame (boom 0's base)
        inv0 = np.linalg.inv(np.asarray(self.carrier.base_T(0), float))
        self._to_b0 = [inv0 @ np.asarray(self.carrier.base_T(i), float)
                       for i in range(self.carrier.n)]  # fmt: skip

    def _warm_carrier(self) -> None:
        """Prepare (and drop) a carrier round of two holes of the example plan: the IK, the
        allocation and the schedule's compiled code loaded before the loop (a first call holds
        the interpreter lock for up to a second)."""
        from jumboctl.plan import example_plan
        from jumboctl.runtime._carrier import CarrierRound

        p = example_plan()
        CarrierRound(p.with_holes(p.holes[:2]), self.crig, seed=self.cfg.seed, memory=None,
                     allocation="split", drill_time_scale=1.0)  # fmt: skip

    def _warm_up(self) -> None:
        """Load, before the loop starts, what the first command and snapshot would load: the
        command models (pydantic builds its validators on first use), a refused command's
        path, the status and its JSON (a first call costs 10-60 ms, more than a tick)."""
        from pydantic import ValidationError

        from jumboctl.hmi._commands import COMMANDS

        for model, _ in COMMANDS.values():
            with contextlib.suppress(ValidationError):
                model.model_validate({})
        with contextlib.suppress(CommandError):
            self.execute("no_such_command", {}, Who({"role": "viewer"}), "warm-up")
        for _ in range(3):
            self._publish(time.time())

    # ---- description -------------------------------------------------------------------------
    def info(self) -> dict[str, Any]:
        """The rig's static description (what GET /api/v1/info returns but the caller)."""
        from jumboctl import __version__
        from jumboctl.boom import JOINT_NAMES

        pg = self.program
        car = None
        if self.carrier is not None:  # each boom's actuators (a boom may have its own rig)
            car = carrier_info(self.carrier)
            for b, p in zip(car["booms"], self.programs, strict=True):
                b["actuators"] = _actuators(p)
        return {
            "version": __version__, "description": pg.cfg.description,
            "rig": pg.cfg.name, "actuators": _actuators(pg), "joints": list(JOINT_NAMES),
            "speed": self.cfg.speed, "supervision_period_s": pg.ts,
            "deadman_s": self.cfg.deadman, "control_timeout_s": self.cfg.control_timeout,
            "pid": os.getpid(), "config": self.cfg.to_dict(),
            "encoders": [f"enc.{e.joint}" for e in self.rig_cfg.encoders],
            "db": None if self.memory is None else str(Path(self.cfg.db).resolve()),
            "run_id": None if self.memory is None else self.memory.run_id,
            **({} if car is None else {"carrier": car}),
        }  # fmt: skip

    # ---- the round ---------------------------------------------------------------------------
    def _build_runner(self, plan: Any, prepared: Any = None) -> Any:
        """A prepared RoundRunner for ``plan``: prepared here (before the loop starts) or from
        the plan worker's `PreparedRound` (nothing heavy on the loop)."""
        from jumboctl.plan import RoundRunner, RoundSettings

        if len(plan.holes) > MAX_HOLES:
            raise ParameterError("plan.holes", len(plan.holes), f"at most {MAX_HOLES} holes")
        if self.crig is not None:
            return self._carrier_round(plan)
        settings = RoundSettings(seed=self.cfg.seed, controller=self.cfg.controller or "fuzzy")
        runner = RoundRunner(
            plan, settings, program=self.program, runtime=self.runtime, sim=self.sim,
            memory=self.memory, operator="hmi", drill_in_rig_time=True,
            drill_time_scale=self.cfg.drill_time_scale,
            drill_model=self.cfg.drill_model,
        )  # fmt: skip
        ok, why = runner.prepare(prepared)
        if not ok:
            raise ParameterError("plan", plan.plan_id, f"a plan the rig can prepare ({why})")
        runner.on_mwd = self._mwd_finished
        _warm_mwd()
        return runner

    def _carrier_round(self, plan: Any) -> Any:
        """Carrier mode: the prepared `CarrierRound` of ``plan`` (the configured allocation
        before the loop starts; a plan installed while it runs: the simple split, since
        OR-Tools' search would hold the interpreter lock beside the loop)."""
        from jumboctl.runtime._carrier import CarrierRound

        alloc = "split" if self._looping else self.cfg.allocation
        rn = CarrierRound(plan, self.crig, seed=self.cfg.seed, memory=self.memory,
                          allocation=alloc, drill_time_scale=self.cfg.drill_time_scale)  # fmt: skip
        if not rn.order:
            raise ParameterError("plan", plan.plan_id, "a plan some boom of the carrier reaches")
        rn.on_mwd = self._mwd_finished  # each boom's drilled holes (its meta names the boom)
        return rn

    # ---- measure while drilling ----------------------------------------------------------
    def _mwd_finished(self, hole: Any) -> None:
        """A drilled hole's MWD log (RoundRunner.on_mwd, on the loop): handed to the MWD
        thread, which writes it as Parquet into run_dir/mwd/<round>/ and rewrites
        run_dir/mwd/index.json (the round's holes with their summaries; `RuntimeClient.mwd`
        reads both). Nothing but the hand-over costs the loop."""
        if self._mwd_pool is None:
            self._mwd_pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="mwd")
        rn = self.runner
        rid = "" if rn is None else rn.round_id
        pid = "" if rn is None else rn.plan.plan_id
        self._mwd_pool.submit(self._mwd_write, hole, rid, pid)

    def _mwd_write(self, hole: Any, round_id: str, plan_id: str) -> None:
        from jumboctl.plan.mwd import hole_file_name, write_mwd_parquet

        try:
            idx = self._mwd_index
            if idx.get("round_id") != round_id:
                idx = {"round_id": round_id, "plan_id": plan_id, "holes": []}
            sub = Path("mwd") / hole_file_name(round_id).removeprefix("hole_").removesuffix(
                ".parquet")  # fmt: skip
            paths = write_mwd_parquet([hole], self.run_dir / sub, plan_id=plan_id,
                                      round_id=round_id)  # fmt: skip
            rel = str(paths[hole.hole_id].relative_to(self.run_dir))
            holes = [h for h in idx["holes"] if h["hole_id"] != hole.hole_id]
            boom = (hole.meta or {}).get("boom")  # a carrier round's: the boom that drilled it
            holes.append({**hole.summary(), "file": rel,
                          **({} if boom is None else {"boom": boom})})  # fmt: skip
            idx = {**idx, "holes": holes, "seq": self._mwd_seq + 1}
            _atomic_json(self.run_dir / "mwd" / "index.json", idx)
            self._mwd_index = idx
            self._mwd_seq += 1
        except Exception:  # a full disk must not stop the rig: logged, the hole's file lost
            _log.exception("MWD of hole %s not written", getattr(hole, "hole_id", "?"))

    def _install(self, plan: Any, runner: Any, view: dict[str, Any] | None,
                 view_text: str | None = None) -> None:  # fmt: skip
        from jumboctl.runtime._plans import json_default, plan_view

        self.plan, self.runner = plan, runner
        self.selected_hole = None
        if self.crig is not None:
            self._spare = None  # a next round prepared for the plan before: not this one's
            from jumboctl.plan import face_step

            # the rig's tunnel zones: this plan's profile and face step (no round runs now)
            self.crig.set_tunnel(plan.profile,
                                 None if plan.profile is None else face_step(plan))  # fmt: skip
        self.plan_seq += 1
        if view_text is None:
            if view is None and self.crig is not None:
                view = runner.view()  # boom 0's base frame, each hole's boom
            v = view if view is not None else plan_view(plan, runner)
            view_text = json.dumps(v, default=json_default)
        path = self.run_dir / "plan_view.json"
        tmp = path.with_name(path.name + ".new")
        tmp.write_text(f'{{"plan_seq": {self.plan_seq}, "view": {view_text}}}', encoding="utf-8")
        os.replace(tmp, path)

    # ---- the loop ----------------------------------------------------------------------------
    def stop(self) -> None:
        """Ask the loop to end (any thread)."""
        self._stop.set()

    def run(self) -> None:
        """The loop (module docstring) until `stop`; then the rig is left safe and closed."""
        self._realtime_setup()
        if not self.in_thread:  # the intake thread yields the GIL to the loop within 1 ms
            sys.setswitchinterval(0.001)
        rt = self.runtime
        speed = self.cfg.speed
        gc_ok = not self.in_thread
        gc.collect()
        gc.freeze()  # the start-up heap is never scanned again (a full collection stays short)
        if gc_ok:  # on a thread, the host process keeps its collector
            gc.disable()
        tick = rt.tick if self.crig is None else self.crig.step  # one boom | the carrier
        others = self.runtimes[1:]  # a carrier's other booms (their watchdogs trip too)
        self._looping = True
        self.board.set_state(STATE_RUNNING)
        wall0 = time.perf_counter() - rt.t / speed  # the wall clock starts with the loop
        try:
            while not self._stop.is_set():
                w0 = time.perf_counter()
                late = w0 - (wall0 + rt.t / speed)
                # a missed scan trips the task watchdog; the limit is watchdog_factor * Ts of
                # WALL time at any speed (a simulated plant waits for the program)
                if late > self.limit:
                    rt.overrun(late)
                    for o in others:
                        o.overrun(late)
                    self.log_event("safety", "runtime",
                                   f"scan overrun: tick {late * 1e3:.1f} ms late (limit "
                                   f"{self.limit * 1e3:.0f} ms; previous scan "
                                   f"{self._prev_scan * 1e3:.1f} ms, then {self._io_work * 1e3:.1f}"
                                   " ms serving clients)")  # fmt: skip
                    wall0 = w0 - rt.t / speed
                late = max(0.0, late)
                self._take_estop()
                now_m = time.monotonic()
                self._deadman(now_m)
                if self.parent is not None and now_m >= self._next_parent_check:
                    self._check_parent(now_m)
                self._control_timeouts(time.time())
                tick()
                if self._held:
                    self._release_held()
                if self._plans:
                    self._finish_plans()
                if self.runner is not None:
                    self.runner.on_tick()
                if self.memory is not None:
                    self.memory.maybe_commit(rt.t)
                now = time.time()
                if now - self._last_publish >= 1.0 / self.cfg.publish_hz:
                    self._publish(now)
                scan = time.perf_counter() - w0
                self._prev_scan = scan
                self.board.record(scan, late)
                self.board.beat(now, rt.t, rt.ticks, rt.overruns)
                self._idle(wall0 + rt.t / speed, gc_ok)
        except Exception as exc:  # the loop must not die silently: safe state, logged
            self.error = exc
            _log.exception("runtime loop stopped by an error; the rig is in safe stop")
            for pg in self.programs:
                pg.request_safe_stop(f"runtime error: {type(exc).__name__}: {exc}")
            self._publish(time.time())
        finally:
            if gc_ok:
                gc.enable()
            self._close()

    def _check_parent(self, now: float) -> None:
        """Once a second: the starter gone (this process re-parented) and no client for
        orphan_grace s -> safe stop, record, end the loop."""
        self._next_parent_check = now + 1.0
        if os.getppid() == self.parent or self._conns:
            self._orphan_since = None
            return
        if self._orphan_since is None:
            self._orphan_since = now
            self.log_event("safety", "runtime", f"starter (pid {self.parent}) gone; ending in "
                           f"{self.orphan_grace:g} s unless a client attaches")  # fmt: skip
        elif now - self._orphan_since > self.orphan_grace:
            for pg in self.programs:
                pg.request_safe_stop("runtime: starter gone, no client")
            self.log_event("safety", "runtime", "no client since the starter left: rig stopped")
            self.stop()

    def _idle(self, due: float, gc_ok: bool) -> None:
        """Serve the command socket until ``due`` (perf_counter s); collect garbage in slack."""
        self._io_work = 0.0
        while True:
            left = due - time.perf_counter()
            if left <= 0.0:
                return
            if gc_ok and left > 0.004 and gc.get_count()[0] > 500:
                gc.collect(0)
                continue
            if left < 0.0015:  # epoll waits in whole milliseconds, rounded up: sleep the rest
                time.sleep(left)
                continue
            events = self.sel.select(min(left - 0.001, 0.05))
            w = time.perf_counter()
            for key, mask in events:
                if time.perf_counter() >= due:
                    break
                if key.data is None:
                    self._accept()
                else:
                    self._service(key.data, mask)
            self._io_work += time.perf_counter() - w
            self._take_estop()

    def _realtime_setup(self) -> None:
        """Affinity, SCHED_FIFO and mlockall as configured; what was granted is recorded."""
        g: dict[str, str] = {}
        if self.cfg.cpus:
            try:
                os.sched_setaffinity(0, set(self.cfg.cpus))
                g["affinity"] = ",".join(map(str, sorted(os.sched_getaffinity(0))))
            except OSError as exc:
                g["affinity"] = f"refused ({exc.strerror})"
        p = self.cfg.rt_priority
        self.scheduling = "normal"
        if p > 0:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(p))
                self.scheduling = f"SCHED_FIFO {p}"
            except (AttributeError, OSError) as exc:
                self.scheduling = f"normal (SCHED_FIFO {p} refused: {exc})"
            fifo = self.scheduling.startswith("SCHED_FIFO")
            if fifo and self.master is not None and not self.in_thread and p > 1:
                g["bus threads"] = _bus_threads_fifo(max(1, p - 1))
        g["scheduling"] = self.scheduling
        if self.cfg.mlock and not self.in_thread:
            g["mlock"] = _mlockall()
        g["gc"] = "frozen; automatic (a thread)" if self.in_thread else "frozen; gen 0 in slack"
        self.granted = g
        text = "; ".join(f"{k} {v}" for k, v in g.items())
        self.log_event("event", "runtime", f"real-time: {text}")

    def _close(self) -> None:
        self._intake.shutdown(wait=False, cancel_futures=True)
        if self._mwd_pool is not None:  # the holes' files finish (a hole's write is short)
            self._mwd_pool.shutdown(wait=True)
        for c in list(self._conns.values()):
            self._drop(c)
        with contextlib.suppress(Exception):
            self.sel.unregister(self.lsock)
        self.lsock.close()
        with contextlib.suppress(FileNotFoundError):
            self.sock_path.unlink()
        if self.memory is not None:
            self.memory.close()
            self.memory = None
        if self.master is not None:
            self.master.close()
            if self.master.nodes is not None:
                self.master.nodes.close()
            self.master = None
        self.board.set_state(STATE_STOPPED)

    # ---- the e-stop ------------------------------------------------------------------------
    def _take_estop(self) -> bool:
        reason = self.board.take_estop()
        if reason is None:
            return False
        self._estop(reason, "board")
        return True

    def _estop(self, reason: str, source: str) -> Any:
        """Safe stop now; a repeated e-stop (the same source and reason: a flood) is recorded
        once per second with a count."""
        now = time.monotonic()
        key = f"{source}\0{reason}"
        rec = self._estops.get(key)
        if rec is None or now - rec[0] >= 1.0:
            extra = f" (and {int(rec[1])} more within 1 s)" if rec and rec[1] > 0 else ""
            self.log_event("safety", source, f"e-stop taken: {reason}{extra}")
            self._estops[key] = [now, 0]
            if len(self._estops) > 1000:
                self._estops.clear()
        else:
            rec[1] += 1
        self.jog_stop(None, None)  # every boom's
        rn = self.runner
        if self.crig is not None:  # every boom safe-stopped; the carrier round paused
            if rn is not None and rn.state == "running":
                rn.pause(reason)
            acks = [pg.request_safe_stop(reason) for pg in self.programs]
            return self._merge("estop", acks)
        if rn is not None and rn.state == "running":
            rn.pause(reason)
        return self.program.request_safe_stop(reason)

    # ---- the socket ----------------------------------------------------------------------------
    def _accept(self) -> None:
        try:
            s, _ = self.lsock.accept()
        except (BlockingIOError, InterruptedError):
            return
        if len(self._conns) >= self.cfg.max_clients:
            with contextlib.suppress(OSError):
                why = f"runtime: {self.cfg.max_clients} clients already"
                s.send(wire.encode({"id": None, "ok": False, "status": 503, "detail": why}))
            s.close()
            return
        s.setblocking(False)
        c = _Conn(s, self._next_cid, self.cfg)
        self._next_cid += 1
        self._conns[c.cid] = c
        self.sel.register(s, selectors.EVENT_READ, c)

    def _drop(self, c: _Conn) -> None:
        if self._conns.pop(c.cid, None) is None:
            return
        if c.watched:
            with contextlib.suppress(Exception):
                self.sel.unregister(c.sock)
        c.sock.close()
        prefix = f"{c.cid}/"
        for act, (sess, _) in list(self._jogs.items()):
            if sess.startswith(prefix):
                self._stop_jog(act, f"runtime:connection({sess})", "connection to the runtime lost")

    def _service(self, c: _Conn, mask: int) -> None:
        if mask & selectors.EVENT_WRITE:
            self._flush(c)
            if c.cid not in self._conns:
                return
        if not mask & selectors.EVENT_READ:
            return
        try:
            data = c.sock.recv(256 * 1024)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._drop(c)
            return
        if not data:
            self._drop(c)
            return
        c.inbuf += data
        self._drain(c)

    def _drain(self, c: _Conn) -> None:
        """Run the complete frames in c's buffer, in order. A command that changes the rig's
        state ends the connection's turn: its next frames wait for the next tick, so that each
        command sees the effect of the one before (reset, then pump start), as on a PLC's
        command interface; the connection is not read meanwhile (its sender waits)."""
        while c.cid in self._conns and not c.hold and len(c.inbuf) >= wire.HEAD_SIZE:
            try:
                kind, n = wire.head(c.inbuf)
            except wire.WireError as exc:
                self._fatal(c, str(exc))
                return
            if len(c.inbuf) < wire.HEAD_SIZE + n:
                return
            body = bytes(c.inbuf[wire.HEAD_SIZE : wire.HEAD_SIZE + n])
            del c.inbuf[: wire.HEAD_SIZE + n]
            if kind == b"P":
                self._plan_frame(c, body)
                continue
            try:
                msg = wire.decode(body)
            except wire.WireError as exc:
                self._fatal(c, str(exc))
                return
            self._frame(c, kind, msg)
            if msg.get("op") in ("cmd", "plan") and msg.get("name") not in _NO_TURN:
                c.hold = True
                self._held.append(c)
                self._watch(c)

    def _watch(self, c: _Conn) -> None:
        want = (0 if c.hold else selectors.EVENT_READ) | (selectors.EVENT_WRITE if c.out else 0)
        with contextlib.suppress(Exception):
            if want:
                self.sel.modify(c.sock, want, c)
            else:  # held, nothing to send: not watched until the next tick
                self.sel.unregister(c.sock)
                c.watched = False
                return
            c.watched = True

    def _release_held(self) -> None:
        """After a tick: the held connections may go on (their buffered frames first)."""
        held, self._held = self._held, []
        for c in held:
            if c.cid not in self._conns:
                continue
            c.hold = False
            if not c.watched:
                with contextlib.suppress(Exception):
                    self.sel.register(c.sock, selectors.EVENT_READ, c)
                    c.watched = True
            self._watch(c)
            self._drain(c)

    def _fatal(self, c: _Conn, why: str) -> None:
        self.log_event("command", f"runtime:conn{c.cid}", f"connection closed: {why}")
        with contextlib.suppress(OSError):
            c.sock.send(wire.encode({"id": None, "ok": False, "status": 400, "detail": why}))
        self._drop(c)

    def _send(self, c: _Conn, obj: dict[str, Any]) -> None:
        try:
            c.out += wire.encode(obj)
        except (wire.WireError, ValueError, TypeError) as exc:
            c.out += wire.encode({"id": obj.get("id"), "ok": False, "status": 500,
                                  "detail": f"reply not encodable: {exc}"})  # fmt: skip
        if len(c.out) > _OUT_MAX:
            self._drop(c)
            return
        self._flush(c)

    def _flush(self, c: _Conn) -> None:
        try:
            n = c.sock.send(c.out)
            del c.out[:n]
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            self._drop(c)
            return
        if not c.watched and c.out:
            with contextlib.suppress(Exception):
                self.sel.register(c.sock, selectors.EVENT_WRITE, c)
                c.watched = True
        self._watch(c)

    def _frame(self, c: _Conn, kind: bytes, m: dict[str, Any]) -> None:
        op = m.get("op")
        mid = m.get("id")
        if op == "estop":  # never rate-limited
            self._estop(str(m.get("reason", "e-stop"))[:200], str(m.get("source", "client"))[:96])
            self._send(c, {"id": mid, "ok": True})
            return
        if not c.bucket.take():
            c.refused += 1
            if mid is not None:
                why = f"runtime: more than {self.cfg.door_rate:g} frames/s"
                self._send(c, {"id": mid, "ok": False, "status": 429, "detail": why})
            return
        try:
            if op == "cmd":
                out = self.execute(str(m.get("name")), m.get("args"), Who(m.get("who")),
                                   f"{c.cid}/{m.get('client', '')}"[:80])  # fmt: skip
                self._send(c, {"id": mid, "ok": True, "ack": out})
            elif op == "heartbeat":
                self.heartbeat(f"{c.cid}/{m.get('client', '')}"[:80], m.get("who"))
            elif op == "drop":
                self.drop_client(f"{c.cid}/{m.get('client', '')}"[:80])
            elif op == "log":
                self.log_event(str(m.get("kind", "command"))[:16], str(m.get("source", "?"))[:96],
                               str(m.get("text", ""))[:500])  # fmt: skip
            elif op == "ping":
                self._send(c, {"id": mid, "ok": True, "t_rig": self.runtime.t})
            elif op == "shutdown":
                self.log_event("event", "runtime", f"shutdown asked by {m.get('source', '?')}")
                self._send(c, {"id": mid, "ok": True})
                self.stop()
            else:
                raise CommandError(400, f"unknown op {op!r} (frame kind {kind.decode()})")
        except CommandError as exc:
            if mid is not None:
                self._send(c, {"id": mid, "ok": False, "status": exc.status, "detail": exc.detail})

    def _plan_frame(self, c: _Conn, body: bytes) -> None:
        """A prepared plan (frame kind P): decoded, checked against its plan and built into a
        round on the intake thread; installed by the loop when ready (`_finish_plans`)."""
        m = _ID.match(body)
        mid = int(m.group(1)) if m else None
        if self._plans:
            if mid is not None:
                self._send(c, {"id": mid, "ok": False, "status": 409,
                               "detail": "plan: another plan is being installed"})  # fmt: skip
            return
        self._plans.append((c, mid, self._intake.submit(self._build_plan, body)))

    def _build_plan(self, body: bytes) -> tuple[Who, Any, Any, str]:
        """(intake thread) The frame's sender, plan, prepared round and its view as JSON."""
        from jumboctl.errors import ConfigFormatError
        from jumboctl.plan import PreparedRound, plan_from_dict
        from jumboctl.runtime._plans import json_default

        try:
            m = wire.decode(body)
        except wire.WireError as exc:
            raise CommandError(400, f"plan: {exc}") from None
        who = Who(m.get("who"))
        try:
            plan = plan_from_dict(m.get("plan"), "upload")
            prep = PreparedRound.from_dict(m.get("prepared"), plan)
            runner = self._build_runner(plan, prep)
        except (ConfigFormatError, ParameterError, ValueError, KeyError, TypeError) as exc:
            raise CommandError(422, f"plan: {exc}") from None
        view = m.get("view") if self.crig is None else runner.view()
        if not isinstance(view, dict):
            from jumboctl.runtime._plans import plan_view

            view = plan_view(plan, runner)
        return who, plan, runner, json.dumps(view, default=json_default)

    def _finish_plans(self) -> None:
        """Install a plan the intake thread has built (the checks that need the rig's state
        here: role, control, no round in progress)."""
        c, mid, fut = self._plans[0]
        if not fut.done():
            return
        self._plans.clear()
        try:
            who, plan, runner, view_text = fut.result()
            if who.role != "operator":
                raise CommandError(403, "plan: needs the operator role")
            self._check_control("plan", who)
            rn = self.runner
            if rn is not None and rn.state in ("running", "paused"):
                raise CommandError(409, f"a round is {rn.state}; abort it before loading a plan")
        except CommandError as exc:
            if mid is not None and c.cid in self._conns:
                self._send(c, {"id": mid, "ok": False, "status": exc.status, "detail": exc.detail})
            return
        self._install(plan, runner, None, view_text)
        self.log_event("command", who.source,
                       f"plan: accepted ({plan.plan_id}, {len(plan.holes)} holes)")  # fmt: skip
        if mid is not None and c.cid in self._conns:
            self._send(c, {"id": mid, "ok": True, "result": {
                "plan_id": plan.plan_id, "holes": len(plan.holes), "reachable": len(runner.order),
                "plan_seq": self.plan_seq}})  # fmt: skip

    # ---- commands ------------------------------------------------------------------------------
    def execute(self, name: str, args: Any, who: Who, session: str) -> dict[str, Any]:
        """Validate and run one command (jumboctl.hmi._commands) for ``who``; the Ack as a dict.
        CommandError: unknown command (404), invalid arguments (422), viewer (403), control
        held by another station (409)."""
        from pydantic import ValidationError

        from jumboctl.hmi._commands import COMMANDS

        if name not in COMMANDS:
            raise CommandError(404, f"unknown command {name!r}")
        model, need = COMMANDS[name]
        try:
            a = model.model_validate(args if args is not None else {})
        except ValidationError as exc:
            detail = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'body'}: {e['msg']}"
                               for e in exc.errors())  # fmt: skip
            self.log_event("command", who.source, f"{name}: refused (invalid)")
            raise CommandError(422, f"{name}: {detail}") from None
        if need == "operator" and who.role != "operator":
            self.log_event("command", who.source, f"{name}: refused (viewer)")
            raise CommandError(403, f"{name}: needs the operator role (you are {who.role})")
        self._seen[who.key] = time.monotonic()
        if name == "estop":
            with self._source(who.source):
                ack = self._estop(f"e-stop ({who.source})", who.source)
            return {"command": name, "accepted": ack.accepted, "reason": ack.reason,
                    "move_id": None}  # fmt: skip
        if name not in FREE:
            self._check_control(name, who)
        try:
            with self._source(who.source):
                ack = self._dispatch(name, a, who, session)
        except ParameterError as exc:  # the rig layer names the key, value and allowed range
            self.log_event("command", who.source, f"{name}: refused (invalid: {exc})")
            raise CommandError(422, f"{name}: {exc}") from None
        return {"command": name, "accepted": ack.accepted, "reason": ack.reason,
                "move_id": ack.move_id}  # fmt: skip

    @contextlib.contextmanager
    def _source(self, source: str) -> Any:
        """Every boom's program records its commands as from ``source`` meanwhile."""
        old = [pg.command_source for pg in self.programs]
        for pg in self.programs:
            pg.command_source = source
        try:
            yield
        finally:
            for pg, o in zip(self.programs, old, strict=True):
                pg.command_source = o

    def _check_control(self, name: str, who: Who) -> None:
        if self.holder is None:
            self.holder = who.key
            self.request = None
            self.log_event("command", who.source, f"control taken by {_st(who.key)} ({name})")
        elif self.holder != who.key:
            where = _st(self.holder)
            self.log_event("command", who.source, f"{name}: refused (control at {where})")
            raise CommandError(409, f"{name}: control is held by {_st(self.holder)}; "
                               "ask for it with control_take")  # fmt: skip

    def _ack(self, command: str, ok: bool, reason: str = "") -> Any:
        from jumboctl.rig import Ack

        self.log_event("command", self.program.command_source,
                       f"{command}: {'accepted' if ok else 'refused'}"
                       + (f" ({reason})" if reason else ""))  # fmt: skip
        return Ack(command, ok, reason)

    def log_event(self, kind: str, source: str, text: str) -> None:
        """An event record in the status memory at the rig's time."""
        if self.memory is not None:
            self.memory.event(self.runtime.t, kind, source, text)

    def _actuator(self, name: str | None, allow_enc: bool = False, boom: int = 0) -> None:
        names = list(self.programs[boom].names)
        if allow_enc:
            cfg = self.rig_cfg if self.carrier is None else self.carrier.rig_config(boom)
            names += [f"enc.{e.joint}" for e in cfg.encoders]
        if name is not None and name not in names:
            raise CommandError(422, f"actuator: {name!r} is not one of {', '.join(names)}")

    def _hole(self, hole_id: str | None) -> None:
        if hole_id is None:
            return
        if self.plan is None:
            raise CommandError(409, "no drill plan loaded (load one with PUT /api/v1/plan)")
        if hole_id not in {h.hole_id for h in self.plan.holes}:
            raise CommandError(404, f"hole_id: {hole_id!r} is not in plan {self.plan.plan_id}")

    def _control(self, name: str, who: Who) -> Any:
        now = time.time()
        me = who.key
        if name == "control_take":
            if self.holder is None or self.holder == me:
                self.holder, self.request = me, None
                return self._ack(name, True, f"control at {_st(me)}")
            seen = self._seen.get(self.holder, -math.inf)
            if time.monotonic() - seen > self.cfg.control_timeout:
                old, self.holder, self.request = self.holder, me, None
                return self._ack(name, True, f"control at {_st(me)} ({_st(old)} silent for "
                                 f"more than {self.cfg.control_timeout:g} s)")  # fmt: skip
            self.request = (me, now + self.cfg.control_timeout)
            return self._ack(name, True, f"hand-over requested from {_st(self.holder)}; "
                             f"it lapses in {self.cfg.control_timeout:g} s")  # fmt: skip
        if self.holder != me:
            return self._ack(name, False, f"control is held by {_st(self.holder)}")
        if name == "control_release":
            self.holder, self.request = None, None
            return self._ack(name, True, "control released")
        if self.request is None:
            return self._ack(name, False, "no hand-over request")
        asker = self.request[0]
        self.request = None
        if name == "control_accept":
            self.holder = asker
            return self._ack(name, True, f"control handed to {_st(asker)}")
        return self._ack(name, True, f"hand-over to {_st(asker)} refused")

    def _control_timeouts(self, now: float) -> None:
        if self.request is not None and now > self.request[1]:
            asker = self.request[0]
            self.request = None
            self.log_event("command", "runtime",
                           f"hand-over to {_st(asker)} lapsed: {_st(self.holder)} did not "
                           "answer")  # fmt: skip

    def _dispatch(self, name: str, a: Any, who: Who, session: str) -> Any:
        from jumboctl.rig import Ack

        if self.crig is not None and name in _CARRIER:
            return self._dispatch_carrier(name, a, who)
        pg = self.program
        rn = self.runner
        round_busy = rn is not None and rn.state == "running"
        if name.startswith("control_"):
            return self._control(name, who)
        if name == "reset":
            return pg.reset()
        if name == "acknowledge":
            self._boom(a.boom)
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
            self._boom(a.boom)
            if round_busy:
                rn.pause(f"stop command ({who.name})")
            self.jog_stop(None)
            return pg.stop()
        if name == "estop_release":
            self.sim.set_panel(estop_ok=True)
            return self._ack("estop_release", True, "cab e-stop released; reset to restart")
        if name == "enable":
            self.sim.set_panel(enable=a.on)
            return self._ack("enable", True, "enabling device " + ("held" if a.on else "released"))
        if name == "jog":
            i = self._boom(a.boom)
            self._actuator(a.actuator)
            return self.jog(session, a.actuator, a.lever, i)
        if name == "jog_stop":
            i = self._boom(a.boom, all_ok=True)
            self._actuator(a.actuator)
            return self.jog_stop(a.actuator, 0 if self.crig is None else i)
        if name in ("move_to_hole", "move_joints") and round_busy:
            return self._ack(name, False, "a round is running; pause or abort it first")
        if name in ("move_to_hole", "move_joints"):
            self._boom(a.boom)
        if name == "move_to_hole":
            self._hole(a.hole_id)
            if rn is None:
                raise CommandError(409, "no drill plan loaded")
            q = rn.targets_q(a.hole_id)
            if q is None:
                why = rn.skipped_ik.get(a.hole_id, "no joint target")
                return self._ack("move_to_hole", False, f"hole {a.hole_id}: {why}")
            self.selected_hole = a.hole_id
            ack = pg.move_joints(q, mode=a.mode)
            return Ack("move_to_hole", ack.accepted, ack.reason, ack.move_id)
        if name == "move_joints":
            return pg.move_joints(a.q, mode=a.mode, travel=a.travel_m)
        if name == "select_hole":
            self._hole(a.hole_id)
            self.selected_hole = a.hole_id
            return self._ack("select_hole", True, a.hole_id or "none")
        if name.startswith("round_"):
            if rn is None:
                raise CommandError(409, "no drill plan loaded (load one with PUT /api/v1/plan)")
            if name == "round_start":
                if rn.ended:  # a new round on the same prepared plan (no IK on the loop)
                    rn = self._build_runner(self.plan, rn.prepared)
                    self.runner = rn
                ok, why = rn.start()
            elif name == "round_pause":
                ok, why = rn.pause(f"operator ({who.name})")
            elif name == "round_resume":
                ok, why = rn.resume()
            else:
                ok, why = rn.abort(f"operator ({who.name})")
            return self._ack(name, ok, why)
        if name in ("inject_fault", "clear_fault"):  # a carrier: boom a.boom's plant
            i = self._boom(a.boom)
            sim, rt = (self.sim, self.runtime) if self.crig is None else (
                self.crig.rigs[i], self.runtimes[i])  # fmt: skip
            self._actuator(a.actuator, allow_enc=True, boom=i)
            on = "" if self.crig is None else f" of boom {i} ({self.carrier.booms[i].name})"
            if name == "inject_fault":
                sim.inject_fault(a.actuator, a.kind, rt.t + a.delay_s)
                return self._ack("inject_fault", True, f"{a.kind} on {a.actuator}{on} "
                                 f"at t = {rt.t + a.delay_s:.2f} s")  # fmt: skip
            done = sim.clear_faults(a.actuator)
            what = ", ".join(done) if done else "no injected fault"
            return self._ack("clear_fault", True, f"repaired{on.replace(' of ', ' on ')}: "
                             f"{what}; reset to clear the joint")  # fmt: skip
        raise CommandError(404, f"unknown command {name!r}")

    def _boom(self, i: int | None, *, all_ok: bool = False) -> int | None:
        """A command's boom index, checked against this rig's booms (None: boom 0, or every
        boom where ``all_ok``)."""
        n = len(self.programs)
        if i is None:
            return None if all_ok else 0
        if not 0 <= i < n:
            names = ", ".join(f"{k} {pg.cfg.name}" for k, pg in enumerate(self.programs))
            raise CommandError(422, f"boom: {i} is not a boom of this rig; allowed 0..{n - 1} "
                               f"({names})")  # fmt: skip
        return i

    def _merge(self, command: str, acks: list[Any]) -> Any:
        """One Ack of a command the booms got (None: a boom it was not for): accepted if every
        boom accepted; each boom's reason named."""
        from jumboctl.rig import Ack

        names = [b.name for b in self.carrier.booms]
        why = "; ".join(f"{names[i]}: {k.reason}" for i, k in enumerate(acks)
                        if k is not None and k.reason)  # fmt: skip
        return Ack(command, all(k.accepted for k in acks if k is not None), why)

    def _dispatch_carrier(self, name: str, a: Any, who: Who) -> Any:
        """Carrier mode: the commands that address the booms (`_CARRIER`; the others are the
        single-boom path's, on boom 0: jog, injected faults). A command without a boom index
        goes to every boom; moves go through the CarrierRig (checked against the other booms,
        replanned around them); a stop or an e-stop pauses the carrier round (`CarrierRound`:
        no move or manual mode while it is paused; resume it or abort it)."""

        crig = self.crig
        rn = self.runner
        busy = rn is not None and rn.state in ("running", "paused")
        pgs = self.programs
        if name == "reset":
            return self._merge(name, [pg.reset() for pg in pgs])
        if name == "acknowledge":
            i = self._boom(a.boom, all_ok=True)
            return self._merge(name, [pg.acknowledge(a.code, a.source) if i in (None, k)
                                      else None for k, pg in enumerate(pgs)])  # fmt: skip
        if name == "pump_start":
            return self._merge(name, [pg.pump_start() for pg in pgs])
        if name == "pump_stop":
            return self._merge(name, [pg.pump_stop() for pg in pgs])
        if name == "operation":
            if busy and a.mode == "manual":
                return self._ack("operation", False, f"a round is {rn.state}; abort it first")
            return self._merge(name, [pg.set_operation(a.mode) for pg in pgs])
        if name == "stop":
            i = self._boom(a.boom, all_ok=True)
            why = ""
            if rn is not None and rn.state == "running":
                rn.pause(f"stop command ({who.name})")
                why = "; the carrier round is paused"
            self.jog_stop(None, i)
            crig.stop(i)
            what = "every boom" if i is None else f"boom {i} ({crig.carrier.booms[i].name})"
            return self._ack("stop", True, f"{what} stopped{why}")
        if name in ("estop_release", "enable"):
            for sim in crig.rigs:
                if name == "enable":
                    sim.set_panel(enable=a.on)
                else:
                    sim.set_panel(estop_ok=True)
            if name == "enable":
                return self._ack(name, True, "enabling device " + ("held" if a.on else "released"))
            return self._ack(name, True, "cab e-stop released; reset to restart")
        if name in ("move_to_hole", "move_joints") and busy:
            return self._ack(name, False, f"a round is {rn.state}; resume or abort it first")
        if name == "move_to_hole":
            i = self._boom(a.boom)
            self._hole(a.hole_id)
            if rn is None:
                raise CommandError(409, "no drill plan loaded")
            q = rn.targets_q(i, a.hole_id)
            if q is None:
                b = rn.boom_of.get(a.hole_id)
                why = rn.skipped_ik.get(a.hole_id) or (
                    f"outside its reach (allocated to boom {b})" if b is not None
                    else "outside its reach")  # fmt: skip
                return self._ack(name, False, f"hole {a.hole_id}, boom {i}: {why}")
            self.selected_hole = a.hole_id
            ack = crig.move_joints(i, q, mode=a.mode)
            return self._ack_of(name, i, ack)
        if name == "move_joints":
            i = self._boom(a.boom)
            return self._ack_of(name, i, crig.move_joints(i, a.q, mode=a.mode, travel=a.travel_m))
        if rn is None:
            raise CommandError(409, "no drill plan loaded (load one with PUT /api/v1/plan)")
        if name == "round_start":
            if rn.ended:  # a new round on the same plan and allocation, built off the loop
                spare = self._spare
                if spare is None or not spare.done():
                    if spare is None:
                        self._spare = self._intake.submit(rn.again)
                    return self._ack(name, False, "the next round is being prepared; "
                                     "start it again in a moment")  # fmt: skip
                self._spare = None
                try:
                    rn = spare.result()
                except Exception as exc:
                    return self._ack(name, False, f"the next round could not be prepared: {exc}")
                self.runner = rn
            ok, why = rn.start()
            if ok:  # the round after this one: prepared while this one runs
                self._spare = self._intake.submit(rn.again)
            return self._ack(name, ok, why)
        if name == "round_pause":
            return self._ack(name, *rn.pause(f"operator ({who.name})"))
        if name == "round_resume":
            return self._ack(name, *rn.resume())
        ok, why = rn.abort(f"operator ({who.name})") if name == "round_abort" else (False, "?")
        return self._ack(name, ok, why)

    def _ack_of(self, name: str, i: int, ack: Any) -> Any:
        """A carrier move's Ack (boom i's), recorded."""
        from jumboctl.rig import Ack

        self.log_event("command", self.program.command_source,
                       f"{name} boom {i}: {'accepted' if ack.accepted else 'refused'}"
                       + (f" ({ack.reason})" if ack.reason else ""))  # fmt: skip
        return Ack(name, ack.accepted, ack.reason, ack.move_id)

    # ---- dead-man --------------------------------------------------------------------------
    def jog(self, session: str, actuator: str, lever: float, boom: int = 0) -> Any:
        """A remote jog from ``session``: the program's jog + the wall dead-man (a carrier:
        boom ``boom``'s actuator; its dead-man key `_jkey`)."""
        hold = min(60.0, max(2.0 * self.cfg.deadman * self.cfg.speed, 2 * self.program.ts))
        ack = self.programs[boom].jog(actuator, lever, hold=hold)
        key = _jkey(boom, actuator)
        if ack.accepted and lever != 0.0:
            self._jogs[key] = (session, time.monotonic())
        else:
            self._jogs.pop(key, None)
        return ack

    def heartbeat(self, session: str, who: Any = None) -> None:
        """A client's heartbeat: refreshes the dead-man of every jog ``session`` holds, and
        marks its holder present."""
        now = time.monotonic()
        if isinstance(who, dict):
            with contextlib.suppress(CommandError):
                self._seen[Who(who).key] = now
        lives = [pg.jogging() for pg in self.programs]
        for key, (s, _) in list(self._jogs.items()):
            b, act = _jsplit(key)
            if s == session and act in lives[b]:
                self.jog(session, act, lives[b][act], b)
                self._jogs[key] = (session, now)

    def jog_stop(self, actuator: str | None, boom: int | None = 0) -> Any:
        """End a remote jog (actuator None: all) of boom ``boom`` (None: of every boom)."""
        booms = range(len(self.programs)) if boom is None else (boom,)
        for key in list(self._jogs):
            b, act = _jsplit(key)
            if b in booms and (actuator is None or act == actuator):
                del self._jogs[key]
        acks = [self.programs[b].jog_stop(actuator) for b in booms]
        return acks[0] if len(acks) == 1 else self._merge("jog_stop", acks)

    def _deadman(self, now: float) -> None:
        if not self._jogs:
            return
        lives = [pg.jogging() for pg in self.programs]
        for key, (sess, t_last) in list(self._jogs.items()):
            b, act = _jsplit(key)
            if act not in lives[b]:
                del self._jogs[key]
            elif now - t_last > self.cfg.deadman:
                self._stop_jog(key, f"runtime:dead-man({sess})",
                               f"no refresh for {self.cfg.deadman:.2f} s (dead-man)")  # fmt: skip

    def _stop_jog(self, key: str, source: str, why: str) -> None:
        self._jogs.pop(key, None)
        b, act = _jsplit(key)
        pg = self.programs[b]
        old, pg.command_source = pg.command_source, source
        try:
            pg.jog_stop(act)
        finally:
            pg.command_source = old
        self.log_event("safety", source, f"jog of {key} stopped: {why}")

    def drop_client(self, session: str) -> None:
        """A client's session ended: stop every jog it holds."""
        for act, (s, _) in list(self._jogs.items()):
            if s == session:
                self._stop_jog(act, f"runtime:session({session})", "session ended")

    # ---- status ------------------------------------------------------------------------------
    def _publish(self, now: float) -> None:
        from jumboctl.runtime._plans import clean, json_default

        data = self.status()
        self._seq += 1
        msg = {"type": "status", "seq": self._seq, "t_wall": now, "data": data}
        try:  # the common case: plain JSON (a NaN or a numpy value makes it fail)
            text = json.dumps(msg, separators=(",", ":"), allow_nan=False)
        except (ValueError, TypeError):
            msg["data"] = clean(data)
            text = json.dumps(msg, separators=(",", ":"), allow_nan=False, default=json_default)
        self.board.publish(text.encode(), now)
        self._last_publish = now

    def status(self) -> dict[str, Any]:
        """The program's status with the boom's frame origins, the round, the panel, control
        and the runtime's real-time block."""
        pg = self.program
        out = pg.status()
        out["boom"] = _boom_points(pg)
        out["round"] = None if self.runner is None else self.runner.status()
        # measure while drilling: the hole being drilled now (MWD_FIELDS, SI) and the number of
        # holes whose MWD is on file (GET /api/v1/mwd re-reads the list when it changes)
        values = getattr(self.runner, "drill_values", None)  # a runner without MWD: none
        if self.runner is not None:
            out["drilling"] = values() if values is not None else None
        else:  # a hole drilled by command, without a round
            drill = getattr(pg, "drill", None)
            out["drilling"] = pg.drill_status() if getattr(drill, "active", False) else None
        out["mwd_seq"] = self._mwd_seq
        out["plan_seq"] = self.plan_seq
        out["selected_hole"] = self.selected_hole
        out["jog"] = pg.jogging()
        di = self.sim.inputs
        out["panel"] = {"estop_ok": di.get("estop_ok") >= 0.5, "enable": di.get("enable") >= 0.5}
        out["speed"] = self.cfg.speed
        req = self.request
        out["control"] = {
            "holder": None if self.holder is None else self.holder[0],
            "holder_name": None if self.holder is None else self.holder[1],
            "request": None if req is None else {
                "station": req[0][0], "name": req[0][1],
                "t_left_s": max(0.0, req[1] - time.time())},
            "timeout_s": self.cfg.control_timeout,
        }  # fmt: skip
        out["runtime"] = {"pid": os.getpid(), **self.granted}
        out["error"] = None if self.error is None else str(self.error)
        if self.crig is not None:
            self._carrier_status(out)
        return out

    def _carrier_status(self, out: dict[str, Any]) -> None:
        """Carrier mode: ``booms`` (per boom: name, mount on the carrier, measured joints and
        drill travel, state, speed override, proximity stop, replanned move, its round hole)
        and ``carrier`` (name, the proximity now and its minima since start). The top-level
        fields stay boom 0's, but ``alarms``: every boom's, each with its ``boom``."""
        from jumboctl.runtime._carrier import mount_dict

        cs = self.crig.status()
        rn = self.runner
        for i, b in enumerate(cs["booms"]):
            b["index"] = i
            # each boom's joints in full (pressures, target, fault, ...; the carrier rig's
            # brief status has position, reference and valve only): boom 0's are the top's
            b["joints"] = out["joints"] if i == 0 else self.programs[i].status()["joints"]
            # the 2D views' points, in boom 0's base frame (the plan view's frame)
            b["boom"] = out["boom"] if i == 0 else _boom_points(self.programs[i], self._to_b0[i])
            b["stopped_by_proximity"] = bool(b["stopped_by_proximity"])
            b["jog"] = self.programs[i].jogging()
            b["mount"] = mount_dict(self.carrier, i)
            rb = rn.boom_status(i) if rn is not None else {"state": None, "hole": None}
            b["round_state"] = rb["state"]
            b["hole"] = rb["hole"]
        out["booms"] = cs["booms"]
        # every boom's alarms in the one list (each names its boom): an alarm of boom 1 is as
        # visible as boom 0's; an acknowledge goes to every boom
        alarms = []
        for pg, b in zip(self.programs, self.carrier.booms, strict=True):
            alarms += [{"code": a.code, "source": a.source, "state": a.state.value,
                        "priority": a.priority.name, "text": a.text, "action": a.action,
                        "t_active_s": a.t_active, "first_out": a.first_out, "boom": b.name}
                       for a in pg.alarms.alarms()]  # fmt: skip
        out["alarms"] = alarms
        out["carrier"] = {"name": cs["carrier"], "n": len(cs["booms"]),
                          "proximity": cs["proximity"], "min_seen": cs["min_seen"],
                          "stop_distance_m": self.carrier.proximity.stop_distance_m,
                          "slow_distance_m": self.carrier.proximity.slow_distance_m}  # fmt: skip


_ID = re.compile(rb'^\{"id":\s*(\d{1,18})\b')
#: the commands a carrier runtime runs on its booms (`RuntimeHost._dispatch_carrier`)
_CARRIER = frozenset({"reset", "acknowledge", "pump_start", "pump_stop", "operation", "stop",
                      "estop_release", "enable", "move_to_hole", "move_joints", "round_start",
                      "round_pause", "round_resume", "round_abort"})  # fmt: skip
#: commands after which the same connection's next frame need not wait for a tick
_NO_TURN = frozenset({"jog", "jog_stop", "estop", "select_hole"})


def _boom_points(pg: Any, T: np.ndarray | None = None) -> dict[str, Any]:
    """The 2D views' points of a program's boom at its measured joints (m): base, joints,
    feed cradle, collar; the feed direction and the bit; in its base frame, or mapped by
    ``T`` (4x4, a carrier's boom into boom 0's base frame)."""
    from jumboctl.boom import frames_nb

    geo = pg.layout.boom.params.geo
    # compiled frames, unchecked: a measured pose may sit a hair outside the joint limits
    R, o = frames_nb(np.asarray(pg.q_meas, float), geo)
    cradle = o[6] - geo[1] * R[6][:, 2]  # the feed cradle, a_f below the wrist
    collar, u = o[7], R[7][:, 0]
    pts = np.stack([o[0], o[1], o[3], cradle, collar])
    bit = collar + max(0.0, pg.travel_meas) * u
    if T is not None:
        Rt, t = T[:3, :3], T[:3, 3]
        pts, collar, bit, u = pts @ Rt.T + t, Rt @ collar + t, Rt @ bit + t, Rt @ u
    return {
        "points_base_m": _finite(pts).tolist(),
        "collar_base_m": _finite(collar).tolist(),
        "direction": _finite(u).tolist(),
        "bit_base_m": _finite(bit).tolist(),
    }


def _actuators(pg: Any) -> list[dict[str, Any]]:
    """A program's actuators as info() lists them (name, group, unit, ranges; SI)."""
    acts = []
    for a, p, lo, hi in zip(pg.cfg.actuators, pg.layout.params, pg.x_min, pg.x_max,
                            strict=True):  # fmt: skip
        ps = a.pressure_sensor or {}
        acts.append({
            "name": a.name, "group": a.group, "unit": "rad" if p.is_motor else "m",
            "x_min_m": float(lo), "x_max_m": float(hi), "u_max_V": float(a.drive.u_max),
            "p_min_Pa": float(ps.get("range_min", 0.0)),
            "p_max_Pa": float(ps.get("range_max", 40e6)),
        })  # fmt: skip
    return acts


def _jkey(boom: int, actuator: str) -> str:
    """The dead-man key of a jog: the actuator's name (boom 0), else 'boom:actuator'."""
    return actuator if boom == 0 else f"{boom}:{actuator}"


def _jsplit(key: str) -> tuple[int, str]:
    """(boom, actuator) of a dead-man key (`_jkey`)."""
    b, sep, act = key.partition(":")
    return (int(b), act) if sep else (0, key)


def _st(key: tuple[str, str] | None) -> str:
    return "nobody" if key is None else f"{key[0]} ({key[1]})"


def _finite(a: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(a), a, 0.0)


def _load_plan(spec: str | None) -> Any:
    if spec is None or spec == "none":
        return None
    from jumboctl.plan import example_plan, load_plan

    return example_plan() if spec == "example" else load_plan(spec)


_MWD_WARM = False


def _warm_mwd() -> None:
    """One MWD table written to memory, off the loop: pyarrow's first conversion imports
    pandas (~1 s of held GIL on this machine), which on the MWD thread would stall the loop."""
    global _MWD_WARM
    if _MWD_WARM:
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    from jumboctl.plan.mwd import MwdRecorder, mwd_table

    rec = MwdRecorder("warm-up")
    rec.sample(0.0, {"depth_m": 0.0, "phase": 1})
    hole = rec.finish(None, "drilled")
    pq.write_table(mwd_table(hole), pa.BufferOutputStream())
    json.dumps(hole.summary())
    _MWD_WARM = True


def _atomic_json(path: Path, obj: Any) -> None:
    from jumboctl.runtime._plans import json_default

    tmp = path.with_name(path.name + ".new")
    tmp.write_text(json.dumps(obj, default=json_default), encoding="utf-8")
    os.replace(tmp, path)


def _bus_threads_fifo(prio: int) -> str:
    """SCHED_FIFO `prio` for the process's other threads (the bus's: python-can's and
    canopen's, started before the loop). They hand the process image to the loop and share its
    GIL: left at normal priority, one of them pre-empted by another process while it holds the
    GIL stalls the real-time loop behind it (priority inversion; seen as a 60 ms overrun under
    load). Threads started later from these or from the loop inherit their policy."""
    me = threading.get_native_id()
    done = failed = 0
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return "not set (no /proc/self/task)"
    for tid in tids:
        if tid == me:
            continue
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(prio))
            done += 1
        except OSError:
            failed += 1
    return f"SCHED_FIFO {prio} ({done} threads" + (f", {failed} refused)" if failed else ")")


def _mlockall() -> str:
    """mlockall(MCL_CURRENT | MCL_FUTURE) through libc; 'locked' or why not."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.mlockall(3) == 0:
            return "locked"
        return f"refused ({os.strerror(ctypes.get_errno())})"
    except OSError as exc:
        return f"refused ({exc})"
