"""`jumboctl log`: query, export and check the rig's operating-status memory (jumboctl.rig).

DB is a status-memory database written by the rig program (SQLite, schema in
docs/status_memory.md). Times: t is rig time in s (since the run started), wall is Unix time in
s (shown as ISO 8601 UTC in tables). Filters: --run ID, --since/--until T (rig time, s,
inclusive), --source S (events, alarms, modes: source; moves: move id; rounds: round id),
--kind K (events: kind; alarms: code; moves, rounds: phase), --limit N (first N rows).
Bad input prints one line ``error: ...`` to stderr and exits with status 2; `log check` exits
with status 1 when the integrity check finds a problem.
"""

from __future__ import annotations

import contextlib
import json
import math
import sqlite3
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from jumboctl._json import dump_json, os_error_text
from jumboctl.errors import ConfigFormatError, JumboctlError, ParameterError

# jumboctl.rig is imported inside the commands: every group module is imported when the CLI
# starts, and the rig package (the whole control program) should not slow `jumboctl fis ...`.
#: The tables of the status memory (tests hold this equal to jumboctl.rig._memory.TABLES).
TABLES: tuple[str, ...] = ("runs", "events", "alarms", "modes", "moves", "snapshots", "rounds")

app = typer.Typer(
    name="log",
    help="Operating-status memory of the rig: show, export, check.",
    no_args_is_help=True,
    add_completion=False,
)

DbArg = Annotated[Path, typer.Argument(metavar="DB", help="Status-memory database file.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print strict JSON (t in s of rig time).")]
# Numbers are taken as text and parsed here, so that a bad one is a one-line error.
RunOpt = Annotated[str | None, typer.Option("--run", metavar="ID", help="Run id.")]
SinceOpt = Annotated[str | None, typer.Option("--since", metavar="T", help="Rig time >= T (s).")]
UntilOpt = Annotated[str | None, typer.Option("--until", metavar="T", help="Rig time <= T (s).")]
SourceOpt = Annotated[
    str | None,
    typer.Option("--source", metavar="S", help="Source (move id in moves, round id in rounds)."),
]
KindOpt = Annotated[
    str | None,
    typer.Option("--kind", metavar="K", help="Event kind (alarm code; phase in moves, rounds)."),
]
LimitOpt = Annotated[str | None, typer.Option("--limit", metavar="N", help="At most N rows.")]


_FILTER_KEYS = frozenset({"run", "since", "until", "source", "kind", "limit"})


