"""Tests of the paper's fuzzy PID (jumboctl.control._fuzzy_pid)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from jumboctl.control import (
    PID,
    FuzzyPID,
    FuzzyPIDParams,
    PIDParams,
    fuzzy_pid_state_size,
    fuzzy_pid_step,
    new_fuzzy_pid_state,
)
from jumboctl.errors import ParameterError
from jumboctl.fuzzy.paper import paper_fuzzy_pid

TS = 1e-3
FIS = paper_fuzzy_pid()


def _params(**kw: object) -> FuzzyPIDParams:
    pid = kw.pop("pid", None) or PIDParams(
        ts=TS, kp=8.0, ki=2.0, kd=0.2, tf=0.01, u_min=-1.0, u_max=1.0
    )
    return FuzzyPIDParams(pid=pid, **kw)


def _signals(seed: int, n: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Setpoint steps and a noisy measurement wandering around them (m); e*Ke*scale spans the
    fuzzy domain and beyond, so saturation is exercised too."""
    rng = np.random.default_rng(seed)
    r = np.repeat(rng.uniform(-0.5, 0.5, 5), n // 5 + 1)[:n] * 600.0 / scale
    y = r + rng.normal(0.0, 200.0 / scale, n) * np.linspace(1.0, 0.05, n)
    return r, y


_modes = st.fixed_dictionaries(
    {
        "ec_mode": st.sampled_from(["derivative", "difference"]),
        "gain_update": st.sampled_from(["additive", "accumulating"]),
        "use_lookup_table": st.booleans(),
        "signal_scale": st.sampled_from([1.0, 1000.0]),
        "kec": st.sampled_from([0.01, 1e-5]),
        "kp_max": st.sampled_from([math.inf, 50.0]),
        "ec_filter_tau": st.sampled_from([0.0, 0.01]),
        "e_deadband": st.sampled_from([0.0, 0.5]),
        "kp_rate_max": st.sampled_from([math.inf, 300.0]),
        "ki_rate_max": st.sampled_from([math.inf, 50.0]),
    }
)


@settings(max_examples=30, deadline=None)
@given(mode=_modes, seed=st.integers(0, 2**31 - 1))
def test_class_equals_kernel_bit_for_bit_with_the_same_backend(mode: dict, seed: int) -> None:
    params = _params(**mode, lut_points=21)
    ctl = FuzzyPID(params, FIS, backend="compiled")
    s = new_fuzzy_pid_state()
    s1 = new_fuzzy_pid_state()
    g = np.zeros(3)
    g1 = np.zeros(3)
    r, y = _signals(seed, 200, params.signal_scale)
    y[77] = math.nan
    for k in range(r.size):
        u_cls = ctl.update(r[k], y[k])
        # both engines given (run-time switch) and the unused one as None (compile-time)
        u_jit = fuzzy_pid_step(s, r[k], y[k], ctl.p, ctl.fis_packed, ctl.lut_packed, g)
        u_one = fuzzy_pid_step(s1, r[k], y[k], *ctl.kernel_args(), g1)
        assert u_cls == u_jit == u_one
        assert (ctl.kp, ctl.ki, ctl.kd) == tuple(g) == tuple(g1)
        assert np.array_equal(ctl.state, s) and np.array_equal(s, s1)


def test_reference_engine_agrees_with_compiled_kernel() -> None:
    params = _params(signal_scale=1000.0)
    ctl = FuzzyPID(params, FIS, backend="reference")
    s = new_fuzzy_pid_state()
    g = np.zeros(3)
    r, y = _signals(5, 60, 1000.0)
    for k in range(r.size):
        u_ref = ctl.update(r[k], y[k])
        u_jit = fuzzy_pid_step(s, r[k], y[k], ctl.p, ctl.fis_packed, ctl.lut_packed, g)
        assert u_ref == pytest.approx(u_jit, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose([ctl.kp, ctl.ki, ctl.kd], g, rtol=1e-12, atol=1e-12)


def test_lookup_table_gains_within_reported_bound_times_scale_factors() -> None:
    base = _params(signal_scale=1000.0)  # clipping to the gain limits is 1-Lipschitz
    exact = FuzzyPID(base, FIS)
    table = FuzzyPID(base.model_copy(update={"use_lookup_table": True, "lut_points": 31}), FIS)
    bound = table.lut_max_error * np.array([base.k1, base.k2, base.k3])
    assert np.all(bound > 0.0)
    r, y = _signals(11, 1500, 1000.0)
    worst = np.zeros(3)
    for k in range(r.size):
        exact.update(r[k], y[k])
        table.update(r[k], y[k])
        assert (exact.e_q, exact.ec_q) == (table.e_q, table.ec_q)  # same fuzzy inputs
        diff = np.abs(np.subtract((exact.kp, exact.ki, exact.kd), (table.kp, table.ki, table.kd)))
        worst = np.maximum(worst, diff)
    assert np.all(worst <= bound * (1.0 + 1e-9) + 1e-12)
    assert np.any(worst > 0.0)  # the table is not the engine


def test_quantization_saturates_to_the_fuzzy_domain() -> None:
    ctl = FuzzyPID(_params(signal_scale=1000.0), FIS)
    ctl.update(0.1, 0.0)  # e = 100 mm -> E = 1.0; first sample: ec = 0
    assert ctl.e_q == pytest.approx(1.0) and ctl.ec_q == 0.0
    ctl.update(0.1, 0.05)  # e = 50 mm: ec = -50 mm / 1 ms -> -500 -> saturated at -3
    assert ctl.e_q == pytest.approx(0.5) and ctl.ec_q == -3.0
    ctl.update(1.0, 0.0)  # e = 1000 mm -> 10 -> saturated at 3
    assert ctl.e_q == 3.0 and ctl.ec_q == 3.0


def test_ec_difference_mode_is_per_sample() -> None:
    a = FuzzyPID(_params(ec_mode="derivative", kec=1e-3), FIS)
    b = FuzzyPID(_params(ec_mode="difference", kec=1e-3), FIS)
    for ctl in (a, b):
        ctl.update(100.0, 0.0)
        ctl.update(100.0, 1.0)  # de = -1 per sample = -1000 per second
    assert a.ec_q == pytest.approx(-1.0)  # 1e-3 * (-1000)
    assert b.ec_q == pytest.approx(-1e-3)  # 1e-3 * (-1)


def test_gains_follow_eqs_4_to_6() -> None:
    params = _params(signal_scale=1000.0)
    ctl = FuzzyPID(params, FIS, backend="reference")
    for r, y in ((0.1, 0.0), (0.1, 0.02), (0.1, 0.05), (-0.2, 0.1)):
        ctl.update(r, y)
        dk = FIS.evaluate([ctl.e_q, ctl.ec_q])[0]
        # Table 2 lowers Kp for large positive e (row PS/PM/PB: NS..NB), hence the floor at 0
        assert ctl.kp == pytest.approx(max(params.pid.kp + params.k1 * dk[0], 0.0), rel=1e-12)
        assert ctl.ki == pytest.approx(max(params.pid.ki + params.k2 * dk[1], 0.0), rel=1e-12)
        assert ctl.kd == pytest.approx(max(params.pid.kd + params.k3 * dk[2], 0.0), rel=1e-12)


def test_gain_limits_clip_the_corrected_gains() -> None:
    params = _params(signal_scale=1000.0, kp_max=20.0)
    ctl = FuzzyPID(params, FIS)
    kps, kis, kds = [], [], []
    r, y = _signals(2, 400, 1000.0)
    for k in range(r.size):
        ctl.update(r[k], y[k])
        kps.append(ctl.kp)
        kis.append(ctl.ki)
        kds.append(ctl.kd)
    assert max(kps) == 20.0  # K1 = 60 would push Kp to ~190 at the corners
    assert min(kps) == 0.0  # and below zero where Table 2 says NB/NM: the >= 0 floor
    assert min(kis) >= 0.0 and min(kds) >= 0.0
    assert sum(0.0 < k < 20.0 for k in kps) > 0  # the correction acts between the limits


def test_zero_scale_factors_reduce_to_the_plain_pid() -> None:
    params = _params(k1=0.0, k2=0.0, k3=0.0, signal_scale=1000.0)
    fz = FuzzyPID(params, FIS)
    pid = PID(params.pid)
    r, y = _signals(3, 300, 1000.0)
    for k in range(r.size):
        assert fz.update(r[k], y[k]) == pid.update(r[k], y[k])


def test_fuzzy_error_sign_mirrors_the_fuzzy_inputs_only() -> None:
    a = FuzzyPID(_params(signal_scale=1000.0), FIS)
    b = FuzzyPID(_params(signal_scale=1000.0, fuzzy_error="y-r"), FIS)
    for r, y in ((0.1, 0.0), (0.1, 0.03), (0.1, 0.07), (0.15, 0.0), (0.15, 0.0)):
        a.update(r, y)
        b.update(r, y)
        assert (b.e_q, b.ec_q) == (-a.e_q, -a.ec_q)
    # at a constant e = r - y > 0 (EC = 0) Table 2 lowers Kp; read as y - r it raises it
    assert a.dk[0] < 0.0 < b.dk[0]
    assert b.kp > a.kp


def test_accumulating_update_integrates_the_correction() -> None:
    add = FuzzyPID(_params(gain_update="additive"), FIS)
    acc = FuzzyPID(_params(gain_update="accumulating"), FIS)
    for ctl in (add, acc):
        for _ in range(50):
            ctl.update(-150.0, 0.0)  # constant e: E = -1.5, EC = 0 (Table 2: dKp = PS)
    u_p = add.dk[0]
    assert u_p > 0.0
    assert add.kp == pytest.approx(8.0 + 60.0 * u_p)
    assert acc.kp == pytest.approx(8.0 + 50 * 60.0 * u_p)  # K <- K + K1*u_p every sample


def test_non_finite_measurement_gives_neutral_output_and_holds_gains() -> None:
    ctl = FuzzyPID(_params(signal_scale=1000.0), FIS)
    ctl.update(0.1, 0.0)
    gains = (ctl.kp, ctl.ki, ctl.kd)
    assert ctl.update(0.1, math.nan) == 0.0
    assert ctl.fault and (ctl.kp, ctl.ki, ctl.kd) == gains
    assert ctl.update(0.1, 0.0) == 0.0  # latched
    ctl.reset()
    assert not ctl.fault and np.all(ctl.state == 0.0)
    ctl.update(-0.1, 0.0)
    assert ctl.update(-0.1, 0.0) < 0.0


def test_bumpless_transfer_in_the_fuzzy_pid() -> None:
    ctl = FuzzyPID(_params(signal_scale=1000.0), FIS)
    y, us = 0.0, []
    for k in range(600):
        if k == 200:
            ctl.set_manual(0.25)
        if k == 400:
            ctl.set_auto()
        us.append(ctl.update(0.05, y))
        y += TS * (0.3 * us[-1] - 0.5 * y)
    assert us[399] == 0.25
    assert abs(us[400] - us[399]) < 1e-12


def test_kernel_regulates_a_plant_inside_njit_code() -> None:
    pid = PIDParams(ts=TS, kp=80.0, ki=50.0, kd=0.2, tf=0.01, u_min=-1.0, u_max=1.0)
    ctl = FuzzyPID(_params(pid=pid, signal_scale=1000.0), FIS)

    @njit
    def run(p, fp, lp, n):  # type: ignore[no-untyped-def]
        s = np.zeros(fuzzy_pid_state_size)
        g = np.zeros(3)
        y = 0.0
        a = math.exp(-TS / 0.2)
        for _ in range(n):
            u = fuzzy_pid_step(s, 0.05, y, p, fp, lp, g)
            y = a * y + (1.0 - a) * 0.2 * u  # tau = 0.2 s, gain 0.2 m per unit command
        return y, g[0]

    y_end, kp_end = run(*ctl.kernel_args(), 15000)
    assert abs(y_end - 0.05) < 1e-4  # integral action removes the steady-state error
    assert kp_end > 0.0


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"pid": {"ts": 0.0}}, "pid.ts"),
        ({"pid": {"ts": TS}, "ke": 0.0}, "ke"),
        ({"pid": {"ts": TS}, "kp_min": 5.0, "kp_max": 1.0}, "kp_max"),
        ({"pid": {"ts": TS}, "ki_min": -1.0}, "ki_min"),
        ({"pid": {"ts": TS}, "gain_update": "integrating"}, "gain_update"),
        ({"pid": {"ts": TS}, "lut_points": 1}, "lut_points"),
        ({"pid": {"ts": TS}, "Ke": 0.01}, "Ke"),
    ],
)
def test_bad_parameters_name_the_key(data: dict, key: str) -> None:
    with pytest.raises(ParameterError) as info:
        FuzzyPIDParams.from_mapping(data)
    assert info.value.key == key


