"""What the CLI groups share: the one-line error contract for expected errors."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Annotated

import typer

from jumboctl._json import os_error_text
from jumboctl.errors import JumboctlError


@contextlib.contextmanager
def clean_errors() -> Iterator[None]:
    """Expected errors -> one stderr line ``error: ...`` (whitespace collapsed) and exit 2."""
    try:
        yield
    except OSError as exc:
        typer.echo(f"error: {os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    except (JumboctlError, ValueError) as exc:
        typer.echo(f"error: {' '.join(str(exc).split())}", err=True)
        raise typer.Exit(2) from None


#: Largest seed a command accepts: it is stored in SQLite and Parquet as a signed 64-bit integer.
MAX_SEED = 2**63 - 1


def check_seed(seed: int | None, flag: str = "--seed") -> int | None:
    """``seed`` if 0 <= seed <= MAX_SEED (None passes); ParameterError naming the flag."""
    from jumboctl.errors import ParameterError

    if seed is not None and not 0 <= seed <= MAX_SEED:
        raise ParameterError(flag, seed, f"an integer in 0 .. 2**63 - 1 ({MAX_SEED})")
    return seed


# options of the runtime's launchers (`jumboctl runtime run`, `jumboctl serve`), declared once
DrillModelOpt = Annotated[
    str | None,
    typer.Option("--drill-model", help="rig: drill each hole on the rig (1 ms fast task); "
                 "side: the side model (with --drill-time-scale < 1). Default: rig, "
                 "side with --carrier."),
]  # fmt: skip
CarrierOpt = Annotated[
    str | None,
    typer.Option("--carrier", help="N booms on one carrier: a carrier data set "
                 "(two_boom, three_boom, ... or a TOML path)."),
]  # fmt: skip
AllocationOpt = Annotated[
    str, typer.Option("--allocation", help="With --carrier: ortools | split (holes to booms).")
]
