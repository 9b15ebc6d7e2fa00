"""The fast motion task: one joint controller per actuator, every fast period (default 1 ms).

Each controller has the two modules of seed Figure 6(b):

**Motion-information processing** (per actuator, per cycle)
    raw signal -> engineering value: analogue x = range_min + (sig - sig_lo)·k_eng (the
    transmitter's linear scaling, IEC 60381-1), encoder x = counts·resolution;
    plausibility: the NAMUR NE 43 band of the signal (jumboctl.sensors.reading_status: open
    wire / short -> fault at once); rate of change: a step |x - y| > rate_limit·dt + 2 quanta
    is rejected (the last plausible
    value is kept) and counted in a leaky counter
    c <- c·exp(-dt/1 s) + 1; c >= 5 (five rejections within about a second) is a sensor fault;
    (8 sigma of the sensor's stated noise is allowed on top);
    stuck (no motion despite an open valve): over windows of stuck_time, the travel the valve
    opening should produce by the feedforward model, E = sum (|u_f| - db)/kff · dt (u_f the
    command low-passed with tau 50 ms, counted while the reference moves and the opening
    exceeds stuck_opening of the span), is compared with the measured path length; a window
    (reset whenever the reference stops) in which the reference travelled more than 10
    stuck_motion, E > 10 stuck_motion and the measured path is below 0.1 E is a fault: a stuck
    sensor, or a valve or hose
    failure; the joint is stopped either way. (At hold a loaded motor or a leaking cylinder
    keeps a valve open without motion, so the check does not run there.) A slowly drifting
    reading is not observable from one sensor: it is caught where a redundant encoder exists
    (supervision task) and otherwise only by the software limits. The check pauses while the
    supervision task reports the supply pressure below p_low (GS_SUPPLY_OK = 0): a sagging
    supply slows every joint, which is not a sensor fault.
    Redundant encoders and the cylinder-to-joint mapping are checked at the supervision rate
    (jumboctl.rig._program), as they need the boom geometry.

**Drive control**
    reference r and velocity v by mode:
        MANUAL  v = lever·jog_speed (ramped at a_max), r <- r + v·dt; lever is the cab
                lever (ai lever.<actuator>) or, while that is at rest (|lever| < 1e-3), the
                remote lever CS_JOG (a remote panel's jog: set by the program's `jog`
                command and cleared at its dead-man deadline by the supervision task)
        AUTO    (r, v) = the three-phase profile (seed §2.2; jumboctl.control.profile_sample)
        HOLD    v = 0, r held; once |r - y| < tolerance/2 for 0.1 s the joint PARKS: valve
                closed (u = 0, the trapped oil holds the load, PID state cleared), until
                |r - y| > tolerance (hysteresis; no limit cycle on the valve's overlap and
                hysteresis, and no energy spent holding still)
    r is clamped to the software limits [x_min, x_max];
    u_fb = fuzzy PID (seed §2.3; jumboctl.control.fuzzy_pid_step, lookup-table inference) or
    PID (pid_step), both on the piston coordinate x (m) or motor angle (rad);
    u_fb *= g, the gain schedule g = 1 - CS_GRED in (0, 1] set by the supervision task from
    the pose (jumboctl.rig._program: mass_ref / m_eff; 1, the default, changes nothing);
    u = u_fb + kff·v (velocity feedforward: the valve opening the profile needs);
    valve-overlap (deadband) compensation u_c = u + db·sign(u) for |u| >= eps, and the
    continuous ramp u_c = u·(1 + db/eps) inside |u| < eps, then |u_c| <= u_max, with
    eps = min(db/10, Kp0·tolerance/2): the valve opens before the error reaches half the
    positioning tolerance, so the P action alone (not a slow integrator) brings a heavy joint
    into its tolerance band.
    A following error |r - y| > following_error held for following_time is a fault.
    Output saturation held for saturation_time raises a flag (an alarm, not a stop).

**Speed override** (PLCopen MC_SetOverride's velocity factor, per program): the supervision
    task sets a speed reduction GS_OVR_SET in 0..1 (0: full speed, the default of a zeroed gs;
    1: stop); the reduction in force GS_OVR follows it at _OVR_RATE per second (2/s: from full
    speed to a stop in 0.5 s, the a_max = v_max/0.5 s of the data set, so the reference never
    decelerates harder than a profile). With k = 1 - GS_OVR, AUTO profiles run on a clock that
    advances k·dt per cycle (their start time moves on by GS_OVR·dt; the path is kept, only
    slower) with velocity k·v, and MANUAL jogs at k times the lever speed. GS_OVR = 0 changes
    nothing (the branch is skipped).

**Safety in the fast task** (reacts within one fast period)
    e-stop (di estop_ok = 0): latched; every valve command 0 V and valve_enable 0 this cycle.
    not enabled, mode OFF or FAULT: valve command 0 V (neutral), the controller tracks y.
    watchdog: if t passes the supervision deadline (the supervision task missed its tick),
    all valves to neutral, latched until reset; the lateness behind the tick's due time is
    measured (GS_LATE, the largest while the deadline is passed).
    Latches are cleared only by the supervision task's reset.

Modes (MODE_*) and who changes them: the supervision task sets OFF / MANUAL / AUTO / HOLD
(jumboctl.rig._program, bumpless: r starts from the current measured position); this task
sets FAULT on a detected fault. Transitions:

==========  =======================================  ============
from        event                                    to
==========  =======================================  ============
any         sensor / rate / stuck / following fault  FAULT (here)
OFF         enable (supervisor)                      HOLD
HOLD        move command                             AUTO
AUTO        in position, stop, pause                 HOLD
HOLD, AUTO  operator selects manual                  MANUAL
MANUAL      operator selects automatic               HOLD
FAULT       reset, fault gone                        OFF
any         e-stop, disable, pump stop               OFF
==========  =======================================  ============

Two paths: `motion_cycle_ref` is the readable Python function; `motion_cycle` is the same
source compiled with numba; `motion_chunk` runs N cycles on a provider's compiled step. A test
holds the compiled and the reference paths equal.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from jumboctl import sensors as _s
from jumboctl.control import fuzzy_pid_state_size, profile_sample
from jumboctl.control.profile import PR_T0, PR_T_END

# the controller kernels inlined into the fast task with their callees (the closed-loop
# simulator's forms: same source; saves the calls per actuator and cycle)
from jumboctl.sim._loop import _fuzzy_pid_step_inl, _pid_step_inl

MODE_OFF, MODE_MANUAL, MODE_AUTO, MODE_HOLD, MODE_FAULT = range(5)
MODE_NAMES = ("off", "manual", "auto", "hold", "fault")

FAULT_NONE, FAULT_SENSOR, FAULT_RATE, FAULT_STUCK, FAULT_FOLLOWING, FAULT_DISAGREE = range(6)
FAULT_NAMES = ("none", "sensor", "rate", "stuck", "following_error", "disagreement")

FLAG_SATURATED = 1
FLAG_END_OF_STROKE = 2
FLAG_IN_POSITION = 4
FLAG_REJECTED = 8

# ---- per-actuator parameters mp[i, :] ---------------------------------------------------------
(
    MP_X_MIN, MP_X_MAX, MP_U_MAX, MP_DB, MP_KFF, MP_JOG, MP_FERR, MP_FERR_T, MP_SAT_T,
    MP_STUCK_T, MP_STUCK_DX, MP_RATE, MP_TOL, MP_CTRL, MP_KP0, MP_KI0, MP_KD0, MP_AMAX,
    MP_HARD_MIN, MP_HARD_MAX, MP_STUCK_U, MP_EPS,
) = range(22)  # fmt: skip
N_MP = 22
CTRL_PID = 0.0
CTRL_FUZZY = 1.0

# ---- per-actuator controller state cs[i, :]: the fuzzy-PID state, then these ------------------
_B = fuzzy_pid_state_size
CS_MODE = _B + 0
CS_R = _B + 1  #: reference (m or rad, piston coordinate)
CS_V = _B + 2  #: reference velocity
CS_Y = _B + 3  #: last plausible measured position
CS_RAW = _B + 4  #: last converted reading (before the rate check)
CS_STATUS = _B + 5  #: sensor status (jumboctl.sensors STATUS_*)
CS_FAULT = _B + 6  #: FAULT_* (latched until reset by the supervisor)
CS_FLAGS = _B + 7  #: FLAG_* bits of this cycle
CS_FERR_T = _B + 8
CS_SAT_T = _B + 9
CS_STUCK_T = _B + 10
CS_STUCK_X = _B + 11  #: measured path length in the stuck window
CS_REJ = _B + 12
CS_U = _B + 13  #: valve command written (V)
CS_KP = _B + 14
CS_KI = _B + 15
CS_KD = _B + 16
CS_INPOS_T = _B + 17  #: time spent within tolerance of the target
CS_TARGET = _B + 18
CS_PROF_ON = _B + 19
CS_HAVE_Y = _B + 20
CS_E = _B + 21  #: r - y
CS_PEAK_E = _B + 22  #: largest |r - y| since the last move start
CS_UF = _B + 23  #: valve command low-passed (tau 50 ms), for the stuck check
CS_EXP = _B + 24  #: travel the valve opening should have produced in this stuck window
CS_STUCK_R = _B + 25  #: reference path length in the stuck window
CS_PARK = _B + 26  #: 1 while parked in position at hold (valve closed)
CS_PARK_T = _B + 27
CS_YLAST = _B + 28  #: the plausible position of the previous cycle
CS_JOG = _B + 29  #: remote lever -1..1 (the HMI's jog; the supervision task sets and expires it)
CS_GRED = _B + 30  #: gain scheduling: the feedback's reduction 1 - g (the supervision task sets it)
N_CS = _B + 31
_PARK_TIME = 0.1  # s within half the tolerance before the valve closes at hold
_UF_TAU = 0.05

# ---- global state gs ----------------------------------------------------------------------------
GS_T, GS_ESTOP, GS_WATCHDOG, GS_DEADLINE, GS_ENABLED, GS_CYCLES, GS_SUPPLY_OK = range(7)
#: GS_DUE: when the next supervision tick is due (s, written by it); GS_LATE: the largest
#: lateness behind that (s) measured while the watchdog is tripped (the WATCHDOG alarm's value)
GS_DUE, GS_LATE = 7, 8
#: GS_OVR_SET: the speed reduction the supervision task asks for (0 full speed .. 1 stop);
#: GS_OVR: the reduction in force, ramped toward it at _OVR_RATE (module docstring)
GS_OVR_SET, GS_OVR = 9, 10
N_GS = 11
_OVR_RATE = 2.0  # 1/s

# fixed positions in the digital images (jumboctl.rig._image.build_iomap)
DI_ESTOP_OK = 0
DI_ENABLE = 1
DO_VALVE_ENABLE = 0

_REJ_LIMIT = 5.0
_REJ_TAU = 1.0


def _engineering(sig: float, sp: NDArray[np.float64]) -> float:
    """Raw signal -> engineering value with the sensor's own scaling (module docstring)."""
    if sp[_s.P_OUTPUT] == _s.OUT_DIGITAL:
        return sig * sp[_s.P_RESOLUTION] if sp[_s.P_RESOLUTION] > 0.0 else sig
    return sp[_s.P_RANGE_MIN] + (sig - sp[_s.P_SIG_LO]) * sp[_s.P_K_ENG]


