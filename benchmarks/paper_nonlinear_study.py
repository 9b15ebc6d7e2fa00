"""Issue 25 item 3: why the nonlinear `paper` scenario does not hold every Figure-8 band.

A measured study (not a test; run by hand, one process, ~1 min):

    nice -n 19 .venv/bin/python benchmarks/paper_nonlinear_study.py [--json]

Part A, the linear fit transplanted. `paper_linear` holds every band. Its plant
X = [Kv Xv - c (1 + s/(k_h c)) F] / ((s + a)(s^2/wh^2 + 2 zh s/wh + 1)) is, coefficient by
coefficient, Merritt's valve-cylinder model with a load spring K, viscous friction B and a
total flow-pressure coefficient Kce (Merritt 1967, "Hydraulic Control Systems", eq. 5-64 with
a spring load; the denominator m/k_h s^3 + (m c + B/k_h) s^2 + (1 + B c + K/k_h) s + K c,
divided by lambda): K = a / c, B = m (2 zh wh + a - m wh^2 c),
1/lambda = 1 + 2 zh a / wh - B c - K / k_h, physical Kce / A^2 = lambda c, oil stiffness
k_h / lambda, flow gain Ka Kq / A = lambda Kv. The family x_ref -> s x_ref, m -> m / s,
(c, Kv) -> s (c, Kv), (K, B, k_h) -> (K, B, k_h) / s gives the same normalised responses, so
every FORCE is invariant: the spring carries K x_ref at the step whatever the scale. These
values are put into jumboctl's nonlinear joint (orifice flow, compressible oil) for a few
bores (dead volume given, s from the oil stiffness at mid-stroke), and run with the nonlinear
valve at 2 and 4 plant substeps.

Part B, the issue-15 `paper` calibration (scripts/calibration/paper_issue15.json, the values
`paper` had before issue 25): its substep convergence (2, 4, 8) and a sweep of the valve's
rated flow and the shared base gains Kp0, Ki0, Kd0 (one factor on all three): both rise
times, the PID overshoot, the fraction of the fuzzy PID's rise window with its command at the
spool's saturation, and the checks held.

Part C, the scenario file's calibration (issue 25): the checks at 1, 2, 4 and 8 plant
substeps, the largest change of a band metric between consecutive substep counts, and the
joint's omega_h and zeta_h (calibrate_paper.joint_modes).

Every run uses the paper's Mamdani system evaluated exactly. Printed per run: checks held,
failing checks, the largest load pressure during the step (as a fraction of the supply) and
the saturated fraction of the rise window.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import calibrate_paper as cp
from jumboctl.hydraulics import derived, load_joint, steady_motion
from jumboctl.sim import load_scenario
from jumboctl.sim._analysis import check_bands
from jumboctl.sim.reproduce import METRIC_NAMES, apply_fitted

METRICS = tuple(METRIC_NAMES)

CAL15 = Path(__file__).resolve().parents[1] / "scripts" / "calibration" / "paper_issue15.json"


def linear_equivalent() -> dict[str, float]:
    """Merritt's physical parameters of the fitted `paper_linear` plant (see the docstring)."""
    lin = load_scenario(cp.scenario_file("paper_linear"))
    lp = lin.plant.linear
    w, z, a, c, m = lp["omega_h"], lp["zeta_h"], lp["leak_pole"], lp["compliance"], lp["mass"]
    kl = m * w * w
    big_k = a / c
    b = m * (2.0 * z * w + a - m * w * w * c)
    lam = 1.0 / (1.0 + 2.0 * z * a / w - b * c - big_k / kl)
    return {
        "K": big_k,
        "B": b,
        "lambda": lam,
        "c_phys": lam * c,
        "k_h": kl / lam,
        "omega_h_phys": math.sqrt(kl / lam / m),
        "Kv_phys": lam * lp["velocity_gain"],
        "mass": m,
        "x_ref": lin.setpoint.amplitude,
        "spring_force_at_step": big_k * lin.setpoint.amplitude,
        "kp": float(lin.controller.pid["kp"]),
        "ki": float(lin.controller.pid["ki"]),
        "kd": float(lin.controller.pid["kd"]),
        "signal_scale": float(lin.controller.fuzzy["signal_scale"]),
    }


