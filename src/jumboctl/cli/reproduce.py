"""`jumboctl reproduce`: re-run the seed paper's section 3 and check it (thin layer over
jumboctl.sim.reproduce)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    """Add the top-level `reproduce` command to ``app``."""
    app.command("reproduce")(reproduce_cmd)


def reproduce_cmd(
    outdir: Annotated[Path, typer.Option("--outdir", help="output directory")] = Path(
        "out/reproduce"
    ),
    json_file: Annotated[
        Path | None,
        typer.Option("--json", help="also write metrics and time series (every 10th sample)"),
    ] = None,
    scenario: Annotated[
        list[str] | None,
        typer.Option(
            "--scenario",
            help="scenario name or path (repeatable; default: paper, paper_linear, jumbo_lift)",
        ),
    ] = None,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the PNG figures")] = False,
    inference: Annotated[
        str,
        typer.Option(
            "--inference",
            help="fuzzy inference: 'exact' (the paper's Mamdani system at every sample, "
            "default) or 'table' (the scenario's lookup table); the other one is reported "
            "beside it",
        ),
    ] = "exact",
) -> None:
    """Run the paper, paper_linear and jumbo_lift scenarios with both controllers; write
    figures, report.md.

    Exits 1 unless every tolerance band and ordering stated in the scenario files holds in at
    least one paper scenario (paper, paper_*) and in every other scenario.
    """
    from rich.console import Console
    from rich.table import Table

    from jumboctl._json import os_error_text
    from jumboctl.errors import JumboctlError
    from jumboctl.sim.reproduce import (
        DEFAULT_SCENARIOS,
        METRIC_LABELS,
        inference_label,
        is_paper,
        reproduce,
    )

    console = Console(stderr=False)
    if inference not in ("exact", "table"):
        typer.echo(f"error: --inference {inference!r}: allowed 'exact' or 'table'", err=True)
        raise typer.Exit(2)
    names = tuple(scenario) if scenario else DEFAULT_SCENARIOS
    try:
        with console.status("reproducing the seed paper ...") as status:
            outcome = reproduce(
                outdir,
                names,
                json_path=json_file,
                figures=not no_figures,
                progress=lambda msg: status.update(msg),
                inference=inference,
            )
    except JumboctlError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    except OSError as exc:  # an output path that cannot be created or written
        typer.echo(f"error: {os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    for name, o in outcome.outcomes.items():
        table = Table(
            title=f"scenario {name}: paper vs this project "
            f"(inference: {inference_label(o.scenario)})"
        )
        table.add_column("metric")
        for c in o.results:
            label = "fuzzy PID" if c == "fuzzy" else "PID"
            table.add_column(f"paper {label}", justify="right")
            table.add_column(f"this {label}", justify="right")
        for m, (label, unit) in METRIC_LABELS.items():
            row = [f"{label} [{unit}]"]
            for c in o.results:
                pv = o.scenario.paper.get(c, {}).get(m, "")
                v = o.metrics[c][m]
                row += [str(pv), "n/a" if v != v else f"{v:.3f}"]
            table.add_row(*row)
        console.print(table)
        for chk in o.checks:
            mark = "[green]pass[/green]" if chk["passed"] else "[red]FAIL[/red]"
            console.print(f"  {mark} {chk['text']}")
        kind = "paper scenario" if is_paper(name) else "scenario"
        console.print(f"  {kind} {name} ({o.scenario.plant.model} plant): {o.bands_held}")
        if o.alternate is not None:
            console.print(
                f"  with the fuzzy PID on the {o.alternate['inference']} instead: "
                f"{o.alternate['held']} of {len(o.alternate['checks'])} checks hold"
            )
    for f in outcome.files:
        console.print(f"wrote {f}")
    if not outcome.passed:
        console.print(
            "[red]no paper scenario holds every band, or another scenario fails a band[/red]"
        )
        raise typer.Exit(1)
    held = [n for n, o in outcome.outcomes.items() if is_paper(n) and o.passed]
    console.print(
        "[green]every band holds in "
        + (", ".join(held) if held else "every scenario run")
        + " (and in every other scenario)[/green]"
    )
