"""Sensor models: draw-wire length sensor, rotary encoder, pressure transducer, temperature sensor.

Catalogue
---------
DrawWireSensor       pull-rope cylinder-length sensor (m), 4-20 mA or 0-10 V, ADC quantization.
RotaryEncoder        quadrature encoder (rad): counts/rev, x1/x2/x4, incremental, single/multi-turn.
PressureTransducer   pressure transmitter (Pa), default 0-40 MPa, 4-20 mA, 12-bit ADC.
TemperatureSensor    PT100 + transmitter (K inside; degC only at the edges), lag and noise.
FaultSpec            injected fault: stuck, drift, open wire, spikes, from a time t_fault.
load_sensor          build any of the four from a dict (TOML table) with key ``sensor``.
sensor_state         fresh state vector for one sensor (float64[S_SIZE]).
measure_ref          readable reference: one reading, pure (returns reading and new state).
sensor_measure       compiled kernel (numba, callable from @njit code): updates state in place.
seed_sensors         seed the compiled kernels' random stream (numba's own np.random state).
CompiledStream       that stream as an rng for measure_ref (reference == compiled with noise).
reading_status       compiled plausibility check of one reading -> status code (STATUS_*).
classify             Python wrapper of reading_status returning a SensorStatus.
celsius_to_kelvin, kelvin_to_celsius   edge conversions.

Signal chain of one sample (each step one line in ``measure_ref``)::

    true value x --first-order lag (tau)--> x_f --sample & hold (1/sample_rate)-->
    + drift (from t_fault) + Gaussian noise (std) + spike (prob., amplitude)
    --> resolution --> output signal (mA / V, saturated) --> ADC code (bits) --> reading (SI)

Signal conventions.

- 4-20 mA: live-zero direct-current signal of IEC 60381-1 ("Analogue signals for process
  control systems, Part 1: Direct current signals"); 0-10 V: IEC 60381-2 (direct voltage).
- Failure levels follow NAMUR NE 43: measurement information within 3.8 ... 20.5 mA (the
  transmitter saturates there, so noise or drift never fakes a fault); currents <= 3.6 mA or
  >= 21 mA signal a failure. An open wire breaks the loop: 0 mA, read as FAULT_LOW.
- 0-10 V has no live zero, so an open wire is only detectable with a pull-up on the input: the
  model drives it to 12 V (above the 11 V fault threshold; saturation at 10.5 V) [E: assumption].
- Encoders are digital: counts = floor(x / resolution) (a counter changes at edges), resolution =
  2π / (quadrature·counts_per_rev). A broken line is reported by the line-driver diagnostics;
  the reading is NaN and classified FAULT_LOW.

Faults (one per sensor, active for t >= t_fault): ``stuck`` holds the last reading taken before
t_fault; ``drift`` adds drift_rate·(t - t_fault) (SI unit per s); ``open_wire`` gives the
out-of-range reading above; ``spikes`` adds ±spike_amplitude with probability spike_probability
per sample. Stuck and drift cannot be seen in one reading; they need redundancy (draw-wire
against encoder, jumbo_domain.md §4.6) or rate checks.

Default noise, lag and ADC figures are estimates [E] typical of industrial data sheets, not
values of a particular product.
"""

from __future__ import annotations

import math
from enum import IntEnum
from pathlib import Path
from typing import Any, Literal, NoReturn

import numba
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from jumboctl._config import _allowed_from_error
from jumboctl.errors import ParameterError

__all__ = [
    "CompiledStream",
    "DrawWireSensor",
    "FaultSpec",
    "PressureTransducer",
    "RotaryEncoder",
    "SensorStatus",
    "TemperatureSensor",
    "celsius_to_kelvin",
    "classify",
    "kelvin_to_celsius",
    "load_sensor",
    "measure_ref",
    "reading_status",
    "seed_sensors",
    "sensor_measure",
    "sensor_state",
]

