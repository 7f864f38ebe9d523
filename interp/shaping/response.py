"""The response of a damped second-order system to a piecewise polynomial, as a piecewise polynomial.

Follow-through: a part driven by a track through a spring and a damper,

    y'' + 2ζω·y' + ω²·y = ω²·x(t),    y(t₀) = x(t₀), y'(t₀) = 0,

with ω = 2π·frequency (rad/s) and ζ the damping ratio (any ζ > 0: under-damped ζ < 1, critically damped ζ = 1,
over-damped ζ > 1). The exact solution is not a polynomial; :func:`second_order_response` stores it as one
within a given tolerance, so the curve keeps the representation whose extrema are exact.

How (per piece of x, a polynomial in τ = t − t_i):

- y = p + h. p is the polynomial particular solution, of x's degree: with x = Σ b_j τ^j, p = Σ a_j τ^j,
  a_j = b_j − (2ζ/ω)(j + 1)·a_{j+1} − ((j + 2)(j + 1)/ω²)·a_{j+2}, from the top degree down. It is stored
  exactly.
- h solves the homogeneous equation from the state at the piece's start (h₀ = y − p, h₀' = y' − p'):
  h(τ) = e^{−στ}·(h₀·C(τ) + (h₀' + σh₀)·S(τ)), σ = ζω, q = σ² − ω², with C = cos(√−q·τ), S = sin(√−q·τ)/√−q
  (ζ < 1), C = 1, S = τ (ζ = 1), C = cosh(√q·τ), S = sinh(√q·τ)/√q (ζ > 1). It is stored as a quintic Hermite
  on sub-intervals of the piece, with the exact value, slope and acceleration at their ends.
- The error of a quintic Hermite on a sub-interval of length ℓ is h⁽⁶⁾(ξ)/6!·(t − a)³(t − b)³, at most
  max|h⁽⁶⁾|·ℓ⁶/46080. h⁽⁶⁾ is itself a homogeneous solution, so on [a, a + ℓ], |h⁽⁶⁾| ≤ |g₀| + |g₀' + σg₀|·ℓ with
  g₀ = h⁽⁶⁾(a), g₀' = h⁽⁷⁾(a) (from the state through the companion matrix: e^{−στ}|C| ≤ 1 and e^{−στ}|S| ≤ τ
  for every ζ). Each piece's sub-intervals are halved until this bound is within the tolerance everywhere:
  a bound, not a sampled error.
- After x's last breakpoint x holds its end value; the response goes on until |y − x_end| stays within
  ``settle`` (the last time it exceeds it, found on a grid of 64 points per period of ω (or per 1/(ζω)) up to
  where the envelope e^{−κτ}(|h₀| + |h₀' + σh₀|·τ), κ = σ − √max(q, 0), is below it, then by bisection).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InterpolationError
from .algebra import added
from ..hermite import quintic_pieces
from ..ppoly import PPoly

HERMITE_REMAINDER = 46080.0
"""6!·2⁶: a quintic Hermite's error on a sub-interval of length ℓ is at most max|f⁽⁶⁾|·ℓ⁶ / this."""
MAX_SUBINTERVALS = 1 << 22
"""More sub-intervals than this for one curve is an error (a frequency far beyond any servo's)."""
GRID_PER_PERIOD = 64
"""Grid points per period (of ω, or of 1/(ζω) when slower) on which the settling time is searched."""


