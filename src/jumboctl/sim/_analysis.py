"""Metrics of a closed-loop run, computed from the simulated signals with jumboctl.metrics.

Definitions (all from the scenario's step at t_s = setpoint.t0 with height h = x_ref and the
disturbance at t_d; signal = the true piston position x, or the measured y if metrics.signal
says so; x0 the start position, r_end = x0 + h the held setpoint):

- step window: samples with t_s <= t < t_d (the whole run without a disturbance); times are
  measured from t_s.
- rise_time, overshoot_pct, settling_time: MATLAB stepinfo (jumboctl.metrics.stepinfo) on the
  step window with yinit = x0 and yfinal = r_end (the setpoint, not the last sample, so an
  unfinished step shows as a longer settling time instead of being hidden), band
  metrics.settling_threshold; overshoot in percent of h.
- steady_state_error: (r_end - mean of the signal over the last 0.5 s of the step window) / h
  (dimensionless, normalised by the step; jumboctl.metrics.steady_state_error with a window).
- disturbance_peak: the signal at the largest |signal - r_end| after t_d, normalised
  (signal - x0) / h (jumboctl.metrics.disturbance_info, peak_normalized; the paper's "1.13").
- disturbance_settling_time: time from t_d after which |signal - r_end| <= band * h holds to the
  end of the run (disturbance_info.recovery_time; band = metrics.disturbance_band).

- ripple_step_pp, ripple_impact_pp (extras): sustained ringing, as a fraction of the step:
  the largest difference between consecutive local extrema of the normalised signal from
  RIPPLE_DELAY = 1.5 s after the step to the impact, and from 1.5 s after the impact to the end
  (0 when the signal has fewer than two extrema there: a monotone settle does not ring).
- disturbance_exit_slope (extra): |d(signal - x0)/h / dt| (1/s) where the signal last leaves
  the recovery band after t_d, over +-EXIT_HALF_WINDOW; inf when it never leaves the band. It
  conditions disturbance_settling_time: a change of the tail by d (fraction of the step) moves
  the recovery by about d / slope (0.1 % at 0.4 %/s: 0.25 s).

A metric that cannot be determined (never crossed, never settled) is NaN.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from jumboctl.sim._result import SimResult
from jumboctl.sim._scenario import METRIC_NAMES, Scenario

SSE_WINDOW = 0.5  # s, averaging window of the steady-state error
RIPPLE_DELAY = 1.5  # s after the step / the impact from which ringing counts as sustained
EXIT_HALF_WINDOW = 0.05  # s, half the window of disturbance_exit_slope


def ripple_pp(xn: np.ndarray) -> float:
    """Largest |difference| between consecutive local extrema of xn (0 with fewer than two).

    A peak-to-peak ripple that ignores a monotone trend (a slow settle has no extremum).
    """
    if len(xn) < 3 or not np.all(np.isfinite(xn)):
        return math.nan if len(xn) and not np.all(np.isfinite(xn)) else 0.0
    d = np.diff(xn)
    nz = np.nonzero(d)[0]
    if len(nz) < 2:
        return 0.0
    sgn = np.sign(d[nz])
    turns = nz[1:][sgn[1:] != sgn[:-1]]  # index of each extremum (first sample after the turn)
    if len(turns) < 2:
        return 0.0
    return float(np.max(np.abs(np.diff(xn[turns]))))


def compute_metrics(result: SimResult, scenario: Scenario) -> dict[str, float]:
    """The six metrics of the module docstring plus extras (absolute deviations in m, IAE)."""
    from jumboctl.metrics import disturbance_info, iae, steady_state_error, stepinfo

    sc = scenario
    sig = result.column(sc.metrics.signal)
    t = result.t
    x0 = sc.plant.x0
    h = sc.setpoint.amplitude
    r_end = x0 + h
    t_s = sc.setpoint.t0
    t_d = sc.t_dist
    nan = math.nan
    out: dict[str, float] = {}
    end = t_d if t_d is not None else t[-1] + 1.0
    win = (t >= t_s - 1e-9) & (t < end - 1e-9)
    if not np.all(np.isfinite(sig)):
        return dict.fromkeys(
            METRIC_NAMES,
            nan,
        )
    ys, ts = sig[win], t[win] - t_s
    si = stepinfo(
        ys,
        ts,
        yfinal=r_end,
        yinit=x0,
        settling_threshold=sc.metrics.settling_threshold,
        rise_limits=sc.metrics.rise_limits,
    )
    out["rise_time"] = si.rise_time
    out["overshoot_pct"] = si.overshoot
    out["settling_time"] = si.settling_time
    window = min(SSE_WINDOW, float(ts[-1] - ts[0]))
    out["steady_state_error"] = steady_state_error(ys, ts, r_end, window=window) / h
    out["iae_step"] = iae(r_end - ys, ts) if len(ts) > 1 else nan
    late = ts >= RIPPLE_DELAY
    out["ripple_step_pp"] = ripple_pp((ys[late] - x0) / h)
    if t_d is None:
        out["disturbance_peak"] = nan
        out["disturbance_settling_time"] = nan
        return out
    di = disturbance_info(sig, t, t_d, r_end, x_ref=h, band=sc.metrics.disturbance_band)
    out["disturbance_peak"] = di.peak_normalized
    out["disturbance_settling_time"] = di.recovery_time
    out["disturbance_deviation_m"] = di.peak_deviation
    out["disturbance_peak_time"] = di.peak_time
    after = t >= t_d + RIPPLE_DELAY - 1e-9
    out["ripple_impact_pp"] = ripple_pp((sig[after] - x0) / h)
    out["disturbance_exit_slope"] = exit_slope((sig - x0) / h, t, t_d, sc.metrics.disturbance_band)
    return out


def exit_slope(xn: np.ndarray, t: np.ndarray, t_d: float, band: float) -> float:
    """|d xn / dt| where xn last leaves 1 +- band after t_d (+-EXIT_HALF_WINDOW); inf if never."""
    k = np.nonzero((t >= t_d) & (np.abs(xn - 1.0) > band))[0]
    if len(k) == 0:
        return math.inf
    i = int(k[-1])
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    n = max(1, round(EXIT_HALF_WINDOW / dt)) if dt > 0.0 else 1
    lo, hi = max(0, i - n), min(len(xn) - 1, i + n)
    return float(abs(xn[hi] - xn[lo]) / (t[hi] - t[lo])) if hi > lo else math.nan


def check_bands(metrics: dict[str, dict[str, float]], scenario: Scenario) -> list[dict[str, Any]]:
    """Evaluate the scenario's tolerance bands and orderings on per-controller metrics.

    Returns one dict per check: kind ('band' | 'ordering'), description, value(s), passed.
    """
    rows: list[dict[str, Any]] = []
    for c in scenario.checks:
        v = metrics.get(c.controller, {}).get(c.metric, nan_value())
        ok = math.isfinite(v) and abs(v - c.target) <= c.tol
        rows.append(
            {
                "kind": "band",
                "controller": c.controller,
                "metric": c.metric,
                "value": v,
                "target": c.target,
                "tol": c.tol,
                "passed": bool(ok),
                "text": f"{c.metric}({c.controller}) = {v:.4g} in {c.target:g} +/- {c.tol:g}",
            }
        )
    for o in scenario.orderings:
        a = metrics.get(o.smaller, {}).get(o.metric, nan_value())
        b = metrics.get(o.larger, {}).get(o.metric, nan_value())
        ok = math.isfinite(a) and math.isfinite(b) and a < b
        rows.append(
            {
                "kind": "ordering",
                "metric": o.metric,
                "smaller": o.smaller,
                "larger": o.larger,
                "value": a,
                "other": b,
                "passed": bool(ok),
                "text": f"{o.metric}: {o.smaller} {a:.4g} < {o.larger} {b:.4g}",
            }
        )
    return rows


def nan_value() -> float:
    """NaN (a missing metric)."""
    return math.nan
