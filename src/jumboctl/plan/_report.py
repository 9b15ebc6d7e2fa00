"""Feedback of a round: as-drilled exports (CSV, Parquet, IREDES quality log) and the report.

IREDES quality log: the closest documented form (jumbo_domain.md §2.1–2.2): a ``DRPQual``
document in the DrillRig namespace with IR:PlanIdRef and one ``HoleQuality`` per hole holding
HoleId, the actual StartPoint / EndPoint (file axes as the plan, see jumboctl.plan._iredes),
HoleStatus (Success | Fail, the enum discussed at the 2025 IREDES meeting), HoleComment,
DrilledLength and the jumboctl measures (collar error, direction error, times) under the
jumboctl namespace. It is our construction, not validated against an XSD.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl._io import atomic_write, atomic_write_bytes, atomic_write_text, read_text_capped
from jumboctl._json import dump_json
from jumboctl.plan._round import RoundResult

COLUMNS = (
    "hole_id", "hole_type", "status", "reason", "planned_collar_x_m", "planned_collar_y_m",
    "planned_collar_z_m", "planned_toe_x_m", "planned_toe_y_m", "planned_toe_z_m",
    "actual_collar_x_m", "actual_collar_y_m", "actual_collar_z_m", "actual_toe_x_m",
    "actual_toe_y_m", "actual_toe_z_m", "collar_error_m", "toe_error_m", "direction_error_deg",
    "depth_m", "t_position_s", "t_collar_s", "t_drill_s", "t_retract_s", "anti_jams", "attempts",
)  # fmt: skip


def hole_rows(res: RoundResult) -> list[dict[str, Any]]:
    """One flat row per hole (COLUMNS), in drilling order."""
    rows = []
    for h in res.holes:
        ac = h.actual_collar or [math.nan] * 3
        at = h.actual_toe or [math.nan] * 3
        rows.append({
            "hole_id": h.hole_id, "hole_type": h.hole_type, "status": h.status,
            "reason": h.reason,
            **{f"planned_collar_{a}_m": v for a, v in zip("xyz", h.planned_collar, strict=True)},
            **{f"planned_toe_{a}_m": v for a, v in zip("xyz", h.planned_toe, strict=True)},
            **{f"actual_collar_{a}_m": v for a, v in zip("xyz", ac, strict=True)},
            **{f"actual_toe_{a}_m": v for a, v in zip("xyz", at, strict=True)},
            "collar_error_m": h.collar_error if h.collar_error is not None else math.nan,
            "toe_error_m": h.toe_error if h.toe_error is not None else math.nan,
            "direction_error_deg": math.degrees(h.direction_error)
            if h.direction_error is not None else math.nan,
            "depth_m": h.depth, "t_position_s": h.t_position, "t_collar_s": h.t_collar,
            "t_drill_s": h.t_drill, "t_retract_s": h.t_retract, "anti_jams": h.anti_jams,
            "attempts": h.attempts,
        })  # fmt: skip
    return rows


def write_csv(res: RoundResult, path: str | Path) -> Path:
    """As-drilled log as CSV (one row per hole; empty fields for holes not drilled)."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in hole_rows(res):
        w.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()})
    return atomic_write_text(path, buf.getvalue())


