"""Two paths, one truth: the compiled closed loop equals the reference loop; physics checks."""

from __future__ import annotations

import numpy as np
import pytest

from jumboctl.sim import load_scenario, simulate
from jumboctl.sim._reference import run_reference
from jumboctl.sim._run import build_run, run_compiled


@pytest.mark.parametrize("controller", ["fuzzy", "pid"])
@pytest.mark.parametrize("name", ["paper", "jumbo_lift"])
def test_reference_equals_compiled(name: str, controller: str) -> None:
    # short runs: the reference steps the Python models (slow); noise off so both see the same
    sc = load_scenario(name)
    sc = sc.with_updates(
        {
            "duration": 0.4,
            "setpoint.t0": 0.0,
            "disturbance.t0": 0.2,
            "sensors.position": {"noise_std": 0.0},
            "sensors.pressure": {"noise_std": 0.0},
        }
    )
    setup = build_run(sc, controller)
    a = run_compiled(setup)
    b = run_reference(setup)
    for col in ("x", "v", "y", "u", "p_a", "p_b", "kp", "ki", "kd"):
        np.testing.assert_allclose(a.column(col), b.column(col), rtol=1e-9, atol=1e-12, err_msg=col)
    assert np.all(a.status == 0)


@pytest.mark.parametrize("controller", ["fuzzy", "pid"])
def test_reference_equals_compiled_over_the_full_noisy_default_scenario(controller: str) -> None:
    # jumbo_lift as shipped: 10 s, 0.02 mm draw-wire noise and pressure noise on. Both loops
    # draw from the same seeded stream (sensors.CompiledStream), so every sample must agree;
    # before, their streams differed and so did the metrics (settling 3.73 s against 4.09 s).
    from jumboctl.sim import compute_metrics

    sc = load_scenario("jumbo_lift")
    setup = build_run(sc, controller)
    a = run_compiled(setup)
    b = run_reference(setup)
    noise = a.y - a.x
    assert 0.5 * 2e-5 < float(np.std(noise[a.t > 1.0])) < 2.0 * 2e-5  # the noise is really on
    assert len(a) == sc.n_steps == 10_000
    for col in ("x", "v", "y", "u", "p_a", "p_b", "kp", "ki", "kd"):
        np.testing.assert_allclose(a.column(col), b.column(col), rtol=1e-9, atol=1e-12, err_msg=col)
    ma, mb = compute_metrics(a, sc), compute_metrics(b, sc)
    assert ma == pytest.approx(mb, rel=1e-9, nan_ok=True)


def test_pid_gains_constant_and_fuzzy_gains_vary() -> None:
    sc = load_scenario("paper").with_updates({"duration": 2.0, "disturbance.t0": 1.5})
    pid = simulate(sc, "pid")
    fz = simulate(sc, "fuzzy")
    kp0 = sc.controller.pid["kp"]
    assert np.all(pid.kp == kp0)
    assert np.ptp(fz.kp) > 1.0  # the fuzzy correction acts
    assert np.all(fz.kp >= 0.0)  # gain limit kp_min = 0


def test_holding_position_without_command() -> None:
    # r = x0, no disturbance. Paper joint (zero lap, no static load): the balanced initial
    # state only drifts by the internal leakage, which the loop corrects. jumbo_lift (gravity
    # 160 kN, leakage, 5 % spool overlap): it may creep, but only until the error opens the
    # valve past its overlap: |e| <= overlap / (Ka Kp Kf).
    upd = {"duration": 2.0, "setpoint.kind": "constant", "disturbance.kind": "none"}
    # the paper joint (issue 25: a 57 t boom joint, omega_h 12 rad/s) corrects it within 4 s
    paper = load_scenario("paper").with_updates({**upd, "duration": 4.0})
    res = simulate(paper, "pid")
    dev = np.abs(res.x - paper.plant.x0)
    assert np.max(dev) < 0.05 * paper.x_ref  # small drift ...
    assert dev[-1] < 0.5 * np.max(dev)  # ... that the loop is removing
    lift = load_scenario("jumbo_lift").with_updates({**upd, "sensors.position": {"noise_std": 0.0}})
    setup = build_run(lift, "pid")
    res = run_compiled(setup)
    j = setup.joint
    bound = j.valve.overlap_pa / (j.amplifier.gain * setup.pid.kp * setup.kf)
    assert np.max(np.abs(res.x - lift.plant.x0)) < 1.2 * bound


