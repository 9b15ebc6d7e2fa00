"""The rig control program (seed Figure 6(b)): supervision task, commands, coordinated moves.

`RigProgram` is the PLC program. It owns the fast motion task's arrays (jumboctl.rig._motion:
one joint controller per actuator) and runs the supervision task itself (`supervise`, every
supervision period): the supervisor state machine, the pump controller (jumboctl.rig._pump),
the redundant-sensor checks, coordinated moves, the alarm device (jumboctl.rig._alarms) and the
operating-status memory (jumboctl.rig._memory). It sees only the process image
(jumboctl.rig._image); it never imports the simulator. `jumboctl.rig.Runtime` schedules it.
The numbers of a supervision tick (measured joints, the encoders' cross-checks, the pump's
signals and flow demand, the joints' alarm conditions) are computed by two compiled calls,
`supervision_scan` and `joint_status` (readable references `*_ref`, held equal by a test); the
decisions, commands, alarms and records stay in Python.

Supervisor states (the rig as a whole):

===========  ===================================================  ===========
from         event                                                to
===========  ===================================================  ===========
(start)      program starts                                       SAFE_STOP
SAFE_STOP    reset command, e-stop released                       READY
READY        pump running and enable held                         ACTIVE
ACTIVE       pump leaves RUNNING, or enable released              READY
any          e-stop, watchdog, oil-temperature trip               SAFE_STOP
===========  ===================================================  ===========

In SAFE_STOP and READY every joint is OFF (valves neutral); entering ACTIVE puts them in HOLD
(or MANUAL in manual operation), bumpless: each reference starts at its measured position.
"No restart without an explicit reset": nothing leaves SAFE_STOP by itself, and a joint in
FAULT stays there until a reset.

Safety reactions (ISO 13849 / ISO 18758-2 practice in software; each is an alarm and a memory
record): e-stop -> all valves neutral in the same fast cycle (the fast task reads the input),
pump tripped and the supply unloaded, SAFE_STOP; sensor fault or following error -> that joint
FAULT (valve neutral), a move in progress is aborted and the other joints HOLD; watchdog
(supervision tick missed its deadline) -> all valves neutral (fast task), SAFE_STOP.

Coordinated moves (`move_joints`, `move_to_hole`): targets in joint space are mapped to actuator
coordinates (jumboctl.boom.joints_to_actuators) and piston positions x = s - s0. Each actuator
gets a three-phase profile (seed §2.2). 'sync': the profiles of all actuators end together,
by motion.sync_path: 'time_scaled', each its own profile with v -> k v, a -> k^2 a, v_creep ->
k v_creep (distances kept), which runs in T/k exactly, so k_i = T_i / T_max; 'straight', one
normalised profile scaled by each actuator's distance, a straight line in actuator space (the
fully synchronised point-to-point move of robot controllers; `_phase_profiles`).
'sequenced': phases retract (feed extension in, drill back), boom (rear arm and extension),
wrist (rotation, tilt, swing), feed (feed extension out), each phase synchronised within
itself, the next one started when the last is in position (jumbo_domain.md §4.4, §5: keep the
feed clear of the face). A move is done when every actuator
has been within its tolerance for settle_time AND the collar point and the feed direction from
forward kinematics of the MEASURED joints are within the collar and direction tolerances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numba import njit
from numpy.typing import NDArray

from jumboctl import sensors as _s
from jumboctl._numba import ArgTable, take1, take2, view
from jumboctl.boom import JOINT_NAMES, UnreachableError, actuators_to_joints_nb, fk, ik
from jumboctl.boom import joints_to_actuators as _j2a
from jumboctl.boom._loads import GRAVITY, actuator_loads_nb
from jumboctl.control import FuzzyPIDParams, PIDParams, ThreePhaseProfile
from jumboctl.control._fuzzy_pid import fuzzy_pid_param_size
from jumboctl.control.profile import PR_T0, profile_param_size
from jumboctl.errors import ParameterError
from jumboctl.fuzzy._lookup import to_lookup_table
from jumboctl.fuzzy.paper import paper_fuzzy_pid
from jumboctl.hydraulics import load_pump, steady_motion
from jumboctl.rig import _motion as mo
from jumboctl.rig._alarms import AlarmManager
from jumboctl.rig._config import DRILL_TRAVEL, RigConfig
from jumboctl.rig._image import InputImage, OutputImage, build_iomap
from jumboctl.rig._layout import RigLayout, rig_layout
from jumboctl.rig._memory import StatusMemory
from jumboctl.rig._pump import PumpController, PumpReadings

RigState = Literal["safe_stop", "ready", "active"]
Operation = Literal["auto", "manual"]
MoveMode = Literal["sync", "sequenced"]

_PHASES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("retract", ("feed_extension", DRILL_TRAVEL)),
    ("boom", ("rear_left", "rear_right", "extension")),
    ("wrist", ("rotation_motor", "tilt", "swing")),
    ("feed", ("feed_extension",)),
)
_LUT_POINTS = 61


#: the gain schedule (Drive.mass_ref) is evaluated every that many supervision ticks
SCHED_EVERY = 10


@njit(cache=True)
def gain_factors_nb(
    q: NDArray[np.float64], travel: float, geo: NDArray[np.float64],
    body_frame: NDArray[np.int64], body_mass: NDArray[np.float64],
    body_com: NDArray[np.float64], drill: NDArray[np.float64], cyl: NDArray[np.float64],
    sched: NDArray[np.int64], mass_ref: NDArray[np.float64], out: NDArray[np.float64],
) -> None:  # fmt: skip
    """Gain scheduling (Drive.mass_ref), compiled: out[k] = min(1, mass_ref / m_eff) of
    actuator sched[k] at joints q, m_eff the mass it moves with the others held
    (jumboctl.boom._loads.actuator_loads_nb, point masses)."""
    _f, m_eff = actuator_loads_nb(q, geo, body_frame, body_mass, body_com, drill, travel,
                                  GRAVITY, cyl)  # fmt: skip
    for k in range(sched.size):
        m = m_eff[sched[k]]
        out[k] = min(1.0, mass_ref[sched[k]] / m) if m > 0.0 else 1.0


#: fine positioning: a move whose joints are all in their tolerances while the collar or the
#: direction is not holds its joints to this share of their tolerances until it is done
FINE_TOL = 0.5


@dataclass(frozen=True)
class Ack:
    """A command's acknowledgement: accepted or not, why, and the move id if one started."""

    command: str
    accepted: bool
    reason: str = ""
    move_id: int | None = None


@dataclass
class Move:
    """A coordinated move in progress or finished (SI: rad|m, s)."""

    move_id: int
    mode: MoveMode
    q_target: NDArray[np.float64]
    travel_target: float
    x_target: NDArray[np.float64]
    t_start: float
    phases: list[tuple[str, list[int]]]
    phase: int = 0
    t_phase: float = 0.0
    planned: float = 0.0
    deadline: float = math.inf
    state: str = "running"  # running | done | aborted
    reason: str = ""
    t_end: float | None = None
    collar_error: float | None = None
    direction_error: float | None = None
    peak_error: dict[str, float] = field(default_factory=dict)
    collar_target: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    direction_target: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    fine: bool = False  #: fine positioning: the joints' tolerances tightened (_progress_move)

    def summary(self) -> dict[str, Any]:
        """JSON-able record of the move (SI)."""
        return {
            "move_id": self.move_id,
            "mode": self.mode,
            "state": self.state,
            "reason": self.reason,
            "t_start_s": self.t_start,
            "t_end_s": self.t_end,
            "duration_s": None if self.t_end is None else self.t_end - self.t_start,
            "planned_s": self.planned,
            "q_target": self.q_target.tolist(),
            "travel_target_m": self.travel_target,
            "collar_error_m": self.collar_error,
            "direction_error_rad": self.direction_error,
            "peak_following_error": self.peak_error,
        }