def test_defaults_are_the_papers_factors() -> None:
    p = FuzzyPIDParams.from_mapping({"pid": {"ts": TS}})
    assert (p.ke, p.kec, p.k1, p.k2, p.k3) == (0.01, 0.01, 60.0, 0.5, 0.5)
    assert p.gain_update == "additive"


# ------------------------------------------------------------------ noise treatment


def test_noise_treatment_off_is_exactly_the_papers_law() -> None:
    # off (the defaults): the packed switches skip every treatment branch, and the gains and
    # outputs are bit for bit those of eqs. (4)-(12) computed here without the class
    params = _params(signal_scale=1000.0)
    p = params.pack(FIS)
    from jumboctl.control._fuzzy_pid import FP_E_DB, FP_EC_ALPHA, FP_KD_STEP, FP_KP_STEP

    assert p[FP_EC_ALPHA] == 1.0 and p[FP_E_DB] == 0.0
    assert np.all(np.isinf(p[FP_KP_STEP : FP_KD_STEP + 1]))
    ctl = FuzzyPID(params, FIS, backend="compiled")
    r, y = _signals(3, 300, 1000.0)
    e_prev = None
    for k in range(r.size):
        ctl.update(r[k], y[k])
        e_s = 1000.0 * (r[k] - y[k])
        ec = 0.0 if e_prev is None else (e_s - e_prev) / TS
        e_prev = e_s
        x = [min(max(0.01 * e_s, -3.0), 3.0), min(max(0.01 * ec, -3.0), 3.0)]
        assert (ctl.e_q, ctl.ec_q) == (x[0], x[1])
        dk = ctl.dk
        assert ctl.kp == max(8.0 + 60.0 * dk[0], 0.0)


