"""Compiled joint kernel: the fused numba form of `_reference.joint_step_ref` (same equations).

`joint_step` takes only floats and float64 arrays, so other @njit code (the closed-loop simulator)
can call it inside one compiled loop. A test holds it equal to the reference to ~1e-12 relative.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from jumboctl.hydraulics._params import (
    P_A1,
    P_A2,
    P_BETA,
    P_BV,
    P_CEA,
    P_CEB,
    P_CI,
    P_CSTOP,
    P_FBRK,
    P_FC,
    P_FSTAT,
    P_GPR,
    P_HYST,
    P_K_AT,
    P_K_BT,
    P_K_PA,
    P_K_PB,
    P_KA,
    P_KSTOP,
    P_MASS,
    P_OV_AT,
    P_OV_BT,
    P_OV_PA,
    P_OV_PB,
    P_PCAV,
    P_PLAM,
    P_PPR,
    P_PREF,
    P_PS,
    P_PT,
    P_RHO,
    P_STOPS,
    P_STROKE,
    P_UMAX,
    P_V0A,
    P_V0B,
    P_VARVOL,
    P_VBRK,
    P_VMIN,
    P_WV,
    P_ZV,
)
from jumboctl.hydraulics._reference import (
    S_GS,
    S_MA,
    S_MB,
    S_PA,
    S_PB,
    S_PLOSS,
    S_QS,
    S_UH,
    S_V,
    S_VV,
    S_X,
    S_XV,
    viscosity_ratio_ref,
)

_SQRT_2E = math.sqrt(2.0 * math.e)


@njit(cache=True, inline="always", error_model="numpy")
def _orifice(k: float, x: float, dp: float, pcr2: float) -> tuple[float, float]:
    if x <= 0.0:
        return 0.0, 0.0
    r = dp * dp + pcr2
    r4 = math.sqrt(math.sqrt(r))
    q = k * x * dp / r4
    g = k * x * (0.5 * dp * dp + pcr2) / (r * r4)
    return q, g


@njit(cache=True, inline="always", error_model="numpy")
def _pressure(m: float, vol: float, rho0: float, beta: float, pref: float, pcav: float) -> float:
    pr = pref + beta * (m / (rho0 * vol) - 1.0)
    return pr if pr > pcav else pcav


@njit(cache=True, inline="always", error_model="numpy")
def _chamber_volumes(
    x: float,
    v0a: float,
    v0b: float,
    a1: float,
    a2: float,
    length: float,
    varvol: bool,
    vmin: float,
) -> tuple[float, float]:
    """Compiled `chamber_volumes_ref`: V_A = V0A + A1·x, V_B = V0B + A2·(L − x) in m^3 (constant
    for a motor), each floored at vmin."""
    va = v0a
    vb = v0b
    if varvol:
        va += a1 * x
        vb += a2 * (length - x)
    return max(va, vmin), max(vb, vmin)


#: nu_ref / nu(t_oil) (Walther; 1 for t_oil <= 0): the reference's own source, compiled inline
viscosity_ratio = njit(inline="always", error_model="numpy")(viscosity_ratio_ref)


@njit(cache=True, inline="always", error_model="numpy")
def joint_begin(state: np.ndarray, u_cmd: float, p: np.ndarray) -> None:
    """Start of a control step: the amplifier's hysteresis output into S_UH, the step's flow,
    conductance and loss sums (S_QS, S_GS, S_PLOSS) to 0 (`joint_substep` adds to them)."""
    u = min(max(p[P_KA] * u_cmd, -p[P_UMAX]), p[P_UMAX])
    half = 0.5 * p[P_HYST]
    state[S_UH] = min(max(state[S_UH], u - half), u + half)
    state[S_QS] = 0.0
    state[S_GS] = 0.0
    state[S_PLOSS] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _substep(
    p: np.ndarray, y: float, xv: float, vv: float, x: float, v: float, ma: float, mb: float,
    ps: float, mass: float, f_load: float, visc: float, h: float, spool_den: float,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """One substep of length h from the state (xv, vv, x, v, ma, mb) with the spool target y:
    spool (implicit Euler), chamber masses (linearly implicit Euler), piston (semi-implicit
    Euler). Returns the new state and the substep's supply flow, conductance and loss, each
    times h."""
    rho0, beta, pref, pcav = p[P_RHO], p[P_BETA], p[P_PREF], p[P_PCAV]
    pt = p[P_PT]
    pcr2 = p[P_PLAM] * p[P_PLAM]
    a1, a2 = p[P_A1], p[P_A2]
    varvol = p[P_VARVOL] > 0.0
    v0a, v0b = p[P_V0A], p[P_V0B]
    vmin = p[P_VMIN]
    length = p[P_STROKE]
    wv = p[P_WV]
    ci, cea, ceb = visc * p[P_CI], visc * p[P_CEA], visc * p[P_CEB]
    ppr, gpr = p[P_PPR], p[P_GPR]
    fc, fbrk, vbrk, bv = p[P_FC], p[P_FBRK], p[P_VBRK], p[P_BV]
    v_st = vbrk * math.sqrt(2.0)
    v_c = vbrk / 10.0
    stops = p[P_STOPS] > 0.0
    kst, cst = p[P_KSTOP], p[P_CSTOP]
    # spool, implicit Euler
    vv = (vv + h * wv * wv * (y - xv)) / spool_den
    xv = xv + h * vv
    if xv > 1.0:
        xv = 1.0
        vv = min(vv, 0.0)
    elif xv < -1.0:
        xv = -1.0
        vv = max(vv, 0.0)
    # volumes and pressures
    va, vb = _chamber_volumes(x, v0a, v0b, a1, a2, length, varvol, vmin)
    inv_a = 1.0 / (rho0 * va)
    inv_b = 1.0 / (rho0 * vb)
    pa = max(pref + beta * (ma * inv_a - 1.0), pcav)
    pb = max(pref + beta * (mb * inv_b - 1.0), pcav)
    dpa = beta * inv_a if pa > pcav else 0.0
    dpb = beta * inv_b if pb > pcav else 0.0
    # metering edges
    q_pa, g_pa = _orifice(p[P_K_PA], xv - p[P_OV_PA], ps - pa, pcr2)
    q_pb, g_pb = _orifice(p[P_K_PB], -xv - p[P_OV_PB], ps - pb, pcr2)
    q_at, g_at = _orifice(p[P_K_AT], -xv - p[P_OV_AT], pa - pt, pcr2)
    q_bt, g_bt = _orifice(p[P_K_BT], xv - p[P_OV_BT], pb - pt, pcr2)
    q_i = ci * (pa - pb)
    q_ea = cea * (pa - pt)
    q_eb = ceb * (pb - pt)
    g_ra = gpr if pa > ppr else 0.0
    g_rb = gpr if pb > ppr else 0.0
    q_ra = g_ra * (pa - ppr)
    q_rb = g_rb * (pb - ppr)
    q_a = q_pa - q_at - q_ea - q_ra
    q_b = q_pb - q_bt - q_eb - q_rb
    g_a = g_pa + g_at + cea + g_ra
    g_b = g_pb + g_bt + ceb + g_rb
    loss = q_pa * (ps - pa) + q_pb * (ps - pb) + q_at * (pa - pt) + q_bt * (pb - pt)
    loss += q_i * (pa - pb) + q_ea * (pa - pt) + q_eb * (pb - pt)
    loss += q_ra * (pa - pt) + q_rb * (pb - pt)
    # chamber masses, linearly implicit Euler
    dp_oth_a = 0.0
    dp_oth_b = 0.0
    dm_d = 0.0
    if varvol:
        dp_oth_a = -dpa * (ma * rho0 * inv_a) * h * (a1 * v)
        dp_oth_b = -dpb * (mb * rho0 * inv_b) * h * (-a2 * v)
    else:
        p_up = pa if v > 0.0 else pb
        dm_d = h * (rho0 * (1.0 + (p_up - pref) / beta) * a1 * v)
        dp_oth_a = -dpa * dm_d
        dp_oth_b = dpb * dm_d
    rho_a = rho0 * (1.0 + (pa - pref) / beta)
    rho_b = rho0 * (1.0 + (pb - pref) / beta)
    dm_a = h * rho_a * (q_a - g_a * dp_oth_a) / (1.0 + h * rho_a * g_a * dpa)
    dm_b = h * rho_b * (q_b - g_b * dp_oth_b) / (1.0 + h * rho_b * g_b * dpb)
    dm_i = h * (rho_a if q_i > 0.0 else rho_b) * q_i
    ma = ma + dm_a - dm_i
    mb = mb + dm_b + dm_i
    pa = max(pref + beta * (ma * inv_a - 1.0), pcav)
    pb = max(pref + beta * (mb * inv_b - 1.0), pcav)
    # forces
    f_hyd = a1 * pa - a2 * pb
    r = v / v_st
    e = math.exp(-r * r) if r * r < 50.0 else 0.0  # exp(-50) ~ 2e-22: skip the call
    z = v / v_c
    th = math.tanh(z) if abs(z) < 20.0 else math.copysign(1.0, z)  # tanh(20) == 1.0 exactly
    f_fr = _SQRT_2E * (fbrk - fc) * e * r + fc * th + bv * v
    df_fr = _SQRT_2E * (fbrk - fc) * e * (1.0 - 2.0 * r * r) / v_st
    df_fr = df_fr + fc * (1.0 - th * th) / v_c + bv
    f_st = 0.0
    dfx_st = 0.0
    dfv_st = 0.0
    if stops:
        if x < 0.0:
            fs = kst * (-x) - cst * v
            if fs > 0.0:
                f_st, dfx_st, dfv_st = fs, -kst, -cst
        elif x > length:
            fs = kst * (x - length) + cst * v
            if fs > 0.0:
                f_st, dfx_st, dfv_st = -fs, -kst, -cst
    kh = 0.0
    if pa > pcav:
        kh += a1 * a1 * (beta + pa - pref) * rho0 * inv_a
    if pb > pcav:
        kh += a2 * a2 * (beta + pb - pref) * rho0 * inv_b
    f0 = f_hyd + f_load - f_fr + f_st
    jx = -kh + dfx_st
    jv = -max(df_fr, 0.0) + dfv_st
    dv = h * (f0 + jx * h * v) / (mass - h * (jv + h * jx))
    v = v + dv
    x = x + h * v
    if not varvol:  # motor: carry the displaced oil A -> B with the new speed
        p_up = pa if v > 0.0 else pb
        dm_t = h * (rho0 * (1.0 + (p_up - pref) / beta) * a1 * v)
        ma = ma - dm_t
        mb = mb + dm_t
    return xv, vv, x, v, ma, mb, (q_pa + q_pb) * h, (g_pa + g_pb) * h, loss * h


@njit(cache=True, inline="always", error_model="numpy")
def _store(
    state: np.ndarray, xv: float, vv: float, x: float, v: float, ma: float, mb: float
) -> None:
    """The spool, piston and chamber-mass states into the state vector."""
    state[S_XV] = xv
    state[S_VV] = vv
    state[S_X] = x
    state[S_V] = v
    state[S_MA] = ma
    state[S_MB] = mb


@njit(cache=True, inline="always", error_model="numpy")
def _spool_den(p: np.ndarray, h: float) -> float:
    """The spool's implicit-Euler denominator 1 + 2 zeta w h + (w h)^2 for substep h."""
    wv, zv = p[P_WV], p[P_ZV]
    return 1.0 + 2.0 * zv * wv * h + (wv * h) ** 2


