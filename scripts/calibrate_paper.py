"""Calibrate the paper scenarios: plant parameters and base gains that reproduce seed Figure 8.

The seed paper gives neither its plant nor Kp0, Ki0, Kd0. This script fits them with
scipy.optimize.differential_evolution (seeded, reproducible, ONE process) and a Nelder-Mead
polish, for ONE plant and ONE set of base gains shared by both controllers, with e = r - y for
both fuzzy inputs, so that the closed-loop metrics (jumboctl.sim.compute_metrics, from the
simulated signals) meet the scenario's bands (issue 15: the paper's section-3 figures with
rise +-15 %, settling +-25 %, |e_ss| < 1 %, peak +-1.5 %, recovery +-15 %, and the ordering of
the overshoots):

    fuzzy PID: rise 0.3 s, settling 2 s, e_ss 0, peak after 10 kN 1.13, recovery 3 s
    PID:       rise 1.0 s, settling 2 s, e_ss 0, peak after 10 kN 1.15, recovery 3.8 s
    fuzzy overshoot < PID overshoot

Scenarios (--scenario):

- ``paper``: jumboctl's nonlinear valve-controlled cylinder (joints/paper.toml). Fitted: valve
  rated flow, bore, equivalent mass, dead volume, leakage, viscous friction, the amplifier gain
  Ka (the controller output is clamped at +-1/Ka, where the spool saturates), the load spring K,
  Kp0, Ki0, Kd0, the step height x_ref and signal_scale (the unit of e in which Ke = 0.01
  applies).
- ``paper_linear``: Merritt's linear valve-cylinder model with a leakage pole
  (jumboctl.sim._linear_plant, built from jumboctl.hydraulics.derived / merritt_tfs). Fitted:
  the velocity gain Ka Kq / A, omega_h, zeta_h, the leakage pole a, the load compliance
  Kce / A^2, Kp0, Ki0, Kd0, signal_scale.

All bounds are searched in log10 (every fitted value is positive). Fixed: the paper's Ke, Kec,
K1, K2, K3, its FIS (Table 2), the sample time, Kf = 1/x_ref, the 10 kN impact.

Objective (evaluate()): per band, with d = |metric - target| / tol,
10 max(0, d - inner)^2 + 0.05 d^2 (almost free inside the fraction inner of the band,
--inner, default 0.6; a gentle pull to the paper's figure) + FAIL_PENALTY = 5 if d > 1; per
violated ordering 10 (1 + (a - b) / scale)^2; an undetermined settling time uses a surrogate
(window + 2 s per band of final deviation), any other undetermined metric costs NAN_PENALTY;
a soft term prefers a PID overshoot at least 0.5 % above the fuzzy PID's (ORDER_MARGIN; the
check itself is only fuzzy < PID); and a run whose normalised output ripples by more than
RIPPLE_MAX about its 21-ms moving average (a chattering gain correction) costs
w (ripple / RIPPLE_MAX - 1)^2 (w = --ripple-weight, default 1: a preference, not a band).

Usage (re-runnable; seeded; one process; keep each run under ~15 min). The current
`paper_linear` values come from this one command (deterministic: Nelder-Mead from a fixed
start, exact inference, one process; 400 evaluations of the robust margin objective, 21 runs
each):
    nice -n 19 .venv/bin/python scripts/calibrate_paper.py --scenario paper_linear --no-de \
        --inference exact --start-json scripts/calibration/paper_linear_c8ba0b0.json \
        --ring-weight 10 --slope-weight 20 --slope-min 0.015 --inner 0.3 --polish 0 \
        --robust-polish 400 --robust-mode margin --robust-edge 0.75 --robust-step 0.02 \
        --robust-weight 10 --robustness --checkpoint scripts/calibration/paper_linear_issue25.json
The start file holds the previous calibration (code c8ba0b0, 17 of 20 single +-5 % changes
kept every band: both recoveries after the impact, 3.31 and 3.33 s, sat in the 0.22 s where
the bands 3 +- 0.45 s and 3.8 +- 0.57 s overlap, and velocity gain, compliance and Ki0 move
both together by +-0.12-0.14 s per 5 %). The margin polish (every +-5 % neighbour pulled
inside 75 % of each band, weight 10) moves them apart (3.29 / 3.38 s) with a steeper-exit term
(--slope-weight 20) that keeps both band exits >= 0.9 %/s. That start was itself one command
from the calibration of code b5482c4 (leakage pole a = 0.193 1/s, Ki0/Kp0 = 0.200 1/s):
    ... --start-json scripts/calibration/paper_linear_b5482c4.json \
        --start-scale plant.linear.leak_pole=3 --start-scale controller.pid.ki=3 \
        --start-scale plant.linear.compliance=3 --ring-weight 10 --slope-weight 5 \
        --slope-min 0.015 --inner 0.3 --polish 500 --robust-polish 150 --robust-mode margin \
        --robust-step 0.01 --robust-weight 1 --robustness
(the scenario's [calibration] history records it). Why that start moved a, Ki0 and the
compliance by 3: with the PI zero Ki0/Kp0 on the leakage pole a, the slow closed-loop mode
of both loops decays at about a, so each recovery left its 2 % band at a x 2 % = 0.4 %/s and
0.1 % of the step in the tail moved it by 0.25 s; x 3 puts the mode at ~0.58 1/s (the
fastest that still lets a 0.13 peak need ~3 s to recover) with the same PI-zero/pole pair and
the same impact path.
Options: --dry-run (fit and print, write nothing), --start-from-file (DE population includes
the values now in the files), --write-from best.json (write a checkpoint), --checkpoint PATH,
--box B (search within the file values x/÷ B), --inner F (see Objective), --robust-edge F
(margin polish: the fraction of each band a +-5 % neighbour may use before it is penalised).

Issue 25 (the current `paper_linear`): the fuzzy PID's metrics are those of the paper's FIS
evaluated EXACTLY (the recorded objective value is computed with exact inference; the search
itself may run on a fine lookup table, --inference table:201, whose metrics are within ~1e-3 s
of the exact ones, and end with --exact-polish), on a physically typical, well-damped boom
joint (bounds omega_h 10-40 rad/s, zeta_h 0.15-1), with a sustained-ringing penalty
(--ring-weight: peak-to-peak between consecutive extrema after 1.5 s, limit 0.5 % of the
step) and a penalty on a recovery that creeps along its band edge (--slope-weight: a recovery
time read off a tail crossing the 2 % band at 0.3 %/s moves 0.3 s for a 0.1 % change of the
tail). --staged runs staged_search: (1) the step alone, both controllers, differential
evolution on every fitted value but the load compliance and mass; (2) the compliance and mass
for the impact, Nelder-Mead; (3) Nelder-Mead on everything. --robust-polish then minimises
robust_objective (the objective plus the mean objective over the 20 single +-5 % changes) and
--robustness counts the changes that keep every band (exact inference); both are recorded.
The commands and the values each step started from are in the scenario's [calibration]
history (an earlier staged search, issue 15, fitted the PID alone first).
Issue 25, item 3 (the current `paper`): the nonlinear joint started from
scripts/calibration/paper_issue25_start.json (benchmarks/paper_nonlinear_study.py transplant():
`paper_linear`'s plant as Merritt's physical parameters in the nonlinear joint, 80 mm bore),
then two time-limited differential evolution runs in boxes around it, the second with
--omega-h 10.5:40 --zeta-h-min 0.15 (joint_penalty: FAIL_PENALTY + 1000 d^2 when the joint's
omega_h / zeta_h from joint_modes, i.e. jumboctl.hydraulics.derived at x0 and spool 1 %, leave
the range, d the distance in ln); the commands are in the scenario's [calibration] table and
every checkpoint in scripts/calibration/. --rise-margin M also costs the rise bands at the
first crossings of 0.9 -+ M (a 90 % crossing on a peak of the response is fragile; a search
with M = 0.03 found no point holding every band).
Writes the fitted values into the scenario file (and joints/paper.toml for `paper`), lines
marked [fit], and a [calibration] table recording what was fitted, how and by which command.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl._io import atomic_write_text, read_text_capped

SCEN_DIR = Path(__file__).resolve().parents[1] / "src" / "jumboctl" / "sim" / "scenarios"
JOINT = SCEN_DIR / "joints" / "paper.toml"
NAN_PENALTY = 60.0
FAIL_PENALTY = 5.0  # added per band outside its tolerance (bands first, then the margins)


@dataclass(frozen=True)
class Param:
    """A fitted value: dotted name, bounds (searched in log10), where it is written."""

    name: str
    lo: float
    hi: float
    section: str  # TOML table of the scenario file ('' = joint file, see joint_key)
    key: str
    joint_key: tuple[str, str] | None = None  # (section, key) in joints/paper.toml


NONLINEAR: list[Param] = [
    Param("joint.valve.q_nominal", 3.0e-5, 1.0e-3, "", "", ("valve", "q_nominal")),
    Param("joint.cylinder.bore", 0.025, 0.125, "", "", ("cylinder", "bore")),
    Param("joint.load.mass", 1.0e1, 1.0e5, "", "", ("load", "mass")),
    Param("joint.cylinder.dead_volume", 5.0e-5, 3.0e-3, "", "", ("cylinder", "dead_volume_a")),
    Param(
        "joint.cylinder.leakage_internal",
        1.0e-14,
        1.0e-10,
        "",
        "",
        ("cylinder", "leakage_internal"),
    ),
    # to 1e6 N s/m (issue 15: 3e5): a 57 t boom joint whose damping is lumped as viscous
    # friction needs ~3.5e5 for zeta_h ~ 0.25 without ringing (issue 25)
    Param("joint.friction.viscous", 1.0e2, 1.0e6, "", "", ("friction", "viscous")),
    Param("joint.amplifier.gain", 1.0e-3, 0.1, "", "", ("amplifier", "gain")),
    Param("plant.load_stiffness", 1.0e3, 1.0e7, "plant", "load_stiffness"),
    Param("controller.pid.kp", 1.0, 100.0, "controller.pid", "kp"),
    Param("controller.pid.ki", 0.1, 300.0, "controller.pid", "ki"),
    Param("controller.pid.kd", 1.0e-3, 3.0, "controller.pid", "kd"),
    Param("setpoint.amplitude", 0.002, 0.05, "setpoint", "amplitude"),
    Param("controller.fuzzy.signal_scale", 10.0, 1000.0, "controller.fuzzy", "signal_scale"),
]

LINEAR: list[Param] = [
    Param("plant.linear.velocity_gain", 1.0e-5, 0.1, "plant.linear", "velocity_gain"),
    # a boom joint: omega_h 10-40 rad/s (hydraulics_anchors.md, "a real jumbo boom joint ...
    # omega_h ~ 10-40 rad/s"), well damped: zeta_h >= 0.15 (issue 25; the recommended jumbo lift
    # joint P7 has 0.22)
    Param("plant.linear.omega_h", 10.0, 40.0, "plant.linear", "omega_h"),
    Param("plant.linear.zeta_h", 0.15, 1.0, "plant.linear", "zeta_h"),
    Param("plant.linear.leak_pole", 0.01, 10.0, "plant.linear", "leak_pole"),
    Param("plant.linear.compliance", 1.0e-9, 1.0e-4, "plant.linear", "compliance"),
    Param("plant.linear.mass", 1.0, 1.0e5, "plant.linear", "mass"),
    Param("controller.pid.kp", 0.1, 1000.0, "controller.pid", "kp"),
    Param("controller.pid.ki", 0.01, 1000.0, "controller.pid", "ki"),
    Param("controller.pid.kd", 1.0e-5, 3.0, "controller.pid", "kd"),
    Param("controller.fuzzy.signal_scale", 10.0, 1000.0, "controller.fuzzy", "signal_scale"),
]

SPECS: dict[str, list[Param]] = {"paper": NONLINEAR, "paper_linear": LINEAR}

RIPPLE_MAX = 0.003  # normalised output: the largest ripple before the objective penalises it
RIPPLE_WEIGHT = 1.0
RING_LIMIT = 0.005  # sustained ringing (peak-to-peak after 1.5 s, / step) allowed (issue 25)
RING_SOFT = 0.6  # fraction of RING_LIMIT above which the objective starts to penalise it
RING_WEIGHT = 10.0
SLOPE_MIN = 0.01  # /s: the least |d(output)/dt| wanted where a recovery leaves its band (1 %/s)


def crossing_slope(res: Any, sc: Any) -> float:
    """|d(output)/dt| (normalised, 1/s) where the output last leaves the recovery band after
    the impact (jumboctl.sim._analysis.exit_slope: the metric disturbance_exit_slope); inf when
    it never leaves it, NaN without an impact.

    A recovery time read off a tail that creeps along the band edge is ill-conditioned: a
    0.1 % change of the tail moves it by 0.1 % / slope (0.25 s at 0.4 %/s)."""
    from jumboctl.sim._analysis import exit_slope

    if sc.t_dist is None:
        return math.nan
    xn = res.normalised(sc.metrics.signal)
    return exit_slope(xn, res.t, sc.t_dist, sc.metrics.disturbance_band)


INNER = 0.6  # fraction of a band that is almost free (the objective pulls harder outside it)
ORDER_MARGIN = {"overshoot_pct": 0.5}  # %: the gap the objective prefers (the check is a < b)
ORDER_SCALE = {
    "rise_time": 0.1,
    "overshoot_pct": 2.0,
    "disturbance_peak": 0.01,
    "disturbance_settling_time": 0.3,
    "settling_time": 0.3,
    "steady_state_error": 0.005,
}


def with_inference(sc: Any, inference: str) -> Any:
    """The scenario with its fuzzy inference set: 'file' (as written), 'exact', or 'table:N'
    (an N x N lookup table; 201 is within ~1e-3 s of the exact run on the recovery)."""
    if inference == "file":
        return sc
    if inference == "exact":
        return sc.with_updates({"controller.fuzzy.use_lookup_table": False})
    if inference.startswith("table:"):
        n = int(inference.split(":", 1)[1])
        return sc.with_updates(
            {"controller.fuzzy.use_lookup_table": True, "controller.fuzzy.lut_points": n}
        )
    raise ValueError(f"inference {inference!r}: 'file', 'exact' or 'table:N'")


def robustness(
    problem: Problem, values: dict[str, float], step: float = 0.05
) -> tuple[int, int, list[str]]:
    """(kept, tried, broken): single +-step changes of each fitted value that keep every band.

    The same changes as the report's sensitivity table (jumboctl.sim.reproduce.sensitivity),
    on problem.base (its inference); broken lists 'name +' / 'name -' with the failing checks.
    """
    from jumboctl.sim._analysis import check_bands

    kept, tried, broken = 0, 0, []
    saved = problem.controllers
    problem.controllers = tuple(problem.base.controllers)
    try:
        for p in problem.params:
            for sign in (-1.0, 1.0):
                vals = dict(values)
                vals[p.name] = values[p.name] * (1.0 + sign * step)
                tried += 1
                try:
                    sc, _, metrics = problem.run(vals)
                except Exception as exc:  # a changed value outside its valid range
                    broken.append(f"{p.name} {'+' if sign > 0 else '-'}: {exc}")
                    continue
                failed = [c["text"] for c in check_bands(metrics, sc) if not c["passed"]]
                if failed:
                    broken.append(f"{p.name} {'+' if sign > 0 else '-'}: {'; '.join(failed)}")
                else:
                    kept += 1
    finally:
        problem.controllers = saved
    return kept, tried, broken


def robust_objective(
    problem: Problem, values: dict[str, float], weight: float, step: float = 0.05
) -> float:
    """evaluate() at values + weight x the mean of evaluate() (with inner 0.8) over the single
    +-step changes of every fitted value: prefers a point whose neighbours keep the bands."""
    base = problem.evaluate(values)[0]
    inner = problem.inner
    problem.inner = 0.8
    try:
        around = []
        for p in problem.params:
            for sign in (-1.0, 1.0):
                vals = dict(values)
                vals[p.name] = values[p.name] * (1.0 + sign * step)
                try:
                    around.append(problem.evaluate(vals)[0])
                except Exception:
                    around.append(1e3)
    finally:
        problem.inner = inner
    return base + weight * float(np.mean(around))


MARGIN_EDGE = 0.85  # fraction of a band beyond which a neighbour is penalised (margin mode)


def band_distances(sc: Any, metrics: dict[str, dict[str, float]]) -> list[float]:
    """d = |m - target| / tol of every band, and 1 - (b - a) / ORDER_MARGIN of every ordering
    (1 at a tie, 0 at the preferred gap); 10 for an undetermined metric."""
    from jumboctl.sim._analysis import check_bands

    out = []
    for c in check_bands(metrics, sc):
        if c["kind"] == "band":
            v = c["value"]
            out.append(abs(v - c["target"]) / c["tol"] if math.isfinite(v) else 10.0)
        else:
            a, b = c["value"], c["other"]
            gap = ORDER_MARGIN.get(c["metric"], ORDER_SCALE[c["metric"]])
            out.append(1.0 - (b - a) / gap if math.isfinite(a) and math.isfinite(b) else 10.0)
    return out


def robust_margin_objective(
    problem: Problem,
    values: dict[str, float],
    weight: float,
    step: float = 0.05,
    edge: float = MARGIN_EDGE,
) -> float:
    """evaluate() at values + weight x the sum over the single +-step changes of every fitted
    value of 10 max(0, d - edge)^2 per check (band_distances): aims at the count of changes
    that keep every band, each neighbour pulled inside the fraction edge of each band."""
    base = problem.evaluate(values)[0]
    extra = 0.0
    for p in problem.params:
        for sign in (-1.0, 1.0):
            vals = dict(values)
            vals[p.name] = values[p.name] * (1.0 + sign * step)
            try:
                sc, _, metrics = problem.run(vals)
            except Exception:
                extra += 100.0
                continue
            extra += sum(10.0 * max(0.0, d - edge) ** 2 for d in band_distances(sc, metrics))
    return base + weight * extra


def scenario_file(name: str) -> Path:
    """The scenario file of a calibrated scenario."""
    return SCEN_DIR / f"{name}.toml"


def decode(params: list[Param], z: np.ndarray) -> dict[str, float]:
    """Parameter values (clipped to the bounds) from a log10 search vector."""
    return {p.name: float(min(max(10.0**v, p.lo), p.hi)) for p, v in zip(params, z, strict=True)}


def encode(params: list[Param], values: dict[str, float]) -> np.ndarray:
    """log10 search vector of parameter values (clipped to the bounds)."""
    return np.array([math.log10(min(max(values[p.name], p.lo), p.hi)) for p in params])


def bounds(params: list[Param]) -> list[tuple[float, float]]:
    """log10 bounds of the search."""
    return [(math.log10(p.lo), math.log10(p.hi)) for p in params]


class Problem:
    """One scenario's calibration problem: configure, simulate, score."""

    def __init__(self, name: str, inference: str = "file") -> None:
        from jumboctl.sim import load_scenario

        self.name = name
        self.params = list(SPECS[name])
        self.ripple_weight = RIPPLE_WEIGHT
        self.ring_weight = 0.0  # sustained-ringing penalty (--ring-weight)
        self.slope_weight = 0.0  # recovery-crossing slope penalty (--slope-weight)
        self.slope_min = SLOPE_MIN  # /s: the crossing slope below which it applies (--slope-min)
        self.inner = INNER
        self.path = scenario_file(name)
        self.file_scenario = load_scenario(self.path)
        self.base = with_inference(self.file_scenario, inference)
        self.controllers: tuple[str, ...] = tuple(self.base.controllers)
        self.skip: set[str] = set()  # metrics whose bands are left out (the staged search)
        self.omega_h: tuple[float, float] | None = None  # paper: wanted omega_h range (rad/s)
        self.zeta_h_min = 0.0  # paper: the least zeta_h wanted (--zeta-h-min)
        self.rise_margin = 0.0  # rise band also at the crossings of 0.9 -+ this (--rise-margin)

    def run(self, values: dict[str, float]) -> tuple[Any, dict[str, Any], dict[str, Any]]:
        """(scenario, results, metrics) of the controllers for one parameter vector.

        The values are applied by jumboctl.sim.reproduce.apply_fitted (the same function the
        report's sensitivity table uses).
        """
        from jumboctl.sim._analysis import compute_metrics
        from jumboctl.sim._run import build_run, run_compiled
        from jumboctl.sim.reproduce import apply_fitted

        sc, joint = apply_fitted(self.base, values)
        results = {c: run_compiled(build_run(sc, c, joint=joint)) for c in self.controllers}
        metrics = {c: compute_metrics(r, sc) for c, r in results.items()}
        return sc, results, metrics

    def evaluate(self, values: dict[str, float]) -> tuple[float, dict[str, dict[str, float]]]:
        """Objective value and the metrics of the controllers (see the module docstring).

        Only the bands of self.controllers count, and the orderings when both run.
        """
        sc, results, metrics = self.run(values)

        def value(ctrl: str, key: str) -> float:
            v = metrics[ctrl][key]
            if not math.isfinite(v) and key in ("settling_time", "disturbance_settling_time"):
                v = _surrogate(results[ctrl], sc, key)
            return v

        cost = 0.0
        for c in sc.checks:
            if c.controller not in metrics or c.metric in self.skip:
                continue
            v = value(c.controller, c.metric)
            if not math.isfinite(v):
                cost += NAN_PENALTY
                continue
            d = abs(v - c.target) / max(c.tol, 1e-12)
            cost += (
                10.0 * max(0.0, d - self.inner) ** 2
                + 0.05 * d * d
                + (FAIL_PENALTY if d > 1.0 else 0.0)
            )
        for o in sc.orderings:
            if o.smaller not in metrics or o.larger not in metrics or o.metric in self.skip:
                continue
            a, b = value(o.smaller, o.metric), value(o.larger, o.metric)
            if not (math.isfinite(a) and math.isfinite(b)):
                cost += NAN_PENALTY
            elif not a < b:
                cost += 10.0 * (1.0 + (a - b) / ORDER_SCALE[o.metric]) ** 2
            margin = ORDER_MARGIN.get(o.metric, 0.0)
            if margin > 0.0 and math.isfinite(a) and math.isfinite(b):
                cost += max(0.0, 1.0 - (b - a) / margin) ** 2  # soft: prefer a visible gap
        for res in results.values():
            cost += self.ripple_weight * max(0.0, ripple(res) / RIPPLE_MAX - 1.0) ** 2
        if self.slope_weight > 0.0 and "disturbance_settling_time" not in self.skip:
            for res in results.values():
                sl = crossing_slope(res, sc)
                if math.isfinite(sl) or math.isinf(sl):
                    sl = min(sl, 1e3)
                    cost += self.slope_weight * max(0.0, 1.0 - sl / self.slope_min) ** 2
        if self.ring_weight > 0.0:
            for m in metrics.values():
                for key in ("ripple_step_pp", "ripple_impact_pp"):
                    if key == "ripple_impact_pp" and "disturbance_peak" in self.skip:
                        continue
                    r = m.get(key, 0.0)
                    r = 10.0 * RING_LIMIT if not math.isfinite(r) else r
                    cost += self.ring_weight * max(0.0, r / (RING_SOFT * RING_LIMIT) - 1.0) ** 2
                    cost += FAIL_PENALTY if r >= RING_LIMIT else 0.0
        if self.rise_margin > 0.0:
            cost += self.rise_shoulder_cost(sc, results)
        return cost + self.joint_penalty(values), metrics

    def rise_shoulder_cost(self, sc: Any, results: dict[str, Any]) -> float:
        """The rise bands' cost (as in evaluate) at the first crossings of 0.9 - m and 0.9 + m
        (m = rise_margin): a 90 % crossing on a shoulder of the response, where a small change
        moves the crossing to a later rise, costs like a band miss."""
        cost = 0.0
        for c in sc.checks:
            if c.metric != "rise_time" or c.controller not in results:
                continue
            res = results[c.controller]
            xn = res.normalised(sc.metrics.signal)
            for level in (0.9 - self.rise_margin, 0.9 + self.rise_margin):
                hit = np.nonzero(xn >= level)[0]
                t = float(res.t[hit[0]]) - sc.setpoint.t0 if hit.size else 10.0
                d = abs(t - c.target) / max(c.tol, 1e-12)
                cost += 10.0 * max(0.0, d - self.inner) ** 2 + (FAIL_PENALTY if d > 1.0 else 0.0)
        return cost

    def joint_penalty(self, values: dict[str, float]) -> float:
        """`paper` only: FAIL_PENALTY + 1000 d^2 when the joint's omega_h or zeta_h (oil springs,
        jumboctl.hydraulics.derived at x0 with the spool at 1 %, i.e. near the hold) leaves
        --omega-h LO:HI or falls below --zeta-h-min, d the distance in ln (0 = inside)."""
        if self.name != "paper" or (self.omega_h is None and self.zeta_h_min <= 0.0):
            return 0.0
        wh, zh = joint_modes(self.base, values)
        d = 0.0
        if self.omega_h is not None:
            d += max(0.0, math.log(self.omega_h[0] / wh), math.log(wh / self.omega_h[1]))
        if self.zeta_h_min > 0.0:
            d += max(0.0, math.log(self.zeta_h_min / zh))
        return (FAIL_PENALTY if d > 0.0 else 0.0) + 1000.0 * d * d

    def objective(self, z: np.ndarray) -> float:
        """evaluate() on a log10 search vector; 1e4 for a rejected combination."""
        try:
            return self.evaluate(decode(self.params, z))[0]
        except Exception:  # invalid combination (rejected by validation, no steady motion)
            return 1e4

    def param(self, name: str) -> Param:
        """The fitted value called name."""
        return next(p for p in self.params if p.name == name)

    def current_values(self) -> dict[str, float]:
        """The values now in the files (clipped to the bounds)."""
        from jumboctl.sim.reproduce import fitted_values

        vals = fitted_values(self.base, [p.name for p in self.params])
        return {p.name: min(max(vals[p.name], p.lo), p.hi) for p in self.params}


