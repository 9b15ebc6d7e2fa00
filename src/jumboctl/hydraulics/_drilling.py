"""The rock drill's circuits: percussion, rotation, feed force, flushing; the bit-rock contact.

Data set: hydraulics/data/rock_drill.toml (`load_rock_drill`; values, units and sources per line).
Pressures are gauge (above tank). Equations:

Percussion (pressure controlled)
    A hammer piston of mass m with a fixed stroke s under a force ~ p reaches the impact speed
    v_i = sqrt(2 a s) ~ sqrt(p); the blow energy E = m v_i^2/2 ~ p; the cycle time ~ sqrt(s/a),
    so the frequency f ~ sqrt(p) (Newton's law on the piston): with the rated point (p_n, P_n,
    f_n), E(p) = (P_n/f_n) (p/p_n), f(p) = f_n sqrt(p/p_n), P(p) = P_n (p/p_n)^1.5 for
    p >= p_start (below it the hammer's valve does not cycle: P = 0). The hydraulic flow is
    Q = P / (eta_h p). The pressure follows its set-point with a first-order lag tau
    (reducing valve and accumulator).
Penetration (the energy balance of percussive drilling, Hustrulid & Fairhurst, Int. J. Rock Mech.
Min. Sci. 8-9, 1971-72; the same model as jumboctl.plan._drilling)
    v = eta P(p) / (E_s A_bit) · x exp(1 - x), x = F / F_opt(p), F_opt(p) = F_opt,n p / p_n:
    the rate rises with the thrust F to the optimum thrust and falls beyond it; the optimum
    scales with the blow force (~ p).
Rotation (motor with gear, quasi-static torque balance with a first-order pressure lag tau_r)
    T_bit = (mu + mu_jam) F r_bit (mu_jam > 0 in a fractured zone), p_rot* = p_0 + 2 pi T /
    (D eta_m); the motor stalls at the relief: p_rot* > p_relief -> p_rot = p_relief, speed 0;
    else speed w = 2 pi Q / D. A stuck zone (grip > 0) jams the bit: the torque exceeds the
    relief whatever the thrust, and the string is held axially (a spring to the grip point,
    at most `grip` N) until it has been hammered for t_free s.
Feed force
    the feed cylinder is the rig's drill_travel actuator (jumboctl.hydraulics joint kernel);
    the contact adds to its load a spring-damper at the hole bottom z_b (travel coordinate):
    F_c = max(0, k_c (z - z_b) + c_c v) for z > z_b, and the bottom advances dz_b/dt = v(F_c).
Flushing
    water through the bit's nozzles, Q = K sqrt(p), from a pump held at p_n (K = Q_n/sqrt(p_n));
    a blocked bit (K -> K/20) drives the pump to its dead-head pressure, a broken line (no
    water) to 0; both with a first-order lag tau_f.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit
from numpy.typing import NDArray
from pydantic import Field

from jumboctl._config import load_toml, validate
from jumboctl.errors import ParameterError
from jumboctl.hydraulics._params import DATA_DIR, ParamModel

# ---- packed drill parameters dp[...] -------------------------------------------------------
(
    D_PN, D_PWR, D_FN, D_PSTART, D_ETAH, D_TAUP, D_PCOLL, D_PFMIN,
    D_ETA, D_FOPT,
    D_FDRILL, D_FCOLL, D_ZCOLL, D_VAPP, D_VRET, D_KPF, D_KIF, D_KV, D_RPCF0, D_RPCFMIN,
    D_DROT, D_ETAM, D_QROT, D_P0ROT, D_PREL, D_MU, D_TAUR, D_PAJ, D_TAJ, D_JRET, D_JFEED,
    D_JLEN, D_JMAX,
    D_STDET, D_STFREE, D_STF,
    D_FLPN, D_FLQN, D_FLPDH, D_FLTAU, D_FLPMIN, D_FLQMIN, D_FLT,
    D_KC, D_CC,
    D_RBIT, D_EPSF,
) = range(47)  # fmt: skip
N_DRILL_PARAMS = 47
_REF_BIT = 0.045  # m, the bit the rotation-pressure settings of the data set are for

# ---- rock zones rock[k, ...] (travel-independent: depth from the collar, m) ---------------------
R_Z0, R_Z1, R_ES, R_JAM, R_GRIP, R_TFREE = range(6)
N_ROCK = 6

# ---- drill plant state ds[...] -----------------------------------------------------------------
(
    DS_PPERC, DS_PROT, DS_W, DS_PFL, DS_QFL, DS_ZB, DS_FC, DS_VPEN, DS_ZCOL, DS_FGRAV,
    DS_GRIP_Z, DS_HAMMER, DS_FREED, DS_FLUSH_FAULT, DS_ACTIVE, DS_ZONE, DS_FROCK, DS_GRIPK,
) = range(18)  # fmt: skip
N_DS = 18
#: flushing faults (ds[DS_FLUSH_FAULT])
FLUSH_OK, FLUSH_BLOCKED, FLUSH_BROKEN = 0.0, 1.0, 2.0

# ---- drill outputs (the drilling valves' set-points, SI) dout[...] ------------------------------
O_PPERC, O_QROT, O_FLUSH = range(3)
N_DOUT = 3


class Percussion(ParamModel):
    p_nominal: float = Field(gt=1e6, le=4e7, description="Pa")
    power_nominal: float = Field(gt=0.0, le=1e5, description="W")
    frequency_nominal: float = Field(gt=0.0, le=500.0, description="Hz")
    p_start: float = Field(ge=0.0, lt=4e7, description="Pa")
    eta_hydraulic: float = Field(gt=0.0, le=1.0)
    tau: float = Field(gt=0.0, le=5.0, description="s")
    collar_fraction: float = Field(gt=0.0, le=1.0)
    p_min_following: float = Field(ge=0.0, le=4e7, description="Pa")


class EnergyTransfer(ParamModel):
    efficiency: float = Field(gt=0.0, le=1.0)
    f_opt_nominal: float = Field(gt=0.0, le=1e6, description="N")


class Feed(ParamModel):
    force_drilling: float = Field(gt=0.0, le=1e6, description="N")
    collar_fraction: float = Field(gt=0.0, le=1.0)
    collar_depth: float = Field(ge=0.0, le=5.0, description="m")
    v_approach: float = Field(gt=0.0, le=5.0, description="m/s")
    v_retract: float = Field(gt=0.0, le=5.0, description="m/s")
    kp_force: float = Field(ge=0.0, le=1.0, description="V/N")
    ki_force: float = Field(ge=0.0, le=10.0, description="V/(N s)")
    kv: float = Field(ge=0.0, le=1e4, description="V/(m/s)")
    overlap_ramp: float = Field(gt=0.0, le=10.0, description="V")
    rpcf_start: float = Field(gt=0.0, le=4e7, description="Pa")
    rpcf_min: float = Field(ge=0.0, le=1.0)


class Rotation(ParamModel):
    displacement: float = Field(gt=0.0, le=1e-2, description="m^3/rev")
    eta_mechanical: float = Field(gt=0.0, le=1.0)
    flow: float = Field(gt=0.0, le=1e-2, description="m^3/s")
    p_no_load: float = Field(ge=0.0, le=4e7, description="Pa")
    p_relief: float = Field(gt=0.0, le=4e7, description="Pa")
    friction: float = Field(ge=0.0, le=10.0)
    tau: float = Field(gt=0.0, le=5.0, description="s")
    p_antijam: float = Field(gt=0.0, le=4e7, description="Pa")
    t_antijam: float = Field(ge=0.0, le=10.0, description="s")
    jam_retract: float = Field(gt=0.0, le=5.0, description="m")
    refeed_fraction: float = Field(gt=0.0, le=1.0)
    refeed_length: float = Field(ge=0.0, le=5.0, description="m")
    max_antijam: int = Field(ge=1, le=1000)


class Stuck(ParamModel):
    t_detect: float = Field(gt=0.0, le=60.0, description="s")
    t_free: float = Field(gt=0.0, le=600.0, description="s")
    retract_force: float = Field(gt=0.0, le=1e6, description="N")


class Flushing(ParamModel):
    p_nominal: float = Field(gt=0.0, le=1e7, description="Pa")
    flow_nominal: float = Field(gt=0.0, le=1e-1, description="m^3/s")
    p_dead_head: float = Field(gt=0.0, le=1e7, description="Pa")
    tau: float = Field(gt=0.0, le=10.0, description="s")
    p_min: float = Field(ge=0.0, le=1e7, description="Pa")
    flow_min: float = Field(ge=0.0, le=1e-1, description="m^3/s")
    t_fault: float = Field(ge=0.0, le=60.0, description="s")


class Contact(ParamModel):
    stiffness: float = Field(gt=0.0, le=1e10, description="N/m")
    damping: float = Field(ge=0.0, le=1e8, description="N s/m")


class RockDefaults(ParamModel):
    specific_energy: float = Field(gt=1e6, le=5e9, description="J/m^3")
    spread: float = Field(ge=0.0, le=1.0)
    zone_length: float = Field(gt=0.0, le=10.0, description="m")
    jam_probability: float = Field(ge=0.0, le=1.0)
    jam_length: float = Field(gt=0.0, le=5.0, description="m")
    jam_torque: float = Field(ge=0.0, le=20.0)


class Simulation(ParamModel):
    n_sub_idle: int = Field(ge=0, le=100)
    loads_every: int = Field(ge=1, le=100)


class RockDrillParams(ParamModel):
    """The rock drill data set (module docstring; hydraulics/data/rock_drill.toml)."""

    name: str = "rock_drill"
    description: str = ""
    percussion: Percussion
    energy_transfer: EnergyTransfer
    feed: Feed
    rotation: Rotation
    stuck: Stuck
    flushing: Flushing
    contact: Contact
    rock: RockDefaults
    simulation: Simulation

    def pack(self, bit_diameter: float = 0.045) -> NDArray[np.float64]:
        """The packed parameter vector (D_* positions) for a bit of ``bit_diameter`` m."""
        if not (math.isfinite(bit_diameter) and 0.01 <= bit_diameter <= 0.3):
            raise ParameterError("bit_diameter", bit_diameter, "0.01 .. 0.3 m")
        d = np.zeros(N_DRILL_PARAMS)
        pc, et, fd, ro, st, fl, ct = (
            self.percussion, self.energy_transfer, self.feed, self.rotation, self.stuck,
            self.flushing, self.contact,
        )  # fmt: skip
        d[D_PN], d[D_PWR], d[D_FN], d[D_PSTART] = (
            pc.p_nominal, pc.power_nominal, pc.frequency_nominal, pc.p_start,
        )  # fmt: skip
        d[D_ETAH], d[D_TAUP], d[D_PCOLL], d[D_PFMIN] = (
            pc.eta_hydraulic, pc.tau, pc.collar_fraction, pc.p_min_following,
        )  # fmt: skip
        d[D_ETA], d[D_FOPT] = et.efficiency, et.f_opt_nominal
        d[D_FDRILL], d[D_FCOLL], d[D_ZCOLL] = fd.force_drilling, fd.collar_fraction, fd.collar_depth
        d[D_VAPP], d[D_VRET], d[D_KPF], d[D_KIF], d[D_KV] = (
            fd.v_approach, fd.v_retract, fd.kp_force, fd.ki_force, fd.kv,
        )  # fmt: skip
        d[D_RPCF0], d[D_RPCFMIN], d[D_EPSF] = fd.rpcf_start, fd.rpcf_min, fd.overlap_ramp
        d[D_DROT], d[D_ETAM], d[D_QROT], d[D_P0ROT], d[D_PREL] = (
            ro.displacement, ro.eta_mechanical, ro.flow, ro.p_no_load, ro.p_relief,
        )  # fmt: skip
        d[D_MU], d[D_TAUR], d[D_PAJ], d[D_TAJ] = ro.friction, ro.tau, ro.p_antijam, ro.t_antijam
        d[D_JRET], d[D_JFEED], d[D_JLEN], d[D_JMAX] = (
            ro.jam_retract, ro.refeed_fraction, ro.refeed_length, ro.max_antijam,
        )  # fmt: skip
        d[D_STDET], d[D_STFREE], d[D_STF] = st.t_detect, st.t_free, st.retract_force
        d[D_FLPN], d[D_FLQN], d[D_FLPDH], d[D_FLTAU] = (
            fl.p_nominal, fl.flow_nominal, fl.p_dead_head, fl.tau,
        )  # fmt: skip
        d[D_FLPMIN], d[D_FLQMIN], d[D_FLT] = fl.p_min, fl.flow_min, fl.t_fault
        d[D_KC], d[D_CC] = ct.stiffness, ct.damping
        d[D_RBIT] = bit_diameter / 2.0
        # the anti-jam trip and the RPCF start are set for the reference bit (45 mm); another
        # bit shifts them by its normal rotation pressure's difference (the bit-size setting)
        shift = ro.friction * fd.force_drilling * (bit_diameter - _REF_BIT) / 2.0
        shift *= 2.0 * math.pi / (ro.displacement * ro.eta_mechanical)
        d[D_PAJ] += shift
        d[D_RPCF0] += shift
        return d


def load_rock_drill(name_or_path: str | Path = "rock_drill") -> RockDrillParams:
    """Load the rock-drill data set by bundled name (default "rock_drill") or TOML path."""
    p = Path(name_or_path)
    if not (p.suffix == ".toml" or p.exists()):
        p = DATA_DIR / f"{name_or_path}.toml"
        if not p.exists():
            raise ParameterError("name", str(name_or_path), "rock_drill or a .toml path")
    data = load_toml(p)
    data.setdefault("name", p.stem)
    return validate(RockDrillParams, data, source=p)


# ---- the circuits' laws (readable; compiled forms below) --------------------------------------
def percussion_power(p: float, d: NDArray[np.float64]) -> float:
    """Impact power P(p) = P_n (p/p_n)^1.5 above p_start, else 0 (W; module docstring)."""
    if p < d[D_PSTART] or p <= 0.0:
        return 0.0
    return d[D_PWR] * (p / d[D_PN]) ** 1.5


_perc_power_nb = njit(cache=True, inline="always")(percussion_power)


def blow_energy(p: float, d: NDArray[np.float64]) -> float:
    """Blow energy E(p) = (P_n/f_n)(p/p_n) (J), 0 below p_start."""
    return 0.0 if p < d[D_PSTART] or p <= 0.0 else d[D_PWR] / d[D_FN] * p / d[D_PN]


def blow_frequency(p: float, d: NDArray[np.float64]) -> float:
    """Blow frequency f(p) = f_n sqrt(p/p_n) (Hz), 0 below p_start."""
    return 0.0 if p < d[D_PSTART] or p <= 0.0 else d[D_FN] * math.sqrt(p / d[D_PN])


def percussion_flow(p: float, d: NDArray[np.float64]) -> float:
    """Hydraulic flow of the hammer Q = P/(eta_h p) (m^3/s)."""
    return 0.0 if p <= 0.0 else _perc_power_nb(p, d) / (d[D_ETAH] * p)


def penetration_rate(F: float, p_perc: float, E_s: float, d: NDArray[np.float64]) -> float:
    """v (m/s) = eta P(p)/(E_s A_bit) x exp(1 - x), x = F/F_opt(p) (module docstring)."""
    P = _perc_power_nb(p_perc, d)
    if P <= 0.0 or F <= 0.0:
        return 0.0
    area = math.pi * d[D_RBIT] * d[D_RBIT]
    f_opt = d[D_FOPT] * p_perc / d[D_PN]
    x = F / f_opt
    return d[D_ETA] * P / (E_s * area) * x * math.exp(1.0 - x)


def rotation_pressure(F: float, jam: float, d: NDArray[np.float64]) -> float:
    """Steady rotation pressure p* = p_0 + 2 pi (mu + jam) F r / (D eta_m) (Pa; before the
    relief)."""
    torque = (d[D_MU] + jam) * max(F, 0.0) * d[D_RBIT]
    return d[D_P0ROT] + 2.0 * math.pi * torque / (d[D_DROT] * d[D_ETAM])


def flushing_steady(fault: float, on: bool, d: NDArray[np.float64]) -> tuple[float, float]:
    """Steady flushing (pressure Pa, flow m^3/s): Q = K sqrt(p) at the pump's p_n; blocked:
    K/20, the pump at its dead head; broken (no water) or off: 0, 0."""
    if not on or fault == FLUSH_BROKEN:
        return 0.0, 0.0
    k = d[D_FLQN] / math.sqrt(d[D_FLPN])
    if fault == FLUSH_BLOCKED:
        p = d[D_FLPDH]
        return p, k / 20.0 * math.sqrt(p)
    return d[D_FLPN], d[D_FLQN]


def rock_zone(depth: float, rock: NDArray[np.float64]) -> int:
    """Index of the rock zone at ``depth`` (m from the collar; the last one beyond)."""
    n = rock.shape[0]
    for k in range(n):
        if depth < rock[k, R_Z1]:
            return k
    return n - 1


_pen_nb = njit(cache=True, inline="always")(penetration_rate)
_rotp_nb = njit(cache=True, inline="always")(rotation_pressure)
_flush_nb = njit(cache=True, inline="always")(flushing_steady)
_zone_nb = njit(cache=True, inline="always")(rock_zone)


def drill_plant_ref(
    ds: NDArray[np.float64], dout: NDArray[np.float64], d: NDArray[np.float64],
    rock: NDArray[np.float64], z: float, v: float, dt: float,
) -> float:  # fmt: skip
    """One fast period of the drilling circuits and the bit-rock contact (module docstring).

    ds: the drill plant state (DS_*), dout: the set-points (O_*), z, v: the bit's travel (m)
    and speed (m/s) after the feed cylinder's step. Returns the axial force on the bit from
    the rock (N, + pushes the bit back). Readable reference; `drill_plant` is the same source
    compiled (a test holds both equal)."""
    if ds[DS_ACTIVE] == 0.0:  # no rock set: no face, the circuits idle
        ds[DS_FC] = 0.0
        ds[DS_FROCK] = 0.0
        return 0.0
    a_p = 1.0 - math.exp(-dt / d[D_TAUP])
    ds[DS_PPERC] += a_p * (max(dout[O_PPERC], 0.0) - ds[DS_PPERC])
    p_perc = ds[DS_PPERC]
    hammering = p_perc >= d[D_PSTART]
    depth_b = ds[DS_ZB] - ds[DS_ZCOL]  # the hole bottom's depth
    depth_z = z - ds[DS_ZCOL]
    k = _zone_nb(max(depth_z, 0.0), rock)
    ds[DS_ZONE] = float(k)
    # contact at the hole bottom
    fc = 0.0
    if z > ds[DS_ZB]:
        fc = d[D_KC] * (z - ds[DS_ZB]) + d[D_CC] * v
        if fc < 0.0:
            fc = 0.0
    # a stuck zone: once the bottom is in it, the bit is held at the grip point (whichever
    # zone the bit is in then) until it has been hammered t_free s; a freed zone stays free
    gripped = ds[DS_GRIP_Z] == ds[DS_GRIP_Z]  # not NaN
    if not gripped and rock[k, R_GRIP] > 0.0 and depth_b > rock[k, R_Z0] and ds[DS_GRIPK] != k + 1:
        ds[DS_GRIP_Z] = z
        ds[DS_GRIPK] = -(k + 1.0)  # negative: holding; positive: freed
        ds[DS_FREED] = 0.0
        gripped = True
    fg = 0.0
    held = False
    if gripped:
        kg = int(-ds[DS_GRIPK]) - 1
        grip = rock[kg, R_GRIP]
        fg = min(max(d[D_KC] * (z - ds[DS_GRIP_Z]), -grip), grip)
        held = True
        if hammering:
            ds[DS_FREED] += dt
        if ds[DS_FREED] >= rock[kg, R_TFREE]:
            ds[DS_GRIP_Z] = math.nan
            ds[DS_GRIPK] = kg + 1.0
            fg = 0.0
            held = False
    # the bottom advances at the penetration rate of the thrust it carries
    E_s = rock[k, R_ES]
    v_pen = _pen_nb(fc, p_perc, E_s, d) if hammering and fc > 0.0 and not held else 0.0
    ds[DS_ZB] += v_pen * dt
    ds[DS_VPEN] = v_pen
    ds[DS_FC] = fc
    if hammering:
        ds[DS_HAMMER] += dt
    # rotation
    q_rot = max(dout[O_QROT], 0.0)
    p_star = _rotp_nb(fc, rock[k, R_JAM] if fc > 0.0 else 0.0, d) if q_rot > 0.0 else 0.0
    if held:
        p_star = 2.0 * d[D_PREL]
    stalled = p_star >= d[D_PREL]
    a_r = 1.0 - math.exp(-dt / d[D_TAUR])
    ds[DS_PROT] += a_r * (min(p_star, d[D_PREL]) - ds[DS_PROT])
    w_star = 0.0 if (stalled or q_rot <= 0.0) else 2.0 * math.pi * q_rot / d[D_DROT]
    ds[DS_W] += a_r * (w_star - ds[DS_W])
    # flushing
    p_fl, q_fl = _flush_nb(ds[DS_FLUSH_FAULT], dout[O_FLUSH] >= 0.5, d)
    a_f = 1.0 - math.exp(-dt / d[D_FLTAU])
    ds[DS_PFL] += a_f * (p_fl - ds[DS_PFL])
    ds[DS_QFL] += a_f * (q_fl - ds[DS_QFL])
    ds[DS_FROCK] = fc + fg
    return fc + fg


#: Compiled form of `drill_plant_ref` (same source).
drill_plant = njit(cache=True, error_model="numpy")(drill_plant_ref)


def drill_plant_state() -> NDArray[np.float64]:
    """A drill plant at rest, not drilling (DS_ACTIVE = 0)."""
    ds = np.zeros(N_DS)
    ds[DS_GRIP_Z] = math.nan
    return ds


@dataclass(frozen=True)
class DrillFigures:
    """Steady drilling figures of the data set (SI): what the cited typical values compare to."""

    impact_power: float
    blow_energy: float
    blow_frequency: float
    feed_force: float
    rotation_pressure: float
    rotation_speed: float
    penetration_rate: float
    flushing_pressure: float
    flushing_flow: float


def steady_figures(
    params: RockDrillParams, bit_diameter: float = 0.045, specific_energy: float | None = None
) -> DrillFigures:
    """Full percussion and feed in uniform rock (the data set's rock unless given)."""
    d = params.pack(bit_diameter)
    E_s = params.rock.specific_energy if specific_energy is None else specific_energy
    p = d[D_PN]
    F = d[D_FDRILL]
    return DrillFigures(
        impact_power=percussion_power(p, d), blow_energy=blow_energy(p, d),
        blow_frequency=blow_frequency(p, d), feed_force=F,
        rotation_pressure=rotation_pressure(F, 0.0, d),
        rotation_speed=2.0 * math.pi * d[D_QROT] / d[D_DROT],
        penetration_rate=penetration_rate(F, p, E_s, d),
        flushing_pressure=d[D_FLPN], flushing_flow=d[D_FLQN],
    )  # fmt: skip
