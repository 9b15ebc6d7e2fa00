"""`jumboctl plan`: drill plans (show, validate, design, export, sequence).

Thin layer over jumboctl.plan. PLAN is a file (.xml IREDES DRPPlan, .json, .csv) or the word
``example`` (the built-in example plan). Exit status: 0 ok, 1 `validate` found errors,
2 bad argument or file (one line on stderr).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from jumboctl._json import dump_json as _dump
from jumboctl._outputs import check_outputs
from jumboctl.cli._common import clean_errors

app = typer.Typer(
    name="plan",
    help="Drill plans: show, validate, design from a tunnel profile, export, sequence.",
    no_args_is_help=True,
    add_completion=False,
)

JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]
OutOpt = Annotated[
    Path | None, typer.Option("--output", "-o", help="Write the plan (.xml, .json, .csv).")
]
PlanArg = Annotated[str, typer.Argument(help="Plan file (.xml IREDES, .json, .csv) or 'example'.")]


#: Boom pivot stand-off behind the face (m) that `--standoff` accepts: the boom's reach.
STANDOFF_RANGE = (1.0, 20.0)


def check_standoff(standoff: float) -> float:
    """``--standoff`` within `STANDOFF_RANGE` (ParameterError otherwise)."""
    from jumboctl._io import finite_number

    lo, hi = STANDOFF_RANGE
    return finite_number(standoff, "--standoff", lo, hi, "m (boom pivot behind the face)")


def load(spec: str, fmt: str | None = None) -> Any:
    """The plan named on the command line (a file or 'example')."""
    from jumboctl.plan import example_plan, load_plan

    if spec == "example":
        return example_plan()
    return load_plan(Path(spec), fmt)


@app.command("show")
def show(plan: PlanArg, json_out: JsonOpt = False, holes: bool = typer.Option(
        False, "--holes", help="List every hole.")) -> None:  # fmt: skip
    """Summary of a plan (counts by type, drill metres, extents, warnings)."""
    with clean_errors():
        p = load(plan)
        s = p.summary()
        s["warnings"] = list(p.warnings)
        if json_out or holes:
            s["hole_list"] = [h.to_dict() for h in p.holes]
        if json_out:
            typer.echo(_dump(s))
            return
        con = Console()
        con.print(f"[bold]{p.plan_id}[/bold] {p.name}")
        con.print(
            f"{p.n_holes} holes, {s['drill_metres_m']:.1f} drill metres, round "
            f"{p.round_length:g} m; by type: "
            + ", ".join(f"{k} {v}" for k, v in s["by_type"].items() if v)  # type: ignore[union-attr]
        )
        if p.profile is not None:
            con.print(
                f"profile {p.profile.shape} {p.profile.width:g} x {p.profile.height:g} m, "
                f"{s['area_m2']:.2f} m², {s['holes_per_m2']:.2f} holes/m²"
            )
        for w in p.warnings:
            con.print(f"[yellow]warning:[/yellow] {w}")
        if holes:
            t = Table("id", "type", "collar y,z (m)", "length (m)", "look-out (deg)", "dia (mm)")
            for h in p.holes:
                t.add_row(
                    h.hole_id,
                    h.hole_type,
                    f"{h.collar[1]:+.3f}, {h.collar[2]:.3f}",
                    f"{h.length:.3f}",
                    "" if h.lookout is None else f"{math.degrees(h.lookout):.2f}",
                    f"{h.diameter * 1000:.0f}",
                )
            con.print(t)


@app.command("validate")
def validate(
    plan: PlanArg,
    reach: bool = typer.Option(
        False, "--reach", help="Also solve IK for every hole (default rig, 7.5 m stand-off)."
    ),
    standoff: float = typer.Option(7.5, "--standoff", help="Boom pivot behind the face (m)."),
    json_out: JsonOpt = False,
) -> None:
    """Check a plan: file format, collars inside the profile, overlaps; exit 1 on errors."""
    with clean_errors():
        from jumboctl.plan import validate_plan

        check_standoff(standoff)
        p = load(plan)
        findings = [f.to_dict() for f in validate_plan(p)]
        for w in p.warnings:
            findings.append({"level": "warning", "hole": "", "message": w})
        if reach:
            from jumboctl.plan import default_pose, plan_targets
            from jumboctl.plan._sequence import rig_envelope

            env = rig_envelope()
            pose, mount = default_pose(env.boom, standoff)
            tg = plan_targets(p, env.boom, pose, mount, envelope=env)
            for hid, why in tg.skipped.items():
                findings.append({"level": "error", "hole": hid, "message": why})
        n_err = sum(f["level"] == "error" for f in findings)
        out = {
            "plan_id": p.plan_id,
            "holes": p.n_holes,
            "errors": n_err,
            "warnings": len(findings) - n_err,
            "findings": findings,
            "valid": n_err == 0,
        }
        if json_out:
            typer.echo(_dump(out))
        else:
            for f in findings:
                typer.echo(f"{f['level']}: {f['hole'] or '-'}: {f['message']}")
            typer.echo(
                f"{p.plan_id}: {p.n_holes} holes, {n_err} error(s), {out['warnings']} warning(s)"
            )
    if n_err:
        raise typer.Exit(1)


@app.command("design")
def design(
    width: float = typer.Option(6.0, "--width", help="Tunnel width (m)."),
    height: float = typer.Option(5.5, "--height", help="Tunnel height (m)."),
    shape: str = typer.Option("horseshoe", "--shape", help="horseshoe | d-shape | arch-wall."),
    arch_radius: float | None = typer.Option(None, "--arch-radius", help="Arch radius (m)."),
    round_length: float = typer.Option(4.5, "--round-length", help="Hole depth (m)."),
    diameter_mm: float = typer.Option(45.0, "--diameter", help="Blasthole diameter (mm)."),
    relief_mm: float = typer.Option(102.0, "--relief-diameter", help="Relief hole diameter (mm)."),
    plan_id: str = typer.Option("DESIGN", "--id", help="Plan id."),
    output: OutOpt = None,
    json_out: JsonOpt = False,
) -> None:  # fmt: skip
    """Design a hole layout from a tunnel profile (rules and sources in the output)."""
    with clean_errors():
        from jumboctl.plan import DesignRules, TunnelProfile, design_plan, save_plan

        prof = TunnelProfile(shape, width, height, arch_radius)  # type: ignore[arg-type]
        rules = DesignRules(diameter=diameter_mm / 1000.0, relief_diameter=relief_mm / 1000.0)
        if output is not None:
            check_outputs({"--output": output}, kinds={"--output": "plan"})
        res = design_plan(prof, round_length, rules, plan_id=plan_id)
        if output is not None:
            save_plan(res.plan, output)
        out = {
            "summary": res.plan.summary(),
            "numbers": res.numbers,
            "rationale": list(res.rationale),
            "output": None if output is None else str(output),
        }
        if json_out:
            typer.echo(_dump(out))
            return
        s = res.plan.summary()
        typer.echo(f"{res.plan.name}: {s['holes']} holes ({s['by_type']})")
        for line in res.rationale:
            typer.echo(f"- {line}")
        if output is not None:
            typer.echo(f"wrote {output}")


@app.command("export")
def export(
    plan: PlanArg,
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Target file (.xml, .json, .csv).")
    ],
    fmt: str | None = typer.Option(None, "--format", help="xml | json | csv (default: suffix)."),
    json_out: JsonOpt = False,
) -> None:
    """Convert a plan to IREDES XML, JSON or CSV."""
    with clean_errors():
        from jumboctl.plan import save_plan

        inputs = [] if plan == "example" else [Path(plan)]
        check_outputs({"--output": output}, inputs, {} if fmt else {"--output": "plan"})
        p = load(plan)
        save_plan(p, output, fmt)
        if json_out:
            typer.echo(_dump({"plan_id": p.plan_id, "holes": p.n_holes, "output": str(output)}))
        else:
            typer.echo(f"wrote {output} ({p.n_holes} holes)")


@app.command("sequence")
def sequence_cmd(
    plan: PlanArg,
    method: str = typer.Option("lkh", "--method", help="lkh | nearest | rows | plan | all."),
    standoff: float = typer.Option(7.5, "--standoff", help="Boom pivot behind the face (m)."),
    precedence: str = typer.Option("types", "--precedence", help="types | plan | none."),
    json_out: JsonOpt = False,
) -> None:
    """Hole order minimising the boom's joint-space positioning time."""
    with clean_errors():
        from jumboctl.plan import METHODS, MotionLimits, default_pose, plan_targets, sequence
        from jumboctl.plan._sequence import rig_envelope

        check_standoff(standoff)
        p = load(plan)
        env = rig_envelope()
        pose, mount = default_pose(env.boom, standoff)
        tg = plan_targets(p, env.boom, pose, mount, envelope=env)
        lim = MotionLimits.from_rig()
        methods = list(METHODS) if method == "all" else [method]
        res = [sequence(tg, lim, m, precedence=precedence).summary(p) for m in methods]  # type: ignore[arg-type]
        out = {"plan_id": p.plan_id, "reachable": len(tg.index), "skipped": tg.skipped,
               "sequences": res}  # fmt: skip
        if json_out:
            typer.echo(_dump(out))
            return
        for r in res:
            typer.echo(
                f"{r['method']:8s} {r['total_positioning_s']:9.2f} s  {len(r['order'])} holes"
            )  # type: ignore[arg-type]
        for hid, why in tg.skipped.items():
            typer.echo(f"skipped {hid}: {why}")