JOINT_XV = 0.01  # spool opening (normalised) at which joint_modes linearises the joint


def joint_modes(sc: Any, values: dict[str, float]) -> tuple[float, float]:
    """(omega_h, zeta_h) of the `paper` joint with values applied: jumboctl.hydraulics.derived
    at the scenario's x0 and spool JOINT_XV (the oil springs alone; J&K eq. 4.247)."""
    from jumboctl.hydraulics import derived, load_joint
    from jumboctl.sim.reproduce import apply_fitted

    sc2, joint = apply_fitted(sc, values)
    joint = joint or load_joint(str(sc2.resolve_joint()))
    d = derived(joint, x=sc2.plant.x0, xv=JOINT_XV)
    return float(d.omega_h), float(d.zeta_h)


def nonlinear_from_linear(ka: float = 0.005, xv: float = 0.02) -> dict[str, float]:
    """A warm start for `paper`: a nonlinear joint whose linearization is near `paper_linear`.

    Matched one after the other to the fitted linear plant (jumboctl.hydraulics.derived at x0,
    spool xv), each by a 1-D root in log space, or the nearer bound of the search when the
    joint cannot reach the value (e.g. a zeta_h below the valve's own flow-pressure damping):
    bore (omega_h, with the smallest dead volume of the search), leakage Ci = c A1^2, load
    spring K = a / c, viscous friction (zeta_h), rated flow (Ka Kq / A1 = velocity_gain with
    amplifier gain ka); mass, gains, signal_scale and x_ref are copied.
    """
    from scipy.optimize import brentq

    from jumboctl.hydraulics import derived, load_joint
    from jumboctl.sim import load_scenario

    bound = {p.name: (p.lo, p.hi) for p in NONLINEAR}
    lin = load_scenario(scenario_file("paper_linear"))
    lp = lin.plant.linear
    x0 = load_scenario(scenario_file("paper")).plant.x0
    dead = bound["joint.cylinder.dead_volume"][0]
    j = load_joint(str(JOINT)).with_changes(
        load={"mass": lp["mass"]}, cylinder={"dead_volume_a": dead, "dead_volume_b": dead}
    )
    ratio = j.cylinder.rod / j.cylinder.bore

    def solve(fn: Callable[[float], float], name: str) -> float:
        lo, hi = (math.log10(v) for v in bound[name])
        flo, fhi = fn(10.0**lo), fn(10.0**hi)
        if flo * fhi > 0.0:
            return 10.0 ** (lo if abs(flo) < abs(fhi) else hi)
        return 10.0 ** brentq(lambda z: fn(10.0**z), lo, hi, xtol=1e-6)

    def op(joint: Any) -> Any:
        return derived(joint, x=x0, xv=xv)

    def bore_(b: float) -> Any:
        return j.with_changes(cylinder={"bore": b, "rod": b * ratio})

    bore = solve(lambda b: op(bore_(b)).omega_h - lp["omega_h"], "joint.cylinder.bore")
    j = bore_(bore)
    a1 = math.pi * bore**2 / 4.0
    ci = min(max(lp["compliance"] * a1**2, 1e-14), 1e-10)
    j = j.with_changes(cylinder={"leakage_internal": ci})
    bv = solve(
        lambda b: op(j.with_changes(friction={"viscous": b})).zeta_h - lp["zeta_h"],
        "joint.friction.viscous",
    )
    j = j.with_changes(friction={"viscous": bv})

    def kv(q: float) -> float:
        d = op(j.with_changes(valve={"q_nominal": q}))
        return ka * d.Kq / d.A1 - lp["velocity_gain"]

    q = solve(kv, "joint.valve.q_nominal")
    pid = lin.controller.pid
    return {
        "joint.valve.q_nominal": q,
        "joint.cylinder.bore": bore,
        "joint.load.mass": lp["mass"],
        "joint.cylinder.dead_volume": dead,
        "joint.cylinder.leakage_internal": ci,
        "joint.friction.viscous": bv,
        "joint.amplifier.gain": ka,
        "plant.load_stiffness": lp["leak_pole"] / lp["compliance"],
        "controller.pid.kp": float(pid["kp"]),
        "controller.pid.ki": float(pid["ki"]),
        "controller.pid.kd": float(pid["kd"]),
        "setpoint.amplitude": lin.setpoint.amplitude,
        "controller.fuzzy.signal_scale": float(lin.controller.fuzzy["signal_scale"]),
    }


