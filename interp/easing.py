"""Slow-in / slow-out: re-shape the segments next to eased keys so they arrive at / leave the key at rest.

:func:`apply_ease` takes any built track (a PPoly whose breakpoints include the key times) and per-key flags
``arrive`` (the motion arrives at key k with zero velocity: an ``in`` ease) and ``leave`` (it leaves key k
with zero velocity: ``out``). The segment from key i to key i + 1 is start-eased if ``leave[i]`` and
end-eased if ``arrive[i + 1]``; with u = (t − t_i)/h, Δ = p_{i+1} − p_i and E the curve's in-out easing
(0 → 1, zero slope at both ends) it becomes

- both ends eased:  p(t) = p_i + Δ·E(u)
- end eased only:   p(t) = p_i + Δ·E(u) + m_i·h·u(1 − u)(1 − E(u))    (m_i: the track's slope leaving key i)
- start eased only: p(t) = p_i + Δ·E(u) − m_{i+1}·h·u(1 − u)E(u)       (m_{i+1}: its slope arriving at i + 1)

so the eased end is at rest (with the curve's own acceleration there: zero for min_jerk, cubic and quint),
the free end keeps the track's own slope (C1 with the neighbouring segment) and both keys are still passed
through. p_i, Δ and the slopes are read from the segment itself, so a step (constant) segment has Δ = 0
and slopes 0 and is left unchanged. When the two eased keys of a segment name different curves,
E = (1 − u)·E_i + u·E_{i+1} (still 0 → 1 with zero end slopes, and monotone).

Monotone methods stay monotone: with a = m·h/Δ the free-end slope in units of the segment's secant, the
one-sided forms are monotone for 0 <= a <= :data:`MONOTONE_SLOPE` (3.47, the smallest bound over the
curves; sine's). PCHIP's slopes never exceed 3 secants and linear's are 1, so an eased pchip, linear or
step segment stays between its two keys. (The blend p_i + Δ·E + (1 − E)·m·h·u, which has no u(1 − u)
factor, is monotone only for a <= 1: PCHIP keys 0 → 60 → −60 eased that way reached 69.5.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.polynomial import polynomial as P

from ._checks import real_array
from .distinct import distinct
from .errors import InterpolationError
from .ppoly import PPoly

MONOTONE_SLOPE = 3.47
"""Largest free-end slope, in secants of the segment, for which a one-side eased segment is monotone with
every curve (sine: 3.478, quad: 3.556, min_jerk: 3.612, cubic: 3.75, quint: 3.889)."""

SINE_DEGREE = 11
SINE_MAX_ERROR = 1.3e-11   # measured max |E(u) − ½(1 − cos πu)| on a 200,001-point grid: 1.22e-11


def _sine_coefficients() -> np.ndarray:
    """Degree-11 polynomial for ½(1 − cos πu) on [0, 1], ascending powers of u.

    Form: E = 3u² − 2u³ + u²(1 − u)²·r(u) with r odd about u = ½ (so E − ½ is odd, like the sine), which
    makes E(0) = 0, E(1) = 1, E'(0) = E'(1) = 0 hold by construction; the four coefficients of r are a
    least-squares fit on 400 Chebyshev nodes. Max error 1.22e-11 (degree 9 would give 3.3e-9).
    """
    n_odd = (SINE_DEGREE - 3) // 2
    nodes = 400
    s = 0.5 * np.cos(np.pi * (np.arange(nodes) + 0.5) / nodes)       # s = u − ½ in [−½, ½]
    target = 0.5 * np.sin(np.pi * s) - 1.5 * s + 2 * s ** 3           # E − smoothstep, in s
    bump = (0.25 - s ** 2) ** 2                                       # u²(1 − u)²
    basis = np.stack([bump * s ** (2 * k + 1) for k in range(n_odd)], axis=1)
    b = np.linalg.lstsq(basis, target, rcond=None)[0]
    r = np.zeros(2 * n_odd)
    r[1::2] = b
    q_s = P.polyadd([0.5, 1.5, 0.0, -2.0], P.polymul([1 / 16, 0.0, -0.5, 0.0, 1.0], r))
    c = _shift(q_s, -0.5)                                             # q(u − ½) in powers of u
    c[:2] = 0.0                                                       # exactly zero value and slope at 0
    return c


def _shift(c: np.ndarray, a: float) -> np.ndarray:
    """Coefficients (ascending, same length) of q(v + a) in powers of v, for q with ascending coefficients c."""
    j = np.arange(len(c))
    binom = np.array([[math.comb(jj, r) if jj >= r else 0 for jj in j] for r in j], dtype=float)
    return (binom * float(a) ** np.maximum(j[None, :] - j[:, None], 0)) @ np.asarray(c, dtype=float)


def _penner(n: int) -> list[tuple[float, float, np.ndarray]]:
    lo = np.zeros(n + 1)
    lo[n] = 2.0 ** (n - 1)
    hi = P.polysub([1.0], 2.0 ** (n - 1) * P.polypow([1.0, -1.0], n))
    return [(0.0, 0.5, lo), (0.5, 1.0, hi)]


# Each curve: pieces (u_start, u_end, ascending coefficients in u) covering [0, 1].
CURVES: dict[str, list[tuple[float, float, np.ndarray]]] = {
    "min_jerk": [(0.0, 1.0, np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0]))],
    "sine": [(0.0, 1.0, _sine_coefficients())],
    "quad": _penner(2),
    "cubic": _penner(3),
    "quint": _penner(5),
}
DEFAULT_CURVE = "min_jerk"


def ease_curve(name: str, u) -> np.ndarray:
    """Evaluate the in-out easing E of curve ``name`` at u in [0, 1] (array-like; NaN outside). For tests
    and plots."""
    u = np.asarray(u, dtype=float)
    out = np.full_like(u, np.nan)
    for a, b, c in _curve(name):
        sel = (u >= a) & (u <= b)
        out[sel] = P.polyval(u[sel], c)
    return out


def apply_ease(track: PPoly, arrive, leave, curve: str | Sequence[str | None] = DEFAULT_CURVE, *,
               times=None) -> PPoly:
    """Slow-in/slow-out at flagged keys of a built track (vectorised: no Python loop over segments).

    Args:
        track: any track with D channels whose breakpoints include the key times, one polynomial piece
            between consecutive keys (every constructor of this package builds one).
        arrive: bool, shape (n,): arrive at key k with zero velocity (``in``).
        leave: bool, shape (n,): leave key k with zero velocity (``out``); ``in_out`` sets both.
        curve: ``sine``, ``quad``, ``cubic``, ``quint`` or ``min_jerk``, one name or one per key (None: the
            default, ``min_jerk``).
        times: key times (s), shape (n,); default the track's breakpoints (with flags of shape (1,): the
            track's one key). A one-key track is returned unchanged (it has no segment to ease).

    Returns:
        a PPoly of degree max(track degree, easing degree + 2): the quad/cubic/quint curves are piecewise,
        so their segments get an extra breakpoint at the middle.
    """
    if times is not None:
        keys = real_array(times, "ease key times")
    elif np.ndim(arrive) == 1 and np.size(arrive) == 1:
        keys = track.x[:1]                             # a one-key track: its one key
    else:
        keys = track.x
    n = keys.size
    arrive = _flags(arrive, n, "arrive")
    leave = _flags(leave, n, "leave")
    ids = _curve_ids(curve, n)
    if n < 2 or not (arrive[1:].any() or leave[:-1].any()):
        return track
    seg = np.searchsorted(track.x, keys)
    if np.any(seg >= track.x.size) or np.any(track.x[np.minimum(seg, track.x.size - 1)] != keys):
        raise InterpolationError("ease: every key time must be a breakpoint of the track")
    if np.any(np.diff(seg) != 1):
        raise InterpolationError("ease: the track must have exactly one polynomial piece between keys")

    # The segments from key i to key i + 1 (track segment seg[i]), their ends and the track's own slopes.
    k, D = track.degree, track.n_channels
    j = seg[:-1]
    c = track.c[:, j, :]                                # (k + 1, n − 1, D), highest power first
    h = np.diff(keys)[:, None]
    p0 = c[k]
    p1 = c[0].copy()
    v1 = c[0] * k if k else np.zeros_like(p0)
    for r in range(1, k + 1):                           # value and slope at the segment's end (Horner)
        p1 = p1 * h + c[r]
        if r < k:
            v1 = v1 * h + c[r] * (k - r)
    m0 = c[k - 1] if k else np.zeros_like(p0)
    moving = np.any(c[:k] != 0, axis=(0, 2)) if k else np.zeros(n - 1, bool)   # a constant stays
    eased = (leave[:-1] | arrive[1:]) & moving
    data = np.stack([p0, p1 - p0, m0 * h, v1 * h])      # (4, n − 1, D): p_i, Δ, h·m_i, h·m_{i+1}

    # Group the eased segments by shape (which ends, which curves): a handful of Python iterations.
    code = _segment_codes(arrive, leave, ids)
    codes, inverse = np.unique(code[eased], return_inverse=True)
    group = np.full(n - 1, -1)
    group[eased] = inverse
    shape_list = [_shape(int(q)) for q in codes]
    pieces = np.ones(track.n_segments, int)
    pieces[j[eased]] = np.array([len(sh) for sh in shape_list], int)[inverse]
    deg = max([k] + [b.shape[1] - 1 for sh in shape_list for _, b in sh])

    # Output: unchanged segments copied, eased ones replaced by their pieces.
    offset = np.concatenate([[0], np.cumsum(pieces)])
    coef = np.zeros((deg + 1, offset[-1], D))
    xb = np.empty(offset[-1] + 1)
    keep = np.ones(track.n_segments, bool)
    keep[j[eased]] = False
    coef[deg - k:, offset[:-1][keep]] = track.c[:, keep]
    xb[offset[:-1][keep]] = track.x[:-1][keep]
    xb[-1] = track.x[-1]
    for g, shape in enumerate(shape_list):
        sel = np.flatnonzero(group == g)
        if not sel.size:
            continue
        t0, hh = keys[sel], h[sel]
        for r, (ua, basis) in enumerate(shape):
            cu = np.einsum("rs,rgd->sgd", basis, data[:, sel])         # powers of (u − ua), ascending
            cu /= hh[None] ** np.arange(basis.shape[1])[:, None, None]  # powers of (t − t_a), seconds
            rows = offset[j[sel]] + r
            coef[deg + 1 - basis.shape[1]:, rows] = cu[::-1]
            xb[rows] = t0 + ua * hh[:, 0] if ua else t0
    return PPoly(coef, xb, track.end)


def ease_warp(u, arrive, leave, curve: str | Sequence[str | None] = DEFAULT_CURVE, segment=None, *,
              n_keys: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The time warp that eases a curve parameterised per segment by u in [0, 1] (a rotation channel).

    Segment i runs from key i to key i + 1. Its warp w is the eased segment of this module for the values
    0 → 1 with free-end slopes 1 (module docstring): w = E (both ends eased), E + u(1 − u)(1 − E) (end),
    E − u(1 − u)E (start), u (neither). It rises monotonically from 0 to 1, has zero slope at an eased end
    and slope 1 at a free one, so q(w(u)) keeps the curve's path and, at a free end, its speed.

    Args:
        u: shape (m,), in [0, 1].
        arrive, leave, curve: per key, as :func:`apply_ease` (n keys).
        segment: shape (m,), the segment index (0 .. n − 2) of each u.
        n_keys: the number of keys n the flags must have (default: as many as ``arrive``).

    Returns:
        (w, dw/du), each shape (m,).
    """
    u = real_array(u, "warp parameters")
    segment = np.zeros(u.shape, int) if segment is None else np.asarray(segment, dtype=int)
    n = np.size(arrive) if n_keys is None else n_keys
    arrive, leave = _flags(arrive, n, "arrive"), _flags(leave, n, "leave")
    code = np.where(leave[:-1] | arrive[1:], _segment_codes(arrive, leave, _curve_ids(curve, n)), -1)[segment]
    w, dw = u.astype(float, copy=True), np.ones(u.shape)
    for q in distinct(code[code >= 0]):
        sel = np.flatnonzero(code == q)
        pieces = _shape(int(q))
        bounds = [ua for ua, _ in pieces[1:]]
        piece = np.searchsorted(bounds, u[sel], side="right")
        for r, (ua, basis) in enumerate(pieces):
            at = sel[piece == r]
            cw = basis[1] + basis[2] + basis[3]              # p_i = 0, Δ = 1, h·m_i = h·m_{i+1} = 1
            w[at] = P.polyval(u[at] - ua, cw)
            dw[at] = P.polyval(u[at] - ua, P.polyder(cw))
    return w, dw


def _segment_codes(arrive: np.ndarray, leave: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """A shape code per segment, shape (n − 1,): (kind·C + first)·C + second with C = len(CURVES), kind 1
    (start eased), 2 (end eased) or 3 (both), first/second the curves' indices (see :func:`_shape`). A
    segment with neither end eased gets a code too; callers mask it."""
    start, end = leave[:-1], arrive[1:]
    kind = np.where(start & end, 3, np.where(end, 2, 1))
    first = np.where(kind == 2, ids[1:], ids[:-1])      # end-eased only: the arriving key's curve
    second = np.where(kind == 3, ids[1:], first)
    return (kind * len(CURVES) + first) * len(CURVES) + second


@lru_cache(maxsize=None)
def _shape(code: int) -> list[tuple[float, np.ndarray]]:
    """The pieces of an eased segment in u = (t − t_i)/h: (u_start, basis (4, size)), where row r of basis
    holds the ascending coefficients, in powers of (u − u_start), that multiply p_i, Δ, h·m_i, h·m_{i+1}.

    ``code`` (see :func:`_segment_codes`) holds kind 1: start eased, 2: end eased, 3: both, and
    ``first``/``second``: indices into :data:`CURVES` of the curves (both eased with two different curves:
    E = (1 − u)·E_first + u·E_second). Cached: callers must not modify the arrays.
    """
    C = len(CURVES)
    kind, first, second = code // (C * C), code // C % C, code % C
    names = list(CURVES)
    curves = [CURVES[names[first]]] + ([CURVES[names[second]]] if second != first else [])
    cuts = sorted({a for cv in curves for a, _, _ in cv} | {1.0})
    out = []
    for ua, ub in zip(cuts[:-1], cuts[1:]):
        mid = 0.5 * (ua + ub)
        es = [next(cf for a, b, cf in cv if a <= mid <= b) for cv in curves]
        E = es[0] if len(es) == 1 else P.polyadd(P.polymul([1.0, -1.0], es[0]), P.polymul([0.0, 1.0], es[1]))
        bump = [0.0, 1.0, -1.0]                                   # u(1 − u)
        A = P.polymul(bump, P.polysub([1.0], E)) if kind == 2 else np.zeros(1)   # free start: h·m_i
        B = -P.polymul(bump, E) if kind == 1 else np.zeros(1)                    # free end: h·m_{i+1}
        size = max(len(E), len(A), len(B))
        basis = np.zeros((4, size))
        basis[0, 0] = 1.0
        for row, poly in ((1, E), (2, A), (3, B)):
            basis[row, :len(poly)] = poly
        out.append((ua, _shift(basis.T, ua).T if ua else basis))
    return out


def _curve_ids(curve, n: int) -> np.ndarray:
    """Index into :data:`CURVES` of every key's curve (one name, or one name or None per key), shape (n,)."""
    order: dict[str | None, int] = {name: q for q, name in enumerate(CURVES)}
    if isinstance(curve, str):
        return np.full(n, order[_name(curve)])
    order[None] = order[DEFAULT_CURVE]
    try:
        listed = [order.get(c, -1) if c is None or isinstance(c, str) else -1 for c in curve]
    except TypeError:
        raise InterpolationError(f"ease curve must be a name or a sequence of names, got {curve!r}") from None
    ids = np.asarray(listed, dtype=np.int64)
    if ids.size != n:
        raise InterpolationError(f"ease curve must be one name or {n} names, got {ids.size}")
    unknown = np.flatnonzero(ids < 0)
    if unknown.size:
        _name(list(curve)[int(unknown[0])])
    return ids


def _name(name) -> str:
    _curve(name)
    return name


def _curve(name: str):
    try:
        return CURVES[name]
    except (KeyError, TypeError):
        raise InterpolationError(f"unknown ease curve {name!r}; valid: {', '.join(CURVES)}") from None


def _flags(v, n: int, what: str) -> np.ndarray:
    a = np.asarray(v)
    if a.shape != (n,) or a.dtype != bool:
        raise InterpolationError(f"ease {what} flags must be a bool array of shape ({n},), got "
                                 f"{a.dtype} array of shape {a.shape}")
    return a
