"""`jumboctl runtime`: the control runtime in a process of its own, and tools that watch it.

    jumboctl runtime run [--dir D] [--speed S] [--rt-priority P] [--cpu N] [--mlock] ...
        run a runtime in the foreground (Ctrl-C or `runtime stop` ends it; the rig is left
        safe and its status memory closed); `serve --runtime D` and other clients attach
    jumboctl runtime status [--dir D] [--json]     state, scan and lateness, overruns
    jumboctl runtime estop  [--dir D]              the e-stop through the board's word
    jumboctl runtime stop   [--dir D]              ask the runtime to stop

D defaults to jumboctl.runtime.default_run_dir('rig'). Thin layer over jumboctl.runtime.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated

import typer

from jumboctl.cli._common import AllocationOpt, CarrierOpt, DrillModelOpt, clean_errors

app = typer.Typer(
    name="runtime",
    help="The control runtime in its own process: run, status, estop, stop.",
    no_args_is_help=True,
    add_completion=False,
)

DirOpt = Annotated[Path | None, typer.Option("--dir", help="Run directory (socket, board).")]


def _dir(d: Path | None) -> Path:
    from jumboctl.runtime import default_run_dir

    return d if d is not None else default_run_dir("rig")


@app.command("run")
def run_cmd(
    run_dir: DirOpt = None,
    speed: Annotated[float, typer.Option("--speed", help="Rig time per wall time (0.1-20).")] = 1.0,
    plan: Annotated[str, typer.Option("--plan", help="Plan file, example or none.")] = "example",
    rig: Annotated[str, typer.Option("--rig", help="Rig data set (name or TOML).")] = "default",
    controller: Annotated[
        str | None, typer.Option("--controller", help="fuzzy | pid (default: the data set's).")
    ] = None,
    db: Annotated[Path, typer.Option("--db", help="Status memory (SQLite).")] = Path(
        "out/runtime/rig.db"
    ),
    seed: Annotated[int, typer.Option("--seed", help="Noise seed.")] = 0,
    rt_priority: Annotated[
        int, typer.Option("--rt-priority", help="SCHED_FIFO priority (0: normal scheduling).")
    ] = 0,
    cpu: Annotated[
        list[int] | None, typer.Option("--cpu", help="Pin the runtime to this CPU (repeatable).")
    ] = None,
    mlock: Annotated[bool, typer.Option("--mlock", help="Lock the runtime's memory.")] = False,
    bus: Annotated[
        str | None, typer.Option("--bus", help="virtual: the I/O over CANopen nodes.")
    ] = None,
    drill_time_scale: Annotated[
        float,
        typer.Option("--drill-time-scale",
                     help="With --drill-model side: shorten drilling in the round (0-1]."),
    ] = 1.0,
    drill_model: DrillModelOpt = None,
    carrier: CarrierOpt = None,
    allocation: AllocationOpt = "ortools",
) -> None:
    """Run the control runtime in the foreground until Ctrl-C or `jumboctl runtime stop`."""
    with clean_errors():
        import signal

        from jumboctl.runtime import RuntimeConfig, RuntimeHost

        d = _dir(run_dir)
        cfg = RuntimeConfig(
            speed=speed, rig=rig, controller=controller, plan=None if plan == "none" else plan,
            db=str(db), seed=seed, rt_priority=rt_priority, cpus=tuple(cpu or ()), mlock=mlock,
            bus=bus, drill_time_scale=drill_time_scale,
            drill_model=drill_model or ("side" if carrier else "rig"), carrier=carrier,
            allocation=allocation,
        )  # fmt: skip
        host = RuntimeHost(cfg, d)
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: host.stop())
        what = f"carrier {carrier}" if carrier else f"rig {rig}"
        typer.echo(f"jumboctl runtime in {d} ({what}, speed {speed:g}x, memory {db}); "
                   "Ctrl-C stops", err=True)  # fmt: skip
        host.run()
        if host.error is not None:
            raise typer.Exit(1)


@app.command("status")
def status_cmd(
    run_dir: DirOpt = None,
    last: Annotated[int, typer.Option("--last", help="Ticks of the statistics (1-4096).")] = 4096,
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """The running runtime's state, scan time, lateness and overruns (read off its board)."""
    with clean_errors():
        from jumboctl.errors import ParameterError
        from jumboctl.runtime import RuntimeClient

        if not 1 <= last <= 4096:
            raise ParameterError("--last", last, "1..4096")
        c = RuntimeClient(_dir(run_dir))
        try:
            d = c.diagnostics(last)
            data = c.snapshot_data
            out = {**d, "running": c.running, "state_reason": data.get("state_reason"),
                   "control": data.get("control"), "operation": data.get("operation"),
                   "age_s": time.time() - c.board.counters()["heartbeat"]}  # fmt: skip
        finally:
            c.close()
        if as_json:
            typer.echo(json.dumps(out))
            return
        ms = 1e3

        def fmt(st: dict[str, float] | None) -> str:
            if not st:
                return "-"
            return ", ".join(f"{k} {st[k] * ms:.2f} ms" for k in ("p50", "p99", "max"))

        live = "running" if out["running"] else "NOT running"
        typer.echo(f"runtime pid {out['pid']}: {live}, rig {out['state']} "
                   f"({out['state_reason'] or '-'}), rig time {out['rig_time_s']:.2f} s, "
                   f"{out['ticks']} ticks, {out['overruns']} overruns")  # fmt: skip
        typer.echo(f"scan     {fmt(out['scan_s'])}")
        typer.echo(f"lateness {fmt(out['lateness_s'])}   ({out['window']} ticks, period "
                   f"{out['period_s'] * ms:.1f} ms, {out['scheduling']})")  # fmt: skip


@app.command("estop")
def estop_cmd(run_dir: DirOpt = None) -> None:
    """E-stop the running rig (the board's e-stop word: no queue in between)."""
    with clean_errors():
        from jumboctl.runtime import StatusBoard

        b = StatusBoard.attach(_dir(run_dir) / "board")
        try:
            b.request_estop("e-stop (jumboctl runtime estop)")
        finally:
            b.close()
        typer.echo("e-stop requested", err=True)


@app.command("stop")
def stop_cmd(run_dir: DirOpt = None) -> None:
    """Ask the running runtime to stop (the rig is left safe, its memory closed)."""
    with clean_errors():
        from jumboctl.runtime import RuntimeClient

        c = RuntimeClient(_dir(run_dir))
        try:
            c.shutdown("jumboctl runtime stop")
        finally:
            c.close()
