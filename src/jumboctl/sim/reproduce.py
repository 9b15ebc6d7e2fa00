"""`jumboctl reproduce`: the seed paper's section 3 (Figure 8) re-run, checked and reported.

reproduce(outdir, ...) runs every scenario (default `paper`, `paper_linear` and `jumbo_lift`)
with both controllers, computes the metrics from the simulated signals
(jumboctl.sim.compute_metrics), checks the tolerance bands and orderings stated in the scenario
files, and writes (all through jumboctl._io.atomic_write*):

- fig8a_step.png       paper scenario(s): normalised step response, fuzzy PID vs PID (Figure 8a)
- fig8b_impact.png     the same, response to the 10 kN impact (Figure 8b)
- paper_detail.png     paper: position, valve command, pressures and gains of the fuzzy PID
- fig8_mechanism.png   Kp(t), Ki(t), Kd(t) of the fuzzy PID during the step and after the
                       impact, and the (E, EC) trajectory over the dKp surface of Table 2
- <name>.png           every other scenario: the same comparison
- report.md            tables paper vs this project (the fuzzy PID with the other inference
                       beside it), which bands hold per scenario, the ringing measure, the
                       mechanism, the +-5 % sensitivity of every metric to each fitted value,
                       every check under each alternative of the named assumptions
                       (assumption_values), the substep check of a nonlinear paper scenario,
                       and every assumption
- (json_path)          metrics, checks, mechanism, sensitivity and decimated time series

Inference (issue 25): the paper's Mamdani system is evaluated exactly (MATLAB evalfis semantics,
101 output samples) by default; inference='table' uses the scenario's lut_points x lut_points
bilinear lookup table instead. Either way the fuzzy PID is also run with the other one and
its metrics and checks are reported beside the main ones.

Exit status (ReproduceOutcome.passed): every band and ordering holds in at least one paper
scenario (name `paper` or `paper_*`), and in every other scenario.

Nothing in the report is typed in by hand except the paper's own numbers (in the scenario
files, table `paper`); every value of this project comes from the simulated signals.
"""

from __future__ import annotations

import functools
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl._io import atomic_write_bytes, atomic_write_text
from jumboctl._json import json_safe
from jumboctl.errors import JumboctlError
from jumboctl.sim._analysis import check_bands, compute_metrics
from jumboctl.sim._result import SimResult
from jumboctl.sim._scenario import METRIC_NAMES, Scenario, load_scenario

DEFAULT_SCENARIOS: tuple[str, ...] = ("paper", "paper_linear", "jumbo_lift")
SENSITIVITY_STEP = 0.05  # relative change of each fitted value in the sensitivity table
RING_LIMIT = 0.005  # sustained ringing allowed (peak-to-peak after 1.5 s, / step; issue 25)
JSON_DECIMATION = 10  # every 10th sample (10 ms at 1 kHz) in the JSON time series

METRIC_LABELS = {
    "rise_time": ("rise time (10-90 %)", "s"),
    "overshoot_pct": ("overshoot", "%"),
    "settling_time": ("settling time (2 % band)", "s"),
    "steady_state_error": ("steady-state error (/ step)", "-"),
    "disturbance_peak": ("peak after the 10 kN impact (/ step)", "-"),
    "disturbance_settling_time": ("settling after the impact (2 % band)", "s"),
}


def is_paper(name: str) -> bool:
    """True for a paper scenario (`paper` or `paper_*`): one of them must pass all its bands."""
    return name == "paper" or name.startswith("paper_")


INFERENCES: tuple[str, ...] = ("exact", "table")


def uses_table(sc: Scenario) -> bool:
    """True if the scenario's fuzzy PID infers through the lookup table."""
    return bool(sc.controller.fuzzy.get("use_lookup_table", False))


def with_inference(sc: Scenario, inference: str) -> Scenario:
    """The scenario with the paper's FIS evaluated 'exact'ly or through its lookup 'table'."""
    if inference not in INFERENCES:
        from jumboctl.errors import ParameterError

        raise ParameterError("inference", inference, "'exact' or 'table'")
    if "fuzzy" not in sc.controllers or uses_table(sc) == (inference == "table"):
        return sc
    return sc.with_updates({"controller.fuzzy.use_lookup_table": inference == "table"})


def inference_label(sc: Scenario) -> str:
    """'exact' or 'table NxN' for the scenario's fuzzy inference."""
    if not uses_table(sc):
        return "exact"
    n = int(sc.controller.fuzzy.get("lut_points", 61))
    return f"table {n}×{n}"


@dataclass
class ScenarioOutcome:
    """Runs, metrics and checks of one scenario (the analyses when computed).

    alternate: the fuzzy PID with the other inference (exact <-> table): its label, metrics
    and the checks with it; assumptions: the re-runs of assumption_values
    (assumption_sensitivity); substeps: the nonlinear plant at twice the substeps.
    """

    scenario: Scenario
    results: dict[str, SimResult]
    metrics: dict[str, dict[str, float]]
    checks: list[dict[str, Any]]
    mechanism: dict[str, Any] | None = None
    sensitivity: list[dict[str, Any]] | None = None
    alternate: dict[str, Any] | None = None
    assumptions: list[dict[str, Any]] | None = None
    substeps: dict[str, Any] | None = None

    @property
    def passed(self) -> bool:
        """True if every band and ordering holds."""
        return all(c["passed"] for c in self.checks)

    @property
    def bands_held(self) -> str:
        """'n of m checks hold' (bands and orderings)."""
        n = sum(bool(c["passed"]) for c in self.checks)
        return f"{n} of {len(self.checks)} checks hold"


@dataclass
class ReproduceOutcome:
    """Everything `reproduce` produced; ``passed`` is the exit status of the command."""

    outcomes: dict[str, ScenarioOutcome]
    files: list[Path] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """Every check holds in at least one paper scenario and in every other scenario."""
        papers = [o.passed for n, o in self.outcomes.items() if is_paper(n)]
        others = [o.passed for n, o in self.outcomes.items() if not is_paper(n)]
        return all(others) and (not papers or any(papers))

    def to_json(self, decimation: int = JSON_DECIMATION) -> dict[str, Any]:
        """Metrics per scenario and controller, plus time series t, y, x, r, u, kp, ki, kd."""
        out: dict[str, Any] = {"passed": self.passed, "decimation": decimation, "scenarios": {}}
        for name, o in self.outcomes.items():
            ctrls = {}
            for c, res in o.results.items():
                d = res.decimated(decimation)
                ctrls[c] = {
                    **{k: _num(o.metrics[c][k]) for k in METRIC_NAMES},
                    "extra": {k: _num(v) for k, v in o.metrics[c].items() if k not in METRIC_NAMES},
                    "max_abs_u": _num(float(np.nanmax(np.abs(res.u)))) if len(res.u) else None,
                    "series": {k: getattr(d, k).tolist() for k in SERIES},
                }
            out["scenarios"][name] = {
                "passed": o.passed,
                "paper_scenario": is_paper(name),
                "plant_model": o.scenario.plant.model,
                "bands_held": o.bands_held,
                "x_ref_m": o.scenario.x_ref,
                "units": {
                    "rise_time": "s",
                    "overshoot_pct": "%",
                    "settling_time": "s",
                    "steady_state_error": "fraction of the step",
                    "disturbance_peak": "normalised output (x - x0)/x_ref",
                    "disturbance_settling_time": "s from the impact",
                    "series": "t s; y, x, r m; u controller output; kp, ki, kd gains",
                },
                "controllers": ctrls,
                "checks": [{k: _num(v) for k, v in c.items()} for c in o.checks],
                "inference": inference_label(o.scenario),
                "mechanism": o.mechanism,
                "sensitivity": o.sensitivity,
                "alternate_inference": _jsonable(o.alternate),
                "assumption_sensitivity": _jsonable(o.assumptions),
                "substep_convergence": _jsonable(o.substeps),
            }
        return out


SERIES: tuple[str, ...] = ("t", "y", "x", "r", "u", "kp", "ki", "kd")