@contextlib.contextmanager
def _clean_errors() -> Iterator[None]:
    """Expected errors become one stderr line and exit status 2 (never a traceback)."""
    try:
        yield
    except OSError as exc:
        typer.echo(f"error: {os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    except ParameterError as exc:
        if exc.key in _FILTER_KEYS:  # the library names the keyword; the user typed the option
            exc = ParameterError(f"--{exc.key}", exc.value, exc.allowed)
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except (JumboctlError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except sqlite3.Error as exc:
        typer.echo(f"error: database error ({exc})", err=True)
        raise typer.Exit(2) from None


def _int(key: str, text: str | None, low: int) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise ParameterError(key, text, f"an integer >= {low}") from None
    if value < low:
        raise ParameterError(key, text, f"an integer >= {low}")
    return value


def _float(key: str, text: str | None) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(key, text, "a finite number of seconds (rig time)") from None
    if not math.isfinite(value):
        raise ParameterError(key, text, "a finite number of seconds (rig time)")
    return value


def _table(name: str) -> str:
    if name not in TABLES:
        raise ParameterError("--table", name, " | ".join(TABLES))
    return name


def _filters(
    run: str | None,
    since: str | None,
    until: str | None,
    source: str | None,
    kind: str | None,
    limit: str | None,
) -> dict[str, Any]:
    return {
        "run": _int("--run", run, 1),
        "since": _float("--since", since),
        "until": _float("--until", until),
        "source": source,
        "kind": kind,
        "limit": _int("--limit", limit, 0),
    }


def _iso(wall: float | None) -> str:
    if wall is None:
        return ""
    return datetime.fromtimestamp(wall, UTC).isoformat(timespec="milliseconds")


def _cell(name: str, value: Any) -> str:
    if value is None:
        return ""
    if name == "wall":
        return _iso(value)
    if isinstance(value, dict | list):
        return json.dumps(value, separators=(",", ":"))
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


@app.command("show")
def show(
    db: DbArg,
    table: Annotated[
        str, typer.Option("--table", help="Table: " + " | ".join(TABLES) + ".")
    ] = "events",
    run: RunOpt = None,
    since: SinceOpt = None,
    until: UntilOpt = None,
    source: SourceOpt = None,
    kind: KindOpt = None,
    limit: LimitOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Rows of one table, oldest first (a table, or JSON with --json)."""
    from jumboctl.rig._memory import UNITS, MemoryReader

    with _clean_errors():
        name = _table(table)
        filters = _filters(run, since, until, source, kind, limit)
        with MemoryReader(db) as reader:
            rows = reader.query(name, **filters)
            columns = reader.columns(name)
    if json_out:
        doc = {
            "db": str(db),
            "table": name,
            "filters": {k: v for k, v in filters.items() if v is not None},
            "units": UNITS,
            "count": len(rows),
            "rows": rows,
        }
        typer.echo(dump_json(doc, indent=2))
        return
    t = Table(title=f"{db} : {name} ({len(rows)} rows; t in s of rig time, wall UTC)")
    for c in columns:
        t.add_column(c, justify="right" if c in ("id", "run", "t", "priority", "value") else "left")
    for row in rows:
        t.add_row(*(Text(_cell(c, row.get(c))) for c in columns))  # Text: no markup
    Console().print(t)


@app.command("export")
def export(
    db: DbArg,
    table: Annotated[str, typer.Option("--table", help="Table: " + " | ".join(TABLES) + ".")],
    csv_path: Annotated[
        Path | None, typer.Option("--csv", metavar="FILE", help="Write CSV here.")
    ] = None,
    parquet_path: Annotated[
        Path | None, typer.Option("--parquet", metavar="FILE", help="Write Parquet here.")
    ] = None,
    run: RunOpt = None,
    since: SinceOpt = None,
    until: UntilOpt = None,
    source: SourceOpt = None,
    kind: KindOpt = None,
    limit: LimitOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Write one table's rows (filtered) to CSV or Parquet; JSON columns stay JSON text."""
    from jumboctl.rig._memory import MemoryReader

    with _clean_errors():
        name = _table(table)
        if (csv_path is None) == (parquet_path is None):
            raise ValueError("give exactly one of --csv FILE or --parquet FILE")
        filters = _filters(run, since, until, source, kind, limit)
        if csv_path is not None:
            out, fmt = csv_path, "csv"
        else:
            assert parquet_path is not None
            out, fmt = parquet_path, "parquet"
        from jumboctl._outputs import check_outputs

        check_outputs({f"--{fmt}": out}, inputs=[db], kinds={f"--{fmt}": fmt})
        with MemoryReader(db) as reader:
            n = reader.export(name, out, fmt="csv" if fmt == "csv" else "parquet", **filters)
    if json_out:
        typer.echo(
            dump_json({"db": str(db), "table": name, "format": fmt, "path": str(out), "rows": n})
        )
        return
    typer.echo(f"wrote {n} rows of {name} to {out} ({fmt})")


@app.command("check")
def check(db: DbArg, json_out: JsonOpt = False) -> None:
    """Schema version, PRAGMA integrity_check and the record count of every table."""
    from jumboctl.rig._memory import MemoryReader

    counts: dict[str, int] | None = None
    counts_error = ""
    with _clean_errors(), MemoryReader(db) as reader:
        meta = reader.meta()
        version = reader.schema_version
        integrity = reader.integrity()
        try:
            counts = reader.counts()
        except ConfigFormatError as exc:  # a damaged file may not even count its rows
            if integrity == "ok":
                raise
            counts_error = exc.problem
    ok = integrity == "ok"
    if json_out:
        doc: dict[str, Any] = {
            "db": str(db),
            "schema": meta.get("schema"),
            "schema_version": version,
            "created": meta.get("created"),
            "integrity": integrity,
            "ok": ok,
            "counts": counts,
        }
        if counts_error:
            doc["counts_error"] = counts_error
        typer.echo(dump_json(doc, indent=2))
    else:
        typer.echo(f"{db}: {meta.get('schema')} schema version {version}")
        typer.echo(f"integrity: {integrity}")
        if counts is None:
            typer.echo(f"counts: unavailable ({counts_error})")
        for name, n in (counts or {}).items():
            typer.echo(f"  {name:<10} {n:>10}")
    if not ok:
        raise typer.Exit(1)
