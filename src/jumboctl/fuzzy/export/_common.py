"""What the C and Structured Text generators share: the data of a block, and number text.

A fuzzy system is exported in one of two forms:

* ``lut``: a 2-input FIS as its bilinear lookup table (jumboctl.fuzzy._lookup: grid over the
  input ranges, inputs clamped to the grid), with the table's stated error bound
  ``LookupTable.max_error`` per output against the exact engine;
* ``exact``: the inference itself (jumboctl.fuzzy._compiled.eval_packed, MATLAB evalfis
  semantics): input MFs evaluated at run time, output MFs pre-sampled on the output grids
  (Mamdani) or the Sugeno coefficients. Every input MF type except gbellmf (which needs pow)
  is supported.

The fuzzy PID block implements jumboctl.control._fuzzy_pid.fuzzy_pid_step and
jumboctl.control._pid.pid_step_ref: quantisation and
saturation of (e, ec), inference, gain update (additive or accumulating) and limits, then the
PID with setpoint weights, filtered derivative (backward Euler or Tustin, fixed Tf or Kd/(Kp N)),
output limits, anti-windup (clamping or back-calculation), manual mode with bumpless return and
the fault rule (non-finite r or y: output 0, latched), and the noise treatment of the fuzzy
correction (FP_EC_ALPHA first-order filter on ec, FP_E_DB deadband on E, FP_KP_STEP..FP_KD_STEP
gain rate limits; each stage is emitted when the packing has its index). `pid_constants`
refuses a packing that carries any other parameter with a value other than 0, so a controller
option added later cannot be exported silently without its code.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from jumboctl.errors import ParameterError

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from jumboctl.control._fuzzy_pid import FuzzyPIDParams
    from jumboctl.fuzzy._compiled import PackedFIS
    from jumboctl.fuzzy._lookup import LookupTable
    from jumboctl.fuzzy._model import FIS

Form = Literal["lut", "exact"]

#: Largest finite double: stands for +-inf in limits (min(max(x, -BIG), BIG) == x for finite x).
BIG = 1.7976931348623157e308


_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def comment_text(text: str, limit: int = 300) -> str:
    """``text`` safe inside a C block comment or an ST (* *) comment: one line (control
    characters become spaces), comment delimiters broken up, at most ``limit`` characters."""
    s = _CONTROL.sub(" ", str(text))[:limit]
    for a, b in (("*/", "* /"), ("/*", "/ *"), ("(*", "( *"), ("*)", "* )"), ("??", "? ?")):
        while a in s:
            s = s.replace(a, b)
    return s


def check_identifier(name: str, key: str = "--name") -> str:
    """``name`` if it is already a C / IEC identifier (letter first, then letters, digits and
    single underscores, at most 48); ParameterError otherwise (never renamed silently)."""
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z](?:_?[A-Za-z0-9])*", name) or (
        len(name) > 48
    ):
        raise ParameterError(
            key, name, "an identifier: a letter, then letters, digits and single underscores "
            "(at most 48)"
        )  # fmt: skip
    return name


def identifier(name: str, prefix: str = "") -> str:
    """A C / IEC identifier from `name`: letters, digits and single underscores only."""
    s = re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_") or "fis"
    if s[0].isdigit():
        s = "f_" + s
    return prefix + s[:48]


def c_num(x: float) -> str:
    """A C double literal that reads back to exactly x (infinities as +-DBL_MAX)."""
    x = float(x)
    if math.isinf(x):
        return repr(math.copysign(BIG, x))
    if math.isnan(x):
        raise ParameterError("value", x, "a finite number (NaN cannot be exported)")
    s = repr(x)
    return s if ("." in s or "e" in s) else s + ".0"


def st_num(x: float) -> str:
    """An IEC 61131-3 LREAL literal (digits '.' digits [E exponent]) that reads back to x."""
    s = c_num(x)
    mant, _, exp = s.partition("e")
    if "." not in mant:
        mant += ".0"
    return f"{mant}E{exp}" if exp else mant


@dataclass(frozen=True)
class FisBlock:
    """Everything a generator needs for one fuzzy system block."""

    name: str  # identifier
    fis: FIS
    form: Form
    n_in: int
    n_out: int
    lut: LookupTable | None
    packed: PackedFIS | None

    @property
    def error_bound(self) -> NDArray[np.float64] | None:
        """The lookup table's stated error bound per output (None for the exact form)."""
        return None if self.lut is None else self.lut.max_error


def fis_block(
    fis: FIS, form: Form = "lut", lut_points: int = 61, num_sample_points: int = 101,
    name: str | None = None,
) -> FisBlock:
    """Collect the data of `fis` for export in `form` ('lut' needs exactly 2 inputs)."""
    from jumboctl.fuzzy._compiled import pack
    from jumboctl.fuzzy._lookup import to_lookup_table

    ident = identifier(name or fis.name)
    if form == "lut":
        if fis.n_inputs != 2:
            raise ParameterError(
                "form", form, f"'exact' for a FIS with {fis.n_inputs} inputs (lut needs 2)"
            )
        lut = to_lookup_table(fis, lut_points)
        return FisBlock(ident, fis, form, 2, fis.n_outputs, lut, None)
    if form != "exact":
        raise ParameterError("form", form, "'lut' or 'exact'")
    for var in fis.inputs:
        for mf in var.mfs:
            if mf.type == "gbellmf":
                raise ParameterError(
                    "form", form, f"'lut' (input {var.name!r} MF {mf.name!r} is a gbellmf, which "
                    "needs pow; the exact export uses only fabs and exp)"
                )
    packed = pack(fis, num_sample_points)
    return FisBlock(ident, fis, form, fis.n_inputs, fis.n_outputs, None, packed)


def pid_constants(params: FuzzyPIDParams, fis: FIS) -> dict[str, float]:
    """Named constants of the fuzzy PID from `params.pack(fis)` (name -> value).

    Names are the index names of jumboctl.control._pid (P_*) and _fuzzy_pid (FP_*) without the
    prefix. Raises ParameterError if the packing holds an index this generator does not
    implement with a value other than 0 (a newer controller option).
    """
    from jumboctl.control import _fuzzy_pid as fz
    from jumboctl.control import _pid as pid

    p = params.pack(fis)
    names: dict[int, str] = {}
    for mod, prefix in ((pid, "P_"), (fz, "FP_")):
        for key, value in vars(mod).items():
            if key.startswith(prefix) and isinstance(value, int) and key != "P_":
                names.setdefault(value, key[len(prefix):])
    out = {}
    for idx in range(p.shape[0]):
        key = names.get(idx, f"UNNAMED_{idx}")
        if key not in KNOWN_PID_KEYS and p[idx] != 0.0:
            raise ParameterError(
                f"controller parameter {key}", float(p[idx]),
                "0 (a controller option this code generator does not implement)",
            )
        out[key] = float(p[idx])
    return out


#: The packed parameters the generated fuzzy PID implements.
KNOWN_PID_KEYS = frozenset(
    {
        "TS", "B", "C", "TF", "N", "TUSTIN", "U_MIN", "U_MAX", "AW", "KB", "LATCH",
        "KP0", "KI0", "KD0", "KE", "KEC", "K1", "K2", "K3", "KP_MIN", "KP_MAX", "KI_MIN",
        "KI_MAX", "KD_MIN", "KD_MAX", "SCALE", "EC_DERIV", "ACCUM", "USE_LUT", "E_LO", "E_HI",
        "EC_LO", "EC_HI",
        # noise treatment of the fuzzy correction (issue 14): generated when packed
        "EC_ALPHA", "E_DB", "KP_STEP", "KI_STEP", "KD_STEP",
    }
)
