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

            if resume is not None:
                res = resume_round(resume, progress=tick)
            else:
                p = load(plan)  # type: ignore[arg-type]
                s = RoundSettings(
                    controller=controller, seed=seed, faults=faults, estop_at=estop_at,
                    rig=None if rig is None else str(rig), bus=bus, drill_model=drill_model,
                )  # fmt: skip
                res = run_round(p, s, db, progress=tick, max_holes=max_holes)
        files = write_outputs(res, outdir, mwd_dir)
    out: dict[str, Any] = {**res.summary(), "files": files, "mwd": res.mwd_files}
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
        typer.echo(f"report: {files['report']}; status memory: {out['db']}")
        md = res.mwd_files or {"holes": {}}
        rates = [h["rate_hz"] for h in md["holes"].values()]
        if rates:
            typer.echo(f"MWD: {len(rates)} holes at {min(rates):.1f}-{max(rates):.1f} Hz in "
                       f"{md['dir']} (Parquet per hole), {md['iredes']} (IREDES-style)")
    caused = bool(faults) or estop_at is not None
    if res.state == "aborted" and not caused:
        raise typer.Exit(1)