def test_ec_filter_is_the_first_order_lag() -> None:
    # a constant-slope error: ec is constant after the first sample, and the filtered ec
    # approaches it as 1 - (1 - a)^k with a = 1 - exp(-Ts / tau)
    tau = 0.01
    ctl = FuzzyPID(_params(signal_scale=1.0, kec=1e-4, ec_filter_tau=tau), FIS)
    a = 1.0 - math.exp(-TS / tau)
    slope = 5.0  # m/s of error -> ec = 5 signal units / s, EC = 5e-4 (inside the domain)
    ctl.update(0.0, 0.0)
    for k in range(1, 200):
        ctl.update(slope * k * TS, 0.0)
        expected = 1e-4 * slope * (1.0 - (1.0 - a) ** k)
        assert ctl.ec_q == pytest.approx(expected, rel=1e-9)


def test_deadband_zeroes_small_errors_only() -> None:
    ctl = FuzzyPID(_params(signal_scale=1000.0, e_deadband=0.5), FIS)
    ctl.update(0.0, 0.04)  # E = 0.01 * 1000 * -0.04 = -0.4: inside the band
    assert ctl.e_q == 0.0
    ctl.update(0.0, 0.06)  # E = -0.6: outside, passed unchanged
    assert ctl.e_q == pytest.approx(-0.6)
    with pytest.raises(ParameterError) as ei:  # the band must leave part of the domain
        _params(e_deadband=3.0).pack(FIS)
    assert ei.value.key == "e_deadband"


