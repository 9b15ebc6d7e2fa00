"""The simulated rig: the default I/O provider (hardware) of the control program.

Plant, per fast period dt (the PLC's scan), in this order:

1. outputs applied: valve commands (V) if valve_enable, else 0 V (the amplifiers are
   de-energised, the spools centre); inverter setpoint if pump.run, else 0 Hz; the unloading
   valve opens the supply node to tank (q_dump = G_dump·(p - p_T)) when pump.unload;
2. supply line: the valve block sees p_block = p_pump - Q_valves/G_line (a laminar line,
   Q_valves of the previous step: explicit coupling, error O(dt)), floored at tank pressure;
3. every actuator: jumboctl.hydraulics.joint_step (amplifier -> valve -> cylinder or motor)
   with p_s = p_block, the oil temperature, and the pose-dependent load: gravity force f_ext
   and equivalent mass m_eff per actuator (jumboctl.boom.actuator_loads_nb);
4. the pump station: jumboctl.hydraulics.pump_step with the SUM of the joints' supply flows and
   flow conductances (implicit coupling, see jumboctl.hydraulics._pump) plus the unloading flow
   (and, on a station shared by several booms, the other booms' flows: env E_Q_EXT, E_G_EXT;
   a boom supplied by another rig's station skips this step, env E_PUMP_EXT);
5. the sensors read the new state (jumboctl.sensors.sensor_measure, noise, quantisation and
   injected faults) and write their raw signals into the input image: analogue transmitters as
   mA or V (signal = sig_lo + (reading - range_min)·k_sig), encoders as counts.

Once per supervision period (`update_loads`) the pose is recomputed from the true actuator
coordinates, s = s0 + x (s0 puts the joint range in the middle of the stroke), and the loads
are refreshed; the oil temperature advances (jumboctl.hydraulics.thermal_step) with the
pump's and the valves' losses.

Coupling between joints (what is approximated): each actuator sees its own gravity force and
the inertia it moves with the other actuators held, m_eff = diag(J_s^-T M(q) J_s^-1) with the
point-mass M(q); off-diagonal inertia, Coriolis and centrifugal forces are neglected, and the
loads are held for one supervision period. The README states the bound of that error against a
full rigid-body model.

The drill travel actuator (if present) moves the rock drill along the feed: its coordinate is
the travel (m, s0 = 0) and its load is the drill's weight along the feed, m = drill mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from jumboctl import sensors as _s
from jumboctl.boom import (
    GRAVITY,
    JOINT_NAMES,
    Boom,
    actuator_loads_nb,
    actuators_to_joints_into,
    actuators_to_joints_nb,
    fk_nb,
)
from jumboctl.boom import joints_to_actuators as _j2a
from jumboctl.errors import ParameterError
from jumboctl.hydraulics import (
    PS_F,
    PS_LOSS,
    PS_P,
    S_GS,
    S_PA,
    S_PB,
    S_PLOSS,
    S_QS,
    S_X,
    S_XV,
    JointParams,
    initial_state,
    load_pump,
    load_thermal,
    pump_initial_state,
    pump_step,
    thermal_step,
)
from jumboctl.hydraulics._kernel import joint_begin, joint_end, joint_substep, viscosity_ratio
from jumboctl.hydraulics._params import (
    P_CEA,
    P_CEB,
    P_CI,
    P_K_AT,
    P_K_BT,
    P_K_PA,
    P_K_PB,
    P_NU_REF,
    P_PT,
    P_WAL_A,
    P_WAL_B,
)
from jumboctl.hydraulics._pump import Q_PFULL, Q_PSET
from jumboctl.rig._config import DRILL_TRAVEL, RigConfig
from jumboctl.rig._image import IOMap, build_iomap
from jumboctl.rig._layout import rig_layout
from jumboctl.sim._loop import _sensor_measure_inl  # inlined, with its output stage

_pump_step_inl = njit(inline="always", error_model="numpy")(pump_step.py_func)


@njit(cache=True, error_model="numpy")
def effective_params(jp: NDArray[np.float64], t_oil: float, jpe: NDArray[np.float64]) -> None:
    """jpe = jp with the viscous leakage coefficients at oil temperature t_oil (K) folded in:
    C_i, C_eA, C_eB times nu_ref/nu(T) (jumboctl.hydraulics viscosity_ratio_ref, Walther). The
    joint kernel given jpe and t_oil = 0 (ratio 1) computes exactly what it computes from jp
    and t_oil, without the two powers and the logarithm per actuator and cycle; the oil
    temperature changes once per supervision period (`SimulatedRig.advance_slow`). The ratio
    is evaluated once per distinct oil (a, b, nu_ref), not once per actuator: one oil circuit
    has one oil."""
    visc = 1.0
    for i in range(jp.shape[0]):
        if (
            i == 0
            or jp[i, P_WAL_A] != jp[i - 1, P_WAL_A]
            or jp[i, P_WAL_B] != jp[i - 1, P_WAL_B]
            or jp[i, P_NU_REF] != jp[i - 1, P_NU_REF]
        ):
            visc = viscosity_ratio(t_oil, jp[i])
        for k in range(jp.shape[1]):
            jpe[i, k] = jp[i, k]
        jpe[i, P_CI] = visc * jp[i, P_CI]
        jpe[i, P_CEA] = visc * jp[i, P_CEA]
        jpe[i, P_CEB] = visc * jp[i, P_CEB]


# sensor sources
SRC_ACTUATOR, SRC_JOINT, SRC_PA, SRC_PB, SRC_SUPPLY, SRC_OIL = range(6)
# env vector
E_T_OIL, E_P_BLOCK, E_Q_VALVES, E_G_LINE, E_G_DUMP = range(5)
E_T_AMB, E_LOSS, E_LEVEL, E_PUMP_FAULT, E_LEAK = range(5, 10)
E_T_VISC = 10  #: the oil temperature jpe was made for (K; NaN: make it again)
#: a pump station shared by several booms (jumboctl.rig.CarrierRig): E_Q_EXT, E_G_EXT the
#: other booms' valve flow (m^3/s) and flow conductance (m^3/(s Pa)) drawn from this rig's
#: station, added to its own in the pump step; E_PUMP_EXT = 1: this rig's supply is another
#: rig's station (ps shared with it), its own pump step is skipped; E_G_VALVES: the valves'
#: summed flow conductance of the last step (what the station's owner adds as E_G_EXT)
E_Q_EXT, E_G_EXT, E_PUMP_EXT, E_G_VALVES = 11, 12, 13, 14
N_ENV = 15
_G_DUMP = 2.0e-9  # m^3/(s Pa): unloading valve, ~250 L/min at 2 MPa [E]


@njit(cache=True)
def _signal(reading: float, p: NDArray[np.float64]) -> float:
    """The raw signal an input card delivers for a sensor reading (SI): counts for an encoder,
    sig_lo + (reading - range_min)·k_sig (mA or V) for a transmitter; the program's
    motion._engineering is its inverse."""
    if p[_s.P_OUTPUT] == _s.OUT_DIGITAL:
        return reading / p[_s.P_RESOLUTION] if p[_s.P_RESOLUTION] > 0.0 else reading
    return p[_s.P_SIG_LO] + (reading - p[_s.P_RANGE_MIN]) * p[_s.P_K_SIG]


def plant_cycle_multirate_ref(
    t: float,
    dt: float,
    n_sub: int,
    n_sub_idle: int,
    ao: NDArray[np.float64],
    do: NDArray[np.float64],
    ai: NDArray[np.float64],
    di: NDArray[np.float64],
    js: NDArray[np.float64],
    jp: NDArray[np.float64],
    jpe: NDArray[np.float64],
    f_ext: NDArray[np.float64],
    m_eff: NDArray[np.float64],
    ps: NDArray[np.float64],
    pq: NDArray[np.float64],
    env: NDArray[np.float64],
    s0: NDArray[np.float64],
    ratio: NDArray[np.float64],
    q_guess: NDArray[np.float64],
    cyl: NDArray[np.float64],
    n_boom: int,
    sen_src: NDArray[np.int64],
    sen_ch: NDArray[np.int64],
    sp: NDArray[np.float64],
    ss: NDArray[np.float64],
    valve_ch: NDArray[np.int64],
    io_fixed: NDArray[np.int64],
) -> None:
    """Advance the plant from t to t + dt (module docstring, steps 1-5); writes ai and di.

    An IDLE actuator (valve command 0 V or the valves disabled, its spool centred: |x_v| <
    1e-3, inside the overlap, no metering edge open; a joint parked at hold while drilling)
    takes ``n_sub_idle`` substeps, the others ``n_sub``; `plant_cycle` is this with both equal.
    The readable reference; `plant_cycle_multirate` is the same source compiled.

    io_fixed: positions of [ao pump.frequency_set, do valve_enable, do pump.run, do pump.unload,
    ai pump.oil_level, ai pump.frequency, di pump.running, di pump.fault]. jpe: jp at the oil
    temperature env[E_T_VISC] (`effective_params`), made again here when that is not the
    oil temperature now.
    """
    n = js.shape[0]
    if env[E_T_VISC] != env[E_T_OIL]:  # NaN: jp changed
        effective_params(jp, env[E_T_OIL], jpe)
        env[E_T_VISC] = env[E_T_OIL]
    enable = do[io_fixed[1]] >= 0.5
    p_t = jp[0, P_PT]
    p_pump = ps[PS_P]
    p_block = p_pump - env[E_Q_VALVES] / env[E_G_LINE]
    if p_block < p_t:
        p_block = p_t
    env[E_P_BLOCK] = p_block
    q_sum = 0.0
    g_sum = 0.0
    loss = 0.0
    # every actuator's joint_step (jumboctl.hydraulics), its substeps interleaved with the
    # others' (substep-major: independent chains for the CPU; the same result bit for bit)
    idle = 0  # bit i: actuator i idle (a rig has at most 32 actuators: RigConfig)
    for i in range(n):
        u = ao[valve_ch[i]] if enable else 0.0
        if n_sub_idle != n_sub and u == 0.0 and abs(js[i, S_XV]) < 1e-3:
            idle |= 1 << i
        joint_begin(js[i], u, jpe[i])
    for k in range(max(n_sub, n_sub_idle)):
        for i in range(n):
            k_sub = n_sub_idle if (idle >> i) & 1 else n_sub
            if k < k_sub:
                u = ao[valve_ch[i]] if enable else 0.0
                joint_substep(js[i], u, f_ext[i], m_eff[i], jpe[i], dt, k_sub, p_block, 1.0)
    for i in range(n):
        joint_end(js[i], jpe[i], dt)
        q_sum += js[i, S_QS]
        g_sum += js[i, S_GS]
        loss += js[i, S_PLOSS]
    env[E_Q_VALVES] = q_sum
    env[E_G_VALVES] = g_sum
    if env[E_PUMP_EXT] == 0.0:
        f_cmd = ao[io_fixed[0]] if (do[io_fixed[2]] >= 0.5 and env[E_PUMP_FAULT] == 0.0) else 0.0
        g_dump = (env[E_G_DUMP] if do[io_fixed[3]] >= 0.5 else 0.0) + env[E_LEAK]
        q_dump = g_dump * (p_pump - p_t)
        g_tot = g_sum + g_dump + env[E_G_EXT]
        _pump_step_inl(ps, f_cmd, q_sum + q_dump + env[E_Q_EXT], g_tot, pq, dt, n_sub)
        env[E_LOSS] = loss + ps[PS_LOSS]
    else:
        env[E_LOSS] = loss
    # ---- sensors ----
    tn = t + dt
    have_q = False
    for j in range(sen_src.shape[0]):
        src = sen_src[j, 0]
        k = sen_src[j, 1]
        period = sp[j, _s.P_SAMPLE_PERIOD]
        if (
            period > 0.0
            and sp[j, _s.P_TAU] == 0.0
            and ss[j, _s.S_INIT] != 0.0
            and tn < ss[j, _s.S_T_NEXT] - 1e-9 * period
        ):
            continue  # held sample, no lag to advance: the input card keeps its last value
        if src == SRC_ACTUATOR:
            v = js[k, S_X]
        elif src == SRC_JOINT:
            if not have_q:  # the 7 boom joints from s = s0 + ratio·x, into q_guess
                actuators_to_joints_into(
                    s0[0] + ratio[0] * js[0, S_X], s0[1] + ratio[1] * js[1, S_X],
                    s0[2] + ratio[2] * js[2, S_X], s0[3] + ratio[3] * js[3, S_X],
                    s0[4] + ratio[4] * js[4, S_X], s0[5] + ratio[5] * js[5, S_X],
                    s0[6] + ratio[6] * js[6, S_X], cyl, q_guess,
                )  # fmt: skip
                have_q = True
            v = q_guess[k]
        elif src == SRC_PA:
            v = js[k, S_PA]
        elif src == SRC_PB:
            v = js[k, S_PB]
        elif src == SRC_SUPPLY:
            v = ps[PS_P]
        else:
            v = env[E_T_OIL]
        ai[sen_ch[j]] = _signal(_sensor_measure_inl(v, tn, ss[j], sp[j]), sp[j])
    ai[io_fixed[4]] = env[E_LEVEL]
    ai[io_fixed[5]] = ps[PS_F]
    di[io_fixed[6]] = 1.0 if ps[PS_F] > 0.5 else 0.0
    di[io_fixed[7]] = env[E_PUMP_FAULT]


#: Compiled form of `plant_cycle_multirate_ref` (same source).
plant_cycle_multirate = njit(cache=True, error_model="numpy")(plant_cycle_multirate_ref)
_plant_body = njit(inline="always", error_model="numpy")(plant_cycle_multirate_ref)


@njit(cache=True, error_model="numpy")
def plant_cycle(
    t: float, dt: float, n_sub: int, ao: NDArray[np.float64], do: NDArray[np.float64],
    ai: NDArray[np.float64], di: NDArray[np.float64], js: NDArray[np.float64],
    jp: NDArray[np.float64], jpe: NDArray[np.float64], f_ext: NDArray[np.float64],
    m_eff: NDArray[np.float64], ps: NDArray[np.float64], pq: NDArray[np.float64],
    env: NDArray[np.float64], s0: NDArray[np.float64], ratio: NDArray[np.float64],
    q_guess: NDArray[np.float64], cyl: NDArray[np.float64], n_boom: int,
    sen_src: NDArray[np.int64], sen_ch: NDArray[np.int64], sp: NDArray[np.float64],
    ss: NDArray[np.float64], valve_ch: NDArray[np.int64], io_fixed: NDArray[np.int64],
) -> None:  # fmt: skip
    """Advance the plant from t to t + dt, every actuator at n_sub substeps
    (`plant_cycle_multirate_ref` with n_sub_idle = n_sub, inlined)."""
    _plant_body(
        t, dt, n_sub, n_sub, ao, do, ai, di, js, jp, jpe, f_ext, m_eff, ps, pq, env, s0, ratio,
        q_guess, cyl, n_boom, sen_src, sen_ch, sp, ss, valve_ch, io_fixed,
    )  # fmt: skip


@njit(cache=True)
def loads_nb(
    js: NDArray[np.float64], s0: NDArray[np.float64], q_guess: NDArray[np.float64],
    cyl: NDArray[np.float64], geo: NDArray[np.float64], body_frame: NDArray[np.int64],
    body_mass: NDArray[np.float64], body_com: NDArray[np.float64], drill: NDArray[np.float64],
    gravity: NDArray[np.float64], i_travel: int, travel: float, f_ext: NDArray[np.float64],
    m_eff: NDArray[np.float64], ratio: NDArray[np.float64],
) -> None:  # fmt: skip
    """Pose-dependent loads (module docstring): f_ext, m_eff per actuator, in place.

    The pose is q = actuators_to_joints(s0 + ratio·x) of the 7 boom actuators (q_guess seeds
    the rear-arm Newton and is updated); the drill travel is actuator i_travel's s (or
    ``travel`` if i_travel < 0). Boom actuators: jumboctl.boom.actuator_loads_nb; drill travel:
    the drill's weight along the feed, f = m_d g.u (N), and m_d (kg). At the piston:
    f_x = ratio·f, m_x = ratio²·m.
    """
    nb = 7
    s = np.empty(nb)
    for a in range(nb):
        s[a] = s0[a] + ratio[a] * js[a, S_X]
    q = actuators_to_joints_nb(s, cyl, q_guess)
    for a in range(nb):
        q_guess[a] = q[a]
    tr = travel if i_travel < 0 else s0[i_travel] + ratio[i_travel] * js[i_travel, S_X]
    tr = min(max(tr, 0.0), drill[3])
    f, m = actuator_loads_nb(q, geo, body_frame, body_mass, body_com, drill, tr, gravity, cyl)
    for a in range(nb):
        f_ext[a] = ratio[a] * f[a]
        m_eff[a] = ratio[a] * ratio[a] * m[a]
    if i_travel >= 0:
        _c, u = fk_nb(q, geo)
        k = ratio[i_travel]
        f_ext[i_travel] = k * drill[0] * (gravity[0] * u[0] + gravity[1] * u[1] + gravity[2] * u[2])
        m_eff[i_travel] = k * k * drill[0]


@dataclass
class Truth:
    """The simulated rig's true state (what no controller can see): joints q (rad|m), drill
    travel (m), actuator coordinates s, supply pressure (Pa), oil temperature (K)."""

    q: NDArray[np.float64]
    travel: float
    s: NDArray[np.float64]
    p_supply: float
    p_block: float
    t_oil: float
    frequency: float


class SimulatedRig:
    """The simulated rig (see the module docstring); an I/O provider for jumboctl.rig.Runtime.

    cfg: the rig data set; q0: start pose (rad|m, default the park pose); seed: sensor noise
    stream. Operator panel: `set_panel(estop_ok=..., enable=..., lever={actuator: -1..1})`.
    Faults: `inject_fault(name, kind, t_fault, **spec)` on a position sensor (actuator name) or
    an encoder ("enc.<joint>"); `inject_valve_fault`, `inject_leak`, `inject_pump_fault(on)`;
    `clear_faults(name | None)` repairs them (the sensor or valve as configured again).
    """

    def __init__(self, cfg: RigConfig, q0: NDArray[np.float64] | None = None, seed: int = 0):
        self.cfg = cfg
        self.iomap: IOMap = build_iomap(cfg)
        lay = rig_layout(cfg)
        self.layout = lay
        self.boom: Boom = lay.boom
        self.names = list(lay.names)
        self.dt = cfg.timing.fast_period
        self.n_sub = cfg.timing.n_sub
        self.cyl = lay.cyl
        self.n_boom = lay.n_boom
        self.params: list[JointParams] = list(lay.params)
        self.jp = np.stack([p.pack() for p in self.params])
        self.jpe = self.jp.copy()  # jp at the oil temperature (plant_cycle keeps it so)
        self.s0 = lay.s0.copy()
        self.ratio = lay.ratio.copy()
        self.stroke = lay.stroke.copy()
        self.i_travel = self.names.index(DRILL_TRAVEL) if DRILL_TRAVEL in self.names else -1
        # pump, thermal
        self.pump = load_pump(cfg.pump.set)
        self.pq = self.pump.pack()
        self.thermal = load_thermal(cfg.pump.thermal)
        self.tp = self.thermal.pack()
        # sensors: positions, encoders, chamber pressures, supply, oil temperature
        src: list[tuple[int, int]] = []
        ch: list[int] = []
        sens: list[_s.Sensor] = []
        for i, a in enumerate(cfg.actuators):
            sens.append(_s.load_sensor(a.position_sensor))
            src.append((SRC_ACTUATOR, i))
            ch.append(self.iomap.index("ai", f"pos.{a.name}"))
        for e in cfg.encoders:
            if e.joint not in JOINT_NAMES:
                raise ParameterError("encoders.joint", e.joint, " | ".join(JOINT_NAMES))
            sens.append(_s.load_sensor(e.sensor))
            src.append((SRC_JOINT, JOINT_NAMES.index(e.joint)))
            ch.append(self.iomap.index("ai", f"enc.{e.joint}"))
        for i, a in enumerate(cfg.actuators):
            for kind, pre in ((SRC_PA, "pa"), (SRC_PB, "pb")):
                sens.append(_s.load_sensor(a.pressure_sensor))
                src.append((kind, i))
                ch.append(self.iomap.index("ai", f"{pre}.{a.name}"))
        sens.append(_s.load_sensor(cfg.pump.pressure_sensor))
        src.append((SRC_SUPPLY, 0))
        ch.append(self.iomap.index("ai", "pump.pressure"))
        sens.append(_s.load_sensor(cfg.pump.temperature_sensor))
        src.append((SRC_OIL, 0))
        ch.append(self.iomap.index("ai", "pump.temperature"))
        self.sensors = sens
        self._sensors0 = tuple(sens)  # as configured: what clear_faults restores
        self.sen_src = np.array(src, dtype=np.int64)
        self.sen_ch = np.array(ch, dtype=np.int64)
        self.sp = np.stack([x.pack() for x in sens])
        self.ss = np.stack([_s.sensor_state() for _ in sens])
        self.valve_ch = self.iomap.indices("ao", [f"valve.{a}" for a in self.names])
        m = self.iomap
        self.io_fixed = np.array(
            [
                m.index("ao", "pump.frequency_set"),
                m.index("do", "valve_enable"),
                m.index("do", "pump.run"),
                m.index("do", "pump.unload"),
                m.index("ai", "pump.oil_level"),
                m.index("ai", "pump.frequency"),
                m.index("di", "pump.running"),
                m.index("di", "pump.fault"),
            ],
            dtype=np.int64,
        )
        self.env = np.zeros(N_ENV)
        self.env[E_T_VISC] = math.nan
        self.env[E_T_OIL] = cfg.pump.t_oil0
        self.env[E_G_LINE] = cfg.pump.supply_line_conductance
        self.env[E_G_DUMP] = _G_DUMP
        self.env[E_T_AMB] = cfg.pump.t_ambient
        self.env[E_LEVEL] = cfg.pump.oil_level
        self.t = 0.0
        self._seed = seed
        _s.seed_sensors(seed)
        self.inputs = self.iomap.new_inputs()
        self.inputs.set("estop_ok", 1.0)
        self.inputs.set("enable", 1.0)
        #: the drilling circuits and the rock (jumboctl.rig._drilling.SimDrill; `set_rock`)
        self.drilling: Any = None
        if self.i_travel >= 0:
            from jumboctl.rig._drilling import SimDrill

            self.drilling = SimDrill()
        q0 = np.asarray(cfg.motion.q_park if q0 is None else q0, dtype=float).reshape(7)
        self.reset_pose(q0, cfg.motion.travel_park)

    # ---- state ----------------------------------------------------------------------------
    def reset_pose(self, q: NDArray[np.float64], travel: float = 0.0) -> None:
        """Put the rig at rest at pose q (rad|m) and drill travel (m), pump stopped at tank."""
        s = _j2a(self.boom, q)
        n = len(self.names)
        self.js = np.zeros((n, len(initial_state(self.params[0]))))
        p_t = float(self.pq[11])
        self.q_guess = np.array(q, dtype=float)
        self.travel = float(travel)
        self.f_ext = np.zeros(n)
        self.m_eff = np.zeros(n)
        for i, a in enumerate(self.names):
            s_i = travel if a == DRILL_TRAVEL else s[i]
            x = (s_i - self.s0[i]) / self.ratio[i]
            self.js[i] = initial_state(self.params[i], x0=x, p_s=max(p_t, 1e5))
        self.ps = pump_initial_state(self.pump, 0.0)
        self.update_loads()
        for i in range(n):  # rebalance the chambers for the pose's gravity force
            x = self.js[i, S_X]
            self.js[i] = initial_state(self.params[i], x0=x, f_ext=self.f_ext[i], p_s=15e6)
        self._measure_once()

    def _measure_once(self) -> None:
        """Fill the input image from the current state (no plant motion)."""
        di = self.inputs.di
        ai = self.inputs.ai
        for j in range(self.sen_src.shape[0]):
            src, k = self.sen_src[j]
            v = self._source_value(int(src), int(k))
            reading = _s.sensor_measure(v, self.t, self.ss[j], self.sp[j])
            ai[self.sen_ch[j]] = _signal(reading, self.sp[j])
        ai[self.io_fixed[4]] = self.env[E_LEVEL]
        ai[self.io_fixed[5]] = self.ps[PS_F]
        di[self.io_fixed[6]] = 1.0 if self.ps[PS_F] > 0.5 else 0.0
        di[self.io_fixed[7]] = self.env[E_PUMP_FAULT]

    def _source_value(self, src: int, k: int) -> float:
        if src == SRC_ACTUATOR:
            return float(self.js[k, S_X])
        if src == SRC_JOINT:
            return float(self.truth().q[k])
        if src == SRC_PA:
            return float(self.js[k, S_PA])
        if src == SRC_PB:
            return float(self.js[k, S_PB])
        if src == SRC_SUPPLY:
            return float(self.ps[PS_P])
        return float(self.env[E_T_OIL])

    def actuator_coords(self) -> NDArray[np.float64]:
        """True actuator coordinates s (m, rad for the motor, drill travel m), all actuators."""
        return self.s0 + self.ratio * self.js[:, S_X]

    def truth(self) -> Truth:
        """The true state (for reports and tests)."""
        s = self.actuator_coords()
        q = actuators_to_joints_nb(s[: self.n_boom].copy(), self.cyl, self.q_guess.copy())
        travel = self.travel
        if self.i_travel >= 0:
            travel = float(s[self.i_travel])
        return Truth(
            q=np.asarray(q), travel=travel, s=s, p_supply=float(self.ps[PS_P]),
            p_block=float(self.env[E_P_BLOCK]), t_oil=float(self.env[E_T_OIL]),
            frequency=float(self.ps[PS_F]),
        )  # fmt: skip

    def update_loads(self) -> None:
        """Recompute f_ext and m_eff from the true pose (once per supervision period).

        The Runtime's fused tick makes the same loads_nb call in its compiled call
        (jumboctl.rig._runtime.fused_tick); tests/rig/test_motion.py holds both paths equal."""
        P = self.boom.params
        loads_nb(
            self.js, self.s0, self.q_guess, self.cyl, P.geo, P.body_frame, P.body_mass,
            P.body_com, P.drill, GRAVITY, self.i_travel, self.travel, self.f_ext, self.m_eff,
            self.ratio,
        )  # fmt: skip

    def advance_slow(self, dt: float) -> None:
        """The slow plant states over dt (s): oil temperature from the accumulated losses."""
        self.env[E_T_OIL] = thermal_step(
            self.env[E_T_OIL], self.env[E_LOSS], self.env[E_T_AMB], self.tp, dt
        )

    # ---- the I/O-provider interface ------------------------------------------------------------
    def read_inputs(self, image: object) -> None:
        """Copy the current input image into ``image`` (an InputImage)."""
        image.ai[:] = self.inputs.ai  # type: ignore[attr-defined]
        image.di[:] = self.inputs.di  # type: ignore[attr-defined]

    def step(self, outputs: object) -> None:
        """Apply the output image and advance the plant by one fast period (one cycle)."""
        plant_cycle(
            self.t, self.dt, self.n_sub, outputs.ao, outputs.do,  # type: ignore[attr-defined]
            self.inputs.ai, self.inputs.di, self.js, self.jp, self.jpe, self.f_ext, self.m_eff,
            self.ps, self.pq, self.env, self.s0, self.ratio, self.q_guess, self.cyl, self.n_boom,
            self.sen_src, self.sen_ch, self.sp, self.ss, self.valve_ch, self.io_fixed,
        )  # fmt: skip
        self.t += self.dt

    def plant_args(self) -> tuple[object, ...]:
        """The arrays `plant_cycle` takes after (t, dt, n_sub, ao, do) (for fused chunks)."""
        return (
            self.inputs.ai, self.inputs.di, self.js, self.jp, self.jpe, self.f_ext, self.m_eff,
            self.ps, self.pq, self.env, self.s0, self.ratio, self.q_guess, self.cyl, self.n_boom,
            self.sen_src, self.sen_ch, self.sp, self.ss, self.valve_ch, self.io_fixed,
        )  # fmt: skip

    # ---- operator panel and faults -------------------------------------------------------------
    def set_panel(
        self,
        estop_ok: bool | None = None,
        enable: bool | None = None,
        lever: dict[str, float] | None = None,
    ) -> None:
        """Operator panel: e-stop circuit, enabling device, levers (-1..1 by actuator name)."""
        if estop_ok is not None:
            self.inputs.set("estop_ok", 1.0 if estop_ok else 0.0)
        if enable is not None:
            self.inputs.set("enable", 1.0 if enable else 0.0)
        for name, v in (lever or {}).items():
            if not (math.isfinite(v) and -1.0 <= v <= 1.0):
                raise ParameterError(f"lever.{name}", v, "-1 <= lever <= 1")
            self.inputs.set(f"lever.{name}", v)

    def inject_fault(self, name: str, kind: str, t_fault: float, **spec: float) -> None:
        """Inject a sensor fault (jumboctl.sensors.FaultSpec kinds) from t_fault (s) on the
        position sensor of actuator ``name`` or on encoder 'enc.<joint>'."""
        chan = name if name.startswith("enc.") else f"pos.{name}"
        try:
            ch = self.iomap.index("ai", chan)
        except KeyError:
            allowed = ", ".join(self.names + [f"enc.{e.joint}" for e in self.cfg.encoders])
            raise ParameterError("fault.joint", name, allowed) from None
        j = int(np.nonzero(self.sen_ch == ch)[0][0])
        sensor = self.sensors[j]
        defaults = {"drift_rate": 0.01, "spike_probability": 0.02, "spike_amplitude": 0.05}
        fs = {"kind": kind, "t_fault": t_fault}
        if kind == "drift":
            fs["drift_rate"] = spec.get("drift_rate", defaults["drift_rate"])
        if kind == "spikes":
            fs["spike_probability"] = spec.get("spike_probability", defaults["spike_probability"])
            fs["spike_amplitude"] = spec.get("spike_amplitude", defaults["spike_amplitude"])
        fault = _s.FaultSpec.from_dict(fs)
        new = sensor.model_copy(update={"fault": fault})
        self.sensors[j] = new
        self.sp[j] = new.pack()

    def clear_faults(self, name: str | None = None) -> list[str]:
        """Repair injected faults; returns the channels repaired (an empty list: none were in).

        name: an actuator (its position sensor and its valve), an encoder 'enc.<joint>', or
        None: every sensor and valve, the supply leak and the inverter fault. A repaired sensor
        is the configured one again from its next sample; the program's joint stays in FAULT
        until its reset (jumboctl.rig.RigProgram.reset)."""
        if name is None:
            idx = list(range(len(self.sensors)))
            valves = list(range(len(self.names)))
        else:
            chan = name if name.startswith("enc.") else f"pos.{name}"
            try:
                ch = self.iomap.index("ai", chan)
            except KeyError:
                allowed = ", ".join(self.names + [f"enc.{e.joint}" for e in self.cfg.encoders])
                raise ParameterError("fault.joint", name, allowed) from None
            idx = [int(np.nonzero(self.sen_ch == ch)[0][0])]
            valves = [] if name.startswith("enc.") else [self.layout.index(name)]
        done: list[str] = []
        ai_names = list(self.iomap.ai)
        for j in idx:
            if self.sensors[j] is not self._sensors0[j]:
                self.sensors[j] = self._sensors0[j]
                self.sp[j] = self._sensors0[j].pack()
                done.append(ai_names[int(self.sen_ch[j])])
        for i in valves:
            base = self.params[i].pack()
            ks = (P_K_PA, P_K_PB, P_K_AT, P_K_BT)
            if any(self.jp[i, k] != base[k] for k in ks):
                for k in ks:
                    self.jp[i, k] = base[k]
                self.env[E_T_VISC] = math.nan
                done.append(f"valve.{self.names[i]}")
        if name is None:
            if self.env[E_LEAK] != 0.0:
                self.env[E_LEAK] = 0.0
                done.append("leak")
            if self.env[E_PUMP_FAULT] != 0.0:
                self.env[E_PUMP_FAULT] = 0.0
                done.append("pump.fault")
            if self.drilling is not None and self.drilling.ds[13] != 0.0:
                self.drilling.ds[13] = 0.0  # DS_FLUSH_FAULT
                done.append("flushing")
        return done

    def inject_valve_fault(self, name: str, factor: float) -> None:
        """A partly blocked valve of actuator ``name``: its four metering edges pass ``factor``
        (0..1) of their flow (contamination, a sticking spool); the joint then lags."""
        if not (math.isfinite(factor) and 0.0 <= factor <= 1.0):
            raise ParameterError("factor", factor, "0 <= factor <= 1")
        i = self.layout.index(name)
        base = self.params[i].pack()
        for k in (P_K_PA, P_K_PB, P_K_AT, P_K_BT):
            self.jp[i, k] = base[k] * factor
        self.env[E_T_VISC] = math.nan  # jpe is made again from jp at the next cycle

    def inject_leak(self, conductance: float) -> None:
        """A leak from the supply node to tank (m^3/(s Pa); a burst hose or a relief valve
        stuck open), added to the unloading valve's path whatever pump.unload says."""
        if not (math.isfinite(conductance) and conductance >= 0.0):
            raise ParameterError("conductance", conductance, ">= 0 m^3/(s Pa)")
        self.env[E_LEAK] = conductance

    def set_relief(self, p_set: float, p_full: float) -> None:
        """Change the relief valve's cracking and full-open pressures (Pa): a maladjusted or
        failed relief (a test of the over-pressure alarm)."""
        if not (1e5 < p_set < p_full <= 1e8):
            raise ParameterError("p_set, p_full", (p_set, p_full), "1e5 < p_set < p_full <= 1e8 Pa")
        self.pq[Q_PSET] = p_set
        self.pq[Q_PFULL] = p_full

    def set_oil(self, t_oil: float | None = None, level: float | None = None) -> None:
        """Set the oil temperature (K) and the tank level (fraction) (tests, scenarios)."""
        if t_oil is not None:
            if not (math.isfinite(t_oil) and 200.0 < t_oil < 450.0):
                raise ParameterError("t_oil", t_oil, "200 < t_oil < 450 K")
            self.env[E_T_OIL] = t_oil
        if level is not None:
            if not (math.isfinite(level) and 0.0 <= level <= 1.0):
                raise ParameterError("level", level, "0 <= level <= 1")
            self.env[E_LEVEL] = level

    def set_rock(
        self, rock: Any, face_travel: float | None = None, bit_diameter: float = 0.045,
        gap: float = 0.02,
    ) -> None:  # fmt: skip
        """The rock of the next hole (a jumboctl.plan.rock.RockProfile or its packed array)
        with the face at drill travel ``face_travel`` (m; default the true travel + gap)."""
        if self.drilling is None:
            raise ParameterError("rig", self.cfg.name, "a rig with a drill travel")
        if face_travel is None:
            face_travel = self.truth().travel + gap
        arr = rock.pack() if hasattr(rock, "pack") else np.asarray(rock, dtype=float)
        self.drilling.set_rock(arr, float(face_travel), float(bit_diameter))

    def inject_flushing_fault(self, kind: str) -> None:
        """A flushing fault: 'blocked' (a blocked bit), 'broken' (no water: a burst hose),
        'none' (repaired)."""
        kinds = {"none": 0.0, "blocked": 1.0, "broken": 2.0}
        if kind not in kinds:
            raise ParameterError("flushing fault", kind, " | ".join(kinds))
        if self.drilling is None:
            raise ParameterError("rig", self.cfg.name, "a rig with a drill travel")
        from jumboctl.hydraulics._drilling import DS_FLUSH_FAULT

        self.drilling.ds[DS_FLUSH_FAULT] = kinds[kind]

    def inject_pump_fault(self, on: bool = True) -> None:
        """Inverter fault: the inverter stops and reports pump.fault."""
        self.env[E_PUMP_FAULT] = 1.0 if on else 0.0


def park_state(cfg: RigConfig) -> NDArray[np.float64]:
    """The park pose of a rig data set (rad|m)."""
    return np.asarray(cfg.motion.q_park, dtype=float)
