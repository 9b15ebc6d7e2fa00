"""`jumboctl fis`: inspect, evaluate, plot and export fuzzy inference systems.

Each command is a thin layer over jumboctl.fuzzy (read_fis, FIS.evaluate, plots, write_fis).
SOURCE is a .fis file or the word `paper` (the seed paper's 49-rule fuzzy-PID FIS).
Indices on the command line are 1-based, like MATLAB's. Bad files and arguments print one
line to stderr and exit with status 2.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import sys
import warnings
from collections.abc import Iterator
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from jumboctl._io import atomic_write, atomic_write_text, read_text_capped
from jumboctl._json import dump_json as _dump
from jumboctl._json import os_error_text as _os_error_text
from jumboctl.errors import ConfigFormatError, JumboctlError
from jumboctl.fuzzy._fisfile import read_fis, rule_text, write_fis
from jumboctl.fuzzy._model import FIS, FisDefinitionError

app = typer.Typer(
    name="fis",
    help="Fuzzy inference systems: MATLAB .fis files and the paper's rule base.",
    no_args_is_help=True,
    add_completion=False,
)

SourceArg = Annotated[
    str, typer.Argument(metavar="FILE|paper", help="A MATLAB .fis file, or 'paper'.")
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]


#: Let negative numbers like -0.5 through as arguments (click would read them as options).
_NUMERIC_ARGS = {"ignore_unknown_options": True}

#: Upper bounds that keep memory and run time sane. The reference engine holds
#: 128 points x rules x outputs x NumSamplePoints floats at once (~0.3 GB at 1001 samples for
#: the paper's FIS); a gensurf grid costs grid^2 evaluations.
MAX_POINTS = 1001
MAX_GRID = 501


class OutOfRange(StrEnum):
    """What to do with an input outside its range (MATLAB: warning, no clipping)."""

    warning = "warning"
    error = "error"
    clip = "clip"
    none = "none"


class _UsageError(Exception):
    """A bad command-line argument (exit status 2)."""


@contextlib.contextmanager
def _clean_errors() -> Iterator[None]:
    """Turn expected errors into one stderr line and exit status 2 (no traceback)."""
    try:
        yield
    except OSError as exc:
        typer.echo(f"error: {_os_error_text(exc)}", err=True)
        raise typer.Exit(2) from None
    except (JumboctlError, FisDefinitionError, _UsageError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except ValueError as exc:  # e.g. out_of_range='error' raised by the engine
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


@contextlib.contextmanager
def _warnings_to_stderr() -> Iterator[None]:
    """Show library warnings (out-of-range input, no rule fired) as 'warning: ...' lines."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            seen: set[str] = set()
            for w in caught:
                msg = str(w.message)
                if msg not in seen:
                    seen.add(msg)
                    typer.echo(f"warning: {msg}", err=True)


def load_source(source: str) -> FIS:
    """`paper` -> jumboctl.fuzzy.paper_fuzzy_pid(); anything else -> read_fis(path).

    Warnings of the reader (old files with extra MF parameters) go to stderr when the file
    is read; a file that is then rejected prints only its one error line.
    """
    if source == "paper":
        from jumboctl.fuzzy.paper import paper_fuzzy_pid

        return paper_fuzzy_pid()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fis = read_fis(source)
    for w in caught:
        typer.echo(f"warning: {w.message}", err=True)
    return fis


def fis_to_dict(fis: FIS) -> dict[str, Any]:
    """The FIS as JSON-ready data (MATLAB names; rule matrix rows as in MATLAB)."""

    def var(v: Any) -> dict[str, Any]:
        return {
            "name": v.name,
            "range": list(v.range),
            "mfs": [{"name": m.name, "type": m.type, "params": list(m.params)} for m in v.mfs],
        }

    return {
        "name": fis.name,
        "type": fis.type,
        "version": fis.version,
        "and_method": fis.and_method,
        "or_method": fis.or_method,
        "imp_method": fis.imp_method,
        "agg_method": fis.agg_method,
        "defuzz_method": fis.defuzz_method,
        "inputs": [var(v) for v in fis.inputs],
        "outputs": [var(v) for v in fis.outputs],
        "rules": [
            {
                "antecedent": list(r.antecedent),
                "consequent": list(r.consequent),
                "weight": r.weight,
                "connection": r.connection,
                "text": rule_text(fis, r),
            }
            for r in fis.rules
        ],
        "rule_matrix": fis.rule_matrix().tolist(),
        "extra": [list(kv) for kv in fis.extra],
    }


