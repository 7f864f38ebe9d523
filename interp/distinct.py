"""Sorted distinct values: ``np.unique`` of a 1-D array of numbers, without its first call's cost.

``np.unique`` asks ``np.ma.is_masked`` of its input, and the first call imports ``numpy.ma`` for it: about
25 ms of a command's start-up, for arrays that are never masked.
"""

from __future__ import annotations

import numpy as np


def distinct(values) -> np.ndarray:
    """The distinct values of ``values`` (flattened), sorted, as ``np.unique`` gives them for numbers that are not
    NaN (each NaN would be kept: NaNs never compare equal)."""
    a = np.sort(np.asarray(values).reshape(-1))
    if a.size < 2:
        return a
    keep = np.empty(a.size, dtype=bool)
    keep[0] = True
    np.not_equal(a[1:], a[:-1], out=keep[1:])
    return a[keep]
