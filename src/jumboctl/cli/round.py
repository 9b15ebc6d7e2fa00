"""`jumboctl round`: drill a whole round on the simulated rig and write the as-drilled report.

Thin layer over jumboctl.plan._round / _report. PLAN is a plan file or 'example'. Exit status:
0 the round finished (or stopped as an injected fault made it), 1 it was aborted without an
injected cause, 2 bad argument or file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from jumboctl._json import dump_json as _dump
from jumboctl.cli._common import check_seed, clean_errors
from jumboctl.cli.plan import load
from jumboctl.errors import ParameterError


def register(app: typer.Typer) -> None:
    """Add the top-level `round` command."""
    app.command("round")(round_cmd)


def round_cmd(
    plan: Annotated[str | None, typer.Argument(help="Plan file or 'example'.")] = None,
    rig: Annotated[Path | None, typer.Option("--rig", help="Rig data set TOML.")] = None,
    controller: Annotated[str, typer.Option("--controller", help="fuzzy | pid.")] = "fuzzy",
    db: Annotated[Path, typer.Option("--db", help="Status memory (SQLite).")] = Path(
        "out/round.db"
    ),
    outdir: Annotated[Path, typer.Option("--outdir", help="Report directory.")] = Path("out/round"),
    resume: Annotated[
        Path | None, typer.Option("--resume", help="Resume the unfinished round of this DB.")
    ] = None,
    inject_fault: Annotated[
        list[str] | None,
        typer.Option(
            "--inject-fault",
            help="JOINT:KIND@T (s after the round starts), as in `jumboctl rig move`.",
        ),
    ] = None,
    estop_at: Annotated[
        float | None, typer.Option("--estop-at", help="Press the e-stop T s into the round.")
    ] = None,
    max_holes: Annotated[
        int | None, typer.Option("--max-holes", help="Stop after N holes (resume later).")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Noise seed.")] = 0,
    bus: Annotated[
        str | None,
        typer.Option("--bus", help="virtual: run the rig over the CANopen bus (jumboctl bus)."),
    ] = None,
    booms: Annotated[
        int | None,
        typer.Option("--booms", help="Drill on N booms (1, 2, 3: carriers one/two/three_boom)."),
    ] = None,
    carrier: Annotated[
        str | None, typer.Option("--carrier", help="Drill on a carrier data set (name or TOML).")
    ] = None,
    allocation: Annotated[
        str, typer.Option("--allocation", help="ortools | split (with --booms/--carrier).")
    ] = "ortools",
    drill_time_scale: Annotated[
        float,
        typer.Option("--drill-time-scale",
                     help="With --booms/--carrier: hold each hole for this share of its drilling "
                     "time (0 < S <= 1; records keep the model's times)."),
    ] = 1.0,
    time_limit: Annotated[
        float, typer.Option("--time-limit", help="With --booms/--carrier: the allocation's "
                            "OR-Tools search (s); its local search takes at most 4x as long.")
    ] = 5.0,
    feed_roll: Annotated[
        bool, typer.Option("--feed-roll/--no-feed-roll", help="With --booms/--carrier: roll "
                           "the feed so that the boom lies inside it, off the tunnel wall.")
    ] = True,
    tunnel_zones: Annotated[
        bool, typer.Option("--tunnel-zones/--no-tunnel-zones", help="With --booms/--carrier: "
                           "the rig's tunnel slow-down and stop zones (the plan's profile).")
    ] = True,
    mwd: Annotated[
        Path | None,
        typer.Option("--mwd", help="MWD directory, a Parquet file per hole (default OUTDIR/mwd)."),
    ] = None,
    drill_model: Annotated[
        str,
        typer.Option("--drill-model", help="rig: drill every hole on the rig (1 ms fast task); "
                     "side: the coarse-step side model (fast)."),
    ] = "rig",
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Drill a round: laser positioning, IK, sequencing, moves, drilling, as-drilled report."""
    from rich.progress import BarColumn, Progress, TextColumn

    from jumboctl.cli.rig import _parse_faults
    from jumboctl.plan._report import write_outputs
    from jumboctl.plan._round import RoundSettings, resume_round, run_round

    with clean_errors():
        if (plan is None) == (resume is None):
            raise ParameterError("PLAN / --resume", None, "exactly one of PLAN or --resume DB")
        if estop_at is not None and not (math.isfinite(estop_at) and 0 <= estop_at <= 36000):
            raise ParameterError("--estop-at", estop_at, "0 <= T <= 36000 s")
        if max_holes is not None and max_holes < 0:
            raise ParameterError("--max-holes", max_holes, ">= 0")
        faults = tuple(_parse_faults(inject_fault or []))
        check_seed(seed)
        if booms is not None or carrier is not None:
            _check_carrier_options(booms, carrier, allocation, drill_time_scale, resume=resume,
                                   faults=faults, estop_at=estop_at, bus=bus, rig=rig,
                                   max_holes=max_holes, controller=controller)  # fmt: skip
            if not (math.isfinite(time_limit) and 0.0 < time_limit <= 600.0):
                raise ParameterError("--time-limit", time_limit, "0 < T <= 600 s")
        from jumboctl._io import check_sqlite_file
        from jumboctl._outputs import check_outputs
        from jumboctl.plan._report import OUTPUT_FILES

        the_db = resume if resume is not None else db
        plan_file = None if plan in (None, "example") else Path(str(plan))
        check_outputs(  # the output policy: no report file is the db, the plan or the rig file
            {"--db": the_db, **{f"--outdir {n}": outdir / n for n in OUTPUT_FILES}},
            inputs=[x for x in (plan_file, rig) if x is not None and Path(x).exists()],
        )
        if Path(the_db).exists():
            check_sqlite_file(the_db)
        mwd_dir = mwd if mwd is not None else outdir / "mwd"
        if mwd_dir.exists() and not mwd_dir.is_dir():
            raise ParameterError("--mwd", str(mwd_dir), "a directory (this is a file)")
        prog = Progress(
            TextColumn("holes {task.completed:.0f}/{task.total:.0f}"), BarColumn(),
            TextColumn("{task.fields[t]:.0f} s simulated"), disable=as_json, transient=True,
        )  # fmt: skip
        with prog:
            task = prog.add_task("round", total=1, t=0.0)

            def tick(k: int, n: int, t: float) -> None:
                prog.update(task, completed=k, total=n, t=t)

            cres = None
            if booms is not None or carrier is not None:
                from jumboctl.plan._carrier_round import run_carrier_round

                cfg = _carrier(booms, carrier)
                p = load(plan)  # type: ignore[arg-type]
                s = RoundSettings(seed=seed)
                cres = run_carrier_round(p, cfg, s, db, allocation=allocation,
                                         drill_time_scale=drill_time_scale, progress=tick,
                                         time_limit=time_limit, feed_roll=feed_roll,
                                         tunnel_check=tunnel_zones)  # fmt: skip
                res = cres.round
            elif resume is not None:
                res = resume_round(resume, progress=tick)
            else:
                p = load(plan)  # type: ignore[arg-type]
                s = RoundSettings(
                    controller=controller, seed=seed, faults=faults, estop_at=estop_at,
                    rig=None if rig is None else str(rig), bus=bus, drill_model=drill_model,
                )  # fmt: skip
                res = run_round(p, s, db, progress=tick, max_holes=max_holes)
        if cres is not None:
            from jumboctl.plan._report import write_carrier_outputs

            files = write_carrier_outputs(cres, outdir)
        else:
            files = write_outputs(res, outdir, mwd_dir)
    out: dict[str, Any] = {**(res.summary() if cres is None else cres.summary()), "files": files,
                      "mwd": None if cres is not None else res.mwd_files}
    if as_json:
        typer.echo(_dump(out))
    else:
        ce = out["collar_error_m"] or {}
        typer.echo(
            f"round {out['round_id']}: {out['state']}; {out['holes_drilled']}/"
            f"{out['holes_planned']} holes drilled, {out['holes_skipped']} skipped; "
            f"{out['round_time_s'] / 60:.1f} min round time (this run: {out['rig_time_s']:.0f} s "
            f"rig, {out['drilling_time_s']:.0f} s drilling); collar error mean "
            f"{ce.get('mean', math.nan) * 1000:.1f} mm, max {ce.get('max', math.nan) * 1000:.1f} mm"
        )
        if cres is not None:
            c = out["carrier"]
            typer.echo(
                f"carrier {c['name']}, {c['booms']} booms, allocation "
                f"{c['allocation']['method']}: round time {c['round_time_s'] / 60:.1f} min; "
                + "; ".join(f"{b['name']} {b['holes_drilled']} holes, "
                            f"{b['utilisation'] * 100:.0f} % busy, idle {b['idle_s']:.0f} s"
                            for b in c["per_boom"])
                + f"; min boom-boom {_m(c['min_distance_true_m']['boom_boom_m'])}, "
                f"boom-tunnel {_m(c['min_distance_true_m']['boom_tunnel_m'])}"
            )  # fmt: skip
        typer.echo(f"report: {files['report']}; status memory: {out['db']}")
        md = res.mwd_files or {"holes": {}}
        rates = [h["rate_hz"] for h in md["holes"].values()]
        if rates:
            typer.echo(f"MWD: {len(rates)} holes at {min(rates):.1f}-{max(rates):.1f} Hz in "
                       f"{md['dir']} (Parquet per hole), {md['iredes']} (IREDES-style)")
    caused = bool(faults) or estop_at is not None
    if res.state == "aborted" and not caused:
        raise typer.Exit(1)