# --- packed parameter vector layout (float64[P_SIZE]) ------------------------------------------
P_OUTPUT = 0  # OUT_CURRENT, OUT_VOLTAGE or OUT_DIGITAL
P_RANGE_MIN = 1  # measuring range, SI unit of the quantity
P_RANGE_MAX = 2
P_SIG_LO = 3  # output signal at range_min / range_max (mA or V)
P_SIG_HI = 4
P_SAT_LO = 5  # output saturation limits (mA or V)
P_SAT_HI = 6
P_FAULT_LO = 7  # a signal below / above these is a failure (mA or V)
P_FAULT_HI = 8
P_ADC_LO = 9  # ADC input span (mA or V)
P_ADC_HI = 10
P_ADC_STEPS = 11  # 2**bits - 1; 0 = ideal (no quantization)
P_RESOLUTION = 12  # quantum of the quantity before the output stage (SI); 0 = none
P_NOISE_STD = 13  # Gaussian noise std (SI)
P_TAU = 14  # first-order lag time constant (s); 0 = none
P_SAMPLE_PERIOD = 15  # sample-and-hold period (s); 0 = a new sample at every call
P_FAULT_KIND = 16  # FAULT_*
P_T_FAULT = 17  # fault onset (s)
P_DRIFT_RATE = 18  # SI unit per s
P_SPIKE_PROB = 19  # probability per sample
P_SPIKE_AMP = 20  # SI
P_OPEN_SIGNAL = 21  # signal with an open wire (mA or V)
P_WRAP_LO = 22  # encoder wrap interval [lo, lo + span) (rad)
P_WRAP_SPAN = 23  # 0 = no wrap
# derived by pack() so that the kernels multiply instead of divide
P_K_SIG = 24  # (sig_hi - sig_lo) / (range_max - range_min), signal per SI unit
P_K_ENG = 25  # 1 / P_K_SIG, SI unit per signal unit
P_K_ADC = 26  # adc_steps / (adc_hi - adc_lo), codes per signal unit (0 if ideal)
P_ADC_LSB = 27  # (adc_hi - adc_lo) / adc_steps, signal per code (0 if ideal)
P_INV_RES = 28  # 1 / resolution (0 if none)
P_INV_PERIOD = 29  # 1 / sample period (0 if every call)
P_SIZE = 30

# --- state vector layout (float64[S_SIZE]) -----------------------------------------------------
S_HELD = 0  # last reading (held between samples)
S_T_NEXT = 1  # time of the next sample (s)
S_LAG = 2  # lag-filter output (SI)
S_T_LAST = 3  # time of the previous call (s)
S_INIT = 4  # 1 after the first call
S_HAVE = 5  # 1 once a reading has been taken
S_SIZE = 6

OUT_CURRENT = 0
OUT_VOLTAGE = 1
OUT_DIGITAL = 2

FAULT_NONE = 0
FAULT_STUCK = 1
FAULT_DRIFT = 2
FAULT_OPEN_WIRE = 3
FAULT_SPIKES = 4
_FAULT_CODES = {"none": 0, "stuck": 1, "drift": 2, "open_wire": 3, "spikes": 4}

STATUS_OK = 0
STATUS_UNDER_RANGE = 1
STATUS_OVER_RANGE = 2
STATUS_FAULT_LOW = 3
STATUS_FAULT_HIGH = 4


class SensorStatus(IntEnum):
    """Plausibility of one reading (NAMUR NE 43 bands for analogue outputs)."""

    OK = STATUS_OK
    UNDER_RANGE = STATUS_UNDER_RANGE  # below the measuring range, still a measurement
    OVER_RANGE = STATUS_OVER_RANGE  # above the measuring range, still a measurement
    FAULT_LOW = STATUS_FAULT_LOW  # <= 3.6 mA: open wire / sensor failure; encoder line break
    FAULT_HIGH = STATUS_FAULT_HIGH  # >= 21 mA: short circuit / failure; 0-10 V open wire

    @property
    def is_fault(self) -> bool:
        """True for FAULT_LOW and FAULT_HIGH (the reading is not a measurement)."""
        return self >= SensorStatus.FAULT_LOW


# Output stages: (sig_lo, sig_hi, sat_lo, sat_hi, fault_lo, fault_hi, adc_lo, adc_hi, open_wire)
_OUTPUT_STAGES: dict[str, tuple[int, tuple[float, ...]]] = {
    # IEC 60381-1 live zero; NAMUR NE 43 saturation 3.8/20.5 mA and failure 3.6/21 mA; PLC input
    # span 0-24 mA [E]; open loop 0 mA.
    "4-20mA": (OUT_CURRENT, (4.0, 20.0, 3.8, 20.5, 3.6, 21.0, 0.0, 24.0, 0.0)),
    # IEC 60381-2; saturation 10.5 V, failure above 11 V, input span 0-12 V, pull-up 12 V [E].
    "0-10V": (OUT_VOLTAGE, (0.0, 10.0, 0.0, 10.5, -1.0, 11.0, 0.0, 12.0, 12.0)),
}