def _num(x: float) -> str:
    return f"{x:.6g}"


#: Longest text put into a table cell (names and rules of any length stay in --json).
MAX_CELL = 80


def _short(text: str, limit: int = MAX_CELL) -> str:
    """`text` cut to `limit` characters with an ellipsis (rich tables of long text are slow)."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _check_points(points: int) -> None:
    if not 2 <= points <= MAX_POINTS:
        raise _UsageError(f"--points {points} is invalid; allowed: an integer 2 .. {MAX_POINTS}")


def _input_vector(fis: FIS, x: list[float]) -> np.ndarray:
    """One input vector from the command line: one finite value per input."""
    if len(x) != fis.n_inputs:
        raise _UsageError(
            f"FIS {_short(fis.name)!r} has {fis.n_inputs} inputs; got {len(x)} values"
        )
    for k, (v, var) in enumerate(zip(x, fis.inputs, strict=True), start=1):
        if not math.isfinite(v):
            raise _UsageError(
                f"X{k} ({_short(var.name)}) = {v} is invalid; allowed: a finite number "
                f"(range [{_num(var.range[0])}, {_num(var.range[1])}])"
            )
    return np.asarray([x], dtype=float)


@app.command("show")
def show(source: SourceArg, json_out: JsonOpt = False) -> None:
    """Show variables, membership functions and rules (words and MATLAB's rule matrix)."""
    with _clean_errors():
        fis = load_source(source)
    if json_out:
        typer.echo(_dump(fis_to_dict(fis), indent=2))
        return
    con = Console(width=max(Console().width, 120))
    sys_t = Table(title=f"FIS {_short(fis.name)!r}", show_header=False)
    for key, val in (
        ("Type", fis.type),
        ("Inputs / outputs / rules", f"{fis.n_inputs} / {fis.n_outputs} / {len(fis.rules)}"),
        ("AND / OR", f"{fis.and_method} / {fis.or_method}"),
        ("Implication / aggregation", f"{fis.imp_method} / {fis.agg_method}"),
        ("Defuzzification", fis.defuzz_method),
    ):
        sys_t.add_row(key, val)
    con.print(sys_t)
    var_t = Table(title="Variables and membership functions")
    for col in ("variable", "range", "MF", "type", "params (MATLAB order)"):
        var_t.add_column(col)
    for kind, variables in (("input", fis.inputs), ("output", fis.outputs)):
        for k, v in enumerate(variables, start=1):
            label = f"{kind} {k}: {_short(v.name)}"
            rng = f"[{_num(v.range[0])}, {_num(v.range[1])}]"
            if not v.mfs:
                var_t.add_row(label, rng, "-", "-", "-")
            for j, mf in enumerate(v.mfs):
                params = "[" + " ".join(_num(p) for p in mf.params) + "]"
                var_t.add_row(
                    label if j == 0 else "", rng if j == 0 else "", _short(mf.name), mf.type,
                    _short(params),
                )
    con.print(var_t)
    rule_t = Table(title="Rules")
    rule_t.add_column("#", justify="right")
    rule_t.add_column("rule")
    rule_t.add_column("matrix row: in, out (weight) : connection")
    for k, r in enumerate(fis.rules, start=1):
        row = (
            " ".join(str(i) for i in r.antecedent)
            + ", "
            + " ".join(str(i) for i in r.consequent)
            + f" ({_num(r.weight)}) : {r.connection}"
        )
        rule_t.add_row(str(k), _short(rule_text(fis, r), 4 * MAX_CELL), _short(row))
    con.print(rule_t)


def _evaluate(fis: FIS, X: np.ndarray, points: int, out_of_range: OutOfRange) -> np.ndarray:
    _check_points(points)
    with _warnings_to_stderr():
        return np.asarray(
            fis.evaluate(X, num_sample_points=points, out_of_range=out_of_range.value),
            dtype=float,
        ).reshape(X.shape[0], fis.n_outputs)


def read_input_csv(path: Path, n_inputs: int) -> np.ndarray:
    """Rows of `n_inputs` numbers from a CSV file; an optional header row is skipped.

    The read is capped (jumboctl._io.read_text_capped). Rows are split on commas (the csv
    module only for rows with quotes). Raises ConfigFormatError(path, line, problem) on a
    malformed row.
    """
    text = read_text_capped(path).removeprefix("\ufeff")
    lines = text.splitlines()
    first = _first_content_line(lines)
    rows: list[list[float]] = []
    for lineno, line in enumerate(lines, start=1):
        stripped = line.strip()
        if not stripped or stripped[0] == "#":
            continue
        fields = next(csv.reader([line])) if '"' in line else line.split(",")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            if not rows and lineno == first:
                continue  # header row
            bad = next(f for f in fields if not _is_float(f))
            raise ConfigFormatError(path, lineno, f"non-numeric field {bad.strip()!r}") from None
        if len(values) != n_inputs:
            raise ConfigFormatError(
                path, lineno, f"expected {n_inputs} values (one per input), got {len(values)}"
            )
        if not all(map(math.isfinite, values)):
            raise ConfigFormatError(path, lineno, "values must be finite")
        rows.append(values)
    if not rows:
        hint = (
            f" (line {first} was taken as a header; fields must be comma-separated numbers)"
            if first
            else ""
        )
        raise ConfigFormatError(path, None, "no data rows" + hint)
    return np.asarray(rows, dtype=float)


def _first_content_line(lines: list[str]) -> int:
    for lineno, line in enumerate(lines, start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            return lineno
    return 0


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _csv_text(fis: FIS, X: np.ndarray, Y: np.ndarray) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([v.name for v in fis.inputs] + [v.name for v in fis.outputs])
    buf.write("\n".join(",".join(map(repr, row)) for row in np.hstack([X, Y]).tolist()))
    buf.write("\n")
    return buf.getvalue()


@app.command("eval", context_settings=_NUMERIC_ARGS)
def eval_(
    source: SourceArg,
    x: Annotated[
        list[float] | None,
        typer.Argument(metavar="X1 X2 ...", help="One input vector (one value per input)."),
    ] = None,
    csv_in: Annotated[
        Path | None,
        typer.Option("--csv", help="Evaluate every row of this CSV file (header optional)."),
    ] = None,
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="Write the batch result CSV here.")
    ] = None,
    points: Annotated[
        int,
        typer.Option(
            "--points", help=f"Output sample points, MATLAB NumSamplePoints (2 .. {MAX_POINTS})."
        ),
    ] = 101,
    out_of_range: Annotated[
        OutOfRange,
        typer.Option(
            "--out-of-range",
            help="Input outside its range: warning (evaluate as given and warn, like MATLAB), "
            "error (exit 2), clip (clamp to the range), none (silently evaluate).",
        ),
    ] = OutOfRange.warning,
    json_out: JsonOpt = False,
) -> None:
    """Evaluate like MATLAB evalfis: one vector from arguments, or a batch from --csv."""
    with _clean_errors():
        fis = load_source(source)
        if (csv_in is None) == (not x):
            raise _UsageError("give either input values X1 X2 ... or --csv IN.csv (not both)")
        if csv_in is not None:
            X = read_input_csv(csv_in, fis.n_inputs)
        else:
            assert x is not None
            X = _input_vector(fis, x)
        if output is not None and csv_in is None:
            raise _UsageError("--output is for batch results; use it with --csv")
        Y = _evaluate(fis, X, points, out_of_range)
        if output is not None:
            atomic_write_text(output, _csv_text(fis, X, Y))
    if json_out:
        doc = {
            "fis": fis.name,
            "inputs": [v.name for v in fis.inputs],
            "outputs": [v.name for v in fis.outputs],
            "x": X.tolist(),
            "y": Y.tolist(),
        }
        if output is not None:
            doc["csv"] = str(output)
        typer.echo(_dump(doc))
    elif output is not None:
        typer.echo(f"wrote {len(Y)} rows to {output}")
    elif csv_in is not None:
        sys.stdout.write(_csv_text(fis, X, Y))
    else:
        con = Console(width=max(Console().width, 100))
        con.print(f"{_short(fis.name)}: evalfis at [" + " ".join(_num(v) for v in X[0]) + "]")
        t = Table()
        t.add_column("output")
        t.add_column("value", justify="right")
        for v, y in zip(fis.outputs, Y[0], strict=True):
            t.add_row(_short(v.name), f"{y:.6g}")
        con.print(t)