@njit(cache=True, inline="always", error_model="numpy")
def joint_substep(
    state: np.ndarray,
    u_cmd: float,
    f_ext: float,
    m_load: float,
    p: np.ndarray,
    dt: float,
    n_sub: int,
    p_s: float,
    visc: float,
) -> None:
    """One of the n_sub substeps of a control step dt (after `joint_begin`), the state in
    place: `_substep` from the state vector, its flow, conductance and loss times h added to
    S_QS, S_GS, S_PLOSS. visc: `viscosity_ratio` of the step."""
    h = dt / n_sub
    xv, vv, x, v, ma, mb, dq, dg, dl = _substep(
        p, state[S_UH], state[S_XV], state[S_VV], state[S_X], state[S_V], state[S_MA],
        state[S_MB], p_s if p_s > 0.0 else p[P_PS], p[P_MASS] + m_load, p[P_FSTAT] + f_ext,
        visc, h, _spool_den(p, h),
    )  # fmt: skip
    _store(state, xv, vv, x, v, ma, mb)
    state[S_QS] += dq
    state[S_GS] += dg
    state[S_PLOSS] += dl


@njit(cache=True, inline="always", error_model="numpy")
def joint_end(state: np.ndarray, p: np.ndarray, dt: float) -> None:
    """End of a control step: the chamber pressures from the masses, the sums as means."""
    rho0, beta, pref, pcav = p[P_RHO], p[P_BETA], p[P_PREF], p[P_PCAV]
    va, vb = _chamber_volumes(
        state[S_X], p[P_V0A], p[P_V0B], p[P_A1], p[P_A2], p[P_STROKE], p[P_VARVOL] > 0.0,
        p[P_VMIN],
    )  # fmt: skip
    state[S_PA] = _pressure(state[S_MA], va, rho0, beta, pref, pcav)
    state[S_PB] = _pressure(state[S_MB], vb, rho0, beta, pref, pcav)
    state[S_QS] = state[S_QS] / dt
    state[S_GS] = state[S_GS] / dt
    state[S_PLOSS] = state[S_PLOSS] / dt