def _raise_parameter_error(exc: ValidationError, source: str | Path | None = None) -> NoReturn:
    err = exc.errors()[0]
    inner = (err.get("ctx") or {}).get("error")
    loc = ".".join(str(x) for x in err.get("loc", ()))
    if isinstance(inner, ParameterError):
        key = f"{loc}.{inner.key}" if loc else inner.key
        raise ParameterError(key, inner.value, inner.allowed, source or inner.source) from exc
    key = loc or "<root>"
    raise ParameterError(key, err.get("input"), _allowed_from_error(err), source) from exc


class _Params(BaseModel):
    """Frozen, extra="forbid", finite floats; bad values raise ParameterError."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            _raise_parameter_error(exc)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | Path | None = None) -> Any:
        """Validate a dict (e.g. a TOML table); errors name the key, value and allowed range."""
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            _raise_parameter_error(exc, source)


class FaultSpec(_Params):
    """Injected fault, active for t >= t_fault (s). drift_rate in SI unit/s, spike in SI."""

    kind: Literal["none", "stuck", "drift", "open_wire", "spikes"] = "none"
    t_fault: float = Field(0.0, ge=0.0)
    drift_rate: float = 0.0
    spike_probability: float = Field(0.0, ge=0.0, le=1.0)
    spike_amplitude: float = Field(0.0, ge=0.0)


class _SensorBase(_Params):
    """Fields shared by all sensors. range in SI units; sample_rate in Hz (0 = every call)."""

    range_min: float
    range_max: float
    noise_std: float = Field(0.0, ge=0.0)
    tau: float = Field(0.0, ge=0.0)
    sample_rate: float = Field(1000.0, ge=0.0)
    fault: FaultSpec = FaultSpec()

    def model_post_init(self, context: Any, /) -> None:
        if not self.range_max > self.range_min:
            raise ParameterError("range_max", self.range_max, f"> range_min ({self.range_min})")

    def _pack_common(self, p: NDArray[np.float64]) -> None:
        p[P_RANGE_MIN] = self.range_min
        p[P_RANGE_MAX] = self.range_max
        p[P_NOISE_STD] = self.noise_std
        p[P_TAU] = self.tau
        p[P_SAMPLE_PERIOD] = 0.0 if self.sample_rate == 0.0 else 1.0 / self.sample_rate
        p[P_FAULT_KIND] = _FAULT_CODES[self.fault.kind]
        p[P_T_FAULT] = self.fault.t_fault
        p[P_DRIFT_RATE] = self.fault.drift_rate
        p[P_SPIKE_PROB] = self.fault.spike_probability
        p[P_SPIKE_AMP] = self.fault.spike_amplitude
        p[P_INV_PERIOD] = self.sample_rate
        if p[P_RESOLUTION] > 0.0:
            p[P_INV_RES] = 1.0 / p[P_RESOLUTION]
        if p[P_OUTPUT] != OUT_DIGITAL:
            p[P_K_SIG] = (p[P_SIG_HI] - p[P_SIG_LO]) / (self.range_max - self.range_min)
            p[P_K_ENG] = (self.range_max - self.range_min) / (p[P_SIG_HI] - p[P_SIG_LO])
            if p[P_ADC_STEPS] > 0.0:
                p[P_K_ADC] = p[P_ADC_STEPS] / (p[P_ADC_HI] - p[P_ADC_LO])
                p[P_ADC_LSB] = (p[P_ADC_HI] - p[P_ADC_LO]) / p[P_ADC_STEPS]


class _AnalogSensor(_SensorBase):
    """Analogue transmitter: output '4-20mA' or '0-10V', ADC bits (0 = ideal), resolution (SI)."""

    output: Literal["4-20mA", "0-10V"] = "4-20mA"
    adc_bits: int = Field(12, ge=0, le=24)
    resolution: float = Field(0.0, ge=0.0)

    def pack(self) -> NDArray[np.float64]:
        """Parameter vector float64[P_SIZE] for sensor_measure / reading_status."""
        p = np.zeros(P_SIZE)
        code, stage = _OUTPUT_STAGES[self.output]
        p[P_OUTPUT] = code
        (
            p[P_SIG_LO],
            p[P_SIG_HI],
            p[P_SAT_LO],
            p[P_SAT_HI],
            p[P_FAULT_LO],
            p[P_FAULT_HI],
            p[P_ADC_LO],
            p[P_ADC_HI],
            p[P_OPEN_SIGNAL],
        ) = stage
        p[P_ADC_STEPS] = 0.0 if self.adc_bits == 0 else float(2**self.adc_bits - 1)
        p[P_RESOLUTION] = self.resolution
        self._pack_common(p)
        return p

    @property
    def quantum(self) -> float:
        """Reading step of the ADC in SI units (0 if ideal)."""
        if self.adc_bits == 0:
            return 0.0
        _, st = _OUTPUT_STAGES[self.output]
        per_signal = (self.range_max - self.range_min) / (st[1] - st[0])
        return (st[7] - st[6]) / (2**self.adc_bits - 1) * per_signal


class DrawWireSensor(_AnalogSensor):
    """Draw-wire (pull-rope) cylinder-length sensor, length in m (default 0-1.25 m, 4-20 mA).

    Defaults [E]: noise 0.1 mm std, no lag, 1 kHz sampling, 16-bit ADC (0.023 mm per code).
    """

    sensor: Literal["draw_wire"] = "draw_wire"
    range_min: float = 0.0
    range_max: float = 1.25
    noise_std: float = Field(1e-4, ge=0.0)
    adc_bits: int = Field(16, ge=0, le=24)


class PressureTransducer(_AnalogSensor):
    """Pressure transmitter, Pa (default 0-40 MPa, 4-20 mA, 12-bit ADC).

    Defaults [E]: noise 0.05 % FS (20 kPa) std, response time constant 1 ms, 1 kHz sampling.
    """

    sensor: Literal["pressure"] = "pressure"
    range_min: float = 0.0
    range_max: float = 40e6
    noise_std: float = Field(2e4, ge=0.0)
    tau: float = Field(1e-3, ge=0.0)


class TemperatureSensor(_AnalogSensor):
    """PT100 with a 4-20 mA transmitter; temperature in K (default -40 ... +150 degC).

    Defaults [E]: noise 0.05 K std, thermowell lag tau = 3 s, 10 Hz sampling, 12-bit ADC.
    """

    sensor: Literal["temperature"] = "temperature"
    range_min: float = 233.15
    range_max: float = 423.15
    noise_std: float = Field(0.05, ge=0.0)
    tau: float = Field(3.0, ge=0.0)
    sample_rate: float = Field(10.0, ge=0.0)


class RotaryEncoder(_SensorBase):
    """Quadrature rotary encoder; angle in rad.

    counts_per_rev lines with x1/x2/x4 decoding give resolution 2π/(quadrature·counts_per_rev).
    mode: 'incremental' (counts from 0 rad at homing, no wrap), 'single_turn' (absolute, wraps
    into [range_min, range_min + 2π)), 'multi_turn' (absolute, wraps into ±turns·π).
    Default 2048 lines x4 = 8192 counts/rev (0.77 mrad), range -π ... π, no noise.
    """

    sensor: Literal["encoder"] = "encoder"
    range_min: float = -math.pi
    range_max: float = math.pi
    counts_per_rev: int = Field(2048, ge=1, le=2**24)
    quadrature: Literal[1, 2, 4] = 4
    mode: Literal["incremental", "single_turn", "multi_turn"] = "incremental"
    turns: int = Field(4096, ge=1, le=2**20)

    def model_post_init(self, context: Any, /) -> None:
        super().model_post_init(context)
        if self.mode == "single_turn" and self.range_max - self.range_min > 2.0 * math.pi + 1e-12:
            raise ParameterError(
                "range_max", self.range_max, f"<= range_min + 2π ({self.range_min + 2 * math.pi})"
            )
        if self.mode == "multi_turn":
            half = self.turns * math.pi
            if self.range_min < -half or self.range_max > half:
                raise ParameterError(
                    "turns", self.turns, f"turns·π >= max(|range_min|, |range_max|) (±{half})"
                )

    @property
    def resolution(self) -> float:
        """Angle per count, rad."""
        return 2.0 * math.pi / (self.quadrature * self.counts_per_rev)

    def pack(self) -> NDArray[np.float64]:
        """Parameter vector float64[P_SIZE] for sensor_measure / reading_status."""
        p = np.zeros(P_SIZE)
        p[P_OUTPUT] = OUT_DIGITAL
        p[P_RESOLUTION] = self.resolution
        if self.mode == "single_turn":
            p[P_WRAP_LO] = self.range_min
            p[P_WRAP_SPAN] = 2.0 * math.pi
        elif self.mode == "multi_turn":
            p[P_WRAP_LO] = -self.turns * math.pi
            p[P_WRAP_SPAN] = 2.0 * math.pi * self.turns
        self._pack_common(p)
        return p


Sensor = DrawWireSensor | PressureTransducer | TemperatureSensor | RotaryEncoder
_BY_NAME: dict[str, type[_SensorBase]] = {
    "draw_wire": DrawWireSensor,
    "pressure": PressureTransducer,
    "temperature": TemperatureSensor,
    "encoder": RotaryEncoder,
}


def load_sensor(data: dict[str, Any], source: str | Path | None = None) -> Sensor:
    """Build a sensor from a dict whose key ``sensor`` is draw_wire|pressure|temperature|encoder."""
    name = data.get("sensor")
    if name not in _BY_NAME:
        raise ParameterError("sensor", name, " | ".join(_BY_NAME), source)
    return _BY_NAME[str(name)].from_dict(data, source)


def celsius_to_kelvin(t_c: float) -> float:
    """T[K] = T[degC] + 273.15."""
    return t_c + 273.15


def kelvin_to_celsius(t_k: float) -> float:
    """T[degC] = T[K] - 273.15."""
    return t_k - 273.15


def sensor_state() -> NDArray[np.float64]:
    """Fresh state float64[S_SIZE]; the first call initialises the lag to the true value."""
    s = np.zeros(S_SIZE)
    s[S_HELD] = math.nan
    return s


# --- readable reference ------------------------------------------------------------------------


def _output_stage_ref(v: float, p: NDArray[np.float64], open_wire: bool) -> float:
    """Quantity (SI, already disturbed) -> reading (SI) through resolution, signal and ADC."""
    if p[P_OUTPUT] == OUT_DIGITAL:
        if open_wire:
            return math.nan
        if p[P_RESOLUTION] > 0.0:
            v = math.floor(v * p[P_INV_RES]) * p[P_RESOLUTION]  # counter: changes at edges
        span = p[P_WRAP_SPAN]
        if span > 0.0:
            v = v - span * math.floor((v - p[P_WRAP_LO]) / span)  # wrap into [lo, lo + span)
        return v
    if p[P_RESOLUTION] > 0.0:
        v = math.floor(v * p[P_INV_RES] + 0.5) * p[P_RESOLUTION]  # mid-tread resolution
    sig = p[P_SIG_LO] + (v - p[P_RANGE_MIN]) * p[P_K_SIG]  # linear transmitter, mA or V
    sig = min(max(sig, p[P_SAT_LO]), p[P_SAT_HI])  # NE 43 saturation 3.8 .. 20.5 mA
    if open_wire:
        sig = p[P_OPEN_SIGNAL]  # broken loop: 0 mA (or pull-up voltage)
    if p[P_ADC_STEPS] > 0.0:
        sig = min(max(sig, p[P_ADC_LO]), p[P_ADC_HI])  # ADC input span
        code = math.floor((sig - p[P_ADC_LO]) * p[P_K_ADC] + 0.5)  # rounding ADC
        sig = p[P_ADC_LO] + code * p[P_ADC_LSB]
    return p[P_RANGE_MIN] + (sig - p[P_SIG_LO]) * p[P_K_ENG]  # scaling in the PLC


def measure_ref(
    true_value: float,
    t: float,
    state: NDArray[np.float64],
    params: NDArray[np.float64],
    rng: np.random.Generator | CompiledStream,
) -> tuple[float, NDArray[np.float64]]:
    """One reading (SI) of ``true_value`` at time ``t`` (s); returns (reading, new_state).

    Pure: ``state`` is not modified. Lag: x_f += (1 - exp(-Δt/τ))(x - x_f), Δt since the previous
    call, exact if x had its current value over that interval. A new sample is taken when t
    reaches the next sample instant (k·T after the first call), otherwise the held reading is
    returned. Noise uses rng.standard_normal, spikes rng.random.
    """
    p = params
    s = state.copy()
    if s[S_INIT] == 0.0:
        s[S_LAG] = true_value
        s[S_T_LAST] = t
        s[S_T_NEXT] = t
        s[S_INIT] = 1.0
    dt = float(t - s[S_T_LAST])
    tau = float(p[P_TAU])
    if tau > 0.0:
        if dt > 0.0:
            s[S_LAG] += (1.0 - math.exp(-dt / tau)) * (true_value - s[S_LAG])
    else:
        s[S_LAG] = true_value
    s[S_T_LAST] = t
    period = p[P_SAMPLE_PERIOD]
    if period > 0.0:
        if t < s[S_T_NEXT] - 1e-9 * period:
            return s[S_HELD], s
        s[S_T_NEXT] += (math.floor((t - s[S_T_NEXT]) * p[P_INV_PERIOD] + 1e-9) + 1.0) * period
    kind = int(p[P_FAULT_KIND])
    active = kind != FAULT_NONE and t >= p[P_T_FAULT]
    if active and kind == FAULT_STUCK and s[S_HAVE] == 1.0:
        return s[S_HELD], s
    v = s[S_LAG]
    if active and kind == FAULT_DRIFT:
        v += p[P_DRIFT_RATE] * (t - p[P_T_FAULT])
    if p[P_NOISE_STD] > 0.0:
        v += p[P_NOISE_STD] * float(rng.standard_normal())
    if active and kind == FAULT_SPIKES and float(rng.random()) < p[P_SPIKE_PROB]:
        v += p[P_SPIKE_AMP] if float(rng.random()) < 0.5 else -p[P_SPIKE_AMP]
    reading = _output_stage_ref(v, p, active and kind == FAULT_OPEN_WIRE)
    s[S_HELD] = reading
    s[S_HAVE] = 1.0
    return reading, s


def _status_ref(reading: float, p: NDArray[np.float64]) -> int:
    """Reference of reading_status (same decisions, plain Python)."""
    if math.isnan(reading):
        return STATUS_FAULT_LOW
    r_min, r_max = p[P_RANGE_MIN], p[P_RANGE_MAX]
    if p[P_OUTPUT] == OUT_DIGITAL:
        tol = 1e-9 * (r_max - r_min)
        if reading < r_min - tol:
            return STATUS_UNDER_RANGE
        if reading > r_max + tol:
            return STATUS_OVER_RANGE
        return STATUS_OK
    s_lo, s_hi = p[P_SIG_LO], p[P_SIG_HI]
    sig = s_lo + (reading - r_min) * p[P_K_SIG]
    tol = 1e-9 * (s_hi - s_lo)
    if p[P_ADC_STEPS] > 0.0:
        tol += 0.5 * (p[P_ADC_HI] - p[P_ADC_LO]) / p[P_ADC_STEPS]
    if sig <= p[P_FAULT_LO] + tol:
        return STATUS_FAULT_LOW
    if sig >= p[P_FAULT_HI] - tol:
        return STATUS_FAULT_HIGH
    if sig < s_lo - tol:
        return STATUS_UNDER_RANGE
    if sig > s_hi + tol:
        return STATUS_OVER_RANGE
    return STATUS_OK


# --- compiled fast path ------------------------------------------------------------------------


@numba.njit(cache=True)
def seed_sensors(seed: int) -> None:
    """Seed numba's np.random stream used by sensor_measure (per thread; reproducible runs)."""
    np.random.seed(seed)  # noqa: NPY002 (numba supports the legacy API only)


