"""Tuning metrics of one run, the run cost, the robust aggregation, failed and diverged runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jumboctl.errors import ParameterError
from jumboctl.sim._batch import configure
from jumboctl.sim._run import build_run, run_compiled
from jumboctl.tune import ObjectiveSpec, aggregate, evaluate_run, parse_robust, run_cost
from jumboctl.tune._objective import DIVERGED_COST, run_metrics


def test_metrics_match_direct_computation(short_paper) -> None:
    # four times Kp0, so that the step saturates the valve at first (at Kp0 it does not)
    kp4 = 4.0 * float(short_paper.controller.pid["kp"])
    sc, joint = configure(short_paper, {"controller.pid.kp": kp4})
    res = run_compiled(build_run(sc, "fuzzy", joint=joint))
    m = run_metrics(res, sc, joint)
    amp = joint.amplifier
    # chattering: the total variation of the command over the amplifier range, sample by sample
    tv = sum(abs(float(res.u[k]) - float(res.u[k - 1])) for k in range(1, len(res.u)))
    assert m["chattering"] == pytest.approx(tv / amp.command_range, rel=1e-12)
    spool = np.clip(amp.gain * res.u, -amp.u_max, amp.u_max)
    n_sat = sum(1 for s in spool if abs(s) >= amp.u_max - 1e-9)
    assert m["saturation_time"] == pytest.approx(n_sat * sc.controller.dt)
    assert m["saturation_time"] > 0.0
    # ITAE of the step: ∫ t |e_n| dt, by a rectangle sum (close to the trapezoidal value)
    h, t_d = sc.setpoint.amplitude, sc.t_dist
    w = res.t < t_d
    e = np.abs(res.r[w] - res.x[w]) / h
    rect = float(np.sum(res.t[w] * e) * sc.controller.dt)
    assert m["itae_step"] == pytest.approx(rect, rel=0.02)
    assert m["itae_dist"] > 0.0 and m["iae_dist"] > 0.0


def test_cost_terms_and_aggregation() -> None:
    m = {"itae_step": 0.2, "itae_dist": 0.1, "iae_step_n": 1.0, "iae_dist": 2.0,
         "overshoot_pct": 7.0, "saturation_time": 0.4, "chattering": 10.0}  # fmt: skip
    spec = ObjectiveSpec(w_dist=2.0, w_overshoot=0.1, overshoot_free=2.0, w_saturation=1.0,
                         w_chattering=0.01)  # fmt: skip
    assert run_cost(m, spec) == pytest.approx(0.2 + 0.2 + 0.5 + 0.4 + 0.1)
    iae = spec.model_copy(update={"criterion": "iae"})
    assert run_cost(m, iae) == pytest.approx(1.0 + 4.0 + 0.5 + 0.4 + 0.1)
    assert run_cost({**m, "itae_step": math.nan}, spec) == DIVERGED_COST
    c = [1.0, 2.0, 6.0]
    assert aggregate(c, ObjectiveSpec(robust="worst")) == 6.0
    assert aggregate(c, ObjectiveSpec(robust="mean+kstd", k=2.0)) == pytest.approx(
        3.0 + 2.0 * np.std(c)
    )


def test_parse_robust() -> None:
    assert parse_robust("worst") == ("worst", 0.0)
    assert parse_robust("mean+2std") == ("mean+kstd", 2.0)
    assert parse_robust("mean") == ("mean+kstd", 0.0)
    with pytest.raises(ParameterError, match="'robust'"):
        parse_robust("median")


def test_failed_run_is_recorded_with_reason(short_paper) -> None:
    out = evaluate_run(short_paper, {"joint.valve.q_nominal": -1.0}, "fuzzy")
    assert out["status"] == "failed"
    assert "valve.q_nominal" in out["reason"]


def test_diverged_run_is_recorded(short_paper, monkeypatch) -> None:
    import jumboctl.sim._run as run_mod

    real = run_mod.run_compiled

    def blow_up(setup, pressures=True):
        res = real(setup, pressures)
        res.x[500:] = np.nan  # what the loop leaves after a non-finite state
        res.status[499] = 1.0
        return res

    monkeypatch.setattr(run_mod, "run_compiled", blow_up)
    out = evaluate_run(short_paper, {}, "fuzzy")
    assert out["status"] == "diverged"
    assert "0.499" in out["reason"]
