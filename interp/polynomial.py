"""The single polynomial of degree n − 1 through all n keys, re-expanded as a PPoly on the key intervals.

Two solvers give the per-segment Taylor coefficients p^(r)(t_i)/r!:

- ``barycentric`` (default, stable): with barycentric weights w_j = 1/∏_{k≠j}(t_j − t_k), the
  differentiation matrix D_ij = (w_j/w_i)/(t_i − t_j), D_ii = −Σ_{j≠i} D_ij maps the values at the keys to
  the derivative's values at the keys (exactly, for a polynomial of degree n − 1); applying it r times gives
  p^(r) at every key.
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
    taylor = _taylor_barycentric(x, y) if solver == "barycentric" else _taylor_vandermonde(x, y)
    # taylor[r, i] = p^(r)(t_i)/r!; PPoly wants highest power first, segments 0..n−2.
    return PPoly(taylor[::-1, :-1], x)


def barycentric_weights(x: np.ndarray) -> np.ndarray:
    """w_j = 1/∏_{k≠j}(x_j − x_k), computed on times scaled to length 4 (only ratios are used)."""
    s = (x - x[0]) * (4.0 / (x[-1] - x[0]))
    diff = s[:, None] - s[None, :]
    np.fill_diagonal(diff, 1.0)
    return 1.0 / np.prod(diff, axis=1)


def differentiation_matrix(x: np.ndarray) -> np.ndarray:
    """D (n, n) with (D @ f)_i = p'(x_i) for the interpolant p of values f at the nodes x."""
    w = barycentric_weights(x)
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    Dm = (w[None, :] / w[:, None]) / diff
    np.fill_diagonal(Dm, 0.0)
    np.fill_diagonal(Dm, -Dm.sum(axis=1))
    return Dm


def _taylor_barycentric(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    n = x.size
    Dm = differentiation_matrix(x)
    out = np.empty((n,) + y.shape)
    out[0] = y
    deriv = y
    for r in range(1, n):
        deriv = Dm @ deriv
        out[r] = deriv / math.factorial(r)
    return out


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
