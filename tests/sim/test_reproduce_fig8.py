"""Figure 8 reproduced (issue 15): bands, mechanism, sensitivity, exit rule, correction text."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jumboctl.sim import load_scenario
from jumboctl.sim.reproduce import (
    ReproduceOutcome,
    alternate_inference,
    apply_fitted,
    assumption_sensitivity,
    fitted_names,
    fitted_values,
    mechanism,
    render_report,
    run_scenario,
    sensitivity,
    substep_convergence,
    uses_table,
)

# the linear paper scenario, whose [calibration] reached every band with >= 18 of 20 single
# +-5 % changes keeping every band (issue 25 item 2); the nonlinear `paper` reaches every band
# too (issue 25 item 3, NONLINEAR); a scenario that misses one is reported band by band
# (test_partial_scenario_reports_which_bands_hold)
CALIBRATED = ("paper_linear",)
ROBUST_KEPT = 20  # single +-5 % changes that keep every band (issue 25 asks >= 18; README)
NONLINEAR = ("paper",)


@pytest.fixture(scope="module")
def outcomes():
    return {n: run_scenario(n) for n in ("paper", "paper_linear")}


def _check_bands_are_issue_15s(o) -> None:  # type: ignore[no-untyped-def]
    # the bands are the paper's figures with issue 15's tolerances, not looser ones
    bands = {(c.controller, c.metric): (c.target, c.tol) for c in o.scenario.checks}
    assert bands[("pid", "rise_time")] == (1.0, pytest.approx(0.15))
    assert bands[("fuzzy", "rise_time")] == (0.3, pytest.approx(0.045))
    assert bands[("fuzzy", "disturbance_peak")] == (1.13, pytest.approx(1.13 * 0.015))
    assert bands[("pid", "disturbance_peak")] == (1.15, pytest.approx(1.15 * 0.015))
    assert bands[("pid", "disturbance_settling_time")] == (3.8, pytest.approx(0.57))
    assert {o.metric for o in o.scenario.orderings} >= {"overshoot_pct"}
    # e = r - y for both fuzzy inputs, one plant, one set of base gains (one scenario)
    assert o.scenario.controller.fuzzy_error == "r-y"


@pytest.mark.parametrize("name", ["paper", "paper_linear"])
def test_paper_scenarios_carry_the_issue_15_bands(outcomes, name: str) -> None:
    _check_bands_are_issue_15s(outcomes[name])


@pytest.mark.parametrize("name", CALIBRATED + NONLINEAR)
def test_every_band_holds_on_the_calibrated_scenario(outcomes, name: str) -> None:
    o = outcomes[name]
    _check_bands_are_issue_15s(o)
    # issue 25: the paper's Mamdani system evaluated exactly, not the lookup table
    assert not uses_table(o.scenario)
    assert o.scenario.controller.fuzzy["use_lookup_table"] is False
    failed = [c["text"] for c in o.checks if not c["passed"]]
    assert not failed, failed
    assert o.passed and ReproduceOutcome({name: o}).passed  # `jumboctl reproduce` exits 0


@pytest.mark.parametrize("name", CALIBRATED)
def test_calibrated_plant_is_a_well_damped_boom_joint_that_does_not_ring(outcomes, name) -> None:
    # issue 25: zeta_h >= 0.15, omega_h in the documented boom range (10-40 rad/s), and no
    # sustained ringing: peak-to-peak after 1.5 s below 0.5 % of the step, step and impact
    o = outcomes[name]
    lin = o.scenario.plant.linear
    assert lin["zeta_h"] >= 0.15
    assert 10.0 <= lin["omega_h"] <= 40.0
    for c, m in o.metrics.items():
        assert m["ripple_step_pp"] < 0.005, (c, m["ripple_step_pp"])
        assert m["ripple_impact_pp"] < 0.005, (c, m["ripple_impact_pp"])
    # the measure does see ringing: the same loop on a lightly damped plant rings
    light = o.scenario.with_updates({"plant.linear.zeta_h": 0.03})
    ringing = run_scenario(light)
    assert max(m["ripple_step_pp"] for m in ringing.metrics.values()) > 0.005


@pytest.mark.parametrize("name", CALIBRATED)
def test_single_five_percent_changes_as_recorded(outcomes, name: str) -> None:
    # issue 25 asks that >= 18 of the 20 single +-5 % changes of a fitted value keep every
    # band; the calibration reached ROBUST_KEPT (README, Known limits). This holds the recorded
    # count to the runs (exact inference, the same runs as the report's sensitivity table), so
    # a recalibration that changes it must record it, and it must not fall below ROBUST_KEPT
    import re

    o = outcomes[name]
    rows = sensitivity(o)
    assert len(rows) == 20
    kept = [r for r in rows if "error" not in r and not r["failed"]]
    m = re.match(r"(\d+) of (\d+) single", o.scenario.calibration["robustness"])
    assert m is not None and int(m.group(2)) == 20
    assert len(kept) == int(m.group(1))
    assert len(kept) >= ROBUST_KEPT
    broken = {f"{r['parameter']} {'+' if r['change'] > 0 else '-'}" for r in rows if r not in kept}
    recorded = {b.split(":")[0] for b in o.scenario.calibration["robustness_broken"]}
    assert broken == recorded


@pytest.mark.parametrize("name", CALIBRATED)
def test_recoveries_leave_their_band_steeply(outcomes, name: str) -> None:
    # issue 25: the earlier fit's tails crossed the 2 % band at 0.4 %/s (the slow mode of the
    # leakage pole a = 0.19 1/s), so 0.1 % of the step in the tail moved a recovery by 0.25 s;
    # the calibration asks for >= 1.5 %/s (soft) and reaches 0.905 and 1.05 %/s (fuzzy PID, PID;
    # the robust polish trades the fuzzy PID's slope for the gap between the two recoveries);
    # the report states the slope and the tail rate
    o = outcomes[name]
    for c, m in o.metrics.items():
        assert m["disturbance_exit_slope"] >= 0.009, (c, m["disturbance_exit_slope"])
    text = render_report(ReproduceOutcome({name: o}))
    assert "Recovery tails: slope where the output last leaves the 2 % band" in text
    # the measure sees a slow tail: the same loop with a 3 x slower leakage pole and PI zero
    slow = run_scenario(
        o.scenario.with_updates(
            {
                "plant.linear.leak_pole": o.scenario.plant.linear["leak_pole"] / 3.0,
                "controller.pid.ki": o.scenario.controller.pid["ki"] / 3.0,
                "plant.linear.compliance": o.scenario.plant.linear["compliance"] / 3.0,
            }
        )
    )
    # the PID's recovery is read off that slow tail (0.37 %/s); the fuzzy PID's slowed tail
    # stays just inside the 2 % band, so its recovery is read off the fast part (1.55 s, steep)
    pid = slow.metrics["pid"]
    assert pid["disturbance_exit_slope"] < 0.006
    assert pid["disturbance_settling_time"] > 2.5


@pytest.mark.parametrize("name", CALIBRATED)
def test_exact_and_table_inference_compared(outcomes, name: str) -> None:
    # the lookup table is an option; reproduce reports its effect on every figure beside the
    # exact run. The table's gains differ from the exact ones by at most K x its error bound,
    # so the metrics differ, but by less than the bands are wide
    o = outcomes[name]
    alt = alternate_inference(o)
    assert alt is not None and alt["inference"].startswith("table")
    exact_m, table_m = o.metrics["fuzzy"], alt["metrics"]
    diffs = {m: abs(table_m[m] - exact_m[m]) for m in ("rise_time", "disturbance_settling_time")}
    assert any(d > 0.0 for d in diffs.values())  # a different inference, really run
    tol = {c.metric: c.tol for c in o.scenario.checks if c.controller == "fuzzy"}
    for m, d in diffs.items():
        assert d < tol[m], (m, d)
    # the error bound stated for Kp is K1 x the table's Kp error (not the largest of any output)
    assert alt["lut_error"][0] < max(alt["lut_error"])
    o.alternate = alt
    text = render_report(ReproduceOutcome({name: o}))
    assert "fuzzy PID, table 61×61" in text
    assert f"K1 × {alt['lut_error'][0]:.3g} = {60.0 * alt['lut_error'][0]:.3g} on Kp" in text


@pytest.mark.parametrize("name", CALIBRATED)
def test_named_assumptions_are_rerun_and_reported(outcomes, name: str) -> None:
    # every assumption the result depends on is a named scenario value, re-run by reproduce
    o = outcomes[name]
    fz = o.scenario.controller.fuzzy
    for key in ("kp_min", "ki_min", "kd_min", "signal_scale", "use_lookup_table"):
        assert key in fz, key
    named = set(o.scenario.assumption_values)
    assert {"controller.fuzzy.kp_min", "controller.pid.u_max", "metrics.disturbance_band"} <= named
    assert "controller.fuzzy.signal_scale*" in named
    rows = assumption_sensitivity(o)
    assert len(rows) == sum(len(v) for v in o.scenario.assumption_values.values())
    limit = [r for r in rows if r["key"] == "controller.pid.u_max"]
    # a limit below the fuzzy PID's largest |u| changes its run; the PID is not limited by one
    # above its own largest |u|
    u_fz = float(np.nanmax(np.abs(o.results["fuzzy"].u)))
    for r in limit:
        moved = r["metrics"]["fuzzy"]["rise_time"] != o.metrics["fuzzy"]["rise_time"]
        assert moved == (r["value"] < u_fz), r
    scale = [r for r in rows if r["key"] == "controller.fuzzy.signal_scale"]
    base = float(fz["signal_scale"])
    assert sorted(r["value"] / base for r in scale) == pytest.approx([0.8, 1.25])
    o.assumptions = rows
    text = render_report(ReproduceOutcome({name: o}))
    assert f"Named assumptions (`{name}`)" in text


def test_nonlinear_paper_metrics_are_converged_in_the_substeps(outcomes) -> None:
    # issue 25: doubling the plant substeps changes no metric of `paper` by more than 1 %
    s = substep_convergence(outcomes["paper"])
    assert s is not None and s["n_sub_doubled"] == 2 * s["n_sub"]
    assert s["max_relative_change"] <= 0.01, s["largest_change"]
    assert s["held"] == sum(bool(c["passed"]) for c in outcomes["paper"].checks)
    assert substep_convergence(outcomes["paper_linear"]) is None  # exact discretisation


def test_partial_scenario_reports_which_bands_hold(outcomes) -> None:
    # a paper scenario that misses bands is reported band by band, and the exit rule says so:
    # `paper` with half its base gains (the PID slows down, the impact peaks rise)
    name = "paper"
    sc = outcomes[name].scenario
    pid = sc.controller.pid
    o = run_scenario(
        sc.with_updates({f"controller.pid.{k}": 0.5 * float(pid[k]) for k in ("kp", "ki", "kd")})
    )
    failed = [c for c in o.checks if not c["passed"]]
    assert failed
    assert not o.passed
    assert o.bands_held == f"{len(o.checks) - len(failed)} of {len(o.checks)} checks hold"
    both = {name: o, "paper_linear": outcomes["paper_linear"]}
    text = render_report(ReproduceOutcome(both))
    summary = text.split("## Which bands hold, per scenario")[1].split("**Correction")[0]
    rows = [line for line in summary.splitlines() if line.startswith("| ") and "±" in line]
    col = 1 + list(both).index(name)
    cells = [line.split(" | ")[col] for line in rows]
    bands = [c for c in o.checks if c["kind"] == "band"]
    assert len(cells) == len(bands)
    for cell, c in zip(cells, bands, strict=True):
        assert ("**FAIL**" in cell) == (not c["passed"]), (cell, c["text"])
    # one passing paper scenario is enough for the exit status
    assert ReproduceOutcome(both).passed and not ReproduceOutcome({name: o}).passed


@pytest.mark.parametrize("name", CALIBRATED)
def test_kp_is_raised_during_the_rise(outcomes, name: str) -> None:
    # the mechanism, on the recorded signals of the calibrated run
    o = outcomes[name]
    res = o.results["fuzzy"]
    kp0 = float(o.scenario.controller.pid["kp"])
    xn = res.normalised("x")
    lo, hi = o.scenario.metrics.rise_limits  # the window of the rise time (10 % -> 90 %)
    t10, t90 = res.t[(xn >= lo).argmax()], res.t[(xn >= hi).argmax()]
    rise = (res.t >= t10) & (res.t <= t90)
    assert rise.sum() > 50
    assert res.kp[rise].mean() > 1.5 * kp0
    assert (res.kp[rise] > kp0).mean() > 0.6  # above Kp0 for most of the rise
    start = (res.t > 0.0) & (res.t <= t90)  # from the step: E large, EC small, Kp lowered first
    assert res.kp[start].mean() > 1.2 * kp0
    # the conventional PID keeps Kp0 throughout
    assert (o.results["pid"].kp == kp0).all()
    m = mechanism(o)
    assert m is not None and m["kp_rise_mean"] > kp0 and m["kp_rise_max"] > 2.0 * kp0
    # without dKp the fuzzy PID loses its speed-up; with dKp alone it keeps it
    pid_rise = o.metrics["pid"]["rise_time"]
    assert m["rise_without_dkp"] > 1.5 * o.metrics["fuzzy"]["rise_time"]
    assert m["rise_only_dkp"] < 0.5 * pid_rise


def test_apply_fitted_sets_what_fitted_values_reads(outcomes) -> None:
    for o in outcomes.values():
        sc = o.scenario
        vals = {k: v * 1.1 for k, v in fitted_values(sc).items()}
        sc2, joint = apply_fitted(sc, vals)
        for key, v in vals.items():
            if key.startswith("joint."):
                _, sec, k = key.split(".", 2)
                if k == "dead_volume":
                    assert joint.cylinder.dead_volume_a == joint.cylinder.dead_volume_b == v
                    continue
                assert getattr(getattr(joint, sec), k) == pytest.approx(v), key
            else:
                assert fitted_values(sc2, [key])[key] == pytest.approx(v), key
        if "setpoint.amplitude" in vals:
            assert sc2.controller.feedback_gain == pytest.approx(1.0 / vals["setpoint.amplitude"])
        if "joint.amplifier.gain" in vals:
            assert sc2.controller.pid["u_max"] == pytest.approx(1.0 / vals["joint.amplifier.gain"])
        if "joint.cylinder.bore" in vals:
            base = sc.calibration  # the rod keeps its ratio to the bore
            assert base and joint.cylinder.rod / joint.cylinder.bore == pytest.approx(
                0.045 / 0.080, rel=1e-4
            )


def test_sensitivity_table_covers_every_fitted_value(outcomes) -> None:
    o = outcomes["paper_linear"]
    rows = sensitivity(o)
    names = fitted_names(o.scenario)
    assert [r["parameter"] for r in rows] == [n for n in names for _ in (0, 1)]
    assert {r["change"] for r in rows} == {-0.05, 0.05}
    for r in rows:
        assert set(r["metrics"]) == {"fuzzy", "pid"}
        # None: a metric undetermined after the change (e.g. no recovery), which fails a band
        assert (r["band_shift"] is None and r["failed"]) or r["band_shift"] >= 0.0
    # a change of Kp0 must move the PID's rise time (the table is computed, not copied)
    kp = [r for r in rows if r["parameter"] == "controller.pid.kp"]
    base = o.metrics["pid"]["rise_time"]
    assert all(abs(r["metrics"]["pid"]["rise_time"] - base) > 1e-3 for r in kp)


def test_exit_rule_one_paper_scenario_suffices(outcomes) -> None:
    import dataclasses

    def failing(o):  # type: ignore[no-untyped-def]
        return dataclasses.replace(o, checks=[{**c, "passed": False} for c in o.checks])

    good = dataclasses.replace(
        outcomes["paper"], checks=[{**c, "passed": True} for c in outcomes["paper"].checks]
    )
    assert good.passed

    bad = failing(outcomes["paper_linear"])
    assert ReproduceOutcome({"paper": good, "paper_linear": bad}).passed
    assert ReproduceOutcome({"paper_linear": bad, "paper": good}).passed
    assert not ReproduceOutcome({"paper_linear": bad}).passed
    assert not ReproduceOutcome({"paper": failing(good), "paper_linear": bad}).passed
    other = dataclasses.replace(failing(good), scenario=load_scenario("jumbo_lift"))
    assert not ReproduceOutcome({"paper": good, "jumbo_lift": other}).passed


def test_report_corrects_the_impossibility_claim(outcomes) -> None:
    o = outcomes[CALIBRATED[0]]
    o.mechanism = mechanism(o)
    o.sensitivity = sensitivity(o)
    text = render_report(ReproduceOutcome(dict(outcomes)))
    assert "Correction (issue 15)" in text
    assert "What the earlier search missed" in text
    assert "The fuzzy PID's advantage comes from Kp raised during the rise." in text
    assert f"Sensitivity (`{CALIBRATED[0]}`)" in text
    assert "## Which bands hold, per scenario" in text
    for sc in ("paper", "paper_linear"):
        assert "not reproduced" not in " ".join(load_scenario(sc).assumptions)
    # the report computes Table 2's dKp at E = 0.82 from the FIS (negative only near EC = 0)
    line = next(line for line in text.splitlines() if "Correction (issue 15)" in line)
    assert "at EC = 0" in line and "at EC = -3" in line
    assert math.isfinite(o.metrics["pid"]["rise_time"])


def _calibrate_paper(monkeypatch):  # type: ignore[no-untyped-def]
    """scripts/calibrate_paper.py as a module (for its Problem and joint_modes)."""
    import importlib.util
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "scripts" / "calibrate_paper.py"
    spec = importlib.util.spec_from_file_location("calibrate_paper", script)
    assert spec is not None and spec.loader is not None
    cp = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "calibrate_paper", cp)  # dataclasses look the module up
    spec.loader.exec_module(cp)
    return cp


@pytest.mark.parametrize("name", ["paper_linear", "paper"])
def test_scenario_file_records_its_calibration(name: str, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # the [calibration] table names the command, the fitted keys and the objective value it
    # reached; re-evaluating the objective on the values in the files gives that value again
    cp = _calibrate_paper(monkeypatch)
    cal = load_scenario(name).calibration
    assert cal["fitted_by"] == "scripts/calibrate_paper.py"
    assert cal["command"].startswith("scripts/calibrate_paper.py --scenario " + name)
    problem = cp.Problem(name)
    problem.ripple_weight = cal.get("ripple_weight", cp.RIPPLE_WEIGHT)
    problem.ring_weight = cal.get("ring_weight", 0.0)
    problem.slope_weight = cal.get("slope_weight", 0.0)
    problem.slope_min = cal.get("slope_min", cp.SLOPE_MIN)
    problem.inner = cal.get("inner", cp.INNER)
    if "omega_h_range" in cal:
        problem.omega_h = tuple(cal["omega_h_range"])
    problem.zeta_h_min = cal.get("zeta_h_min", 0.0)
    assert cal.get("objective_inference") == "exact" and not uses_table(problem.base)
    assert fitted_names(problem.base) == [p.name for p in problem.params]
    cost, _ = problem.evaluate(problem.current_values())
    assert cost == pytest.approx(cal["objective_value"], abs=2e-4)


@pytest.mark.parametrize("name", NONLINEAR)
def test_nonlinear_paper_is_a_typical_boom_joint_that_does_not_ring(  # type: ignore[no-untyped-def]
    outcomes, name, monkeypatch
) -> None:
    # issue 25 item 3: the nonlinear joint, linearised near the hold (jumboctl.hydraulics.
    # derived), is a well-damped boom joint (omega_h in the documented 10-40 rad/s, zeta_h >=
    # 0.15), neither controller rings, and the spool never saturates (the rise is the gains',
    # not the valve's largest flow)
    cp = _calibrate_paper(monkeypatch)
    o = outcomes[name]
    assert o.scenario.plant.model == "nonlinear"
    wh, zh = cp.joint_modes(o.scenario, {})
    assert 10.0 <= wh <= 40.0 and zh >= 0.15, (wh, zh)
    u_max = float(o.scenario.controller.pid["u_max"])
    for c, m in o.metrics.items():
        assert m["ripple_step_pp"] < 0.005, (c, m["ripple_step_pp"])
        assert m["ripple_impact_pp"] < 0.005, (c, m["ripple_impact_pp"])
        assert float(np.nanmax(np.abs(o.results[c].u))) < u_max, c
    text = " ".join(o.scenario.assumptions)
    assert "Issue 25" in text and "substeps" in text