def _m(v: float | None) -> str:
    return "-" if v is None else f"{v:.3f} m"


def _check_carrier_options(
    booms: int | None, carrier: str | None, allocation: str, scale: float, **others: Any
) -> None:
    """--booms / --carrier: one of them, and none of the single-boom round's options."""
    if booms is not None and carrier is not None:
        raise ParameterError("--booms / --carrier", f"{booms} / {carrier}", "one of them")
    if booms is not None and booms not in (1, 2, 3):
        raise ParameterError("--booms", booms, "1 | 2 | 3 (or --carrier NAME)")
    if allocation not in ("ortools", "split"):
        raise ParameterError("--allocation", allocation, "ortools | split")
    if not (math.isfinite(scale) and 0.0 < scale <= 1.0):
        raise ParameterError("--drill-time-scale", scale, "0 < S <= 1")
    names = {"resume": "--resume", "faults": "--inject-fault", "estop_at": "--estop-at",
             "bus": "--bus", "rig": "--rig", "max_holes": "--max-holes"}  # fmt: skip
    for k, opt in names.items():
        v = others[k]
        if v not in (None, ()):
            raise ParameterError(opt, str(v), "not with --booms/--carrier (single-boom round only)")
    if others["controller"] != "fuzzy":
        raise ParameterError("--controller", others["controller"],
                             "fuzzy with --booms/--carrier (the carrier's rig data)")  # fmt: skip


def _carrier(booms: int | None, carrier: str | None) -> Any:
    from jumboctl.rig import load_carrier

    if carrier is None:
        carrier = {1: "one_boom", 2: "two_boom", 3: "three_boom"}[int(booms or 1)]
    return load_carrier(carrier)[0]