def _index(value: int, count: int, what: str) -> int:
    if not 1 <= value <= count:
        raise _UsageError(f"{what} {value} is invalid; allowed: 1 .. {count} (1-based)")
    return value - 1


@app.command("surface")
def surface(
    source: SourceArg,
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file to write.")],
    output_index: Annotated[
        int, typer.Option("--output-index", help="Which output (1-based, MATLAB OutputIndex).")
    ] = 1,
    all_outputs: Annotated[
        bool, typer.Option("--all", help="One PNG per output: NAME_<output>.png.")
    ] = False,
    input_x: Annotated[int, typer.Option("--x-input", help="Input on the x axis (1-based).")] = 1,
    input_y: Annotated[int, typer.Option("--y-input", help="Input on the y axis (1-based).")] = 2,
    grid: Annotated[
        int, typer.Option("--grid", help=f"Grid points per input (2 .. {MAX_GRID}).")
    ] = 31,
    points: Annotated[
        int, typer.Option("--points", help=f"Output sample points (2 .. {MAX_POINTS}).")
    ] = 101,
    json_out: JsonOpt = False,
) -> None:
    """Control surface of an output over two inputs (gensurf), as PNG; --json prints the grid."""
    from jumboctl.fuzzy.plots import plot_surface, surface_grid

    with _clean_errors():
        fis = load_source(source)
        _check_points(points)
        if not 2 <= grid <= MAX_GRID:
            raise _UsageError(f"--grid {grid} is invalid; allowed: an integer 2 .. {MAX_GRID}")
        ix = _index(input_x, fis.n_inputs, "--x-input")
        inputs: tuple[int, ...] = (ix,)
        if fis.n_inputs > 1:
            inputs = (ix, _index(input_y, fis.n_inputs, "--y-input"))
            if inputs[0] == inputs[1]:
                raise _UsageError("--x-input and --y-input must differ")
        if output.is_dir():  # with --all, DIR/ became DIR_<output>.png next to the directory
            raise _UsageError(
                f"--output {output} is a directory; give a file name, e.g. {output / 'surface.png'}"
            )
        if all_outputs:
            targets = [
                (k, output.with_name(f"{output.stem}_{v.name}{output.suffix or '.png'}"))
                for k, v in enumerate(fis.outputs)
            ]
        else:
            targets = [(_index(output_index, fis.n_outputs, "--output-index"), output)]
        docs = []
        with _warnings_to_stderr():
            for k, png in targets:
                opts = {"num_sample_points": points, "out_of_range": "none"}
                fig = plot_surface(fis, inputs, k, n=grid, **opts)
                atomic_write(png, lambda tmp, fig=fig: fig.savefig(tmp, dpi=110, format="png"))
                del fig
                if json_out:
                    gx, gy, Z = surface_grid(fis, inputs, k, n=grid, **opts)
                    docs.append(
                        {
                            "output": fis.outputs[k].name,
                            "png": str(png),
                            "x": gx.tolist(),
                            "y": None if gy is None else gy.tolist(),
                            "z": Z.tolist(),
                        }
                    )
    if json_out:
        names = [fis.inputs[i].name for i in inputs]
        typer.echo(_dump({"fis": fis.name, "inputs": names, "surfaces": docs}))
    else:
        for _, png in targets:
            typer.echo(f"wrote {png}")