class RigProgram:
    """The rig control program (module docstring). Commands return an `Ack`.

    cfg: the rig data set; memory: the operating-status memory (None: not recorded); alarms:
    the alarm device (default: the standard catalogue).
    """

    def __init__(
        self,
        cfg: RigConfig,
        *,
        memory: StatusMemory | None = None,
        alarms: AlarmManager | None = None,
    ) -> None:
        self.cfg = cfg
        self.layout: RigLayout = rig_layout(cfg)
        self.iomap = build_iomap(cfg)
        self.memory = memory
        self.alarms = alarms if alarms is not None else AlarmManager()
        lay = self.layout
        n = lay.n
        self.names = lay.names
        self.dt = cfg.timing.fast_period
        self.ts = cfg.timing.supervision_period
        self.steps_per_tick = round(self.ts / self.dt)
        # ---- fast-task arrays ----
        fis = paper_fuzzy_pid()
        self.lut = to_lookup_table(fis, _LUT_POINTS)
        self.lut_packed = self.lut.packed
        self.mp = np.zeros((n, mo.N_MP))
        self.cs = np.zeros((n, mo.N_CS))
        self.pr = np.zeros((n, profile_param_size))
        self.fz = np.zeros((n, fuzzy_pid_param_size))
        self.gs = np.zeros(mo.N_GS)
        self.gains = np.zeros(3)
        sens = []
        self.x_min = np.zeros(n)
        self.x_max = np.zeros(n)
        for i, a in enumerate(cfg.actuators):
            d = a.drive
            sensor = _s.load_sensor(a.position_sensor)
            if sensor.range_max < lay.stroke[i] or sensor.range_min > 0.0:
                raise ParameterError(
                    f"actuators.{a.name}.position_sensor.range_max", sensor.range_max,
                    f">= the stroke {lay.stroke[i]:.4f} (and range_min <= 0)",
                )  # fmt: skip
            sens.append(sensor.pack())
            x_lo = (lay.s_min[i] - lay.s0[i]) / lay.ratio[i] + d.soft_margin
            x_hi = (lay.s_max[i] - lay.s0[i]) / lay.ratio[i] - d.soft_margin
            self.x_min[i], self.x_max[i] = x_lo, x_hi
            pid = PIDParams(
                ts=self.dt, kp=d.kp, ki=d.ki, kd=d.kd, tf=d.tf, u_min=-d.u_max, u_max=d.u_max,
                anti_windup="clamping",
            )  # fmt: skip
            fzp = FuzzyPIDParams(
                pid=pid, signal_scale=d.signal_scale,
                kp_max=d.kp_max if d.kp_max is not None else 1.5 * d.kp,
                k1=d.k1 if d.k1 is not None else d.kp / 6.0,
                k2=d.k2 if d.k2 is not None else d.ki / 6.0,
                k3=d.k3 if d.k3 is not None else d.kd / 6.0,
                ec_filter_tau=d.ec_filter_tau,
                kp_rate_max=d.gain_rate * d.kp,
                ki_rate_max=d.gain_rate * d.ki if d.ki > 0 else math.inf,
                kd_rate_max=d.gain_rate * d.kd if d.kd > 0 else math.inf,
                use_lookup_table=True, lut_points=_LUT_POINTS,
            )  # fmt: skip
            self.fz[i] = fzp.pack(fis)
            jp = lay.params[i]
            db = d.deadband
            if db is None:  # overlap plus half the play: the command at which the edge opens
                db = (jp.valve.overlap_pa + 0.5 * jp.valve.hysteresis) / jp.amplifier.gain
            kff = d.kff
            if kff is None:
                v_full = abs(steady_motion(jp, 1.0).v)
                kff = (d.u_max - db) / v_full
            p = self.mp[i]
            p[mo.MP_X_MIN], p[mo.MP_X_MAX] = x_lo, x_hi
            p[mo.MP_U_MAX] = d.u_max
            p[mo.MP_DB] = db
            p[mo.MP_EPS] = min(0.1 * db, 0.5 * d.kp * d.tolerance)
            p[mo.MP_KFF] = kff
            p[mo.MP_JOG] = d.jog_speed
            p[mo.MP_FERR] = d.following_error
            p[mo.MP_FERR_T] = d.following_time
            p[mo.MP_SAT_T] = d.saturation_time
            p[mo.MP_STUCK_T] = d.stuck_time
            p[mo.MP_STUCK_DX] = d.stuck_motion
            p[mo.MP_STUCK_U] = d.stuck_opening
            p[mo.MP_RATE] = d.rate_limit
            p[mo.MP_TOL] = d.tolerance
            p[mo.MP_CTRL] = mo.CTRL_FUZZY if d.controller == "fuzzy" else mo.CTRL_PID
            p[mo.MP_KP0], p[mo.MP_KI0], p[mo.MP_KD0] = d.kp, d.ki, d.kd
            p[mo.MP_AMAX] = d.a_max
            p[mo.MP_HARD_MIN] = x_lo - d.soft_margin - 2.0 * d.tolerance
            p[mo.MP_HARD_MAX] = x_hi + d.soft_margin + 2.0 * d.tolerance
        self.sp = np.stack(sens)
        self._pos_scale = [_Scaling(p) for p in sens]
        self._tol = self.mp[:, mo.MP_TOL].copy()  # the joints' tolerances (fine positioning)
        # gain scheduling (Drive.mass_ref): the boom actuators with a reference mass
        mref = [a.drive.mass_ref for a in cfg.actuators[: lay.n_boom]]
        self._sched = np.array([i for i, v in enumerate(mref) if v is not None], dtype=np.int64)
        self._mass_ref = np.array([v or 0.0 for v in mref])
        if self._sched.size:
            bp = lay.boom.params
            self._loads_args = (bp.geo, bp.body_frame, bp.body_mass, bp.body_com, bp.drill)
        m = self.iomap
        self.pos_idx = m.indices("ai", [f"pos.{a}" for a in self.names])
        self.valve_idx = m.indices("ao", [f"valve.{a}" for a in self.names])
        self.lever_idx = m.indices("ai", [f"lever.{a}" for a in self.names])
        # redundant encoders: (joint index, packed sensor, ai index, actuators it guards)
        self.encoders: list[tuple[int, NDArray[np.float64], int, list[int], Any]] = []
        for e in cfg.encoders:
            j = JOINT_NAMES.index(e.joint) if e.joint in JOINT_NAMES else -1
            if j < 0:
                raise ParameterError("encoders.joint", e.joint, " | ".join(JOINT_NAMES))
            guards = [lay.index(a) for a in _JOINT_ACTUATORS[e.joint]]
            ch = m.index("ai", f"enc.{e.joint}")
            self.encoders.append((j, _Scaling(_s.load_sensor(e.sensor).pack()), ch, guards, e))
        self._disagree_t = np.zeros(len(self.encoders))
        # pump signals
        pc = cfg.pump
        self.p_sensor = _s.load_sensor(pc.pressure_sensor).pack()
        self.t_sensor = _s.load_sensor(pc.temperature_sensor).pack()
        self.p_scale = _Scaling(self.p_sensor)
        self.t_scale = _Scaling(self.t_sensor)
        pump_set = load_pump(pc.set)
        self.pump = PumpController(pc.control, pump_set, list(lay.params))
        mot = pump_set.motor
        q_max = (
            pump_set.pump.displacement * pump_set.inverter.f_max / mot.pole_pairs * (1 - mot.slip)
        )
        #: flow available to a coordinated move (m^3/s): a share of the pump's maximum flow
        self.q_budget = cfg.motion.flow_share * q_max
        # chamber pressure transmitters (status only: what an HMI shows)
        self._chambers = [
            (
                m.index("ai", f"pa.{a.name}"), m.index("ai", f"pb.{a.name}"),
                _Scaling(_s.load_sensor(a.pressure_sensor).pack()),
            )
            for a in cfg.actuators
        ]  # fmt: skip
        self._ai = np.zeros(len(m.ai))  # the inputs as last read by the supervision task
        self._ai_p = m.index("ai", "pump.pressure")
        self._ai_t = m.index("ai", "pump.temperature")
        self._ai_level = m.index("ai", "pump.oil_level")
        self._ai_freq = m.index("ai", "pump.frequency")
        self._di = {k: m.index("di", k) for k in m.di}
        self._do = {k: m.index("do", k) for k in m.do}
        self._ao_freq = m.index("ao", "pump.frequency_set")
        # the supervision scan's tables (supervision_scan): encoders, then the pump's signals
        self._enc_i = np.array(
            [[j, ch] for j, _sc, ch, _g, _e in self.encoders], dtype=np.int64
        ).reshape(len(self.encoders), 2)
        self._enc_f = np.array(
            [[*sc.packed, e.disagreement, e.disagree_time] for _j, sc, _ch, _g, e in self.encoders]
        ).reshape(len(self.encoders), N_SCALE + 2)
        self._sig_i = np.array(
            [
                self._ai_p, self._ai_t, self._ai_level, self._ai_freq, self._di["pump.running"],
                self._di["pump.fault"], self._di["estop_ok"], self._di["enable"],
            ],
            dtype=np.int64,
        )  # fmt: skip
        self._sig_f = np.stack([self.p_scale.packed, self.t_scale.packed])
        self._scan = np.zeros(SC_ENC + 2 * len(self.encoders))
        self._scan_tab: ArgTable | None = None
        self._jstat = np.zeros((n, 6))
        self._jstat_tab: ArgTable | None = None
        # ---- supervisor state ----
        self.t = 0.0
        self.state: RigState = "safe_stop"
        self.state_reason = "power on"
        self.operation: Operation = "auto"
        self.move: Move | None = None
        self.moves: list[Move] = []
        self._move_seq = 0
        self._q_guess = np.asarray(cfg.motion.q_park, dtype=float).copy()
        self.q_meas = self._q_guess.copy()
        self.travel_meas = 0.0
        self.readings = PumpReadings(0.0, 0.0, 0.0, 0.0, False, False, True, True)
        self._modes_prev = np.full(n, -1.0)  # joint modes of the last tick (-1: none yet)
        self._jcond = np.zeros(n)  # joint alarm conditions of the last tick (joint_status codes)
        self._have_all = False
        self._estop_in = True  # the e-stop as last read; pressed until the first input image
        self._t_snap = -math.inf
        self._i_travel = self.names.index(DRILL_TRAVEL) if DRILL_TRAVEL in self.names else -1
        self._start_failed = False
        self._ticks = 0
        self._jog_deadline = np.full(n, -math.inf)
        #: who the next commands come from, in their memory records (an HMI sets its user)
        self.command_source = "operator"
        self.gs[mo.GS_DEADLINE] = math.inf
        self.gs[mo.GS_DUE] = math.inf
        #: the drilling functions (jumboctl.rig._drilling; None without a drill travel)
        self.drill: Any = None
        if self._i_travel >= 0:
            from jumboctl.rig._drilling import DrillController

            self.drill = DrillController(self)
        # the handles of the conditions reported every tick (supervise skips the call of an
        # unchanged condition with nothing pending, as AlarmManager.update would return)
        al = self.alarms
        self._h_disagree = [al.instance("SENSOR_DISAGREE", e[4].joint) for e in self.encoders]
        self._h_rig = [al.instance(c, "rig") for c in ("ESTOP", "WATCHDOG")]
        self._h_pump = [al.instance(c, "pump") for c in ("PUMP_START_FAILED", "PUMP_PRESSURE_LOW",
                                                          "OIL_LEVEL_LOW", "INVERTER_FAULT")]
        self._h_limits = [al.instance(c, "pump") for c in ("PUMP_PRESSURE_HIGH", "OIL_TEMP_HIGH",
                                                            "OIL_TEMP_TRIP")]  # fmt: skip
        # output positions and the watchdog span as plain numbers (the config is frozen)
        self._do_run, self._do_unload, self._do_horn, self._do_lamp = (
            self._do[k] for k in ("pump.run", "pump.unload", "alarm.horn", "alarm.lamp")
        )
        self._wd_span = cfg.timing.watchdog_factor * self.ts
        self._log("event", "program", "program started", {"rig": cfg.name, "actuators": n})

    # ---- the fast task's arguments ---------------------------------------------------------
    def fast_args(self) -> tuple[Any, ...]:
        """Arguments of `motion_cycle` after (t, dt, ai, di, ao, do), in order."""
        return (
            self.mp, self.sp, self.cs, self.pr, self.fz, self.lut_packed, self.gs,
            self.pos_idx, self.valve_idx, self.lever_idx, self.gains,
        )  # fmt: skip

    # ---- memory helpers ----------------------------------------------------------------------
    def _log(self, kind: str, source: str, text: str, data: dict[str, Any] | None = None) -> None:
        if self.memory is not None:
            self.memory.event(self.t, kind, source, text, data)

    def _set_state(self, new: RigState, reason: str) -> None:
        if new == self.state:
            return
        if self.memory is not None:
            self.memory.mode(self.t, "rig", self.state, new, reason)
        self.state = new
        self.state_reason = reason

    def _set_joint_mode(self, i: int, mode: int) -> None:
        """Bumpless mode change of joint i (the reference starts at the measured position)."""
        c = self.cs[i]
        old = int(c[mo.CS_MODE])
        if old == mode:
            return
        if mode in (mo.MODE_HOLD, mo.MODE_MANUAL) and old in (mo.MODE_OFF, mo.MODE_FAULT):
            mo.reset_controller(c)
        if old == mo.MODE_FAULT:  # after a reset the sensor is read afresh (no rate history)
            c[mo.CS_HAVE_Y] = 0.0
            c[mo.CS_REJ] = 0.0
        if mode == mo.MODE_HOLD:
            c[mo.CS_PROF_ON] = 0.0
            c[mo.CS_TARGET] = c[mo.CS_R]
            c[mo.CS_V] = 0.0
        if mode == mo.MODE_MANUAL:
            c[mo.CS_PROF_ON] = 0.0
        else:
            c[mo.CS_JOG] = 0.0  # a remote jog ends with manual mode
        if mode == mo.MODE_OFF:
            c[mo.CS_PROF_ON] = 0.0
            c[mo.CS_FAULT] = 0.0
        c[mo.CS_MODE] = float(mode)

    # ---- commands (the program's command interface) -----------------------------------------
    def reset(self) -> Ack:
        """Reset after a safety stop or a fault: needs the e-stop released.

        A joint in FAULT leaves it (OFF, then HOLD or MANUAL if the rig is active) when its
        signals are plausible again: its position signal and the signals of the encoders
        that guard it outside the NAMUR NE 43 failure band (not NaN). A joint whose signal is
        still implausible stays in FAULT; the acknowledgement names it."""
        if self._estop_in:
            return self._ack("reset", False, "e-stop still pressed")
        self.gs[mo.GS_ESTOP] = 0.0
        self.gs[mo.GS_WATCHDOG] = 0.0
        self.gs[mo.GS_LATE] = 0.0
        self.gs[mo.GS_DEADLINE] = self.t + self._wd_span
        self.gs[mo.GS_DUE] = self.t + self.ts
        still: list[str] = []
        for i in range(self.layout.n):
            if int(self.cs[i, mo.CS_MODE]) == mo.MODE_FAULT:
                if self._signals_plausible(i):
                    self._set_joint_mode(i, mo.MODE_OFF)
                    # the joint's fault conditions are clear now: the latched alarms can be
                    # reset by this same reset (not only by a second one after the next tick)
                    name = self.names[i]
                    self.alarms.update(self.t, "SENSOR_FAULT", name, False)
                    self.alarms.update(self.t, "FOLLOWING_ERROR", name, False)
                    self._jcond[i] = float(int(self._jcond[i]) & ~(JC_SENSOR | JC_FOLLOWING))
                else:
                    still.append(self.names[i])
        for _j, _sc, _ch, guards, e in self.encoders:
            if all(int(self.cs[i, mo.CS_MODE]) != mo.MODE_FAULT for i in guards):
                self.alarms.update(self.t, "SENSOR_DISAGREE", e.joint, False)
        self._disagree_t[:] = 0.0
        self.pump.reset()
        self.alarms.reset(self.t)
        self.alarms.reset_first_out()
        if self.state == "safe_stop":
            self._set_state("ready", "reset")
        elif self.state == "active":
            self._apply_operation()  # the joints reset out of FAULT take up HOLD (or MANUAL)
        why = f"still in fault (signal implausible): {', '.join(still)}" if still else ""
        return self._ack("reset", True, why)

    def _signals_plausible(self, i: int) -> bool:
        """Joint i's position signal and its guarding encoders' signals are outside the
        failure band now (the input image as last read)."""
        ai = self._ai
        if self._pos_scale[i].is_fault(float(ai[self.pos_idx[i]])):
            return False
        return not any(
            i in guards and sc.is_fault(float(ai[ch])) for _j, sc, ch, guards, _e in self.encoders
        )

    def acknowledge(self, code: str | None = None, source: str | None = None) -> Ack:
        """Acknowledge one alarm (code, source) or all (None)."""
        k = self.alarms.acknowledge(self.t, code, source)
        return self._ack("acknowledge", True, f"{k} alarm(s) acknowledged")

    def pump_start(self) -> Ack:
        """Start the pump station (checks, ramp, pressure within the time limit)."""
        if self.state == "safe_stop":
            return self._ack("pump_start", False, "rig in safe stop; reset first")
        why = self.pump.start()
        return self._ack("pump_start", why is None, why or "")

    def pump_stop(self) -> Ack:
        """Stop the pump station (the supply is unloaded)."""
        self.pump.stop()
        return self._ack("pump_stop", True)

    def set_operation(self, op: str) -> Ack:
        """Operator mode: 'auto' (moves) or 'manual' (levers jog the joints)."""
        if op not in ("auto", "manual"):
            return self._ack("set_operation", False, f"unknown mode {op!r}; allowed: auto, manual")
        if self.move is not None and op == "manual":
            self._abort_move("operator selected manual")
        old = self.operation
        self.operation = op  # type: ignore[assignment]
        if self.memory is not None and old != op:
            self.memory.mode(self.t, "operation", old, op, "operator")
        if self.state == "active":
            self._apply_operation()
        return self._ack("set_operation", True)

    def stop(self) -> Ack:
        """Stop the move in progress; every joint holds where it is."""
        if self.move is not None:
            self._abort_move("stop command")
        return self._ack("stop", True)

    def jog(self, actuator: str, lever: float, hold: float = 0.5) -> Ack:
        """Remote jog (a remote panel's lever, -1..1 of the joint's jog speed) for ``hold`` s of
        rig time unless refreshed: a dead-man, the jog stops by itself when the refreshes stop.
        Needs manual operation, an active rig and the joint out of fault; the cab lever, when
        moved, has priority (jumboctl.rig._motion). A refresh with the same lever is not logged."""
        if actuator not in self.names:
            return self._ack("jog", False, f"unknown actuator {actuator!r}")
        lv = float(lever)
        if not (math.isfinite(lv) and -1.0 <= lv <= 1.0):
            return self._ack("jog", False, f"lever {lever!r} outside -1..1")
        hd = float(hold)
        if not (math.isfinite(hd) and 0.0 < hd <= 60.0):
            return self._ack("jog", False, f"hold {hold!r} s outside (0, 60]")
        if self.state != "active":
            return self._ack("jog", False, f"rig not active ({self.state}: {self.state_reason})")
        if self.operation != "manual":
            return self._ack("jog", False, "operator mode is auto; select manual")
        i = self.names.index(actuator)
        mode = int(self.cs[i, mo.CS_MODE])
        if mode != mo.MODE_MANUAL:
            return self._ack("jog", False, f"{actuator} is in mode {mo.MODE_NAMES[mode]}")
        same = self.cs[i, mo.CS_JOG] == lv
        self.cs[i, mo.CS_JOG] = lv
        self._jog_deadline[i] = self.t + hd if lv != 0.0 else -math.inf
        return self._ack("jog", True, f"{actuator} at {lv:+.2f}", log=not same)

    def jog_stop(self, actuator: str | None = None) -> Ack:
        """End the remote jog of one actuator (None: all); the joint holds where it is."""
        if actuator is not None and actuator not in self.names:
            return self._ack("jog_stop", False, f"unknown actuator {actuator!r}")
        idx = range(self.layout.n) if actuator is None else [self.names.index(actuator)]
        was = any(self.cs[i, mo.CS_JOG] != 0.0 for i in idx)
        for i in idx:
            self.cs[i, mo.CS_JOG] = 0.0
            self._jog_deadline[i] = -math.inf
        return self._ack("jog_stop", True, log=was)

    def jogging(self) -> dict[str, float]:
        """The remote jogs in force: actuator -> lever."""
        return {
            n: float(self.cs[i, mo.CS_JOG])
            for i, n in enumerate(self.names)
            if self.cs[i, mo.CS_JOG] != 0.0
        }

    def request_safe_stop(self, reason: str) -> Ack:
        """Safe stop requested by a safety function outside the program (the field-bus
        master's loss of a safety-relevant node): every joint off, pump tripped, SAFE_STOP
        until `reset`."""
        if self.state != "safe_stop":
            self._safe_stop(reason)
        return self._ack("safe_stop", True, reason)

    # ---- drilling (jumboctl.rig._drilling) ------------------------------------------------
    def drill_start(self, length: float, diameter: float = 0.045, hole: str = "hole") -> Ack:
        """Drill a hole of ``length`` m (bit ``diameter`` m) along the feed from where the
        drill is: collaring, drilling, end of hole, retract (jumboctl.rig._drilling)."""
        if self.drill is None:
            return self._ack("drill_start", False, "this rig has no drill travel")
        ok, why = self.drill.start(float(length), float(diameter), str(hole))
        return self._ack("drill_start", ok, why)

    def drill_retract(self) -> Ack:
        """Pull the drill back to its park travel (after a stop, or to end a hole early)."""
        if self.drill is None:
            return self._ack("drill_retract", False, "this rig has no drill travel")
        ok, why = self.drill.retract()
        return self._ack("drill_retract", ok, why)

    def drill_stop(self) -> Ack:
        """Stop drilling at once: percussion, rotation, flushing and feed off, drill held."""
        if self.drill is not None:
            self.drill.stop()
        return self._ack("drill_stop", True)

    def drill_status(self) -> dict[str, float]:
        """The drilling state as the rig's sensors read it: the MWD sample (t_s, depth_m,
        penetration_rate_m_s, feed/percussion/rotation/flushing pressures (Pa), flushing_flow_m3_s,
        rotation_speed_rad_s, feed_force_N, phase: jumboctl.rig._drilling PH_*)."""
        if self.drill is None:
            return {}
        return self.drill.status()

    def move_joints(
        self,
        q: NDArray[np.float64] | list[float],
        *,
        mode: str = "sync",
        travel: float | None = None,
    ) -> Ack:
        """Move the boom to joints q (rad|m, 7) and the drill to travel (m; None: keep)."""
        if mode not in ("sync", "sequenced"):
            return self._ack("move", False, f"unknown move mode {mode!r}; allowed: sync, sequenced")
        if self.state != "active":
            return self._ack("move", False, f"rig not active ({self.state}: {self.state_reason})")
        if self.operation != "auto":
            return self._ack("move", False, "operator mode is manual; select auto")
        qa = np.asarray(q, dtype=float).reshape(-1)
        if qa.shape != (7,) or not np.all(np.isfinite(qa)):
            return self._ack("move", False, "target needs 7 finite joint values")
        lim = self.layout.boom.params
        lo, hi = lim.lo, lim.hi
        bad = [JOINT_NAMES[j] for j in range(7) if not lo[j] - 1e-12 <= qa[j] <= hi[j] + 1e-12]
        if bad:
            return self._ack("move", False, f"target outside the joint limits: {', '.join(bad)}")
        if self.drill is not None and self.drill.active:
            return self._ack("move", False, "drilling in progress; stop or retract first")
        faulted = [
            self.names[i] for i in range(self.layout.n) if self.cs[i, mo.CS_MODE] == mo.MODE_FAULT
        ]
        if faulted:
            return self._ack("move", False, f"joint(s) in fault: {', '.join(faulted)}; reset")
        s = _j2a(self.layout.boom, qa)
        x = np.zeros(self.layout.n)
        lay = self.layout
        for i, name in enumerate(self.names):
            if name == DRILL_TRAVEL:
                if travel is None:
                    x[i] = self.cs[i, mo.CS_R]
                else:
                    x[i] = (float(travel) - lay.s0[i]) / lay.ratio[i]
            else:
                x[i] = (s[i] - lay.s0[i]) / lay.ratio[i]
        # inside the joint limits (checked above) but within soft_margin of them: the
        # software limit is the target (the drill travel is checked here against its own)
        x_c = np.clip(x, self.x_min, self.x_max)
        margin = np.array([a.drive.soft_margin for a in self.cfg.actuators]) + 1e-9
        if np.any(np.abs(x_c - x) > margin):
            worst = int(np.argmax(np.abs(x_c - x) - margin))
            return self._ack(
                "move", False, f"{self.names[worst]} target outside its software limits"
            )
        x = x_c
        if self.move is not None:
            self._abort_move("superseded by a new move")
        self._move_seq += 1
        pose = fk(self.layout.boom, qa)
        phases: list[tuple[str, list[int]]]
        if mode == "sync":
            phases = [("all", list(range(self.layout.n)))]
        else:
            phases = []
            for pname, acts in _PHASES:
                idx = [self.names.index(a) for a in acts if a in self.names]
                if idx:
                    phases.append((pname, idx))
        mv = Move(
            move_id=self._move_seq, mode=mode, q_target=qa,  # type: ignore[arg-type]
            travel_target=self._travel_of(x),
            x_target=x, t_start=self.t, phases=phases,
            collar_target=pose.collar, direction_target=pose.direction,
        )  # fmt: skip
        self._restore_tolerances()
        self.move = mv
        self.moves.append(mv)
        self.alarms.update(self.t, "POSITION_TIMEOUT", "rig", False)
        planned = self._start_phase(mv)
        if mode == "sequenced":
            planned = self._plan_total(mv)
        mv.planned = planned
        # the settling margin grows as the scheduled gains at the target shrink (settling
        # time ~ 1 / loop gain)
        g = float(self._gains_at(qa, self.travel_meas).min()) if self._sched.size else 1.0
        mv.deadline = (
            self.t + self.cfg.motion.timeout_factor * planned + self.cfg.motion.timeout_margin / g
        )
        if self.memory is not None:
            self.memory.move(self.t, mv.move_id, "start", target=mv.summary(), result=None)
        return self._ack("move", True, f"planned {planned:.2f} s", mv.move_id)

    def _travel_of(self, x: NDArray[np.float64]) -> float:
        if DRILL_TRAVEL not in self.names:
            return 0.0
        i = self.names.index(DRILL_TRAVEL)
        return float(self.layout.s0[i] + self.layout.ratio[i] * x[i])

    def move_to_hole(
        self,
        collar: NDArray[np.float64] | list[float],
        direction: NDArray[np.float64] | list[float],
        *,
        mode: str = "sequenced",
        feed_extension: float | None = None,
        travel: float | None = None,
    ) -> Ack:
        """IK to a collar point (m) and feed direction in the boom base frame, then move."""
        try:
            res = ik(
                self.layout.boom, np.asarray(collar, float), np.asarray(direction, float),
                q0=self.q_meas, feed_extension=feed_extension,
            )  # fmt: skip
        except UnreachableError as exc:
            return self._ack("move_to_hole", False, str(exc))
        except ParameterError as exc:
            return self._ack("move_to_hole", False, str(exc))
        ack = self.move_joints(res.q, mode=mode, travel=travel)
        return Ack("move_to_hole", ack.accepted, ack.reason, ack.move_id)

    def _ack(
        self, command: str, ok: bool, reason: str = "", move_id: int | None = None,
        *, log: bool = True,
    ) -> Ack:  # fmt: skip
        if log:
            self._log(
                "command", self.command_source, f"{command}: {'accepted' if ok else 'refused'}"
                + (f" ({reason})" if reason else ""), {"accepted": ok, "reason": reason},
            )  # fmt: skip
        return Ack(command, ok, reason, move_id)

    # ---- moves ---------------------------------------------------------------------------------
    def _profile(self, i: int, distance: float, k: float, x0: float = 0.0) -> ThreePhaseProfile:
        d = self.cfg.actuators[i].drive
        v = d.v_max * k
        return ThreePhaseProfile(
            distance=distance, v_max=v, a_max=d.a_max * k * k, v_creep=d.v_creep * v,
            creep_distance=min(d.creep_distance, abs(distance)),
            tolerance=min(0.5 * d.tolerance, 0.5 * min(d.creep_distance, abs(distance))),
            x0=x0, t0=self.t,
        )  # fmt: skip

    def _phase_profiles(
        self, idx: list[int], x_from: NDArray[np.float64], x: NDArray[np.float64]
    ) -> tuple[float, dict[int, ThreePhaseProfile], float]:
        """A synchronised phase from x_from to x: its common duration T (s), the actuators'
        profiles (starting now at x_from) and their planned peak flow (m^3/s).

        'time_scaled': actuator i's own profile (v_max, a_max, creep) runs in T_i; with
        v -> k v, a -> k^2 a, v_creep -> k v_creep it runs in T_i / k, so k_i = T_i / T ends
        all at T, the slowest actuator's time, stretched so that the peak flows fit the pump's
        flow budget: sum_i A_i v_max,i k_i <= Q_budget (A_i the area of the chamber filled, or
        D/2pi for the motor) -- flow sharing, so that the supply does not collapse when several
        joints move at once. Each actuator keeps its own shape, so the path between the ends
        is not straight.

        'straight': one profile s(t) in [0, 1] for all, x_i = x_from,i + d_i s(t): the
        three-phase profile is homogeneous in length (distance, speeds, accelerations, creep
        distance and stop ramp scaled by |d_i| give x scaled by |d_i| at the same times), so
        every actuator runs the normalised profile scaled by |d_i| and the path is a straight
        line in actuator space. Its speed and acceleration are the tightest over the actuators
        (v_s = min v_max,i/|d_i|, a_s = min a_max,i/|d_i|); its creep and stop ramp are the
        slowest actuator's (the largest T_i) relative to its distance; the flow budget scales
        it in time as above (sum_i A_i |d_i| v_s k <= Q_budget)."""
        dist = {i: float(x[i] - x_from[i]) for i in idx if abs(float(x[i] - x_from[i])) > 1e-6}
        if not dist:
            return 0.0, {}, 0.0
        own = {i: self._profile(i, d, 1.0).duration for i, d in dist.items()}
        acts = self.cfg.actuators
        if self.cfg.motion.sync_path == "time_scaled":
            t = max(own.values())
            q_t = sum(self._area(i, d) * acts[i].drive.v_max * own[i] for i, d in dist.items())
            if self.q_budget > 0.0:
                t = max(t, q_t / self.q_budget)
            profs = {i: self._profile(i, d, own[i] / t, float(x_from[i])) for i, d in dist.items()}
            return t, profs, q_t / t
        lead = max(own, key=lambda i: own[i])
        dl = abs(dist[lead])
        dv = acts[lead].drive
        v_s = min(acts[i].drive.v_max / abs(d) for i, d in dist.items())
        a_s = min(acts[i].drive.a_max / abs(d) for i, d in dist.items())
        vc_s = dv.v_creep * v_s
        cd_s = min(dv.creep_distance, dl) / dl if vc_s > 0.0 else 0.0
        tol_s = min(0.5 * dv.tolerance, 0.5 * min(dv.creep_distance, dl)) / dl
        q_full = sum(self._area(i, d) * abs(d) * v_s for i, d in dist.items())
        k = min(1.0, self.q_budget / q_full) if self.q_budget > 0.0 else 1.0
        profs = {}
        for i, d in dist.items():
            lam = abs(d)
            profs[i] = ThreePhaseProfile(
                distance=d, v_max=lam * v_s * k, a_max=lam * a_s * k * k,
                v_creep=lam * vc_s * k, creep_distance=lam * cd_s,
                tolerance=lam * tol_s if vc_s > 0.0 else None, x0=float(x_from[i]), t0=self.t,
            )  # fmt: skip
        t = max(p.duration for p in profs.values())
        return t, profs, q_full * k

    def _durations(
        self, idx: list[int], x_from: NDArray[np.float64], x: NDArray[np.float64]
    ) -> float:
        """Common duration T of a synchronised phase (s) (`_phase_profiles`)."""
        return self._phase_profiles(idx, x_from, x)[0]

    def _area(self, i: int, dist: float) -> float:
        """Flow per unit speed of actuator i moving by dist (m^3/m, or m^3/rad for a motor)."""
        p = self.layout.params[i]
        if p.is_motor:
            return p.motor.displacement / (2.0 * math.pi)  # type: ignore[union-attr]
        c = p.cylinder
        a1 = math.pi * c.bore**2 / 4.0  # type: ignore[union-attr]
        return a1 if dist > 0.0 else a1 - math.pi * c.rod**2 / 4.0  # type: ignore[union-attr]

    def _plan_total(self, mv: Move) -> float:
        x_now = self.cs[:, mo.CS_R].copy()
        total = 0.0
        xs = x_now.copy()
        for _name, idx in mv.phases:
            tgt = self._phase_targets(mv, _name, idx, xs)
            total += self._durations(idx, xs, tgt) + self.cfg.motion.settle_time
            xs = tgt
        return total

    def _phase_targets(
        self, mv: Move, pname: str, idx: list[int], x_from: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        tgt = x_from.copy()
        for i in idx:
            if pname == "retract":
                tgt[i] = (
                    self.x_min[i]
                    if self.names[i] == "feed_extension"
                    else min(x_from[i], mv.x_target[i])
                )
            else:
                tgt[i] = mv.x_target[i]
        return tgt

    def _start_phase(self, mv: Move) -> float:
        """Start the profiles of the current phase; returns its planned duration (s)."""
        pname, idx = mv.phases[mv.phase]
        x_from = self.cs[:, mo.CS_R].copy()
        tgt = self._phase_targets(mv, pname, idx, x_from)
        T, profs, q_plan = self._phase_profiles(idx, x_from, tgt)
        # the pump spins up first: the profiles start once the inverter, ramping from its
        # frequency now, delivers the planned peak flow by the end of their acceleration
        t_d = 0.0
        if profs and self.pump.state == "running":
            t_acc = min(p.phase_times["accelerate"][1] for p in profs.values()) - self.t
            t_d = max(0.0, self.pump.spin_up_time(q_plan, self.readings.frequency) - t_acc)
            T += t_d
        mv.t_phase = self.t
        for i in idx:
            c = self.cs[i]
            c[mo.CS_TARGET] = tgt[i]
            c[mo.CS_PEAK_E] = 0.0
            prof = profs.get(i)
            if prof is None or T <= 0.0:
                c[mo.CS_PROF_ON] = 0.0
                self._set_joint_mode(i, mo.MODE_HOLD)
                continue
            self.pr[i] = prof.pack()
            self.pr[i, PR_T0] += t_d
            c[mo.CS_MODE] = float(mo.MODE_AUTO)
            c[mo.CS_PROF_ON] = 1.0
        self.pump.anticipate(q_plan)
        return T

    def _phase_done(self, idx: list[int]) -> bool:
        st = self.cfg.motion.settle_time
        for i in idx:
            c = self.cs[i]
            if c[mo.CS_PROF_ON] != 0.0 or c[mo.CS_INPOS_T] < st - 1e-9:
                return False
        return True

    def _note_peaks(self, mv: Move) -> None:
        for _p, idx in mv.phases:
            for i in idx:
                name = self.names[i]
                mv.peak_error[name] = max(
                    mv.peak_error.get(name, 0.0), float(self.cs[i, mo.CS_PEAK_E])
                )

    def _restore_tolerances(self) -> None:
        self.mp[:, mo.MP_TOL] = self._tol

    def _abort_move(self, reason: str) -> None:
        mv = self.move
        if mv is None:
            return
        self._restore_tolerances()
        self._note_peaks(mv)
        mv.state = "aborted"
        mv.reason = reason
        mv.t_end = self.t
        for i in range(self.layout.n):
            if int(self.cs[i, mo.CS_MODE]) == mo.MODE_AUTO:
                self._set_joint_mode(i, mo.MODE_HOLD)
        if self.memory is not None:
            self.memory.move(self.t, mv.move_id, "aborted", target=None, result=mv.summary())
        self.move = None
        self.pump.anticipate(0.0)

    def _progress_move(self) -> None:
        mv = self.move
        if mv is None:
            return
        _pname, idx = mv.phases[mv.phase]
        if self._phase_done(idx):
            for i in idx:
                if int(self.cs[i, mo.CS_MODE]) == mo.MODE_AUTO:
                    self._set_joint_mode(i, mo.MODE_HOLD)
            self._note_peaks(mv)
            if mv.phase + 1 < len(mv.phases):
                mv.phase += 1
                self._start_phase(mv)
                return
            pose = fk(self.layout.boom, self.q_meas)
            e_c = float(np.linalg.norm(pose.collar - mv.collar_target))
            cosang = float(np.clip(np.dot(pose.direction, mv.direction_target), -1.0, 1.0))
            e_d = math.acos(cosang)
            mv.collar_error, mv.direction_error = e_c, e_d
            if (
                e_c <= self.cfg.motion.collar_tolerance
                and e_d <= self.cfg.motion.direction_tolerance
            ):
                mv.state = "done"
                mv.t_end = self.t
                if self.memory is not None:
                    self.memory.move(self.t, mv.move_id, "done", target=None, result=mv.summary())
                self.move = None
                self.pump.anticipate(0.0)
                self._restore_tolerances()
                return
            if not mv.fine:
                # every joint in its tolerance but the collar or the direction not: fine
                # positioning, the move's joints held to FINE_TOL of their tolerances
                mv.fine = True
                for _p, ids in mv.phases:
                    for i in ids:
                        self.mp[i, mo.MP_TOL] = FINE_TOL * self._tol[i]
        if self.t > mv.deadline:
            self.alarms.update(self.t, "POSITION_TIMEOUT", "rig", True, self.t - mv.t_start)
            self._abort_move("position not reached in time")

    # ---- supervision task ----------------------------------------------------------------------
    def _gains_at(self, q: NDArray[np.float64], travel: float) -> NDArray[np.float64]:
        """The scheduled actuators' gain factors g = min(1, mass_ref / m_eff) at joints q
        (`gain_factors_nb`)."""
        out = np.empty(self._sched.size)
        gain_factors_nb(np.asarray(q, dtype=float), float(travel), *self._loads_args,
                        self.layout.cyl, self._sched, self._mass_ref, out)  # fmt: skip
        return out

    def _schedule_gains(self) -> None:
        """Gain scheduling (Drive.mass_ref): the gain factors at the measured pose into
        CS_GRED = 1 - g."""
        self.cs[self._sched, mo.CS_GRED] = 1.0 - self._gains_at(self.q_meas, self.travel_meas)

    def supervise(self, t: float, inputs: InputImage, outputs: OutputImage) -> None:
        """One supervision tick at time t (s): reads the inputs, writes the slow outputs."""
        self.t = t
        self._ticks += 1
        ai, di = inputs.ai, inputs.di
        self._ai = ai
        n = self.layout.n
        sc = self._scan
        # supervision_scan through an ArgTable (one dispatch of scalars, not of 16 arrays)
        arrays = (
            ai, di, self.cs, self.layout.s0, self.layout.ratio, self.layout.cyl, self._q_guess,
            self._enc_i, self._enc_f, self._disagree_t, self._sig_i, self._sig_f,
            self.pump._q_nom, self.pump._u_full, sc,
        )  # fmt: skip
        tab = self._scan_tab
        if tab is None or not tab.matches(arrays):
            tab = self._scan_tab = ArgTable(arrays, _SCAN_SPEC)
        self._have_all = supervision_scan_tab(
            tab.address, tab.size, self.q_meas, self.layout.n_boom, self._have_all,
            self._i_travel, self.ts,
        )  # fmt: skip
        v = sc.tolist()
        estop_in = v[SC_ESTOP] != 0.0
        self._estop_in = estop_in
        enable = v[SC_ENABLE] != 0.0
        if v[SC_JOG] != 0.0:  # the remote jog's dead-man: no refresh before the deadline -> stop
            jog = self.cs[:, mo.CS_JOG]
            for i in np.nonzero((jog != 0.0) & (self._jog_deadline <= t))[0]:
                jog[i] = 0.0
                self._log("safety", self.names[i], "remote jog stopped: no refresh (dead-man)")
        # ---- motion information at the supervision rate: joints from the draw-wires ----
        if v[SC_Q_OK] != 0.0:
            self.q_meas = self._q_guess.copy()
        if self._i_travel >= 0:
            self.travel_meas = v[SC_TRAVEL]
        if self._sched.size and self._ticks % SCHED_EVERY == 1 and (
            self.move is not None or self.cs[self._sched, mo.CS_PARK].min() == 0.0
        ):  # a feedback acts (a parked valve is closed: its factor can wait)
            self._schedule_gains()
        upd_h = self.alarms.update_instance
        for k, (_j, _sc, _ch, guards, _e) in enumerate(self.encoders):
            disagree = v[SC_ENC + 2 * k + 1] != 0.0
            h = self._h_disagree[k]
            if disagree is not h.raw or h.pending:
                upd_h(h, t, disagree, v[SC_ENC + 2 * k])
            if disagree:
                for i in guards:
                    if int(self.cs[i, mo.CS_MODE]) != mo.MODE_FAULT:
                        self.cs[i, mo.CS_MODE] = float(mo.MODE_FAULT)
                        self.cs[i, mo.CS_FAULT] = float(mo.FAULT_DISAGREE)
                        mo.reset_controller(self.cs[i])
        # ---- safety ----
        h_estop, h_wd = self._h_rig
        a = estop_in or self.gs[mo.GS_ESTOP] != 0.0
        if a is not h_estop.raw or h_estop.pending:
            upd_h(h_estop, t, a)
        a = self.gs[mo.GS_WATCHDOG] != 0.0
        if a is not h_wd.raw or h_wd.pending:
            upd_h(h_wd, t, a, float(self.gs[mo.GS_LATE]))
        if self.gs[mo.GS_ESTOP] != 0.0 and self.state != "safe_stop":
            self._safe_stop("e-stop")
        if self.gs[mo.GS_WATCHDOG] != 0.0 and self.state != "safe_stop":
            self._safe_stop("watchdog: supervision task missed its deadline")
        # ---- joint faults and flags -> alarms; a fault aborts the move ----
        js = self._jstat
        last = self._jcond
        prev = self._modes_prev
        arrays = (self.cs, js, last, prev)
        tab = self._jstat_tab
        if tab is None or not tab.matches(arrays):
            tab = self._jstat_tab = ArgTable(arrays, _JSTAT_SPEC)
        work = joint_status_tab(tab.address, tab.size)
        upd = self.alarms.update
        for i, (mode_f, fault_f, code_f, err, u, y) in enumerate(js.tolist() if work else ()):
            code = int(code_f)
            # a condition that is clear and was clear needs no call (nothing is pending)
            if code or code != last[i]:
                name = self.names[i]
                fault = int(fault_f)
                upd(t, "SENSOR_FAULT", name, bool(code & JC_SENSOR), float(fault))
                upd(t, "FOLLOWING_ERROR", name, bool(code & JC_FOLLOWING), err)
                upd(t, "END_OF_STROKE", name, bool(code & JC_END_OF_STROKE), y)
                upd(t, "SATURATION", name, bool(code & JC_SATURATED), u)
                last[i] = code
            mode = int(mode_f)
            if mode != prev[i]:
                name = self.names[i]
                fault = int(fault_f)
                if self.memory is not None and prev[i] >= 0:
                    self.memory.mode(
                        t, name, mo.MODE_NAMES[int(prev[i])], mo.MODE_NAMES[mode],
                        mo.FAULT_NAMES[fault] if mode == mo.MODE_FAULT else "",
                    )  # fmt: skip
                if mode == mo.MODE_FAULT and self.move is not None:
                    self._abort_move(f"{name}: {mo.FAULT_NAMES[fault]} fault")
                prev[i] = mode
        # ---- pump station ----
        p_sup = v[SC_P]
        t_oil = v[SC_T]
        p_ok = v[SC_P_OK] != 0.0
        t_ok = v[SC_T_OK] != 0.0
        # p_supply, t_oil, oil_level, frequency, running, inverter_fault, pressure_ok, t_ok
        rd = PumpReadings(
            p_sup, t_oil, v[SC_LEVEL], v[SC_FREQ], v[SC_RUNNING] != 0.0, v[SC_INV] != 0.0, p_ok,
            t_ok,
        )  # fmt: skip
        self.readings = rd
        ctl = self.cfg.pump.control
        if t_ok and t_oil >= ctl.t_oil_trip and self.pump.state in ("starting", "running"):
            self.pump.trip(t, "oil temperature trip")
            self._safe_stop("oil temperature trip")
        failures = self.pump.tick(t, self.ts, rd, self.cs[:, mo.CS_U], demand=v[SC_DEMAND])
        if failures:
            self._start_failed = True
        elif self.pump.state != "fault":
            self._start_failed = False
        h_start, h_low, h_level, h_inv = self._h_pump
        a = self._start_failed
        if a is not h_start.raw or h_start.pending:
            upd_h(h_start, t, a)
        running = self.pump.state == "running"
        self.gs[mo.GS_SUPPLY_OK] = 1.0 if (p_ok and p_sup >= ctl.p_low) else 0.0
        h_high, h_warm, h_hot = self._h_limits
        upd_lim = self.alarms.update_limit_instance
        upd_lim(h_high, t, p_sup, ctl.p_high)
        a = running and p_sup < ctl.p_low
        if a is not h_low.raw or h_low.pending:
            upd_h(h_low, t, a, p_sup)
        upd_lim(h_warm, t, t_oil, ctl.t_oil_warn)
        upd_lim(h_hot, t, t_oil, ctl.t_oil_trip)
        a = rd.oil_level < ctl.oil_level_min
        if a is not h_level.raw or h_level.pending:
            upd_h(h_level, t, a, rd.oil_level)
        a = rd.inverter_fault
        if a is not h_inv.raw or h_inv.pending:
            upd_h(h_inv, t, a)
        if self.state == "safe_stop" and self.pump.state in ("checks", "starting", "running"):
            self.pump.trip(t, self.state_reason)
        outputs.ao[self._ao_freq] = self.pump.f_cmd
        do = outputs.do
        do[self._do_run] = 1.0 if self.pump.run else 0.0
        do[self._do_unload] = 1.0 if self.pump.unload else 0.0
        # ---- supervisor state machine ----
        if self.state == "ready" and running and enable:
            self._set_state("active", "pump running, enabled")
            self._apply_operation()
        elif self.state == "active" and not (running and enable):
            why = "not enabled" if not enable else f"pump {self.pump.state}"
            if self.move is not None:
                self._abort_move(why)
            self._set_state("ready", why)
            for i in range(n):
                if int(self.cs[i, mo.CS_MODE]) != mo.MODE_FAULT:
                    self._set_joint_mode(i, mo.MODE_OFF)
        if self.state == "active":
            self._progress_move()
        if self.drill is not None and (self.drill.active or self.drill._prev != 0):
            if self.state != "active" and self.drill.active:
                self.drill.stop(f"rig {self.state}")
            self.drill.supervise(t)
        # ---- alarm device outputs, memory ----
        do[self._do_horn] = 1.0 if self.alarms.horn else 0.0
        do[self._do_lamp] = 1.0 if self.alarms.lamp else 0.0
        if self.memory is not None:
            self.memory.alarms(self.alarms.drain())
            self.memory.snapshot(t, self._snapshot) if self._snapshot_due(t) else None
            self.memory.maybe_commit(t)
        else:
            self.alarms.drain()
        self.gs[mo.GS_DEADLINE] = t + self._wd_span
        self.gs[mo.GS_DUE] = t + self.ts

    def _snapshot_due(self, t: float) -> bool:
        if t - self._t_snap >= self.cfg.timing.snapshot_period - 1e-9:
            self._t_snap = t
            return True
        return False

    @property
    def _snapshot(self) -> dict[str, Any]:
        return self.status(brief=True)

    def _safe_stop(self, reason: str) -> None:
        if self.move is not None:
            self._abort_move(reason)
        for i in range(self.layout.n):
            if int(self.cs[i, mo.CS_MODE]) != mo.MODE_FAULT:
                self._set_joint_mode(i, mo.MODE_OFF)
        self.pump.trip(self.t, reason)
        self._log("safety", "rig", f"safe stop: {reason}")
        self._set_state("safe_stop", reason)

    def _apply_operation(self) -> None:
        want = mo.MODE_MANUAL if self.operation == "manual" else mo.MODE_HOLD
        for i in range(self.layout.n):
            mode = int(self.cs[i, mo.CS_MODE])
            if mode == mo.MODE_FAULT:
                continue
            if want == mo.MODE_HOLD and mode == mo.MODE_AUTO:
                continue
            if self.drill is not None and self.drill.active and i == self.drill.it:
                continue  # the drilling control owns the drill travel
            self._set_joint_mode(i, want)

    # ---- status (what an HMI reads) ------------------------------------------------------------
    def status(self, brief: bool = False) -> dict[str, Any]:
        """The program's status as a JSON-able dict (SI units; keys say the unit)."""
        joints = []
        for i, name in enumerate(self.names):
            c = self.cs[i]
            mode = int(c[mo.CS_MODE])
            row: dict[str, Any] = {
                "name": name,
                "group": self.cfg.actuators[i].group,
                "mode": mo.MODE_NAMES[mode],
                "unit": "rad" if self.layout.params[i].is_motor else "m",  # of x, ref, target
                "x_m": float(c[mo.CS_Y]),
                "ref_m": float(c[mo.CS_R]),
                "valve_V": float(c[mo.CS_U]),
            }
            if not brief:
                ia, ib, sc = self._chambers[i]
                sa, sb = float(self._ai[ia]), float(self._ai[ib])
                row.update(
                    p_a_Pa=None if sc.is_fault(sa) else sc.eng(sa),
                    p_b_Pa=None if sc.is_fault(sb) else sc.eng(sb),
                    target_m=float(c[mo.CS_TARGET]),
                    fault=mo.FAULT_NAMES[int(c[mo.CS_FAULT])] if mode == mo.MODE_FAULT else "none",
                    kp=float(c[mo.CS_KP]), ki=float(c[mo.CS_KI]), kd=float(c[mo.CS_KD]),
                    gain_scale=1.0 - float(c[mo.CS_GRED]),
                    following_error_m=float(c[mo.CS_E]),
                    sensor_status=_s.SensorStatus(int(c[mo.CS_STATUS])).name,
                )  # fmt: skip
            joints.append(row)
        out: dict[str, Any] = {
            "t_s": self.t,
            "state": self.state,
            "state_reason": self.state_reason,
            "operation": self.operation,
            "q_measured": self.q_meas.tolist(),
            "travel_measured_m": self.travel_meas,
            "pump": {
                "state": self.pump.state,
                "reason": self.pump.reason,
                "p_supply_Pa": self.readings.p_supply,
                "t_oil_K": self.readings.t_oil,
                "frequency_Hz": self.readings.frequency,
                "frequency_set_Hz": self.pump.f_cmd,
            },
            "joints": joints,
            "move": None if self.move is None else self.move.summary(),
            # the newest move, running or ended (an HMI shows its result after it ends)
            "last_move": self.moves[-1].summary() if self.moves else None,
        }
        if not brief:
            out["alarms"] = [
                {
                    "code": a.code, "source": a.source, "state": a.state.value,
                    "priority": a.priority.name, "text": a.text, "action": a.action,
                    "t_active_s": a.t_active, "first_out": a.first_out,
                }
                for a in self.alarms.alarms()
            ]  # fmt: skip
        return out


@njit(cache=True)
def _measured_joints_nb(
    cs: NDArray[np.float64], s0: NDArray[np.float64], ratio: NDArray[np.float64],
    cyl: NDArray[np.float64], q: NDArray[np.float64],
) -> bool:  # fmt: skip
    """Joints q (7,) from the measured piston positions, in place (q also seeds the rear-arm
    Newton): s = s0 + ratio·x, q = actuators_to_joints(s). False (q untouched) if not finite."""
    s = np.empty(7)
    for a in range(7):
        s[a] = s0[a] + ratio[a] * cs[a, mo.CS_Y]
        if not math.isfinite(s[a]):
            return False
    qn = actuators_to_joints_nb(s, cyl, q)
    for a in range(7):
        if not math.isfinite(qn[a]):
            return False
    for a in range(7):
        q[a] = qn[a]
    return True


# ---- the supervision scan: the numbers of a supervision tick, compiled --------------------------
#: positions in the scan vector that `supervision_scan` writes (then per encoder k: at
#: SC_ENC + 2k the reading minus the measured joint, at SC_ENC + 2k + 1 the disagreement flag)
(
    SC_ESTOP, SC_ENABLE, SC_JOG, SC_Q_OK, SC_TRAVEL, SC_P, SC_T, SC_P_OK, SC_T_OK, SC_LEVEL,
    SC_FREQ, SC_RUNNING, SC_INV, SC_DEMAND, SC_ENC,
) = range(15)  # fmt: skip
#: the joint-condition bits of `joint_status` (the alarms SENSOR_FAULT, FOLLOWING_ERROR,
#: END_OF_STROKE, SATURATION)
JC_SENSOR, JC_FOLLOWING, JC_END_OF_STROKE, JC_SATURATED = 1, 2, 4, 8
#: a transmitter's scaling as `_Scaling.packed`: digital, resolution, range_min, sig_lo, k_eng,
#: the failure band's lower and upper edges
SCL_DIGITAL, SCL_RES, SCL_R0, SCL_S0, SCL_K, SCL_LO, SCL_HI = range(7)
N_SCALE = 7


def scale_eng(sig: float, sc: NDArray[np.float64]) -> float:
    """Raw signal -> engineering value (`_Scaling.eng` on the packed scaling)."""
    if sc[SCL_DIGITAL] != 0.0:
        return sig * sc[SCL_RES]
    return sc[SCL_R0] + (sig - sc[SCL_S0]) * sc[SCL_K]


def scale_is_fault(sig: float, sc: NDArray[np.float64]) -> bool:
    """NaN or inside the failure band (`_Scaling.is_fault` on the packed scaling)."""
    if sig != sig:
        return True
    return False if sc[SCL_DIGITAL] != 0.0 else (sig <= sc[SCL_LO] or sig >= sc[SCL_HI])


_scale_eng_nb = njit(cache=True, inline="always")(scale_eng)
_scale_is_fault_nb = njit(cache=True, inline="always")(scale_is_fault)


def supervision_scan_ref(
    ai: NDArray[np.float64], di: NDArray[np.float64], cs: NDArray[np.float64], n_boom: int,
    s0: NDArray[np.float64], ratio: NDArray[np.float64], cyl: NDArray[np.float64],
    q_guess: NDArray[np.float64], q_meas: NDArray[np.float64], have_all: bool, i_travel: int,
    enc_i: NDArray[np.int64], enc_f: NDArray[np.float64], disagree_t: NDArray[np.float64],
    ts: float, sig_i: NDArray[np.int64], sig_f: NDArray[np.float64],
    q_nom: NDArray[np.float64], u_full: NDArray[np.float64], out: NDArray[np.float64],
) -> bool:  # fmt: skip
    """The numbers of one supervision tick from the input image and the controller states
    (readable reference; `supervision_scan` is the same source compiled, a test holds both
    equal). Writes ``out`` (SC_* positions), updates q_guess (the measured joints, when all
    draw-wires have a reading and the result is finite: out[SC_Q_OK] = 1) and the encoders'
    disagreement timers; returns have_all (all boom draw-wires have read once).

    Encoder k (enc_i[k] = joint, ai channel; enc_f[k] = packed scaling, disagreement (rad|m),
    disagree_time (s)): bad if its signal is a fault or it differs from the measured joint by
    more than the disagreement; the timer counts ts per bad tick (0 when good); the flag is
    set when the timer reaches disagree_time. Pump (sig_i = ai of pressure, temperature, oil
    level, frequency; di of running, fault, estop_ok, enable; sig_f = packed scalings of the
    pressure and temperature transmitters): engineering values and their plausibility; the
    flow demand Q_dem = sum_i q_nom_i min(|u_i| / u_full_i, 1) of the valve commands
    (jumboctl.rig._pump.PumpController.demand)."""
    out[SC_ESTOP] = 1.0 if di[sig_i[6]] < 0.5 else 0.0
    out[SC_ENABLE] = 1.0 if di[sig_i[7]] >= 0.5 else 0.0
    jog = 0.0
    for i in range(cs.shape[0]):
        if cs[i, mo.CS_JOG] != 0.0:
            jog = 1.0
    out[SC_JOG] = jog
    if not have_all:
        have_all = True
        for a in range(n_boom):
            if cs[a, mo.CS_HAVE_Y] == 0.0:
                have_all = False
    ok = have_all and _measured_joints_nb(cs, s0, ratio, cyl, q_guess)
    out[SC_Q_OK] = 1.0 if ok else 0.0
    q = q_guess if ok else q_meas
    out[SC_TRAVEL] = 0.0
    if i_travel >= 0:
        out[SC_TRAVEL] = s0[i_travel] + ratio[i_travel] * cs[i_travel, mo.CS_Y]
    for k in range(enc_i.shape[0]):
        j = enc_i[k, 0]
        sig = ai[enc_i[k, 1]]
        reading = _scale_eng_nb(sig, enc_f[k])
        bad = _scale_is_fault_nb(sig, enc_f[k]) or abs(reading - q[j]) > enc_f[k, N_SCALE]
        disagree_t[k] = disagree_t[k] + ts if bad else 0.0
        out[SC_ENC + 2 * k] = reading - q[j]
        out[SC_ENC + 2 * k + 1] = 1.0 if disagree_t[k] >= enc_f[k, N_SCALE + 1] - 1e-9 else 0.0
    sig_p = ai[sig_i[0]]
    sig_t = ai[sig_i[1]]
    out[SC_P] = _scale_eng_nb(sig_p, sig_f[0])
    out[SC_T] = _scale_eng_nb(sig_t, sig_f[1])
    out[SC_P_OK] = 0.0 if _scale_is_fault_nb(sig_p, sig_f[0]) else 1.0
    out[SC_T_OK] = 0.0 if _scale_is_fault_nb(sig_t, sig_f[1]) else 1.0
    out[SC_LEVEL] = ai[sig_i[2]]
    out[SC_FREQ] = ai[sig_i[3]]
    out[SC_RUNNING] = 1.0 if di[sig_i[4]] >= 0.5 else 0.0
    out[SC_INV] = 1.0 if di[sig_i[5]] >= 0.5 else 0.0
    qd = 0.0
    for i in range(q_nom.shape[0]):
        qd += q_nom[i] * min(abs(cs[i, mo.CS_U]) / u_full[i], 1.0)
    out[SC_DEMAND] = qd
    return have_all


def joint_status_ref(
    cs: NDArray[np.float64], out: NDArray[np.float64], last: NDArray[np.float64],
    prev: NDArray[np.float64],
) -> bool:  # fmt: skip
    """Per joint i, out[i] = (mode, fault (0 unless in FAULT), condition bits JC_*, following
    error, valve command, position) from the controller states (readable reference;
    `joint_status` is the same source compiled). True if the supervision has work with a
    joint: a condition bit set or changed from ``last`` (the codes of the last tick), or a mode
    changed from ``prev``."""
    work = False
    for i in range(cs.shape[0]):
        mode = int(cs[i, mo.CS_MODE])
        fault = int(cs[i, mo.CS_FAULT]) if mode == mo.MODE_FAULT else 0
        flags = int(cs[i, mo.CS_FLAGS])
        code = 0
        if (
            fault == mo.FAULT_SENSOR
            or fault == mo.FAULT_RATE
            or fault == mo.FAULT_STUCK
            or fault == mo.FAULT_DISAGREE
        ):
            code |= JC_SENSOR
        if fault == mo.FAULT_FOLLOWING:
            code |= JC_FOLLOWING
        if flags & mo.FLAG_END_OF_STROKE:
            code |= JC_END_OF_STROKE
        if flags & mo.FLAG_SATURATED:
            code |= JC_SATURATED
        out[i, 0] = float(mode)
        out[i, 1] = float(fault)
        out[i, 2] = float(code)
        out[i, 3] = cs[i, mo.CS_E]
        out[i, 4] = cs[i, mo.CS_U]
        out[i, 5] = cs[i, mo.CS_Y]
        if code != 0 or float(code) != last[i] or float(mode) != prev[i]:
            work = True
    return work


class _Scaling:
    """A transmitter's scaling and failure bands as Python floats, for the supervision task:
    eng(sig) = range_min + (sig - sig_lo)·k_eng (counts·resolution for an encoder), and
    is_fault(sig): the NAMUR NE 43 failure band of jumboctl.sensors.reading_status (NaN for an
    encoder's line break). The fast task uses the compiled forms of the same rules."""

    def __init__(self, p: NDArray[np.float64]) -> None:
        self.digital = p[_s.P_OUTPUT] == _s.OUT_DIGITAL
        self.res = float(p[_s.P_RESOLUTION]) or 1.0
        self.r0 = float(p[_s.P_RANGE_MIN])
        self.s0 = float(p[_s.P_SIG_LO])
        self.k = float(p[_s.P_K_ENG])
        tol = 1e-9 * (p[_s.P_SIG_HI] - p[_s.P_SIG_LO])
        if p[_s.P_ADC_STEPS] > 0.0:
            tol += 0.5 * (p[_s.P_ADC_HI] - p[_s.P_ADC_LO]) / p[_s.P_ADC_STEPS]
        self.lo = float(p[_s.P_FAULT_LO] + tol)
        self.hi = float(p[_s.P_FAULT_HI] - tol)
        #: the same as an array for the compiled scan (SCL_* positions)
        self.packed = np.array(
            [1.0 if self.digital else 0.0, self.res, self.r0, self.s0, self.k, self.lo, self.hi]
        )

    def eng(self, sig: float) -> float:
        return sig * self.res if self.digital else self.r0 + (sig - self.s0) * self.k

    def is_fault(self, sig: float) -> bool:
        if sig != sig:
            return True
        return False if self.digital else (sig <= self.lo or sig >= self.hi)


#: Compiled forms of the scan functions (same source).
supervision_scan = njit(cache=True, error_model="numpy")(supervision_scan_ref)
joint_status = njit(cache=True, error_model="numpy")(joint_status_ref)

_F8, _I8 = np.float64, np.int64
#: ArgTable layout of `joint_status_tab`: cs, out, last, prev
_JSTAT_SPEC = ((_F8, 2), (_F8, 2), (_F8, 1), (_F8, 1))


@njit(cache=True, error_model="numpy")
def joint_status_tab(tab_addr: int, n_tab: int) -> bool:
    """`joint_status` on the arrays of an ArgTable (layout _JSTAT_SPEC)."""
    tab = view(tab_addr, (n_tab,), _I8)
    cs, k = take2(tab, 0, _F8)
    out, k = take2(tab, k, _F8)
    last, k = take1(tab, k, _F8)
    prev, k = take1(tab, k, _F8)
    return joint_status(cs, out, last, prev)


#: ArgTable layout of `supervision_scan_tab` (dtype, ndim): ai, di, cs, s0, ratio, cyl,
#: q_guess, enc_i, enc_f, disagree_t, sig_i, sig_f, q_nom, u_full, out
_SCAN_SPEC = (
    (_F8, 1), (_F8, 1), (_F8, 2), (_F8, 1), (_F8, 1), (_F8, 1), (_F8, 1), (_I8, 2), (_F8, 2),
    (_F8, 1), (_I8, 1), (_F8, 2), (_F8, 1), (_F8, 1), (_F8, 1),
)  # fmt: skip


@njit(cache=True, error_model="numpy")
def supervision_scan_tab(
    tab_addr: int, n_tab: int, q_meas: NDArray[np.float64], n_boom: int, have_all: bool,
    i_travel: int, ts: float,
) -> bool:  # fmt: skip
    """`supervision_scan` on the arrays of an ArgTable (layout _SCAN_SPEC; jumboctl._numba):
    the same call, without numba's cost of passing 16 arrays."""
    tab = view(tab_addr, (n_tab,), _I8)
    ai, k = take1(tab, 0, _F8)
    di, k = take1(tab, k, _F8)
    cs, k = take2(tab, k, _F8)
    s0, k = take1(tab, k, _F8)
    ratio, k = take1(tab, k, _F8)
    cyl, k = take1(tab, k, _F8)
    q_guess, k = take1(tab, k, _F8)
    enc_i, k = take2(tab, k, _I8)
    enc_f, k = take2(tab, k, _F8)
    disagree_t, k = take1(tab, k, _F8)
    sig_i, k = take1(tab, k, _I8)
    sig_f, k = take2(tab, k, _F8)
    q_nom, k = take1(tab, k, _F8)
    u_full, k = take1(tab, k, _F8)
    out, k = take1(tab, k, _F8)
    return supervision_scan(
        ai, di, cs, n_boom, s0, ratio, cyl, q_guess, q_meas, have_all, i_travel, enc_i, enc_f,
        disagree_t, ts, sig_i, sig_f, q_nom, u_full, out,
    )  # fmt: skip

#: The actuators whose draw-wires a joint's encoder cross-checks (jumbo_domain.md §4.6).
_JOINT_ACTUATORS: dict[str, tuple[str, ...]] = {
    "boom_swing": ("rear_left", "rear_right"),
    "boom_lift": ("rear_left", "rear_right"),
    "boom_extension": ("extension",),
    "feed_rotation": ("rotation_motor",),
    "feed_tilt": ("tilt",),
    "feed_swing": ("swing",),
    "feed_extension": ("feed_extension",),
}
