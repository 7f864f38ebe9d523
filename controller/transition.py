"""Planned transitions between two joint states: the blend-in and the loop joins of playback.

A transition is one quintic Hermite segment (all joints together) from (p0, v0, a0) to (p1, v1, a1),
as short as possible while its exact velocity and acceleration extrema stay within a fraction of the
limits.
"""

from __future__ import annotations

import numpy as np

from servotween.interp import PPoly, quintic_hermite

MIN_DURATION = 0.05   # s: the shortest transition planned
MAX_DURATION = 60.0   # s: the search gives up beyond this and takes the least violating duration tried
STATE_TOL = 1e-9      # SI: states closer than this (in every component) need no transition


def same_state(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...], tol: float = STATE_TOL) -> bool:
    """Whether two (position, velocity, acceleration) states agree within ``tol`` everywhere."""
    return all(np.all(np.abs(x - y) <= tol) for x, y in zip(a, b))


def plan_transition(start: tuple[np.ndarray, np.ndarray, np.ndarray],
                    end: tuple[np.ndarray, np.ndarray, np.ndarray],
                    velocity: np.ndarray, acceleration: np.ndarray,
                    fraction: float = 0.9) -> PPoly | None:
    """The shortest quintic transition within ``fraction`` of the limits, or None if already there.

    Args:
        start, end: (position, velocity, acceleration), each shape (n,), SI.
        velocity, acceleration: limits, shape (n,), SI per s and per s².
        fraction: share of the limits the transition may use.

    Returns:
        a degree-5 PPoly over [0, T] with n channels, T >= MIN_DURATION; None when ``start`` and ``end``
        are the same state. A joint whose end states themselves exceed the bound is held to its
        end states' magnitude instead (the transition is then no worse than the motion it joins). The
        duration is found by doubling from MIN_DURATION, then bisection to 0.1 % (the extrema are exact,
        from the derivative's roots).
    """
    if same_state(start, end):
        return None
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in start)
    p1, v1, a1 = (np.asarray(x, dtype=float) for x in end)
    vb = np.maximum(fraction * np.asarray(velocity, dtype=float), np.maximum(np.abs(v0), np.abs(v1)))
    ab = np.maximum(fraction * np.asarray(acceleration, dtype=float), np.maximum(np.abs(a0), np.abs(a1)))
    y, v, a = np.stack([p0, p1]), np.stack([v0, v1]), np.stack([a0, a1])

    def curve(T: float) -> PPoly:
        return quintic_hermite([0.0, T], y, v, a)

    def ratio(T: float) -> float:
        c = curve(T)
        ve = c.derivative(1).extrema()
        ae = c.derivative(2).extrema()
        rv = np.maximum(np.abs(ve.min), np.abs(ve.max)) / vb
        ra = np.maximum(np.abs(ae.min), np.abs(ae.max)) / ab
        return float(max(rv.max(), ra.max()))

    T = MIN_DURATION
    r = ratio(T)
    if r <= 1.0:
        return curve(T)
    best = (r, T)
    while r > 1.0 and T < MAX_DURATION:
        T *= 2.0
        r = ratio(T)
        best = min(best, (r, T))
    if r > 1.0:
        return curve(best[1])
    lo, hi = T / 2.0, T
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        if ratio(mid) <= 1.0:
            hi = mid
        else:
            lo = mid
    return curve(hi)
