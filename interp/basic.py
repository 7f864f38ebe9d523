"""Step and linear tracks, and the one-key track (a constant).

A single key is a legal animation track: it is represented by :func:`constant`, a degree-0 PPoly whose
span is one unit in the last place (ulp) wide, ``[t0, t0 + ulp(max(|t0|, 1))]``. A PPoly needs at least
one segment of positive length; a one-ulp span keeps the track's start at the key's own time and its
length zero to rounding, where ``[t0, t0 + 1]`` would invent a second of motion (the value is the same
everywhere, so nothing else can tell). The same one-ulp segment carries the last key of a step track.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_times, as_values, real_array
from .ppoly import PPoly, ulp_after


def constant(t0: float, y0) -> PPoly:
    """The track of a single key: value ``y0`` (shape (D,) or scalar) at all times.

    Returns:
        a degree-0 PPoly with one segment ``[t0, ulp_after(t0)]``.
    """
    y0 = np.atleast_1d(real_array(y0, "value"))
    t0 = float(real_array(t0, "time"))
    return PPoly(y0[None, None, :], [t0, ulp_after(t0)])


def step(x, y) -> PPoly:
    """Hold the previous key's value: ``p(t) = p_k`` for ``t_k <= t < t_{k+1}``, and ``p(t_k) = p_k``.

    Args:
        x: key times (s), shape (n,), strictly increasing, n >= 1.
        y: key values, shape (n,) or (n, D).

    Returns:
        a degree-0 PPoly with n segments: one per key interval plus a one-ulp segment holding the last
        key (so the value at and after ``t_{n-1}`` is ``p_{n-1}``, not ``p_{n-2}``).
    """
    x = as_times(x, 1)
    y = as_values(y, x.size)
    xb = np.append(x, ulp_after(x[-1]))
    return PPoly(y[None], xb)


def linear(x, y) -> PPoly:
    """Straight lines between keys (``np.interp`` per channel).

    Args:
        x: key times (s), shape (n,), strictly increasing, n >= 1 (one key: a constant).
        y: key values, shape (n,) or (n, D).

    Returns:
        a degree-1 PPoly with n − 1 segments.
    """
    x = as_times(x, 1)
    y = as_values(y, x.size)
    if x.size == 1:
        return constant(x[0], y[0])
    slope = np.diff(y, axis=0) / np.diff(x)[:, None]
    return PPoly(np.stack([slope, y[:-1]]), x, y[-1])
