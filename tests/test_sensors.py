"""Tests of jumboctl.sensors: reference == compiled, noise statistics, quantization, lag, faults."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jumboctl.errors import ParameterError
from jumboctl.sensors import (
    ZIG_F,
    ZIG_N,
    ZIG_R,
    ZIG_V,
    ZIG_X,
    CompiledStream,
    DrawWireSensor,
    FaultSpec,
    PressureTransducer,
    RotaryEncoder,
    SensorStatus,
    TemperatureSensor,
    celsius_to_kelvin,
    classify,
    kelvin_to_celsius,
    load_sensor,
    measure_ref,
    normal_nb,
    reading_status,
    seed_sensors,
    sensor_measure,
    sensor_state,
)


def _run_ref(sensor, x: np.ndarray, t: np.ndarray, seed: int = 0) -> np.ndarray:
    p = sensor.pack()
    s = sensor_state()
    rng = np.random.default_rng(seed)
    out = np.empty_like(x)
    for k in range(x.size):
        out[k], s = measure_ref(float(x[k]), float(t[k]), s, p, rng)
    return out


@numba.njit  # no cache: numba's cache would not see changes to the inlined sensor_measure
def _run_fast(x: np.ndarray, t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A compiled caller: proves sensor_measure composes inside other @njit code."""
    s = np.zeros(6)
    s[0] = np.nan
    out = np.empty_like(x)
    for k in range(x.size):
        out[k] = sensor_measure(x[k], t[k], s, p)
    return out


def _fast(sensor, x: np.ndarray, t: np.ndarray, seed: int = 0) -> np.ndarray:
    seed_sensors(seed)
    return _run_fast(x, t, sensor.pack())


def _ramp_signal(lo: float, hi: float, n: int = 3000, dt: float = 5e-4):
    t = np.arange(n) * dt
    x = lo + (hi - lo) * (0.5 + 0.6 * np.sin(2.0 * np.pi * 0.7 * t) * np.exp(-0.1 * t))
    return x, t


QUIET = {"noise_std": 0.0}
SENSORS = [
    DrawWireSensor(**QUIET),
    DrawWireSensor(output="0-10V", adc_bits=10, resolution=1e-3, tau=0.02, **QUIET),
    PressureTransducer(**QUIET),
    TemperatureSensor(tau=0.05, sample_rate=200.0, **QUIET),
    RotaryEncoder(counts_per_rev=500, quadrature=2),
    RotaryEncoder(mode="single_turn", range_min=0.0, range_max=2 * math.pi),
    RotaryEncoder(mode="multi_turn", turns=2, range_min=-3.0, range_max=3.0),
]
FAULTS = [
    FaultSpec(),
    FaultSpec(kind="stuck", t_fault=0.4),
    FaultSpec(kind="drift", t_fault=0.3, drift_rate=0.05),
    FaultSpec(kind="open_wire", t_fault=0.6),
]


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: f.kind)
@pytest.mark.parametrize("sensor", SENSORS, ids=lambda s: f"{s.sensor}")
def test_reference_and_compiled_agree_exactly_without_noise(sensor, fault) -> None:
    sensor = sensor.model_copy(update={"fault": fault})
    sensor = type(sensor)(**sensor.model_dump())  # re-validated copy
    x, t = _ramp_signal(sensor.range_min, sensor.range_max)
    ref = _run_ref(sensor, x, t)
    fast = _fast(sensor, x, t)
    np.testing.assert_array_equal(ref, fast)


@settings(max_examples=60, deadline=None)
@given(
    bits=st.integers(0, 16),
    tau=st.floats(0.0, 0.2),
    rate=st.sampled_from([0.0, 50.0, 333.0, 1000.0]),
    output=st.sampled_from(["4-20mA", "0-10V"]),
    lo=st.floats(-100.0, 100.0),
    span=st.floats(0.01, 1e3),
)
def test_reference_and_compiled_agree_for_random_parameters(bits, tau, rate, output, lo, span):
    sensor = PressureTransducer(
        range_min=lo,
        range_max=lo + span,
        adc_bits=bits,
        tau=tau,
        sample_rate=rate,
        output=output,
        noise_std=0.0,
    )
    x, t = _ramp_signal(lo - 0.1 * span, lo + 1.1 * span, n=400, dt=1.3e-3)
    np.testing.assert_array_equal(_run_ref(sensor, x, t), _fast(sensor, x, t))


@pytest.mark.parametrize("path", ["ref", "fast"])
def test_noise_statistics(path: str) -> None:
    """Constant input, ideal ADC: mean within 5σ/√N of the truth, std within 5 %."""
    sigma, x0, n = 2e-3, 0.6, 20_000
    sensor = DrawWireSensor(noise_std=sigma, adc_bits=0, sample_rate=0.0)
    t = np.arange(n) * 1e-3
    x = np.full(n, x0)
    y = _run_ref(sensor, x, t, seed=3) if path == "ref" else _fast(sensor, x, t, seed=3)
    assert abs(y.mean() - x0) < 5.0 * sigma / math.sqrt(n)
    assert y.std() == pytest.approx(sigma, rel=0.05)


def test_ziggurat_layers_have_equal_area_and_close_at_the_mode() -> None:
    """Marsaglia & Tsang's construction: every layer (the base: box + tail) has the area V, and
    the top layer ends at the mode (f = 1)."""
    from scipy.stats import norm

    areas = ZIG_X[1:ZIG_N] * (ZIG_F[2:] - ZIG_F[1:ZIG_N])
    np.testing.assert_allclose(areas, ZIG_V, rtol=1e-8)  # the last one: x[N] = 0 exactly
    tail = math.sqrt(2.0 * math.pi) * norm.sf(ZIG_R)
    assert ZIG_X[0] * ZIG_F[1] == pytest.approx(ZIG_R * ZIG_F[1] + tail, rel=1e-9)
    assert ZIG_F[ZIG_N - 1] + ZIG_V / ZIG_X[ZIG_N - 1] == pytest.approx(1.0, abs=1e-9)


@numba.njit(cache=True)
def _normals(n: int, seed: int) -> np.ndarray:
    np.random.seed(seed)  # noqa: NPY002
    out = np.empty(n)
    for i in range(n):
        out[i] = normal_nb()
    return out


def test_compiled_normal_draws_are_standard_normal() -> None:
    """The sensors' N(0, 1) draws (ziggurat) against scipy's normal distribution: the
    Kolmogorov-Smirnov and a 100-bin chi-square test, the moments, and the tail beyond the
    base layer's edge R, which the tail sampler alone produces."""
    from scipy import stats

    n = 1_000_000
    d = _normals(n, 11)
    assert stats.kstest(d, "norm").pvalue > 1e-3
    counts, _ = np.histogram(stats.norm.cdf(d), bins=100, range=(0.0, 1.0))
    assert stats.chisquare(counts).pvalue > 1e-3
    assert abs(d.mean()) < 5.0 / math.sqrt(n)
    assert d.var() == pytest.approx(1.0, abs=5.0 * math.sqrt(2.0 / n))
    assert stats.kurtosis(d, fisher=False) == pytest.approx(3.0, abs=0.03)
    p_tail = 2.0 * stats.norm.sf(ZIG_R)  # 2.6e-4: 258 expected
    k = int((np.abs(d) > ZIG_R).sum())
    assert abs(k - n * p_tail) < 5.0 * math.sqrt(n * p_tail)
    assert (d > 0).sum() == pytest.approx(n / 2, abs=5.0 * math.sqrt(n) / 2)
    # the reference path's stream draws the same numbers as the compiled path
    s = CompiledStream(11)
    np.testing.assert_array_equal([s.standard_normal() for _ in range(50)], d[:50])


def test_compiled_noise_is_reproducible_by_seed() -> None:
    sensor = PressureTransducer()
    x, t = _ramp_signal(0.0, 40e6, n=500)
    a, b, c = _fast(sensor, x, t, seed=7), _fast(sensor, x, t, seed=7), _fast(sensor, x, t, 8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_adc_quantization_step_is_honoured() -> None:
    """12-bit ADC over 0-24 mA, 4-20 mA for 0-40 MPa: readings sit on a grid of 24/4095 mA."""
    sensor = PressureTransducer(noise_std=0.0, tau=0.0)
    q = sensor.quantum
    assert q == pytest.approx(24.0 / 4095.0 * 40e6 / 16.0)
    x = np.linspace(0.0, 40e6, 20_001)
    t = np.arange(x.size) * 1e-3
    y = _fast(sensor, x, t)
    assert np.max(np.abs(y - x)) <= 0.5 * q * (1 + 1e-9)
    codes = (y - y[0]) / q
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)
    steps = np.diff(np.unique(y))
    np.testing.assert_allclose(steps, q, rtol=1e-6)


def test_resolution_and_encoder_counts() -> None:
    dw = DrawWireSensor(noise_std=0.0, adc_bits=0, resolution=1e-3)
    x = np.linspace(0.0, 1.2, 5001)
    t = np.arange(x.size) * 1e-3
    y = _fast(dw, x, t)
    assert np.max(np.abs(y - x)) <= 0.5e-3 + 1e-12
    enc = RotaryEncoder(counts_per_rev=1024)  # x4: 4096 counts per revolution
    ang = np.linspace(-3.0, 3.0, 7001)
    ya = _fast(enc, ang, np.arange(ang.size) * 1e-3)
    res = 2 * math.pi / 4096
    assert enc.resolution == pytest.approx(res)
    err = ang - ya
    assert np.all(err >= -1e-12)
    assert np.all(err < res)
    np.testing.assert_allclose(ya / res, np.round(ya / res), atol=1e-9)


def test_encoder_single_and_multi_turn_wrap() -> None:
    single = RotaryEncoder(mode="single_turn")  # wraps into [-π, π)
    multi = RotaryEncoder(mode="multi_turn", turns=4)  # wraps into [-4π, 4π)
    ang = np.array([0.5, 1.5 * math.pi, -1.5 * math.pi, 5.0 * math.pi])
    t = np.arange(ang.size) * 1e-3
    ys = _fast(single, ang, t)
    ym = _fast(multi, ang, t)
    res = single.resolution
    wrapped = np.array([0.5, -0.5 * math.pi, 0.5 * math.pi, math.pi - 2 * math.pi])
    np.testing.assert_allclose(ys, wrapped, atol=res)
    np.testing.assert_allclose(ym[:3], ang[:3], atol=res)
    assert ym[3] == pytest.approx(5.0 * math.pi - 8.0 * math.pi, abs=res)


def test_first_order_lag_is_exact() -> None:
    """Step 0.2 -> 0.9 m seen first at the call at t = 0.1 s, through τ = 50 ms.

    The filter holds each call's input over the interval since the previous call, so the step
    counts from the previous call t = 0.099 s: y = 0.9 - 0.7 e^{-(t - 0.099)/τ}.
    """
    tau = 0.05
    sensor = DrawWireSensor(noise_std=0.0, adc_bits=0, tau=tau, sample_rate=0.0)
    t = np.arange(0.0, 0.6, 1e-3)
    x = np.where(t < 0.1 - 1e-12, 0.2, 0.9)
    y = _fast(sensor, x, t)
    k0 = int(np.argmax(t >= 0.1 - 1e-12))
    expected = np.where(t < 0.1 - 1e-12, 0.2, 0.9 - 0.7 * np.exp(-(t - t[k0 - 1]) / tau))
    np.testing.assert_allclose(y, expected, atol=1e-12)


def test_sample_and_hold() -> None:
    """100 Hz sensor called at 1 kHz: the reading changes every 10th call, equal to x there."""
    sensor = DrawWireSensor(noise_std=0.0, adc_bits=0, sample_rate=100.0)
    t = np.arange(1000) * 1e-3
    x = 0.1 + 0.5 * t
    y = _fast(sensor, x, t)
    idx = np.arange(0, 1000, 10)
    np.testing.assert_allclose(y[idx], x[idx], atol=1e-12)
    held = np.repeat(y[idx], 10)
    np.testing.assert_array_equal(y, held)


def test_stuck_holds_the_last_reading_before_t_fault() -> None:
    sensor = DrawWireSensor(noise_std=0.0, fault=FaultSpec(kind="stuck", t_fault=0.5))
    t = np.arange(1000) * 1e-3
    x = 0.1 + 0.8 * t
    y = _fast(sensor, x, t)
    k = int(np.searchsorted(t, 0.5 - 1e-12))  # first sample at/after t_fault
    assert np.all(y[k:] == y[k - 1])
    assert y[k - 1] == pytest.approx(x[k - 1], abs=sensor.quantum)
    assert np.all(np.diff(y[:k]) > 0)


