"""Drilling on the rig: the drill-feed drive in force control and the drilling functions.

The drilling control is part of the fast task (every fast period, 1 ms), as a rig's drilling
control reacts within milliseconds: `drill_control` runs after the joint controllers'
`motion_cycle` and owns the drill-travel valve while drilling (that joint is OFF for the motion
task, its sensor checks still run). The supervision task (`DrillController.supervise`) turns
its phase changes into alarms and memory records and gives the joint back (HOLD) at the end.

Phases (PH_*, the MWD sample's ``phase``):

==============  ==========================================  =====================================
phase           what the control does                       leaves for
==============  ==========================================  =====================================
1 collaring     flushing and rotation on; the feed at       2 at the collaring depth
                collar_fraction of the drilling force under
                the approach speed limit; percussion at its
                collaring pressure once the bit touches
2 drilling      full feed force less RPCF; percussion       3 rotation pressure > p_antijam for
                follows the feed pressure                   t_antijam; 5 at the planned length
                                                            or the end of the feed
3 anti-jam      the bit back by jam_retract (speed          4 back by jam_retract; 6 not moving
  retract       control), rotation and flushing on          back with the rotation stalled
4 re-feed       down the free hole at v_approach (speed      2 refeed_length past the jam depth;
                control), the last 3 cm at 0.05 m/s, then   3 on a new trip
                refeed_fraction of the force until
                refeed_length past the jam depth
5 retract       percussion off, the bit back to the park    0 at the park travel (idle)
                travel at v_retract
6 stuck bit     full percussion, pull back with             4 freed (moved back); 7 after t_free
                retract_force, rotation on
7 stopped       all off, the drill held: flushing fault,    0 by `drill_retract` (5) or stop
                stuck bit, too many anti-jams, a safety
                stop or a drill-travel fault
==============  ==========================================  =====================================

Feed force control (a pressure-controlled feed in software): F = (p_A A_A - p_B A_B)/ratio
from the feed cylinder's chamber transmitters (the force at the carriage, N);
u_F = Kp (F* - F) + Ki ∫(F* - F) dt; a speed limit u_v = K_ff v* + K_v (v* - v) (v the draw-wire
speed, low-passed, 20 ms) caps it: u = min(u_F, u_v), the integrator held while capped
(conditional integration); then the motion task's valve-overlap compensation.
RPCF (rotation-pressure-controlled feed): F* = F_drill·clip(1 - (p_rot - p_rpcf)/(p_aj -
p_rpcf), f_min, 1). Feed-percussion following: p_perc* = p_coll + (p_n - p_coll)·clip((F -
F_coll)/(F_drill - F_coll), 0, 1), at least p_min_following while drilling.
Flushing supervision: pressure < p_min or flow < flow_min for t_fault -> stopped.
Depth: the travel from the drill-travel draw-wire minus the travel at contact (F > F*/2 at a
speed below 0.05 m/s); penetration rate: its derivative low-passed (0.2 s).

`drill_control_ref` is the readable reference, `drill_control` the same source compiled;
`drill_chunk` is the fused drilling chunk (motion task, drilling control, plant, drilling
circuits) the runtime runs while drilling; a test holds the paths equal.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from jumboctl import sensors as _s
from jumboctl._numba import take1, take2, take3, view
from jumboctl.fuzzy._lookup import PackedLUT
from jumboctl.hydraulics import (
    S_V,
    S_X,
)
from jumboctl.hydraulics._drilling import (
    D_DROT,
    D_EPSF,
    D_FCOLL,
    D_FDRILL,
    D_FLPMIN,
    D_FLQMIN,
    D_FLT,
    D_JFEED,
    D_JLEN,
    D_JMAX,
    D_JRET,
    D_KIF,
    D_KPF,
    D_KV,
    D_PAJ,
    D_PCOLL,
    D_PFMIN,
    D_PN,
    D_QROT,
    D_RPCF0,
    D_RPCFMIN,
    D_STDET,
    D_STF,
    D_STFREE,
    D_TAJ,
    D_VAPP,
    D_VRET,
    D_ZCOLL,
    DS_FGRAV,
    DS_FROCK,
    DS_PFL,
    DS_PPERC,
    DS_PROT,
    DS_QFL,
    DS_W,
    N_DOUT,
    O_FLUSH,
    O_PPERC,
    O_QROT,
    drill_plant,
)
from jumboctl.rig import _motion as mo
from jumboctl.rig._simrig import (
    _signal,
    plant_cycle_multirate,
)

if TYPE_CHECKING:
    from jumboctl.rig._program import RigProgram

PH_IDLE, PH_COLLAR, PH_DRILL, PH_ANTIJAM, PH_REFEED, PH_RETRACT, PH_STUCK, PH_STOPPED = range(8)
PHASE_NAMES = ("idle", "collaring", "drilling", "anti-jam retract", "re-feed", "retract",
               "stuck-bit sequence", "stopped")  # fmt: skip
#: why drilling ended (dc[DC_REASON])
(
    RS_NONE, RS_LENGTH, RS_FEED_END, RS_FLUSHING, RS_STUCK, RS_JAMS, RS_SAFETY, RS_FAULT,
    RS_COMMAND,
) = range(9)  # fmt: skip
REASON_TEXT = ("", "planned length reached", "end of the feed reached", "flushing fault",
               "stuck bit not freed", "too many anti-jam retracts", "safety stop (not enabled)",
               "drill-travel joint fault", "stopped by command")  # fmt: skip

# ---- the control's state dc[...] (fast task) -------------------------------------------------
(
    DC_PHASE, DC_T_PHASE, DC_LENGTH, DC_ZCOL, DC_DEPTH, DC_DMAX, DC_INT, DC_FSET, DC_F,
    DC_PFEED, DC_PPERC, DC_PROT, DC_PFL, DC_QFL, DC_W, DC_VPEN, DC_V, DC_YPREV, DC_AJ_T,
    DC_NJAM, DC_JAM_DEPTH, DC_RET_DEPTH, DC_STUCK_T, DC_FL_T, DC_REASON, DC_PARK, DC_TMAX,
    DC_DEPTH_F, DC_U, DC_PPERC_SET, DC_T_DRILL, DC_T_COLLAR, DC_STUCK_N, DC_STUCK_D,
) = range(34)  # fmt: skip
N_DC = 34

#: drilling transmitters (name, sensor data): the sim measures, the program scales back; 100 Hz
#: analogue cards like the chamber transmitters (the MWD needs >= 10 Hz, anti-jamming 50 ms)
_CARD = {"sensor": "pressure", "sample_rate": 100.0, "tau": 0.0}
DRILL_SENSORS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("percussion_pressure", {**_CARD, "range_max": 40e6}),
    ("rotation_pressure", {**_CARD, "range_max": 25e6}),
    ("flushing_pressure", {**_CARD, "range_max": 4e6, "noise_std": 2e3}),
    # a 4-20 mA flow meter and a speed transmitter (the transducer model, their own ranges)
    ("flushing_flow", {**_CARD, "range_max": 3e-3, "noise_std": 5e-6}),
    ("rotation_speed", {**_CARD, "range_max": 60.0, "noise_std": 0.05}),
)
#: the drill plant state each drilling transmitter measures
DRILL_SOURCES = np.array([DS_PPERC, DS_PROT, DS_PFL, DS_QFL, DS_W], dtype=np.int64)
N_DAI = len(DRILL_SENSORS)
_V_TAU = 0.02
_VPEN_TAU = 0.2
_E_MAX = 2.0e3  # N, the largest force error the feed force loop acts on (no overshoot at contact)
_REFEED_T = 30.0  # s, the longest re-feed (then it counts as an anti-jam: bounded by max_antijam)
_V_CREEP = 0.05  # m/s, bit speed limit in the last 3 cm back onto the bottom (re-feed)
_CONTACT_T = 0.2  # s the bit must rest under half the collaring force to count as contact


def _eng(sig: float, sc: NDArray[np.float64]) -> float:
    """Raw analogue signal -> engineering value (packed scaling: SCL_* of jumboctl.rig._program)."""
    if sc[0] != 0.0:
        return sig * sc[1]
    return sc[2] + (sig - sc[3]) * sc[4]


_eng_nb = njit(cache=True, inline="always")(_eng)
_compensate_nb = mo._compensate_nb


def _set_phase(dc: NDArray[np.float64], phase: int) -> None:
    dc[DC_PHASE] = float(phase)
    dc[DC_T_PHASE] = 0.0


_set_phase_nb = njit(cache=True, inline="always")(_set_phase)


def drill_control_ref(
    dt: float, dc: NDArray[np.float64], d: NDArray[np.float64], ai: NDArray[np.float64],
    dai: NDArray[np.float64], ao: NDArray[np.float64], cs: NDArray[np.float64],
    mp: NDArray[np.float64], gs: NDArray[np.float64], it: int, valve_ch: int, ch_pa: int,
    ch_pb: int, sc_p: NDArray[np.float64], dsc: NDArray[np.float64], geo: NDArray[np.float64],
    dout: NDArray[np.float64],
) -> None:  # fmt: skip
    """One fast period of the drilling control (module docstring) for the drill-travel joint
    ``it`` (geo: s0, ratio, A_A, A_B of its cylinder). Reads the feed chamber transmitters
    (ai[ch_pa], ai[ch_pb], scaling sc_p), the drilling transmitters dai (scalings dsc) and the
    joint's processed position cs[it, CS_Y]; writes ao[valve_ch], the drilling set-points dout
    and dc. Readable reference; `drill_control` is the same source compiled."""
    phase = int(dc[DC_PHASE])
    if phase == PH_IDLE:
        return
    dc[DC_T_PHASE] += dt
    # ---- sensors ----
    s0 = geo[0]
    ratio = geo[1]
    y = cs[it, mo.CS_Y]
    travel = s0 + ratio * y
    v_raw = ratio * (y - dc[DC_YPREV]) / dt
    dc[DC_YPREV] = y
    dc[DC_V] += (1.0 - math.exp(-dt / _V_TAU)) * (v_raw - dc[DC_V])
    pa = _eng_nb(ai[ch_pa], sc_p)
    pb = _eng_nb(ai[ch_pb], sc_p)
    F = (pa * geo[2] - pb * geo[3]) / ratio
    dc[DC_F] = F
    dc[DC_PFEED] = F * ratio / geo[2]  # the net feed pressure (p_A - p_B A_B/A_A)
    dc[DC_PPERC] = _eng_nb(dai[0], dsc[0])
    dc[DC_PROT] = _eng_nb(dai[1], dsc[1])
    dc[DC_PFL] = _eng_nb(dai[2], dsc[2])
    dc[DC_QFL] = _eng_nb(dai[3], dsc[3])
    dc[DC_W] = _eng_nb(dai[4], dsc[4])
    zcol = dc[DC_ZCOL]
    contact = zcol == zcol
    depth = travel - zcol if contact else 0.0
    if contact:
        a_v = 1.0 - math.exp(-dt / _VPEN_TAU)
        d_prev = dc[DC_DEPTH_F]
        dc[DC_DEPTH_F] += a_v * (depth - dc[DC_DEPTH_F])
        dc[DC_VPEN] = (dc[DC_DEPTH_F] - d_prev) / dt
        dc[DC_DEPTH] = depth
        if depth > dc[DC_DMAX]:
            dc[DC_DMAX] = depth
    F_drill = d[D_FDRILL]
    F_coll = d[D_FCOLL] * F_drill
    p_n = d[D_PN]
    p_coll = d[D_PCOLL] * p_n
    # ---- stops: safety, joint fault, flushing ----
    mode = int(cs[it, mo.CS_MODE])
    if phase != PH_STOPPED:
        if gs[mo.GS_ENABLED] == 0.0:
            dc[DC_REASON] = float(RS_SAFETY)
            _set_phase_nb(dc, PH_STOPPED)
            phase = PH_STOPPED
        elif mode == mo.MODE_FAULT:
            dc[DC_REASON] = float(RS_FAULT)
            _set_phase_nb(dc, PH_STOPPED)
            phase = PH_STOPPED
    flushing = phase in (PH_COLLAR, PH_DRILL, PH_ANTIJAM, PH_REFEED, PH_STUCK)
    if flushing and dc[DC_T_PHASE] + dc[DC_T_DRILL] + dc[DC_T_COLLAR] > 0.5:
        low = dc[DC_PFL] < d[D_FLPMIN] or dc[DC_QFL] < d[D_FLQMIN]
        dc[DC_FL_T] = dc[DC_FL_T] + dt if low else 0.0
        if dc[DC_FL_T] >= d[D_FLT]:
            dc[DC_REASON] = float(RS_FLUSHING)
            _set_phase_nb(dc, PH_STOPPED)
            phase = PH_STOPPED
    # ---- the phase machine: set-points ----
    f_set = 0.0
    v_lim = d[D_VAPP]
    speed_mode = False  # True: speed control at v_target (retracts)
    v_target = 0.0
    p_perc = 0.0
    q_rot = d[D_QROT]
    flush = 1.0
    if phase == PH_COLLAR:
        dc[DC_T_COLLAR] += dt
        f_set = F_coll
        if not contact:  # the bit at the face: the force built up and the drill stopped
            still = 0.5 * F_coll < F and abs(dc[DC_V]) < 0.02
            dc[DC_STUCK_T] = dc[DC_STUCK_T] + dt if still else 0.0
            if dc[DC_STUCK_T] >= _CONTACT_T:
                dc[DC_STUCK_T] = 0.0
                dc[DC_ZCOL] = travel
                dc[DC_DEPTH_F] = 0.0
                contact = True
        p_perc = p_coll if contact else 0.0
        if contact and depth >= d[D_ZCOLL]:
            _set_phase_nb(dc, PH_DRILL)
    elif phase in (PH_DRILL, PH_REFEED):
        dc[DC_T_DRILL] += dt
        k = (dc[DC_PROT] - d[D_RPCF0]) / (d[D_PAJ] - d[D_RPCF0])
        f_rpcf = min(max(1.0 - k, d[D_RPCFMIN]), 1.0)
        f_set = F_drill * f_rpcf
        if phase == PH_REFEED:
            f_set = min(f_set, d[D_JFEED] * F_drill)
            if depth > dc[DC_RET_DEPTH] - 0.03:  # near the bottom: creep onto it
                v_lim = _V_CREEP
            else:  # back down the free hole at the approach speed (no force-loop wind-up)
                speed_mode = True
                v_target = d[D_VAPP]
            if depth >= dc[DC_JAM_DEPTH] + d[D_JLEN]:
                _set_phase_nb(dc, PH_DRILL)
        x = (F - F_coll) / (F_drill - F_coll)
        p_perc = p_coll + (p_n - p_coll) * min(max(x, 0.0), 1.0)
        p_perc = max(p_perc, d[D_PFMIN])
        # anti-jamming trip (a re-feed that has not got through in _REFEED_T counts as one)
        dc[DC_AJ_T] = dc[DC_AJ_T] + dt if dc[DC_PROT] > d[D_PAJ] else 0.0
        if phase == PH_REFEED and dc[DC_T_PHASE] > _REFEED_T:
            dc[DC_AJ_T] = d[D_TAJ]
        if dc[DC_AJ_T] >= d[D_TAJ]:
            dc[DC_AJ_T] = 0.0
            dc[DC_NJAM] += 1.0
            if dc[DC_NJAM] > d[D_JMAX]:
                dc[DC_REASON] = float(RS_JAMS)
                _set_phase_nb(dc, PH_RETRACT)
            else:
                dc[DC_JAM_DEPTH] = max(dc[DC_JAM_DEPTH], depth)
                dc[DC_RET_DEPTH] = depth
                _set_phase_nb(dc, PH_ANTIJAM)
        elif depth >= dc[DC_LENGTH]:
            dc[DC_REASON] = float(RS_LENGTH)
            _set_phase_nb(dc, PH_RETRACT)
        elif travel >= dc[DC_TMAX]:
            dc[DC_REASON] = float(RS_FEED_END)
            _set_phase_nb(dc, PH_RETRACT)
    elif phase == PH_ANTIJAM:
        dc[DC_T_DRILL] += dt
        speed_mode = True
        v_target = -0.5 * d[D_VRET]
        p_perc = p_coll
        back = dc[DC_RET_DEPTH] - depth
        if back >= d[D_JRET] or depth <= 0.0:
            _set_phase_nb(dc, PH_REFEED)
        stalled = dc[DC_W] < 0.1 * 2.0 * math.pi * d[D_QROT] / d[D_DROT]
        if stalled and back < 0.01:
            dc[DC_STUCK_T] += dt
            if dc[DC_STUCK_T] >= d[D_STDET]:
                dc[DC_STUCK_T] = 0.0
                dc[DC_STUCK_N] += 1.0
                dc[DC_STUCK_D] = depth
                _set_phase_nb(dc, PH_STUCK)
        else:
            dc[DC_STUCK_T] = 0.0
    elif phase == PH_STUCK:
        dc[DC_T_DRILL] += dt
        f_set = -d[D_STF]
        v_lim = d[D_VRET]
        p_perc = p_n
        if dc[DC_STUCK_D] - depth >= 0.5 * d[D_JRET]:
            dc[DC_RET_DEPTH] = depth + 0.5 * d[D_JRET]
            _set_phase_nb(dc, PH_ANTIJAM)
        elif dc[DC_T_PHASE] >= d[D_STFREE]:
            dc[DC_REASON] = float(RS_STUCK)
            _set_phase_nb(dc, PH_STOPPED)
            phase = PH_STOPPED
    elif phase == PH_RETRACT:
        speed_mode = True
        v_target = -d[D_VRET]
        q_rot = d[D_QROT] if depth > 0.0 else 0.0
        flush = 1.0 if depth > 0.0 else 0.0
        if travel <= dc[DC_PARK]:
            _set_phase_nb(dc, PH_IDLE)
            phase = PH_IDLE
    if phase in (PH_STOPPED, PH_IDLE):
        ao[valve_ch] = 0.0
        dout[O_PPERC] = 0.0
        dout[O_QROT] = 0.0
        dout[O_FLUSH] = 0.0
        dc[DC_INT] = 0.0
        dc[DC_U] = 0.0
        return
    # ---- the feed valve ----
    p = mp[it]
    kff = p[mo.MP_KFF]
    v_rod = dc[DC_V] / ratio
    if speed_mode:
        vt = v_target / ratio
        u = kff * vt + d[D_KV] * (vt - v_rod)
        dc[DC_INT] = 0.0
        if travel <= dc[DC_PARK] + 0.05 and v_target < 0.0:
            u = 0.5 * u
    else:
        e = min(f_set - F, _E_MAX)  # the force rises in steps of at most _E_MAX
        u_f = d[D_KPF] * e + dc[DC_INT]
        vl = v_lim / ratio
        u_v = kff * vl + d[D_KV] * (vl - v_rod)
        if u_f > u_v:
            u = u_v
        else:
            u = u_f
            dc[DC_INT] += d[D_KIF] * e * dt
            lim = p[mo.MP_U_MAX]
            dc[DC_INT] = min(max(dc[DC_INT], -lim), lim)
    dc[DC_FSET] = f_set
    if travel >= dc[DC_TMAX] + 0.02 and u > 0.0:
        u = 0.0
    u = _compensate_nb(u, p[mo.MP_DB], p[mo.MP_U_MAX], d[D_EPSF])
    dc[DC_U] = u
    ao[valve_ch] = u
    dc[DC_PPERC_SET] = p_perc
    dout[O_PPERC] = p_perc
    dout[O_QROT] = q_rot
    dout[O_FLUSH] = flush


#: Compiled form of `drill_control_ref` (same source).
drill_control = njit(cache=True, error_model="numpy")(drill_control_ref)


def drill_sensors_ref(
    t: float, ds: NDArray[np.float64], src: NDArray[np.int64], dsp: NDArray[np.float64],
    dss: NDArray[np.float64], dai: NDArray[np.float64],
) -> None:  # fmt: skip
    """The drilling transmitters read the drill plant state ds[src[j]] into dai (signals); a
    held sample without a lag is skipped as in plant_cycle (the card keeps its value)."""
    for j in range(src.shape[0]):
        period = dsp[j, _s.P_SAMPLE_PERIOD]
        if (
            period > 0.0
            and dsp[j, _s.P_TAU] == 0.0
            and dss[j, _s.S_INIT] != 0.0
            and t < dss[j, _s.S_T_NEXT] - 1e-9 * period
        ):
            continue
        dai[j] = _signal(_s.sensor_measure(ds[src[j]], t, dss[j], dsp[j]), dsp[j])


drill_sensors = njit(cache=True, error_model="numpy")(drill_sensors_ref)


@njit(cache=True, error_model="numpy")
def drill_chunk(
    n_steps: int, t0: float, dt: float, n_sub: int, n_sub_idle: int,
    ai: NDArray[np.float64], di: NDArray[np.float64],
    ao: NDArray[np.float64], do: NDArray[np.float64],
    mp: NDArray[np.float64], sp: NDArray[np.float64], cs: NDArray[np.float64],
    pr: NDArray[np.float64], fz: NDArray[np.float64], lut: Any, gs: NDArray[np.float64],
    pos_idx: NDArray[np.int64], valve_idx: NDArray[np.int64], lever_idx: NDArray[np.int64],
    gains: NDArray[np.float64],
    js: NDArray[np.float64], jp: NDArray[np.float64], jpe: NDArray[np.float64],
    f_ext: NDArray[np.float64],
    m_eff: NDArray[np.float64], ps: NDArray[np.float64], pq: NDArray[np.float64],
    env: NDArray[np.float64], s0: NDArray[np.float64], ratio: NDArray[np.float64],
    q_guess: NDArray[np.float64],
    cyl: NDArray[np.float64], n_boom: int, sen_src: NDArray[np.int64],
    sen_ch: NDArray[np.int64], ssp: NDArray[np.float64], sss: NDArray[np.float64],
    valve_ch: NDArray[np.int64], io_fixed: NDArray[np.int64],
    dc: NDArray[np.float64], dp: NDArray[np.float64], dai: NDArray[np.float64],
    it: int, ch_pa: int, ch_pb: int, sc_p: NDArray[np.float64], dsc: NDArray[np.float64],
    geo: NDArray[np.float64], dout: NDArray[np.float64], ds: NDArray[np.float64],
    rock: NDArray[np.float64], dsrc: NDArray[np.int64], dsp: NDArray[np.float64],
    dss: NDArray[np.float64],
) -> None:  # fmt: skip
    """n_steps fast cycles while drilling: the motion task, the drilling control, the plant
    (the feed cylinder loaded by the rock's force on the bit), the drilling circuits and
    their transmitters (module docstring). The same order as `drill_cycle_ref`."""
    vt = valve_idx[it]
    for k in range(n_steps):
        t = t0 + k * dt
        mo.motion_cycle(t, dt, ai, di, ao, do, mp, sp, cs, pr, fz, lut, gs, pos_idx, valve_idx,
                        lever_idx, gains)  # fmt: skip
        drill_control(dt, dc, dp, ai, dai, ao, cs, mp, gs, it, vt, ch_pa, ch_pb, sc_p, dsc, geo,
                      dout)  # fmt: skip
        f_ext[it] = ds[DS_FGRAV] - ratio[it] * ds[DS_FROCK]
        plant_cycle_multirate(t, dt, n_sub, n_sub_idle, ao, do, ai, di, js, jp, jpe, f_ext, m_eff,
                              ps, pq, env, s0, ratio, q_guess, cyl, n_boom, sen_src, sen_ch, ssp,
                              sss, valve_ch, io_fixed)  # fmt: skip
        z = s0[it] + ratio[it] * js[it, S_X]
        v = ratio[it] * js[it, S_V]
        drill_plant(ds, dout, dp, rock, z, v, dt)
        drill_sensors(t + dt, ds, dsrc, dsp, dss, dai)


F8, I8 = np.float64, np.int64
#: ArgTable layout of `drill_tick` (dtype, ndim), in order: the images ai, di, ao, do; the
#: program's fast_args (the lookup table as g0, g1, table); the plant's plant_args after its
#: input card without n_boom (as jumboctl.rig._runtime.FUSED_SPEC up to the trace); then the
#: drilling arrays dc, dp, dai, sc_p, dsc, geo, dout (the program's), ds, rock (the plant's),
#: DRILL_SOURCES, dsp, dss.
DRILL_SPEC: tuple[tuple[Any, int], ...] = (
    (F8, 1), (F8, 1), (F8, 1), (F8, 1),
    (F8, 2), (F8, 2), (F8, 2), (F8, 2), (F8, 2), (F8, 1), (F8, 1), (F8, 3), (F8, 1),
    (I8, 1), (I8, 1), (I8, 1), (F8, 1),
    (F8, 2), (F8, 2), (F8, 2), (F8, 1), (F8, 1), (F8, 1), (F8, 1),
    (F8, 1), (F8, 1), (F8, 1), (F8, 1), (F8, 1), (I8, 2), (I8, 1), (F8, 2), (F8, 2),
    (I8, 1), (I8, 1),
    (F8, 1), (F8, 1), (F8, 1), (F8, 1), (F8, 2), (F8, 1), (F8, 1),
    (F8, 1), (F8, 2), (I8, 1), (F8, 2), (F8, 2),
)  # fmt: skip


@njit(cache=True, error_model="numpy")
def drill_tick(
    tab_addr: int, n_tab: int, n_steps: int, t0: float, dt: float, n_sub: int, n_sub_idle: int,
    n_boom: int, it: int, ch_pa: int, ch_pb: int,
) -> None:  # fmt: skip
    """`drill_chunk` on the arrays of an ArgTable (layout DRILL_SPEC) at address tab_addr:
    one call of numba's dispatcher with scalars only (the ~47 arrays cost ~0.2 us each to
    pass, ~30 us per 20 ms tick), and views that cost no reference counting
    (jumboctl._numba). Values are those of `drill_chunk` bit for bit."""
    tab = view(tab_addr, (n_tab,), I8)
    k = 0
    ai, k = take1(tab, k, F8)
    di, k = take1(tab, k, F8)
    ao, k = take1(tab, k, F8)
    do, k = take1(tab, k, F8)
    mp, k = take2(tab, k, F8)
    sp, k = take2(tab, k, F8)
    cs, k = take2(tab, k, F8)
    pr, k = take2(tab, k, F8)
    fz, k = take2(tab, k, F8)
    g0, k = take1(tab, k, F8)
    g1, k = take1(tab, k, F8)
    table, k = take3(tab, k, F8)
    gs, k = take1(tab, k, F8)
    pos_idx, k = take1(tab, k, I8)
    valve_idx, k = take1(tab, k, I8)
    lever_idx, k = take1(tab, k, I8)
    gains, k = take1(tab, k, F8)
    js, k = take2(tab, k, F8)
    jp, k = take2(tab, k, F8)
    jpe, k = take2(tab, k, F8)
    f_ext, k = take1(tab, k, F8)
    m_eff, k = take1(tab, k, F8)
    ps, k = take1(tab, k, F8)
    pq, k = take1(tab, k, F8)
    env, k = take1(tab, k, F8)
    s0, k = take1(tab, k, F8)
    ratio, k = take1(tab, k, F8)
    q_guess, k = take1(tab, k, F8)
    cyl, k = take1(tab, k, F8)
    sen_src, k = take2(tab, k, I8)
    sen_ch, k = take1(tab, k, I8)
    ssp, k = take2(tab, k, F8)
    sss, k = take2(tab, k, F8)
    valve_ch, k = take1(tab, k, I8)
    io_fixed, k = take1(tab, k, I8)
    dc, k = take1(tab, k, F8)
    dp, k = take1(tab, k, F8)
    dai, k = take1(tab, k, F8)
    sc_p, k = take1(tab, k, F8)
    dsc, k = take2(tab, k, F8)
    geo, k = take1(tab, k, F8)
    dout, k = take1(tab, k, F8)
    ds, k = take1(tab, k, F8)
    rock, k = take2(tab, k, F8)
    dsrc, k = take1(tab, k, I8)
    dsp, k = take2(tab, k, F8)
    dss, k = take2(tab, k, F8)
    drill_chunk(
        n_steps, t0, dt, n_sub, n_sub_idle, ai, di, ao, do, mp, sp, cs, pr, fz,
        PackedLUT(g0, g1, table), gs, pos_idx, valve_idx, lever_idx, gains, js, jp, jpe, f_ext,
        m_eff, ps, pq, env, s0, ratio, q_guess, cyl, n_boom, sen_src, sen_ch, ssp, sss,
        valve_ch, io_fixed, dc, dp, dai, it, ch_pa, ch_pb, sc_p, dsc, geo, dout, ds, rock, dsrc,
        dsp, dss,
    )  # fmt: skip


def drill_cycle_ref(
    rt: Any, t: float, dt: float, pg: RigProgram, sim: Any, cycle: Any, control: Any,
    plant: Any,
) -> None:  # fmt: skip
    """One fast cycle of the drilling path from Python, in `drill_chunk`'s order: the motion
    task (``cycle``), the drilling control (``control``), the plant step (compiled
    `plant_cycle_multirate`, as the unfused path steps the compiled plant), the drilling
    circuits (``plant``) and their transmitters. The runtime's unfused path (a test holds it
    equal to `drill_chunk` with the reference functions)."""
    dr = pg.drill
    sd = sim.drilling
    it = dr.it
    cycle(t, dt, rt.inputs.ai, rt.inputs.di, rt.outputs.ao, rt.outputs.do, *pg.fast_args())
    control(dt, dr.dc, dr.dp, rt.inputs.ai, dr.dai, rt.outputs.ao, pg.cs, pg.mp, pg.gs, it,
            int(pg.valve_idx[it]), dr.ch_pa, dr.ch_pb, dr.sc_p, dr.dsc, dr.geo,
            dr.dout)  # fmt: skip
    sim.f_ext[it] = sd.ds[DS_FGRAV] - sim.ratio[it] * sd.ds[DS_FROCK]
    sim.t = t
    idle = sd.n_sub_idle if sd.n_sub_idle > 0 else sim.n_sub
    plant_cycle_multirate(t, dt, sim.n_sub, idle, rt.outputs.ao, rt.outputs.do, *sim.plant_args())
    sim.t = t + dt
    sim.read_inputs(rt.inputs)
    z = sim.s0[it] + sim.ratio[it] * sim.js[it, S_X]
    v = sim.ratio[it] * sim.js[it, S_V]
    plant(sd.ds, dr.dout, sd.dp, sd.rock, z, v, dt)
    drill_sensors(t + dt, sd.ds, DRILL_SOURCES, sd.dsp, sd.dss, sd.dai)
    dr.dai[:] = sd.dai


class SimDrill:
    """The simulated rig's drilling side: the drilling circuits' state, the rock of the hole
    being drilled, the drilling transmitters (jumboctl.hydraulics._drilling)."""

    def __init__(self, params: Any = None) -> None:
        from jumboctl.hydraulics._drilling import drill_plant_state, load_rock_drill

        self.params = params if params is not None else load_rock_drill()
        self.dp = self.params.pack()
        self.ds = drill_plant_state()
        self.rock = np.array([[0.0, 1e9, self.params.rock.specific_energy, 0.0, 0.0, 1.0]])
        sens = [_s.load_sensor(dict(v)) for _n, v in DRILL_SENSORS]
        self.dsp = np.stack([x.pack() for x in sens])
        self.dss = np.stack([_s.sensor_state() for _ in sens])
        self.dai = np.zeros(N_DAI)
        sim = self.params.simulation
        #: plant substeps per fast period of an idle actuator while drilling (0: the rig's n_sub)
        self.n_sub_idle = sim.n_sub_idle
        #: the pose loads refreshed every loads_every-th supervision tick while drilling
        self.loads_every = sim.loads_every
        for j, x in enumerate(sens):
            self.dai[j] = _signal(0.0, self.dsp[j]) if x.range_min <= 0.0 else 0.0

    def set_rock(self, rock: NDArray[np.float64], face_travel: float, bit_diameter: float) -> None:
        """The next hole: its rock (RockProfile.pack()), the drill travel (m) at which the bit
        meets the face, the bit diameter (m)."""
        from jumboctl.hydraulics._drilling import (
            DS_ACTIVE,
            DS_FREED,
            DS_GRIP_Z,
            DS_HAMMER,
            DS_ZB,
            DS_ZCOL,
        )  # fmt: skip

        r = np.asarray(rock, dtype=float)
        if r.ndim != 2 or r.shape[1] != self.rock.shape[1] or r.shape[0] < 1:
            raise ValueError(f"rock: an (n, {self.rock.shape[1]}) array of zones")
        fault = self.ds[13]
        keep = self.ds[[DS_PPERC, DS_PROT, DS_W, DS_PFL, DS_QFL]].copy()
        self.ds[:] = 0.0
        self.ds[[DS_PPERC, DS_PROT, DS_W, DS_PFL, DS_QFL]] = keep
        self.ds[13] = fault
        self.rock = r.copy()
        self.dp = self.params.pack(bit_diameter)
        self.ds[DS_ZCOL] = face_travel
        self.ds[DS_ZB] = face_travel
        self.ds[DS_GRIP_Z] = math.nan
        self.ds[DS_FREED] = 0.0
        self.ds[DS_HAMMER] = 0.0
        self.ds[DS_ACTIVE] = 1.0

    def truth(self) -> dict[str, float]:
        """The drilling circuits' true state (SI): what no sensor adds noise to."""
        from jumboctl.hydraulics._drilling import DS_FC, DS_VPEN, DS_ZB, DS_ZCOL

        d = self.ds
        return {
            "depth_m": float(d[DS_ZB] - d[DS_ZCOL]), "penetration_rate_m_s": float(d[DS_VPEN]),
            "contact_force_N": float(d[DS_FC]), "percussion_pressure_Pa": float(d[DS_PPERC]),
            "rotation_pressure_Pa": float(d[DS_PROT]), "rotation_speed_rad_s": float(d[DS_W]),
            "flushing_pressure_Pa": float(d[DS_PFL]), "flushing_flow_m3_s": float(d[DS_QFL]),
        }  # fmt: skip