@app.command("mf")
def mf(
    source: SourceArg,
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file to write.")],
) -> None:
    """Membership functions of every input and output (plotmf for all variables), as PNG."""
    from jumboctl.fuzzy.plots import plot_all_mfs

    with _clean_errors():
        fis = load_source(source)
        plot_all_mfs(fis, path=output)
    typer.echo(f"wrote {output}")


@app.command("rules", context_settings=_NUMERIC_ARGS)
def rules(
    source: SourceArg,
    x: Annotated[list[float], typer.Argument(metavar="X1 X2 ...", help="Input vector.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file to write.")],
    points: Annotated[
        int, typer.Option("--points", help=f"Output sample points (2 .. {MAX_POINTS}).")
    ] = 101,
) -> None:
    """Rule viewer for one input vector (MATLAB ruleview/plotrule), as PNG."""
    from jumboctl.fuzzy.plots import plot_rules

    with _clean_errors():
        fis = load_source(source)
        _input_vector(fis, x)
        _check_points(points)
        with _warnings_to_stderr():
            plot_rules(fis, x, num_sample_points=points, path=output)
    typer.echo(f"wrote {output}")


class ExportFormat(StrEnum):
    """Target of `fis export`: a MATLAB .fis file, or code (see jumboctl.fuzzy.export)."""

    fis = "fis"
    st = "st"
    plcopen = "plcopen"
    c = "c"