def test_drift_grows_at_its_rate() -> None:
    rate, t_f = 0.02, 0.4
    sensor = DrawWireSensor(
        noise_std=0.0, adc_bits=0, fault=FaultSpec(kind="drift", t_fault=t_f, drift_rate=rate)
    )
    t = np.arange(2000) * 1e-3
    x = np.full(t.size, 0.5)
    y = _fast(sensor, x, t)
    expected = 0.5 + np.where(t >= t_f, rate * (t - t_f), 0.0)
    np.testing.assert_allclose(y, expected, atol=1e-12)


def test_drift_saturates_without_faking_a_fault() -> None:
    """NAMUR NE 43: a drifting transmitter saturates at 20.5 mA (over range), not >= 21 mA."""
    sensor = PressureTransducer(fault=FaultSpec(kind="drift", t_fault=0.0, drift_rate=1e9))
    t = np.arange(200) * 1e-2
    y = _fast(sensor, np.full(t.size, 20e6), t)
    status = [classify(v, sensor) for v in y]
    assert status[-1] == SensorStatus.OVER_RANGE
    assert not any(s.is_fault for s in status)
    assert y[-1] == pytest.approx(40e6 * (20.5 - 4.0) / 16.0, abs=sensor.quantum)


@pytest.mark.parametrize(
    ("sensor", "expected"),
    [
        (DrawWireSensor(), SensorStatus.FAULT_LOW),  # 0 mA, below 3.6 mA
        (PressureTransducer(), SensorStatus.FAULT_LOW),
        (TemperatureSensor(sample_rate=1000.0), SensorStatus.FAULT_LOW),
        (DrawWireSensor(output="0-10V"), SensorStatus.FAULT_HIGH),  # pull-up to 12 V
        (RotaryEncoder(), SensorStatus.FAULT_LOW),  # line break -> NaN
    ],
    ids=["drawwire", "pressure", "temperature", "drawwire-0-10V", "encoder"],
)
def test_open_wire_is_detected(sensor, expected) -> None:
    sensor = type(sensor)(**{**sensor.model_dump(), "fault": {"kind": "open_wire", "t_fault": 0.3}})
    t = np.arange(600) * 1e-3
    mid = 0.5 * (sensor.range_min + sensor.range_max)
    y = _fast(sensor, np.full(t.size, mid), t)
    p = sensor.pack()
    status = np.array([reading_status(v, p) for v in y])
    before = t < 0.3 - 1e-12
    assert np.all(status[before] == SensorStatus.OK)
    assert np.all(status[~before] == expected)
    if sensor.sensor == "draw_wire" and sensor.output == "4-20mA":
        span = sensor.range_max - sensor.range_min
        assert y[-1] == pytest.approx(sensor.range_min - 0.25 * span)  # 0 mA scaled


def test_spikes_frequency_and_amplitude() -> None:
    prob, amp, n = 0.05, 0.2, 40_000
    sensor = DrawWireSensor(
        noise_std=0.0,
        adc_bits=0,
        fault=FaultSpec(kind="spikes", t_fault=1.0, spike_probability=prob, spike_amplitude=amp),
    )
    t = np.arange(n) * 1e-3
    x = np.full(n, 0.6)
    for y in (_fast(sensor, x, t, seed=11), _run_ref(sensor, x, t, seed=11)):
        dev = y - 0.6
        assert np.all(dev[t < 1.0 - 1e-12] == 0.0)
        after = dev[t >= 1.0 - 1e-12]
        hit = np.abs(after) > 1e-9
        m = after.size
        assert abs(hit.mean() - prob) < 5.0 * math.sqrt(prob * (1 - prob) / m)
        np.testing.assert_allclose(np.abs(after[hit]), amp, rtol=1e-9)
        assert abs(np.mean(np.sign(after[hit]))) < 0.1  # both signs