class DrillController:
    """The program's drilling functions (module docstring): commands, the supervision part
    (alarms, memory records, the joint handed back), the MWD sample (`status`)."""

    def __init__(self, pg: RigProgram, params: Any = None) -> None:
        from jumboctl.hydraulics._drilling import load_rock_drill
        from jumboctl.rig._config import DRILL_TRAVEL
        from jumboctl.rig._program import _Scaling

        self.pg = pg
        self.params = params if params is not None else load_rock_drill()
        self.dp = self.params.pack()
        self.it = pg.names.index(DRILL_TRAVEL)
        self.ch_pa, self.ch_pb, sc = pg._chambers[self.it]
        self.sc_p = sc.packed.copy()
        self.dsc = np.stack(
            [_Scaling(_s.load_sensor(dict(v)).pack()).packed for _n, v in DRILL_SENSORS]
        )
        self.dai = np.zeros(N_DAI)  # the drilling input card (the simulated rig writes it)
        lay = pg.layout
        cyl = lay.params[self.it].cylinder
        a_a = math.pi * cyl.bore**2 / 4.0  # type: ignore[union-attr]
        a_b = a_a - math.pi * cyl.rod**2 / 4.0  # type: ignore[union-attr]
        self.geo = np.array([lay.s0[self.it], lay.ratio[self.it], a_a, a_b])
        self.dc = np.zeros(N_DC)
        self.dout = np.zeros(N_DOUT)
        self.hole = ""
        self._prev = PH_IDLE
        self._reason_prev = RS_NONE
        self._aj_pending = False
        self._t_aj = -math.inf
        #: the last hole's result (None while drilling or before the first)
        self.result: dict[str, Any] | None = None
        self.log: list[tuple[float, int]] = []

    @property
    def active(self) -> bool:
        """Drilling (any phase but idle): the fast task runs the drilling path."""
        return self.dc[DC_PHASE] != PH_IDLE

    @property
    def phase(self) -> int:
        return int(self.dc[DC_PHASE])

    def start(
        self, length: float, diameter: float = 0.045, hole: str = "hole"
    ) -> tuple[bool, str]:
        """Drill a hole of ``length`` m with a bit of ``diameter`` m from where the drill is."""
        pg = self.pg
        if not (math.isfinite(length) and 0.1 <= length <= 10.0):
            return False, f"length {length!r} m outside 0.1 .. 10"
        if not (math.isfinite(diameter) and 0.01 <= diameter <= 0.3):
            return False, f"diameter {diameter!r} m outside 0.01 .. 0.3"
        if pg.state != "active":
            return False, f"rig not active ({pg.state}: {pg.state_reason})"
        if pg.operation != "auto":
            return False, "operator mode is manual; select auto"
        if pg.move is not None:
            return False, "a move is in progress"
        if self.active:
            return False, f"already drilling ({PHASE_NAMES[self.phase]})"
        mode = int(pg.cs[self.it, mo.CS_MODE])
        if mode == mo.MODE_FAULT:
            return False, "drill_travel in fault; reset"
        self.dp = self.params.pack(diameter)
        dc = self.dc
        dc[:] = 0.0
        dc[DC_LENGTH] = length
        dc[DC_ZCOL] = math.nan
        lay = pg.layout
        i = self.it
        dc[DC_TMAX] = lay.s0[i] + lay.ratio[i] * pg.x_max[i]
        dc[DC_PARK] = max(pg.cfg.motion.travel_park, lay.s0[i] + lay.ratio[i] * pg.x_min[i] + 0.01)
        dc[DC_YPREV] = pg.cs[i, mo.CS_Y]
        dc[DC_JAM_DEPTH] = -1.0
        pg._set_joint_mode(i, mo.MODE_OFF)  # the drilling control owns the valve
        _set_phase(dc, PH_COLLAR)
        self.hole = hole
        self.result = None
        self.log = [(pg.t, PH_COLLAR)]
        self._prev = PH_COLLAR
        self._reason_prev = RS_NONE
        pg._log("drilling", hole, f"drilling started: {length:.2f} m, bit {diameter * 1e3:.0f} mm")
        return True, ""

    def retract(self) -> tuple[bool, str]:
        """Pull the drill back to its park travel (after a stop, or to end a hole early)."""
        if self.pg.state != "active":
            return False, f"rig not active ({self.pg.state})"
        if self.phase == PH_IDLE:
            if int(self.pg.cs[self.it, mo.CS_MODE]) == mo.MODE_FAULT:
                return False, "drill_travel in fault; reset"
            self.pg._set_joint_mode(self.it, mo.MODE_OFF)
        if self.dc[DC_REASON] == RS_NONE:
            self.dc[DC_REASON] = float(RS_COMMAND)
        if math.isnan(self.dc[DC_ZCOL]):
            self.dc[DC_ZCOL] = self.pg.travel_meas  # depth 0 from here: no flushing needed
        _set_phase(self.dc, PH_RETRACT)
        return True, ""

    def stop(self, reason: str = "stop command") -> None:
        """Stop drilling at once (all off, the drill held)."""
        if self.active and self.phase != PH_STOPPED:
            self.dc[DC_REASON] = float(RS_COMMAND)
            _set_phase(self.dc, PH_STOPPED)
            self.pg._log("drilling", self.hole, f"drilling stopped: {reason}")

    def abandon(self, reason: str) -> None:
        """End drilling at once without a retract (the drill stays where it is; the next move
        takes it back): idle, the joint back to HOLD when the rig is active."""
        if not self.active:
            return
        self.dout[:] = 0.0
        _set_phase(self.dc, PH_IDLE)
        i = self.it
        pg = self.pg
        if int(pg.cs[i, mo.CS_MODE]) != mo.MODE_FAULT and pg.state == "active":
            pg._set_joint_mode(i, mo.MODE_HOLD)
        pg._log("drilling", self.hole, f"drilling abandoned: {reason}")
        self.log.append((pg.t, PH_IDLE))
        self._prev = PH_IDLE

    def status(self) -> dict[str, float]:
        """The MWD sample (contract MWD_FIELDS) as the rig's sensors read it (SI)."""
        dc = self.dc
        return {
            "t_s": float(self.pg.t),
            "depth_m": float(dc[DC_DEPTH]),
            "penetration_rate_m_s": float(dc[DC_VPEN]),
            "feed_pressure_Pa": float(dc[DC_PFEED]),
            "percussion_pressure_Pa": float(dc[DC_PPERC]),
            "rotation_pressure_Pa": float(dc[DC_PROT]),
            "flushing_pressure_Pa": float(dc[DC_PFL]),
            "flushing_flow_m3_s": float(dc[DC_QFL]),
            "rotation_speed_rad_s": float(dc[DC_W]),
            "feed_force_N": float(dc[DC_F]),
            "phase": float(dc[DC_PHASE]),
        }

    def supervise(self, t: float) -> None:
        """The supervision part (every supervision tick): alarms, records, the end of a hole."""
        pg = self.pg
        dc = self.dc
        ph = int(dc[DC_PHASE])
        upd = pg.alarms.update
        src = self.hole or "drill"
        if ph == PH_ANTIJAM or self._prev == PH_ANTIJAM or self._aj_pending:
            upd(t, "DRILL_ANTIJAM", src, ph == PH_ANTIJAM, float(dc[DC_PROT]))
            self._aj_pending = ph == PH_ANTIJAM or t - self._t_aj < 2.0  # the off-delay runs
            if ph == PH_ANTIJAM:
                self._t_aj = t
        reason = int(dc[DC_REASON])
        if ph != self._prev:
            self.log.append((t, ph))
            data = {"phase": PHASE_NAMES[ph], "depth_m": float(dc[DC_DEPTH]),
                    "anti_jams": int(dc[DC_NJAM]), "reason": REASON_TEXT[reason]}  # fmt: skip
            pg._log("drilling", src, f"{PHASE_NAMES[self._prev]} -> {PHASE_NAMES[ph]}"
                    + (f" ({REASON_TEXT[reason]})" if reason else ""), data)  # fmt: skip
            if reason == RS_FLUSHING and self._reason_prev != RS_FLUSHING:
                upd(t, "FLUSHING_LOW", src, True, float(dc[DC_PFL]))
            if reason == RS_STUCK and self._reason_prev != RS_STUCK:
                upd(t, "DRILL_STUCK", src, True, float(dc[DC_DEPTH]))
            if reason == RS_JAMS and self._reason_prev != RS_JAMS:
                upd(t, "DRILL_ANTIJAM_LIMIT", src, True, float(dc[DC_NJAM]))
            if ph in (PH_STOPPED, PH_IDLE) or (ph == PH_RETRACT and reason != RS_COMMAND):
                self.result = self._result(t, reason)
            if ph == PH_IDLE:
                i = self.it
                if int(pg.cs[i, mo.CS_MODE]) == mo.MODE_OFF and pg.state == "active":
                    pg._set_joint_mode(i, mo.MODE_HOLD)  # (not when a move took it already)
                for code in ("FLUSHING_LOW", "DRILL_STUCK", "DRILL_ANTIJAM_LIMIT"):
                    upd(t, code, src, False)
            self._prev = ph
            self._reason_prev = reason

    def _result(self, t: float, reason: int) -> dict[str, Any]:
        dc = self.dc
        ok = reason == RS_LENGTH
        return {
            "hole": self.hole, "status": "drilled" if ok else "incomplete",
            "reason": REASON_TEXT[reason], "reason_code": reason,
            "depth_m": float(dc[DC_DMAX]), "planned_m": float(dc[DC_LENGTH]),
            "anti_jams": int(dc[DC_NJAM]), "stuck_sequences": int(dc[DC_STUCK_N]),
            "t_collar_s": float(dc[DC_T_COLLAR]), "t_drill_s": float(dc[DC_T_DRILL]),
            "t_end_s": t,
        }  # fmt: skip
