"""A glTF channel's curve, evaluated as the glTF 2.0 specification defines it (Appendix C), and the keys of an
animation track that reproduce it.

Between keys t_k and t_{k+1}, Δ = t_{k+1} − t_k, s = (t − t_k)/Δ:

- ``STEP``: v_k;
- ``LINEAR``: (1 − s)·v_k + s·v_{k+1}; for a rotation, slerp(v_k, v_{k+1}, s) along the shortest path;
- ``CUBICSPLINE`` (per key: in-tangent a_k, value v_k, out-tangent b_k, per second):
  p(s) = (2s³ − 3s² + 1)·v_k + Δ(s³ − 2s² + s)·b_k + (−2s³ + 3s²)·v_{k+1} + Δ(s³ − s²)·a_{k+1},
  a rotation's normalised afterwards.

So a CUBICSPLINE component is exactly the cubic Hermite segment that leaves v_k with slope b_k and arrives at
v_{k+1} with slope a_{k+1}: a ``hermite`` track with broken tangents [a_k, b_k]. An angle taken from a
rotation (the hinge angle about an axis, or Euler angles) is not a cubic of the time, however: for those,
:func:`fit_hermite` keeps every glTF key (its value, and the curve's own arriving and leaving slopes there)
and adds a key where the Hermite segment between two keys strays more than a tolerance from the curve.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .container import Channel

SAMPLES = 64
"""Points inside each segment where a fitted segment's distance from the curve is measured."""
MIN_SPAN = 1e-4
"""A segment shorter than this (s) is not split further (its distance is then reported as it is)."""