def write_parquet(res: RoundResult, holes_path: str | Path, mwd_path: str | Path) -> None:
    """As-drilled log and the MWD samples (hole_id, depth, rate, feed and rotation pressure)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = hole_rows(res)
    table = pa.table({k: [r[k] for r in rows] for k in COLUMNS})
    atomic_write(holes_path, lambda tmp: pq.write_table(table, tmp))
    ids, d, v, pf, pr = [], [], [], [], []
    for h in res.holes:
        for row in h.mwd:
            ids.append(h.hole_id)
            d.append(row[0])
            v.append(row[1])
            pf.append(row[2])
            pr.append(row[3])
    mwd = pa.table({"hole_id": ids, "depth_m": d, "penetration_rate_m_s": v,
                    "feed_pressure_Pa": pf, "rotation_pressure_Pa": pr})  # fmt: skip
    atomic_write(mwd_path, lambda tmp: pq.write_table(mwd, tmp))


def quality_log_bytes(res: RoundResult) -> bytes:
    """The IREDES-style quality log (module docstring) as UTF-8 XML bytes."""
    from lxml import etree

    from jumboctl.plan._iredes import DR_NS, IR_NS, JC_NS, NSMAP, _fmt, _q, _sub, plan_to_file

    root = etree.Element(_q(DR_NS, "DRPQual"), nsmap=NSMAP)
    root.set("IRVersion", "V 1.0")
    root.set("IRDownwCompat", "V 1.0")
    _sub(root, IR_NS, "PlanIdRef", res.plan.plan_id)
    _sub(root, JC_NS, "RoundId", res.round_id)
    for h in res.holes:
        hq = _sub(root, DR_NS, "HoleQuality")
        _sub(hq, DR_NS, "HoleId", h.hole_id)
        for tag, pt in (("StartPoint", h.actual_collar), ("EndPoint", h.actual_toe)):
            if pt is None:
                continue
            el = _sub(hq, DR_NS, tag)
            for name, val in zip(("PointX", "PointY", "PointZ"), plan_to_file(np.array(pt)),
                                 strict=True):  # fmt: skip
                _sub(el, IR_NS, name, _fmt(val))
        _sub(hq, DR_NS, "HoleStatus", "Success" if h.status == "drilled" else "Fail")
        _sub(hq, DR_NS, "HoleComment", h.reason)
        _sub(hq, DR_NS, "DrilledLength", _fmt(h.depth))
        if h.collar_error is not None:
            _sub(hq, JC_NS, "CollarError", _fmt(h.collar_error))
            _sub(hq, JC_NS, "DirectionErrorDeg", _fmt(math.degrees(h.direction_error or 0.0)))
        _sub(hq, JC_NS, "PositioningTime", _fmt(h.t_position))
        _sub(hq, JC_NS, "DrillingTime", _fmt(h.t_collar + h.t_drill))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _figures(res: RoundResult, outdir: Path) -> dict[str, str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out: dict[str, str] = {}
    drilled = [h for h in res.holes if h.status == "drilled"]
    # ---- face view: planned collars, drilled collars, deviation vectors (x20) ----
    fig, ax = plt.subplots(figsize=(7, 6.5))
    if res.plan.profile is not None:
        o = res.plan.profile.outline()
        ax.plot(-o[:, 0], o[:, 1], "k-", lw=1)
    ph = np.array([h.planned_collar for h in res.holes])
    ax.plot(-ph[:, 1], ph[:, 2], "o", mfc="none", mec="0.5", ms=6, label="planned collar")
    if drilled:
        pc = np.array([h.planned_collar for h in drilled])
        ac = np.array([h.actual_collar for h in drilled])
        k = 20.0
        ax.quiver(-pc[:, 1], pc[:, 2], -(ac[:, 1] - pc[:, 1]) * k, (ac[:, 2] - pc[:, 2]) * k,
                  angles="xy", scale_units="xy", scale=1, color="tab:red", width=0.004,
                  label=f"collar deviation x{k:g}")  # fmt: skip
        ax.plot(-ac[:, 1], ac[:, 2], ".", color="tab:blue", ms=4, label="drilled collar")
    sk = [h for h in res.holes if h.status != "drilled"]
    if sk:
        s = np.array([h.planned_collar for h in sk])
        ax.plot(-s[:, 1], s[:, 2], "x", color="k", ms=8, label="skipped")
    ax.set_aspect("equal")
    ax.set_xlabel("right of centreline (m)")
    ax.set_ylabel("height above floor (m)")
    ax.set_title(f"{res.plan.plan_id}: planned vs drilled (face view, looking at the face)")
    ax.legend(loc="lower center", fontsize=7, ncol=2)
    fig.tight_layout()
    out["face"] = "face.png"
    atomic_write(outdir / "face.png", lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    # ---- time breakdown ----
    s = res.summary()
    parts = {"positioning": s["positioning_s"], "collaring": s["collaring_s"],
             "drilling": s["drilling_s"], "retract": s["retract_s"],
             "pauses": sum(p["duration_s"] for p in res.pauses)}  # fmt: skip
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.barh(list(parts), [v / 60 for v in parts.values()], color="tab:green")
    ax.set_xlabel("time (min)")
    ax.set_title("round time breakdown")
    fig.tight_layout()
    out["times"] = "times.png"
    atomic_write(outdir / "times.png", lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    # ---- collar error histogram ----
    fig, ax = plt.subplots(figsize=(6, 3))
    ce = [h.collar_error * 1000 for h in drilled if h.collar_error is not None]
    if ce:
        ax.hist(ce, bins=min(20, max(5, len(ce) // 3)), color="tab:blue")
    ax.axvline(20, color="k", ls="--", lw=1, label="rig tolerance 20 mm")
    ax.axvline(10, color="tab:red", ls=":", lw=1, label="literature 10 mm (§1.6)")
    ax.set_xlabel("collar error in the face plane (mm)")
    ax.set_ylabel("holes")
    ax.legend(fontsize=7)
    fig.tight_layout()
    out["collar_error"] = "collar_error.png"
    atomic_write(outdir / "collar_error.png", lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return out


def _tolerance_lines(s: dict[str, Any]) -> list[str]:
    """The error budget: the tolerance judged on the measured collar, plus the measurement
    error, bounds the true collar error (so 'done' and the report agree)."""
    cm, me = s.get("collar_error_measured_m"), s.get("measurement_error_m")
    if not cm or not me:
        return []
    tol = s["collar_tolerance_m"] * 1000
    return [
        f"- the rig's {tol:.0f} mm tolerance is judged on the collar as the rig measures it "
        f"(its joint sensors through its laser-estimated pose): {s['within_tolerance_measured']} "
        f"of {s['holes_drilled']} within (max {cm['max'] * 1000:.1f} mm; a hole that was not "
        "is drilled only within the accept tolerance, with the miss as its reason)",
        f"- measurement error (true vs measured collar: laser positioning and joint sensors): "
        f"mean {me['mean'] * 1000:.1f} mm, max {me['max'] * 1000:.1f} mm; the true collar error "
        f"is at most the measured one plus it: {s['within_tolerance_plus_measurement']} of "
        f"{s['holes_drilled']} within {tol:.0f} + {me['max'] * 1000:.1f} mm",
    ]


def md_text(text: str) -> str:
    """``text`` as literal Markdown: one line, HTML and Markdown punctuation escaped."""
    out = " ".join(str(text).split())
    out = out.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    for ch in "\\`*_[]|#!":
        out = out.replace(ch, "\\" + ch)
    return out


#: The files `write_outputs` writes into its directory (checked against the inputs first).
OUTPUT_FILES = (
    "face.png", "times.png", "collar_error.png", "as_drilled.csv", "as_drilled.parquet",
    "mwd.parquet", "quality_log.xml", "summary.json", "report.md", "mwd_hole.png",
    "mwd_overview.png", "mwd_iredes.xml",
)  # fmt: skip


def mwd_hole_figure(hole: Any, path: str | Path, title: str = "") -> Path:
    """One hole's MWD against depth: penetration rate, the pressures, rotation speed
    (matplotlib, Agg; fields the source does not measure are left out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = hole.columns
    down = np.isin(c["phase"], (1, 2, 4))  # collaring, drilling, re-feed: the bit advancing
    d = c["depth_m"]
    fig, axs = plt.subplots(1, 3, figsize=(9, 5), sharey=True)
    ax = axs[0]
    ax.plot(c["penetration_rate_m_s"][down] * 60.0, d[down], ".", ms=1.5, color="tab:blue")
    ax.set_xlabel("penetration rate (m/min)")
    ax.set_ylabel("depth from the collar (m)")
    ax = axs[1]
    for f, lab, col in (("feed_pressure_Pa", "feed", "tab:green"),
                        ("percussion_pressure_Pa", "percussion", "tab:red"),
                        ("rotation_pressure_Pa", "rotation", "tab:purple"),
                        ("flushing_pressure_Pa", "flushing", "tab:cyan")):  # fmt: skip
        v = c[f]
        if np.any(np.isfinite(v[down])):
            ax.plot(v[down] / 1e5, d[down], ".", ms=1.5, color=col, label=lab)
    ax.set_xlabel("pressure (bar)")
    ax.legend(fontsize=7, markerscale=6)
    ax = axs[2]
    rs = c["rotation_speed_rad_s"]
    if np.any(np.isfinite(rs[down])):
        ax.plot(rs[down] * 60 / (2 * math.pi), d[down], ".", ms=1.5, color="tab:orange")
    else:
        ax.text(0.5, 0.5, "rotation speed\nnot measured\nby the source", ha="center",
                va="center", transform=ax.transAxes, fontsize=8, color="0.4")  # fmt: skip
    ax.set_xlabel("rotation speed (rpm)")
    axs[0].invert_yaxis()
    ph = c["phase"]
    starts = np.flatnonzero((ph[1:] == 3) & (ph[:-1] != 3)) + 1  # anti-jamming retracts
    for k, i in enumerate(starts):
        for ax in axs:
            ax.axhline(d[i], color="tab:red", ls="--", lw=0.8,
                       label="anti-jam retract" if k == 0 and ax is axs[0] else None)  # fmt: skip
    if len(starts):
        axs[0].legend(fontsize=7, loc="lower left")
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.suptitle(title or f"hole {hole.hole_id}: MWD, {hole.n} samples at "
                 f"{hole.rate_hz():.1f} Hz")  # fmt: skip
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
    plt.close(fig)
    return Path(path)


def mwd_overview_figure(res: RoundResult, path: str | Path, bins: int = 20) -> Path:
    """The round's penetration rate along each hole: left, the face view with each drilled
    collar coloured by its mean rate; right, one colour strip per hole (drilling order) of the
    mean rate in ``bins`` depth intervals from the collar to the hole's depth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    logs = {h.hole_id: h for h in res.holes}
    ids, grid, xy, mean = [], [], [], []
    d_max = max((float(np.nanmax(h.columns["depth_m"])) for h in res.mwd if h.n), default=1.0)
    edges = np.linspace(0.0, max(d_max, 1e-3), bins + 1)
    for hm in res.mwd:
        c = hm.columns
        m = np.isin(c["phase"], (1, 2, 4)) & np.isfinite(c["penetration_rate_m_s"])
        lg = logs.get(hm.hole_id)
        if not np.any(m) or lg is None or lg.actual_collar is None:
            continue
        v = c["penetration_rate_m_s"][m] * 60.0
        k = np.clip(np.digitize(c["depth_m"][m], edges) - 1, 0, bins - 1)
        col = np.full(bins, np.nan)
        for b in np.unique(k):
            col[b] = float(np.mean(v[k == b]))
        ids.append(hm.hole_id)
        grid.append(col)
        xy.append((-lg.actual_collar[1], lg.actual_collar[2]))
        mean.append(float(np.mean(v)))
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 5.5), width_ratios=(1.0, 1.2))
    if res.plan.profile is not None:
        o = res.plan.profile.outline()
        ax.plot(-o[:, 0], o[:, 1], "k-", lw=1)
    if grid:
        g = np.array(grid).T
        lo, hi = float(np.nanmin(g)), float(np.nanmax(g))
        p = np.array(xy)
        sc = ax.scatter(p[:, 0], p[:, 1], c=mean, cmap="viridis", vmin=lo, vmax=hi, s=30,
                        edgecolors="k", linewidths=0.3)  # fmt: skip
        im = ax2.imshow(g, aspect="auto", cmap="viridis", vmin=lo, vmax=hi, origin="upper",
                        extent=(-0.5, len(ids) - 0.5, edges[-1], 0.0),
                        interpolation="nearest")  # fmt: skip
        step = max(1, len(ids) // 25)
        ax2.set_xticks(range(0, len(ids), step), ids[::step], rotation=90, fontsize=6)
        fig.colorbar(im, ax=ax2, label="penetration rate (m/min)")
        del sc
    ax.set_aspect("equal")
    ax.set_xlabel("right of centreline (m)")
    ax.set_ylabel("height above floor (m)")
    ax.set_title("drilled collars: mean penetration rate", fontsize=9)
    ax2.set_xlabel("hole (drilling order)")
    ax2.set_ylabel("depth from the collar (m)")
    ax2.set_title(f"penetration rate along each hole ({bins} depth bins)", fontsize=9)
    fig.suptitle(f"{res.plan.plan_id}: measure while drilling, round overview")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
    plt.close(fig)
    return Path(path)


def featured_hole(res: RoundResult) -> Any | None:
    """The hole the report's MWD figure shows: the most anti-jamming retracts, else the first
    drilled (None without MWD)."""
    if not res.mwd:
        return None
    return max(res.mwd, key=lambda h: int(np.sum(np.diff(
        (h.columns["phase"] == 3).astype(int)) == 1)) if h.n > 1 else 0)  # fmt: skip


def write_mwd(res: RoundResult, mwd_dir: str | Path, iredes_path: str | Path) -> dict[str, Any]:
    """The round's MWD: one Parquet file per hole into ``mwd_dir`` and the IREDES-style log;
    {dir, iredes, holes: {hole id: {path, samples, rate_hz}}}."""
    from jumboctl.plan.mwd import write_mwd_iredes, write_mwd_parquet

    paths = write_mwd_parquet(res.mwd, mwd_dir, plan_id=res.plan.plan_id,
                              round_id=res.round_id)  # fmt: skip
    x = write_mwd_iredes(res.mwd, iredes_path, res.plan, round_id=res.round_id)
    return {
        "dir": str(mwd_dir), "iredes": str(x),
        "holes": {h.hole_id: {"path": str(paths[h.hole_id]), "samples": h.n,
                              "rate_hz": round(h.rate_hz(), 3)} for h in res.mwd},
    }  # fmt: skip


def write_outputs(
    res: RoundResult, outdir: str | Path, mwd_dir: str | Path | None = None
) -> dict[str, str]:
    """Every output of a round into ``outdir``: report.md, PNGs, CSV, Parquet, quality log,
    summary.json, the MWD (Parquet per hole into ``mwd_dir``, default outdir/mwd; the
    IREDES-style log mwd_iredes.xml). Returns {kind: path}; the MWD detail (`write_mwd`) is
    in ``res.mwd_files`` afterwards."""
    d = Path(outdir)
    d.mkdir(parents=True, exist_ok=True)
    figs = _figures(res, d)
    md = write_mwd(res, Path(mwd_dir) if mwd_dir is not None else d / "mwd",
                   d / "mwd_iredes.xml")  # fmt: skip
    res.mwd_files = md
    hm = featured_hole(res)
    if hm is not None:
        figs["mwd_hole"] = "mwd_hole.png"
        mwd_hole_figure(hm, d / "mwd_hole.png")
        figs["mwd_overview"] = "mwd_overview.png"
        mwd_overview_figure(res, d / "mwd_overview.png")
    files = {k: str(d / v) for k, v in figs.items()}
    files["csv"] = str(write_csv(res, d / "as_drilled.csv"))
    write_parquet(res, d / "as_drilled.parquet", d / "mwd.parquet")
    files["parquet"] = str(d / "as_drilled.parquet")
    files["mwd"] = str(d / "mwd.parquet")
    files["quality_log"] = str(atomic_write_bytes(d / "quality_log.xml", quality_log_bytes(res)))
    s = res.summary()
    files["summary"] = str(atomic_write_text(d / "summary.json", dump_json(s, indent=1) + "\n"))
    files["mwd_dir"] = md["dir"]
    files["mwd_iredes"] = md["iredes"]
    files["report"] = str(atomic_write_text(d / "report.md", report_markdown(res, figs)))
    return files


def _mwd_lines(res: RoundResult, figs: dict[str, str]) -> list[str]:
    """The report's MWD section."""
    if not res.mwd:
        return []
    rates = [h.rate_hz() for h in res.mwd]
    n = sum(h.n for h in res.mwd)
    hm = featured_hole(res)
    md = getattr(res, "mwd_files", None) or {}
    out = ["", "## Measure while drilling",
           f"- {len(res.mwd)} holes, {n} samples, {min(rates):.1f} .. {max(rates):.1f} Hz per "
           f"hole; Parquet per hole in `{md.get('dir', 'mwd/')}`, IREDES-style log "
           "`mwd_iredes.xml`"]  # fmt: skip
    if hm is not None and "mwd_hole" in figs:
        out += ["", f"Hole {md_text(hm.hole_id)} (the most anti-jamming retracts):", "",
                f"![MWD of one hole]({figs['mwd_hole']})", "",
                f"![penetration rate along each hole]({figs['mwd_overview']})"]  # fmt: skip
    return out


def report_markdown(res: RoundResult, figs: dict[str, str]) -> str:
    """The round report (markdown; figures by relative path)."""
    s = res.summary()
    ce = s["collar_error_m"] or {}
    de = s["direction_error_deg"] or {}
    lines = [
        f"# Drilling round {res.round_id}",
        "",
        f"Plan **{md_text(res.plan.plan_id)}** ({md_text(res.plan.name)}): "
        f"{s['holes_planned']} holes; "
        f"state **{s['state']}**; {s['holes_drilled']} drilled, {s['holes_skipped']} skipped; "
        f"controller {res.settings.controller}.",
        "",
        "## Times",
        f"- round time {s['round_time_s'] / 60:.1f} min (every hole's positioning, collaring, "
        "drilling and retract, plus pauses); this run: rig time "
        f"{s['rig_time_s']:.0f} s (start-up, positioning at full fidelity, pauses) + drilling "
        f"{s['drilling_time_s']:.0f} s (coarse-step drilling model, the boom holding)",
        f"- positioning {s['positioning_s']:.0f} s, collaring {s['collaring_s']:.0f} s, "
        f"drilling {s['drilling_s']:.0f} s, retract {s['retract_s']:.0f} s; "
        f"{s['anti_jams']} anti-jamming retract(s)",
        f"- simulated in {s['wall_s']:.1f} s of wall time",
        "",
        f"![time breakdown]({figs['times']})",
        "",
        "## Accuracy",
        f"- laser positioning: true rig pose x {res.true_pose.x:.3f} m, y {res.true_pose.y:.3f} m,"
        f" heading {math.degrees(res.true_pose.heading):.2f}°; estimated x "
        f"{res.estimated_pose.x:.3f} m, y {res.estimated_pose.y:.3f} m, heading "
        f"{math.degrees(res.estimated_pose.heading):.2f}°",
        f"- collar error (face plane, true vs plan): mean {ce.get('mean', math.nan) * 1000:.1f} "
        f"mm, p95 {ce.get('p95', math.nan) * 1000:.1f} mm, max "
        f"{ce.get('max', math.nan) * 1000:.1f} mm; {s['within_tolerance']} of "
        f"{s['holes_drilled']} within the rig's {s['collar_tolerance_m'] * 1000:.0f} mm "
        "(jumbo_domain.md §1.6 quotes ≤ 10 mm for a simulated RL hole-seeker; no OEM figure)",
        *_tolerance_lines(s),
        f"- direction error: mean {de.get('mean', math.nan):.2f}°, max "
        f"{de.get('max', math.nan):.2f}°",
        "",
        f"![face view]({figs['face']})",
        "",
        f"![collar error]({figs['collar_error']})",
        "",
        "## Pauses and alarms",
    ]
    if not res.pauses and not res.alarms:
        lines.append("none")
    for p in res.pauses:
        lines.append(f"- pause at {p['t_s']:.1f} s for {p['duration_s']:.1f} s: {p['reason']} "
                     f"({'resumed' if p['resumed'] else 'not resumed'})")  # fmt: skip
    if res.alarms:
        lines += ["", "Alarm activations (status memory, this run):", ""]
        lines += ["| t (s) | code | source | priority | value |", "|---|---|---|---|---|"]
        for a in res.alarms:
            v = "" if a["value"] is None else f"{a['value']:.4g}"
            lines.append(
                f"| {a['t_s']:.2f} | {a['code']} | {a['source']} | {a['priority']} | {v} |"
            )
    lines += _mwd_lines(res, figs)
    skipped = [h for h in res.holes if h.status != "drilled" or h.reason]
    if skipped:
        lines += ["", "## Holes with a remark", "", "| hole | status | reason |", "|---|---|---|"]
        for h in skipped:
            lines.append(f"| {md_text(h.hole_id)} | {h.status} | {md_text(h.reason[:160])} |")
    lines += ["", f"Status memory: `{res.db}`; as-drilled log: as_drilled.csv / .parquet, "
              "MWD: mwd.parquet, quality log: quality_log.xml.", ""]  # fmt: skip
    return "\n".join(lines)


def carrier_markdown(cres: Any) -> list[str]:
    """The carrier section of a round on N booms (a CarrierRoundResult): per boom holes,
    utilisation, idle time; the allocation against the simple split; the distances."""
    s = cres.summary()["carrier"]
    al = s["allocation"]
    lines = [
        f"## Booms: carrier {md_text(s['name'])}, {s['booms']} booms",
        "",
        f"- round time (start to the last boom's last retract) **{s['round_time_s'] / 60:.1f} "
        f"min** ({s['round_time_s']:.0f} s of rig time"
        + (f"; drilling held for {s['drill_time_scale']:g} of the model's times"
           if s["drill_time_scale"] != 1.0 else "") + ")",
        f"- allocation **{al['method']}** (estimate {al['makespan_s']:.0f} s"
        + (f"; the simple split's {s['split_estimate_s']:.0f} s"
           if s.get("split_estimate_s") is not None else "")
        + "), keep-apart: the booms' swept capsules at their holes"
        + (f" and {al['separation_m']:.2f} m on the face" if al["separation_m"] > 0 else ""),
        "",
        "| boom | holes drilled | skipped | positioning (s) | drilling (s) | waiting (s): "
        "plan order / keep-apart / path blocked | replanned / refused moves | idle (s) | "
        "utilisation |",
        "|---|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for b in s["per_boom"]:
        w = b.get("waits_s", {})
        lines.append(
            f"| {md_text(b['name'])} | {b['holes_drilled']} | {b['holes_skipped']} | "
            f"{b['positioning_s']:.0f} | {b['drilling_s']:.0f} | {b['waiting_s']:.0f}: "
            f"{w.get('plan order', 0.0):.0f} / {w.get('keep-apart', 0.0):.0f} / "
            f"{w.get('path blocked', 0.0):.0f} | {b.get('replanned_moves', 0)} / "
            f"{b.get('refused_moves', 0)} | {b['idle_s']:.0f} | {b['utilisation'] * 100:.1f} % |"
        )
    t, mm = s["min_distance_true_m"], s["min_distance_measured_m"]

    def f(v: float | None) -> str:
        return "—" if v is None else f"{v:.3f} m"

    ct = s.get("closest_to_tunnel") or {}
    lines += [
        "",
        f"- minimum distances over the round (true joints, every 0.1 s): boom–boom "
        f"{f(t['boom_boom_m'])}, boom–carrier {f(t['boom_body_m'])}, boom–tunnel "
        f"{f(t['boom_tunnel_m'])}"
        + (f" ({md_text(ct.get('boom', ''))} {ct.get('part', '')} at hole "
           f"{md_text(ct.get('hole', ''))})" if ct.get("boom") else "")
        + f"; the rig's own (measured joints, every tick): boom–boom {f(mm['boom_boom_m'])}, "
        f"boom–tunnel {f(mm['boom_tunnel_m'])}; stop distances {s['stop_distance_m']:.2f} m "
        f"(booms), {s['tunnel_stop_distance_m']:.2f} m (tunnel)",
        f"- collisions (boom–boom or boom–carrier ≤ 0): {s['collision_samples']} of "
        f"{s['distance_samples']} samples; tunnel contact: {s['tunnel_contact_samples']} "
        f"samples; moves stopped short by the proximity check: {s['moves_stopped_short']}",
        "",
    ]  # fmt: skip
    return lines


def write_carrier_outputs(cres: Any, outdir: str | Path) -> dict[str, str]:
    """`write_outputs` of a round on N booms (every hole), with the carrier's summary.json
    (`CarrierRoundResult.summary`) and its section in report.md."""
    files = write_outputs(cres.round, outdir)
    d = Path(outdir)
    atomic_write_text(d / "summary.json", dump_json(cres.summary(), indent=1) + "\n")
    text = read_text_capped(d / "report.md").split("\n")
    text[4:4] = carrier_markdown(cres)
    atomic_write_text(d / "report.md", "\n".join(text))
    return files
