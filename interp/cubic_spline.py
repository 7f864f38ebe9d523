"""Global C2 cubic spline: solve for the knot slopes, then build the cubic Hermite segments.

The unknown slopes s solve a tridiagonal system (interior rows
h_i·s_{i−1} + 2(h_{i−1} + h_i)·s_i + h_{i−1}·s_{i+1} = 3(h_i·δ_{i−1} + h_{i−1}·δ_i)), with the boundary rows of
scipy's CubicSpline, so the values agree with ``CubicSpline(x, y, bc_type=boundary)``.

The system is solved in O(N) without a dense matrix: odd–even cyclic reduction, i.e. Gaussian elimination
of the tridiagonal system in an order where each step is one vectorised operation over half the remaining
rows and all channels (log2 N steps). A row-by-row Thomas sweep does the same O(N) arithmetic but costs one
Python iteration per row; for 1,000 keys × 20 channels it measured ~10× slower. The matrix is diagonally
dominant (the not-a-knot end rows are first folded into their neighbours to keep it so), so no pivoting is
needed. The periodic (cyclic) system is reduced to a tridiagonal one by Sherman–Morrison.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_times, as_values, real_array
from .basic import constant
from .errors import InterpolationError
from .hermite import hermite_coefficients
from .ppoly import PPoly

BOUNDARIES = ("natural", "clamped", "not-a-knot", "periodic")


def cubic_spline(x, y, boundary: str = "natural", end_slopes=None, rest=(False, False)) -> PPoly:
    """Interpolating C2 cubic spline.

    Args:
        x: key times (s), shape (n,), strictly increasing, n >= 1 (one key: a constant).
        y: key values, shape (n,) or (n, D).
        boundary: ``natural`` (p'' = 0 at both ends), ``clamped`` (given end slopes), ``not-a-knot``
            (the first two and the last two segments are one cubic each; n = 2 gives a line, n = 3 the
            parabola through the keys, as scipy), ``periodic`` (needs y[0] == y[-1]; p, p', p'' match at
            the ends).
        end_slopes: for ``clamped`` only: (start, end) slopes in value per second, each a number or shape
            (D,); default (0, 0).
        rest: (start, end): the curve is at rest at its first / last key: that end's boundary becomes
            clamped with slope 0 (scipy's ``bc_type`` (1, 0.0) there), the other keeps ``boundary``. A
            periodic spline at rest at either end is clamped with slope 0 at both (its end slopes must
            match); only its curvature may then differ across the ends.

    Returns:
        a degree-3 PPoly with n − 1 segments.
    """
    if boundary not in BOUNDARIES:
        raise InterpolationError(
            f"unknown cubic_spline boundary {boundary!r}; valid: {', '.join(BOUNDARIES)}")
    x = as_times(x, 1)
    y = as_values(y, x.size)
    if end_slopes is not None and boundary != "clamped":
        raise InterpolationError(f"end_slopes only apply to the clamped boundary, not {boundary!r}")
    if boundary == "periodic":
        _check_periodic(y)
    if x.size == 1:
        return constant(x[0], y[0])
    m = spline_slopes(x, y, boundary, end_slopes, rest)
    return PPoly.trusted(hermite_coefficients(x, y, m, m), x, y[-1].copy())


def spline_slopes(x: np.ndarray, y: np.ndarray, boundary: str = "natural", end_slopes=None,
                  rest=(False, False)) -> np.ndarray:
    """Knot slopes of the C2 spline. x: validated, shape (n,), n >= 2; y: shape (n, D); ``rest`` as for
    :func:`cubic_spline`. Returns (n, D)."""
    n, D = y.shape
    h = np.diff(x)
    d = np.diff(y, axis=0) / h[:, None]
    s0, s1 = _end_slopes(end_slopes, D)
    rest0, rest1 = bool(rest[0]), bool(rest[1])
    if boundary == "periodic":
        if not (rest0 or rest1):
            return _periodic_slopes(h, d, n)
        rest0 = rest1 = True
    start = _end_condition(boundary, rest0, s0, d)
    end = _end_condition(boundary, rest1, s1, d)
    if n == 3 and start[0] == end[0] == "not-a-knot":
        q = (d[1] - d[0]) / (h[0] + h[1])  # the parabola through the three keys
        return np.stack([d[0] - q * h[0], d[0] + q * h[0], d[0] + q * (x[2] - x[0] + h[1])])
    return _solve_slopes(x, h, d, start, end)


def _end_condition(boundary: str, at_rest: bool, slope: np.ndarray, d: np.ndarray) -> tuple[str, np.ndarray]:
    """One end's row kind (``natural``, ``clamped`` or ``not-a-knot``) and its clamped slope, shape (D,): at rest,
    clamped with slope 0; not-a-knot through two keys (``d``: the one chord slope), clamped with the chord's slope
    (as scipy); else ``boundary`` with ``slope``."""
    if at_rest:
        return "clamped", np.zeros(d.shape[1])
    if boundary == "not-a-knot" and d.shape[0] == 1:
        return "clamped", d[0]
    return boundary, slope


def _solve_slopes(x: np.ndarray, h: np.ndarray, d: np.ndarray, start: tuple[str, np.ndarray],
                  end: tuple[str, np.ndarray]) -> np.ndarray:
    """The knot slopes, shape (n, D), from the system of :func:`_spline_rows` with the ends ``start`` and
    ``end`` (:func:`_end_condition`'s)."""
    n, D = x.size, d.shape[1]
    (first, s0), (last, s1) = start, end
    a, b, c, r = _spline_rows(h, d, start, end)
    # A not-a-knot end row (scipy's h1·s0 + (h0 + h1)·s1 = r0, and the mirror) is not diagonally dominant:
    # subtract it from its neighbour row, solve without it, then recover that end's slope.
    lo, hi = 0, n
    if first == "not-a-knot":
        H0 = x[2] - x[0]
        r0 = ((h[0] + 2 * H0) * h[1] * d[0] + h[0] ** 2 * d[1]) / H0
        b[1], r[1] = H0, r[1] - r0       # row 1 − row 0: (h0 + h1)·s1 + h0·s2
        lo = 1
    if last == "not-a-knot":
        H1 = x[-1] - x[-3]
        rl = (h[-1] ** 2 * d[-2] + (2 * H1 + h[-1]) * h[-2] * d[-1]) / H1
        b[-2], r[-2] = H1, r[-2] - rl    # row n−2 − row n−1: h_{n−2}·s_{n−3} + H1·s_{n−2}
        hi = n - 1
    s = np.empty((n, D))
    ai, ci = a[lo:hi].copy(), c[lo:hi].copy()
    ai[0] = 0.0
    ci[-1] = 0.0
    s[lo:hi] = solve_tridiagonal(ai, b[lo:hi], ci, r[lo:hi])
    if first == "not-a-knot":
        s[0] = (r0 - H0 * s[1]) / h[1]
    elif first == "clamped":
        s[0] = s0                         # exactly the given slope, not the solver's rounding of it
    if last == "not-a-knot":
        s[-1] = (rl - H1 * s[-2]) / h[-2]
    elif last == "clamped":
        s[-1] = s1
    return s


def _spline_rows(h: np.ndarray, d: np.ndarray, start: tuple[str, np.ndarray], end: tuple[str, np.ndarray]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The tridiagonal system's sub-diagonal, diagonal, super-diagonal (n,) and right-hand sides (n, D): the
    interior rows and the natural or clamped end rows (a not-a-knot end's row is left for the caller to fold)."""
    n, D = h.size + 1, d.shape[1]
    a = np.zeros(n)
    b = np.empty(n)
    c = np.zeros(n)
    r = np.empty((n, D))
    a[1:-1] = h[1:]
    b[1:-1] = 2 * (h[:-1] + h[1:])
    c[1:-1] = h[:-1]
    r[1:-1] = 3 * (h[1:, None] * d[:-1] + h[:-1, None] * d[1:])
    # The end rows, scipy's: natural 2·s0 + s1 = 3δ0, clamped s0 = given (mirrored at the end).
    (first, s0), (last, s1) = start, end
    if first == "natural":
        b[0], c[0], r[0] = 2.0, 1.0, 3 * d[0]
    elif first == "clamped":
        b[0], c[0], r[0] = 1.0, 0.0, s0
    if last == "natural":
        a[-1], b[-1], r[-1] = 1.0, 2.0, 3 * d[-1]
    elif last == "clamped":
        a[-1], b[-1], r[-1] = 0.0, 1.0, s1
    return a, b, c, r


def _periodic_slopes(h: np.ndarray, d: np.ndarray, n: int) -> np.ndarray:
    D = d.shape[1]
    if n == 2:                            # y0 == y1: a constant
        return np.zeros((2, D))
    if n == 3:                            # scipy's closed form: both slopes equal
        t = (d / h[:, None]).sum(0) / (1 / h).sum()
        return np.broadcast_to(t, (3, D)).copy()
    # Unknowns s_0..s_{N−1} (s_{n−1} = s_0), N = n − 1 >= 3, indices cyclic.
    hp = np.roll(h, 1)
    a, b, c = h.copy(), 2 * (hp + h), hp.copy()
    r = 3 * (h[:, None] * np.roll(d, 1, axis=0) + hp[:, None] * d)
    alpha, beta = a[0], c[-1]             # corners: A[0, N−1] and A[N−1, 0]
    gamma = -b[0]
    b[0] -= gamma
    b[-1] -= alpha * beta / gamma
    a[0] = c[-1] = 0.0
    u = np.zeros((n - 1, 1))
    u[0], u[-1] = gamma, beta
    yz = solve_tridiagonal(a, b, c, np.hstack([r, u]))
    yv, z = yz[:, :D], yz[:, D:]
    vy = yv[0] + alpha / gamma * yv[-1]
    vz = z[0] + alpha / gamma * z[-1]
    s = yv - z * (vy / (1 + vz))
    return np.vstack([s, s[:1]])


def solve_tridiagonal(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solve a_i·s_{i−1} + b_i·s_i + c_i·s_{i+1} = r_i for all channels at once.

    Odd–even cyclic reduction; stable without pivoting for diagonally dominant systems.

    Args:
        a: sub-diagonal, shape (n,) (a[0] unused); b: diagonal, shape (n,); c: super-diagonal, shape (n,)
            (c[-1] unused); r: right-hand sides, shape (n, D).

    Returns:
        shape (n, D).
    """
    n = b.size
    if n <= _DIRECT:
        return _solve_small(a, b, c, r)
    ae, be, ce, re = a[0::2], b[0::2], c[0::2], r[0::2]
    m = n // 2                            # odd rows 1, 3, …; the last has no right neighbour when n is even
    # Odd rows keep their unknowns; the even neighbours on both sides are eliminated.
    lo = -a[1::2] / be[:m]
    hi = np.zeros(m)
    k = (n - 1) // 2                      # odd rows that have an even row to their right
    hi[:k] = -c[1::2][:k] / be[1:k + 1]
    a_red = lo * ae[:m]
    b_red = b[1::2] + lo * ce[:m]
    c_red = np.zeros(m)
    r_red = r[1::2] + lo[:, None] * re[:m]
    b_red[:k] += hi[:k] * ae[1:k + 1]
    c_red[:k] = hi[:k] * ce[1:k + 1]
    r_red[:k] += hi[:k, None] * re[1:k + 1]
    so = solve_tridiagonal(a_red, b_red, c_red, r_red)
    s = np.empty_like(r)
    s[1::2] = so
    ne = n - m                            # even rows 0, 2, …: substitute the odd neighbours back
    ee = re.copy()
    ee[1:ne] -= ae[1:ne, None] * so[: ne - 1]
    ee[:m] -= ce[:m, None] * so
    s[0::2] = ee / be[:, None]
    return s


_DIRECT = 24
"""Systems of at most this many rows (the last levels of the reduction) are solved directly: each level
costs a fixed number of numpy calls, so the small levels cost more in call overhead than in arithmetic."""


def _solve_small(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The tridiagonal system of at most :data:`_DIRECT` rows, as a dense one (LU with partial pivoting)."""
    n = b.size
    if n == 1:
        return r / b[:, None]
    m = np.diag(b)
    i = np.arange(n - 1)
    m[i + 1, i] = a[1:]
    m[i, i + 1] = c[:-1]
    return np.linalg.solve(m, r)


def _end_slopes(end_slopes, D: int) -> tuple[np.ndarray, np.ndarray]:
    if end_slopes is None:
        return np.zeros(D), np.zeros(D)
    try:
        s0, s1 = end_slopes
        s0 = np.broadcast_to(real_array(s0, "end_slopes"), (D,))
        s1 = np.broadcast_to(real_array(s1, "end_slopes"), (D,))
    except (TypeError, ValueError):
        raise InterpolationError(
            f"end_slopes must be (start, end), each a number or shape ({D},), got {end_slopes!r}") from None
    if not (np.all(np.isfinite(s0)) and np.all(np.isfinite(s1))):
        raise InterpolationError(f"end_slopes must be finite, got {end_slopes!r}")
    return s0, s1


def _check_periodic(y: np.ndarray) -> None:
    scale = max(1.0, float(np.max(np.abs(y))))
    bad = np.flatnonzero(np.abs(y[0] - y[-1]) > 1e-12 * scale)
    if bad.size:
        k = bad[0]
        raise InterpolationError(
            f"periodic boundary needs the first and last key equal: channel {k} has "
            f"y[0] = {float(y[0, k])!r} but y[-1] = {float(y[-1, k])!r}")
