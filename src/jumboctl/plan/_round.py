"""Execution of a drilling round on the rig control program (seed Figure 7, steps 2–5).

1. Laser positioning (jumboctl.plan._positioning): the rig stands at a true pose near the
   stand-off; the reference line is measured with noise and the estimated pose maps the plan
   into the boom base frame (jumboctl.boom placement).
2. IK per hole (`plan_targets`); an unreachable hole is recorded as skipped with its reason.
3. Sequencing (LKH-3, cut first, contour last) from the park pose.
4. Per hole: the coordinated move through the rig program (`RigProgram.move_joints`, 'sync',
   ticked at the rig's full fidelity: 1 ms motion task, 20 ms supervision); then collaring,
   drilling and retract with the coarse-step model of jumboctl.plan._drilling (the boom holds
   still; the rig is not ticked while drilling, so the round clock is rig time + drilling
   time; `RoundRunner` can instead hold the boom for the drilling time of rig time).
5. Faults: a move that the rig aborts for a fault or a safety stop (sensor fault, e-stop)
   pauses the round (an event in the status memory). The simulated operator waits
   ``pause_time``, releases the e-stop, resets, restarts the pump and retries the hole; a
   second failure skips the hole with the reason, and ``max_failures`` failed holes in a row
   abort the round. A move that only timed out (the collar not within the rig's tolerance in
   time, rig healthy) is re-issued up to twice without a pause; if it still misses, a collar
   within ``accept_tolerance`` is drilled with the miss recorded as the hole's reason.
6. Status memory (jumboctl.rig.StatusMemory): a 'start' round record holds the plan and the
   settings; each hole gets a 'hole' record (status drilled | skipped, the as-drilled data)
   committed at once, so a killed process resumes (`resume_round`) without drilling a hole
   twice; 'done' or 'aborted' closes the round.

The round itself is `jumboctl.plan._runner.RoundRunner`, a state machine advanced after each
runtime tick on a rig someone else owns (an HMI's); `run_round` builds a rig of its own and
ticks it until the runner ends.

As-drilled (tunnel frame): the actual collar and direction come from forward kinematics of
the rig's TRUE joints and the TRUE rig pose; the toe adds the drilled depth and an in-hole
deviation (DrillParams.deviation, m per m).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl.boom import RigPose
from jumboctl.errors import ParameterError
from jumboctl.plan._forms import plan_from_dict
from jumboctl.plan._model import DrillPlan

Progress = Callable[[int, int, float], None]


@dataclass(frozen=True)
class RoundSettings:
    """How a round runs (SI). faults: (actuator, kind, t) with t in s of rig time after the
    round starts; estop_at: s of rig time after the round starts."""

    controller: str = "fuzzy"
    seed: int = 0
    standoff: float = 7.5
    pose_noise: tuple[float, float, float] = (0.05, 0.03, 0.01)  # m, m, rad: x, y, heading
    pause_time: float = 5.0
    max_failures: int = 3
    faults: tuple[tuple[str, str, float], ...] = ()
    estop_at: float | None = None
    rig: str | None = None
    round_id: str = ""
    accept_tolerance: float = 0.05  # m, collar error accepted when the rig's own is not met
    bus: str | None = None  # None: direct I/O; 'virtual': over the CANopen bus (jumboctl.bus)
    #: 'rig': each hole drilled on the rig through the 1 ms fast task (jumboctl.rig._drilling);
    #: 'side': the coarse-step side model while the boom holds (jumboctl.plan._drilling)
    drill_model: str = "rig"

    def __post_init__(self) -> None:
        if self.drill_model not in ("rig", "side"):
            raise ParameterError("drill_model", self.drill_model, "rig | side")
        if self.controller not in ("fuzzy", "pid"):
            raise ParameterError("controller", self.controller, "fuzzy | pid")
        if self.bus not in (None, "virtual"):
            raise ParameterError("bus", self.bus, "virtual (or none: direct I/O)")
        if not (math.isfinite(self.standoff) and 3.0 <= self.standoff <= 15.0):
            raise ParameterError("standoff", self.standoff, "3 .. 15 m")

    def to_dict(self) -> dict[str, Any]:
        """JSON form (stored in the round's start record)."""
        return {
            "controller": self.controller, "seed": self.seed, "standoff": self.standoff,
            "pose_noise": list(self.pose_noise), "pause_time": self.pause_time,
            "max_failures": self.max_failures, "faults": [list(f) for f in self.faults],
            "estop_at": self.estop_at, "rig": self.rig, "round_id": self.round_id,
            "accept_tolerance": self.accept_tolerance, "bus": self.bus,
            "drill_model": self.drill_model,
        }  # fmt: skip

    @staticmethod
    def from_dict(d: dict[str, Any]) -> RoundSettings:
        """Inverse of `to_dict`."""
        return RoundSettings(
            controller=d["controller"], seed=int(d["seed"]), standoff=float(d["standoff"]),
            pose_noise=tuple(d["pose_noise"]),  # type: ignore[arg-type]
            pause_time=float(d["pause_time"]), max_failures=int(d["max_failures"]),
            faults=tuple((str(a), str(b), float(c)) for a, b, c in d["faults"]),
            estop_at=d["estop_at"], rig=d["rig"], round_id=str(d["round_id"]),
            accept_tolerance=float(d.get("accept_tolerance", 0.05)), bus=d.get("bus"),
            drill_model=str(d.get("drill_model", "side")),  # records before it: the side model
        )  # fmt: skip


@dataclass
class HoleLog:
    """As-drilled record of one hole (SI; tunnel frame)."""

    hole_id: str
    hole_type: str
    status: str  # drilled | skipped
    reason: str = ""
    planned_collar: list[float] = field(default_factory=list)
    planned_toe: list[float] = field(default_factory=list)
    actual_collar: list[float] | None = None
    actual_toe: list[float] | None = None
    collar_error: float | None = None  # m, TRUE collar vs plan, in the face plane
    # m, the collar as the rig measures it (measured joints, estimated pose) vs plan: what the
    # move's tolerance judged ('done'); and |true - measured| collar: the laser-positioning and
    # joint-sensor error. collar_error <= collar_error_measured + measurement_error always.
    collar_error_measured: float | None = None
    measurement_error: float | None = None
    toe_error: float | None = None
    direction_error: float | None = None
    t_position: float = 0.0
    t_collar: float = 0.0
    t_drill: float = 0.0
    t_retract: float = 0.0
    anti_jams: int = 0
    attempts: int = 0
    depth: float = 0.0
    mwd: list[list[float]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (the memory's hole record)."""
        return dict(self.__dict__)


@dataclass
class RoundResult:
    """A finished (or interrupted) round: holes in drilling order, times, events."""

    round_id: str
    plan: DrillPlan
    holes: list[HoleLog]
    state: str  # done | aborted | interrupted
    true_pose: RigPose
    estimated_pose: RigPose
    rig_time: float
    drill_time: float
    pauses: list[dict[str, Any]]
    alarms: list[dict[str, Any]]  # activations in this run: t_s, code, source, priority, value
    wall_time: float
    db: str
    settings: RoundSettings
    skipped_ik: dict[str, str] = field(default_factory=dict)
    mwd: list[Any] = field(default_factory=list)  # jumboctl.plan.mwd.HoleMwd, this run's holes
    mwd_files: dict[str, Any] | None = None  # what write_outputs wrote (jumboctl.plan._report)

    def summary(self, collar_tolerance: float = 0.02) -> dict[str, Any]:
        """JSON-able totals and accuracy."""
        drilled = [h for h in self.holes if h.status == "drilled"]
        ce = np.array([h.collar_error for h in drilled if h.collar_error is not None])
        de = np.array([h.direction_error for h in drilled if h.direction_error is not None])
        cm = np.array([h.collar_error_measured for h in drilled
                       if h.collar_error_measured is not None])  # fmt: skip
        me = np.array([h.measurement_error for h in drilled if h.measurement_error is not None])
        return {
            "round_id": self.round_id,
            "plan_id": self.plan.plan_id,
            "state": self.state,
            "holes_planned": self.plan.n_holes,
            "holes_drilled": len(drilled),
            "holes_skipped": sum(h.status == "skipped" for h in self.holes),
            # this run (a resumed round has the earlier runs' holes in `holes` only)
            "rig_time_s": round(self.rig_time, 3),
            "drilling_time_s": round(self.drill_time, 3),
            # the whole round from the hole records: every phase of every hole plus pauses
            "round_time_s": round(
                sum(h.t_position + h.t_collar + h.t_drill + h.t_retract for h in self.holes)
                + sum(p["duration_s"] for p in self.pauses),
                3,
            ),
            "positioning_s": round(sum(h.t_position for h in self.holes), 3),
            "collaring_s": round(sum(h.t_collar for h in drilled), 3),
            "drilling_s": round(sum(h.t_drill for h in drilled), 3),
            "retract_s": round(sum(h.t_retract for h in drilled), 3),
            "anti_jams": sum(h.anti_jams for h in drilled),
            "collar_error_m": _stats(ce),
            "direction_error_deg": _stats(np.degrees(de)) if len(de) else None,
            "collar_tolerance_m": collar_tolerance,
            "within_tolerance": int((ce <= collar_tolerance).sum()) if len(ce) else 0,
            # the tolerance is the rig's, judged on what it measures; the true collar adds the
            # measurement error (laser positioning + joint sensors), stated here per round
            "collar_error_measured_m": _stats(cm),
            "measurement_error_m": _stats(me),
            "within_tolerance_measured": int((cm <= collar_tolerance + 1e-9).sum()),
            "within_tolerance_plus_measurement": int(
                (ce <= collar_tolerance + (me.max() if len(me) else 0.0) + 1e-9).sum()
            ),
            "pauses": len(self.pauses),
            "alarms": len(self.alarms),
            "true_pose": self.true_pose.__dict__,
            "estimated_pose": self.estimated_pose.__dict__,
            "wall_s": round(self.wall_time, 2),
            "db": self.db,
        }


def _stats(a: np.ndarray) -> dict[str, float] | None:
    if len(a) == 0:
        return None
    return {"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def _rig_config(controller: str, rig: str | None) -> Any:
    from jumboctl._config import load_toml, validate
    from jumboctl.rig import RigConfig, load_rig

    cfg, path = load_rig(rig if rig is not None else "default")
    if all(a.drive.controller == controller for a in cfg.actuators if a.name != "drill_travel"):
        return cfg
    data = load_toml(path)
    for a in data["actuators"]:
        if a.get("name") != "drill_travel":
            a["drive"]["controller"] = controller
    return validate(RigConfig, data, source=path)


def _rig(settings: RoundSettings, db: Path) -> tuple[Any, Any, Any, Any, Any]:
    """The round's own rig: (program, runtime, simulated rig, status memory, bus master)."""
    from jumboctl.rig import AlarmManager, RigProgram, Runtime, SimulatedRig, StatusMemory

    cfg = _rig_config(settings.controller, settings.rig)
    memory = StatusMemory(
        db, rig=cfg.name, config={"command": "round", **settings.to_dict()},
        snapshot_period=max(cfg.timing.snapshot_period, 5.0),
    )  # fmt: skip
    sim = SimulatedRig(cfg, seed=settings.seed)
    pg = RigProgram(cfg, memory=memory, alarms=AlarmManager())
    master: Any = None
    if settings.bus is None:
        rt = Runtime(pg, sim, record=False)
    else:  # the same program and plant, the process image over CANopen nodes
        from jumboctl.bus import open_bus_rig

        pg, rt, master = open_bus_rig(cfg, sim=sim, program=pg, record=False)
    return pg, rt, sim, memory, master


def run_round(
    plan: DrillPlan,
    settings: RoundSettings | None = None,
    db: str | Path = "out/round.db",
    *,
    progress: Progress | None = None,
    max_holes: int | None = None,
    done: dict[str, dict[str, Any]] | None = None,
    order: list[str] | None = None,
) -> RoundResult:
    """Run a round (module docstring) on a rig of its own: a `RoundRunner` (simulated
    operator, instant drilling) driven by `runtime.tick(); runner.on_tick()`. max_holes stops
    after that many holes (an 'interrupted' round, as a killed process leaves it); done/order:
    used by `resume_round`."""
    from jumboctl.plan._runner import RoundRunner

    s = settings or RoundSettings()
    w0 = time.perf_counter()
    db = Path(db)
    if db.parent and not db.parent.exists():
        db.parent.mkdir(parents=True, exist_ok=True)
    rid = s.round_id or f"{plan.plan_id}-{int(time.time())}"
    s = RoundSettings(**{**s.__dict__, "round_id": rid})
    pg, rt, sim, mem, master = _rig(s, db)
    runner = RoundRunner(
        plan, s, program=pg, runtime=rt, sim=sim, memory=mem, operator="simulated",
        drill_in_rig_time=False, done=done, order=order, max_holes=max_holes, progress=progress,
    )  # fmt: skip
    try:
        if not rt.start_up():
            mem.round(rt.t, rid, "aborted", data={"reason": f"rig did not start: {pg.state}"})
            mem.commit()
            raise RuntimeError(f"the rig did not start: {pg.state} ({pg.state_reason})")
        runner.prepare()
        ok, why = runner.start()
        if not ok:
            raise RuntimeError(f"the round did not start: {why}")
        runner.on_tick()  # the first move is issued before the next tick
        while not runner.ended:
            rt.tick()
            runner.on_tick()
        rt.run(0.1)
        mem.commit()
    finally:
        mem.close()
        if master is not None:
            master.close()
            if master.nodes is not None:
                master.nodes.close()
    alarms = alarm_activations(db, mem.run_id)
    return runner.result(alarms=alarms, wall_time=time.perf_counter() - w0)


def alarm_activations(db: str | Path, run: int) -> list[dict[str, Any]]:
    """Every alarm activation of a run (transitions into UNACK) from the status memory."""
    from jumboctl.rig import MemoryReader

    with MemoryReader(db) as r:
        rows = r.query("alarms", run=run)
    return [
        {"t_s": a["t"], "code": a["code"], "source": a["source"], "priority": a["priority"],
         "value": a["value"]}
        for a in rows
        if a["new"] == "UNACK" and a["old"] in ("NORMAL", "RTN_UNACK")
    ]  # fmt: skip


def _log_from(d: dict[str, Any]) -> HoleLog:
    return HoleLog(**d)


def resume_round(db: str | Path, progress: Progress | None = None) -> RoundResult:
    """Resume the last unfinished round of a status memory: holes with a 'hole' record are
    not drilled again; a new run continues with the rest in the original order."""
    from jumboctl.errors import ConfigFormatError
    from jumboctl.rig import MemoryReader

    p = Path(db)
    if not p.is_file():
        raise ConfigFormatError(p, None, "no such status memory")
    with MemoryReader(p) as r:
        rows = r.query("rounds")
    if not rows:
        raise ConfigFormatError(p, None, "no drilling round in this status memory")
    rid = rows[-1]["round_id"]
    mine = [row for row in rows if row["round_id"] == rid]
    if any(row["phase"] in ("done", "aborted") for row in mine):
        raise ConfigFormatError(p, None, f"round {rid} is already finished")
    start = next((row for row in mine if row["phase"] == "start"), None)
    data = None if start is None else start.get("data")
    if not (isinstance(data, dict) and isinstance(data.get("plan"), dict)
            and isinstance(data.get("settings"), dict) and isinstance(data.get("order"), list)):
        why = f"round {rid} has no readable start record (plan, settings, order)"
        raise ConfigFormatError(p, None, why + ": not a round this jumboctl wrote")
    plan = plan_from_dict(data["plan"], p)
    try:
        settings = RoundSettings.from_dict(data["settings"])
    except (TypeError, KeyError, ValueError) as exc:
        raise ConfigFormatError(p, None, f"round {rid}: bad settings record ({exc})") from None
    # faults and e-stop belong to the interrupted run's clock: not replayed
    settings = RoundSettings(**{**settings.__dict__, "faults": (), "estop_at": None})
    done = {row["hole"]: row["data"] for row in mine if row["phase"] == "hole"}
    return run_round(plan, settings, p, progress=progress, done=done,
                     order=list(start["data"]["order"]))  # fmt: skip