def second_order_response(x: PPoly, frequency: float, damping: float, *, tolerance: float,
                          settle: float, longest: float = math.inf) -> PPoly:
    """The response y of ``y'' + 2ζω y' + ω² y = ω² x`` to the one-channel curve ``x``, from rest at x's first
    value at its first breakpoint, continued after x's last breakpoint until it has settled.

    Args:
        x: a one-channel curve (any degree).
        frequency: ω / 2π, Hz (> 0).
        damping: ζ (> 0).
        tolerance: the largest difference between the returned curve and the exact solution (x's units, > 0).
        settle: the curve ends when y stays within this of x's end value for good (x's units, > 0).
        longest: the longest it may take to settle after x's last breakpoint (s); longer is an
            InterpolationError (a damping so light the motion would ring on for that long).

    Returns:
        a one-channel PPoly of degree max(5, x's degree) from x's first breakpoint to the settling time.
    """
    if x.n_channels != 1:
        raise InterpolationError(f"second_order_response: one channel expected, got {x.n_channels}")
    if not (frequency > 0 and damping > 0 and tolerance > 0 and settle > 0):
        raise InterpolationError("second_order_response: frequency, damping, tolerance and settle must be > 0")
    omega = 2.0 * math.pi * float(frequency)
    system = _System(omega, float(damping))
    X = x.x
    lengths = np.diff(X)
    b = x.c[::-1, :, 0]                                   # ascending powers of τ, shape (k + 1, m)
    a = system.particular(b)
    h0, v0, y_end, v_end = system.chain(a, lengths, float(x.c[-1, 0, 0]))
    end_value = float(x.end[0])
    tau_s = system.settling_time(y_end - end_value, v_end, settle, longest)
    if tau_s > 0:                                          # the settling piece: x constant, p = x_end
        const = np.zeros((a.shape[0], 1))
        const[0, 0] = end_value
        a = np.concatenate([a, const], axis=1)
        X = np.append(X, X[-1] + tau_s)
        lengths = np.append(lengths, tau_s)
        h0 = np.append(h0, y_end - end_value)
        v0 = np.append(v0, v_end)
    P = PPoly(a[::-1, :, None].copy(), X)
    H = system.homogeneous_curve(X, lengths, h0, v0, tolerance)
    y = added(P, H)
    last_h, _ = system.state(np.array([lengths[-1]]), h0[-1:], v0[-1:])
    return PPoly(y.c, y.x, [float(np.polyval(a[::-1, -1], lengths[-1])) + float(last_h[0])])