# Standard normal draws by the ziggurat method (G. Marsaglia and W. W. Tsang, "The Ziggurat
# Method for Generating Random Variables", J. Stat. Softw. 5(8), 2000), 256 layers of equal
# area V under f(x) = exp(-x^2/2), the tail beyond R by Marsaglia's exponential method
# (ibid., section 3). Layer i >= 1 is the box of width ZIG_X[i] between the heights f(ZIG_X[i])
# and f(ZIG_X[i+1]); layer 0 is the box of width V/f(R) below f(R) (which holds the tail's
# area). Two 32-bit draws of numba's stream (MT19937) give the layer (8 bits), the sign (1 bit)
# and the position in the layer (53 bits); numba's own np.random.standard_normal (polar method)
# costs 5x as much, and the sensors draw 25 numbers per 1 ms cycle of the rig.
ZIG_N = 256
ZIG_R = 3.6541528853610088  # x of the base layer's right edge (Marsaglia & Tsang, N = 256)
ZIG_V = 4.92867323399e-3  # area of each layer (ibid.)


def _zig_tables() -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Layer edges x[0..N] (x[0] = V/f(R), x[1] = R, x[N] = 0), f(x) and x[i+1]/x[i]."""
    x = np.empty(ZIG_N + 1)
    x[0] = ZIG_V / math.exp(-0.5 * ZIG_R * ZIG_R)
    x[1] = ZIG_R
    for i in range(1, ZIG_N - 1):
        x[i + 1] = math.sqrt(-2.0 * math.log(math.exp(-0.5 * x[i] * x[i]) + ZIG_V / x[i]))
    x[ZIG_N] = 0.0
    return x, np.exp(-0.5 * x * x), x[1:] / x[:-1]


ZIG_X, ZIG_F, ZIG_K = _zig_tables()


@numba.njit(cache=True)
def normal_nb() -> float:
    """One N(0, 1) draw from numba's np.random stream (ziggurat method, see above)."""
    while True:
        hi = np.random.randint(0, 4294967296)  # noqa: NPY002
        lo = np.random.randint(0, 4294967296)  # noqa: NPY002
        i = lo & 255
        u = (hi * 2097152 + (lo >> 11)) * 1.1102230246251565e-16  # 53 bits, [0, 1)
        z = u * ZIG_X[i]
        if u >= ZIG_K[i]:  # outside the box's inner part: the tail or the wedge
            if i == 0:
                while True:  # the tail x > R
                    a = -math.log(1.0 - np.random.random()) / ZIG_R  # noqa: NPY002
                    b = -math.log(1.0 - np.random.random())  # noqa: NPY002
                    if b + b > a * a:
                        z = ZIG_R + a
                        break
            elif ZIG_F[i] + np.random.random() * (ZIG_F[i + 1] - ZIG_F[i]) >= math.exp(  # noqa: NPY002
                -0.5 * z * z
            ):
                continue
        return -z if (lo >> 8) & 1 else z


