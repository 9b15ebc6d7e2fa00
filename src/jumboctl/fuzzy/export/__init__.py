"""Code export: a fuzzy system and the paper's fuzzy PID as PLC and C code.

Formats
-------
st        IEC 61131-3 Structured Text: FB_<fis> (exact Mamdani inference with loops over the
          rule base, or the lookup-table form with its stated error bound) and,
          for the controller, FB_<controller> (fuzzy PID: quantisation factors, inference, gain
          limits, PID with anti-windup and output limits; call once per sample time)
plcopen   the same function blocks in a PLCopen XML (TC6 v2.01) project file
c         C99 header + source per block (no allocation; only fabs and exp from libm);
          the fuzzy system in lookup-table or exact form (exact: MATLAB evalfis semantics)

API
---
fis_files(fis, fmt, form, lut_points) -> {filename: text}
controller_files(params, fis, fmt, name) -> {filename: text}     (includes the FIS block)
write_files(files, outdir) -> [paths]                             (atomic writes)
fis_block(fis, form, lut_points) -> FisBlock                      (data behind the code)

Equations and the choices shared by the generators: jumboctl.fuzzy.export._common.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

from jumboctl.errors import ParameterError
from jumboctl.fuzzy.export._common import FisBlock, Form, check_identifier, fis_block

if TYPE_CHECKING:
    from jumboctl.control._fuzzy_pid import FuzzyPIDParams
    from jumboctl.fuzzy._model import FIS

Format = Literal["st", "plcopen", "c"]
FORMATS: tuple[str, ...] = ("st", "plcopen", "c")

__all__ = [
    "FORMATS",
    "FisBlock",
    "controller_files",
    "fis_block",
    "fis_export",
    "fis_files",
    "write_files",
]


def _check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise ParameterError("format", fmt, " | ".join(FORMATS))


def _block_files(block: FisBlock, fmt: str) -> dict[str, str]:
    from jumboctl.fuzzy.export import _c, _st

    if fmt == "c":
        return {f"{block.name}.h": _c.fis_header(block), f"{block.name}.c": _c.fis_source(block)}
    if block.form == "exact":
        return {f"{block.name}.st": _st.fis_st_exact(block)}
    return {f"{block.name}.st": _st.fis_st(block)}


def fis_files(
    fis: FIS,
    fmt: str,
    form: Form = "lut",
    lut_points: int = 61,
    num_sample_points: int = 101,
) -> dict[str, str]:
    """Files (name -> text) of the fuzzy system block in `fmt` ('st' and 'plcopen': lut only)."""
    return fis_export(fis, fmt, form, lut_points, num_sample_points)[0]


def fis_export(
    fis: FIS,
    fmt: str,
    form: Form = "lut",
    lut_points: int = 61,
    num_sample_points: int = 101,
) -> tuple[dict[str, str], FisBlock]:
    """`fis_files` and the FisBlock behind them (its `error_bound` for the lookup form)."""
    from jumboctl.fuzzy.export._plcopen import plcopen_xml

    _check_format(fmt)
    if fmt != "c" and form == "exact" and fis.type != "mamdani":
        raise ParameterError("form", form, "'lut' for a Sugeno system in st and plcopen "
                             "(the exact Structured Text is Mamdani inference)")  # fmt: skip
    block = fis_block(fis, form, lut_points, num_sample_points)
    files = _block_files(block, fmt)
    if fmt == "plcopen":
        return {f"{block.name}.xml": plcopen_xml(files[f"{block.name}.st"], block.name)}, block
    return files, block


def controller_files(
    params: FuzzyPIDParams, fis: FIS, fmt: str, name: str = "fuzzy_pid"
) -> dict[str, str]:
    """Files of the fuzzy PID block `name` and its inference block.

    Inference form. C: the lookup table of `params` when params.use_lookup_table, otherwise
    the exact form (jumboctl.fuzzy.export._c). st / plcopen: exact Mamdani inference with loops
    over the rule base (jumboctl.fuzzy.export._st.fis_st_exact) whatever the table setting,
    because a table written as an ST array initialiser is more than PLC tooling reads (blark
    needs over 4 GB for a 61 x 61 table); the FB's comment states the table's error bound when
    the simulated controller uses one. A Sugeno system in st / plcopen is exported as a table
    (lut_points of `params` if it uses one, else 61).
    """
    from jumboctl.fuzzy.export import _c, _st
    from jumboctl.fuzzy.export._plcopen import plcopen_xml

    _check_format(fmt)
    ident = check_identifier(name)
    if fmt != "c" and fis.type == "mamdani":
        form, n = "exact", params.lut_points
    elif params.use_lookup_table:
        form, n = "lut", params.lut_points
    else:
        form, n = ("exact", params.lut_points) if fmt == "c" else ("lut", 61)
    block = fis_block(fis, form, n, params.num_sample_points, name=f"{ident}_fis")  # type: ignore[arg-type]
    files = _block_files(block, fmt)
    if fmt != "c" and form == "exact" and params.use_lookup_table:
        from jumboctl.fuzzy._lookup import to_lookup_table

        bound = ", ".join(f"{e:.3g}" for e in to_lookup_table(fis, n).max_error)
        note = _st._comment(
            f"The simulated controller uses a {n} x {n} lookup table of this system; this "
            f"block computes the exact inference the table approximates (stated table error "
            f"per output: {bound})."
        )
        text = files[f"{block.name}.st"]
        at = text.index(f"FUNCTION_BLOCK {_st.fis_fb_name(block)}\n")
        at = text.index("\n", at) + 1
        files[f"{block.name}.st"] = text[:at] + note + "\n" + text[at:]
    if fmt == "c":
        files[f"{ident}.h"] = _c.pid_header(ident, block.name)
        files[f"{ident}.c"] = _c.pid_source(ident, block.name, params, fis)
        return files
    st = files[f"{block.name}.st"] + "\n" + _st.pid_st(ident, _st.fis_fb_name(block), params, fis)
    if fmt == "plcopen":
        return {f"{ident}.xml": plcopen_xml(st, ident)}
    return {f"{ident}.st": st}


def write_files(files: dict[str, str], outdir: str | Path) -> list[Path]:
    """Write `files` into `outdir` (created if missing), each atomically; returns the paths."""
    from jumboctl._io import atomic_write_text

    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise OSError(20, "not a directory (--output takes a directory for code export)", str(out))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(out)) from exc
    return [atomic_write_text(out / fname, text) for fname, text in files.items()]
