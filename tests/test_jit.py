"""``_jit.row_view``: a row of a C-contiguous array without a reference count (the kernels' per-crane rows)."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from crane_env.physics._jit import row_view


@njit
def _bump_rows(a, value):
    """Add ``value`` to element 1 of every row through row views; return the sum of the rows' element 0 and of
    their lengths (reads and writes go to the array itself)."""
    total = 0.0
    for i in range(a.shape[0]):
        r = row_view(a, i)
        r[1] += value
        total += r[0] + r.shape[0]
    return total


@njit
def _plane(a, i, j):
    p = row_view(a, i)  # 3-D -> 2-D
    q = row_view(p, j)  # -> 1-D
    q[:] = -1.0
    return p.shape[0], p.shape[1], q.shape[0]


def test_row_views_read_and_write_the_array_itself():
    a = np.arange(20.0).reshape(4, 5)
    expected = a[:, 0].sum() + 4 * 5
    assert _bump_rows(a, 0.5) == expected
    np.testing.assert_array_equal(a[:, 1], np.arange(1.0, 20.0, 5.0) + 0.5)
    b = np.zeros((3, 4, 6))
    assert _plane(b, 2, 1) == (4, 6, 6)
    assert (b[2, 1] == -1.0).all() and (b == -1.0).sum() == 6


def test_row_view_refuses_what_it_cannot_view():
    with pytest.raises(TypingError):
        _bump_rows(np.zeros(5), 1.0)  # 1-D: no rows
    with pytest.raises(TypingError):
        _bump_rows(np.zeros((5, 4))[:, ::2], 1.0)  # not C-contiguous