@numba.njit(cache=True)
def _stream_normal() -> float:
    return normal_nb()


@numba.njit(cache=True)
def _stream_uniform() -> float:
    return np.random.random()  # noqa: NPY002


class CompiledStream:
    """The compiled kernels' random stream (numba's np.random state of this thread) for
    `measure_ref`: ``standard_normal()`` and ``random()`` draw the numbers sensor_measure would.

    With ``CompiledStream(seed)`` (which calls seed_sensors) the reference path draws the same
    noise and spikes, in the same order, as the compiled path seeded with the same seed.
    """

    def __init__(self, seed: int | None = None) -> None:
        if seed is not None:
            seed_sensors(int(seed))

    def standard_normal(self) -> float:
        """One N(0, 1) draw from the compiled stream."""
        return float(_stream_normal())

    def random(self) -> float:
        """One U[0, 1) draw from the compiled stream."""
        return float(_stream_uniform())


@numba.njit(cache=True)
def _output_stage(v: float, p: NDArray[np.float64], open_wire: bool) -> float:
    if p[P_OUTPUT] == OUT_DIGITAL:
        if open_wire:
            return math.nan
        if p[P_RESOLUTION] > 0.0:
            v = math.floor(v * p[P_INV_RES]) * p[P_RESOLUTION]
        span = p[P_WRAP_SPAN]
        if span > 0.0:
            v = v - span * math.floor((v - p[P_WRAP_LO]) / span)
        return v
    if p[P_RESOLUTION] > 0.0:
        v = math.floor(v * p[P_INV_RES] + 0.5) * p[P_RESOLUTION]
    sig = p[P_SIG_LO] + (v - p[P_RANGE_MIN]) * p[P_K_SIG]
    sig = min(max(sig, p[P_SAT_LO]), p[P_SAT_HI])
    if open_wire:
        sig = p[P_OPEN_SIGNAL]
    if p[P_ADC_STEPS] > 0.0:
        sig = min(max(sig, p[P_ADC_LO]), p[P_ADC_HI])
        code = math.floor((sig - p[P_ADC_LO]) * p[P_K_ADC] + 0.5)
        sig = p[P_ADC_LO] + code * p[P_ADC_LSB]
    return p[P_RANGE_MIN] + (sig - p[P_SIG_LO]) * p[P_K_ENG]