def hermite_basis(s: np.ndarray, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The weights of v_k, b_k, v_{k+1}, a_{k+1} in Appendix C's cubic, at ``s``."""
    s2, s3 = s * s, s * s * s
    return 2 * s3 - 3 * s2 + 1, delta * (s3 - 2 * s2 + s), -2 * s3 + 3 * s2, delta * (s3 - s2)


def sample(channel: Channel, k: int, t: np.ndarray) -> np.ndarray:
    """The channel's value by segment k's own formula, at times ``t`` (m,) in the segment: (m, c). A
    CUBICSPLINE rotation comes back before its normalisation (its angles are the same either way)."""
    t0, t1 = channel.times[k], channel.times[k + 1]
    delta = t1 - t0
    s = ((t - t0) / delta)[:, None]
    v0, v1 = channel.values[k], channel.values[k + 1]
    if channel.interpolation == "STEP":
        return np.broadcast_to(v0, (t.size, v0.size)).copy()
    if channel.interpolation == "LINEAR":
        if channel.path == "rotation":
            return slerp(v0, v1, s[:, 0])
        return (1 - s) * v0 + s * v1
    assert channel.in_tangents is not None and channel.out_tangents is not None
    h00, h10, h01, h11 = hermite_basis(s, delta)
    return h00 * v0 + h10 * channel.out_tangents[k] + h01 * v1 + h11 * channel.in_tangents[k + 1]


def cubic_rate(channel: Channel, k: int, t: np.ndarray) -> np.ndarray:
    """d/dt of a CUBICSPLINE channel's segment k (before normalisation), at times ``t`` (m,): (m, c)."""
    assert channel.in_tangents is not None and channel.out_tangents is not None
    t0, t1 = channel.times[k], channel.times[k + 1]
    delta = t1 - t0
    s = ((t - t0) / delta)[:, None]
    s2 = s * s
    d00, d10, d01, d11 = (6 * s2 - 6 * s) / delta, 3 * s2 - 4 * s + 1, (6 * s - 6 * s2) / delta, 3 * s2 - 2 * s
    return (d00 * channel.values[k] + d10 * channel.out_tangents[k] + d01 * channel.values[k + 1]
            + d11 * channel.in_tangents[k + 1])


def slerp(a: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Appendix C's slerp of unit quaternions a, b (4,) at s (m,): the shortest path (b negated when
    a·b < 0); normalised lerp where the two are within 10⁻⁹ rad."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    d = float(np.dot(a, b))
    if d < 0:
        b, d = -b, -d
    angle = np.arccos(min(d, 1.0))
    if angle < 1e-9:
        p = (1 - s)[:, None] * a + s[:, None] * b
        return p / np.linalg.norm(p, axis=1, keepdims=True)
    return (np.sin((1 - s) * angle)[:, None] * a + np.sin(s * angle)[:, None] * b) / np.sin(angle)


@dataclass
class Keys:
    """A track's keys: times (m,), values (m, d), and where the track is Hermite the slopes arriving at and
    leaving each key (m, d); ``inserted`` marks keys added by :func:`fit_hermite`; ``distance`` is the
    largest distance measured between the curve and the track (in the values' units, 0 where exact)."""

    times: np.ndarray
    values: np.ndarray
    arriving: np.ndarray | None = None
    leaving: np.ndarray | None = None
    inserted: np.ndarray | None = None
    distance: float = 0.0


Curve = Callable[[int, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""(k, t) -> a curve by segment k's own formula at times t (m,) in it: values and slopes, each (m, d)."""


def fit_hermite(times: np.ndarray, curve: Curve, tolerance: float) -> Keys:
    """Hermite keys for a curve given segment by segment.

    Args:
        times: the glTF keys (n,), s, n >= 2.
        curve: the curve, continuous within each segment.
        tolerance: the largest distance allowed between the curve and the track, per component.

    Every glTF key is kept, with the curve's value and its slopes arriving (segment k − 1's) and leaving
    (segment k's); a Hermite segment farther than ``tolerance`` from the curve at any of :data:`SAMPLES` points
    is split at its middle, the new key taking the curve's value and slope there, until none is (or it is
    shorter than :data:`MIN_SPAN`).
    """
    keys: list[list] = []          # [t, value, arriving slope, leaving slope, inserted]
    worst = 0.0
    for k in range(times.size - 1):
        t0, t1 = float(times[k]), float(times[k + 1])
        f = lambda t, k=k: curve(k, np.asarray(t, dtype=float))    # noqa: E731
        (y0, y1), (m0, m1) = f(np.array([t0, t1]))
        if k == 0:
            keys.append([t0, y0, m0, m0, False])
        keys[-1][3] = m0                                            # segment k leaves key k so
        pieces, distance = _split(f, (t0, y0, m0), (t1, y1, m1), tolerance)
        worst = max(worst, distance)
        keys += [[t, y, m, m, True] for t, y, m in pieces]
        keys.append([t1, y1, m1, m1, False])                        # and arrives at key k + 1 so
    t, y, arriving, leaving, inserted = (np.array(column) for column in zip(*keys))
    return Keys(t.astype(float), y, arriving, leaving, inserted.astype(bool), worst)


def _split(f, a, b, tolerance: float) -> tuple[list, float]:
    """Keys inside (a, b) so that every Hermite piece is within ``tolerance`` of f; and the largest distance."""
    ta, tb = a[0], b[0]
    t = np.linspace(ta, tb, SAMPLES + 2)[1:-1]
    distance = float(np.max(np.abs(f(t)[0] - hermite_piece(t, a, b))))
    if distance <= tolerance or tb - ta < 2 * MIN_SPAN:
        return [], distance
    tm = 0.5 * (ta + tb)
    y, m = f(np.array([tm]))
    mid = (tm, y[0], m[0])
    left, d_left = _split(f, a, mid, tolerance)
    right, d_right = _split(f, mid, b, tolerance)
    return left + [mid] + right, max(d_left, d_right)


def hermite_piece(t: np.ndarray, a, b) -> np.ndarray:
    """The cubic from (t_a, y_a, slope m_a) to (t_b, y_b, m_b) at times t (m,): (m, d)."""
    (ta, ya, ma), (tb, yb, mb) = a, b
    h00, h10, h01, h11 = hermite_basis(((t - ta) / (tb - ta))[:, None], tb - ta)
    return h00 * ya + h10 * ma + h01 * yb + h11 * mb