class _System:
    """ω, ζ and what follows from them: σ = ζω, q = σ² − ω² (negative under-damped, zero critically damped)."""

    def __init__(self, omega: float, zeta: float):
        self.omega, self.zeta = omega, zeta
        self.sigma = zeta * omega
        self.q = self.sigma * self.sigma - omega * omega
        A = np.array([[0.0, 1.0], [-omega * omega, -2.0 * self.sigma]])
        self.a6 = np.linalg.matrix_power(A, 6)             # [h, h'] -> [h⁽⁶⁾, h⁽⁷⁾]

    def particular(self, b: np.ndarray) -> np.ndarray:
        """The particular solutions' ascending coefficients (k + 1, m) for forcing coefficients ``b`` (same)."""
        k = b.shape[0] - 1
        a = np.zeros_like(b)
        w, z = self.omega, self.zeta
        for j in range(k, -1, -1):
            a[j] = b[j]
            if j + 1 <= k:
                a[j] -= (2.0 * z / w) * (j + 1) * a[j + 1]
            if j + 2 <= k:
                a[j] -= ((j + 2) * (j + 1) / (w * w)) * a[j + 2]
        return a

    def chain(self, a: np.ndarray, lengths: np.ndarray, y_start: float):
        """The homogeneous parts' initial states per piece (h₀, h₀'), each shape (m,), and y, y' at the end
        of the last piece, starting at rest at ``y_start``."""
        m = lengths.size
        h0, v0 = np.empty(m), np.empty(m)
        y, v = y_start, 0.0
        for i in range(m):
            coef = a[:, i]
            h0[i] = y - coef[0]
            v0[i] = v - (coef[1] if coef.size > 1 else 0.0)
            L = lengths[i]
            h, hd = self.state(np.array([L]), h0[i:i + 1], v0[i:i + 1])
            y = float(np.polyval(coef[::-1], L)) + float(h[0])
            v = float(np.polyval(np.polyder(coef[::-1]), L)) + float(hd[0]) if coef.size > 1 else float(hd[0])
        return h0, v0, y, v

    def decay(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """e^{−στ}·C(τ) and e^{−στ}·S(τ), without overflow or cancellation, same shape as ``tau``."""
        s, q = self.sigma, self.q
        if q < 0:
            w = math.sqrt(-q)
            e = np.exp(-s * tau)
            return e * np.cos(w * tau), e * np.sin(w * tau) / w
        if q == 0:
            e = np.exp(-s * tau)
            return e, tau * e
        g = math.sqrt(q)
        gt = g * tau
        near = gt < 20.0
        e = np.exp(-s * np.where(near, tau, 0.0))
        small_c = e * np.cosh(np.where(near, gt, 0.0))
        small_s = e * np.sinh(np.where(near, gt, 0.0)) / g
        slow, fast = np.exp((g - s) * tau), np.exp(-(g + s) * tau)
        return np.where(near, small_c, 0.5 * (slow + fast)), np.where(near, small_s, 0.5 * (slow - fast) / g)

    def state(self, tau: np.ndarray, h0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """h and h' at ``tau`` after the state (h₀, h₀'), all arrays of one shape."""
        ec, es = self.decay(tau)
        u1 = v0 + self.sigma * h0
        h = h0 * ec + u1 * es
        hd = h0 * self.q * es + u1 * ec - self.sigma * h
        return h, hd

    def envelope(self, tau: float, h0: float, v0: float) -> float:
        """An upper bound of |h(τ)| after the state (h₀, h₀'), decreasing from τ = 1/κ on."""
        u1 = abs(v0 + self.sigma * h0)
        if self.q < 0:
            return (abs(h0) + u1 * min(tau, 1.0 / math.sqrt(-self.q))) * math.exp(-self.sigma * tau)
        kappa = self.sigma - math.sqrt(self.q)
        return (abs(h0) + u1 * tau) * math.exp(-kappa * tau)

    def settling_time(self, h0: float, v0: float, settle: float, longest: float = math.inf) -> float:
        """The last time (s after the state (h₀, h₀')) at which |h| exceeds ``settle``; 0 if it never does.
        InterpolationError when the envelope is still above it after ``longest`` s."""
        kappa = self.sigma - (math.sqrt(self.q) if self.q > 0 else 0.0)
        horizon = 1.0 / kappa
        while self.envelope(horizon, h0, v0) > settle:
            if horizon > longest and self.envelope(longest, h0, v0) > settle:
                raise InterpolationError(f"it would take more than {longest:g} s to settle")
            horizon *= 2.0
        step = min(2.0 * math.pi / self.omega, 1.0 / kappa) / GRID_PER_PERIOD
        n = int(min(1_000_000, math.ceil(horizon / step) + 1))
        grid = np.linspace(0.0, horizon, n)
        h, _ = self.state(grid, np.full(n, h0), np.full(n, v0))
        over = np.flatnonzero(np.abs(h) > settle)
        if not over.size:
            return 0.0
        lo, hi = float(grid[over[-1]]), float(grid[min(over[-1] + 1, n - 1)])
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            value, _ = self.state(np.array([mid]), np.array([h0]), np.array([v0]))
            lo, hi = (mid, hi) if abs(value[0]) > settle else (lo, mid)
        return hi

    def homogeneous_curve(self, X: np.ndarray, lengths: np.ndarray, h0: np.ndarray, v0: np.ndarray,
                          tolerance: float) -> PPoly:
        """The homogeneous parts, piece i on [X_i, X_i + lengths_i] from (h0_i, v0_i), as quintic Hermite
        sub-intervals, each piece halved until the remainder bound is within ``tolerance``."""
        count = np.ones(lengths.size, dtype=np.int64)
        while True:
            piece = np.repeat(np.arange(lengths.size), count)
            j = np.arange(piece.size) - np.repeat(np.cumsum(count) - count, count)   # index within its piece
            ell = lengths[piece] / count[piece]
            start = j * ell
            h, hd = self.state(start, h0[piece], v0[piece])
            g = self.a6 @ np.stack([h, hd])                     # h⁽⁶⁾, h⁽⁷⁾ at each sub-interval's start
            bound = (np.abs(g[0]) + np.abs(g[1] + self.sigma * g[0]) * ell) * ell ** 6 / HERMITE_REMAINDER
            bad = np.zeros(lengths.size, dtype=bool)
            np.logical_or.at(bad, piece, bound > tolerance)
            if not bad.any():
                break
            count[bad] *= 2
            if count.sum() > MAX_SUBINTERVALS:
                raise InterpolationError(f"second_order_response: more than {MAX_SUBINTERVALS} pieces needed "
                                         f"(frequency {self.omega / (2 * math.pi):g} Hz)")
        end = start + ell
        he, hde = self.state(end, h0[piece], v0[piece])
        acc = lambda h_, hd_: -2.0 * self.sigma * hd_ - self.omega ** 2 * h_   # noqa: E731
        c = quintic_pieces(ell[:, None], (h[:, None], hd[:, None], acc(h, hd)[:, None]),
                           (he[:, None], hde[:, None], acc(he, hde)[:, None]))
        breaks = np.append(X[piece] + start, X[-1])        # every piece starts exactly at its X (start 0)
        return PPoly(c, breaks)
