"""Row-wise 3-vector arithmetic on columns, with numpy's own rounding.

numpy reduces ``(a * b).sum(axis=1)`` and ``np.linalg.norm(a, axis=1)`` of an (n, 3) array
through its generic reduction machinery, about ten times slower than three column
multiplies and adds (1.3 ms against 0.15 ms for 60,000 rows), and ``np.cross`` allocates
six temporaries. These functions compute the same numbers from the columns: a row's sum
is taken from +0, left to right, as numpy's add-reduction takes it, so the results are
equal bit for bit, the sign of a zero included (``arctan2`` of a signed zero differs).
"""

from __future__ import annotations

import numpy as np

__all__ = ["columns", "dot3", "norm3", "cross3"]

Cols = tuple[np.ndarray, np.ndarray, np.ndarray]


def columns(a: np.ndarray) -> Cols:
    """The three columns of an (n, 3) float array, each contiguous (n,) float64."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
    t = np.ascontiguousarray(a.T)
    return t[0], t[1], t[2]


def dot3(a: Cols, b: Cols) -> np.ndarray:
    """(n,) row-wise dot product: equals ``(A * B).sum(axis=1)`` of the stacked columns."""
    return 0.0 + a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm3(a: Cols) -> np.ndarray:
    """(n,) row-wise Euclidean norm: equals ``np.linalg.norm(A, axis=1)``."""
    return np.sqrt(dot3(a, a))


def cross3(a: Cols, b: Cols) -> Cols:
    """Row-wise cross product a x b: the columns of ``np.cross(A, B)``."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )
