"""The one compiled representation: a piecewise polynomial over breakpoints, for D channels at once.

Every interpolation method in this package is a constructor that computes coefficients for `PPoly`;
evaluation, derivatives and exact extrema live here once.

Layout (scipy's ``PPoly`` with a trailing channel axis): breakpoints ``x`` of shape (m + 1,), strictly
increasing, and coefficients ``c`` of shape (k + 1, m, D), highest power first, so that on segment i

    p_d(t) = sum_j c[j, i, d] * (t - x[i]) ** (k - j),   x[i] <= t < x[i + 1].

Outside ``[x[0], x[m]]`` a curve holds its end values (derivatives are zero there): an animation holds its
first pose before the first key and its last pose after the last key. A curve built from keys evaluates to
the key's stored value at every key time exactly: at a breakpoint the segment that starts there gives its
constant term, and at the last breakpoint (and after it) the curve gives its stored ``end`` value (the last
key) rather than the rounded sum of the last segment's terms.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ._checks import real_array
from .distinct import distinct
from .errors import InterpolationError

# The bulk evaluation's chunks: _CHUNK times per merge, _CHUNK values (times × channels) per Horner pass,
# so that every work array stays under 128 KiB. The C allocator hands out larger blocks as fresh pages, and
# faulting those in cost more than the evaluation (10,000 times × 20 channels: 920 page faults and 4.1 ms
# of CPU a call with 1 MiB work arrays; none and 1.3 ms with these).
_CHUNK = 15360


@dataclass(frozen=True)
class Extrema:
    """Exact per-channel extrema of a curve over an interval.

    Attributes:
        min, max: shape (D,), the smallest and largest value of each channel.
        t_min, t_max: shape (D,), a time at which each is reached.
    """

    min: np.ndarray
    max: np.ndarray
    t_min: np.ndarray
    t_max: np.ndarray


class PPoly:
    """Piecewise polynomial curve with D channels.

    Args:
        c: coefficients, shape (k + 1, m, D) (or (k + 1, m) for one channel), highest power first,
            in powers of (t - x[i]).
        x: breakpoints, shape (m + 1,), strictly increasing, finite.
        end: the value at and after ``x[m]``, shape (D,) (a constructor passes its last key); default
            the last segment's value at ``x[m]``.
    """

    __slots__ = ("c", "x", "end", "_xl", "_hot", "_deriv")

    def __init__(self, c, x, end=None):
        c = real_array(c, "coefficients")
        x = real_array(x, "breakpoints")
        if c.ndim == 2:
            c = c[:, :, None]
        if c.ndim != 3 or c.shape[0] < 1:
            raise InterpolationError(f"coefficients must have shape (k+1, m, D), got {c.shape}")
        if x.ndim != 1 or x.size != c.shape[1] + 1:
            raise InterpolationError(
                f"breakpoints must have shape ({c.shape[1] + 1},) for {c.shape[1]} segments, got {x.shape}")
        if not np.all(np.isfinite(x)) or np.any(np.diff(x) <= 0):
            raise InterpolationError("breakpoints must be finite and strictly increasing")
        if not np.all(np.isfinite(c)):
            raise InterpolationError("coefficients must be finite")
        if end is not None:
            end = real_array(end, "end value").reshape(-1)
            if end.shape != (c.shape[2],) or not np.all(np.isfinite(end)):
                raise InterpolationError(f"end value must be finite with shape ({c.shape[2]},), got {end}")
        self._set(c, x, end)

    @classmethod
    def trusted(cls, c: np.ndarray, x: np.ndarray, end: np.ndarray | None = None) -> "PPoly":
        """A PPoly from arrays a constructor of this package has just computed from validated keys:
        float64, c of shape (k + 1, m, D), x of shape (m + 1,) strictly increasing, end None or (D,);
        nothing is checked."""
        p = cls.__new__(cls)
        p._set(c, x, end)
        return p

    def _set(self, c: np.ndarray, x: np.ndarray, end: np.ndarray | None) -> None:
        self.c = c = np.ascontiguousarray(c)   # contiguous rows c[j], x for the evaluation's gathers
        self.x = x = np.ascontiguousarray(x)
        if end is None:   # the last segment at its right end, by Horner
            h = x[-1] - x[-2]
            end = c[0, -1, :].copy()
            for j in range(1, c.shape[0]):
                end = end * h + c[j, -1, :]
        self.end = end
        self._xl = x.tolist()
        # The segment at() evaluated last and its coefficients as Python floats, per channel (D of them): the
        # highest power's and the others', highest first. A control loop stays on a segment for many ticks.
        self._hot: tuple[int, list[tuple[float, list[float]]]] = (-1, [])
        self._deriv: dict[int, PPoly] = {}

    # ----------------------------------------------------------------------------------------- shape
    @property
    def degree(self) -> int:
        """Polynomial degree k of the representation (some segments may be of lower degree)."""
        return self.c.shape[0] - 1

    @property
    def n_segments(self) -> int:
        return self.c.shape[1]

    @property
    def n_channels(self) -> int:
        return self.c.shape[2]

    @property
    def span(self) -> tuple[float, float]:
        """(first, last) breakpoint time (s)."""
        return self._xl[0], self._xl[-1]

    # ------------------------------------------------------------------------------------ evaluation
    def __call__(self, t, nu: int = 0) -> np.ndarray:
        """Evaluate the ``nu``-th derivative (NaN at a NaN time).

        Times in any order; sorted times (non-decreasing, the usual sampling grid) skip a sort.

        Args:
            t: a scalar time, or times of shape (n,) (or any shape).
            nu: derivative order, 0, 1, 2, ...

        Returns:
            shape (D,) for a scalar ``t``, else ``t.shape + (D,)``.
        """
        if nu:
            return self.derivative(nu)(t)
        t = real_array(t, "evaluation times")
        if t.ndim == 0:
            return self.at(float(t))
        tt = t.ravel()
        y = np.empty((tt.size, self.n_channels))
        # Evaluation walks sorted times; other times are sorted first and each value is written to its place.
        if _ascending(tt):
            self._walk(tt, y, None)
        else:
            order = np.argsort(tt)
            self._walk(tt[order], y, order)
        return y.reshape(t.shape + (self.n_channels,))

    def _walk(self, t: np.ndarray, y: np.ndarray, rows: np.ndarray | None) -> None:
        """Write the values at sorted times ``t`` (shape (n,), non-decreasing, NaN last) into ``y`` (shape
        (n, D)): the value at ``t[k]`` into row k, or into row ``rows[k]``.

        A chunk of times at a time (its work arrays stay small): the chunk's segments by a merge walk
        (:meth:`_segments`), then, a smaller chunk at a time when there are several channels, Horner's rule
        on the rows of ``c[j]`` gathered for those times. Every operation runs over contiguous (times ×
        channels) arrays, the time offsets repeated per channel.
        """
        c, x, D = self.c, self.x, self.n_channels
        x0, x1 = self._xl[0], self._xl[-1]
        # [0, lo): before the span; [lo, hi): on a segment; [hi, nan): after it; [nan, n): NaN. A derivative
        # curve takes its last segment's value at x[m] itself (it is zero only beyond).
        lo = int(np.searchsorted(t, x0, "left"))
        hi = int(np.searchsorted(t, x1, "right" if self._zero_outside else "left"))
        nan = int(np.searchsorted(t, np.nan, "left"))
        for a, b, v in ((0, lo, 0.0 if self._zero_outside else c[-1, 0]),
                        (hi, nan, 0.0 if self._zero_outside else self.end), (nan, t.size, np.nan)):
            y[slice(a, b) if rows is None else rows[a:b]] = v
        if hi == lo:
            return
        step = max(_CHUNK // D, 1)                       # times per Horner pass
        n = min(step, hi - lo)
        d, g, out = np.empty(n), np.empty((n, D)), np.empty((n if rows is not None else 0, D))
        first, rest = 0, tuple(c[1:])
        for a0 in range(lo, hi, _CHUNK):
            seg, first = self._segments(t[a0:min(a0 + _CHUNK, hi)], first)
            for a in range(a0, a0 + seg.size, step):
                b = min(a + step, a0 + seg.size)
                ta, i = t[a:b], seg[a - a0:b - a0]
                da, ga = d[:b - a], g[:b - a]
                np.subtract(ta, x.take(i, out=da, mode="clip"), out=da)   # t − x[i]: the indices are in range
                dd = da[:, None] if D == 1 else np.repeat(da, D).reshape(-1, D)
                ya = y[a:b] if rows is None else out[:b - a]
                c[0].take(i, axis=0, out=ya, mode="clip")
                for cj in rest:
                    ya *= dd
                    ya += cj.take(i, axis=0, out=ga, mode="clip")
                if rows is not None:
                    y[rows[a:b]] = ya

    def _segments(self, t: np.ndarray, first: int = 0) -> tuple[np.ndarray, int]:
        """Segment of each sorted time ``t`` (shape (n,), within the span, none before segment ``first``):
        shape (n,), the i with x[i] <= t < x[i + 1] (the last segment at x[m]); and the last time's segment.

        A merge of the times with the breakpoints they cross, done as binary searches of the shorter list
        in the longer (O(min · log max)): usually each crossed breakpoint's place among the times, then
        each segment repeated over the times it holds; breakpoints that outnumber the times (a few times
        on a long track) are searched the other way.
        """
        xl, last = self._xl, self.n_segments - 1
        first = min(bisect.bisect_right(xl, float(t[0]), first) - 1, last)
        end = min(bisect.bisect_right(xl, float(t[-1]), first) - 1, last)
        inner = self.x[first + 1:end + 1]
        if inner.size > t.size:
            i = np.searchsorted(inner, t, side="right")
            i += first
            return i, end
        bounds = np.empty(inner.size + 2, dtype=np.intp)   # each segment's first time, and the end
        bounds[0], bounds[-1] = 0, t.size
        bounds[1:-1] = np.searchsorted(t, inner, side="left")
        return np.repeat(np.arange(first, end + 1), np.subtract(bounds[1:], bounds[:-1])), end

    def at(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """Evaluate at one time: the control loop's case (no array of times is built). The same values as
        :meth:`__call__`, bit for bit (Horner's rule, in the same order, on Python floats: cheaper than numpy on a
        handful of channels).

        Args:
            t: time (s).
            out: optional array of shape (D,) to write into.

        Returns:
            shape (D,).
        """
        xl = self._xl
        if xl[0] < t < xl[-1]:
            i = bisect.bisect_right(xl, t) - 1
            hot = self._hot
            if hot[0] != i:             # the segment's coefficients per channel: (highest, the others)
                self._hot = hot = (i, [(c[0], c[1:]) for c in self.c[:, i, :].T.tolist()])
            dt = t - xl[i]
            y = []
            for v, lower in hot[1]:
                for c in lower:
                    v = v * dt + c
                y.append(v)
            if out is None:
                return np.array(y)
            out[...] = y
            return out
        if self._zero_outside and (t < xl[0] or t > xl[-1]):
            value: float | np.ndarray = 0.0
        elif t <= xl[0]:
            value = self.c[-1, 0]
        elif t >= xl[-1]:
            value = self.end
        else:  # NaN
            value = np.nan
        if out is None:
            return np.full(self.n_channels, value) if np.ndim(value) == 0 else np.array(value)
        out[...] = value
        return out

    # A position curve holds its end values outside the span; its derivatives are zero there.
    _zero_outside = False

    def derivative(self, nu: int = 1) -> "PPoly":
        """The ``nu``-th derivative as a PPoly (zero outside the span). Cached."""
        if nu < 0:
            raise InterpolationError(f"derivative order must be >= 0, got {nu}")
        if nu == 0:
            return self
        d = self._deriv.get(nu)
        if d is None:
            k = self.degree
            if nu > k:
                c = np.zeros((1,) + self.c.shape[1:])
            else:
                powers = np.arange(k, nu - 1, -1)
                factor = np.ones(k + 1 - nu)
                for r in range(nu):
                    factor *= powers - r
                c = self.c[: k + 1 - nu] * factor[:, None, None]
            d = _ZeroOutside.trusted(c, self.x)
            self._deriv[nu] = d
        return d

    # ------------------------------------------------------------------------------------- algebra
    def scaled(self, factors) -> "PPoly":
        """A copy with channel d multiplied by ``factors[d]`` (shape (D,), or a scalar); a derivative curve
        stays zero outside the span."""
        f = np.broadcast_to(real_array(factors, "scale factors"), (self.n_channels,))
        return type(self)(self.c * f[None, None, :], self.x, self.end * f)

    def select(self, channels) -> "PPoly":
        """A curve with only the given channel indices, in that order."""
        channels = list(channels)
        return type(self)(self.c[:, :, channels], self.x, self.end[channels])

    def cropped(self, t0: float, t1: float) -> "PPoly":
        """The curve between ``t0`` and ``t1`` only (t0 < t1): the same values there, breakpoints ``t0``, this
        curve's breakpoints inside, and ``t1``; outside, the values at ``t0`` and at ``t1`` held. The value at
        ``t1`` is this curve's there; where it jumps at ``t1`` (a step track's key) a one-ulp segment after
        ``t1`` holds it, as a step track holds its last key, so the jump stays a jump at an inner breakpoint."""
        a, b = float(t0), float(t1)
        if not (math.isfinite(a) and math.isfinite(b) and a < b):
            raise InterpolationError(f"a cropped curve needs finite t0 < t1, got [{t0}, {t1}]")
        x = np.concatenate([[a], self.x[(self.x > a) & (self.x < b)], [b]])
        c = _reexpanded(self, x[:-1], self.degree)
        end = self.at(b)
        left = c[0, -1, :].copy()                              # the last segment at t1, by Horner
        h = b - x[-2]
        for j in range(1, c.shape[0]):
            left = left * h + c[j, -1, :]
        scale = max(1.0, float(np.max(np.abs(c[-1]))))
        if np.any(np.abs(end - left) > 1e-9 * scale):          # a jump at t1: hold its value one ulp
            hold = np.zeros((c.shape[0], 1, c.shape[2]))
            hold[-1, 0] = end
            c, x = np.concatenate([c, hold], axis=1), np.append(x, ulp_after(b))
        return type(self)(c, x, end)

    def jumps(self, nu: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Discontinuities of the ``nu``-th derivative at the interior breakpoints.

        Returns:
            times shape (m − 1,) and right-minus-left limits shape (m − 1, D); zero where continuous
            (up to rounding).
        """
        t, left, right = self.sides(nu)
        return t, right - left

    def sides(self, nu: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ``nu``-th derivative just before and just after each interior breakpoint.

        Returns:
            times shape (m − 1,), left limits and right limits, each shape (m − 1, D).
        """
        q = self.derivative(nu)
        h = np.diff(q.x)[:-1]                           # lengths of the segments left of each interior break
        left = q.c[0, :-1, :].copy()
        for j in range(1, q.c.shape[0]):
            left = left * h[:, None] + q.c[j, :-1, :]
        return q.x[1:-1].copy(), left, q.c[-1, 1:, :].copy()

    # ------------------------------------------------------------------------------------- extrema
    def extrema(self, t0: float | None = None, t1: float | None = None) -> Extrema:
        """Exact minimum and maximum of every channel over ``[t0, t1]`` (default: the span).

        Candidates are the interval ends, the breakpoints inside it and the real roots of the derivative
        inside each segment: closed form up to cubic segments, companion-matrix roots above. Outside the
        span a curve holds its end values and a derivative curve is zero; an interval reaching out there
        counts those values too.
        """
        x0, x1 = self.span
        a = x0 if t0 is None else float(t0)
        b = x1 if t1 is None else float(t1)
        if np.isnan(a) or np.isnan(b):
            raise InterpolationError(f"extrema interval must be numbers, got t0 = {t0}, t1 = {t1}")
        if t0 is None:   # only t1 given, before the span: the interval is the one time t1
            a = min(a, b)
        if t1 is None:   # only t0 given, after the span: the interval is the one time t0
            b = max(a, b)
        if b < a:
            raise InterpolationError(f"extrema interval is empty: t1 = {t1} < t0 = {t0}")
        D = self.n_channels
        lo_t, hi_t = max(a, x0), min(b, x1)
        if hi_t < lo_t:  # the interval lies wholly outside the span, where the curve is constant
            v = self(np.array([a]))[0]
            return Extrema(v, v.copy(), np.full(D, a), np.full(D, a))
        lo = min(max(bisect.bisect_right(self._xl, lo_t) - 1, 0), self.n_segments - 1)
        # The segment starting at hi_t (if hi_t is an interior breakpoint) holds the value at hi_t.
        hi = min(max(bisect.bisect_right(self._xl, hi_t), lo + 1), self.n_segments)
        segs = np.arange(lo, hi)
        xs = self.x[segs]
        starts = np.maximum(xs, lo_t)
        ends = np.minimum(self.x[segs + 1], hi_t)
        # Candidates (rows: the same segment for all channels): the segments' ends, then derivative roots.
        crit = self._critical_times(segs, starts, ends)
        tc = np.empty(((2 + len(crit)) * segs.size, D))
        tc[: segs.size] = starts[:, None]
        tc[segs.size: 2 * segs.size] = ends[:, None]
        for r, times in enumerate(crit, start=2):
            tc[r * segs.size: (r + 1) * segs.size] = times
        rows = np.tile(segs, 2 + len(crit))
        x_row = self.x[rows][:, None]
        valid = ~np.isnan(tc)
        tc = np.where(valid, tc, x_row)
        dt = tc - x_row
        cs = self.c[:, rows, :]
        val = cs[0].copy()
        for j in range(1, cs.shape[0]):
            val *= dt
            val += cs[j]
        if not self._zero_outside:   # the stored end value, as evaluation gives it
            val = np.where(tc == x1, self.end, val)
        vmin = np.where(valid, val, np.inf)
        vmax = np.where(valid, val, -np.inf)
        imin = np.argmin(vmin, axis=0)
        imax = np.argmax(vmax, axis=0)
        cols = np.arange(D)
        e = Extrema(vmin[imin, cols], vmax[imax, cols], tc[imin, cols], tc[imax, cols])
        if self._zero_outside and (a < x0 or b > x1):
            tz = a if a < x0 else b
            for v, t, better in ((e.min, e.t_min, e.min > 0), (e.max, e.t_max, e.max < 0)):
                v[better] = 0.0
                t[better] = tz
        return e

    def _critical_times(self, segs, starts, ends) -> list[np.ndarray]:
        """Roots of p' inside each segment: a list of arrays of shape (n_segs, D), NaN where none."""
        k = self.degree
        if k <= 1:
            return []
        c = self.c[:, segs, :]
        x = self.x[segs][:, None]
        s, e = starts[:, None], ends[:, None]

        def inside(r):
            t = x + r
            return np.where((t > s) & (t < e), t, np.nan)

        if k == 2:
            a2, b2 = 2 * c[0], c[1]
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(a2 != 0, -b2 / a2, np.nan)
            return [inside(r)]
        if k == 3:
            # p'(τ) = 3a τ² + 2b τ + c; stable quadratic roots.
            A, B, C = 3 * c[0], 2 * c[1], c[2]
            disc = B * B - 4 * A * C
            with np.errstate(divide="ignore", invalid="ignore"):
                sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
                q = -0.5 * (B + np.copysign(sq, B))
                r1 = np.where(A != 0, q / A, np.where(B != 0, -C / B, np.nan))
                r2 = np.where(A != 0, np.where(q != 0, C / q, np.nan), np.nan)
            return [inside(r1), inside(r2)]
        # Higher degree: real roots of the derivative polynomial, per segment and channel, as eigenvalues of
        # companion matrices, batched by the polynomials' actual degree (leading zeros dropped). The roots
        # are found in u = (t − x[i])/h_i, so "negligible leading coefficient" does not depend on the unit
        # of time (in powers of t − x[i], c_j scales as h^−j: a 1,000 s segment would lose its top terms).
        h = (self.x[segs + 1] - self.x[segs])[:, None]
        dc = self.derivative().c[:, segs, :] * h ** np.arange(k - 1, -1, -1.0)[:, None, None]
        dc = dc.reshape(k, -1).T                                     # (B, k), highest power of u first
        out = np.full((dc.shape[0], k - 1), np.nan)
        big = np.abs(dc) > 1e-14 * np.max(np.abs(dc), axis=1, keepdims=True)
        lead = np.where(big.any(axis=1), np.argmax(big, axis=1), k)
        for first in distinct(lead):
            deg = k - 1 - first
            if deg < 1:
                continue
            rows = np.flatnonzero(lead == first)
            coef = dc[rows, first:]
            comp = np.zeros((rows.size, deg, deg))
            comp[:, 0, :] = -coef[:, 1:] / coef[:, :1]
            comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
            roots = np.linalg.eigvals(comp)
            real = np.abs(roots.imag) <= 1e-9 * (1 + np.abs(roots.real))
            out[rows, :deg] = np.where(real, roots.real, np.nan)
        out = out.T.reshape(k - 1, segs.size, self.n_channels) * h
        return [inside(out[j]) for j in range(k - 1)]


def _ascending(t: np.ndarray) -> bool:
    """Whether times of shape (n,) are non-decreasing (a NaN compares false, so times with one are not):
    one pass, in slices whose comparison arrays stay small (see _CHUNK)."""
    step = 8 * _CHUNK                                  # booleans: one byte each
    return all(np.all(s[1:] >= s[:-1]) for s in (t[a:a + step + 1] for a in range(0, t.size - 1, step)))


class _ZeroOutside(PPoly):
    """A derivative curve: the values outside the span are zero (the position is held there)."""

    __slots__ = ()
    _zero_outside = True


def stack(curves: list[PPoly]) -> PPoly:
    """Join curves with their own breakpoints into one curve on the union of all breakpoints.

    Each input's channels keep their meaning; a channel whose own span ends before (or starts after)
    the union's holds its end value there, as it would alone. A union segment that starts inside an
    input's segment gets that polynomial re-expanded about its start (a Taylor shift by repeated
    synthetic division: no factorials, so high degrees neither overflow nor lose the keys); one that starts
    at an input's breakpoint copies its coefficients exactly.

    Returns:
        a PPoly with sum of the inputs' channel counts, degree the largest input degree.
    """
    if not curves:
        raise InterpolationError("stack needs at least one curve")
    x = distinct(np.concatenate([p.x for p in curves]))
    if x.size < 2:
        raise InterpolationError("stacked curves span no time")
    k = max(p.degree for p in curves)
    blocks = [_reexpanded(p, x[:-1], k) for p in curves]
    ends = np.concatenate([p.end for p in curves])
    return PPoly(np.concatenate(blocks, axis=2), x, ends)


def _reexpanded(p: PPoly, starts: np.ndarray, k: int) -> np.ndarray:
    """Coefficients (k + 1, S, D) of ``p`` on segments that start at ``starts`` (sorted), in degree ``k`` >=
    ``p.degree``: where a start falls inside one of ``p``'s segments its polynomial is re-expanded about the
    start (a Taylor shift by repeated synthetic division: no factorials, so high degrees neither overflow nor
    lose the keys); at one of ``p``'s breakpoints its coefficients are copied exactly; before (after) its span
    the curve holds its first (end) value."""
    c = np.zeros((k + 1, starts.size, p.n_channels))
    x0, x1 = p.span
    inside = (starts >= x0) & (starts < x1)
    i = np.clip(np.searchsorted(p.x, starts, side="right") - 1, 0, p.n_segments - 1)[inside]
    b = p.c[:, i, :].copy()                                   # (k_p + 1, S_inside, D), highest first
    w = (starts[inside] - p.x[i])[:, None]
    shifted = np.flatnonzero(w[:, 0] != 0)
    if shifted.size and p.degree:
        bs, ws = b[:, shifted], w[shifted]
        for r in range(p.degree):                             # p(τ + w) in powers of τ
            for j in range(1, p.degree + 1 - r):
                bs[j] += ws * bs[j - 1]
        b[:, shifted] = bs
    c[k - p.degree:, inside] = b
    c[k, starts < x0] = p.c[-1, 0, :]                         # before its span: its first value
    c[k, starts >= x1] = p.end                                # after it: its end value, exactly
    return c


def ulp_after(t: float) -> float:
    """The breakpoint one ulp of ``max(|t|, 1)`` after ``t`` (never subnormal, so 1/h stays finite)."""
    return float(t) + float(np.spacing(max(abs(float(t)), 1.0)))