@numba.njit(cache=True)
def sensor_measure(
    true_value: float, t: float, s_state: NDArray[np.float64], p: NDArray[np.float64]
) -> float:
    """Compiled measure_ref: one reading (SI) at time t (s); updates s_state in place.

    s_state float64[S_SIZE] from sensor_state(), p from ``.pack()``. Randomness from numba's
    np.random (seed with seed_sensors). Identical to measure_ref when noise and spikes are off.
    """
    s = s_state
    if s[S_INIT] == 0.0:
        s[S_LAG] = true_value
        s[S_T_LAST] = t
        s[S_T_NEXT] = t
        s[S_INIT] = 1.0
    dt = t - s[S_T_LAST]
    if p[P_TAU] > 0.0:
        if dt > 0.0:
            s[S_LAG] += (1.0 - math.exp(-dt / p[P_TAU])) * (true_value - s[S_LAG])
    else:
        s[S_LAG] = true_value
    s[S_T_LAST] = t
    period = p[P_SAMPLE_PERIOD]
    if period > 0.0:
        if t < s[S_T_NEXT] - 1e-9 * period:
            return s[S_HELD]
        s[S_T_NEXT] += (math.floor((t - s[S_T_NEXT]) * p[P_INV_PERIOD] + 1e-9) + 1.0) * period
    kind = int(p[P_FAULT_KIND])
    active = kind != FAULT_NONE and t >= p[P_T_FAULT]
    if active and kind == FAULT_STUCK and s[S_HAVE] == 1.0:
        return s[S_HELD]
    v = s[S_LAG]
    if active and kind == FAULT_DRIFT:
        v += p[P_DRIFT_RATE] * (t - p[P_T_FAULT])
    if p[P_NOISE_STD] > 0.0:
        v += p[P_NOISE_STD] * normal_nb()
    if active and kind == FAULT_SPIKES and np.random.random() < p[P_SPIKE_PROB]:  # noqa: NPY002
        if np.random.random() < 0.5:  # noqa: NPY002
            v += p[P_SPIKE_AMP]
        else:
            v -= p[P_SPIKE_AMP]
    reading = _output_stage(v, p, active and kind == FAULT_OPEN_WIRE)
    s[S_HELD] = reading
    s[S_HAVE] = 1.0
    return reading


