"""Small numba tools for the compiled fast paths.

`borrowed(a)`: inside compiled code, the array ``a`` as a view that the runtime does not
manage (its memory-info reference is NULL). Every view taken of it (a row ``cs[i]``, a slice,
an array passed to a compiled callee) then costs no atomic reference-count increment and
decrement: numba's NRT_incref / NRT_decref return at once for a NULL reference. The rig's
fast task took about 250 such pairs per 1 ms cycle from its row views and calls, 23 % of a
tick's time (issue 19, perf and callgrind).

Safe only while the caller holds the original array for the whole call and no borrowed view
outlives the call (is returned, stored in a container or captured): the memory is then owned
by the caller's reference. Values, layout and arithmetic are unchanged, so results are
identical bit for bit.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit
from numba.core import cgutils, types
from numba.extending import intrinsic
from numba.np.arrayobj import populate_array
from numpy.typing import NDArray


@intrinsic
def borrowed(typingctx: Any, arr: Any) -> Any:
    """The array `arr` with a NULL memory-info reference and no parent object (module
    docstring); callable from compiled code only."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        src = context.make_array(arr)(context, builder, value=args[0])
        out = context.make_array(arr)(context, builder)
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        out.nitems = src.nitems
        out.itemsize = src.itemsize
        out.data = src.data
        out.shape = src.shape
        out.strides = src.strides
        return out._getvalue()

    return arr(arr), codegen


@intrinsic
def view(typingctx: Any, addr: Any, shape: Any, dtype: Any) -> Any:
    """A C-contiguous array of ``dtype`` (a numba number class, e.g. np.float64) and ``shape``
    (a tuple of ints) over the memory at the integer address ``addr``, unmanaged like
    `borrowed`; callable from compiled code only. The memory must stay alive and hold that
    many items for as long as the view is used (`ArgTable` keeps its arrays)."""
    if not (isinstance(addr, types.Integer) and isinstance(shape, types.UniTuple)):
        return None
    if not isinstance(dtype, types.NumberClass):
        return None
    ndim = shape.count
    arrty = types.Array(dtype.dtype, ndim, "C")

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        addr_v, shape_v, _ = args
        ary = context.make_array(arrty)(context, builder)
        itemsize = context.get_abi_sizeof(context.get_data_type(arrty.dtype))
        intp = context.get_value_type(types.intp)
        shapes = [builder.sext(s, intp) for s in cgutils.unpack_tuple(builder, shape_v, ndim)]
        strides = []
        acc = context.get_constant(types.intp, itemsize)
        for s in reversed(shapes):
            strides.append(acc)
            acc = builder.mul(acc, s)
        strides.reverse()
        populate_array(
            ary,
            data=builder.inttoptr(addr_v, ary.data.type),
            shape=shapes,
            strides=strides,
            itemsize=context.get_constant(types.intp, itemsize),
            meminfo=None,
        )
        return ary._getvalue()

    return arrty(addr, shape, dtype), codegen


class ArgTable:
    """The data addresses and shapes of a fixed list of arrays in one int64 table, so that a
    compiled entry takes one integer instead of many arrays: numba's dispatcher costs ~0.2 us
    per array argument (type check, a memory-info allocation and release), the table nothing.

    Per array, in order: its data address, then its shape. The compiled side reads them back
    with `view` in the same order. The table holds references to its arrays (their memory
    stays alive) and `matches` tells whether a list of arrays is still the same objects.
    Arrays must be C-contiguous and of the dtype and ndim given in ``spec``; the compiled side
    must not write into one that is read-only.
    """

    def __init__(self, arrays: Sequence[NDArray[Any]], spec: Sequence[tuple[Any, int]]):
        if len(arrays) != len(spec):
            raise ValueError(f"{len(arrays)} arrays for {len(spec)} table entries")
        cells: list[int] = []
        for k, (a, (dtype, ndim)) in enumerate(zip(arrays, spec, strict=True)):
            if not (
                isinstance(a, np.ndarray)
                and a.dtype == dtype
                and a.ndim == ndim
                and a.flags.c_contiguous
            ):
                got = f"{getattr(a, 'dtype', type(a))} {getattr(a, 'shape', '')}"
                raise ValueError(f"table entry {k}: a C-contiguous {ndim}-d {dtype}, got {got}")
            cells.append(a.ctypes.data)
            cells.extend(a.shape)
        self.arrays = tuple(arrays)
        self.table = np.array(cells, dtype=np.int64)
        self.address = int(self.table.ctypes.data)
        self.size = len(cells)

    def matches(self, arrays: Sequence[NDArray[Any]]) -> bool:
        """True if ``arrays`` are the very objects the table was made from (same order)."""
        return len(arrays) == len(self.arrays) and all(map(operator.is_, arrays, self.arrays))


@njit(inline="always")
def take1(tab: NDArray[np.int64], k: int, dtype: Any) -> Any:
    """The 1-d array of an ArgTable at cell k (address, n) and the next cell (compiled)."""
    return view(tab[k], (tab[k + 1],), dtype), k + 2


@njit(inline="always")
def take2(tab: NDArray[np.int64], k: int, dtype: Any) -> Any:
    """The 2-d array of an ArgTable at cell k (address, n, m) and the next cell (compiled)."""
    return view(tab[k], (tab[k + 1], tab[k + 2]), dtype), k + 3


@njit(inline="always")
def take3(tab: NDArray[np.int64], k: int, dtype: Any) -> Any:
    """The 3-d array of an ArgTable at cell k and the next cell (compiled)."""
    return view(tab[k], (tab[k + 1], tab[k + 2], tab[k + 3]), dtype), k + 4
