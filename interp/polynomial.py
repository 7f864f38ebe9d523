"""The single polynomial of degree n − 1 through all n keys, re-expanded as a PPoly on the key intervals.

Two solvers give each segment's coefficients:

- ``barycentric`` (default, stable): the barycentric form p(t) = Σ w_j y_j/(t − t_j) / Σ w_j/(t − t_j), with
  weights w_j = 1/∏_{k≠j}(t_j − t_k), is evaluated at the same n Chebyshev–Lobatto points u of every segment
  (u = 0 and u = 1 are its keys, so keys come out exact), and one n × n system in the segment's normalised
  time u = (t − t_i)/h_i turns those values into power coefficients for all segments and channels at once.
  Its conditioning depends on n only, not on how unevenly the keys are spaced. (Powers of the barycentric
  differentiation matrix, the textbook route to Taylor coefficients, lose digits as (1/h_min)^(n−1).)
- ``vandermonde``: the lecture's V·a = p for the power-basis coefficients in the scaled time
  s = (t − t_0)/(t_{n−1} − t_0) (raw seconds make V far worse conditioned), then a Taylor shift to each key.
  Kept for teaching and comparison; it loses digits quickly as n grows.

High degrees oscillate between equispaced keys (Runge's phenomenon): :class:`RungeWarning` is issued
for more than 8 keys.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ._checks import as_times, as_values
from .basic import constant
from .errors import InterpolationError
from .ppoly import PPoly

SOLVERS = ("barycentric", "vandermonde")
RUNGE_KEYS = 8


class RungeWarning(UserWarning):
    """A polynomial through many keys: expect large oscillations between them (Runge's phenomenon)."""


def polynomial(x, y, solver: str = "barycentric") -> PPoly:
    """The interpolating polynomial through all keys.

    Args:
        x: key times (s), shape (n,), strictly increasing, n >= 1 (one key: a constant).
        y: key values, shape (n,) or (n, D).
        solver: ``barycentric`` or ``vandermonde``.

    Returns:
        a PPoly of degree n − 1 with n − 1 segments (each segment holds the same polynomial, expanded
        about its own start).

    Warns:
        RungeWarning: when n > 8.
    """
    if solver not in SOLVERS:
        raise InterpolationError(f"unknown polynomial solver {solver!r}; valid: {', '.join(SOLVERS)}")
    x = as_times(x, 1)
    y = as_values(y, x.size)
    n = x.size
    if n == 1:
        return constant(x[0], y[0])
    if n > RUNGE_KEYS:
        warnings.warn(f"polynomial through {n} keys (degree {n - 1}) may oscillate wildly between keys "
                      f"(Runge's phenomenon); consider cubic_spline or pchip", RungeWarning, stacklevel=2)
    if solver == "barycentric":
        return PPoly(_segments_barycentric(x, y), x)
    taylor = _taylor_vandermonde(x, y)
    # taylor[r, i] = p^(r)(t_i)/r!; PPoly wants highest power first, segments 0..n−2.
    return PPoly(taylor[::-1, :-1], x)


def barycentric_weights(x: np.ndarray) -> np.ndarray:
    """w_j = 1/∏_{k≠j}(x_j − x_k), computed on times scaled to length 4 (only ratios are used)."""
    s = (x - x[0]) * (4.0 / (x[-1] - x[0]))
    diff = s[:, None] - s[None, :]
    np.fill_diagonal(diff, 1.0)
    return 1.0 / np.prod(diff, axis=1)


def barycentric_values(x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The interpolant of keys (x (n,), y (n, D)) at times t (any shape), shape t.shape + (D,); exact at keys."""
    w = barycentric_weights(x)
    diff = t[..., None] - x                              # (..., n)
    at_key = diff == 0
    diff[at_key] = 1.0
    k = w / diff
    out = (k @ y) / k.sum(axis=-1, keepdims=True)
    hit = at_key.any(axis=-1)
    out[hit] = y[np.argmax(at_key[hit], axis=-1)]
    return out


def _segments_barycentric(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """PPoly coefficients (n, n − 1, D), highest power first, from the barycentric form (module docstring)."""
    n = x.size
    u = 0.5 - 0.5 * np.cos(np.pi * np.arange(n) / (n - 1))   # Chebyshev–Lobatto points of [0, 1]
    h = np.diff(x)
    t = x[:-1, None] + h[:, None] * u                         # (segments, n)
    t[:, 0], t[:, -1] = x[:-1], x[1:]                         # the keys themselves, exactly
    values = barycentric_values(x, y, t)                      # (segments, n, D)
    V = np.vander(u, n)                                       # u ** (n − 1 − k)
    a = np.linalg.solve(V, values.transpose(1, 0, 2).reshape(n, -1)).reshape(n, n - 1, -1)
    return a / h[None, :, None] ** np.arange(n - 1, -1, -1.0)[:, None, None]


def _taylor_vandermonde(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    n = x.size
    L = x[-1] - x[0]
    s = (x - x[0]) / L
    V = np.vander(s, n, increasing=True)             # V[i, j] = s_i ** j
    a = np.linalg.solve(V, y)                          # (n, D): a[j] multiplies s ** j
    # Taylor coefficients about each s_i: b_r = Σ_j C(j, r) a_j s_i^(j−r); then (t − t_i)^r = L^r (s − s_i)^r.
    binom = np.array([[math.comb(j, r) for j in range(n)] for r in range(n)], dtype=float)
    out = np.empty((n, n, y.shape[1]))
    for r in range(n):
        pw = np.where(np.arange(n) >= r, s[:, None] ** np.maximum(np.arange(n) - r, 0), 0.0)   # (n_keys, n)
        out[r] = (pw * binom[r]) @ a / L ** r
    return out
