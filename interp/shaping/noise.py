"""Seeded smooth noise as a piecewise polynomial (secondary action: a head that breathes and glances).

The curve, exactly, so that another tool can reproduce it: knots every 1/frequency s from ``t0``,
t_k = t0 + k/frequency for k = 0 … K with K = max(1, ⌈(t1 − t0)·frequency⌉) (the last knot at or after
``t1``); values ``amplitude · numpy.random.default_rng(seed).uniform(-1.0, 1.0, size=(K + 1, channels))``
(row k for knot k, column j for channel j); through them a Catmull-Rom curve (slope
(v_{k+1} − v_{k−1})/(t_{k+1} − t_{k−1}) at inner knots, zero at the first and last: C1), cut at ``t1``.
The same seed, times and channel count give the same curve; a longer span keeps the earlier values.
"""

from __future__ import annotations

import math

import numpy as np

from .algebra import window
from ..errors import InterpolationError
from ..ppoly import PPoly
from ..tangents import catmull_rom


def smooth_noise(t0: float, t1: float, frequency: float, amplitude: float, seed: int, channels: int = 1) -> PPoly:
    """Noise on ``[t0, t1]`` (s): ``channels`` curves, each within ±``amplitude``·(Catmull-Rom overshoot)
    (see the module's description for the exact definition).

    Args:
        t0, t1: the span (s), t0 < t1.
        frequency: knots per second (> 0).
        amplitude: the values' scale (>= 0).
        seed: the generator's seed (>= 0).
        channels: how many independent curves (columns of the draws).

    Returns:
        a cubic PPoly with ``channels`` channels from t0 to t1.
    """
    if not (t1 > t0 and frequency > 0 and amplitude >= 0 and seed >= 0 and channels >= 1):
        raise InterpolationError("smooth_noise: needs t0 < t1, frequency > 0, amplitude >= 0, seed >= 0")
    count = max(1, math.ceil((t1 - t0) * frequency))
    knots = t0 + np.arange(count + 1) / frequency
    values = amplitude * np.random.default_rng(seed).uniform(-1.0, 1.0, size=(count + 1, channels))
    curve = catmull_rom(knots, values)
    return curve if knots[-1] == t1 else window(curve, t0, t1)