@numba.njit(cache=True)
def reading_status(reading: float, p: NDArray[np.float64]) -> int:
    """Plausibility of one reading: STATUS_OK, _UNDER_RANGE, _OVER_RANGE, _FAULT_LOW, _FAULT_HIGH.

    Analogue: the reading is mapped back to its signal (mA / V); <= fault_lo (3.6 mA) is
    FAULT_LOW, >= fault_hi (21 mA) FAULT_HIGH (NAMUR NE 43), outside 4-20 mA (± half an ADC
    code) UNDER/OVER_RANGE. Digital: NaN (line break) is FAULT_LOW, outside the range UNDER/OVER.
    """
    if reading != reading:
        return STATUS_FAULT_LOW
    r_min = p[P_RANGE_MIN]
    r_max = p[P_RANGE_MAX]
    if p[P_OUTPUT] == OUT_DIGITAL:
        tol = 1e-9 * (r_max - r_min)
        if reading < r_min - tol:
            return STATUS_UNDER_RANGE
        if reading > r_max + tol:
            return STATUS_OVER_RANGE
        return STATUS_OK
    s_lo = p[P_SIG_LO]
    s_hi = p[P_SIG_HI]
    sig = s_lo + (reading - r_min) * p[P_K_SIG]
    tol = 1e-9 * (s_hi - s_lo)
    if p[P_ADC_STEPS] > 0.0:
        tol += 0.5 * (p[P_ADC_HI] - p[P_ADC_LO]) / p[P_ADC_STEPS]
    if sig <= p[P_FAULT_LO] + tol:
        return STATUS_FAULT_LOW
    if sig >= p[P_FAULT_HI] - tol:
        return STATUS_FAULT_HIGH
    if sig < s_lo - tol:
        return STATUS_UNDER_RANGE
    if sig > s_hi + tol:
        return STATUS_OVER_RANGE
    return STATUS_OK


def classify(reading: float, sensor: Sensor) -> SensorStatus:
    """SensorStatus of one reading of ``sensor`` (wraps the compiled reading_status)."""
    return SensorStatus(int(reading_status(float(reading), sensor.pack())))
