"""The fewest keys that reproduce a sampled stream within a tolerance, under a given interpolation method.

:func:`fewest_keys` is a Douglas–Peucker-like greedy search verified by the method itself: starting from the
first and last sample, it builds the method's curve through the keys kept so far, evaluates it at every
sample, and keeps the sample where the curve misses by the most (relative to the tolerance), until every
sample is within the tolerance. Because each step builds the real curve, it works for local methods (a new
key changes a few segments) and global ones (a spline, where a key moves the whole curve) alike. A pass over
the kept keys then drops each key whose removal still leaves every sample within the tolerance. The result is
not proven minimal (that search is combinatorial) but every sample is within the tolerance of the curve the
kept keys give, by construction.

A sample whose time is uncertain (a reading that took a while: it was taken somewhere between its time and its
time plus ``late``) is reproduced when the curve passes within the tolerance of it anywhere in that interval:
the curve is not bent through a point whose time may be off, which would put a kink (a burst of acceleration)
where the motion had none.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .methods import build
from .ppoly import PPoly

KEY_UNCERTAINTY = 0.25
"""A sample is a key only if its time uncertainty moves it by at most this share of the tolerance (while
another sample can be taken instead)."""


def fewest_keys(t, y, tolerance, method: str = "pchip", *, late=None, velocity=None, acceleration=None,
                **options) -> np.ndarray:
    """Indices of the samples to keep as keys.

    Args:
        t: sample times (s), shape (m,), strictly increasing.
        y: sample values, shape (m,) or (m, D).
        tolerance: the largest error allowed at any sample, a number > 0 or one per channel, shape (D,).
        method, options: the interpolation method (a name of :data:`~.methods.METHODS`) and its options.
        late: how long after ``t`` each sample may have been taken (s, >= 0), shape (m,); None: all at ``t``.
            Sample i then counts as reproduced when the curve comes within the tolerance of ``y[i]`` somewhere
            in ``[t[i], t[i] + late[i]]`` (at its ends or middle). A key is placed at ``t[i]``, and only on a
            sample whose uncertainty moves it by at most :data:`KEY_UNCERTAINTY` of the tolerance at the
            motion's local speed (the chord of its neighbours) while there is such a sample to take instead.
        velocity, acceleration: bounds (> 0, a number or one per channel) the curve's speed and acceleration
            should keep within its segments (exact extrema): while the curve exceeds one, the sample nearest the
            worst excess is kept too (the samples of a motion within the bounds bring the curve within them),
            and no key is dropped that would make the excess worse. None: no bound.

    Returns:
        increasing indices into ``t``, always including the first and the last sample.

    Raises:
        InterpolationError: the method cannot be built through the keys (e.g. a polynomial past 100 keys).
        ValueError: bad shapes or a tolerance that is not > 0.
    """
    search = _Search.of(t, y, tolerance, method, options, late)
    search.rates = _rates(velocity, acceleration, search.y.shape[1])
    m = search.t.size
    if m <= 2:
        return np.arange(m)
    keep = np.zeros(m, dtype=bool)
    keep[[0, m - 1]] = True
    search.add_misses(keep)
    over = search.add_excess(keep)
    search.drop_unneeded(keep, over)
    return np.flatnonzero(keep)


@dataclass
class _Search:
    """The samples, their tolerance and the method whose curves :func:`fewest_keys` tries.

    Attributes:
        t, y: sample times (m,) and values (m, D); ``tol`` the tolerance per channel (D,).
        spread: where else each sample may have been taken (the middles and ends of its intervals, (2m,)), or
            None when every sample was taken at its time.
        keyable: (m,) which samples may be keys (see :func:`_keyable`).
        rates: (derivative order, bound per channel) pairs the curve should keep within.
    """

    t: np.ndarray
    y: np.ndarray
    tol: np.ndarray
    method: str
    options: dict
    spread: np.ndarray | None
    keyable: np.ndarray
    rates: list[tuple[int, np.ndarray]] = field(default_factory=list)

    @classmethod
    def of(cls, t, y, tolerance, method: str, options: dict, late) -> "_Search":
        """The search over validated samples (see :func:`fewest_keys` for the arguments and errors)."""
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if t.ndim != 1 or y.shape[0] != t.size:
            raise ValueError(f"t has shape {t.shape}, y {y.shape}: expected (m,) and (m, D)")
        if t.size > 1 and not np.all(np.diff(t) > 0):
            raise ValueError("sample times must be strictly increasing")
        tol = np.broadcast_to(np.asarray(tolerance, dtype=float), (y.shape[1],))
        if not np.all(tol > 0):
            raise ValueError(f"tolerance must be > 0, got {tolerance!r}")
        spread = None
        if late is not None:
            late = np.asarray(late, dtype=float)
            if late.shape != t.shape or not np.all(late >= 0) or not np.all(np.isfinite(late)):
                raise ValueError(f"late must be finite and >= 0 with shape {t.shape}, got shape {late.shape}")
            if np.any(late > 0):
                spread = np.concatenate([t + 0.5 * late, t + late])
        return cls(t, y, tol, method, options, spread, _keyable(t, y, tol, late))

    def curve(self, mask: np.ndarray) -> PPoly:
        idx = np.flatnonzero(mask)
        return _curve(self.method, self.t[idx], self.y[idx], self.options)

    def worst(self, mask: np.ndarray) -> tuple[int, float]:
        """The sample the curve through the ``mask`` keys misses most, and by how many tolerances."""
        curve = self.curve(mask)
        at = curve(self.t)
        if self.spread is None:
            miss = np.abs(at - self.y)
        else:                                    # the nearest the curve comes while the sample was taken
            m = self.t.size
            more = curve(self.spread)
            low = np.minimum(at, np.minimum(more[:m], more[m:]))
            high = np.maximum(at, np.maximum(more[:m], more[m:]))
            miss = np.maximum(np.maximum(low - self.y, self.y - high), 0.0)
        err = (miss / self.tol).max(axis=1)
        k = int(np.argmax(err))
        return k, float(err[k])

    def excess(self, mask: np.ndarray) -> tuple[float, float]:
        """The curve's largest |derivative| / bound (<= 1: within the bounds) and a time it is reached."""
        curve = self.curve(mask)
        most, where = 0.0, float(self.t[0])
        for nu, bound in self.rates:
            e = curve.derivative(nu).extrema()
            for value, at in ((e.min, e.t_min), (e.max, e.t_max)):
                r = np.abs(value) / bound
                c = int(np.argmax(r))
                if r[c] > most:
                    most, where = float(r[c]), float(at[c])
        return most, where

    def add_misses(self, keep: np.ndarray) -> None:
        """Key the worst-missed sample (or the nearest keyable one) until every sample is within tolerance."""
        while True:
            k, e = self.worst(keep)
            if e <= 1.0:
                return
            if not self.keyable[k]:      # its time is too uncertain to key on: the nearest that is not, if any
                near = _nearest_free(keep, self.keyable, self.t, self.t[k], wide=False)
                k = k if near is None else near
            if keep[k]:
                return
            keep[k] = True

    def add_excess(self, keep: np.ndarray) -> float:
        """Key the sample nearest the worst excess over the rate bounds until there is none (or no sample is
        left to key); returns the excess left (0 without bounds)."""
        over = 0.0
        while self.rates:
            over, at = self.excess(keep)
            if over <= 1.0:
                break
            near = _nearest_free(keep, self.keyable, self.t, at)
            near = _nearest_free(keep, ~keep, self.t, at) if near is None else near
            if near is None:
                break
            keep[near] = True
        return over

    def drop_unneeded(self, keep: np.ndarray, over: float) -> None:
        """Drop what the later keys made unnecessary (earliest kept first, so long holds stay single keys),
        never past the tolerance nor making the excess ``over`` worse."""
        for k in np.flatnonzero(keep)[1:-1]:
            keep[k] = False
            if self.worst(keep)[1] > 1.0 or (self.rates and self.excess(keep)[0] > max(1.0, over)):
                keep[k] = True


