"""Hermite constructors: keys plus slopes (and, for quintics, accelerations) → PPoly coefficients.

Every cubic family of this package (Catmull-Rom, cardinal, Kochanek–Bartels, PCHIP, cubic splines) is
"choose the slopes, then call :func:`cubic_hermite`".
"""

from __future__ import annotations

import numpy as np

from ._checks import as_slopes, as_times, as_values
from .ppoly import PPoly

# The cubic Hermite basis matrix: rows are the power-basis coefficients (u³, u², u, 1) of H0, H1, H2, H3,
# so that p(u) = [p_i, p_{i+1}, h m_i, h m_{i+1}] · HERMITE_BASIS · [u³, u², u, 1]ᵀ with u = (t − t_i)/h.
HERMITE_BASIS = np.array([
    [2.0, -3.0, 0.0, 1.0],   # H0 = 2u³ − 3u² + 1
    [-2.0, 3.0, 0.0, 0.0],   # H1 = −2u³ + 3u²
    [1.0, -2.0, 1.0, 0.0],   # H2 = u³ − 2u² + u
    [1.0, -1.0, 0.0, 0.0],   # H3 = u³ − u²
])


def cubic_hermite(x, y, m_out, m_in=None) -> PPoly:
    """Cubic Hermite curve through keys with given slopes.

    Args:
        x: key times, shape (n,), strictly increasing, n >= 2.
        y: key values, shape (n,) or (n, D).
        m_out: slopes (value per second) leaving each key, shape like ``y``; the segment starting at key i
            uses ``m_out[i]``.
        m_in: slopes arriving at each key (the segment ending at key i + 1 uses ``m_in[i + 1]``); defaults
            to ``m_out`` (a C1 curve). Different in/out slopes make a deliberate corner (Kochanek–Bartels).

    Returns:
        a degree-3 PPoly with n − 1 segments.
    """
    x = as_times(x, 2)
    y = as_values(y, x.size)
    m_out = as_slopes(m_out, x.size, y.shape[1], "outgoing slopes")
    m_in = m_out if m_in is None else as_slopes(m_in, x.size, y.shape[1], "incoming slopes")
    return PPoly.trusted(hermite_coefficients(x, y, m_out, m_in), x, y[-1].copy())


def hermite_coefficients(x: np.ndarray, y: np.ndarray, m_out: np.ndarray, m_in: np.ndarray) -> np.ndarray:
    """PPoly coefficients (4, n − 1, D) of the cubic Hermite segments; inputs already validated:
    x (n,), y, m_out, m_in (n, D)."""
    h = np.diff(x)[:, None]
    # [p_i, p_{i+1}, h m_i, h m_{i+1}] · HERMITE_BASIS, rescaled from u to t − t_i, in closed form:
    # c3 = (m_i + m_{i+1} − 2δ_i)/h², c2 = (3δ_i − 2m_i − m_{i+1})/h, c1 = m_i, c0 = p_i, written in place
    # (large temporaries dominate the build time for long tracks).
    c = np.empty((4, x.size - 1, y.shape[1]))
    m0, m1 = m_out[:-1], m_in[1:]
    d = np.subtract(y[1:], y[:-1], out=c[3])
    d /= h                                                 # the secant δ, held in c[3] for now
    np.add(m0, m1, out=c[0])
    c[0] -= d
    c[0] -= d
    c[0] /= h * h
    np.multiply(d, 3.0, out=c[1])
    c[1] -= m0
    c[1] -= m0
    c[1] -= m1
    c[1] /= h
    c[2] = m0
    c[3] = y[:-1]
    return c


def quintic_hermite(x, y, v, a) -> PPoly:
    """Quintic Hermite curve: each segment matches value, slope and acceleration at both ends.

    Used for transitions between known states (blend-in, loop joins) and minimum-jerk moves (zero slope
    and acceleration at both ends gives 10u³ − 15u⁴ + 6u⁵).

    Args:
        x: times, shape (n,), strictly increasing, n >= 2.
        y, v, a: values, slopes (per second) and accelerations (per second²), each shape (n,) or (n, D).

    Returns:
        a degree-5 PPoly with n − 1 segments.
    """
    x = as_times(x, 2)
    y = as_values(y, x.size)
    v = as_slopes(v, x.size, y.shape[1], "velocities")
    a = as_slopes(a, x.size, y.shape[1], "accelerations")
    return PPoly.trusted(quintic_coefficients(x, y, v, a), x, y[-1].copy())


def quintic_coefficients(x: np.ndarray, y: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """PPoly coefficients (6, n − 1, D) of the quintic Hermite segments; inputs already validated:
    x (n,), y, v, a (n, D)."""
    return quintic_pieces(np.diff(x)[:, None], (y[:-1], v[:-1], a[:-1]), (y[1:], v[1:], a[1:]))


def quintic_pieces(h: np.ndarray, start, end) -> np.ndarray:
    """PPoly coefficients (6, m, D) of m independent quintic pieces, each matching a value, slope and
    acceleration at both of its ends (pieces need not join: each has its own ``start`` and ``end``).

    Args:
        h: piece lengths (s), shape (m, 1) (or broadcastable to the states).
        start, end: (value, slope, acceleration) at each piece's start and end, each shape (m, D), per second
            and per second².
    """
    p0, v0, a0 = start
    p1, v1, a1 = end
    v0, v1 = v0 * h, v1 * h                 # in u units
    a0, a1 = a0 * h * h, a1 * h * h
    c5 = -6 * p0 - 3 * v0 - 0.5 * a0 + 6 * p1 - 3 * v1 + 0.5 * a1
    c4 = 15 * p0 + 8 * v0 + 1.5 * a0 - 15 * p1 + 7 * v1 - a1
    c3 = -10 * p0 - 6 * v0 - 1.5 * a0 + 10 * p1 - 4 * v1 + 0.5 * a1
    cu = np.stack(np.broadcast_arrays(c5, c4, c3, 0.5 * a0, v0, p0))
    scale = np.asarray(h, dtype=float)[None] ** -np.arange(5, -1, -1.0)[:, None, None]
    return cu * scale
