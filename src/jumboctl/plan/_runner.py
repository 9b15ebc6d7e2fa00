"""A drilling round as a state machine driven by the rig's ticks, on a rig someone else owns.

`RoundRunner` runs the round of jumboctl.plan._round (seed Figure 7, steps 2–5) on a given
program, runtime, simulated rig and status memory. It never ticks the runtime: the owner calls
`runtime.tick()` and then `on_tick()`, which makes every transition that needs no rig time
(issue a move, drill instantly, record a hole, pick the next one) and returns as soon as the
machine waits for rig time (a move in progress, drilling in rig time, the simulated operator's
pause). `jumboctl.plan.run_round` is this loop on a rig of its own.

Round states: idle -> prepared (`prepare`) -> running (`start`) <-> paused (`pause`, a fault
with operator='hmi'; `resume`) -> done | aborted (`abort`, max_failures) | interrupted
(`interrupt`, max_holes: no closing record, `resume_round` continues it).
Hole states: planned -> positioning -> drilling -> drilled; planned -> skipped. A paused hole
goes back to planned and is retried (moved to and drilled afresh) on resume.

Per hole (the rules of jumboctl.plan._round's module docstring): the 'sync' move; a move that
only timed out on a healthy rig is re-issued up to twice, then a collar within
accept_tolerance is accepted; otherwise (a fault, a safety stop, a refused move) the operator
recovers. operator='simulated': pause_time of rig time, e-stop released, acknowledge, reset,
pump start, then one retry; a second failure skips the hole, max_failures failed holes in a
row abort. operator='hmi': the round pauses with the reason; a human resets the rig and calls
`resume`. Drilling (the coarse-step model, jumboctl.plan._drilling) is instant (its time is
added to the round clock) or, with drill_in_rig_time, held for its duration of rig time while
the boom holds. The as-drilled data (from the TRUE joints and TRUE pose at collaring) and the
'hole' record are committed at once when drilling ends, so no hole is recorded twice.

Commands (`start`, `resume`, `pause`, `abort`, `skip`, `select`, `interrupt`) return
(accepted, reason) and are not thread-safe: an owner that ticks in another thread holds its
lock around them as around `runtime.tick(); on_tick()`.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from jumboctl.boom import BoomMount, RigPose, base_in_tunnel, fk
from jumboctl.boom._placement import transform_directions, transform_points, tunnel_to_base
from jumboctl.errors import ParameterError
from jumboctl.plan._drilling import DrillParams, drill_hole
from jumboctl.plan._model import DrillPlan
from jumboctl.plan._positioning import LaserSetup, estimate_pose, measure
from jumboctl.plan._round import HoleLog, Progress, RoundResult, RoundSettings, alarm_activations
from jumboctl.plan._sequence import MotionLimits, Targets, plan_targets, rig_envelope, sequence
from jumboctl.plan.mwd import HoleMwd, MwdRecorder, side_model_columns
from jumboctl.plan.rock import RockProfile, generate_rock

ROUND_STATES = ("idle", "prepared", "running", "paused", "done", "aborted", "interrupted")
HOLE_STATES = ("planned", "positioning", "drilling", "drilled", "skipped")
OPERATORS = ("simulated", "hmi")
_ENDED = ("done", "aborted", "interrupted")
Reply = tuple[bool, str]


class RoundRunner:
    """A round on a given rig, advanced by `on_tick` after each runtime tick (module docstring).

    plan, settings: as for `run_round` (an empty settings.round_id gets '<plan_id>-<unix s>');
    program, runtime, sim, memory: the rig (jumboctl.rig RigProgram, Runtime, SimulatedRig,
    StatusMemory), owned by the caller; operator: 'simulated' | 'hmi'; drill_in_rig_time: hold
    each hole in 'drilling' for the model's duration of rig time, times drill_time_scale (0..1:
    a shorter wait for a demonstration; the records keep the model's times). done (hole id ->
    hole record) and order: a resumed round's drilled holes and drilling order; max_holes: end
    the round 'interrupted' after that many holes of this run; progress(k, n, t): after each
    hole record.
    """

    def __init__(
        self,
        plan: DrillPlan,
        settings: RoundSettings,
        *,
        program: Any,
        runtime: Any,
        sim: Any,
        memory: Any,
        operator: str = "simulated",
        drill_in_rig_time: bool = False,
        done: dict[str, dict[str, Any]] | None = None,
        order: list[str] | None = None,
        max_holes: int | None = None,
        progress: Progress | None = None,
        drill_time_scale: float = 1.0,
        drill_model: str | None = None,
        rock: Mapping[str, RockProfile] | None = None,
    ) -> None:
        if not (math.isfinite(drill_time_scale) and 0.0 < drill_time_scale <= 1.0):
            raise ParameterError("drill_time_scale", drill_time_scale, "0 < scale <= 1")
        if operator not in OPERATORS:
            raise ParameterError("operator", operator, " | ".join(OPERATORS))
        if max_holes is not None and max_holes < 0:
            raise ParameterError("max_holes", max_holes, ">= 0 (or None: no limit)")
        if not (math.isfinite(settings.pause_time) and settings.pause_time >= 0.0):
            raise ParameterError("pause_time", settings.pause_time, "a finite number of s >= 0")
        rid = settings.round_id or f"{plan.plan_id}-{int(time.time())}"
        self.plan = plan
        if drill_model is not None:
            settings = replace(settings, drill_model=drill_model)  # validated there
        self.settings = replace(settings, round_id=rid)
        self.round_id = rid
        self.pg = program
        self.rt = runtime
        self.sim = sim
        self.memory = memory
        self.operator = operator
        #: drilling on the rig (settings.drill_model 'rig'): always in rig time
        self.rig_drilling = self.settings.drill_model == "rig" and program.drill is not None
        self.drill_in_rig_time = bool(drill_in_rig_time) or self.rig_drilling
        self.rock = dict(rock or {})
        self._mwd_rows: list[list[float]] = []
        self._t_mwd = -math.inf
        self._last_hole: str | None = None
        self.drill_time_scale = float(drill_time_scale)
        self.max_holes = max_holes
        self.progress = progress
        self.cfg = program.cfg
        self.boom = program.layout.boom
        self.rng = np.random.default_rng(self.settings.seed)
        self.drill = DrillParams()
        self.done_records = dict(done or {})
        self._order_in = list(order) if order is not None else None
        self.state = "idle"
        self.reason = ""
        self.current: str | None = None
        self.pauses: list[dict[str, Any]] = []
        self.logs: list[HoleLog] = []
        self.drill_time = 0.0
        self.failures = 0
        self.n_new = 0
        self.t_begin = float(runtime.t)
        self.t0 = math.nan
        self.order: list[str] = []
        self.true_pose: RigPose | None = None
        self.estimated_pose: RigPose | None = None
        self.mount: BoomMount | None = None
        self.base_from_tunnel: np.ndarray | None = None
        self.targets: Targets | None = None
        self._q: dict[str, np.ndarray] = {}
        self.prepared: PreparedRound | None = None
        self._hole_state: dict[str, str] = {h.hole_id: "planned" for h in plan.holes}
        for hid, rec in self.done_records.items():
            self._hole_state[hid] = "drilled" if rec.get("status") == "drilled" else "skipped"
        self._selected: str | None = None
        self._estop_done = False
        self._phase = ""
        self._log: HoleLog | None = None
        self._mv: Any = None
        self._try = 0
        self._recovered = 0
        self._t_move = 0.0
        self._t_end = 0.0
        self._tick_due = 0
        self._why = ""
        self._t_pause = 0.0
        self._pause_reason = ""
        self._pending: tuple[Any, ...] | None = None
        self._partial: dict[str, HoleLog] = {}  # paused holes: positioning time, attempts so far
        self.mwd_rate_hz = 20.0
        #: the MWD record of each hole drilled in this run, in drilling order (jumboctl.plan.mwd)
        self.mwd: list[HoleMwd] = []
        self.on_mwd: Callable[[HoleMwd], None] | None = None  # called with each finished hole
        self._mwd: HoleMwd | None = None
        self._rec: MwdRecorder | None = None
        self._t_drill0 = 0.0

    # ---- planning ---------------------------------------------------------------------------
    def prepare(self, prepared: PreparedRound | None = None) -> Reply:
        """Laser positioning, IK targets from the rig's measured joints, sequence (LKH-3);
        or install ``prepared`` (the same, computed elsewhere by `prepare_round`)."""
        if self.state != "idle":
            return False, f"round is {self.state}; prepare only once"
        if prepared is None:
            prepared = prepare_round(
                self.plan, self.settings, self.pg, self.rng, order=self._order_in
            )
        else:
            self.rng.bit_generator.state = prepared.rng_state
        self.prepared = prepared
        self.true_pose, self.estimated_pose = prepared.true_pose, prepared.estimated_pose
        self.mount = BoomMount.for_boom(self.boom)
        self.base_from_tunnel = tunnel_to_base(prepared.estimated_pose, self.mount)
        self.targets = prepared.targets
        self.order = list(prepared.order)
        self._q = {k: v.copy() for k, v in prepared.q.items()}
        self.state = "prepared"
        return True, ""

    def targets_q(self, hole_id: str) -> np.ndarray | None:
        """The hole's joint target (rad|m, 7; feed extension inside the software limits), or
        None for a hole IK could not reach (the reason in `skipped_ik`)."""
        self.plan.hole(hole_id)  # ParameterError for an unknown hole
        q = self._q.get(hole_id)
        return None if q is None else q.copy()

    @property
    def skipped_ik(self) -> dict[str, str]:
        """Holes IK could not reach: hole id -> reason."""
        return {} if self.targets is None else dict(self.targets.skipped)

    # ---- commands -----------------------------------------------------------------------------
    def _rig_ready(self) -> Reply:
        pg = self.pg
        if pg.state != "active":
            return False, f"rig not active ({pg.state}: {pg.state_reason}); reset, start the pump"
        if pg.operation != "auto":
            return False, "operator mode is manual; select auto"
        if self._faulted():
            return False, "joint(s) in fault; reset"
        return True, ""

    def start(self) -> Reply:
        """Start the prepared round on an active rig in auto; writes the 'start' record."""
        if self.state != "prepared":
            return False, f"round is {self.state}; needs prepare() first"
        ok, why = self._rig_ready()
        if not ok:
            return False, why
        s = self.settings
        self.t0 = float(self.rt.t)
        for joint, kind, t in s.faults:
            self.sim.inject_fault(joint, kind, self.t0 + t)
        assert self.true_pose is not None and self.estimated_pose is not None
        self.memory.round(self.rt.t, self.round_id, "start", data={
            "plan": self.plan.to_dict(), "settings": s.to_dict(), "order": self.order,
            "resumed": bool(self.done_records), "true_pose": self.true_pose.__dict__,
            "estimated_pose": self.estimated_pose.__dict__,
        })  # fmt: skip
        self.memory.commit()
        self.state = "running"
        self.reason = ""
        self._phase = "next"
        return True, ""

    def pause(self, reason: str = "operator pause") -> Reply:
        """Pause: no new move; a move in progress is stopped; the hole goes back to planned."""
        if self.state != "running":
            return False, f"round is {self.state}; only a running round pauses"
        self._pause(reason)
        return True, ""

    def resume(self) -> Reply:
        """Resume a paused round (needs the rig active in auto); the paused hole is retried."""
        if self.state != "paused":
            return False, f"round is {self.state}; only a paused round resumes"
        ok, why = self._rig_ready()
        if not ok:
            return False, why
        self._close_pause(True)
        self.memory.event(self.rt.t, "round", "round", "resumed")
        self.state = "running"
        self.reason = ""
        self._phase = "next"
        return True, ""

    def abort(self, reason: str = "operator abort") -> Reply:
        """Abort: a move in progress is stopped; the round closes with an 'aborted' record."""
        if self.state not in ("running", "paused"):
            return False, f"round is {self.state}; only a running or paused round aborts"
        if self.state == "running":
            self._drop_current()
        else:
            self._close_pause(False)
        self._finish("aborted", reason)
        return True, ""

    def interrupt(self, reason: str = "interrupted") -> Reply:
        """End this run without closing the round (no record): `resume_round` continues it."""
        if self.state not in ("running", "paused"):
            return False, f"round is {self.state}; only a running or paused round interrupts"
        if self.state == "running":
            self._drop_current()
        else:
            self._close_pause(False)
        self._finish("interrupted", reason)
        return True, ""

    def skip(self, hole_id: str, reason: str = "") -> Reply:
        """Skip a planned hole (its 'skipped' record is committed at once)."""
        ok, why = self._check_planned(hole_id, "skip")
        if not ok:
            return ok, why
        log = self._partial.pop(hole_id, None) or self._new_log(hole_id)
        log.reason = "skipped by the operator" + (f": {reason}" if reason else "")
        if self._selected == hole_id:
            self._selected = None
        self._record(log)
        return True, ""

    def select(self, hole_id: str) -> Reply:
        """Make a planned, reachable hole the next one moved to and drilled."""
        ok, why = self._check_planned(hole_id, "select")
        if not ok:
            return ok, why
        if hole_id not in self._q:
            return False, f"hole {hole_id} is not reachable: {self.skipped_ik.get(hole_id, '')}"
        self._selected = hole_id
        return True, ""

    def _check_planned(self, hole_id: str, what: str) -> Reply:
        if self.state not in ("running", "paused"):
            return False, f"round is {self.state}; {what} needs a running or paused round"
        st = self._hole_state.get(hole_id)
        if st is None:
            return False, f"no hole {hole_id!r} in plan {self.plan.plan_id}"
        if st != "planned":
            return False, f"hole {hole_id} is {st}; only a planned hole"
        if self.state == "running" and hole_id == self.current:
            return False, f"hole {hole_id} is in progress; pause first"
        return True, ""

    # ---- status ----------------------------------------------------------------------------
    def hole_state(self, hole_id: str) -> str:
        """'planned' | 'positioning' | 'drilling' | 'drilled' | 'skipped'."""
        st = self._hole_state.get(hole_id)
        if st is None:
            raise ParameterError("hole_id", hole_id, f"a hole of plan {self.plan.plan_id}")
        return st

    @property
    def ended(self) -> bool:
        """True once the round is done, aborted or interrupted."""
        return self.state in _ENDED

    @property
    def t_round(self) -> float:
        """This run's round clock (s): rig time since start, plus instant drilling time."""
        if math.isnan(self.t0):
            return 0.0
        return self.rt.t - self.t0 + (0.0 if self.drill_in_rig_time else self.drill_time)

    def _peek_next(self) -> str | None:
        """The hole the round goes to after the current one (no side effect; None: none left)."""
        sel = self._selected
        if sel is not None and sel != self.current and self._hole_state.get(sel) == "planned":
            return sel
        for hid in self.order:
            if hid != self.current and self._hole_state.get(hid) == "planned":
                return hid
        return None

    def _eta(self, left: int) -> float | None:
        """Estimated round clock (s) to finish: the mean active time per hole worked on in this
        run (pauses left out) times the reachable holes left; None before a hole is finished."""
        if self.state == "done":
            return 0.0
        if self.state not in ("running", "paused") or left == 0:
            return None if left else 0.0
        worked = [g for g in self.logs if g.attempts > 0]
        if not worked:
            return None
        paused = sum(p["duration_s"] for p in self.pauses if p["t_s"] >= self.t0)
        if self.state == "paused" or self._phase.startswith("rec_"):
            paused += self.rt.t - self._t_pause
        active = max(0.0, self.t_round - paused)
        reachable = sum(
            1 for hid, st in self._hole_state.items()
            if st in ("planned", "positioning", "drilling") and hid in self._q
        )  # fmt: skip
        return active / len(worked) * reachable

    def status(self) -> dict[str, Any]:
        """JSON-able: state, reason, current hole, counts, per-hole state, round clock (s),
        collar errors (m, face plane) of the holes drilled in this run and earlier runs;
        progress: done (drilled or skipped) and left (the others) holes, t_elapsed_s (the
        round clock), eta_s (`_eta`; None: no estimate yet) and next_hole (after the current)."""
        counts = {k: 0 for k in HOLE_STATES}
        for st in self._hole_state.values():
            counts[st] += 1
        done = counts["drilled"] + counts["skipped"]
        left = len(self._hole_state) - done
        errors = {
            hid: rec.get("collar_error")
            for hid, rec in self.done_records.items()
            if rec.get("status") == "drilled"
        }
        errors.update({g.hole_id: g.collar_error for g in self.logs if g.status == "drilled"})
        return {
            "round_id": self.round_id,
            "plan_id": self.plan.plan_id,
            "state": self.state,
            "reason": self.reason,
            "phase": self._phase if self.state == "running" else "",
            "operator": self.operator,
            "current": self.current,
            "selected": self._selected,
            "counts": counts,
            "holes": dict(self._hole_state),
            "order": list(self.order),
            "t_round_s": self.t_round,
            "t_rig_s": float(self.rt.t),
            "drilling_time_s": self.drill_time,
            "pauses": len(self.pauses),
            "failures_in_a_row": self.failures,
            "collar_error_m": errors,
            "done": done,
            "left": left,
            "t_elapsed_s": self.t_round,
            "eta_s": self._eta(left),
            "next_hole": None if self.ended else self._peek_next(),
        }

    def result(
        self, *, alarms: list[dict[str, Any]] | None = None, wall_time: float = 0.0
    ) -> RoundResult:
        """The round as `run_round` returns it (state 'interrupted' while not ended).

        alarms: this run's alarm activations (None: read from the status memory)."""
        if self.true_pose is None or self.estimated_pose is None:
            raise ValueError("round not prepared: no result yet")
        if alarms is None:
            with contextlib.suppress(ValueError):  # closed: everything is on disk
                self.memory.commit()
            alarms = alarm_activations(self.memory.path, self.memory.run_id)
        prior = [HoleLog(**d) for d in self.done_records.values()]
        return RoundResult(
            round_id=self.round_id, plan=self.plan, holes=prior + self.logs,
            state=self.state if self.ended else "interrupted", true_pose=self.true_pose,
            estimated_pose=self.estimated_pose, rig_time=self.rt.t - self.t_begin,
            drill_time=self.drill_time, pauses=list(self.pauses), alarms=alarms,
            wall_time=wall_time, db=str(self.memory.path), settings=self.settings,
            skipped_ik=self.skipped_ik, mwd=list(self.mwd),
        )  # fmt: skip

    # ---- the machine ------------------------------------------------------------------------
    def on_tick(self) -> None:
        """Advance after a runtime tick (also callable right after `start`, before the next
        tick, to issue the first move at once). Never ticks the runtime."""
        while self.state == "running" and self._step():
            pass

    def _step(self) -> bool:
        """One transition; False when the machine waits for rig time."""
        return bool(getattr(self, f"_ph_{self._phase}")())

    def _faulted(self) -> bool:
        from jumboctl.rig import _motion as mo

        return bool(np.any(self.pg.cs[:, mo.CS_MODE] == mo.MODE_FAULT))

    def _maybe_estop(self) -> None:
        s = self.settings
        due = s.estop_at is not None and self.rt.t >= self.t0 + s.estop_at - 1e-9
        if due and not self._estop_done:
            self.sim.set_panel(estop_ok=False)
            self._estop_done = True
            self.memory.event(self.rt.t, "round", "operator", "e-stop pressed")

    def _next_hole(self) -> str | None:
        sel = self._selected
        if sel is not None and self._hole_state.get(sel) == "planned":
            return sel
        self._selected = None
        for hid in self.order:
            if self._hole_state.get(hid) == "planned":
                return hid
        return None

    def _ph_next(self) -> bool:
        hid = self._next_hole()
        if hid is None:
            self._finish("done", "")
            return False
        if self.max_holes is not None and self.n_new >= self.max_holes:
            self._finish("interrupted", f"stopped after {self.n_new} holes")
            return False
        self._selected = None
        self.current = hid
        log = self._partial.pop(hid, None) or self._new_log(hid)
        if hid not in self._q:
            assert self.targets is not None
            log.reason = self.targets.skipped.get(hid, "no joint target")
            self._record(log)
            return True
        self._log = log
        self._hole_state[hid] = "positioning"
        self._try = 0
        self._recovered = 0
        self._phase = "move"
        return True

    def _new_log(self, hid: str) -> HoleLog:
        h = self.plan.hole(hid)
        return HoleLog(hid, h.hole_type, "skipped", planned_collar=h.collar.tolist(),
                       planned_toe=h.toe.tolist())  # fmt: skip

    def _ph_move(self) -> bool:
        assert self._log is not None and self.current is not None
        self._try += 1
        self._log.attempts += 1
        self._t_move = self.rt.t
        travel = None
        if self.rig_drilling:  # the drill at the rear of the feed: the whole travel to drill
            i = self.pg.drill.it
            lay = self.pg.layout
            travel = float(lay.s0[i] + lay.ratio[i] * self.pg.x_min[i]) + 0.01
        ack = self.pg.move_joints(self._q[self.current], mode="sync", travel=travel)
        if not ack.accepted:
            self._mv = None
            self._failed(ack.reason)
            return True
        self._mv = self.pg.move
        self._t_end = self._mv.deadline + 1.0
        self._phase = "moving"
        self._maybe_estop()
        return False

    def _ph_moving(self) -> bool:
        mv = self._mv
        if self.rt.t < self._t_end and self.pg.move is mv:
            self._maybe_estop()
            return False
        assert self._log is not None
        self._log.t_position += self.rt.t - self._t_move
        if mv.state == "done":
            return self._drill_start()
        self._failed(mv.reason or mv.state)
        return True

    def _failed(self, why: str) -> None:
        """The attempt failed (move refused, aborted or late; drilling interrupted)."""
        s = self.settings
        mv = self._mv
        healthy = self.pg.state == "active" and not self._faulted()
        if healthy and self._try < 3:
            self._phase = "move"  # not reached in time, rig healthy: re-align (no pause)
            return
        if (
            healthy
            and mv is not None
            and mv.collar_error is not None
            and mv.collar_error <= s.accept_tolerance
            and (mv.direction_error or 0.0) <= math.radians(1.0)
        ):
            assert self._log is not None
            self._log.reason = (
                f"collared {mv.collar_error * 1000:.0f} mm off (rig tolerance "
                f"{self.cfg.motion.collar_tolerance * 1000:.0f} mm not met in time)"
            )
            self._drill_start()
            return
        reason = f"hole {self.current}: {why}"
        if self.operator == "hmi":
            self._pause(reason)
            return
        if self._recovered >= 1 or self._try >= 4:
            self._hole_failed(why)
            return
        # the simulated operator: pause_time, release the e-stop, acknowledge, reset, pump
        self._why = why
        self._t_pause = self.rt.t
        self._pause_reason = reason
        self.reason = f"operator recovering: {reason}"
        self.memory.event(self.rt.t, "round", "round", f"paused: {reason}")
        self._tick_due = self.rt.ticks + math.ceil(s.pause_time / self.pg.ts - 1e-9)
        self._phase = "rec_pause"

    def _after(self, n_ticks: int, phase: str) -> None:
        self._tick_due = self.rt.ticks + n_ticks
        self._phase = phase

    def _ph_rec_pause(self) -> bool:
        if self.rt.ticks < self._tick_due:
            return False
        self.sim.set_panel(estop_ok=True)
        self._after(1, "rec_ack")
        return True

    def _ph_rec_ack(self) -> bool:
        if self.rt.ticks < self._tick_due:
            return False
        self.pg.acknowledge()
        self._after(1, "rec_reset")  # Runtime.start_up: tick, reset, tick, pump start, wait
        return True

    def _ph_rec_reset(self) -> bool:
        if self.rt.ticks < self._tick_due:
            return False
        self.pg.reset()
        self._after(1, "rec_pump")
        return True

    def _ph_rec_pump(self) -> bool:
        if self.rt.ticks < self._tick_due:
            return False
        self.pg.pump_start()
        self._t_end = self.rt.t + 20.0
        self._phase = "rec_active"
        return True

    def _ph_rec_active(self) -> bool:
        ok = self.pg.state == "active"
        if not ok and self.rt.t < self._t_end - 1e-12:
            return False
        t_p = self._t_pause
        self.pauses.append({"t_s": t_p, "reason": self._pause_reason, "resumed": ok,
                            "duration_s": self.rt.t - t_p})  # fmt: skip
        self.memory.event(self.rt.t, "round", "round", "resumed" if ok else "restart failed")
        self.reason = ""
        if ok:
            self._recovered += 1
            self._phase = "move"
        else:
            self._hole_failed(self._why)
        return True

    def _drill_start(self) -> bool:
        """Collared: the as-drilled data from the true joints and pose; drill (coarse model)."""
        assert self.current is not None and self.true_pose is not None and self.mount
        h = self.plan.hole(self.current)
        T = base_in_tunnel(self.true_pose, self.mount)
        pose = fk(self.boom, self.sim.truth().q)
        c = transform_points(T, pose.collar)
        u = transform_directions(T, pose.direction)
        u = u / np.linalg.norm(u)
        if self.rig_drilling:
            return self._rig_drill_start(c, u)
        res = drill_hole(h.length, h.diameter, self.drill, self.rng)
        dev = self.rng.normal(0.0, self.drill.deviation * res.depth, 3)
        dev -= dev.dot(u) * u
        toe = c + res.depth * u + dev
        # what the rig itself sees: its measured joints through its estimated pose ('done')
        assert self.estimated_pose is not None
        c_meas = transform_points(base_in_tunnel(self.estimated_pose, self.mount),
                                  fk(self.boom, self.pg.q_meas).collar)  # fmt: skip
        self._pending = (c, u, res, toe, c_meas)
        self._hole_state[self.current] = "drilling"
        self._t_drill0 = self.rt.t + (0.0 if self.drill_in_rig_time else self.drill_time)
        self._mwd = self._side_mwd(self.current, res, self._t_drill0)
        if not self.drill_in_rig_time:
            self._drill_end()
            return True
        self._t_end = self.rt.t + res.total * self.drill_time_scale
        self._phase = "drilling"
        return self._ph_drilling()

    def _side_mwd(self, hole_id: str, res: Any, t0: float) -> HoleMwd:
        """The hole's MWD log from the side model on the recorder's grid (jumboctl.plan.mwd;
        t_s on the round clock from the start of collaring; no end point yet): computed at
        once, as MwdRecorder would keep it (< 1 ms: this runs on the runtime's loop)."""
        p = self.drill
        cols = side_model_columns(res.mwd, res.t_retract, rate_hz=self.mwd_rate_hz,
                                  feed_area=p.feed_area, collar_depth=p.collar_depth,
                                  v_retract=p.v_retract, t0=t0)  # fmt: skip
        return HoleMwd(hole_id, cols, None, "drilling", None, self.mwd_rate_hz)

    # ---- MWD of a hole drilled on the rig (the rig's sensors, RigProgram.drill_status) --------
    def mwd_begin(self, hole_id: str) -> None:
        """Start recording a hole drilled on the rig (call when drilling starts)."""
        self._rec = MwdRecorder(hole_id, self.mwd_rate_hz)

    def mwd_tick(self) -> None:
        """Offer the rig's drilling sensors to the recorder (each supervision period while
        drilling; the recorder keeps mwd_rate_hz of them)."""
        if self._rec is not None:
            st = self.pg.drill_status()
            self._rec.sample(float(st.get("t_s", self.rt.t)), st)

    def mwd_end(self, end_point: Any | None, status: str, reason: str | None) -> HoleMwd | None:
        """Finish the hole's record (status 'drilled' or 'incomplete' with the reason): kept
        in `mwd`, handed to on_mwd."""
        rec, self._rec = self._rec, None
        if rec is None:
            return None
        hm = rec.finish(end_point, status, reason)
        self.mwd.append(hm)
        if self.on_mwd is not None:
            self.on_mwd(hm)
        return hm

    def drill_values(self) -> dict[str, float] | None:
        """The MWD values (MWD_FIELDS) of the hole being drilled now, None when none is: the
        rig's sensors while its drill is active (RigProgram.drill_status), else the side
        model's sample at the elapsed drilling time (over drill_time_scale)."""
        drill = getattr(self.pg, "drill", None)
        if drill is not None and getattr(drill, "active", False):
            return dict(self.pg.drill_status())
        h = self._mwd
        if h is None or self._phase != "drilling" or self.state != "running" or not h.n:
            return None
        t = self._t_drill0 + (self.rt.t - self._t_drill0) / self.drill_time_scale
        c = h.columns
        i = min(int(np.searchsorted(c["t_s"], t, side="right")) - 1, h.n - 1)
        i = max(i, 0)
        out = {f: float(a[i]) for f, a in c.items()}
        out["phase"] = int(c["phase"][i])
        return out

    # ---- drilling on the rig (jumboctl.rig._drilling) --------------------------------------
    def rock_of(self, hole_id: str) -> RockProfile:
        """The rock along a hole: given (``rock``) or seeded from the round's seed and the
        hole's index in the plan (jumboctl.plan.rock.generate_rock)."""
        if hole_id in self.rock:
            return self.rock[hole_id]
        h = self.plan.hole(hole_id)
        k = [x.hole_id for x in self.plan.holes].index(hole_id)
        rng = np.random.default_rng([self.settings.seed, 2000, k])
        return generate_rock(h.length, rng)

    def _rig_drill_start(self, c: np.ndarray, u: np.ndarray) -> bool:
        assert self.current is not None and self.estimated_pose is not None and self.mount
        h = self.plan.hole(self.current)
        self.sim.set_rock(self.rock_of(self.current), bit_diameter=h.diameter)
        ack = self.pg.drill_start(h.length, h.diameter, self.current)
        if not ack.accepted:
            self._failed(f"drilling refused: {ack.reason}")
            return True
        c_meas = transform_points(base_in_tunnel(self.estimated_pose, self.mount),
                                  fk(self.boom, self.pg.q_meas).collar)  # fmt: skip
        self._pending = (c, u, None, None, c_meas)
        self._hole_state[self.current] = "drilling"
        self.mwd_begin(self.current)
        self._mwd_rows = []
        self._t_mwd = -math.inf
        self._t_drill0 = self.rt.t
        self._phase = "rig_drilling"
        return False

    def _mwd_sample(self) -> dict[str, float]:
        st = self.pg.drill_status()
        if self._rec is not None:
            self._rec.sample(st["t_s"], st)
        if st["t_s"] - self._t_mwd >= 0.25 - 1e-9:  # the hole record's own 4 Hz log
            self._t_mwd = st["t_s"]
            self._mwd_rows.append([
                round(st["depth_m"], 5), round(st["penetration_rate_m_s"], 6),
                round(st["feed_pressure_Pa"]), round(st["rotation_pressure_Pa"]),
            ])  # fmt: skip
        return st

    def _ph_rig_drilling(self) -> bool:
        from jumboctl.rig._drilling import PH_IDLE, PH_STOPPED, RS_FAULT, RS_SAFETY

        dr = self.pg.drill
        self._mwd_sample()
        if dr.phase == PH_IDLE:
            self._rig_drill_end(dr.result or {})
            return True
        if dr.phase != PH_STOPPED:
            return False
        res = dr.result or {}
        rig_ok = self.pg.state == "active" and int(dr.dc[24]) not in (RS_SAFETY, RS_FAULT)
        if rig_ok and self.pg.drill_retract().accepted:
            return False  # back to the park travel, the reason kept; ends at idle
        dr.abandon(f"rig {self.pg.state}: {res.get('reason', '')}")
        self._rig_drill_end(res)
        return True

    def _rig_drill_end(self, res: dict[str, Any]) -> None:
        """The hole's record from the drilling control's result (depth from the drill-travel
        sensor, the as-drilled toe along the true feed line at that depth)."""
        assert self._pending is not None and self._log is not None and self.current is not None
        c, u, _r, _t, c_meas = self._pending
        depth = float(res.get("depth_m", 0.0))
        dev = self.rng.normal(0.0, self.drill.deviation * depth, 3)
        dev -= dev.dot(u) * u
        toe = c + depth * u + dev
        t_ret = 0.0
        log_t = [t for t, ph in self.pg.drill.log if ph == 5]
        if log_t:
            t_ret = self.rt.t - log_t[-1]
        t_collar = float(res.get("t_collar_s", 0.0))
        t_drill = float(res.get("t_drill_s", 0.0))
        hole = _RigHole(depth, t_collar, t_drill, t_ret, int(res.get("anti_jams", 0)),
                        self._mwd_rows)  # fmt: skip
        self._pending = (c, u, hole, toe, c_meas)
        reason = str(res.get("reason", "")) if res.get("status") != "drilled" else ""
        self.mwd_end(toe, "drilled" if not reason else "incomplete", reason or None)
        self._drill_end()
        if reason:
            assert self.logs and self.logs[-1].hole_id == self._last_hole
            g = self.logs[-1]
            length = self.plan.hole(g.hole_id).length
            why = f"incomplete at {depth:.2f} m of {length:.2f} m: {reason}"
            g.reason = (g.reason + "; " if g.reason else "") + why
            self.memory.event(self.rt.t, "drilling", g.hole_id, g.reason)

    def _ph_drilling(self) -> bool:
        if self.pg.state != "active" or self._faulted():
            self._pending = None
            self._mwd = self._rec = None  # the hole is drilled afresh: its log starts again
            assert self.current is not None
            self._hole_state[self.current] = "positioning"
            why = f"while drilling: rig {self.pg.state} ({self.pg.state_reason})"
            if self.pg.state == "active":
                why = "while drilling: joint fault"
            self._failed(why)
            return True
        if self.rt.t < self._t_end - 1e-9:
            return False
        self._drill_end()
        return True

    def _drill_end(self) -> None:
        assert self._pending is not None and self._log is not None and self.current is not None
        c, u, res, toe, c_meas = self._pending
        self._pending = None
        h = self.plan.hole(self.current)
        log = self._log
        log.status = "drilled"
        self._last_hole = self.current
        log.actual_collar = c.tolist()
        log.actual_toe = toe.tolist()
        # collar error in the face plane (the plan's collar is on the face)
        log.collar_error = float(np.linalg.norm((c - h.collar)[1:]))
        log.collar_error_measured = float(np.linalg.norm((c_meas - h.collar)[1:]))
        log.measurement_error = float(np.linalg.norm((c - c_meas)[1:]))
        log.toe_error = float(np.linalg.norm(toe - h.toe))
        log.direction_error = float(math.acos(min(1.0, float(u @ h.direction))))
        log.t_collar, log.t_drill, log.t_retract = res.t_collar, res.t_drill, res.t_retract
        log.anti_jams = res.anti_jams
        log.depth = res.depth
        log.mwd = res.mwd if isinstance(res, _RigHole) else np.round(res.mwd[:, 1:], 5).tolist()
        if self._mwd is not None:
            hm = self._mwd
            hm.end_point, hm.status, hm.reason = toe.copy(), "drilled", log.reason or None
            self._mwd = None
            self.mwd.append(hm)
            if self.on_mwd is not None:
                self.on_mwd(hm)
        self.drill_time += res.total
        self.failures = 0
        if res.anti_jams:
            self.memory.event(
                self.rt.t, "drilling", self.current, f"anti-jamming retract x{res.anti_jams}"
            )
        self._record(log)

    def _hole_failed(self, why: str) -> None:
        assert self._log is not None
        self._log.reason = f"move failed: {why}"
        self.failures += 1
        self._record(self._log)

    def _record(self, log: HoleLog) -> None:
        """Commit the hole's record (drilled or skipped), then the next hole or the end."""
        self.logs.append(log)
        self.memory.round(self.rt.t, self.round_id, "hole", hole=log.hole_id, data=log.to_dict())
        self.memory.commit()  # a hole is on disk before the next one starts: no hole twice
        self._hole_state[log.hole_id] = log.status
        self.n_new += 1
        if log.hole_id == self.current:
            self.current = None
            self._log = None
        if self.progress is not None:
            k = self.order.index(log.hole_id) if log.hole_id in self.order else len(self.order)
            t = self.rt.t + (0.0 if self.drill_in_rig_time else self.drill_time)
            self.progress(k + 1, len(self.order), t)
        if self.state == "running" and self._log is None:
            self._phase = "next"
        if self.failures >= self.settings.max_failures:
            self._drop_current()
            self._finish("aborted", f"{self.failures} failed holes in a row")

    def _drop_current(self) -> None:
        """Stop a move in progress; the hole in progress goes back to planned."""
        if self._phase == "moving" and self._mv is not None and self.pg.move is self._mv:
            self.pg.stop()
            if self._log is not None:
                self._log.t_position += self.rt.t - self._t_move
        if self._phase.startswith("rec_"):  # the simulated operator's pause, cut short
            t_p = self._t_pause
            self.pauses.append({"t_s": t_p, "reason": self._pause_reason, "resumed": False,
                                "duration_s": self.rt.t - t_p})  # fmt: skip
        if self._phase == "rig_drilling" and self.pg.drill is not None:
            self.pg.drill.abandon("round paused or aborted")  # the next move pulls it back
            self._rec = None
        self._pending = None
        self._mwd = self._rec = None
        if self.current is not None and self._hole_state.get(self.current) in (
            "positioning", "drilling",
        ):  # fmt: skip
            self._hole_state[self.current] = "planned"
            if self._log is not None:
                self._partial[self.current] = self._log
            if self._selected is None:
                self._selected = self.current  # retried first
        self._log = None
        self._mv = None
        self._phase = "next"

    def _pause(self, reason: str) -> None:
        self._drop_current()
        self.state = "paused"
        self.reason = reason
        self._t_pause = self.rt.t
        self._pause_reason = reason
        self.memory.event(self.rt.t, "round", "round", f"paused: {reason}")

    def _close_pause(self, resumed: bool) -> None:
        t_p = self._t_pause
        self.pauses.append({"t_s": t_p, "reason": self._pause_reason, "resumed": resumed,
                            "duration_s": self.rt.t - t_p})  # fmt: skip

    def _finish(self, state: str, reason: str) -> None:
        mem = self.memory
        if state == "done":
            mem.round(self.rt.t, self.round_id, "done", data={"holes": len(self.order)})
        elif state == "aborted":
            mem.round(self.rt.t, self.round_id, "aborted", data={"reason": reason})
        mem.commit()
        self.state = state
        self.reason = reason
        self.current = None
        self._log = None
        self._phase = ""