def ripple(res: Any) -> float:
    """Largest |x_n - its 21-sample moving average| after the first 50 ms (normalised units).

    A chattering loop (a fast limit cycle of the gain correction) shows up here; Figure 8's
    curves are smooth.
    """
    from scipy.ndimage import uniform_filter1d

    xn = res.normalised("x")
    if not np.all(np.isfinite(xn)):
        return math.inf
    k = res.t > 0.05
    return float(np.max(np.abs(xn - uniform_filter1d(xn, 21, mode="nearest"))[k]))


def _surrogate(res: Any, sc: Any, key: str) -> float:
    """Stand-in for an undetermined settling time: window length + 2 s per band of error."""
    x = res.normalised("x")
    t = res.t
    if key == "settling_time":
        t_end = sc.t_dist if sc.t_dist is not None else sc.duration
        k = t < t_end
        base = t_end - sc.setpoint.t0
        band = sc.metrics.settling_threshold
    else:
        k = t >= t[-1] - 0.5
        base = sc.duration - (sc.t_dist or 0.0)
        band = sc.metrics.disturbance_band
    dev = float(np.max(np.abs(x[k][-500:] - 1.0))) if np.any(k) else 10.0
    return base + 2.0 * dev / band if math.isfinite(dev) else 1e3


IMPACT_KEYS = ("plant.linear.compliance", "plant.linear.mass")
IMPACT_METRICS = ("disturbance_peak", "disturbance_settling_time")


