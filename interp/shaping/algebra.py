"""Exact algebra on piecewise polynomials: delay, affine maps, sums, products, windows and repeats.

Each operation returns a new :class:`~.ppoly.PPoly` whose coefficients are the exact result (up to rounding):
the animation principles (exaggeration, overlap, layers) are built from these, so the curves they make keep
the one representation whose extrema are exact. Curves hold their end values outside their spans (see
:mod:`.ppoly`), and the results do too: a sum or product outside an input's span uses that input's held
value, as evaluating it would.
"""

from __future__ import annotations

import numpy as np

from ..errors import InterpolationError
from ..ppoly import PPoly, stack


def delayed(p: PPoly, delay: float) -> PPoly:
    """``y(t) = p(t − delay)``: the same coefficients on breakpoints moved by ``delay`` (s)."""
    return PPoly(p.c, p.x + float(delay), p.end)


def affine(p: PPoly, factor, offset) -> PPoly:
    """``y = factor·p + offset`` per channel (``factor``, ``offset``: scalars or shape (D,))."""
    f = np.broadcast_to(np.asarray(factor, dtype=float), (p.n_channels,))
    b = np.broadcast_to(np.asarray(offset, dtype=float), (p.n_channels,))
    c = p.c * f[None, None, :]
    c[-1] += b
    return PPoly(c, p.x, p.end * f + b)


def added(a: PPoly, b: PPoly) -> PPoly:
    """``a + b``, channel by channel (the same number of channels), on the union of their breakpoints."""
    if a.n_channels != b.n_channels:
        raise InterpolationError(f"added: {a.n_channels} channels and {b.n_channels} channels")
    both = stack([a, b])
    d = a.n_channels
    return PPoly(both.c[:, :, :d] + both.c[:, :, d:], both.x, a.end + b.end)


def product(a: PPoly, b: PPoly) -> PPoly:
    """``a·b``, channel by channel (``b`` may have one channel, shared by every channel of ``a``), on the
    union of their breakpoints; the degree is the sum of the two."""
    if b.n_channels not in (1, a.n_channels):
        raise InterpolationError(f"product: {a.n_channels} channels and {b.n_channels} channels")
    both = stack([a, b])
    d = a.n_channels
    k = both.degree
    ca, cb = both.c[:, :, :d], both.c[:, :, d:]
    out = np.zeros((2 * k + 1,) + ca.shape[1:])
    for i in range(k + 1):            # highest power first: power (k − i) + (k − j) sits at row i + j
        for j in range(k + 1):
            out[i + j] += ca[i] * cb[j]
    return PPoly(out, both.x, a.end * b.end)


def window(p: PPoly, t0: float, t1: float) -> PPoly:
    """``p`` on ``[t0, t1]`` only (t0 < t1): breakpoints outside it dropped, the pieces that straddle its
    ends re-expanded there, and the value at ``t1`` as the held end value."""
    if not t1 > t0:
        raise InterpolationError(f"window: empty interval [{t0}, {t1}]")
    x = p.x
    inner = x[(x > t0) & (x < t1)]
    edges = np.concatenate([[t0], inner, [t1]])
    probe = PPoly(np.zeros((1, edges.size - 1, 1)), edges)
    both = stack([p, probe])                       # p re-expanded at t0 and t1 (and everywhere it was split)
    keep = (both.x[:-1] >= t0) & (both.x[:-1] < t1)
    first = int(np.flatnonzero(keep)[0])
    last = int(np.flatnonzero(keep)[-1])
    c = both.c[:, first:last + 1, : p.n_channels]
    xs = both.x[first:last + 2]
    return PPoly(c, xs, p(np.array([t1]))[0])


def repeated(p: PPoly, period: float, until: float) -> PPoly:
    """``p``'s first ``period`` seconds (from its first breakpoint) played again and again until ``until``:
    ``y(t) = p(t0 + ((t − t0) mod period))`` on ``[t0, until]``, held after."""
    t0 = p.span[0]
    if not period > 0:
        raise InterpolationError(f"repeated: the period must be > 0, got {period}")
    if not until > t0:
        raise InterpolationError(f"repeated: nothing to repeat before {until}")
    one = window(p, t0, t0 + period) if p.span[1] != t0 + period else p
    copies = int(np.ceil((until - t0) / period))
    c = np.concatenate([one.c] * copies, axis=1)
    starts = np.concatenate([one.x[:-1] + k * period for k in range(copies)] + [[t0 + copies * period]])
    whole = PPoly(c, starts, one.end)
    return whole if copies * period == until - t0 else window(whole, t0, until)
