"""Slope rules for the cubic Hermite families: choose m_i per key, then call :func:`cubic_hermite`.

Slopes are in value per second. Every rule works per channel on keys of shape (n, D) and with unevenly
spaced keys. A one-key track is a constant (:func:`constant`); two keys are the shortest cubic track.

Catmull-Rom here is the finite-difference form m_i = (p_{i+1} − p_{i−1})/(t_{i+1} − t_{i−1}). The lecture's
m_i = ½·(p_{i+1} − p_{i−1})/(t_{i+1} − t_{i−1}) is wrong: the ½ belongs to the per-index form
½·(p_{i+1} − p_{i−1}) (slope per key index), and mixing it with the division by time halves the slope.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_times, as_values, real_array
from .basic import constant
from .errors import InterpolationError
from .hermite import cubic_hermite
from .ppoly import PPoly


def catmull_rom_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Catmull-Rom slopes, zero at the first and last key.

    Args:
        x: validated times, shape (n,); y: validated values, shape (n, D).

    Returns:
        shape (n, D).
    """
    m = np.zeros_like(y)
    m[1:-1] = (y[2:] - y[:-2]) / (x[2:] - x[:-2])[:, None]
    return m


def kochanek_bartels_slopes(x: np.ndarray, y: np.ndarray, tension=0.0, continuity=0.0,
                            bias=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Kochanek–Bartels (TCB) incoming and outgoing slopes, uneven-spacing form, zero at the end keys.

    With Δ⁻ = p_i − p_{i−1}, Δ⁺ = p_{i+1} − p_i and H = h_{i−1} + h_i (Kochanek & Bartels 1984, with
    their adjustment for uneven key spacing, in value per second):
    m⁺_i = ((1−T)(1+B)(1+C)·Δ⁻ + (1−T)(1−B)(1−C)·Δ⁺)/H  (leaves key i),
    m⁻_i = ((1−T)(1+B)(1−C)·Δ⁻ + (1−T)(1−B)(1+C)·Δ⁺)/H  (arrives at key i).
    Continuity −1 turns each slope along its own segment's chord (the paper's "boxy" corners): keys 0, 2,
    0, 3 at t = 0, 1, 2, 3 give the straight line from key 1 to key 2. +1 gives outward corners.

    Args:
        x: validated times, shape (n,); y: validated values, shape (n, D).
        tension, continuity, bias: scalars, or shape (n,) for per-key values (the end keys' are unused).

    Returns:
        (m_in, m_out), each shape (n, D).
    """
    n = x.size
    T, C, B = (_key_param(v, n, name)[1:-1, None] for v, name in
               ((tension, "tension"), (continuity, "continuity"), (bias, "bias")))
    dm = y[1:-1] - y[:-2]
    dp = y[2:] - y[1:-1]
    H = (x[2:] - x[:-2])[:, None]
    m_in = np.zeros_like(y)
    m_out = np.zeros_like(y)
    m_out[1:-1] = (1 - T) * ((1 + B) * (1 + C) * dm + (1 - B) * (1 - C) * dp) / H
    m_in[1:-1] = (1 - T) * ((1 + B) * (1 - C) * dm + (1 - B) * (1 + C) * dp) / H
    return m_in, m_out


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Fritsch–Butland monotone slopes with the one-sided end rule, exactly as scipy's PchipInterpolator.

    Interior: m_k = 0 where the neighbouring secants differ in sign or either is 0, else the weighted
    harmonic mean (w1 + w2)/m_k = w1/δ_{k−1} + w2/δ_k, w1 = 2h_k + h_{k−1}, w2 = h_k + 2h_{k−1}.
    Ends: d = ((2h0 + h1)δ0 − h0·δ1)/(h0 + h1), 0 if sign(d) ≠ sign(δ0), 3δ0 if sign(δ0) ≠ sign(δ1) and
    |d| > 3|δ0|. Two keys: both slopes are the secant (a straight line).

    Args:
        x: validated times, shape (n,), n >= 2; y: validated values, shape (n, D).

    Returns:
        shape (n, D).
    """
    h = np.diff(x)[:, None]
    d = np.diff(y, axis=0) / h
    m = np.empty_like(y)
    if x.size == 2:
        m[:] = d[0]
        return m
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    flat = (np.sign(d[1:]) != np.sign(d[:-1])) | (d[1:] == 0) | (d[:-1] == 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        hm = (w1 + w2) / (w1 / d[:-1] + w2 / d[1:])
    m[1:-1] = np.where(flat, 0.0, hm)
    m[0] = _pchip_end(h[0], h[1], d[0], d[1])
    m[-1] = _pchip_end(h[-1], h[-2], d[-1], d[-2])
    return m


def _pchip_end(h0, h1, d0, d1) -> np.ndarray:
    e = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
    wrong_sign = np.sign(e) != np.sign(d0)
    too_big = (np.sign(d0) != np.sign(d1)) & (np.abs(e) > 3 * np.abs(d0))
    return np.where(wrong_sign, 0.0, np.where(too_big, 3 * d0, e))


def _key_param(v, n: int, name: str) -> np.ndarray:
    try:
        if isinstance(v, (bool, np.bool_, str, bytes)):
            raise TypeError
        a = real_array(v, name)
    except TypeError:
        raise InterpolationError(f"{name} must be a number or an array of numbers, got {v!r}") from None
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InterpolationError(f"{name} must be a number or have shape ({n},), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InterpolationError(f"{name} must be finite, got {v!r}")
    return a


def _keys(x, y):
    x = as_times(x, 1)
    return x, as_values(y, x.size)


# ------------------------------------------------------------------------------------ constructors
def catmull_rom(x, y) -> PPoly:
    """Catmull-Rom track (C1): interior slopes (p_{i+1} − p_{i−1})/(t_{i+1} − t_{i−1}), zero at the ends.

    Args:
        x: key times (s), shape (n,), n >= 1; y: key values, shape (n,) or (n, D).

    Returns:
        a degree-3 PPoly with n − 1 segments (a constant for one key).
    """
    x, y = _keys(x, y)
    if x.size == 1:
        return constant(x[0], y[0])
    return cubic_hermite(x, y, catmull_rom_slopes(x, y))


def cardinal(x, y, tension=0.0) -> PPoly:
    """Cardinal track (C1): Catmull-Rom slopes × (1 − tension); tension 0 is Catmull-Rom, 1 is flat.

    Args:
        x: key times (s), shape (n,), n >= 1; y: key values, shape (n,) or (n, D).
        tension: a number, or shape (n,) per key.
    """
    x, y = _keys(x, y)
    if x.size == 1:
        return constant(x[0], y[0])
    c = _key_param(tension, x.size, "tension")
    return cubic_hermite(x, y, catmull_rom_slopes(x, y) * (1 - c)[:, None])


def kochanek_bartels(x, y, tension=0.0, continuity=0.0, bias=0.0) -> PPoly:
    """Kochanek–Bartels (TCB) track; C1 where continuity is 0, a deliberate corner elsewhere.

    Args:
        x: key times (s), shape (n,), n >= 1; y: key values, shape (n,) or (n, D).
        tension, continuity, bias: numbers, or shape (n,) per key. All 0 equals :func:`catmull_rom`.
    """
    x, y = _keys(x, y)
    if x.size == 1:
        return constant(x[0], y[0])
    m_in, m_out = kochanek_bartels_slopes(x, y, tension, continuity, bias)
    return cubic_hermite(x, y, m_out, m_in)


def pchip(x, y, rest=(False, False)) -> PPoly:
    """Monotone cubic (PCHIP) track, the same values as scipy's PchipInterpolator; C1.

    Each segment stays within the range of its two keys, so the track never leaves the key range.

    Args:
        x: key times (s), shape (n,), n >= 1; y: key values, shape (n,) or (n, D).
        rest: (start, end): slope 0 at the first / last key instead of the one-sided end rule (the end
            segment stays monotone: a zero slope is within the monotone region).
    """
    x, y = _keys(x, y)
    if x.size == 1:
        return constant(x[0], y[0])
    return cubic_hermite(x, y, at_rest(pchip_slopes(x, y), rest))


def hermite_track(x, y, slopes=None, rest=(False, False), slopes_in=None) -> PPoly:
    """Cubic Hermite track with explicit slopes per key; a NaN (or missing) slope takes the Catmull-Rom one.

    Args:
        x: key times (s), shape (n,), n >= 1; y: key values, shape (n,) or (n, D).
        slopes: value per second, shape like ``y`` (or (n,) broadcast over channels), NaN where the key
            has no tangent; None means every key takes its Catmull-Rom slope. The segment leaving key i
            starts with ``slopes[i]``.
        rest: (start, end): slope 0 at the first / last key, whatever ``slopes`` says there.
        slopes_in: broken tangents: the slope arriving at each key (same shapes), NaN where it equals the
            key's slope (``slopes``, or its Catmull-Rom slope); the segment arriving at key i ends with it. A
            key whose arriving and leaving slopes differ is a corner (C0), as Blender's free handles and
            glTF's CUBICSPLINE in/out tangents make.
    """
    x, y = _keys(x, y)
    if x.size == 1:
        return constant(x[0], y[0])
    m = catmull_rom_slopes(x, y)
    if slopes is not None:
        given = _explicit(slopes, x.size, y.shape)
        m = np.where(np.isnan(given), m, given)
    m_in = m.copy()
    if slopes_in is not None:
        given = _explicit(slopes_in, x.size, y.shape)
        m_in = np.where(np.isnan(given), m_in, given)
    return cubic_hermite(x, y, at_rest(m, rest), at_rest(m_in, rest))


def _explicit(slopes, n: int, shape: tuple[int, ...]) -> np.ndarray:
    """Explicit slopes as shape (n, D): finite numbers or NaN."""
    s = real_array(slopes, "slopes")
    if s.ndim == 1 and s.shape == (n,):
        s = np.broadcast_to(s[:, None], shape)
    if s.shape != shape:
        raise InterpolationError(f"slopes must have shape {shape} (or ({n},)), got {s.shape}")
    if np.any(np.isinf(s)):
        raise InterpolationError("slopes must be finite numbers or NaN (NaN: take the Catmull-Rom slope)")
    return s


def at_rest(m: np.ndarray, rest) -> np.ndarray:
    """Slopes ``m`` (n, D) with the first and/or last key's set to 0 as ``rest`` = (start, end) says (the
    array itself, changed in place)."""
    start, end = rest
    if start:
        m[0] = 0.0
    if end:
        m[-1] = 0.0
    return m