def _rates(velocity, acceleration, channels: int) -> list[tuple[int, np.ndarray]]:
    """The (derivative order, bound per channel) pairs of the velocity and acceleration bounds given."""
    rates = []
    for nu, bound in ((1, velocity), (2, acceleration)):
        if bound is not None:
            b = np.broadcast_to(np.asarray(bound, dtype=float), (channels,))
            if not np.all(b > 0):
                raise ValueError(f"{'velocity' if nu == 1 else 'acceleration'} bound must be > 0, got {bound!r}")
            rates.append((nu, b))
    return rates


def _keyable(t: np.ndarray, y: np.ndarray, tol: np.ndarray, late: np.ndarray | None) -> np.ndarray:
    """Which samples may be keys: those whose time uncertainty ``late`` moves them by at most
    :data:`KEY_UNCERTAINTY` of the tolerance at the local speed (the chord through the neighbours)."""
    if late is None or t.size < 3:
        return np.ones(t.size, dtype=bool)
    speed = np.empty_like(y)
    speed[1:-1] = (y[2:] - y[:-2]) / (t[2:] - t[:-2])[:, None]
    speed[0], speed[-1] = (y[1] - y[0]) / (t[1] - t[0]), (y[-1] - y[-2]) / (t[-1] - t[-2])
    moved = (np.abs(speed) * late[:, None] / tol).max(axis=1)
    ok = moved <= KEY_UNCERTAINTY
    ok[[0, -1]] = True
    return ok


def _nearest_free(keep: np.ndarray, candidates: np.ndarray, t: np.ndarray, at: float,
                  wide: bool = True) -> int | None:
    """The ``candidates`` sample that is not a key nearest to time ``at``, within the segment between the keys
    around ``at`` (or, ``wide``, when that segment has none, the segments next to it); else None."""
    idx = np.flatnonzero(keep)
    j = int(np.clip(np.searchsorted(t[idx], at, side="right") - 1, 0, idx.size - 2))
    for segments in ((j,), (j - 1, j + 1)) if wide else ((j,),):
        free = [k for s in segments if 0 <= s < idx.size - 1 for k in range(idx[s] + 1, idx[s + 1])
                if candidates[k]]
        if free:
            return min(free, key=lambda k: abs(t[k] - at))
    return None


def _curve(method: str, x: np.ndarray, y: np.ndarray, options: dict) -> PPoly:
    if method == "cubic_spline" and x.size < 3 and options.get("boundary", "natural") == "not-a-knot":
        return build("linear", x, y)    # not-a-knot needs three keys; through two it is the chord
    return build(method, x, y, **options)
