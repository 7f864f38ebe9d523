"""An animation's key times as one time line, and the same animation on another time line.

Every key of every track and rotation channel sits at one of the animation's key times (the union of all
of them); mapping those times onto new, still strictly increasing ones gives the same poses, methods and
eases played on a different schedule (what retiming does).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Mapping

import numpy as np

from servotween.interp.distinct import distinct

from .animation import Animation


def key_times(anim: Animation) -> np.ndarray:
    """Every distinct key time of the keyframes and rotation channels, sorted, shape (k,), s."""
    times = [k.t for k in anim.keyframes] + [k.t for r in anim.rotations for k in r.keys]
    return distinct(np.asarray(times, dtype=float))


def with_key_times(anim: Animation, times: Mapping[float, float]) -> Animation:
    """``anim`` with each key time ``t`` replaced by ``times[t]`` (times not in the mapping stay).

    The mapping must keep the key times strictly increasing (ValueError otherwise).
    """
    old = key_times(anim)
    new = np.array([times.get(float(t), float(t)) for t in old])
    if np.any(np.diff(new) <= 0):
        raise ValueError("new key times must strictly increase")
    frames = tuple(replace(k, t=times.get(k.t, k.t)) for k in anim.keyframes)
    rotations = tuple(replace(r, keys=tuple(replace(k, t=times.get(k.t, k.t)) for k in r.keys))
                      for r in anim.rotations)
    return replace(anim, keyframes=frames, rotations=rotations)