class ExportForm(StrEnum):
    """Form of the exported fuzzy system: lookup table (2 inputs) or exact inference."""

    lut = "lut"
    exact = "exact"


@app.command("export")
def export(
    source: SourceArg,
    output: Annotated[
        Path,
        typer.Option(
            "--output", "-o", help=".fis file to write (--format fis), or a directory (code)."
        ),
    ],
    fmt: Annotated[
        ExportFormat,
        typer.Option(
            "--format",
            help="fis (MATLAB .fis), st (IEC 61131-3 Structured Text), plcopen (PLCopen XML), "
            "c (C99 header + source).",
        ),
    ] = ExportFormat.fis,
    form: Annotated[
        ExportForm,
        typer.Option(
            "--form", help="lut (bilinear table, 2 inputs, stated error bound) or exact (C; ST and "
            "PLCopen for Mamdani systems)."
        ),
    ] = ExportForm.lut,
    lut_points: Annotated[
        int, typer.Option("--lut-points", help="Table points per input (2 .. 401).")
    ] = 61,
    json_out: JsonOpt = False,
) -> None:
    """Write a FIS (e.g. `paper`) as a MATLAB .fis file, or as PLC / C code into a directory."""
    with _clean_errors():
        fis = load_source(source)
        if fmt == ExportFormat.fis:
            write_fis(fis, output)
            written = [output]
            bound = None
        else:
            from jumboctl.fuzzy.export import fis_export, write_files

            if not 2 <= lut_points <= 401:
                raise _UsageError(f"--lut-points {lut_points} is invalid; allowed: 2 .. 401")
            files, block = fis_export(fis, fmt.value, form.value, lut_points)  # type: ignore[arg-type]
            written = write_files(files, output)
            eb = block.error_bound
            bound = None if eb is None else eb.tolist()
    if json_out:
        doc: dict[str, Any] = {
            "fis": fis.name,
            "format": fmt.value,
            "files": list(map(str, written)),
        }
        if fmt != ExportFormat.fis:
            doc["form"] = form.value
            doc["lut_error_bound"] = bound
        typer.echo(_dump(doc))
        return
    for path in written:
        typer.echo(f"wrote {path}")
    if bound is not None:
        names = ", ".join(
            f"{_short(v.name)} {e:.3g}" for v, e in zip(fis.outputs, bound, strict=True)
        )
        typer.echo(f"lookup table {lut_points} x {lut_points}; stated error bound: {names}")
