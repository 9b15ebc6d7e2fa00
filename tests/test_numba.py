"""jumboctl._numba: borrowed arrays, views over an ArgTable, and the table's checks."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from jumboctl._numba import ArgTable, borrowed, take1, take2, view

SPEC = ((np.float64, 1), (np.int64, 2), (np.float64, 2))


@njit
def _through_table(addr: int, n: int) -> float:
    """Read every array of a SPEC table, write into two of them, return a sum."""
    tab = view(addr, (n,), np.int64)
    a, k = take1(tab, 0, np.float64)
    b, k = take2(tab, k, np.int64)
    c, k = take2(tab, k, np.float64)
    a[0] = 10.0 * a[1]
    c[1, 2] = b[1, 0] + 0.5
    return a.sum() + b.sum() + c.sum()


@njit
def _row_sums(x: np.ndarray, out: np.ndarray) -> None:
    xb = borrowed(x)
    ob = borrowed(out)
    for i in range(xb.shape[0]):
        row = xb[i]  # a view of a borrowed array
        ob[i] = row.sum()


def test_a_table_gives_the_arrays_back_in_place() -> None:
    """The compiled side sees the same memory (writes land in the numpy arrays) and shapes."""
    a = np.array([1.0, 2.0, 3.0])
    b = np.arange(6, dtype=np.int64).reshape(3, 2)
    c = np.zeros((2, 3))
    tab = ArgTable([a, b, c], SPEC)
    total = _through_table(tab.address, tab.size)
    assert a[0] == 20.0
    assert c[1, 2] == 2.5
    assert total == pytest.approx(a.sum() + b.sum() + c.sum(), abs=0.0)
    assert tab.table.tolist() == [a.ctypes.data, 3, b.ctypes.data, 3, 2, c.ctypes.data, 2, 3]


def test_matches_is_about_the_objects_not_their_values() -> None:
    a, b, c = np.zeros(2), np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1))
    tab = ArgTable([a, b, c], SPEC)
    assert tab.matches((a, b, c))
    assert not tab.matches((a.copy(), b, c))  # equal values, another array: the table is stale
    assert not tab.matches((a, b))


@pytest.mark.parametrize(
    ("arrays", "what"),
    [
        ([np.zeros(2, dtype=np.float32), np.zeros((1, 1), np.int64), np.zeros((1, 1))], "entry 0"),
        ([np.zeros(2), np.zeros(3, np.int64), np.zeros((1, 1))], "entry 1"),
        ([np.zeros(2), np.zeros((1, 1), np.int64), np.zeros((3, 4))[:, ::2]], "entry 2"),
        ([np.zeros(2), np.zeros((1, 1), np.int64)], "2 arrays for 3"),
        ([np.zeros(2), [[1]], np.zeros((1, 1))], "entry 1"),
    ],
)
def test_a_table_refuses_what_its_entry_could_not_read(arrays, what) -> None:
    """Wrong dtype, ndim, a strided view or a missing array: refused before any call."""
    with pytest.raises(ValueError, match=what):
        ArgTable(arrays, SPEC)


def test_borrowed_views_read_the_same_values() -> None:
    x = np.arange(12.0).reshape(4, 3)
    out = np.zeros(4)
    _row_sums(x, out)
    np.testing.assert_array_equal(out, x.sum(axis=1))