def staged_search(
    problem: Problem, args: Any, log: Callable[[str], None]
) -> tuple[dict[str, float], int, list[str]]:
    """The staged search of the module docstring (paper_linear only); (values, nfev, method).

    1. The step alone (the run cut at the impact, both controllers): differential evolution
       on every fitted value but the load compliance and the mass (they act on the impact
       only), on the step bands of both controllers, the overshoot ordering and the
       ringing penalty.
    2. The impact: Nelder-Mead on the compliance and the mass (log10), whole objective, from
       the --stage2-members best distinct stage-1 members (the file's compliance and mass
       as the start).
    3. Nelder-Mead on every fitted value with the whole objective, from the best of stage 2.
    """
    from scipy.optimize import differential_evolution, minimize

    if problem.name != "paper_linear":
        raise SystemExit("--staged applies to --scenario paper_linear")
    start = (
        json.loads(read_text_capped(args.start_json))
        if args.start_json is not None
        else problem.current_values()
    )
    start = {p.name: min(max(start[p.name], p.lo), p.hi) for p in problem.params}
    names = [p.name for p in problem.params]
    free = [p for p in problem.params if p.name not in IMPACT_KEYS]
    method: list[str] = []
    nfev = 0
    t0 = time.perf_counter()

    # ---- stage 1: the step alone
    full = problem.base
    t_d = full.t_dist if full.t_dist is not None else full.duration
    problem.base = full.with_updates({"duration": t_d, "disturbance.kind": "none"})
    problem.skip = set(IMPACT_METRICS)
    members: list[tuple[float, np.ndarray]] = []

    def obj1(z: np.ndarray) -> float:
        vals = dict(start)
        vals.update(decode(free, z))
        try:
            cost = problem.evaluate(vals)[0]
        except Exception:
            cost = 1e4
        members.append((cost, np.array(z)))
        return cost

    res = differential_evolution(
        obj1,
        bounds(free),
        seed=args.seed,
        maxiter=args.maxiter,
        popsize=args.popsize,
        tol=1e-8,
        polish=False,
        workers=1,
        updating="immediate",
        init="sobol",
        x0=encode(free, start) if args.start_from_file else None,
        callback=lambda xk, convergence=0.0: time.perf_counter() - t0 > args.stage1_time,
    )
    problem.base = full
    problem.skip = set()
    nfev += int(res.nfev)
    log(f"stage 1: {res.nfev} step-only evaluations, best {res.fun:.4g}")
    method.append(
        f"stage 1, the step alone (run cut at the impact): scipy differential_evolution "
        f"(log10 bounds, seed {args.seed}, popsize {args.popsize}, sobol, <= "
        f"{args.stage1_time:g} s, {res.nfev} evaluations) on "
        f"{', '.join(p.name for p in free)}; objective the step bands of both controllers, "
        "the overshoot ordering and the ringing penalty"
    )
    members.sort(key=lambda cz: cz[0])
    picked: list[np.ndarray] = []
    for _cost, z in members:
        if len(picked) >= args.stage2_members:
            break
        if all(np.max(np.abs(z - q)) > 0.05 for q in picked):  # distinct (log10 units)
            picked.append(z)

    # ---- stage 2: the impact (compliance, mass)
    imp = [p for p in problem.params if p.name in IMPACT_KEYS]
    best2: tuple[float, dict[str, float]] = (math.inf, start)
    n2 = 0
    for z in picked:
        base = dict(start)
        base.update(decode(free, z))

        def obj2(w: np.ndarray, base: dict[str, float] = base) -> float:
            vals = dict(base)
            vals.update(decode(imp, w))
            try:
                return problem.evaluate(vals)[0]
            except Exception:
                return 1e4

        r2 = minimize(
            obj2,
            encode(imp, base),
            method="Nelder-Mead",
            options={"maxfev": args.stage2_polish, "xatol": 1e-4, "fatol": 1e-5},
        )
        n2 += int(r2.nfev)
        vals = dict(base)
        vals.update(decode(imp, r2.x))
        log(f"stage 2 member: {r2.fun:.4g}")
        if r2.fun < best2[0]:
            best2 = (float(r2.fun), vals)
    nfev += n2
    method.append(
        f"stage 2, the impact: for the {len(picked)} best distinct stage-1 members, "
        f"Nelder-Mead on {', '.join(IMPACT_KEYS)} ({args.stage2_polish} evaluations each, "
        f"whole objective; {n2} evaluations)"
    )
    log(f"stage 2: best {best2[0]:.4g}")

    # ---- stage 3: everything together
    params = problem.params
    lo = np.array([b[0] for b in bounds(params)])
    hi = np.array([b[1] for b in bounds(params)])
    r3 = minimize(
        lambda z: problem.objective(np.clip(z, lo, hi)),
        encode(params, best2[1]),
        method="Nelder-Mead",
        options={"maxfev": args.polish, "xatol": 1e-5, "fatol": 1e-6, "adaptive": True},
    )
    nfev += int(r3.nfev)
    values = decode(params, np.clip(r3.x, lo, hi))
    log(f"stage 3: {r3.nfev} evaluations, objective {r3.fun:.4g}")
    method.append(
        f"stage 3: Nelder-Mead (adaptive) on all {len(names)} fitted values, whole objective, "
        f"{r3.nfev} evaluations"
    )
    return values, nfev, method


