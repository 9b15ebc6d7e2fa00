"""Lookup tables: a 2-input FIS sampled on a grid, read back by bilinear interpolation.

The classic industrial form of a fuzzy controller (MathWorks, "Implement Fuzzy PID Controller
in Simulink Using Lookup Table": evalfis over a grid feeding a 2-D Lookup Table).

Orientation: table[k, i, j] = output k of the FIS at (x0, x1) = (g0[i], g1[j]), i.e. the first
axis follows the FIS's FIRST input. (The MathWorks example fills LookUpTableData(i, j) where
(j, i) is meant, a bug hidden by its symmetric surface; this module is tested with an
asymmetric FIS.)

Bilinear interpolation in cell [g0[i], g0[i+1]] x [g1[j], g1[j+1]], tx, ty in [0, 1]:
    f = (1-tx)(1-ty) T[i,j] + tx(1-ty) T[i+1,j] + (1-tx) ty T[i,j+1] + tx ty T[i+1,j+1].
Inputs outside the grid are clamped to it (the table's edge values; status bit 1 is returned).

Error report, per output k, against the exact engine (MATLAB semantics, 101 samples):

* `measured_error[k]`: the largest |table - FIS| on the check grid, the table grid refined
  `check_refine` times along each axis (check_refine = 2 gives the nodes, the cell midpoints
  and the edge midpoints, where bilinear error peaks for smooth surfaces; the default 4 adds
  the quarter points).
* `max_error[k]` = max over check cells of e_c + (L_T + 2 L_F) * d: the bound the table is
  tested to stay within at any point of the grid's rectangle. Per check cell, e_c is the
  largest error at its 4 corners, d its half-diagonal (the farthest a point of the cell is
  from a corner), L_T and L_F the slopes of the table and of the FIS estimated from the finite
  differences along the cell's edges; L_F is doubled as a margin for steeper slopes inside.
  (The measured error alone is not a bound: the discrete 101-sample centroid puts small kinks
  into the FIS surface between check points.)
  It is an estimate with a margin, not a proof.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np

from jumboctl.errors import ParameterError
from jumboctl.fuzzy._compiled import STATUS_OUT_OF_RANGE
from jumboctl.fuzzy._model import FIS

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray


class PackedLUT(NamedTuple):
    """Grids g0 (n0,), g1 (n1,) (uniform, increasing) and table (O, n0, n1) for `lut_eval`."""

    g0: NDArray[np.float64]
    g1: NDArray[np.float64]
    table: NDArray[np.float64]


@dataclass(frozen=True)
class LookupTable:
    """A 2-input FIS as grid tables; see the module docstring for `max_error`'s meaning."""

    packed: PackedLUT
    max_error: NDArray[np.float64]  # (O,) error bound, in each output's unit
    measured_error: NDArray[np.float64]  # (O,) largest error on the check grid
    input_names: tuple[str, str]
    output_names: tuple[str, ...]
    check_refine: int

    @property
    def shape(self) -> tuple[int, int]:
        """Grid points (n0, n1)."""
        return (self.packed.g0.size, self.packed.g1.size)

    def evaluate(self, x: ArrayLike) -> NDArray[np.float64]:
        """Interpolate at x (2,) or (N, 2) -> (N, O) with the compiled kernel (clamped)."""
        X = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=np.float64)))
        if X.ndim != 2 or X.shape[1] != 2:
            raise ParameterError("x", f"array of shape {np.shape(x)}", "shape (2,) or (N, 2)")
        return lut_eval_batch(X, self.packed)