_engineering_nb = njit(cache=True)(_engineering)


def _compensate(u: float, db: float, u_max: float, eps: float) -> float:
    """Deadband (overlap) compensation, continuous, ramp half-width eps; then |u| <= u_max (V)."""
    if db > 0.0 and eps > 0.0:
        if u >= eps:
            u = u + db
        elif u <= -eps:
            u = u - db
        else:
            u = u * (1.0 + db / eps)
    return min(max(u, -u_max), u_max)


_compensate_nb = njit(cache=True)(_compensate)


def reset_controller(cs_row: NDArray[np.float64]) -> None:
    """Zero the PID/fuzzy state of one controller and start its reference at y (bumpless)."""
    for k in range(_B):
        cs_row[k] = 0.0
    cs_row[CS_R] = cs_row[CS_Y]
    cs_row[CS_V] = 0.0
    cs_row[CS_FERR_T] = 0.0
    cs_row[CS_SAT_T] = 0.0
    cs_row[CS_STUCK_T] = 0.0
    cs_row[CS_STUCK_X] = 0.0
    cs_row[CS_STUCK_R] = 0.0
    cs_row[CS_YLAST] = cs_row[CS_Y]
    cs_row[CS_UF] = 0.0
    cs_row[CS_EXP] = 0.0
    cs_row[CS_PARK] = 0.0
    cs_row[CS_PARK_T] = 0.0
    cs_row[CS_PROF_ON] = 0.0
    cs_row[CS_INPOS_T] = 0.0


