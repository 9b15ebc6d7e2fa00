"""The seed paper's self-tuning fuzzy PID (§2.3, eqs. 1-12), built on the discrete PID.

At each sample k (Ts = pid.ts; e in SI, e.g. m):

    e(k)   = r(k) - y(k)
    e_s    = sigma * signal_scale * e(k)              e in the unit the paper's Ke refers to
                                                      (signal_scale = 1000: e taken in mm);
                                                      sigma = +1 (fuzzy_error 'r-y', default)
                                                      or -1 ('y-r', the fuzzy inputs only)
    ec     = (e_s(k) - e_s(k-1)) / Ts                 ec_mode 'derivative' (signal unit/s), or
    ec     =  e_s(k) - e_s(k-1)                       ec_mode 'difference' (per sample);
                                                      ec = 0 at the first sample
    E      = sat(Ke  * e_s, E_lo,  E_hi)              eqs. (10)-(11): quantization, then limited
    EC     = sat(Kec * ec,  EC_lo, EC_hi)             to the fuzzy domain = the FIS input ranges
    (u_p, u_i, u_d) = FIS(E, EC)                      Table 2 rule base (paper_fuzzy_pid())
    Kp = sat(Kp0 + K1 u_p, kp_min, kp_max)            eqs. (4)-(6): fixed base plus correction
    Ki = sat(Ki0 + K2 u_i, ki_min, ki_max)            (gain_update = 'additive', the paper)
    Kd = sat(Kd0 + K3 u_d, kd_min, kd_max)
    u  = PID law with (Kp, Ki, Kd)                    jumboctl.control._pid (Astrom & Murray)

Noise treatment (all off by default, so the paper's law is unchanged; each is exactly inert
when off). The fuzzy correction sees sensor noise through ec, a difference quotient that
multiplies the noise by ~sqrt(2)/Ts; on a 1 kHz loop with a 0.02 mm draw-wire the gains chatter
between their limits. Three standard remedies, applied to the fuzzy inputs and the gains only
(the PID law itself is untouched):

    ec_f(k) = ec_f(k-1) + a (ec(k) - ec_f(k-1)),  a = 1 - exp(-Ts / ec_filter_tau)
                                                      first-order low-pass on ec (exact ZOH
                                                      discretisation), the usual filtering of
                                                      a derivative (Astrom & Murray, Feedback
                                                      Systems, 2008, §10.5 "Implementation",
                                                      filtering the derivative); ec_f is used
                                                      for EC
    E = 0 if |E| < e_deadband                         deadband on the quantized error (fuzzy
                                                      units): near the setpoint the correction
                                                      sees E = 0 instead of the noise
    K(k) = K(k-1) + sat(K*(k) - K(k-1), -rate Ts, rate Ts)
                                                      rate limit on each gain (kp_rate_max, ...
                                                      in gain units per s, after the limits):
                                                      a scheduled gain must vary slowly
                                                      against the loop (Astrom & Wittenmark,
                                                      Adaptive Control, 2nd ed., 1995, ch. 9
                                                      "Gain Scheduling")

RECOMMENDED_NOISE_TREATMENT holds the values chosen from measurements on the `jumbo_lift`
scenario (0.02 mm draw-wire noise, 16-bit ADC; see the README's noise table and
benchmarks/noise_fuzzy_pid.py); that scenario uses them.

Defaults are the paper's: Ke = Kec = 0.01, K1 = 60, K2 = K3 = 0.5. K1..K3 are in the gain
units of the PID (output per SI unit of e); the paper does not state its signal unit.

Sign convention: the paper calls e the "displacement deviation" without a sign. With e = r - y,
Table 2 lowers Kp for e > 0 at ec = 0 (rows PS..PB, column ZO: NS, NM, NM) and raises it for
e < 0, so the correction is not symmetric in e; fuzzy_error = 'y-r' mirrors the table's use
(the PID itself always acts on r - y).

gain_update = 'accumulating' is NOT the paper's law: K(k) = sat(K(k-1) + K1 u_p, ...) with
K(0) = Kp0 (and likewise Ki, Kd), as in public MATLAB fuzzy-PID code (`obj.kp = obj.kp +
del(1)`, fuzzy_anchors.md §1.5). It integrates the correction and can drift.

Inference: the exact engine (compiled `eval_packed`, MATLAB evalfis semantics, 101 output
samples) or, with use_lookup_table, a bilinear table of lut_points x lut_points over the
domain (`lut_eval`); the table's gains differ from the exact ones by at most K_i * max_error_i.

Fault-safe: if r or y is NaN/inf the output is 0.0 (valve to neutral) and the PID's fault flag
is set (latched until reset() by default, see PIDParams.fault_latch); gains are held.

Two paths: `FuzzyPID.update` is the readable Python law (inference by the reference numpy
engine, the compiled engine or the table); `fuzzy_pid_step` is the compiled kernel, callable
from other @njit code. With the same inference backend they agree bit for bit.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit, types
from numba.extending import overload
from numpy.typing import NDArray
from pydantic import Field, ValidationInfo, field_validator

from jumboctl.control._pid import (
    P_LATCH,
    P_TS,
    ST_FAULT,
    PIDParams,
    _bad,
    _ControlParams,
    pid_param_size,
    pid_reset_ref,
    pid_set_auto_ref,
    pid_set_manual_ref,
    pid_state_size,
    pid_step,
    pid_step_ref,
)
from jumboctl.fuzzy._compiled import PackedFIS, eval_packed, pack
from jumboctl.fuzzy._lookup import lut_eval, to_lookup_table
from jumboctl.fuzzy._model import FIS

# ---- packed parameters: PIDParams.pack() followed by these (float64[fuzzy_pid_param_size]) ----
_O = pid_param_size
FP_KP0 = _O + 0
FP_KI0 = _O + 1
FP_KD0 = _O + 2
FP_KE = _O + 3
FP_KEC = _O + 4
FP_K1 = _O + 5
FP_K2 = _O + 6
FP_K3 = _O + 7
FP_KP_MIN = _O + 8
FP_KP_MAX = _O + 9
FP_KI_MIN = _O + 10
FP_KI_MAX = _O + 11
FP_KD_MIN = _O + 12
FP_KD_MAX = _O + 13
FP_SCALE = _O + 14  #: sigma * signal_scale
FP_EC_DERIV = _O + 15  #: 1.0 ec = de/dt, 0.0 ec = per-sample difference
FP_ACCUM = _O + 16  #: 1.0 accumulating gain update (not the paper's)
FP_USE_LUT = _O + 17
FP_E_LO = _O + 18
FP_E_HI = _O + 19
FP_EC_LO = _O + 20
FP_EC_HI = _O + 21
FP_EC_ALPHA = _O + 22  #: ec filter coefficient a = 1 - exp(-Ts/tau); 1.0 = no filter
FP_E_DB = _O + 23  #: deadband on E (fuzzy units); 0.0 = none
FP_KP_STEP = _O + 24  #: largest gain change per sample (rate * Ts); inf = no rate limit
FP_KI_STEP = _O + 25
FP_KD_STEP = _O + 26
fuzzy_pid_param_size = _O + 27

# ---- state: the PID state (first pid_state_size entries) followed by these --------------------
_S = pid_state_size
FS_E_PREV = _S + 0  #: previous scaled error e_s
FS_INIT = _S + 1
FS_KP = _S + 2  #: current gains (the accumulator in 'accumulating' mode)
FS_KI = _S + 3
FS_KD = _S + 4
FS_X = _S + 5  #: (E, EC): quantized, saturated fuzzy inputs (2 entries)
FS_DK = _S + 7  #: (u_p, u_i, u_d): FIS outputs (3 entries)
FS_STATUS = _S + 10  #: last inference status bitmask (eval_packed / lut_eval)
FS_EC_F = _S + 11  #: filtered ec (the unfiltered ec when the filter is off)
fuzzy_pid_state_size = _S + 12

#: Noise treatment chosen on jumbo_lift (0.02 mm draw-wire noise at 1 kHz): see the module
#: docstring and benchmarks/noise_fuzzy_pid.py for the measurements behind each value.
#: On jumbo_lift (means of 3 seeds) it cuts the total variation of Kp from ~9000 to ~150 per s
#: and of the valve command from ~128 to ~10 V/s, lowers the overshoot from 4.8 % to 2.1 % and
#: leaves the rise time at 0.41 s. The deadband stays off: that joint's noise reaches the
#: correction through EC (~0.1 fuzzy units per ADC step), not through E (~1e-4), so a deadband
#: on E saves nothing there and delays the correction near the setpoint.
RECOMMENDED_NOISE_TREATMENT: dict[str, float] = {
    "ec_filter_tau": 0.01,
    "e_deadband": 0.0,
    "kp_rate_max": 200.0,
}


class FuzzyPIDParams(_ControlParams):
    """Parameters of the paper's fuzzy PID (equations in the module docstring).

    pid: the base PID (its kp, ki, kd are Kp0, Ki0, Kd0); ke, kec: quantization factors (per
    signal unit, per signal unit/s or per sample); k1, k2, k3: scale factors (gain units);
    kp_min..kd_max: gain limits (ki_min, kd_min >= 0; kp_min may be negative or -inf = no
    floor, eqs. 4-6 unclipped, to study what the floor does); signal_scale: signal units per
    SI unit of e (1000 for mm);
    ec_mode: 'derivative' | 'difference'; fuzzy_error: 'r-y' | 'y-r' (sign of the fuzzy
    inputs); gain_update: 'additive' (paper) | 'accumulating';
    use_lookup_table, lut_points: bilinear table instead of the exact engine;
    num_sample_points: output samples of the exact engine (MATLAB: 101);
    noise treatment (0 / inf = off): ec_filter_tau (s), e_deadband (fuzzy units of E, < the
    E domain's half-width), kp_rate_max, ki_rate_max, kd_rate_max (gain units per s).
    `FuzzyPIDParams.from_mapping(data)` (base PID as a nested 'pid' table) raises ParameterError.
    """

    pid: PIDParams
    ke: float = Field(default=0.01, gt=0.0, allow_inf_nan=False)
    kec: float = Field(default=0.01, gt=0.0, allow_inf_nan=False)
    k1: float = Field(default=60.0, ge=0.0, allow_inf_nan=False)
    k2: float = Field(default=0.5, ge=0.0, allow_inf_nan=False)
    k3: float = Field(default=0.5, ge=0.0, allow_inf_nan=False)
    kp_min: float = 0.0
    kp_max: float = math.inf
    ki_min: float = 0.0
    ki_max: float = math.inf
    kd_min: float = 0.0
    kd_max: float = math.inf
    signal_scale: float = Field(default=1.0, gt=0.0, allow_inf_nan=False)
    ec_mode: Literal["derivative", "difference"] = "derivative"
    fuzzy_error: Literal["r-y", "y-r"] = "r-y"
    gain_update: Literal["additive", "accumulating"] = "additive"
    use_lookup_table: bool = False
    lut_points: int = Field(default=61, ge=2, le=2001)
    num_sample_points: int = Field(default=101, ge=2, le=100001)
    ec_filter_tau: float = Field(default=0.0, ge=0.0, le=10.0, allow_inf_nan=False)
    e_deadband: float = Field(default=0.0, ge=0.0, allow_inf_nan=False)
    kp_rate_max: float = Field(default=math.inf, gt=0.0)
    ki_rate_max: float = Field(default=math.inf, gt=0.0)
    kd_rate_max: float = Field(default=math.inf, gt=0.0)

    @field_validator("kp_min", "kp_max", "ki_min", "ki_max", "kd_min", "kd_max")
    @classmethod
    def _limits(cls, v: float, info: ValidationInfo) -> float:
        name = info.field_name or ""
        if math.isnan(v):
            raise _bad("a number (+-inf allowed), not NaN")
        if name.endswith("_min") and name != "kp_min" and v < 0.0:
            raise _bad(">= 0 (gains are non-negative)")
        if name.endswith("_max"):
            lo = info.data.get(name[:-4] + "_min")
            if lo is not None and v < lo:
                raise _bad(f">= {name[:-4]}_min = {lo}")
        return v

    def pack(self, fis: FIS) -> NDArray[np.float64]:
        """float64[fuzzy_pid_param_size] for `fuzzy_pid_step`; the fuzzy domain is fis's inputs."""
        if len(fis.inputs) != 2 or len(fis.outputs) != 3:
            raise ValueError(
                f"the fuzzy PID needs a FIS with inputs (e, ec) and outputs (dKp, dKi, dKd); "
                f"{fis.name!r} has {len(fis.inputs)} inputs and {len(fis.outputs)} outputs"
            )
        p = np.zeros(fuzzy_pid_param_size)
        p[:pid_param_size] = self.pid.pack()
        p[FP_KP0] = self.pid.kp
        p[FP_KI0] = self.pid.ki
        p[FP_KD0] = self.pid.kd
        p[FP_KE] = self.ke
        p[FP_KEC] = self.kec
        p[FP_K1] = self.k1
        p[FP_K2] = self.k2
        p[FP_K3] = self.k3
        p[FP_KP_MIN] = self.kp_min
        p[FP_KP_MAX] = self.kp_max
        p[FP_KI_MIN] = self.ki_min
        p[FP_KI_MAX] = self.ki_max
        p[FP_KD_MIN] = self.kd_min
        p[FP_KD_MAX] = self.kd_max
        p[FP_SCALE] = self.signal_scale if self.fuzzy_error == "r-y" else -self.signal_scale
        p[FP_EC_DERIV] = 1.0 if self.ec_mode == "derivative" else 0.0
        p[FP_ACCUM] = 1.0 if self.gain_update == "accumulating" else 0.0
        p[FP_USE_LUT] = 1.0 if self.use_lookup_table else 0.0
        p[FP_E_LO], p[FP_E_HI] = fis.inputs[0].range
        p[FP_EC_LO], p[FP_EC_HI] = fis.inputs[1].range
        ts = self.pid.ts
        p[FP_EC_ALPHA] = 1.0 if self.ec_filter_tau == 0.0 else -math.expm1(-ts / self.ec_filter_tau)
        half = 0.5 * (p[FP_E_HI] - p[FP_E_LO])
        if self.e_deadband >= half:
            from jumboctl.errors import ParameterError

            raise ParameterError(
                "e_deadband", self.e_deadband, f">= 0 and < {half:g} (half the E domain)"
            )
        p[FP_E_DB] = self.e_deadband
        p[FP_KP_STEP] = self.kp_rate_max * ts
        p[FP_KI_STEP] = self.ki_rate_max * ts
        p[FP_KD_STEP] = self.kd_rate_max * ts
        return p


def new_fuzzy_pid_state() -> NDArray[np.float64]:
    """A fresh state array float64[fuzzy_pid_state_size] (automatic mode, I = 0)."""
    return np.zeros(fuzzy_pid_state_size)


@njit(cache=True)
def _sat(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _infer(
    x: NDArray[np.float64],
    fis_packed: PackedFIS | None,
    lut_packed: object,
    dk: NDArray[np.float64],
    use_lut: bool,
) -> int:
    """Inference for compiled callers: the table or the exact engine (see `_infer_overload`)."""
    raise NotImplementedError("_infer is only callable from numba-compiled code")


@overload(_infer, inline="always")
def _infer_overload(x, fis_packed, lut_packed, dk, use_lut):  # type: ignore[no-untyped-def]
    """Chosen by argument types at compile time: a None engine is never compiled in, so only
    the engine in use costs anything per step (a PackedFIS argument that merely sits in a dead
    branch costs ~0.25 us of reference counting per call)."""
    if isinstance(lut_packed, types.NoneType):

        def exact_only(x, fis_packed, lut_packed, dk, use_lut):  # type: ignore[no-untyped-def]
            return eval_packed(x, fis_packed, dk)

        return exact_only
    if isinstance(fis_packed, types.NoneType):

        def table_only(x, fis_packed, lut_packed, dk, use_lut):  # type: ignore[no-untyped-def]
            return lut_eval(x, lut_packed, dk)

        return table_only

    def either(x, fis_packed, lut_packed, dk, use_lut):  # type: ignore[no-untyped-def]
        if use_lut:
            return lut_eval(x, lut_packed, dk)
        return eval_packed(x, fis_packed, dk)

    return either


@njit(cache=True)
def fuzzy_pid_step(
    st: NDArray[np.float64],
    r: float,
    y: float,
    p: NDArray[np.float64],
    fis_packed: PackedFIS | None,
    lut_packed: object,
    gains_out: NDArray[np.float64],
) -> float:
    """One fuzzy-PID sample (compiled): updates st, writes (Kp, Ki, Kd) to gains_out, returns u.

    p = FuzzyPIDParams.pack(fis); fis_packed = jumboctl.fuzzy._compiled.pack(fis);
    lut_packed = the lookup table's .packed. Pass None for the engine not used: numba then
    compiles only the other one (about 0.25 us faster per step, because a PackedFIS argument
    costs reference counting on every call where its branch exists). With both given,
    p[FP_USE_LUT] selects at run time. `FuzzyPID.kernel_args()` returns the right triple.
    st and p begin with the PID's state and parameters, so they are passed to pid_step whole.
    """
    if st[FS_INIT] == 0.0:
        st[FS_KP] = p[FP_KP0]
        st[FS_KI] = p[FP_KI0]
        st[FS_KD] = p[FP_KD0]
    if (not (np.isfinite(r) and np.isfinite(y))) or (st[ST_FAULT] != 0.0 and p[P_LATCH] != 0.0):
        gains_out[0] = st[FS_KP]
        gains_out[1] = st[FS_KI]
        gains_out[2] = st[FS_KD]
        return pid_step(st, r, y, st[FS_KP], st[FS_KI], st[FS_KD], p)
    e_s = p[FP_SCALE] * (r - y)
    if st[FS_INIT] == 0.0:
        st[FS_E_PREV] = e_s
        st[FS_INIT] = 1.0
    de = e_s - st[FS_E_PREV]
    ec = de / p[P_TS] if p[FP_EC_DERIV] != 0.0 else de
    if p[FP_EC_ALPHA] < 1.0:  # first-order filter on ec (off: ec exactly as computed)
        ec = st[FS_EC_F] + p[FP_EC_ALPHA] * (ec - st[FS_EC_F])
    st[FS_EC_F] = ec
    x = st[FS_X : FS_X + 2]
    dk = st[FS_DK : FS_DK + 3]
    x[0] = _sat(p[FP_KE] * e_s, p[FP_E_LO], p[FP_E_HI])
    if abs(x[0]) < p[FP_E_DB]:  # deadband on E
        x[0] = 0.0
    x[1] = _sat(p[FP_KEC] * ec, p[FP_EC_LO], p[FP_EC_HI])
    st[FS_STATUS] = float(_infer(x, fis_packed, lut_packed, dk, p[FP_USE_LUT] != 0.0))
    if p[FP_ACCUM] != 0.0:
        kp = st[FS_KP] + p[FP_K1] * dk[0]
        ki = st[FS_KI] + p[FP_K2] * dk[1]
        kd = st[FS_KD] + p[FP_K3] * dk[2]
    else:
        kp = p[FP_KP0] + p[FP_K1] * dk[0]
        ki = p[FP_KI0] + p[FP_K2] * dk[1]
        kd = p[FP_KD0] + p[FP_K3] * dk[2]
    kp = _sat(kp, p[FP_KP_MIN], p[FP_KP_MAX])
    ki = _sat(ki, p[FP_KI_MIN], p[FP_KI_MAX])
    kd = _sat(kd, p[FP_KD_MIN], p[FP_KD_MAX])
    if p[FP_KP_STEP] < np.inf:  # rate limits on the gain changes (off: the gains as computed)
        kp = st[FS_KP] + _sat(kp - st[FS_KP], -p[FP_KP_STEP], p[FP_KP_STEP])
    if p[FP_KI_STEP] < np.inf:
        ki = st[FS_KI] + _sat(ki - st[FS_KI], -p[FP_KI_STEP], p[FP_KI_STEP])
    if p[FP_KD_STEP] < np.inf:
        kd = st[FS_KD] + _sat(kd - st[FS_KD], -p[FP_KD_STEP], p[FP_KD_STEP])
    st[FS_KP] = kp
    st[FS_KI] = ki
    st[FS_KD] = kd
    st[FS_E_PREV] = e_s
    gains_out[0] = kp
    gains_out[1] = ki
    gains_out[2] = kd
    return pid_step(st, r, y, kp, ki, kd, p)


Backend = Literal["reference", "compiled"]


class FuzzyPID:
    """Step-by-step fuzzy PID (the paper's law; equations in the module docstring).

    fis: the rule base (default `paper_fuzzy_pid()`); backend: inference by the reference
    numpy engine ('reference') or the compiled engine ('compiled', the kernel's); ignored when
    params.use_lookup_table (then the table). After `update`: kp, ki, kd (gains used), e_q, ec_q
    (fuzzy inputs), dk (FIS outputs), fault. For compiled callers: `kernel_args()` (or `p`,
    `fis_packed`, `lut_packed`) and `new_state()`.
    """

    def __init__(
        self, params: FuzzyPIDParams, fis: FIS | None = None, backend: Backend = "compiled"
    ) -> None:
        if backend not in ("reference", "compiled"):
            raise ValueError(f"backend must be 'reference' or 'compiled', got {backend!r}")
        if fis is None:
            from jumboctl.fuzzy.paper import paper_fuzzy_pid

            fis = paper_fuzzy_pid()
        self.params = params
        self.fis = fis
        self.backend = backend
        self.p = params.pack(fis)
        self.fis_packed = pack(fis, params.num_sample_points)
        n_lut = params.lut_points if params.use_lookup_table else 2
        self.lut = to_lookup_table(fis, n_lut)
        self.lut_packed = self.lut.packed
        self._st = new_fuzzy_pid_state()
        self.kp, self.ki, self.kd = params.pid.kp, params.pid.ki, params.pid.kd
        self.e_q = 0.0
        self.ec_q = 0.0
        self.dk = (0.0, 0.0, 0.0)

    @property
    def lut_max_error(self) -> NDArray[np.float64]:
        """The table's reported error bound per output (fuzzy units), shape (3,)."""
        return np.broadcast_to(np.asarray(self.lut.max_error, dtype=np.float64), (3,)).copy()

    def kernel_args(self) -> tuple[NDArray[np.float64], PackedFIS | None, object]:
        """(p, fis_packed, lut_packed) for `fuzzy_pid_step`, the unused engine as None."""
        if self.params.use_lookup_table:
            return self.p, None, self.lut_packed
        return self.p, self.fis_packed, None

    def new_state(self) -> NDArray[np.float64]:
        """A fresh state array for `fuzzy_pid_step`."""
        return new_fuzzy_pid_state()

    def _infer(self, x: NDArray[np.float64], out: NDArray[np.float64]) -> float:
        if self.params.use_lookup_table:
            return float(lut_eval(x, self.lut_packed, out))
        if self.backend == "compiled":
            return float(eval_packed(x, self.fis_packed, out))
        from jumboctl.fuzzy._inference import evaluate

        out[:] = evaluate(
            self.fis,
            x,
            num_sample_points=self.params.num_sample_points,
            out_of_range="none",
            no_rule_fired="none",
            empty_output="none",
            backend="reference",
        )[0]
        return 0.0

    def update(self, r: float, y: float) -> float:
        """One sample: setpoint r, measurement y (SI) -> valve command u."""
        r = float(r)
        y = float(y)
        p = self.p
        st = self._st
        pst = st[:pid_state_size]
        pp = p[:pid_param_size]
        if st[FS_INIT] == 0.0:
            st[FS_KP], st[FS_KI], st[FS_KD] = p[FP_KP0], p[FP_KI0], p[FP_KD0]
        if (not (math.isfinite(r) and math.isfinite(y))) or (
            pst[ST_FAULT] != 0.0 and pp[P_LATCH] != 0.0
        ):
            return pid_step_ref(pst, r, y, st[FS_KP], st[FS_KI], st[FS_KD], pp)
        e_s = p[FP_SCALE] * (r - y)  # error in the signal unit of Ke
        if st[FS_INIT] == 0.0:
            st[FS_E_PREV] = e_s
            st[FS_INIT] = 1.0
        de = e_s - st[FS_E_PREV]
        ec = de / pp[P_TS] if p[FP_EC_DERIV] != 0.0 else de
        if p[FP_EC_ALPHA] < 1.0:  # ec_f += a (ec - ec_f): first-order filter on ec
            ec = st[FS_EC_F] + p[FP_EC_ALPHA] * (ec - st[FS_EC_F])
        st[FS_EC_F] = ec
        x = st[FS_X : FS_X + 2]
        dk = st[FS_DK : FS_DK + 3]
        x[0] = min(max(p[FP_KE] * e_s, p[FP_E_LO]), p[FP_E_HI])  # eqs. (10)-(11)
        if abs(x[0]) < p[FP_E_DB]:  # deadband on E near zero
            x[0] = 0.0
        x[1] = min(max(p[FP_KEC] * ec, p[FP_EC_LO]), p[FP_EC_HI])
        st[FS_STATUS] = self._infer(x, dk)
        if p[FP_ACCUM] != 0.0:  # not the paper: K <- K + dK
            kp = st[FS_KP] + p[FP_K1] * dk[0]
            ki = st[FS_KI] + p[FP_K2] * dk[1]
            kd = st[FS_KD] + p[FP_K3] * dk[2]
        else:  # eqs. (4)-(6): K = K0 + K_i * u_i
            kp = p[FP_KP0] + p[FP_K1] * dk[0]
            ki = p[FP_KI0] + p[FP_K2] * dk[1]
            kd = p[FP_KD0] + p[FP_K3] * dk[2]
        kp = min(max(kp, p[FP_KP_MIN]), p[FP_KP_MAX])
        ki = min(max(ki, p[FP_KI_MIN]), p[FP_KI_MAX])
        kd = min(max(kd, p[FP_KD_MIN]), p[FP_KD_MAX])
        # rate limits: K(k) = K(k-1) + sat(K*(k) - K(k-1), -rate Ts, rate Ts)
        for j, k_new in ((FS_KP, kp), (FS_KI, ki), (FS_KD, kd)):
            step = p[FP_KP_STEP + (j - FS_KP)]
            if step < math.inf:
                k_new = st[j] + min(max(k_new - st[j], -step), step)
            st[j] = k_new
        kp, ki, kd = st[FS_KP], st[FS_KI], st[FS_KD]
        st[FS_E_PREV] = e_s
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.e_q, self.ec_q = float(x[0]), float(x[1])
        self.dk = (float(dk[0]), float(dk[1]), float(dk[2]))
        return pid_step_ref(pst, r, y, kp, ki, kd, pp)

    def reset(self, i0: float = 0.0) -> None:
        """Back to automatic with I = i0, base gains, no fault, no error memory."""
        self._st[:] = 0.0
        pid_reset_ref(self._st[:pid_state_size], float(i0))
        self.kp, self.ki, self.kd = self.params.pid.kp, self.params.pid.ki, self.params.pid.kd

    def set_manual(self, u: float) -> None:
        """Manual mode with output u; the PID state tracks for a bumpless return."""
        pid_set_manual_ref(self._st[:pid_state_size], float(u))

    def set_auto(self) -> None:
        """Automatic mode; the integrator is re-initialised so u continues from the last output."""
        pid_set_auto_ref(self._st[:pid_state_size])

    @property
    def fault(self) -> bool:
        """True if a non-finite r or y was seen (latched) or is present (unlatched)."""
        return bool(self._st[ST_FAULT] != 0.0)

    @property
    def status(self) -> int:
        """Inference status bitmask of the last sample (see jumboctl.fuzzy._compiled)."""
        return int(self._st[FS_STATUS])

    @property
    def state(self) -> NDArray[np.float64]:
        """A copy of the state array (PID ST_* indices, then FS_* indices)."""
        return self._st.copy()

    def __repr__(self) -> str:
        p = self.params
        inf = "table" if p.use_lookup_table else self.backend
        return (
            f"FuzzyPID(Kp0={p.pid.kp}, Ki0={p.pid.ki}, Kd0={p.pid.kd}, Ke={p.ke}, Kec={p.kec}, "
            f"K=({p.k1}, {p.k2}, {p.k3}), {p.gain_update}, inference={inf})"
        )