def _num(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _jsonable(v: Any) -> Any:
    """Nested dicts/lists with non-finite floats as None."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    return _num(v)


def run_scenario(scenario: Scenario | str, inference: str | None = None) -> ScenarioOutcome:
    """Run all controllers of one scenario (on its plant model); metrics and checks.

    inference: 'exact' or 'table' overrides the scenario's fuzzy inference (None: as written).
    """
    from jumboctl.sim._run import simulate

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    if inference is not None:
        sc = with_inference(sc, inference)
    results = {c: simulate(sc, c) for c in sc.controllers}
    metrics = {c: compute_metrics(r, sc) for c, r in results.items()}
    return ScenarioOutcome(sc, results, metrics, check_bands(metrics, sc))


def alternate_inference(o: ScenarioOutcome) -> dict[str, Any] | None:
    """The fuzzy PID with the other inference (exact <-> table): metrics and every check."""
    from jumboctl.sim._run import simulate

    sc = o.scenario
    if "fuzzy" not in sc.controllers:
        return None
    sc2 = with_inference(sc, "exact" if uses_table(sc) else "table")
    m = compute_metrics(simulate(sc2, "fuzzy"), sc2)
    checks = check_bands({**o.metrics, "fuzzy": m}, sc2)
    return {
        "inference": inference_label(sc2),
        "metrics": m,
        "checks": checks,
        "held": sum(bool(c["passed"]) for c in checks),
        "lut_points": int(sc.controller.fuzzy.get("lut_points", 61)),
        "lut_error": lut_error(int(sc.controller.fuzzy.get("lut_points", 61))),
        "k": [
            float(sc.controller.fuzzy.get(k, d))
            for k, d in (("k1", 60.0), ("k2", 0.5), ("k3", 0.5))
        ],
    }


def _value_of(sc: Scenario, key: str) -> float:
    """The scenario's value of a dotted key (the controller's default when not written)."""
    from jumboctl.errors import ParameterError
    from jumboctl.sim._run import build_run

    node: Any = sc.model_dump(mode="python")
    parts = key.split(".")
    for part in parts:
        if not isinstance(node, dict) or part not in node:
            node = None
            break
        node = node[part]
    if node is not None:
        return float(node)
    if key.startswith(("controller.fuzzy.", "controller.pid.")) and len(parts) == 3:
        setup = build_run(sc, "fuzzy" if parts[1] == "fuzzy" else sc.controllers[0])
        obj = setup.fuzzy if parts[1] == "fuzzy" else setup.pid
        if obj is not None and hasattr(obj, parts[2]):
            return float(getattr(obj, parts[2]))
    raise ParameterError(f"assumption_values.{key}", key, "a numeric key of the scenario")


def assumption_sensitivity(o: ScenarioOutcome) -> list[dict[str, Any]]:
    """Every check after each alternative of the scenario's assumption_values (one at a time).

    One row per (key, value): the value, the scenario's own value, the metrics per
    controller and the checks that fail (see jumboctl.sim._scenario for the key syntax).
    """
    from jumboctl.sim._run import simulate

    sc = o.scenario
    rows: list[dict[str, Any]] = []
    for raw, alternatives in sc.assumption_values.items():
        factor = raw.endswith("*")
        key = raw.rstrip("*")
        base = _value_of(sc, key)
        for a in alternatives:
            v = base * a if factor else float(a)
            upd: dict[str, Any] = {key: v}
            if key == "controller.pid.u_max":
                upd["controller.pid.u_min"] = -v
            sc2 = sc.with_updates(upd)
            metrics = {c: compute_metrics(simulate(sc2, c), sc2) for c in sc.controllers}
            checks = check_bands(metrics, sc2)
            rows.append(
                {
                    "key": key,
                    "value": v,
                    "factor": float(a) if factor else None,
                    "scenario_value": base,
                    "metrics": {c: {m: metrics[c][m] for m in METRIC_NAMES} for c in metrics},
                    "held": sum(bool(c["passed"]) for c in checks),
                    "of": len(checks),
                    "failed": [c["text"] for c in checks if not c["passed"]],
                }
            )
    return rows


def substep_convergence(o: ScenarioOutcome) -> dict[str, Any] | None:
    """Nonlinear plant: every metric at twice plant.n_sub, and the largest relative change.

    relative change = |m(2 n) - m(n)| / max(|m(n)|, floor) with floor 0.01 (e_ss, overshoot
    near 0 are compared in absolute terms of 1 % of the step / 1 % overshoot).
    """
    from jumboctl.sim._run import simulate

    sc = o.scenario
    if sc.plant.model == "linear":
        return None
    n2 = 2 * sc.plant.n_sub
    sc2 = sc.with_updates({"plant.n_sub": n2})
    metrics = {c: compute_metrics(simulate(sc2, c), sc2) for c in sc.controllers}
    worst, where = 0.0, ""
    for c in sc.controllers:
        for m in METRIC_NAMES:
            a, b = o.metrics[c][m], metrics[c][m]
            if not (math.isfinite(a) and math.isfinite(b)):
                d = 0.0 if not (math.isfinite(a) or math.isfinite(b)) else math.inf
            else:
                d = abs(b - a) / max(abs(a), 0.01)
            if d > worst:
                worst, where = d, f"{m} ({c})"
    checks = check_bands(metrics, sc2)
    return {
        "n_sub": sc.plant.n_sub,
        "n_sub_doubled": n2,
        "metrics": {c: {m: metrics[c][m] for m in METRIC_NAMES} for c in metrics},
        "max_relative_change": worst,
        "largest_change": where,
        "held": sum(bool(c["passed"]) for c in checks),
        "of": len(checks),
    }


# ---- fitted values: one definition for the calibration script and the sensitivity table ------

_DERIVED_NOTE = (
    "joint.cylinder.bore keeps the rod/bore ratio; joint.cylinder.dead_volume sets both "
    "chambers; joint.amplifier.gain clamps the controller at -/+1/gain (where the spool "
    "saturates); setpoint.amplitude sets feedback_gain = 1/amplitude"
)


def apply_fitted(scenario: Scenario, values: dict[str, float]) -> tuple[Scenario, Any]:
    """(scenario, joint or None) with fitted values applied (validated).

    Keys: dotted scenario keys (e.g. 'controller.pid.kp', 'plant.linear.omega_h') or
    'joint.<section>.<key>' for the joint set; derived settings: see _DERIVED_NOTE.
    joint is None when no joint value is given (the scenario's own joint set applies).
    """
    from jumboctl.sim._batch import _load_joint_cached

    upd: dict[str, Any] = {}
    joint_upd: dict[str, dict[str, float]] = {}
    for key, v in values.items():
        if key.startswith("joint."):
            _, sec, k = key.split(".", 2)
            joint_upd.setdefault(sec, {})[k] = v
        else:
            upd[key] = v
    if "setpoint.amplitude" in values:
        upd["controller.feedback_gain"] = 1.0 / values["setpoint.amplitude"]
    if "joint.amplifier.gain" in values:
        u_full = 1.0 / values["joint.amplifier.gain"]  # controller units at full spool
        joint_upd.setdefault("amplifier", {})["command_range"] = u_full
        upd["controller.pid.u_min"] = -u_full
        upd["controller.pid.u_max"] = u_full
    sc = scenario.with_updates(upd) if upd else scenario
    if not joint_upd:
        return sc, None
    base = _load_joint_cached(sc.resolve_joint())
    cyl = joint_upd.get("cylinder", {})
    if "bore" in cyl:
        cyl["rod"] = cyl["bore"] * base.cylinder.rod / base.cylinder.bore
    if "dead_volume" in cyl:
        cyl["dead_volume_a"] = cyl["dead_volume_b"] = cyl.pop("dead_volume")
    return sc, base.with_changes(**joint_upd)


def fitted_values(scenario: Scenario, names: Sequence[str] | None = None) -> dict[str, float]:
    """The current values of the fitted keys (default: the scenario's calibration.fitted)."""
    from jumboctl.sim._batch import _load_joint_cached

    keys = list(names) if names is not None else fitted_names(scenario)
    data = scenario.model_dump(mode="python")
    out: dict[str, float] = {}
    joint = None
    for key in keys:
        if key.startswith("joint."):
            _, sec, k = key.split(".", 2)
            joint = joint or _load_joint_cached(scenario.resolve_joint())
            out[key] = float(
                getattr(getattr(joint, sec), "dead_volume_a" if k == "dead_volume" else k)
            )
            continue
        node: Any = data
        for part in key.split("."):
            node = node[part]
        out[key] = float(node)
    return out


def fitted_names(scenario: Scenario) -> list[str]:
    """The numeric fitted keys recorded in the scenario's [calibration] table."""
    return [str(k) for k in scenario.calibration.get("fitted", []) if "=" not in str(k)]


def sensitivity(o: ScenarioOutcome, step: float = SENSITIVITY_STEP) -> list[dict[str, Any]]:
    """Every metric after changing each fitted value by -step and +step (one at a time).

    Returns one row per (parameter, change): the metrics per controller, the checks that fail,
    and band_shift = max over the bands of |metric - calibrated metric| / tol (1 = a whole
    half-width of a band).
    """
    from jumboctl.sim._run import build_run, run_compiled

    sc = o.scenario
    base = fitted_values(sc)
    rows: list[dict[str, Any]] = []
    for key in base:
        for sign in (-1.0, 1.0):
            vals = dict(base)
            vals[key] = base[key] * (1.0 + sign * step)
            try:
                sc2, joint = apply_fitted(sc, vals)
                metrics = {
                    c: compute_metrics(run_compiled(build_run(sc2, c, joint=joint)), sc2)
                    for c in sc.controllers
                }
            except JumboctlError as exc:  # a changed value outside its valid range
                rows.append({"parameter": key, "change": sign * step, "error": str(exc)})
                continue
            checks = check_bands(metrics, sc2)
            shift = 0.0
            for c in sc.checks:
                a, b = metrics[c.controller][c.metric], o.metrics[c.controller][c.metric]
                d = abs(a - b) / c.tol if c.tol > 0 and math.isfinite(a) else math.inf
                shift = max(shift, d)
            rows.append(
                {
                    "parameter": key,
                    "change": sign * step,
                    "metrics": {c: {m: _num(metrics[c][m]) for m in METRIC_NAMES} for c in metrics},
                    "failed": [c["text"] for c in checks if not c["passed"]],
                    "band_shift": _num(shift),
                }
            )
    return rows


# ---- mechanism: the fuzzy PID's gains along the run ----------------------------------------


def _fuzzy_inputs(res: SimResult, sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """(E, EC) the fuzzy system saw (seed eqs. 10-11), recomputed from the recorded signals."""
    from jumboctl.sim._run import build_run, rule_base

    fz = build_run(sc, "fuzzy").fuzzy
    sign = 1.0 if sc.controller.fuzzy_error == "r-y" else -1.0
    e_s = sign * fz.signal_scale * sc.controller.feedback_gain * (res.r - res.y)
    de = np.diff(e_s, prepend=e_s[0])
    ec = de / sc.controller.dt if fz.ec_mode == "derivative" else de
    fis = rule_base(sc.controller.fuzzy_error)
    (elo, ehi), (clo, chi) = fis.inputs[0].range, fis.inputs[1].range
    return np.clip(fz.ke * e_s, elo, ehi), np.clip(fz.kec * ec, clo, chi)


def mechanism(o: ScenarioOutcome) -> dict[str, Any] | None:
    """Gains of the fuzzy PID during the rise, at rest and after the impact; counterfactuals.

    rise = from the step to the first 90 % crossing (metrics.rise_limits[1]); rise window = from
    the first 10 % to the first 90 % crossing (the rise time's own window); rest = the last
    0.5 s before the impact; impact = from the impact to the recovery (or 1 s). Counterfactual
    rise times: the fuzzy PID with only dKp active (K2 = K3 = 0) and with dKp off (K1 = 0).
    None without a fuzzy run.
    """
    from jumboctl.sim._run import build_run, simulate

    if "fuzzy" not in o.results:
        return None
    sc = o.scenario
    res = o.results["fuzzy"]
    pid = sc.controller.pid
    kp0, ki0, kd0 = float(pid["kp"]), float(pid.get("ki", 0.0)), float(pid.get("kd", 0.0))
    t = res.t
    xn = res.normalised("x")
    t0 = sc.setpoint.t0
    t_d = sc.t_dist if sc.t_dist is not None else float(t[-1])
    hi = sc.metrics.rise_limits[1]
    after = np.nonzero((t >= t0) & (xn >= hi))[0]
    t90 = float(t[after[0]]) if len(after) else math.nan
    rise = (t >= t0) & (t <= t90)
    lo = sc.metrics.rise_limits[0]
    up = np.nonzero((t >= t0) & (xn >= lo))[0]
    t10 = float(t[up[0]]) if len(up) else math.nan
    rise_win = (t >= t10) & (t <= t90)  # the window of the rise time (10 % -> 90 %)
    rest = (t >= t_d - 0.5) & (t < t_d)
    rec = o.metrics["fuzzy"].get("disturbance_settling_time", math.nan)
    imp = (t >= t_d) & (t < t_d + (rec if math.isfinite(rec) else 1.0))
    e, ec = _fuzzy_inputs(res, sc)

    def stat(a: np.ndarray, mask: np.ndarray, fn: Callable[[np.ndarray], Any]) -> float:
        return float(fn(a[mask])) if np.any(mask) else math.nan

    def rel(a: np.ndarray, base: float) -> float:
        return float(np.nanmax(np.abs(a - base)) / base) if base > 0 else math.nan

    out: dict[str, Any] = {
        "kp0": kp0,
        "ki0": ki0,
        "kd0": kd0,
        "t90_s": t90,
        "kp_rise_mean": stat(res.kp, rise, np.mean),
        "kp_rise_max": stat(res.kp, rise, np.max),
        "kp_rise_above_kp0_fraction": stat(res.kp > kp0, rise, np.mean),
        "t10_s": t10,
        "kp_rise_window_mean": stat(res.kp, rise_win, np.mean),
        "kp_rise_window_above_kp0_fraction": stat(res.kp > kp0, rise_win, np.mean),
        "kp_step": float(res.kp[np.nonzero(t >= t0)[0][0]]) if np.any(t >= t0) else math.nan,
        "kp_rest": stat(res.kp, rest, np.mean),
        "kp_impact_max": stat(res.kp, imp, np.max),
        "kp_impact_mean": stat(res.kp, imp, np.mean),
        "ec_rise_min": stat(ec, rise, np.min),
        "e_rise_max": stat(e, rise, np.max),
        "ki_max_rel_change": rel(res.ki, ki0),
        "kd_max_rel_change": rel(res.kd, kd0),
    }
    fz = build_run(sc, "fuzzy").fuzzy
    for g, lo in (("kp", fz.kp_min), ("ki", fz.ki_min), ("kd", fz.kd_min)):
        out[f"{g}_at_floor_fraction"] = float(np.mean(res.column(g) <= lo + 1e-12))
    u_lim = min(abs(float(pid.get("u_min", -math.inf))), abs(float(pid.get("u_max", math.inf))))
    out["u_limit"] = u_lim
    at = np.abs(res.u[rise_win]) >= (1.0 - 1e-6) * u_lim
    out["u_at_limit_rise_fraction_fuzzy"] = float(np.mean(at)) if np.any(rise_win) else math.nan
    for c, r in o.results.items():
        out[f"u_max_abs_{c}"] = float(np.nanmax(np.abs(r.u)))
    only_kp = sc.with_updates({"controller.fuzzy.k2": 0.0, "controller.fuzzy.k3": 0.0})
    no_kp = sc.with_updates({"controller.fuzzy.k1": 0.0})
    for key, variant in (("rise_only_dkp", only_kp), ("rise_without_dkp", no_kp)):
        out[key] = compute_metrics(simulate(variant, "fuzzy"), variant)["rise_time"]
    return {k: _num(v) for k, v in out.items()}


def _save(fig: Any, path: Path, dpi: int = 120) -> Path:
    """A matplotlib Figure written as PNG through atomic_write_bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())


def plot_mechanism(o: ScenarioOutcome, path: Path) -> Path:
    """Kp, Ki, Kd during the step and after the impact; (E, EC) over the dKp surface."""
    from matplotlib.figure import Figure

    from jumboctl.fuzzy.plots import surface_grid
    from jumboctl.sim._run import rule_base

    sc = o.scenario
    res = o.results["fuzzy"]
    mech = o.mechanism or {}
    t = res.t
    t_d = sc.t_dist if sc.t_dist is not None else float(t[-1])
    fig = Figure(figsize=(12.0, 6.6), layout="constrained")
    gs = fig.add_gridspec(3, 3)
    windows = ((sc.setpoint.t0, min(t_d, sc.setpoint.t0 + 2.5)), (t_d - 0.2, min(t_d + 4.0, t[-1])))
    names = (("kp", "Kp", "kp0"), ("ki", "Ki", "ki0"), ("kd", "Kd", "kd0"))
    for col, (lo, hi) in enumerate(windows):
        k = (t >= lo) & (t <= hi)
        for row, (col_name, label, base) in enumerate(names):
            ax = fig.add_subplot(gs[row, col])
            ax.plot(t[k], res.column(col_name)[k], color="tab:red", label=f"{label}(t), fuzzy PID")
            ax.axhline(
                float(mech.get(base) or 0.0),
                color="tab:blue",
                ls="--",
                lw=1.0,
                label=f"{label}0 (PID)",
            )
            if row == 0:
                ax2 = ax.twinx()
                ax2.plot(t[k], res.normalised("x")[k], color="0.5", lw=0.8)
                ax2.set_ylabel("output (/ step)", fontsize=8, color="0.4")
                ax.set_title("during the step" if col == 0 else "after the impact", fontsize=10)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, loc="upper right")
            if row == 2:
                ax.set_xlabel("time (s)")
    fis = rule_base(sc.controller.fuzzy_error)
    x, y, z = surface_grid(fis, (0, 1), 0, n=61)
    ax = fig.add_subplot(gs[:, 2])
    cs = ax.contourf(x, y, z, levels=21, cmap="coolwarm")
    fig.colorbar(cs, ax=ax, label="dKp / K1 (Table 2)")
    e, ec = _fuzzy_inputs(res, sc)
    step = t < t_d
    ax.plot(e[step], ec[step], color="k", lw=1.2, label="step")
    ax.plot(e[~step], ec[~step], color="tab:green", lw=1.2, label="after the impact")
    ax.plot(e[0], ec[0], "ko", ms=4)
    ax.set_xlabel("E")
    ax.set_ylabel("EC")
    ax.set_title("(E, EC) over the dKp surface (e = r - y)", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    fig.suptitle(
        f"{sc.name}: fuzzy PID gains (the speed-up is Kp raised during the rise)", fontsize=11
    )
    return _save(fig, path)


def reproduce(
    outdir: str | Path,
    scenarios: Sequence[str] = DEFAULT_SCENARIOS,
    json_path: str | Path | None = None,
    figures: bool = True,
    progress: Callable[[str], None] | None = None,
    analysis: bool = True,
    inference: str = "exact",
) -> ReproduceOutcome:
    """Run, check and report (see the module docstring); returns the outcome.

    analysis: compute the mechanism (paper scenarios with a fuzzy run), the sensitivity
    table (paper scenarios with a calibration), the other inference, the assumption re-runs
    and (nonlinear paper scenarios) the substep check as well.
    inference: 'exact' (default) or 'table': how every scenario's fuzzy PID infers.
    """
    if inference not in INFERENCES:
        from jumboctl.errors import ParameterError

        raise ParameterError("inference", inference, "'exact' or 'table'")
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _msg: None)
    outcomes: dict[str, ScenarioOutcome] = {}
    for name in scenarios:
        say(f"running {name}")
        o = run_scenario(name, inference)
        if analysis:
            o.alternate = alternate_inference(o)
        if analysis and is_paper(o.scenario.name):
            say(f"analysing {name}")
            o.mechanism = mechanism(o)
            if fitted_names(o.scenario):
                o.sensitivity = sensitivity(o)
            o.assumptions = assumption_sensitivity(o)
            o.substeps = substep_convergence(o)
        outcomes[o.scenario.name if o.scenario.name not in outcomes else name] = o
    result = ReproduceOutcome(outcomes)
    if figures:
        say("drawing figures")
        result.files.extend(_figures(result, out))
    say("writing report")
    result.files.append(atomic_write_text(out / "report.md", render_report(result)))
    if json_path is not None:
        jp = Path(json_path)
        jp.parent.mkdir(parents=True, exist_ok=True)
        doc = json_safe(result.to_json())  # NaN in a diverged run's series -> null
        result.files.append(atomic_write_text(jp, json.dumps(doc, indent=1, allow_nan=False)))
    return result


def featured(result: ReproduceOutcome) -> str | None:
    """The paper scenario drawn as Figure 8: the first that passes, else the one holding most
    checks (the first of equals)."""
    papers = [n for n in result.outcomes if is_paper(n)]
    if not papers:
        return None

    def held(n: str) -> tuple[bool, int]:
        o = result.outcomes[n]
        return o.passed, sum(bool(c["passed"]) for c in o.checks)

    return max(papers, key=held)  # max keeps the first of equal keys


def _figures(result: ReproduceOutcome, out: Path) -> list[Path]:
    from jumboctl.sim.plots import plot_comparison, plot_run

    files: list[Path] = []
    name = featured(result)
    if name is not None:
        paper = result.outcomes[name]
        sc = paper.scenario
        t_d = sc.t_dist if sc.t_dist is not None else sc.duration
        fig = plot_comparison(
            paper.results,
            f"(a) step response: fuzzy PID vs conventional PID (scenario {name})",
            (0.0, t_d),
        )
        files.append(_save(fig, out / "fig8a_step.png"))
        if sc.t_dist is not None:
            fig = plot_comparison(
                paper.results,
                f"(b) impact of a {sc.disturbance.force / 1e3:g} kN external load at "
                f"t = {sc.t_dist:g} s (scenario {name})",
                (max(0.0, sc.t_dist - 0.5), sc.duration),
            )
            files.append(_save(fig, out / "fig8b_impact.png"))
        if "fuzzy" in paper.results:
            fig = plot_run(paper.results["fuzzy"], f"scenario {name}, fuzzy PID: signals")
            files.append(_save(fig, out / "paper_detail.png", dpi=110))
            if paper.mechanism is not None:
                files.append(plot_mechanism(paper, out / "fig8_mechanism.png"))
    for n, o in result.outcomes.items():
        if n == name:
            continue
        sp = o.scenario.setpoint.amplitude * 1e3
        fig = plot_comparison(
            o.results,
            f"{n}: {sp:g} mm step, {o.scenario.disturbance.force / 1e3:g} kN impact",
        )
        files.append(_save(fig, out / f"{n}.png"))
    return files


def _fmt(v: Any, unit: str = "") -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if unit == "%":
        return f"{v:.1f}"
    if unit == "-":
        return f"{v:.3f}"
    return f"{v:.3f}"


def _band_text(sc: Scenario, ctrl: str, metric: str) -> str:
    for c in sc.checks:
        if c.controller == ctrl and c.metric == metric:
            return f"{c.target:g} ± {c.tol:g}"
    for o in sc.orderings:
        if o.metric == metric and ctrl in (o.smaller, o.larger):
            return f"ordering only ({o.smaller} < {o.larger})"
    return "not checked"


def _table(o: ScenarioOutcome) -> list[str]:
    """Paper vs this project per metric; the fuzzy PID with the other inference beside it."""
    sc = o.scenario
    ctrls = list(o.results)
    alt = o.alternate
    head = "| metric | unit |"
    sep = "| --- | --- |"
    for c in ctrls:
        label = "fuzzy PID" if c == "fuzzy" else "PID"
        head += f" paper, {label} | this project, {label} |"
        sep += " --- | --- |"
        if c == "fuzzy" and alt is not None:
            head += f" fuzzy PID, {alt['inference']} |"
            sep += " --- |"
        head += " band |"
        sep += " --- |"
    lines = [head, sep]
    for m in METRIC_NAMES:
        label, unit = METRIC_LABELS[m]
        row = f"| {label} | {unit} |"
        for c in ctrls:
            paper_v = sc.paper.get(c, {}).get(m, "")
            row += f" {_fmt(paper_v, unit)} | {_fmt(o.metrics[c][m], unit)} |"
            if c == "fuzzy" and alt is not None:
                v, b = alt["metrics"][m], o.metrics[c][m]
                d = v - b if math.isfinite(v) and math.isfinite(b) else math.nan
                row += f" {_fmt(v, unit)} ({'n/a' if not math.isfinite(d) else f'{d:+.3g}'}) |"
            row += f" {_band_text(sc, c, m)} |"
        lines.append(row)
    return lines


def _inference_lines(o: ScenarioOutcome) -> list[str]:
    """The main run's inference, and what the other one changes."""
    alt = o.alternate
    if alt is None:
        return []
    sc = o.scenario
    main = inference_label(sc)
    main_held = sum(bool(c["passed"]) for c in o.checks)
    changed = [
        a["text"] + (" pass" if a["passed"] else " FAIL")
        for a, b in zip(alt["checks"], o.checks, strict=True)
        if a["passed"] != b["passed"]
    ]
    how = (
        "the paper's Mamdani system evaluated at every sample, MATLAB evalfis semantics"
        if main == "exact"
        else "a bilinear lookup table of the paper's Mamdani system"
    )
    text = (
        f"Fuzzy inference: **{main}** ({how}); {main_held} of {len(o.checks)} checks hold. "
        f"With the fuzzy PID inferring through the {alt['inference']} instead (the column "
        f"beside it above, Δ in brackets): {alt['held']} of {len(alt['checks'])} hold"
        + (f"; changed: {'; '.join(changed)}." if changed else ", the same checks.")
        + f" The {alt['lut_points']}×{alt['lut_points']} table's largest error per output "
        f"(fuzzy units) is {', '.join(f'{v:.3g}' for v in alt['lut_error'])} for ΔKp, ΔKi, "
        f"ΔKd: on the gains K1 × {alt['lut_error'][0]:.3g} = "
        f"{alt['k'][0] * alt['lut_error'][0]:.3g} on Kp, "
        f"{alt['k'][1] * alt['lut_error'][1]:.3g} on Ki, {alt['k'][2] * alt['lut_error'][2]:.3g} "
        "on Kd."
    )
    return ["", text]


def _ringing_lines(o: ScenarioOutcome) -> list[str]:
    """Sustained ringing after the step and after the impact, per controller."""
    from jumboctl.sim._analysis import RIPPLE_DELAY

    parts = []
    worst = 0.0
    for c, m in o.metrics.items():
        a, b = m.get("ripple_step_pp", math.nan), m.get("ripple_impact_pp", math.nan)
        worst = max(worst, a if math.isfinite(a) else math.inf, b if math.isfinite(b) else 0.0)
        label = "fuzzy PID" if c == "fuzzy" else "PID"
        parts.append(f"{label} {100 * a:.3g} % after the step, {100 * b:.3g} % after the impact")
    verdict = "no sustained ringing" if worst < RING_LIMIT else "**it rings**"
    return [
        "",
        f"Ringing (largest peak-to-peak between consecutive extrema of the output from "
        f"{RIPPLE_DELAY:g} s after the step and after the impact, % of the step; limit "
        f"{100 * RING_LIMIT:g} %): {'; '.join(parts)}: {verdict}.",
    ]


def tail_rate(res: SimResult, sc: Scenario, span: float = 0.5) -> float:
    """Decay rate (1/s) of |output - 1| over the span s before it last leaves the recovery band
    after the impact: -d ln|x_n - 1| / dt (NaN without an impact or a band exit)."""
    if sc.t_dist is None:
        return math.nan
    xn, t = res.normalised(sc.metrics.signal), res.t
    k = np.nonzero((t >= sc.t_dist) & (np.abs(xn - 1.0) > sc.metrics.disturbance_band))[0]
    if len(k) == 0:
        return math.nan
    i = int(k[-1])
    j = int(np.searchsorted(t, t[i] - span))
    if t[j] < sc.t_dist or j >= i:
        return math.nan
    a, b = abs(xn[j] - 1.0), abs(xn[i] - 1.0)
    return float(math.log(a / b) / (t[i] - t[j])) if a > 0.0 and b > 0.0 else math.nan


def _tail_lines(o: ScenarioOutcome) -> list[str]:
    """How steeply each recovery leaves its band: the conditioning of the recovery time."""
    sc = o.scenario
    if sc.t_dist is None:
        return []
    band = sc.metrics.disturbance_band
    parts = []
    for c, m in o.metrics.items():
        slope = m.get("disturbance_exit_slope", math.nan)
        rate = tail_rate(o.results[c], sc)
        label = "fuzzy PID" if c == "fuzzy" else "PID"
        if not (math.isfinite(slope) and slope > 0.0):
            parts.append(f"{label}: no band exit")
            continue
        parts.append(
            f"{label} {100 * slope:.3g} %/s (tail decay rate {rate:.3g} 1/s over the 0.5 s "
            f"before; 0.1 % of the step in the tail moves its recovery by {0.001 / slope:.2g} s)"
        )
    extra = ""
    if sc.plant.model == "linear" and "pid" in sc.controllers:
        pid = sc.controller.pid
        extra = (
            f" The slow mode of both loops: the leakage pole a = {sc.plant.linear['leak_pole']:.3g}"
            f" 1/s and the PI zero Ki0/Kp0 = {float(pid['ki']) / float(pid['kp']):.3g} 1/s (the "
            "fuzzy PID's Ki stays near Ki0: Table 2's ΔKi is small near zero error, K2 = 0.5)."
        )
    return [
        "",
        f"Recovery tails: slope where the output last leaves the {100 * band:g} % band after "
        f"the impact: {'; '.join(parts)}.{extra}",
    ]


def _assumptions(o: ScenarioOutcome) -> list[str]:
    """Assumptions of one scenario: stated ones from the file, then generated from the models."""
    from jumboctl.sim._run import build_run

    sc = o.scenario
    lines = [f"- {a}" for a in sc.assumptions]
    setup = build_run(sc, "fuzzy" if "fuzzy" in sc.controllers else sc.controllers[0])
    j = setup.joint
    fitted = set(sc.calibration.get("fitted", []))

    def mark(key: str) -> str:
        return " **[fitted]**" if key in fitted else ""

    if sc.plant.model == "linear":
        lines.append(_linear_line(sc, j, mark))
    else:
        lines.append(_nonlinear_line(sc, j, mark))
    lines += _assumptions_rest(o, setup, mark)
    return lines


def _linear_line(sc: Scenario, j: Any, mark: Callable[[str], str]) -> str:
    """The assumption line describing the linear plant (values from the scenario)."""
    from jumboctl.sim._linear_plant import linear_params

    lp = linear_params(sc)
    return (
        "- Plant: Merritt's linear valve-controlled cylinder with a leakage pole "
        "(jumboctl.sim._linear_plant): X = [Kv·Xv + c·(1 + s/(k_h·c))·F] / ((s + a)·"
        f"(s²/ωh² + 2ζh·s/ωh + 1)) with Kv = Ka·Kq/A = {lp.velocity_gain:.4g} m/s per unit"
        f"{mark('plant.linear.velocity_gain')}, ωh = {lp.omega_h:.4g} rad/s"
        f"{mark('plant.linear.omega_h')}, ζh = {lp.zeta_h:.4g}{mark('plant.linear.zeta_h')}, "
        f"leakage pole a = {lp.leak_pole:.4g} 1/s{mark('plant.linear.leak_pole')}, load "
        f"compliance c = Kce/A² = {lp.compliance:.4g} m/(N·s){mark('plant.linear.compliance')}, "
        f"equivalent mass {lp.mass:.4g} kg{mark('plant.linear.mass')} (hydraulic stiffness "
        f"k_h = {lp.hydraulic_stiffness:.4g} N/m); spool lag {j.valve.omega:g} rad/s / ζ "
        f"{j.valve.zeta:g} from `{sc.plant.joint}`; exact zero-order-hold discretisation per "
        f"{sc.controller.dt * 1e3:g} ms sample. Start at x0 = {sc.plant.x0:g} m at rest."
    )


def _nonlinear_line(sc: Scenario, j: Any, mark: Callable[[str], str]) -> str:
    """The assumption line describing the nonlinear joint."""
    cyl = j.cylinder
    return (
        f"- Plant `{sc.plant.joint}` (jumboctl.hydraulics nonlinear valve-controlled "
        f"differential cylinder): bore {cyl.bore * 1e3:.1f} mm{mark('joint.cylinder.bore')}, rod "
        f"{cyl.rod * 1e3:.1f} mm, stroke {cyl.stroke:g} m, dead volume "
        f"{cyl.dead_volume_a * 1e3:.3g} L per side{mark('joint.cylinder.dead_volume')}, internal "
        f"leakage {cyl.leakage_internal:.3g} m³/(s·Pa){mark('joint.cylinder.leakage_internal')}; "
        f"valve {j.valve.q_nominal * 6e4:.3g} L/min per edge at "
        f"{j.valve.dp_nominal / 1e5:g} bar{mark('joint.valve.q_nominal')}, overlap "
        f"{j.valve.overlap_pa:g}, hysteresis {j.valve.hysteresis:g}, spool "
        f"{j.valve.omega:g} rad/s / ζ {j.valve.zeta:g}; amplifier gain {j.amplifier.gain:g} "
        f"spool per command unit{mark('joint.amplifier.gain')}; oil βe "
        f"{j.oil.bulk_modulus / 1e6:g} MPa; supply "
        f"{j.supply.p_supply / 1e6:g} MPa; equivalent mass {j.load.mass:.4g} kg"
        f"{mark('joint.load.mass')}; static load {j.load.f_static:g} N; viscous friction "
        f"{j.friction.viscous:.4g} N·s/m{mark('joint.friction.viscous')}, Coulomb "
        f"{j.friction.coulomb:g} N; load spring on the rod K = {sc.plant.load_stiffness:.4g} N/m"
        f"{mark('plant.load_stiffness')} (Merritt's load model A·pL = m·a + B·v + K·x + F). "
        f"Start at x0 = {sc.plant.x0:g} m with balanced pressures; "
        f"{sc.plant.n_sub} plant substeps per controller sample."
    )


def _assumptions_rest(o: ScenarioOutcome, setup: Any, mark: Callable[[str], str]) -> list[str]:
    """Assumption lines on gains, feedback, fuzzy system, disturbance, metrics, sensors."""
    sc = o.scenario
    lines: list[str] = []
    pid = setup.pid
    lines.append(
        f"- Base gains (shared by both controllers): Kp0 = {pid.kp:.4g}{mark('controller.pid.kp')}"
        f", Ki0 = {pid.ki:.4g} 1/s{mark('controller.pid.ki')}, Kd0 = {pid.kd:.4g} s"
        f"{mark('controller.pid.kd')}; derivative filter Tf = {pid.tf:g} s "
        f"({pid.derivative}); output limits [{pid.u_min:g}, {pid.u_max:g}]; anti-windup "
        f"{pid.anti_windup}; setpoint weights b = {pid.b:g}, c = {pid.c:g}; sample time "
        f"{pid.ts * 1e3:g} ms."
    )
    lines.append(
        f"- Feedback gain Kf = {sc.controller.feedback_gain:.6g} controller units per m "
        f"(seed Figure 4); the controllers see Kf·r and Kf·y"
        + (
            " (the unit-normalised position)."
            if abs(sc.controller.feedback_gain * sc.x_ref - 1.0) < 1e-4
            else "."
        )
    )
    fz = setup.fuzzy
    if fz is not None:
        fis = setup_fis()
        e_var, ec_var = fis.inputs
        lines.append(
            f"- Fuzzy correction (seed eqs. 4-6): K = K0 + ΔK with ΔKp = K1·u_p, ΔKi = K2·u_i, "
            f"ΔKd = K3·u_d, K1 = {fz.k1:g}, K2 = {fz.k2:g}, K3 = {fz.k3:g} "
            f"(gain update '{fz.gain_update}'; fixed base plus correction, not accumulating); "
            f"gains clipped to Kp ∈ [{fz.kp_min:g}, {fz.kp_max:g}], Ki ∈ [{fz.ki_min:g}, "
            f"{fz.ki_max:g}], Kd ∈ [{fz.kd_min:g}, {fz.kd_max:g}]."
        )
        lines.append(
            f"- Quantisation (eqs. 10-11): E = sat(Ke·s·e), EC = sat(Kec·s·ec) with Ke = "
            f"{fz.ke:g}, Kec = {fz.kec:g}, s = signal_scale = {fz.signal_scale:g}"
            f"{mark('controller.fuzzy.signal_scale')} (the unit of e for Ke: e·s, where e = "
            f"Kf·({'y - r' if sc.controller.fuzzy_error == 'y-r' else 'r - y'}) for the fuzzy "
            f"inputs{mark('controller.fuzzy_error')}; the PID law always uses r - y); ec = "
            + (
                "de/dt by the backward difference over one sample"
                if fz.ec_mode == "derivative"
                else "the per-sample difference e(k) - e(k-1)"
            )
            + f"; saturation to the universes e ∈ {list(e_var.range)}, ec ∈ "
            f"{list(ec_var.range)}; so the basic domain of e is ±{e_var.range[1] / fz.ke:g} "
            f"units of e·s"
            + (
                f", i.e. ±{100 * e_var.range[1] / (fz.ke * fz.signal_scale):.3g} % of the step "
                "(beyond it E saturates)."
                if abs(sc.controller.feedback_gain * sc.x_ref - 1.0) < 1e-4
                else "."
            )
        )
        lines.append(
            f"- Rule base: seed Table 2 (49 rules), {len(e_var.mfs)} Gaussian MFs on e and ec, "
            f"{len(fis.outputs[0].mfs)} triangular MFs on each output, all universes "
            f"{list(fis.outputs[0].range)} with evenly spaced MFs (jumboctl.fuzzy.paper); "
            f"Mamdani min/max/min/max/centroid."
            + (
                f" Inference through a {fz.lut_points}×{fz.lut_points} bilinear lookup table "
                f"of the exact FIS (largest table error per output: "
                f"{', '.join(f'{v:.3g}' for v in lut_error(fz.lut_points))} in fuzzy units, "
                f"i.e. at most ±{fz.k1 * lut_error(fz.lut_points)[0]:.3g} on Kp, "
                f"±{fz.k2 * lut_error(fz.lut_points)[1]:.3g} on Ki, "
                f"±{fz.k3 * lut_error(fz.lut_points)[2]:.3g} on Kd)."
                if fz.use_lookup_table
                else f" Exact inference with {fz.num_sample_points} output samples."
            )
        )
    d = sc.disturbance
    if d.kind != "none":
        lines.append(
            f"- Disturbance: a {d.kind} force of {d.force:g} N on the piston rod at t = "
            f"{d.t0:g} s (+ pushes the rod outward, in the direction of the step, so the output "
            f"rises above 1 as in Figure 8b); it enters the plant's force balance "
            f"m·a = A1·pA - A2·pB - friction + F."
        )
    signal = "true position x" if sc.metrics.signal == "x" else "measured position y"
    lines.append(
        f"- Normalisation: output = (x - x0)/x_ref with x_ref = the step height "
        f"{sc.x_ref * 1e3:g} mm{mark('setpoint.amplitude')}; metrics on the {signal}"
        f" (stepinfo with yinit = x0, yfinal = the setpoint); rise {sc.metrics.rise_limits[0]:g}-"
        f"{sc.metrics.rise_limits[1]:g}; settling band {sc.metrics.settling_threshold:g} of the "
        f"step; impact recovery band {sc.metrics.disturbance_band:g}·x_ref, measured from the "
        f"impact; steady-state error averaged over the last 0.5 s before the impact."
    )
    sx = setup.sensor_x
    lines.append(
        f"- Sensors in the loop: draw-wire {sx.range_min:g}-{sx.range_max:g} m, {sx.output}, "
        f"{sx.adc_bits}-bit ADC (0 = ideal), noise {sx.noise_std * 1e3:g} mm std; pressure "
        f"transducers on both chambers (recorded, not fed back)."
    )
    return lines


def setup_fis():
    """The paper's FIS (jumboctl.fuzzy.paper)."""
    from jumboctl.fuzzy.paper import paper_fuzzy_pid

    return paper_fuzzy_pid()


def lut_error(points: int) -> list[float]:
    """Reported error bound of the lookup table per output (fuzzy units: dKp, dKi, dKd)."""
    return list(_lut_error(points))


@functools.lru_cache(maxsize=4)
def _lut_error(points: int) -> tuple[float, ...]:
    from jumboctl.control._fuzzy_pid import to_lookup_table

    err = np.broadcast_to(np.asarray(to_lookup_table(setup_fis(), points).max_error), (3,))
    return tuple(float(v) for v in err)


def _unbanded(sc: Scenario) -> str:
    """The metrics of a scenario without a tolerance band (noting those checked by ordering)."""
    banded = {(c.controller, c.metric) for c in sc.checks}
    ordered = {o.metric for o in sc.orderings}
    items = []
    for m in METRIC_NAMES:
        free = [c for c in sc.controllers if (c, m) not in banded]
        if free:
            how = " (only their ordering is checked)" if m in ordered else ""
            items.append(f"{m} of {' and '.join(free)}{how}")
    return "; ".join(items) if items else "none of the metrics"


CORRECTION = (
    "**Correction (issue 15).** Earlier versions of this report and of the README said that the "
    "conventional PID's 1 s rise could not be reached with one set of base gains shared by both "
    "controllers and e = r - y, because Table 2 'lowers Kp while the error is large' so that the "
    "fuzzy PID would need a larger Ki0 than a 1 s PID rise allows. That statement was wrong. "
    "Table 2 lowers Kp only near EC = 0 (at E = {e_ref:g}, dKp/K1 is {dkp_ec}); during a rise "
    "under e = r - y, EC is strongly negative and the fuzzy correction raises Kp (see Mechanism). "
    "What the earlier search missed: it bounded Kp0 <= 10 V per unit error (to keep a fixed "
    "0.1 /V amplifier out of saturation on the unit step, so K1 = 60 dwarfed Kp0 and the "
    "correction clipped Kp at its floor), it searched the gains on linear scales, it found "
    "signal_scale near 20 (the region lies near 60-100 and above), it kept the PID rise out "
    "of its objective (later only as 1.0 +/- 0.5 s), and it did not try a plant with a "
    "leakage pole in place of the integrator. The calibration before the one that holds every "
    "band (10 of 11, PID rise 0.83 s) then searched only x/÷ 2 boxes around signal_scale 19, "
    "Kp0 32 and a = 0.13 1/s; the point holding every band lies outside them (see the "
    "calibration history of `paper_linear`) and was found by fitting the PID's bands alone "
    "first, then the fuzzy PID's authority (the velocity gain scaled against the base gains, "
    "which leaves the PID unchanged) and signal_scale, then all values together."
)


def _dkp_row(e_ref: float = 0.82, ecs: Sequence[float] = (0.0, -1.0, -2.0, -3.0)) -> str:
    """dKp/K1 of Table 2 at E = e_ref for several EC (computed from the FIS)."""
    from jumboctl.fuzzy import evaluate

    fis = setup_fis()
    vals = evaluate(fis, np.array([[e_ref, ec] for ec in ecs]))[:, 0]
    return ", ".join(f"{v:+.2f} at EC = {ec:g}" for v, ec in zip(vals, ecs, strict=True))


def _mechanism_lines(name: str, o: ScenarioOutcome) -> list[str]:
    """The mechanism paragraph, from the recorded gains of the fuzzy run."""
    m = o.mechanism
    if not m:
        return []
    kp0 = m["kp0"]
    mean, peak, rest = m["kp_rise_mean"], m["kp_rise_max"], m["kp_rest"]
    raised = mean is not None and kp0 > 0 and mean > kp0
    pid_rise = o.metrics.get("pid", {}).get("rise_time", math.nan)
    verdict = (
        "**The fuzzy PID's advantage comes from Kp raised during the rise.**"
        if raised
        else "**Here Kp is not raised during the rise: the statement that the fuzzy PID's "
        "advantage comes from a raised Kp does not hold for this scenario.**"
    )

    def f(v: Any, fmt: str = ".3g") -> str:
        return "n/a" if v is None else format(v, fmt)

    def pct(v: Any) -> Any:
        return None if v is None else 100.0 * v

    ki_rel = m["ki_max_rel_change"]
    ki_note = (
        "K2 = 0.5 is small against Ki0"
        if ki_rel is not None and ki_rel < 0.1
        else "K2 = 0.5 is not small against this Ki0; the counterfactual runs below show that "
        "the faster rise does not come from Ki"
    )

    return [
        f"### Mechanism (`{name}`)",
        "",
        verdict
        + f" Between the step and the 90 % crossing (t = {f(m['t90_s'])} s) the fuzzy PID's Kp "
        f"averages {f(mean)} ({f(mean / kp0 if mean is not None else None)} × Kp0 = {kp0:.3g}) "
        f"and peaks at {f(peak)} ({f(peak / kp0 if peak is not None else None)} × Kp0): EC falls "
        f"to {f(m['ec_rise_min'])} while E is at most {f(m['e_rise_max'])}, and Kp is above Kp0 "
        f"for {f(pct(m['kp_rise_above_kp0_fraction']))} % of that time (at the step itself, with E "
        f"large and EC near 0, Table 2 lowers Kp to {f(m.get('kp_step'))}). Over the rise time's "
        f"own window (10 % to 90 %, t = {f(m.get('t10_s'))} to {f(m['t90_s'])} s) Kp averages "
        f"{f(m.get('kp_rise_window_mean'))} "
        f"({f(m['kp_rise_window_mean'] / kp0 if m.get('kp_rise_window_mean') else None)} × "
        f"Kp0) and is above Kp0 for {f(pct(m.get('kp_rise_window_above_kp0_fraction')))} % of "
        f"it. At rest Kp is {f(rest)}; "
        f"after the impact it peaks at "
        f"{f(m['kp_impact_max'])} (mean {f(m['kp_impact_mean'])} until the recovery). Ki moves "
        f"by at most {f(pct(m['ki_max_rel_change']))} % "
        f"of Ki0 = {m['ki0']:.3g} ({ki_note}), Kd by at most "
        f"{f(pct(m['kd_max_rel_change']))} % of "
        f"Kd0 = {m['kd0']:.3g}; the gains sit at their floors (kp_min, ki_min, kd_min) for "
        f"{f(pct(m.get('kp_at_floor_fraction')))} %, {f(pct(m.get('ki_at_floor_fraction')))} % "
        f"and {f(pct(m.get('kd_at_floor_fraction')))} % of the run. The largest |u| is "
        f"{f(m.get('u_max_abs_fuzzy'))} (fuzzy PID) against {f(m.get('u_max_abs_pid'))} (PID), "
        f"output limit ±{f(m.get('u_limit'))}; over the rise window the fuzzy PID's command "
        f"is at the limit {f(pct(m.get('u_at_limit_rise_fraction_fuzzy')))} % of the time. "
        "Counterfactual runs of the same scenario: with only dKp active "
        f"(K2 = K3 = 0) the fuzzy rise is {f(m['rise_only_dkp'])} s; with dKp off (K1 = 0) it is "
        f"{f(m['rise_without_dkp'])} s (conventional PID: {f(pid_rise)} s)"
        + (
            "; dKp alone gives the whole speed-up, while the Ki and Kd corrections (Kd lowered "
            "toward its floor) account for part of it when dKp is off. See "
            if m["rise_without_dkp"] is not None
            and math.isfinite(pid_rise)
            and m["rise_without_dkp"] < 0.9 * pid_rise
            else ". See "
        )
        + "fig8_mechanism.png: Kp(t), Ki(t), Kd(t) during the step and after the impact, and the "
        "(E, EC) trajectory drawn over the dKp surface.",
        "",
    ]


_SENS_METRICS = (
    ("rise_time", "rise"),
    ("settling_time", "settle"),
    ("steady_state_error", "e_ss"),
    ("disturbance_peak", "peak"),
    ("disturbance_settling_time", "recov."),
    ("overshoot_pct", "OS %"),
)


def _sensitivity_lines(name: str, o: ScenarioOutcome) -> list[str]:
    """The +-5 % sensitivity table and a plain statement of how narrow the region is."""
    rows = o.sensitivity
    if not rows:
        return []
    ctrls = [c for c in ("fuzzy", "pid") if c in o.metrics]
    head = "| fitted value | change |"
    sep = "| --- | --- |"
    for _, lab in _SENS_METRICS:
        for c in ctrls:
            head += f" Δ{lab} {'F' if c == 'fuzzy' else 'P'} |"
            sep += " --- |"
    head += " band shift | checks failing |"
    sep += " --- | --- |"
    lines = [
        f"### Sensitivity (`{name}`): every metric after ±{SENSITIVITY_STEP * 100:g} % in each "
        "fitted value",
        "",
        "Δ = metric after the change minus the calibrated metric (F fuzzy PID, P PID; rise, "
        "settling and recovery in s, e_ss and peak in units of the step, overshoot in %). Band "
        "shift = the largest |Δ| / tol over the bands (1 = a whole half-width).",
        "",
        head,
        sep,
    ]
    base_failed = {c["text"].split(" = ")[0] for c in o.checks if not c["passed"]}
    broken = 0
    shifts: list[tuple[float, str]] = []
    for r in rows:
        sign = "+" if r["change"] > 0 else "−"
        line = f"| `{r['parameter']}` | {sign}{abs(r['change']) * 100:g} % |"
        if "error" in r:
            lines.append(
                line + " " + " |" * (len(_SENS_METRICS) * len(ctrls)) + f" n/a | {r['error']} |"
            )
            broken += 1
            continue
        for m, _ in _SENS_METRICS:
            for c in ctrls:
                v, b = r["metrics"][c][m], o.metrics[c][m]
                line += " n/a |" if v is None or not math.isfinite(b) else f" {v - b:+.3g} |"
        shift = r["band_shift"]
        shifts.append((math.inf if shift is None else shift, f"{r['parameter']} {sign}"))
        newly = {t.split(" = ")[0] for t in r["failed"]} - base_failed
        broken += bool(newly)
        shown = "undetermined" if shift is None else _fmt(shift)
        line += f" {shown} | {len(r['failed'])} |"
        lines.append(line)
    worst = sorted(shifts, reverse=True)[:3]
    n = len(rows)
    undetermined = [lab for v, lab in shifts if not math.isfinite(v)]
    pre = (
        f"The calibrated point itself fails {len(base_failed)} check(s); counted below are "
        "changes that break another. "
        if base_failed
        else ""
    )
    if broken == n:
        verdict = pre + "The result holds only at one point: every ±5 % change breaks a band."
    elif broken > 0:
        verdict = pre + (
            f"The region is narrow: {broken} of {n} single ±5 % changes break at least one band"
            + (
                f" (it is not a single point: the other {n - broken} keep every band)."
                if not base_failed
                else f" (the other {n - broken} break no further band)."
            )
        )
    else:
        verdict = pre + f"No single ±5 % change breaks a band ({n} tried)."
    if undetermined:
        verdict += (
            f" After {', '.join(undetermined)} a metric cannot be determined at all (the run no "
            "longer settles into a band it must reach: undetermined band shift)."
        )
    lines += [
        "",
        verdict
        + " Largest band shifts: "
        + ", ".join(
            f"{lab} ({'undetermined' if not math.isfinite(v) else _fmt(v)})" for v, lab in worst
        )
        + ".",
        "",
    ]
    return lines


_ASSUMPTION_LABELS = {
    "controller.fuzzy.kp_min": "floor on the fuzzy Kp (kp_min; -inf = none)",
    "controller.fuzzy.ki_min": "floor on the fuzzy Ki (ki_min)",
    "controller.fuzzy.kd_min": "floor on the fuzzy Kd (kd_min)",
    "controller.pid.u_max": "output limit ±u_max of both controllers",
    "metrics.disturbance_band": "recovery band (/ step)",
    "metrics.settling_threshold": "settling band (/ step)",
    "controller.fuzzy.signal_scale": "signal_scale (unit of e for Ke)",
}


def _assumption_lines(name: str, o: ScenarioOutcome) -> list[str]:
    """The re-runs of the scenario's named assumptions (assumption_values)."""
    rows = o.assumptions
    if not rows:
        return []
    ctrls = [c for c in ("fuzzy", "pid") if c in o.metrics]
    head = "| assumption | value (scenario's) | checks held |"
    sep = "| --- | --- | --- |"
    for _m, lab in (
        ("rise_time", "rise"),
        ("overshoot_pct", "OS %"),
        ("disturbance_settling_time", "recov."),
    ):
        for c in ctrls:
            head += f" {lab} {'F' if c == 'fuzzy' else 'P'} |"
            sep += " --- |"
    head += " failing |"
    sep += " --- |"
    lines = [
        f"### Named assumptions (`{name}`): every check with each alternative value",
        "",
        "Each row changes one named value of the scenario (`assumption_values`), everything else "
        f"as calibrated; at the scenario's own values {o.bands_held}.",
        "",
        head,
        sep,
    ]
    for r in rows:
        val = _fmt_value(r["value"])
        if r["factor"] is not None:
            val = f"{r['factor']:g} × = {val}"
        line = (
            f"| {_ASSUMPTION_LABELS.get(r['key'], r['key'])} | {val} "
            f"({_fmt_value(r['scenario_value'])}) | {r['held']} of {r['of']} |"
        )
        for m in ("rise_time", "overshoot_pct", "disturbance_settling_time"):
            for c in ctrls:
                line += f" {_fmt(r['metrics'][c][m])} |"
        line += f" {'; '.join(r['failed']) if r['failed'] else '–'} |"
        lines.append(line)
    lines.append("")
    return lines


def _fmt_value(v: float) -> str:
    return "−inf" if v == -math.inf else ("inf" if v == math.inf else f"{v:.4g}")


def _substep_lines(name: str, o: ScenarioOutcome) -> list[str]:
    """Nonlinear plant: the metrics at twice the substeps."""
    s = o.substeps
    if not s:
        return []
    conv = s["max_relative_change"] <= 0.01
    return [
        f"### Substeps (`{name}`)",
        "",
        f"At {s['n_sub_doubled']} plant substeps per sample instead of {s['n_sub']}, the largest "
        f"relative change of any metric is {100 * s['max_relative_change']:.3g} % "
        f"({s['largest_change']}); {s['held']} of {s['of']} checks hold there. "
        + (
            "The metrics are converged (≤ 1 %)."
            if conv
            else "**The metrics are not converged at this substep count (> 1 %).**"
        ),
        "",
    ]


def _summary(result: ReproduceOutcome) -> list[str]:
    """Which bands hold in which scenario (one column per scenario)."""
    names = list(result.outcomes)
    lines = ["| check | " + " | ".join(f"`{n}`" for n in names) + " |"]
    lines.append("| --- |" + " --- |" * len(names))
    keys: list[str] = []
    cells: dict[tuple[str, str], str] = {}
    for n, o in result.outcomes.items():
        for c in o.checks:
            if c["kind"] == "band":
                key = f"{c['metric']} ({c['controller']}) in {c['target']:g} ± {c['tol']:.3g}"
                val = _fmt(c["value"])
            else:
                key = f"{c['metric']}: {c['smaller']} < {c['larger']}"
                val = f"{_fmt(c['value'])} < {_fmt(c['other'])}"
            if key not in keys:
                keys.append(key)
            cells[(key, n)] = f"{val} {'pass' if c['passed'] else '**FAIL**'}"
    for key in keys:
        lines.append(f"| {key} | " + " | ".join(cells.get((key, n), "–") for n in names) + " |")
    lines.append(
        "| **all** | " + " | ".join(f"{result.outcomes[n].bands_held}" for n in names) + " |"
    )
    return lines


def render_report(result: ReproduceOutcome) -> str:
    """The markdown report (summary, tables, checks, mechanism, sensitivity, assumptions)."""
    lines = ["# jumboctl reproduce: seed paper section 3 (Figure 8)", ""]
    status = "PASSED" if result.passed else "FAILED"
    papers = [n for n in result.outcomes if is_paper(n)]
    held = [n for n in papers if result.outcomes[n].passed]
    lines += [
        f"Overall: **{status}** (every band and ordering must hold in at least one paper "
        "scenario, and in every other scenario). "
        + (
            f"Paper scenarios with every band held: {', '.join(f'`{n}`' for n in held)}; "
            if held
            else "No paper scenario holds every band; "
        )
        + (
            "not all: " + ", ".join(f"`{n}`" for n in papers if n not in held) + "."
            if len(held) < len(papers)
            else "that is all of them."
        ),
        "",
        "Paper values are those stated in the seed paper's section 3 and abstract; every value "
        "of this project is computed from the simulated signals (jumboctl.metrics).",
        "",
        "## Which bands hold, per scenario",
        "",
    ]
    lines += _summary(result)
    lines += ["", CORRECTION.format(e_ref=0.82, dkp_ec=_dkp_row()), ""]
    for name, o in result.outcomes.items():
        sc = o.scenario
        lines += [f"## Scenario `{name}`", "", sc.description, ""]
        lines += [f"Plant model: {sc.plant.model}. Checks: {o.bands_held}.", ""]
        lines += _table(o)
        if "fuzzy" in o.results or "pid" in o.results:
            us = ", ".join(f"{c} {float(np.nanmax(np.abs(r.u))):.3g}" for c, r in o.results.items())
            lines += ["", f"Largest |u| (controller output): {us}."]
        lines += _inference_lines(o)
        lines += _ringing_lines(o)
        lines += _tail_lines(o)
        lines += ["", "Checks:", ""]
        for c in o.checks:
            mark = "pass" if c["passed"] else "**FAIL**"
            lines.append(f"- {mark}: {c['text']}")
        if sc.calibration:
            cal = sc.calibration
            lines += [
                "",
                f"Calibration: fitted by `{cal.get('command', cal.get('fitted_by', '?'))}` "
                f"({cal.get('method', '')}, {cal.get('evaluations', '?')} evaluations, objective "
                f"value {cal.get('objective_value', '?')}, code {cal.get('code_commit', '?')}); "
                f"objective: {cal.get('objective', '')}. "
                f"Fitted: {', '.join(str(k) for k in cal.get('fitted', []))} (derived: "
                f"{_DERIVED_NOTE}). The objective "
                "targeted the bands and orderings listed under Checks; what followed from the "
                f"fit without being targeted by a band: {_unbanded(sc)}, the exact positions "
                "inside the bands, the time series, and every number of the other scenarios.",
            ]
        lines.append("")
        lines += _mechanism_lines(name, o)
        lines += _sensitivity_lines(name, o)
        lines += _assumption_lines(name, o)
        lines += _substep_lines(name, o)
        lines += ["Assumptions:", ""]
        lines += _assumptions(o)
        lines.append("")
    lines += ["## Figures", ""]
    name = featured(result)
    if name is not None:
        lines.append(f"Figure 8 and the mechanism are drawn for scenario `{name}`.")
        lines.append("")
        for f in ("fig8a_step.png", "fig8b_impact.png", "fig8_mechanism.png", "paper_detail.png"):
            lines.append(f"![{f}]({f})")
    for n in result.outcomes:
        if n != name:
            lines.append(f"![{n}]({n}.png)")
    lines.append("")
    return "\n".join(lines)