@njit(cache=True, error_model="numpy")
def joint_step(
    state: np.ndarray,
    u_cmd: float,
    f_ext: float,
    m_load: float,
    p: np.ndarray,
    dt: float,
    n_sub: int,
    p_s: float = 0.0,
    t_oil: float = 0.0,
) -> None:
    """Advance `state` (S_* layout) in place by dt (s) in n_sub substeps.

    u_cmd: amplifier command (V or A per the set); f_ext: force on the rod (N, + extends); m_load:
    extra mass (kg); p: packed JointParams; p_s: supply pressure (Pa, <= 0 -> set default);
    t_oil: oil temperature (K, <= 0 -> reference viscosity). `joint_begin`, n_sub x
    `joint_substep`, `joint_end`: a caller stepping several actuators can interleave their
    substeps (independent chains keep the CPU busy) with the same result, bit for bit.
    """
    visc = viscosity_ratio(t_oil, p)
    joint_begin(state, u_cmd, p)
    ps = p_s if p_s > 0.0 else p[P_PS]
    mass = p[P_MASS] + m_load
    f_load = p[P_FSTAT] + f_ext
    h = dt / n_sub
    spool_den = _spool_den(p, h)
    y = state[S_UH]
    xv, vv, x, v = state[S_XV], state[S_VV], state[S_X], state[S_V]
    ma, mb = state[S_MA], state[S_MB]
    q_s_sum = 0.0
    g_s_sum = 0.0
    loss_sum = 0.0
    for _ in range(n_sub):
        xv, vv, x, v, ma, mb, dq, dg, dl = _substep(
            p, y, xv, vv, x, v, ma, mb, ps, mass, f_load, visc, h, spool_den
        )
        q_s_sum += dq
        g_s_sum += dg
        loss_sum += dl
    _store(state, xv, vv, x, v, ma, mb)
    state[S_QS] = q_s_sum
    state[S_GS] = g_s_sum
    state[S_PLOSS] = loss_sum
    joint_end(state, p, dt)


@njit(cache=True)
def run_open_loop(
    state: np.ndarray,
    u_cmd: np.ndarray,
    f_ext: np.ndarray,
    p: np.ndarray,
    dt: float,
    n_sub: int,
) -> np.ndarray:
    """Run len(u_cmd) control steps from `state` (changed in place); returns states (n+1, N)."""
    n = u_cmd.shape[0]
    out = np.empty((n + 1, state.shape[0]))
    out[0] = state
    for i in range(n):
        joint_step(state, u_cmd[i], f_ext[i], 0.0, p, dt, n_sub)
        out[i + 1] = state
    return out