def transplant(bore: float, dead_volume: float, ka: float, x0: float = 0.25) -> dict[str, float]:
    """Fitted values of `paper` that make the nonlinear joint the Merritt equivalent of
    `paper_linear` (linear_equivalent), scaled so the oil stiffness at x0 matches."""
    eq = linear_equivalent()
    j = load_joint(str(cp.JOINT))
    ratio = j.cylinder.rod / j.cylinder.bore
    j = j.with_changes(
        cylinder={
            "bore": bore,
            "rod": bore * ratio,
            "dead_volume_a": dead_volume,
            "dead_volume_b": dead_volume,
        }
    )
    d = derived(j, x=x0, xv=1e-3)
    s = eq["k_h"] / (d.omega_h**2 * j.load.mass)  # k_h(joint) = k_h / s
    a1 = math.pi * bore**2 / 4.0

    def kv_of(q: float) -> float:  # Ka dv/dxv without friction or leakage, at xv = 0.05
        jj = j.with_changes(valve={"q_nominal": q})
        hi = steady_motion(jj, 0.051, friction=False, leakage=False).v
        lo = steady_motion(jj, 0.049, friction=False, leakage=False).v
        return ka * (hi - lo) / 0.002

    q = 1e-3 * eq["Kv_phys"] * s / kv_of(1e-3)  # kv_of is linear in q
    return {
        "joint.valve.q_nominal": q,
        "joint.cylinder.bore": bore,
        "joint.load.mass": eq["mass"] / s,
        "joint.cylinder.dead_volume": dead_volume,
        "joint.cylinder.leakage_internal": eq["c_phys"] * s * a1**2,
        "joint.friction.viscous": eq["B"] / s,
        "joint.amplifier.gain": ka,
        "plant.load_stiffness": eq["K"] / s,
        "controller.pid.kp": eq["kp"],
        "controller.pid.ki": eq["ki"],
        "controller.pid.kd": eq["kd"],
        "setpoint.amplitude": eq["x_ref"] * s,
        "controller.fuzzy.signal_scale": eq["signal_scale"],
    }


def first_peak(t: np.ndarray, xn: np.ndarray) -> tuple[float, float, float]:
    """(value, time) of the first local maximum of the normalised output after it passes 0.5,
    and the first time after the next local minimum that it is >= 0.9 (NaN if none): the rise
    time the response would have if its first peak stayed below 0.9."""
    k = int(np.argmax(xn >= 0.5))
    d = np.diff(xn[k:])
    up = np.nonzero((d[:-1] > 0.0) & (d[1:] <= 0.0))[0]
    if up.size == 0:
        return math.nan, math.nan, math.nan
    i = k + int(up[0]) + 1
    down = np.nonzero((d[i - k :][:-1] < 0.0) & (d[i - k :][1:] >= 0.0))[0]
    j = i + int(down[0]) + 1 if down.size else len(xn) - 1
    later = np.nonzero(xn[j:] >= 0.9)[0]
    t_next = float(t[j + later[0]]) if later.size else math.nan
    return float(xn[i]), float(t[i]), t_next


def run_point(prob: cp.Problem, values: dict[str, float], n_sub: int) -> dict[str, Any]:
    """Metrics, checks, load pressure and saturation of one parameter set at n_sub."""
    prob.base = prob.file_scenario.with_updates(
        {"plant.n_sub": n_sub, "controller.fuzzy.use_lookup_table": False}
    )
    sc, results, metrics = prob.run(values)
    _, joint = apply_fitted(prob.base, values)
    joint = joint or load_joint(str(cp.JOINT))
    a1 = math.pi * joint.cylinder.bore**2 / 4.0
    a2 = a1 - math.pi * joint.cylinder.rod**2 / 4.0
    checks = check_bands(metrics, sc)
    out: dict[str, Any] = {
        "n_sub": n_sub,
        "held": sum(bool(c["passed"]) for c in checks),
        "of": len(checks),
        "failing": [c["text"] for c in checks if not c["passed"]],
        "metrics": {},
    }
    t_d = sc.t_dist if sc.t_dist is not None else sc.duration
    u_sat = float(sc.controller.pid["u_max"])
    for ctrl, res in results.items():
        m = metrics[ctrl]
        step = res.t < t_d
        p_l = (res.p_a * a1 - res.p_b * a2) / a1  # load pressure (force / A1), Pa
        xn = res.normalised("x")
        k10 = int(np.argmax(xn >= 0.1))
        k90 = int(np.argmax(xn >= 0.9)) if np.any(xn >= 0.9) else k10
        win = slice(k10, max(k90, k10 + 1))
        sat = float(np.mean(np.abs(res.u[win]) >= 0.999 * u_sat))
        peak, t_peak, t_next = first_peak(res.t, xn)
        out["metrics"][ctrl] = {key: float(m[key]) for key in METRICS} | {
            "max_load_pressure_over_supply": float(
                np.max(np.abs(p_l[step])) / joint.supply.p_supply
            ),
            "rise_window_saturated": sat,
            "max_abs_u_over_limit": float(np.max(np.abs(res.u)) / u_sat),
            "first_peak": peak,
            "first_peak_time": t_peak,
            "next_90_crossing_after_first_dip": t_next,
        }
    return out


def max_rel_change(a: dict[str, Any], b: dict[str, Any]) -> float:
    """Largest relative change of any metric between two runs, as the report's substep check
    (jumboctl.sim.reproduce.substep_convergence): |b - a| / max(|a|, 0.01)."""
    worst = 0.0
    for ctrl, ma in a["metrics"].items():
        for key in METRICS:
            va, vb = ma[key], b["metrics"][ctrl][key]
            if math.isfinite(va) and math.isfinite(vb):
                worst = max(worst, abs(vb - va) / max(abs(va), 0.01))
            elif math.isfinite(va) != math.isfinite(vb):
                worst = math.inf
    return worst