@pytest.mark.parametrize("rate", [50.0, 300.0])
def test_gain_rate_limit_bounds_every_step(rate: float) -> None:
    free = FuzzyPID(_params(signal_scale=1000.0), FIS)
    lim = FuzzyPID(_params(signal_scale=1000.0, kp_rate_max=rate), FIS)
    r, y = _signals(11, 400, 1000.0)
    kp_free, kp_lim = [], []
    prev = lim.params.pid.kp  # the rate-limited Kp starts from Kp0
    for k in range(r.size):
        free.update(r[k], y[k])
        lim.update(r[k], y[k])
        assert abs(lim.kp - prev) <= rate * TS * (1 + 1e-12)
        prev = lim.kp
        kp_free.append(free.kp)
        kp_lim.append(lim.kp)
    jumps = np.abs(np.diff(kp_free))
    assert jumps.max() > rate * TS  # the limit was binding at least once ...
    assert np.sum(np.abs(np.diff(kp_lim))) < np.sum(jumps)  # ... and removed variation


def test_recommended_treatment_quiets_the_gains_on_jumbo_lift() -> None:
    # the measurement: on jumbo_lift (0.02 mm noise) the untreated fuzzy correction
    # moves Kp by a median 8.9 per sample. The recommended treatment must cut the total
    # variation of Kp by > 20x and of the valve command by > 5x, cost < 5 % rise time, and not
    # raise the overshoot (one fixed seed: deterministic)
    from jumboctl.control._fuzzy_pid import RECOMMENDED_NOISE_TREATMENT
    from jumboctl.sim import compute_metrics, load_scenario, simulate

    base = load_scenario("jumbo_lift")
    table = dict(base.controller.fuzzy)
    off = {**table, "ec_filter_tau": 0.0, "e_deadband": 0.0, "kp_rate_max": math.inf}
    raw_sc = base.with_updates({"controller.fuzzy": off})
    treated_sc = base.with_updates({"controller.fuzzy": {**off, **RECOMMENDED_NOISE_TREATMENT}})
    raw, treated = simulate(raw_sc, "fuzzy"), simulate(treated_sc, "fuzzy")
    assert np.median(np.abs(np.diff(raw.kp))) > 1.0  # the chatter the issue reports is there

    def tv(z: np.ndarray) -> float:
        return float(np.sum(np.abs(np.diff(z))))

    assert tv(treated.kp) < tv(raw.kp) / 20.0
    assert tv(treated.u) < tv(raw.u) / 5.0
    m_raw, m_tr = compute_metrics(raw, raw_sc), compute_metrics(treated, treated_sc)
    assert m_tr["rise_time"] < 1.05 * m_raw["rise_time"]
    assert m_tr["overshoot_pct"] <= m_raw["overshoot_pct"]
    # and the shipped scenario uses exactly the recommended values
    for k, v in RECOMMENDED_NOISE_TREATMENT.items():
        assert float(base.controller.fuzzy.get(k, 0.0)) == v


def test_kp_floor_may_be_removed_but_ki_kd_floors_stay_non_negative() -> None:
    # kp_min = -inf: eqs. 4-6 without a Kp floor (reproduce re-runs the paper scenarios so);
    # a negative Kp then reaches the PID law, where the floor 0 would have clipped it
    base = {"pid": {"ts": TS, "kp": 1.0}, "signal_scale": 82.0}
    p = FuzzyPIDParams.from_mapping({**base, "kp_min": -math.inf})
    assert p.kp_min == -math.inf
    ctl = FuzzyPID(p)
    ctl.update(1.0, 0.0)  # E = 0.82, EC = 0 (first sample): Table 2 lowers Kp by ~0.7 K1
    assert ctl.kp < 0.0
    floored = FuzzyPID(FuzzyPIDParams.from_mapping(base))
    floored.update(1.0, 0.0)
    assert floored.kp == 0.0
    for key in ("ki_min", "kd_min"):
        with pytest.raises(ParameterError) as info:
            FuzzyPIDParams.from_mapping({"pid": {"ts": TS}, key: -1.0})
        assert info.value.key == key