@dataclass
class PreparedRound:
    """What `RoundRunner.prepare` computes before a round: the laser-measured rig pose, the IK
    targets, the drilling order and the random state after the measurement. JSON-able
    (`to_dict`), so that a worker process prepares a plan and only this crosses over."""

    true_pose: RigPose
    estimated_pose: RigPose
    targets: Targets
    order: list[str]
    q: dict[str, np.ndarray]
    rng_state: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (numbers as lists; the plan itself travels separately)."""
        tg = self.targets
        return {
            "true_pose": dict(self.true_pose.__dict__),
            "estimated_pose": dict(self.estimated_pose.__dict__),
            "collars": tg.collars.tolist(), "directions": tg.directions.tolist(),
            "q_ik": tg.q.tolist(), "index": tg.index.tolist(), "skipped": dict(tg.skipped),
            "order": list(self.order), "q": {k: v.tolist() for k, v in self.q.items()},
            "rng_state": self.rng_state,
        }  # fmt: skip

    @classmethod
    def from_dict(cls, d: Any, plan: DrillPlan, boom: Any = None) -> PreparedRound:
        """Inverse of `to_dict` for ``plan`` (ValueError naming what does not fit)."""
        from jumboctl.boom import load_boom

        if not isinstance(d, dict):
            raise ValueError("prepared: an object")
        n = len(plan.holes)
        ids = {h.hole_id for h in plan.holes}
        index = np.asarray(d["index"], dtype=np.int64).reshape(-1)
        q_ik = np.asarray(d["q_ik"], dtype=float).reshape(len(index), 7)
        if index.size and (index.min() < 0 or index.max() >= n):
            raise ValueError(f"prepared.index: outside the plan's {n} holes")
        q = {str(k): np.asarray(v, dtype=float).reshape(7) for k, v in d["q"].items()}
        order = [str(h) for h in d["order"]]
        for name, vals in (("q", q.keys()), ("order", order), ("skipped", d["skipped"].keys())):
            bad = [h for h in vals if h not in ids]
            if bad:
                raise ValueError(f"prepared.{name}: hole {bad[0]!r} is not in the plan")
        arrays = [q_ik, *q.values()]
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise ValueError("prepared: joint targets must be finite")
        tg = Targets(
            plan=plan, boom=boom if boom is not None else load_boom(),
            collars=np.asarray(d["collars"], dtype=float).reshape(-1, 3),
            directions=np.asarray(d["directions"], dtype=float).reshape(-1, 3),
            q=q_ik, index=index, skipped={str(k): str(v) for k, v in d["skipped"].items()},
        )  # fmt: skip
        return cls(
            true_pose=RigPose(**d["true_pose"]), estimated_pose=RigPose(**d["estimated_pose"]),
            targets=tg, order=order, q=q, rng_state=dict(d["rng_state"]),
        )


def prepare_round(
    plan: DrillPlan, settings: RoundSettings, program: Any, rng: np.random.Generator,
    *, order: list[str] | None = None, q_start: np.ndarray | None = None,
) -> PreparedRound:  # fmt: skip
    """Laser positioning (noise from ``rng``), IK targets from the measured joints (``q_start``,
    default the program's), the LKH-3 sequence unless ``order`` is given. ``program`` gives
    the rig data set, layout and software limits only (a RigProgram, nothing of its state
    but q_meas)."""
    s = settings
    q0 = np.asarray(program.q_meas if q_start is None else q_start, dtype=float)
    boom = program.layout.boom
    nx, ny, nh = s.pose_noise
    g = np.random.default_rng(s.seed + 1000)
    true = RigPose(
        x=-s.standoff + float(g.normal(0, nx)), y=float(g.normal(0, ny)),
        heading=float(g.normal(0, nh)),
    )  # fmt: skip
    mount = BoomMount.for_boom(boom)
    rd = measure(true, plan.reference_point, plan.reference_direction, LaserSetup(), rng)
    est = estimate_pose(rd, plan.reference_point, plan.reference_direction)
    tg = plan_targets(plan, boom, est, mount, q_start=q0, envelope=rig_envelope(program.cfg))
    if order is None:
        seq = sequence(tg, MotionLimits.from_rig(program.cfg), "lkh", q_start=q0)
        order = [plan.holes[i].hole_id for i in seq.order] + list(tg.skipped)
    q = {plan.holes[i].hole_id: _soft_clip(program, tg.q[k]) for k, i in enumerate(tg.index)}
    return PreparedRound(true, est, tg, list(order), q, rng.bit_generator.state)


def _soft_clip(pg: Any, q: np.ndarray) -> np.ndarray:
    """q with the feed extension q7 moved inside the rig's software limits (1 mm inside).

    q7 slides the feed along its own axis, so the hole line is unchanged; only the feed
    front's stand-off from the rock changes (the drill travel covers it)."""
    from jumboctl.boom import joints_to_actuators

    lay = pg.layout
    boom = lay.boom
    i = lay.names.index("feed_extension")
    s = joints_to_actuators(boom, q)[i]
    s_lo = lay.s0[i] + lay.ratio[i] * pg.x_min[i] + 1e-3
    s_hi = lay.s0[i] + lay.ratio[i] * pg.x_max[i] - 1e-3
    out = np.array(q, dtype=float, copy=True)
    out[6] = float(np.clip(q[6] + (np.clip(s, s_lo, s_hi) - s), boom.lo[6], boom.hi[6]))
    return out


@dataclass(frozen=True)
class _RigHole:
    """A hole drilled on the rig, in the side model's DrillResult shape for `_drill_end`."""

    depth: float
    t_collar: float
    t_drill: float
    t_retract: float
    anti_jams: int
    mwd: list[list[float]]

    @property
    def total(self) -> float:
        return self.t_collar + self.t_drill + self.t_retract