def _fmt(v: float) -> str:
    return repr(float(v))  # full precision: the files reproduce the fitted point exactly


def set_value(text: str, section: str, key: str, value: float) -> str:
    """Replace `key = ...` inside [section] ('' = top level), keeping the line's comment."""
    lines = text.splitlines(keepends=True)
    cur = ""
    for i, line in enumerate(lines):
        head = re.match(r"^\[([^\[\]]+)\]\s*(#.*)?$", line.strip())
        if head:
            cur = head.group(1).strip()
            continue
        m = re.match(rf"^(\s*{re.escape(key)}\s*=\s*)([^#\n]*?)(\s*#.*)?(\n?)$", line)
        if m and cur == section:
            lines[i] = f"{m.group(1)}{_fmt(value)}{m.group(3) or ''}{m.group(4)}"
            return "".join(lines)
    raise KeyError(f"[{section}] {key} not found")


def write_back(problem: Problem, values: dict[str, float], info: dict[str, Any]) -> None:
    """Write the fitted values and the [calibration] provenance table (atomic writes)."""
    st = read_text_capped(problem.path)
    jt = read_text_capped(JOINT) if any(p.joint_key for p in problem.params) else None
    base_joint = None
    for p in problem.params:
        v = values[p.name]
        if p.joint_key is None:
            st = set_value(st, p.section, p.key, v)
            continue
        assert jt is not None
        sec, key = p.joint_key
        jt = set_value(jt, sec, key, v)
        if key == "bore":
            from jumboctl.hydraulics._params import load_joint

            base_joint = base_joint or load_joint(str(JOINT))
            jt = set_value(
                jt, "cylinder", "rod", v * base_joint.cylinder.rod / base_joint.cylinder.bore
            )
        if key == "dead_volume_a":
            jt = set_value(jt, "cylinder", "dead_volume_b", v)
        if key == "gain":
            jt = set_value(jt, "amplifier", "command_range", 1.0 / v)
            st = set_value(st, "controller.pid", "u_min", -1.0 / v)
            st = set_value(st, "controller.pid", "u_max", 1.0 / v)
    if "setpoint.amplitude" in values:
        st = set_value(st, "controller", "feedback_gain", 1.0 / values["setpoint.amplitude"])
    st = st.split("\n[calibration]")[0].rstrip("\n") + "\n"
    st += (
        "\n[calibration]  # provenance of the [fit] values; written by scripts/calibrate_paper.py\n"
    )
    for k, v in info.items():
        st += f"{k} = {json.dumps(v)}\n"
    if jt is not None:
        atomic_write_text(JOINT, jt)
    atomic_write_text(problem.path, st)


