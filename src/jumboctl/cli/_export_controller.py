"""`jumboctl sim export-controller SCENARIO --format st|plcopen|c --output DIR`.

Generates the scenario's fuzzy PID (its [controller.pid] and [controller.fuzzy] tables, its
rule base and sign convention) as PLC or C code with jumboctl.fuzzy.export. Registered on the
`sim` group by `register(app)`; bad input prints one line and exits with status 2.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from jumboctl._json import dump_json, os_error_text


class ControllerFormat(StrEnum):
    """Code targets of the controller export."""

    st = "st"
    plcopen = "plcopen"
    c = "c"


def export_controller(
    scenario: Annotated[str, typer.Argument(help="scenario name (`jumboctl sim list`) or path")],
    output: Annotated[Path, typer.Option("--output", "-o", help="directory to write into")],
    fmt: Annotated[
        ControllerFormat,
        typer.Option("--format", help="st (IEC 61131-3 ST), plcopen (PLCopen XML), c (C99)"),
    ] = ControllerFormat.st,
    name: Annotated[
        str, typer.Option("--name", help="block name (C prefix / ST FB_<name>)")
    ] = "fuzzy_pid",
    json_out: Annotated[bool, typer.Option("--json", help="print the files as JSON")] = False,
) -> None:
    """Write the scenario's fuzzy PID as code for a PLC (ST, PLCopen XML) or for C."""
    from jumboctl.errors import JumboctlError
    from jumboctl.fuzzy.export import controller_files, write_files
    from jumboctl.sim import load_scenario
    from jumboctl.sim._run import build_run, rule_base

    try:
        sc = load_scenario(scenario)
        setup = build_run(sc, "fuzzy")
        fis = rule_base(sc.controller.fuzzy_error)
        files = controller_files(setup.fuzzy, fis, fmt.value, name)
        written = write_files(files, output)
    except OSError as exc:
        typer.echo(f"error: {os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    except (JumboctlError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    p = setup.fuzzy
    inference = (
        f"lookup table {p.lut_points} x {p.lut_points}"
        if p.use_lookup_table
        else ("exact inference" if fmt == ControllerFormat.c or fis.type == "mamdani"
              else "lookup table 61 x 61")
    )
    if json_out:
        doc = {
            "scenario": sc.name,
            "format": fmt.value,
            "inference": inference,
            "files": [str(w) for w in written],
        }
        typer.echo(dump_json(doc))
        return
    for w in written:
        typer.echo(f"wrote {w}")
    typer.echo(f"controller of scenario {sc.name}: fuzzy PID, inference by {inference}")


def register(app: typer.Typer) -> None:
    """Add the command to the `sim` group."""
    app.command("export-controller")(export_controller)