def interpolate_reference(packed: PackedLUT, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bilinear interpolation in numpy (reference for `lut_eval`): X (N, 2) -> (N, O)."""
    g0, g1, T = packed
    x0 = np.clip(X[:, 0], g0[0], g0[-1])
    x1 = np.clip(X[:, 1], g1[0], g1[-1])
    i = np.clip(np.searchsorted(g0, x0, side="right") - 1, 0, g0.size - 2)
    j = np.clip(np.searchsorted(g1, x1, side="right") - 1, 0, g1.size - 2)
    tx = (x0 - g0[i]) / (g0[i + 1] - g0[i])
    ty = (x1 - g1[j]) / (g1[j + 1] - g1[j])
    f00 = T[:, i, j]
    f10 = T[:, i + 1, j]
    f01 = T[:, i, j + 1]
    f11 = T[:, i + 1, j + 1]
    f = (1 - tx) * (1 - ty) * f00 + tx * (1 - ty) * f10 + (1 - tx) * ty * f01 + tx * ty * f11
    return f.T.copy()


@numba.njit(cache=True, inline="always")
def _cell(g: NDArray[np.float64], x: float) -> tuple[int, float, bool]:
    """Cell index i, local coordinate t = u - i in [0, 1] with u = (x - g[0]) / h, and the
    clamp flag, for x on the uniform grid g (clamped to [g[0], g[-1]])."""
    n = g.shape[0]
    lo = g[0]
    hi = g[n - 1]
    clamped = (x < lo) | (x > hi)
    u = (min(max(x, lo), hi) - lo) * ((n - 1) / (hi - lo))
    i = min(int(u), n - 2)
    return i, u - i, clamped


@numba.njit(cache=True, inline="always")
def _interp(x0: float, x1: float, packed: PackedLUT, out: NDArray[np.float64], row: int) -> int:
    i, tx, c0 = _cell(packed.g0, x0)
    j, ty, c1 = _cell(packed.g1, x1)
    T = packed.table
    w00 = (1.0 - tx) * (1.0 - ty)
    w10 = tx * (1.0 - ty)
    w01 = (1.0 - tx) * ty
    w11 = tx * ty
    for k in range(T.shape[0]):
        out[row, k] = (
            w00 * T[k, i, j]
            + w10 * T[k, i + 1, j]
            + w01 * T[k, i, j + 1]
            + w11 * T[k, i + 1, j + 1]
        )
    return STATUS_OUT_OF_RANGE if (c0 | c1) else 0


@numba.njit(cache=True, inline="always")
def _interp1(x0: float, x1: float, packed: PackedLUT, out: NDArray[np.float64]) -> int:
    """`_interp` into a 1-D out (O,): the same arithmetic, without a reshaped view of out."""
    i, tx, c0 = _cell(packed.g0, x0)
    j, ty, c1 = _cell(packed.g1, x1)
    T = packed.table
    w00 = (1.0 - tx) * (1.0 - ty)
    w10 = tx * (1.0 - ty)
    w01 = (1.0 - tx) * ty
    w11 = tx * ty
    for k in range(T.shape[0]):
        out[k] = (
            w00 * T[k, i, j]
            + w10 * T[k, i + 1, j]
            + w01 * T[k, i, j + 1]
            + w11 * T[k, i + 1, j + 1]
        )
    return STATUS_OUT_OF_RANGE if (c0 | c1) else 0


@numba.njit(cache=True)
def lut_eval(x: NDArray[np.float64], packed: PackedLUT, out: NDArray[np.float64]) -> int:
    """Bilinear interpolation of every output at x = (x0, x1) into out (O,); returns
    STATUS_OUT_OF_RANGE (1) if x was outside the grid and clamped, else 0. Allocation-free."""
    return _interp1(x[0], x[1], packed, out)


@numba.njit(cache=True)
def lut_eval_batch(X: NDArray[np.float64], packed: PackedLUT) -> NDArray[np.float64]:
    """`lut_eval` over X (N, 2) -> (N, O)."""
    Y = np.empty((X.shape[0], packed.table.shape[0]))
    for n in range(X.shape[0]):
        _interp(X[n, 0], X[n, 1], packed, Y, n)
    return Y


def _exact(fis: FIS, X: NDArray[np.float64]) -> NDArray[np.float64]:
    from jumboctl.fuzzy._inference import evaluate

    return evaluate(
        fis, X, backend="compiled", out_of_range="none", no_rule_fired="none", empty_output="none"
    )


def _cell_max(V: NDArray[np.float64]) -> NDArray[np.float64]:
    """Max of V (O, a, b) over the 4 corners of each check cell -> (O, a-1, b-1)."""
    return np.maximum(
        np.maximum(V[:, :-1, :-1], V[:, 1:, :-1]), np.maximum(V[:, :-1, 1:], V[:, 1:, 1:])
    )


def _cell_slope(V: NDArray[np.float64], h0: float, h1: float) -> NDArray[np.float64]:
    """Slope magnitude estimate per check cell from the finite differences on its edges."""
    s0 = np.abs(np.diff(V, axis=1)) / h0  # (O, a-1, b)
    s1 = np.abs(np.diff(V, axis=2)) / h1  # (O, a, b-1)
    return np.hypot(
        np.maximum(s0[:, :, :-1], s0[:, :, 1:]), np.maximum(s1[:, :-1, :], s1[:, 1:, :])
    )


def to_lookup_table(
    fis: FIS,
    n: int | tuple[int, int] = 61,
    ranges: Sequence[tuple[float, float]] | None = None,
    check_refine: int = 4,
) -> LookupTable:
    """Sample a 2-input FIS on an n0 x n1 uniform grid (default: over its input ranges) and
    measure `max_error` on the check grid (see module docstring). The exact values come from
    the compiled engine (MATLAB semantics, 101 output samples; out-of-range inputs silent).

    n: points per input (int or (n0, n1)); ranges: ((lo0, hi0), (lo1, hi1)), default the input
    ranges; check_refine: check-grid refinement (>= 2). Cost: (n0-1)(n1-1) r^2 exact points.
    """
    if fis.n_inputs != 2:
        raise ParameterError("fis", f"{fis.n_inputs} inputs", "a FIS with exactly 2 inputs")
    n0, n1 = (n, n) if isinstance(n, int | np.integer) else n
    for key, value in (("n", n0), ("n", n1)):
        if int(value) < 2:
            raise ParameterError(key, value, "integer >= 2 grid points per input")
    if int(check_refine) < 2:
        raise ParameterError("check_refine", check_refine, "integer >= 2")
    rng = [v.range for v in fis.inputs] if ranges is None else [tuple(r) for r in ranges]
    if len(rng) != 2 or any(not lo < hi for lo, hi in rng):
        raise ParameterError("ranges", ranges, "two (lo, hi) pairs with lo < hi")
    g0 = np.linspace(rng[0][0], rng[0][1], int(n0))
    g1 = np.linspace(rng[1][0], rng[1][1], int(n1))
    A, B = np.meshgrid(g0, g1, indexing="ij")
    nodes = np.column_stack([A.ravel(), B.ravel()])
    table = _exact(fis, nodes).T.reshape(fis.n_outputs, g0.size, g1.size)
    packed = PackedLUT(g0, g1, np.ascontiguousarray(table))
    r = int(check_refine)
    c0 = np.linspace(rng[0][0], rng[0][1], (g0.size - 1) * r + 1)
    c1 = np.linspace(rng[1][0], rng[1][1], (g1.size - 1) * r + 1)
    C0, C1 = np.meshgrid(c0, c1, indexing="ij")
    checks = np.column_stack([C0.ravel(), C1.ravel()])
    exact = _exact(fis, checks)
    err = np.abs(lut_eval_batch(checks, packed) - exact)
    measured = err.max(axis=0)
    shape = (fis.n_outputs, c0.size, c1.size)
    E = err.T.reshape(shape)
    F = exact.T.reshape(shape)
    L = lut_eval_batch(checks, packed).T.reshape(shape)
    h0, h1 = c0[1] - c0[0], c1[1] - c1[0]
    bound = _cell_max(E) + (_cell_slope(L, h0, h1) + 2.0 * _cell_slope(F, h0, h1)) * (
        0.5 * np.hypot(h0, h1)
    )
    return LookupTable(
        packed=packed,
        max_error=bound.max(axis=(1, 2)),
        measured_error=measured,
        input_names=(fis.inputs[0].name, fis.inputs[1].name),
        output_names=tuple(v.name for v in fis.outputs),
        check_refine=r,
    )