@settings(max_examples=100, deadline=None)
@given(frac=st.floats(0.0, 1.0))
def test_in_range_readings_are_ok(frac: float) -> None:
    for sensor in (PressureTransducer(noise_std=0.0), DrawWireSensor(output="0-10V")):
        x = sensor.range_min + frac * (sensor.range_max - sensor.range_min)
        y = _fast(sensor.model_copy(update={"noise_std": 0.0}), np.array([x]), np.array([0.0]))
        assert classify(y[0], sensor) == SensorStatus.OK


def test_status_bands_of_a_4_20_ma_reading() -> None:
    s = DrawWireSensor(adc_bits=0)  # 0 .. 1.25 m over 4 .. 20 mA: 1 mA = 0.078125 m
    per_ma = 1.25 / 16.0
    assert classify(-0.2 * per_ma, s) == SensorStatus.UNDER_RANGE  # 3.8 mA
    assert classify(1.25 + 0.5 * per_ma, s) == SensorStatus.OVER_RANGE  # 20.5 mA
    assert classify(-0.5 * per_ma, s) == SensorStatus.FAULT_LOW  # 3.5 mA
    assert classify(1.25 + 1.5 * per_ma, s) == SensorStatus.FAULT_HIGH  # 21.5 mA
    assert classify(math.nan, s) == SensorStatus.FAULT_LOW


def test_reading_status_equals_its_reference() -> None:
    # the readable _status_ref was never exercised; hold the compiled check equal to it over
    # every band (fault low .. fault high, NaN) for analogue, voltage, ADC and digital sensors
    from jumboctl.sensors import _status_ref

    sensors = (
        DrawWireSensor(adc_bits=0),
        DrawWireSensor(output="0-10V"),
        PressureTransducer(),
        RotaryEncoder(),
        TemperatureSensor(),
    )
    for sensor in sensors:
        p = sensor.pack()
        lo, hi = sensor.range_min, sensor.range_max
        span = hi - lo
        readings = [*np.linspace(lo - 0.3 * span, hi + 0.3 * span, 2001), lo, hi, math.nan]
        got = [reading_status(float(r), p) for r in readings]
        ref = [_status_ref(float(r), p) for r in readings]
        assert got == ref, type(sensor).__name__
        assert len(set(got)) >= 3, type(sensor).__name__  # the sweep crosses several bands


@pytest.mark.parametrize(
    ("cls", "kwargs", "key"),
    [
        (DrawWireSensor, {"range_max": -1.0}, "range_max"),
        (DrawWireSensor, {"noise_std": -1.0}, "noise_std"),
        (DrawWireSensor, {"adc_bits": 30}, "adc_bits"),
        (DrawWireSensor, {"output": "0-20mA"}, "output"),
        (DrawWireSensor, {"tau": math.inf}, "tau"),
        (DrawWireSensor, {"bogus": 1}, "bogus"),
        (PressureTransducer, {"fault": {"kind": "melted"}}, "fault.kind"),
        (PressureTransducer, {"fault": {"spike_probability": 2.0}}, "fault.spike_probability"),
        (RotaryEncoder, {"counts_per_rev": 0}, "counts_per_rev"),
        (RotaryEncoder, {"mode": "single_turn", "range_min": 0.0, "range_max": 7.0}, "range_max"),
        (RotaryEncoder, {"mode": "multi_turn", "turns": 1, "range_max": 4.0}, "turns"),
    ],
)
def test_bad_parameters_name_key_value_and_range(cls, kwargs, key) -> None:
    with pytest.raises(ParameterError) as exc:
        cls(**kwargs)
    assert exc.value.key == key
    with pytest.raises(ParameterError) as exc2:
        cls.from_dict(kwargs, source="s.toml")
    assert exc2.value.key == key
    assert exc2.value.source == "s.toml"


def test_load_sensor_and_frozen() -> None:
    s = load_sensor({"sensor": "temperature", "range_min": celsius_to_kelvin(-20.0)})
    assert isinstance(s, TemperatureSensor)
    assert kelvin_to_celsius(s.range_min) == pytest.approx(-20.0)
    with pytest.raises(ParameterError) as exc:
        load_sensor({"sensor": "lidar"})
    assert exc.value.key == "sensor"
    with pytest.raises(Exception):  # noqa: B017 (pydantic's frozen-instance error)
        s.tau = 1.0  # type: ignore[misc]
    assert s.pack().dtype == np.float64
