"""`jumboctl` entry point: registers one Typer sub-app per command group.

Every bad input ends the same way: one line ``error: ...`` on stderr and exit status 2. The
commands print their own errors; `run` adds the usage errors of the argument parser (a wrong
type, a missing argument, a bad choice, an unknown option), which Typer would otherwise draw as
a multi-line box, and catches any jumboctl error, file-system error or MemoryError a command let
through. ``--help`` (and a group called without a command) prints the help and exits 0.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from typing import Annotated

import typer

# Typer ships its own copy of click; its exception types live here.
from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError

import jumboctl

app = typer.Typer(
    name="jumboctl",
    help="Control system and simulator for the boom of a tunnel drill jumbo.",
    no_args_is_help=True,
    add_completion=False,
)

# (module under jumboctl.cli, command-group name). A module exposes either a Typer
# sub-app `app` (a group) or a `register(app)` function (top-level commands).
_GROUPS: list[tuple[str, str]] = [
    ("fis", "fis"),
    ("plant", "plant"),
    ("boom", "boom"),
    ("sim", "sim"),
    ("reproduce", ""),
    ("rig", "rig"),
    ("log", "log"),
    ("plan", "plan"),
    ("round", ""),
    ("bus", "bus"),
    ("tune", ""),
    ("serve", ""),
    ("runtime", "runtime"),
    ("opcua", ""),
]


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"jumboctl {jumboctl.__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            help="print the version and exit",
            callback=_version_callback,
            is_eager=True,
        ),
    ] = False,
) -> None:
    """Control system and simulator for the boom of a tunnel drill jumbo."""


def _register() -> None:
    for module_name, group in _GROUPS:
        mod = importlib.import_module(f"jumboctl.cli.{module_name}")
        if hasattr(mod, "register"):
            mod.register(app)
        else:
            app.add_typer(mod.app, name=group)


_register()


def _one_line(text: str) -> str:
    """``text`` with its lines joined by '; ' (an error is one line on stderr)."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def _usage_text(exc: ClickException) -> str:
    msg = _one_line(exc.format_message())
    ctx = getattr(exc, "ctx", None)
    if isinstance(exc, UsageError) and ctx is not None:
        return f"{ctx.command_path}: {msg} (see --help)"
    return msg


def run(argv: Sequence[str] | None = None) -> int:
    """Run the CLI on ``argv`` (default sys.argv[1:]); the exit status (0 ok, 2 bad input)."""
    from jumboctl._json import os_error_text
    from jumboctl.errors import JumboctlError

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        rv = app(args=args, prog_name="jumboctl", standalone_mode=False)
    except NoArgsIsHelpError as exc:
        typer.echo(exc.ctx.get_help())
        return 0
    except ClickException as exc:
        typer.echo(f"error: {_usage_text(exc)}", err=True)
        return 2
    except typer.Abort:
        typer.echo("error: aborted", err=True)
        return 130
    except JumboctlError as exc:
        typer.echo(f"error: {_one_line(str(exc))}", err=True)
        return 2
    except ArithmeticError as exc:  # a numerical corner no check foresaw: still one line
        typer.echo(
            f"error: numerical failure ({type(exc).__name__}: {_one_line(str(exc))})", err=True
        )
        return 2
    except MemoryError:
        typer.echo("error: out of memory (the input or the run is too large)", err=True)
        return 2
    except BrokenPipeError:
        return 1
    except OSError as exc:
        typer.echo(f"error: {_one_line(os_error_text(exc))}", err=True)
        return 2
    return rv if isinstance(rv, int) else 0


def main() -> None:
    """Run the CLI and exit with its status."""
    sys.exit(run())


if __name__ == "__main__":
    main()