def test_diverging_plant_is_flagged() -> None:
    # the plant state turns non-finite at sample k0 (an infinite rod force there; the earlier
    # version used kp = 1e9, which stays finite on this plant, so the flag was never reached):
    # row k0 carries status 1, later rows are NaN with their times, earlier rows are untouched
    sc = load_scenario("paper").with_updates({"duration": 1.0, "disturbance.kind": "none"})
    setup = build_run(sc, "pid")
    clean = run_compiled(setup)
    k0 = 400
    setup.f[k0] = np.inf
    res = run_compiled(setup)
    assert np.flatnonzero(res.status == 1).tolist() == [k0]
    assert np.all(np.isnan(res.x[k0 + 1 :])) and np.all(np.isnan(res.u[k0 + 1 :]))
    np.testing.assert_array_equal(res.t, clean.t)
    np.testing.assert_array_equal(res.x[: k0 + 1], clean.x[: k0 + 1])
    assert np.all(clean.status == 0)


def test_plant_substeps_converged_for_the_paper_metrics() -> None:
    # halving the plant step (n_sub 2 -> 8) changes no metric by more than 2 %
    from jumboctl.sim import compute_metrics

    base = load_scenario("paper")
    fine = base.with_updates({"plant.n_sub": 4 * base.plant.n_sub})
    for c in ("fuzzy", "pid"):
        a = compute_metrics(simulate(base, c), base)
        b = compute_metrics(simulate(fine, c), fine)
        for key in ("rise_time", "settling_time", "disturbance_peak", "disturbance_settling_time"):
            assert a[key] == pytest.approx(b[key], rel=0.02), (c, key)


@pytest.mark.parametrize("noisy", [False, True])
def test_skipping_pressure_sensors_changes_nothing_else(noisy: bool) -> None:
    # metrics-only batch runs skip the pressure transducers; every other column must be the
    # same. With pressure noise the transducers draw from the random stream the position
    # sensor shares, so they must not be skipped (the position noise would shift).
    upd = {"duration": 1.0, "disturbance.t0": 0.5}
    if noisy:
        upd |= {"sensors.position": {"noise_std": 1e-4}, "sensors.pressure": {"noise_std": 1e4}}
    sc = load_scenario("paper").with_updates(upd)
    for controller in ("fuzzy", "pid"):
        setup = build_run(sc, controller)
        full = run_compiled(setup)
        lean = run_compiled(setup, pressures=False)
        for col in ("t", "r", "y", "x", "v", "u", "f", "kp", "ki", "kd", "status"):
            np.testing.assert_array_equal(lean.column(col), full.column(col), err_msg=col)
        for col in ("p_a", "p_b"):
            if noisy:
                np.testing.assert_array_equal(lean.column(col), full.column(col), err_msg=col)
            else:
                assert np.all(np.isnan(lean.column(col)))
                assert np.all(np.isfinite(full.column(col)))


def test_kernels_inlined_with_their_callees() -> None:
    # the loop compiles fuzzy_pid_step's (and sensor_measure's) own code inline with their
    # callees rebound to inlined forms; if one is renamed, the loop stays correct but slower:
    # flag it here
    from numba import types

    from jumboctl.sim import _loop

    g = _loop._fuzzy_pid_step_inl.py_func.__globals__
    assert g["pid_step"] is _loop._pid_step_inl
    assert g["_sat"] is _loop._sat_inl
    assert g["_infer"] is _loop._infer_inl
    out_stage = _loop._sensor_measure_inl.py_func.__globals__["_output_stage"]
    assert out_stage.targetoptions.get("inline") == "always"
    args = (None, types.none, object(), None, None)  # no FIS, a table: the table-only engine
    own = _loop._fuzzy_pid._infer_overload(*args)
    impl = _loop._infer_inl_overload(*args)
    assert impl.__code__ is own.__code__
    assert impl.__globals__["lut_eval"] is _loop._lut_eval_inl


def test_paper_scenario_runs_the_untreated_law() -> None:
    # the paper's ideal sensor needs no noise treatment: its scenario leaves every treatment
    # off, so the packed switches skip those branches and its results are the paper's law
    from jumboctl.control._fuzzy_pid import FP_E_DB, FP_EC_ALPHA, FP_KD_STEP, FP_KP_STEP
    from jumboctl.sim._run import _fuzzy_objects

    setup = build_run(load_scenario("paper"), "fuzzy")
    p = _fuzzy_objects(setup)[0]
    assert p[FP_EC_ALPHA] == 1.0 and p[FP_E_DB] == 0.0
    assert np.all(np.isinf(p[FP_KP_STEP : FP_KD_STEP + 1]))
    lift = _fuzzy_objects(build_run(load_scenario("jumbo_lift"), "fuzzy"))[0]
    assert lift[FP_EC_ALPHA] < 1.0 and np.isfinite(lift[FP_KP_STEP])  # the noisy one treats