_reset_nb = njit(cache=True)(reset_controller)


def motion_cycle_ref(
    t: float,
    dt: float,
    ai: NDArray[np.float64],
    di: NDArray[np.float64],
    ao: NDArray[np.float64],
    do: NDArray[np.float64],
    mp: NDArray[np.float64],
    sp: NDArray[np.float64],
    cs: NDArray[np.float64],
    pr: NDArray[np.float64],
    fz: NDArray[np.float64],
    lut: object,
    gs: NDArray[np.float64],
    pos_idx: NDArray[np.int64],
    valve_idx: NDArray[np.int64],
    lever_idx: NDArray[np.int64],
    gains: NDArray[np.float64],
) -> None:
    """One fast-task cycle at time t (s): reads ai/di, writes ao/do and the controller states.

    mp (n, N_MP), sp (n, sensors.P_SIZE), cs (n, N_CS), pr (n, profile size), fz (n, fuzzy
    PID param size) per actuator; lut: the packed lookup table of the fuzzy rule base; gs
    (N_GS) global state; *_idx: channel positions; gains: scratch (3,).
    """
    n = mp.shape[0]
    if di[DI_ESTOP_OK] < 0.5:
        gs[GS_ESTOP] = 1.0
    if t > gs[GS_DEADLINE]:
        gs[GS_WATCHDOG] = 1.0
        if t - gs[GS_DUE] > gs[GS_LATE]:
            gs[GS_LATE] = t - gs[GS_DUE]
    enabled = di[DI_ENABLE] >= 0.5 and gs[GS_ESTOP] == 0.0 and gs[GS_WATCHDOG] == 0.0
    gs[GS_ENABLED] = 1.0 if enabled else 0.0
    red = gs[GS_OVR]
    if red != gs[GS_OVR_SET]:
        step = _OVR_RATE * dt
        tgt = min(max(gs[GS_OVR_SET], 0.0), 1.0)
        red = min(red + step, tgt) if tgt > red else max(red - step, tgt)
        gs[GS_OVR] = red
    decay = math.exp(-dt / _REJ_TAU)
    for i in range(n):
        c = cs[i]
        p = mp[i]
        s = sp[i]
        flags = 0
        # ---- motion-information processing ----
        x = _engineering_nb(ai[pos_idx[i]], s)
        c[CS_RAW] = x
        status = _s.reading_status(x, s)
        c[CS_STATUS] = float(status)
        fault = FAULT_NONE
        if status == _s.STATUS_FAULT_LOW or status == _s.STATUS_FAULT_HIGH:
            fault = FAULT_SENSOR
        else:
            c[CS_REJ] *= decay
            if c[CS_HAVE_Y] != 0.0 and p[MP_RATE] > 0.0:
                q = s[_s.P_RESOLUTION] + s[_s.P_ADC_LSB] * s[_s.P_K_ENG]
                if abs(x - c[CS_Y]) > p[MP_RATE] * dt + 2.0 * q + 8.0 * s[_s.P_NOISE_STD]:
                    c[CS_REJ] += 1.0
                    flags |= FLAG_REJECTED
                    x = c[CS_Y]
                    if c[CS_REJ] >= _REJ_LIMIT:
                        fault = FAULT_RATE
            c[CS_Y] = x
            if c[CS_HAVE_Y] == 0.0:
                c[CS_HAVE_Y] = 1.0
                c[CS_R] = x
                c[CS_YLAST] = x
        y = c[CS_Y]
        y_last = c[CS_YLAST]
        c[CS_YLAST] = y
        if y < p[MP_HARD_MIN] or y > p[MP_HARD_MAX]:
            flags |= FLAG_END_OF_STROKE
        mode = int(c[CS_MODE])
        if fault != FAULT_NONE and mode != MODE_FAULT:
            c[CS_FAULT] = float(fault)
            mode = MODE_FAULT
            c[CS_MODE] = float(MODE_FAULT)
        # ---- drive control ----
        u = 0.0
        if not enabled or mode in (MODE_OFF, MODE_FAULT):
            _reset_nb(c)
        else:
            v = 0.0
            if mode == MODE_MANUAL:
                lever = ai[lever_idx[i]]
                if abs(lever) < 1e-3:
                    lever = c[CS_JOG]  # the cab lever at rest: the remote lever acts
                lever = min(max(lever, -1.0), 1.0)
                v_want = lever * p[MP_JOG]
                if red != 0.0:
                    v_want *= 1.0 - red
                dv = p[MP_AMAX] * dt
                v = min(max(v_want, c[CS_V] - dv), c[CS_V] + dv)
                c[CS_R] = c[CS_R] + v * dt
            elif mode == MODE_AUTO and c[CS_PROF_ON] != 0.0:
                if red != 0.0:  # the profile's clock runs at 1 - red (speed override)
                    pr[i, PR_T0] += red * dt
                xr, v, _a = profile_sample(t, pr[i])
                if red != 0.0:
                    v *= 1.0 - red
                c[CS_R] = xr
                if t >= pr[i, PR_T0] + pr[i, PR_T_END]:
                    c[CS_R] = c[CS_TARGET]
                    v = 0.0
                    c[CS_PROF_ON] = 0.0
            if c[CS_R] < p[MP_X_MIN]:
                c[CS_R] = p[MP_X_MIN]
                v = max(v, 0.0)
            elif c[CS_R] > p[MP_X_MAX]:
                c[CS_R] = p[MP_X_MAX]
                v = min(v, 0.0)
            c[CS_V] = v
            r = c[CS_R]
            e = r - y
            # in-position parking at hold: valve closed (the trapped oil holds the load)
            if mode == MODE_HOLD:
                if c[CS_PARK] != 0.0 and abs(e) > p[MP_TOL]:
                    c[CS_PARK] = 0.0
                    for k in range(_B):
                        c[k] = 0.0
                elif c[CS_PARK] == 0.0 and abs(e) < 0.5 * p[MP_TOL]:
                    c[CS_PARK_T] += dt
                    if c[CS_PARK_T] >= _PARK_TIME:
                        c[CS_PARK] = 1.0
                else:
                    c[CS_PARK_T] = 0.0
            else:
                c[CS_PARK] = 0.0
                c[CS_PARK_T] = 0.0
            if c[CS_PARK] != 0.0:
                u_fb = 0.0
            elif p[MP_CTRL] == CTRL_FUZZY:
                u_fb = _fuzzy_pid_step_inl(c[:_B], r, y, fz[i], None, lut, gains)
                c[CS_KP] = gains[0]
                c[CS_KI] = gains[1]
                c[CS_KD] = gains[2]
            else:
                u_fb = _pid_step_inl(c[:_B], r, y, p[MP_KP0], p[MP_KI0], p[MP_KD0], fz[i])
                c[CS_KP] = p[MP_KP0]
                c[CS_KI] = p[MP_KI0]
                c[CS_KD] = p[MP_KD0]
            if c[CS_GRED] != 0.0:  # gain scheduling: the feedback scaled by g = 1 - CS_GRED
                u_fb *= 1.0 - c[CS_GRED]
            u_raw = u_fb + p[MP_KFF] * v
            u = 0.0
            if c[CS_PARK] == 0.0:
                u = _compensate_nb(u_raw, p[MP_DB], p[MP_U_MAX], p[MP_EPS])
            c[CS_E] = e
            if abs(e) > c[CS_PEAK_E]:
                c[CS_PEAK_E] = abs(e)
            if abs(e) > p[MP_FERR]:
                c[CS_FERR_T] += dt
                if c[CS_FERR_T] >= p[MP_FERR_T]:
                    fault = FAULT_FOLLOWING
            else:
                c[CS_FERR_T] = 0.0
            if abs(u_raw) + p[MP_DB] >= p[MP_U_MAX]:
                c[CS_SAT_T] += dt
                if c[CS_SAT_T] >= p[MP_SAT_T]:
                    flags |= FLAG_SATURATED
            else:
                c[CS_SAT_T] = 0.0
            c[CS_UF] += (1.0 - math.exp(-dt / _UF_TAU)) * (u - c[CS_UF])
            opening = abs(c[CS_UF]) - p[MP_DB]
            moving = v != 0.0 and gs[GS_SUPPLY_OK] != 0.0
            if not moving:  # the window only spans commanded motion
                c[CS_STUCK_T] = 0.0
                c[CS_EXP] = 0.0
                c[CS_STUCK_X] = 0.0
                c[CS_STUCK_R] = 0.0
            else:
                if opening > p[MP_STUCK_U] * (p[MP_U_MAX] - p[MP_DB]) and p[MP_KFF] > 0.0:
                    c[CS_EXP] += opening / p[MP_KFF] * dt
                c[CS_STUCK_X] += abs(y - y_last)  # measured path length in the window
                c[CS_STUCK_R] += abs(v) * dt  # reference path length
                c[CS_STUCK_T] += dt
                if c[CS_STUCK_T] >= p[MP_STUCK_T]:
                    thr = 10.0 * p[MP_STUCK_DX]
                    exp = c[CS_EXP]
                    if c[CS_STUCK_R] > thr and exp > thr and c[CS_STUCK_X] < 0.1 * exp:
                        fault = FAULT_STUCK
                    c[CS_STUCK_X] = 0.0
                    c[CS_STUCK_R] = 0.0
                    c[CS_STUCK_T] = 0.0
                    c[CS_EXP] = 0.0
            if c[CS_PROF_ON] == 0.0 and abs(c[CS_TARGET] - y) <= p[MP_TOL]:
                c[CS_INPOS_T] += dt
                flags |= FLAG_IN_POSITION
            else:
                c[CS_INPOS_T] = 0.0
            if fault != FAULT_NONE:
                c[CS_FAULT] = float(fault)
                c[CS_MODE] = float(MODE_FAULT)
                u = 0.0
                _reset_nb(c)
        c[CS_U] = u
        c[CS_FLAGS] = float(flags)
        ao[valve_idx[i]] = u
    do[DO_VALVE_ENABLE] = 1.0 if enabled else 0.0
    gs[GS_T] = t
    gs[GS_CYCLES] += 1.0


#: Compiled fast path of `motion_cycle_ref` (same source).
motion_cycle = njit(cache=True, error_model="numpy")(motion_cycle_ref)