def _git_head() -> str:
    """The repository commit the fit was made against (plant and controller code matter)."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=SCEN_DIR,
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _stopper(t0: float, limit: float, problem: Problem, path: Path | None) -> Callable[..., bool]:
    def callback(xk: np.ndarray, convergence: float = 0.0) -> bool:
        if path is not None:
            atomic_write_text(path, json.dumps(decode(problem.params, np.asarray(xk)), indent=1))
        return time.perf_counter() - t0 > limit

    return callback


def main(argv: list[str] | None = None) -> None:
    from scipy.optimize import differential_evolution, minimize

    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--scenario", choices=sorted(SPECS), default="paper_linear")
    ap.add_argument("--maxiter", type=int, default=60)
    ap.add_argument("--popsize", type=int, default=8)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--time-limit", type=float, default=600.0, help="s of differential evolution")
    ap.add_argument("--polish", type=int, default=2000, help="Nelder-Mead evaluations after DE")
    ap.add_argument("--no-de", action="store_true", help="only the Nelder-Mead polish")
    ap.add_argument(
        "--bound",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="narrow (or widen) one parameter's search bounds, e.g. controller.pid.ki=0.1:10",
    )
    ap.add_argument("--ripple-weight", type=float, default=RIPPLE_WEIGHT)
    ap.add_argument(
        "--inner",
        type=float,
        default=INNER,
        help="fraction of each band that is almost free in the objective (smaller: pull harder "
        "to the paper's figure)",
    )
    ap.add_argument(
        "--box",
        type=float,
        default=0.0,
        help="search only within the file (or --start-json) values times/divided by BOX (> 1; "
        "within the bounds)",
    )
    ap.add_argument("--start-from-file", action="store_true")
    ap.add_argument(
        "--start-json",
        type=Path,
        default=None,
        help="start from the values in this checkpoint JSON (implies --start-from-file)",
    )
    ap.add_argument(
        "--warm-start-from-linear",
        action="store_true",
        help="paper only: start from the joint matched to paper_linear (implies --start-from-file)",
    )
    ap.add_argument(
        "--staged",
        action="store_true",
        help="paper_linear: the staged search (staged_search), then --exact-polish",
    )
    ap.add_argument(
        "--inference",
        default="file",
        help="fuzzy inference during the search: 'file' (as the scenario says), 'exact', or "
        "'table:N' (an N x N lookup table)",
    )
    ap.add_argument("--ring-weight", type=float, default=0.0, help="sustained-ringing penalty")
    ap.add_argument(
        "--slope-weight",
        type=float,
        default=0.0,
        help="penalty w max(0, 1 - slope / slope_min)^2 on each recovery's band crossing",
    )
    ap.add_argument(
        "--slope-min",
        type=float,
        default=SLOPE_MIN,
        help="/s: the recovery-crossing slope below which --slope-weight applies (0.01 = 1 %%/s)",
    )
    ap.add_argument(
        "--start-scale",
        action="append",
        default=[],
        metavar="NAME=F",
        help="multiply one start value by F (after --start-json / the file values)",
    )
    ap.add_argument("--stage1-time", type=float, default=240.0, help="s of stage 1 (--staged)")
    ap.add_argument("--stage2-members", type=int, default=4)
    ap.add_argument("--stage2-polish", type=int, default=150)
    ap.add_argument(
        "--robust-polish",
        type=int,
        default=0,
        help="Nelder-Mead evaluations of robust_objective after the search (search inference)",
    )
    ap.add_argument("--robust-weight", type=float, default=1.0)
    ap.add_argument(
        "--robust-mode",
        choices=("mean", "margin"),
        default="mean",
        help="robust polish objective: robust_objective (mean) or robust_margin_objective",
    )
    ap.add_argument(
        "--robust-edge",
        type=float,
        default=MARGIN_EDGE,
        help="margin mode: the fraction of each band beyond which a +-5 %% neighbour is "
        "penalised (default %(default)s)",
    )
    ap.add_argument(
        "--robust-step",
        type=float,
        default=0.0,
        help="log10 step of the robust polish's first simplex (0: scipy's, 5 %% of each log10 "
        "value; 0.01 = x 1.023, a local polish)",
    )
    ap.add_argument(
        "--exact-polish",
        type=int,
        default=0,
        help="Nelder-Mead evaluations with EXACT inference after the search (0 = none)",
    )
    ap.add_argument(
        "--robustness",
        action="store_true",
        help="count the single +-5 %% changes that keep every band (exact inference); recorded",
    )
    ap.add_argument(
        "--omega-h",
        default="",
        metavar="LO:HI",
        help="paper: penalise a joint whose omega_h (rad/s, joint_modes) leaves LO:HI",
    )
    ap.add_argument(
        "--zeta-h-min",
        type=float,
        default=0.0,
        help="paper: penalise a joint whose zeta_h (joint_modes) is below this",
    )
    ap.add_argument(
        "--rise-margin",
        type=float,
        default=0.0,
        help="also cost the rise bands at the first crossings of 0.9 -+ this (a crossing on a "
        "shoulder of the response is fragile)",
    )
    ap.add_argument("--dry-run", action="store_true", help="fit and print, write nothing")
    ap.add_argument("--checkpoint", type=Path, default=None, help="write the best vector here")
    ap.add_argument("--write-from", type=Path, default=None, help="write this checkpoint JSON")
    ap.add_argument(
        "--fit-command",
        default="",
        help="with --write-from: the command (and its evaluations) that produced the checkpoint",
    )
    ap.add_argument(
        "--fit-evaluations",
        type=int,
        default=0,
        help="with --write-from: the objective evaluations that produced the checkpoint",
    )
    args = ap.parse_args(argv)
    if args.start_json is not None:
        args.start_from_file = True
    if args.warm_start_from_linear:
        if args.scenario != "paper":
            ap.error("--warm-start-from-linear applies to --scenario paper")
        args.start_from_file = True
    command = "scripts/calibrate_paper.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
    )
    problem = Problem(args.scenario, inference=args.inference)
    problem.ripple_weight = args.ripple_weight
    problem.ring_weight = args.ring_weight
    problem.slope_weight = args.slope_weight
    if not args.slope_min > 0.0:
        ap.error(f"--slope-min {args.slope_min}: must be > 0")
    problem.slope_min = args.slope_min
    if args.omega_h:
        lo_s, _, hi_s = args.omega_h.partition(":")
        if not 0.0 < float(lo_s) < float(hi_s):
            ap.error(f"--omega-h {args.omega_h}: LO:HI with 0 < LO < HI")
        problem.omega_h = (float(lo_s), float(hi_s))
    problem.zeta_h_min = args.zeta_h_min
    problem.rise_margin = args.rise_margin
    if not 0.0 <= args.inner <= 1.0:
        ap.error(f"--inner {args.inner}: must be in [0, 1]")
    problem.inner = args.inner
    if not 0.0 < args.robust_edge <= 1.0:
        ap.error(f"--robust-edge {args.robust_edge}: must be in (0, 1]")
    for spec in args.bound:
        name, _, rng = spec.partition("=")
        lo_s, _, hi_s = rng.partition(":")
        idx = [i for i, p in enumerate(problem.params) if p.name == name]
        if not idx or not (0.0 < float(lo_s) < float(hi_s)):
            ap.error(f"--bound {spec}: NAME one of the fitted values, 0 < LO < HI")
        problem.params[idx[0]] = replace(problem.params[idx[0]], lo=float(lo_s), hi=float(hi_s))
    if args.box:
        if args.box <= 1.0:
            ap.error("--box must be > 1")
        now = (
            json.loads(read_text_capped(args.start_json))
            if args.start_json is not None
            else problem.current_values()
        )
        problem.params = [
            replace(p, lo=max(p.lo, now[p.name] / args.box), hi=min(p.hi, now[p.name] * args.box))
            for p in problem.params
        ]
    params = problem.params
    t0 = time.perf_counter()
    nfev = 0
    method: list[str] = []
    if args.write_from is not None:
        values = json.loads(read_text_capped(args.write_from))
        method.append(f"values from checkpoint {args.write_from.name} of: {args.fit_command}")
        nfev += max(0, args.fit_evaluations)
    elif args.staged:
        values, n, m = staged_search(problem, args, lambda msg: print(msg, flush=True))
        nfev += n
        method += [f"inference during stages 1-3: {args.inference}", *m]
        if args.checkpoint is not None:
            atomic_write_text(args.checkpoint, json.dumps(values, indent=1))
    else:
        current = problem.current_values()
        if args.start_json is not None:
            loaded = json.loads(read_text_capped(args.start_json))
            current = {p.name: min(max(loaded[p.name], p.lo), p.hi) for p in params}
            method.append(f"start: the values of {args.start_json.name}")
        for spec in args.start_scale:
            name, _, f_s = spec.partition("=")
            if name not in current or not float(f_s) > 0.0:
                ap.error(f"--start-scale {spec}: NAME one of the fitted values, F > 0")
            current[name] = min(
                max(current[name] * float(f_s), problem.param(name).lo), problem.param(name).hi
            )
            method.append(f"start value {name} x {float(f_s):g}")
        if args.warm_start_from_linear:
            current = {
                p.name: min(max(v, p.lo), p.hi)
                for p, v in zip(params, nonlinear_from_linear().values(), strict=True)
            }
            method.append(
                "warm start: nonlinear_from_linear() (the linearization of the joint "
                "matched to paper_linear's fitted plant)"
            )
        start = encode(params, current)
        x = start
        if not args.no_de:
            res = differential_evolution(
                problem.objective,
                bounds(params),
                seed=args.seed,
                maxiter=args.maxiter,
                popsize=args.popsize,
                tol=1e-8,
                polish=False,
                workers=1,
                updating="immediate",
                init="sobol" if not args.start_from_file else "latinhypercube",
                x0=start if args.start_from_file else None,
                callback=_stopper(t0, args.time_limit, problem, args.checkpoint),
                disp=True,
            )
            x = res.x
            nfev += int(res.nfev)
            method.append(
                f"scipy differential_evolution (log10 bounds, seed {args.seed}, popsize "
                f"{args.popsize}, maxiter {args.maxiter}, time limit {args.time_limit:g} s, "
                "1 process, immediate updating"
                + (", x0 = file values)" if args.start_from_file else ")")
            )
        if args.polish > 0:
            lo = np.array([b[0] for b in bounds(params)])
            hi = np.array([b[1] for b in bounds(params)])
            res = minimize(
                lambda z: problem.objective(np.clip(z, lo, hi)),
                x,
                method="Nelder-Mead",
                options={"maxfev": args.polish, "xatol": 1e-5, "fatol": 1e-6, "adaptive": True},
            )
            x = np.clip(res.x, lo, hi)
            nfev += int(res.nfev)
            method.append(f"Nelder-Mead (adaptive) polish, {int(res.nfev)} evaluations")
        values = decode(params, x)
        if args.checkpoint is not None:
            atomic_write_text(args.checkpoint, json.dumps(values, indent=1))
    if args.robust_polish > 0:
        lo = np.array([b[0] for b in bounds(params)])
        hi = np.array([b[1] for b in bounds(params)])
        z0 = encode(params, values)

        def robust_fn(prob: Problem, vals: dict[str, float], weight: float) -> float:
            if args.robust_mode == "margin":
                return robust_margin_objective(prob, vals, weight, edge=args.robust_edge)
            return robust_objective(prob, vals, weight)

        simplex: dict[str, Any] = {}
        if args.robust_step > 0.0:
            simplex["initial_simplex"] = np.vstack([z0, z0 + args.robust_step * np.eye(len(z0))])
        res = minimize(
            lambda z: robust_fn(problem, decode(params, np.clip(z, lo, hi)), args.robust_weight),
            z0,
            method="Nelder-Mead",
            options={
                "maxfev": args.robust_polish,
                "xatol": 1e-5,
                "fatol": 1e-6,
                "adaptive": True,
                **simplex,
            },
        )
        values = decode(params, np.clip(res.x, lo, hi))
        nfev += int(res.nfev) * (1 + 2 * len(params))
        method.append(
            "Nelder-Mead (adaptive"
            + (f", first simplex step {args.robust_step:g} in log10" if args.robust_step else "")
            + (
                f") on robust_margin_objective (weight {args.robust_weight:g}, the sum over the "
                f"2 x {len(params)} single +-5 % changes of 10 max(0, d - "
                f"{args.robust_edge:g})^2 per check), "
                if args.robust_mode == "margin"
                else f") on robust_objective (weight {args.robust_weight:g}, the "
                f"mean objective over the 2 x {len(params)} single +-5 % changes), "
            )
            + f"{int(res.nfev)} evaluations of it"
        )
        print(f"robust polish: {res.fun:.4g}", flush=True)
        if args.checkpoint is not None:
            atomic_write_text(args.checkpoint, json.dumps(values, indent=1))
    exact = Problem(args.scenario, inference="exact")
    exact.ripple_weight, exact.ring_weight, exact.slope_weight, exact.inner = (
        problem.ripple_weight,
        problem.ring_weight,
        problem.slope_weight,
        problem.inner,
    )
    exact.slope_min = problem.slope_min
    exact.omega_h, exact.zeta_h_min = problem.omega_h, problem.zeta_h_min
    exact.rise_margin = problem.rise_margin
    exact.params = problem.params
    if args.exact_polish > 0:
        lo = np.array([b[0] for b in bounds(params)])
        hi = np.array([b[1] for b in bounds(params)])
        res = minimize(
            lambda z: exact.objective(np.clip(z, lo, hi)),
            encode(params, values),
            method="Nelder-Mead",
            options={"maxfev": args.exact_polish, "xatol": 1e-5, "fatol": 1e-6, "adaptive": True},
        )
        values = decode(params, np.clip(res.x, lo, hi))
        nfev += int(res.nfev)
        method.append(f"Nelder-Mead (adaptive) with exact inference, {int(res.nfev)} evaluations")
        if args.checkpoint is not None:
            atomic_write_text(args.checkpoint, json.dumps(values, indent=1))
    cost, metrics = exact.evaluate(values)  # the recorded objective: exact inference
    robust: tuple[int, int, list[str]] | None = None
    if args.robustness:
        robust = robustness(exact, values)
        print(f"robustness: {robust[0]} of {robust[1]} single +-5 % changes keep every band")
        for line in robust[2]:
            print("  breaks:", line)
    elapsed = time.perf_counter() - t0
    print(json.dumps({"cost": cost, "values": values, "metrics": metrics}, indent=1))
    print(f"{nfev} evaluations in {elapsed:.0f} s")
    if args.dry_run:
        return
    info = {
        "fitted_by": "scripts/calibrate_paper.py",
        "command": command,
        "method": "; then ".join(method),
        "seed": args.seed,
        "evaluations": nfev,
        "objective": (
            f"the scenario's own bands and orderings: per band 10*max(0, d - {args.inner:g})^2 "
            "+ 0.05*d^2 "
            "+ 5 if d > 1 "
            "with d = |m - target|/tol; per violated ordering 10*(1 + (a - b)/scale)^2; soft "
            "overshoot gap (1 - (b - a)/0.5 %)^2; ripple penalty w*(ripple/0.003 - 1)^2 "
            f"with w = {args.ripple_weight:g}; sustained-ringing penalty per controller and "
            f"window wr*max(0, pp/(0.6*0.005) - 1)^2 + 5 if pp >= 0.005 with wr = "
            f"{args.ring_weight:g}; recovery-crossing slope penalty ws*max(0, 1 - slope/"
            f"({100 * args.slope_min:g} %/s))^2 per controller with ws = {args.slope_weight:g} "
            "(Problem.evaluate in the script)"
        ),
        "objective_value": round(float(cost), 5),
        "objective_inference": "exact",
        "ring_weight": args.ring_weight,
        "slope_weight": args.slope_weight,
        "slope_min": args.slope_min,
        "ripple_weight": args.ripple_weight,
        "inner": args.inner,
        **(
            {"omega_h_range": list(problem.omega_h)} if problem.omega_h is not None else {}
        ),
        **({"zeta_h_min": problem.zeta_h_min} if problem.zeta_h_min > 0.0 else {}),
        **({"rise_margin": problem.rise_margin} if problem.rise_margin > 0.0 else {}),
        "fitted": [p.name for p in params]
        + (["controller.feedback_gain = 1/x_ref"] if "setpoint.amplitude" in values else [])
        + (["controller.pid.u_min/u_max = -/+1/Ka"] if "joint.amplifier.gain" in values else []),
        "values": [f"{k} = {v:.6g}" for k, v in values.items()],
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "code_commit": _git_head(),
    }
    if robust is not None:
        info["robustness"] = f"{robust[0]} of {robust[1]} single +-5 % changes keep every band"
        info["robustness_broken"] = robust[2]
    info["wall_s"] = round(elapsed)
    prev = problem.file_scenario.calibration
    if prev.get("fitted_by") == "scripts/calibrate_paper.py" and (
        args.start_from_file or args.write_from is not None
    ):
        # this run started from the values of the previous one: keep its record
        info["history"] = [
            *prev.get("history", []),
            f"{prev.get('command', '?')} ({prev.get('method', '')})",
        ]
    write_back(problem, values, info)
    print(f"wrote {problem.path}")


if __name__ == "__main__":
    main()
