"""`jumboctl sim`: closed-loop runs of scenario files (thin layer over jumboctl.sim)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from jumboctl._json import os_error_text as _os_error_text

app = typer.Typer(help="Closed-loop simulation of a joint: controller + plant + sensors.")


#: Unit of every metric of jumboctl.sim.compute_metrics (times from the step / the impact).
METRIC_UNITS = {
    "rise_time": "s",
    "overshoot_pct": "% of the step",
    "settling_time": "s",
    "steady_state_error": "fraction of the step",
    "iae_step": "m*s",
    "disturbance_peak": "normalised output (x - x0)/x_ref",
    "disturbance_settling_time": "s from the impact",
    "disturbance_deviation_m": "m",
    "disturbance_peak_time": "s from the impact",
    "ripple_step_pp": "fraction of the step (peak-to-peak from 1.5 s after the step)",
    "ripple_impact_pp": "fraction of the step (peak-to-peak from 1.5 s after the impact)",
    "disturbance_exit_slope": "fraction of the step per s (where the recovery leaves its band)",
}


def _clean(v: float) -> float | None:
    return None if not math.isfinite(v) else v


@app.command("list")
def list_cmd(
    json_out: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """List the shipped scenarios."""
    from jumboctl.sim import list_scenarios, load_scenario

    rows = [(n, load_scenario(n).description) for n in list_scenarios()]
    if json_out:
        typer.echo(json.dumps([{"name": n, "description": d} for n, d in rows]))
        return
    for n, d in rows:
        typer.echo(f"{n:12s} {d}")


@app.command("run")
def run_cmd(
    scenario: Annotated[str, typer.Argument(help="scenario name (`jumboctl sim list`) or path")],
    controller: Annotated[str, typer.Option("--controller", "-c", help="fuzzy | pid")] = "fuzzy",
    plot: Annotated[Path | None, typer.Option("--plot", help="write a PNG of the run")] = None,
    csv: Annotated[Path | None, typer.Option("--csv", help="write the series as CSV")] = None,
    parquet: Annotated[
        Path | None, typer.Option("--parquet", help="write the series as Parquet")
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="print the metrics as JSON")] = False,
    engine: Annotated[
        str, typer.Option("--engine", help="compiled | reference (slow)")
    ] = "compiled",
) -> None:
    """Run one scenario with one controller; print its metrics (units in --json's "units")."""
    from jumboctl._outputs import check_output_target
    from jumboctl.errors import JumboctlError
    from jumboctl.sim import load_scenario, simulate
    from jumboctl.sim._analysis import compute_metrics

    try:
        sc = load_scenario(scenario)
        if controller not in ("fuzzy", "pid"):
            raise typer.BadParameter(
                f"{controller!r}; allowed: fuzzy, pid", param_hint="--controller"
            )
        if engine not in ("compiled", "reference"):
            raise typer.BadParameter(
                f"{engine!r}; allowed: compiled, reference", param_hint="--engine"
            )
        for out_path in (csv, parquet, plot):
            if out_path is not None:
                check_output_target(out_path)
        res = simulate(sc, controller, engine)  # type: ignore[arg-type]
    except JumboctlError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    except OSError as exc:
        typer.echo(f"error: {_os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    metrics = compute_metrics(res, sc)
    files = []
    try:
        if csv is not None:
            files.append(str(res.to_csv(csv)))
        if parquet is not None:
            files.append(str(res.to_parquet(parquet)))
        if plot is not None:
            from jumboctl.sim.plots import plot_run

            plot_run(res, f"{sc.name}, {controller}", path=plot)
            files.append(str(plot))
    except OSError as exc:
        typer.echo(f"error: {_os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    if json_out:
        out = {
            "scenario": sc.name,
            "controller": controller,
            "metrics": {k: _clean(v) for k, v in metrics.items()},
            "units": {k: METRIC_UNITS.get(k, "?") for k in metrics},
            "files": files,
        }
        typer.echo(json.dumps(out, indent=1))
        return
    typer.echo(f"scenario {sc.name}, controller {controller}, {len(res)} samples")
    for k, v in metrics.items():
        typer.echo(f"  {k:28s} {v:.5g}")
    for f in files:
        typer.echo(f"wrote {f}")


from jumboctl.cli._export_controller import register as _register_export  # noqa: E402

_register_export(app)