def line(tag: str, r: dict[str, Any]) -> str:
    f, p = r["metrics"]["fuzzy"], r["metrics"]["pid"]
    return (
        f"{tag:<34} n_sub {r['n_sub']}: {r['held']}/{r['of']}  rise {f['rise_time']:.3f}/"
        f"{p['rise_time']:.3f} s  OS {f['overshoot_pct']:.1f}/{p['overshoot_pct']:.1f} %  "
        f"peak {f['disturbance_peak']:.3f}/{p['disturbance_peak']:.3f}  rec "
        f"{f['disturbance_settling_time']:.2f}/{p['disturbance_settling_time']:.2f} s  "
        f"pL/ps {f['max_load_pressure_over_supply']:.2f}/{p['max_load_pressure_over_supply']:.2f}"
        f"  sat {100 * f['rise_window_saturated']:.0f} %"
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    prob = cp.Problem("paper", inference="exact")
    report: dict[str, Any] = {"linear_equivalent": linear_equivalent()}
    log = None if args.json else []

    def say(msg: str) -> None:
        if log is not None:
            print(msg, flush=True)

    eq = report["linear_equivalent"]
    say(
        f"paper_linear as Merritt's plant: K = {eq['K']:.4g} N/m, B = {eq['B']:.4g} N s/m, "
        f"lambda = {eq['lambda']:.4f}, omega_h (oil) = {eq['omega_h_phys']:.2f} rad/s; spring "
        f"force at the step K x_ref = {eq['spring_force_at_step'] / 1e3:.1f} kN (impact 10 kN)"
    )
    part_a = []
    for bore, dead in ((0.063, 8.8e-4), (0.08, 1.0e-3), (0.10, 2.0e-3), (0.125, 2.0e-3)):
        vals = transplant(bore, dead, ka=0.004)
        row: dict[str, Any] = {"bore": bore, "dead_volume": dead, "values": vals, "runs": []}
        for n_sub in (2, 4):
            r = run_point(prob, vals, n_sub)
            row["runs"].append(r)
            x_ref = 1e3 * vals["setpoint.amplitude"]
            say(line(f"A: bore {1e3 * bore:.0f} mm, x_ref {x_ref:.1f} mm", r))
        row["substep_change"] = max_rel_change(row["runs"][0], row["runs"][1])
        say(f"   failing: {'; '.join(row['runs'][-1]['failing'])}")
        say(f"   2 -> 4 substeps: largest change {100 * row['substep_change']:.2f} %")
        part_a.append(row)
    report["transplanted"] = part_a

    base = json.loads(CAL15.read_text(encoding="utf-8"))
    conv = [run_point(prob, base, n) for n in (2, 4, 8)]
    for r in conv:
        say(line("B: paper (issue-15 calibration)", r))
    say(f"   failing: {'; '.join(conv[1]['failing'])}")
    report["paper_substeps"] = conv
    report["paper_substep_change_2_4"] = max_rel_change(conv[0], conv[1])
    report["paper_substep_change_4_8"] = max_rel_change(conv[1], conv[2])
    sweep = []
    for fq in (0.8, 1.0, 1.25, 1.6):
        for fk in (0.5, 0.7, 1.0):
            vals = dict(base)
            vals["joint.valve.q_nominal"] *= fq
            for g in ("controller.pid.kp", "controller.pid.ki", "controller.pid.kd"):
                vals[g] *= fk
            r = run_point(prob, vals, 4)
            r["q_factor"], r["gain_factor"] = fq, fk
            sweep.append(r)
            say(line(f"B: Q x {fq:g}, Kp0/Ki0/Kd0 x {fk:g}", r))
    report["paper_sweep"] = sweep
    now = prob.current_values()
    runs = [run_point(prob, now, n) for n in (1, 2, 4, 8)]
    for r in runs:
        say(line("C: paper (issue-25 calibration)", r))
    wh, zh = cp.joint_modes(prob.file_scenario, now)
    changes = [max_rel_change(a, b) for a, b in itertools.pairwise(runs)]
    say(
        "   largest change 1->2, 2->4, 4->8 substeps: "
        + ", ".join(f"{100 * c:.2f} %" for c in changes)
        + f"; omega_h {wh:.2f} rad/s, zeta_h {zh:.3f} (joint_modes)"
    )
    for ctrl in ("fuzzy", "pid"):
        m = runs[2]["metrics"][ctrl]
        say(
            f"   {ctrl} at 4 substeps: first peak {m['first_peak']:.4f} at "
            f"{m['first_peak_time']:.3f} s; after the dip, >= 0.9 again at "
            f"{m['next_90_crossing_after_first_dip']:.3f} s"
        )
    report["calibrated"] = {"runs": runs, "substep_changes": changes, "omega_h": wh, "zeta_h": zh}
    report["wall_s"] = time.perf_counter() - t0
    if args.json:
        print(json.dumps(report, indent=1, default=float))
    else:
        print(f"{report['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
