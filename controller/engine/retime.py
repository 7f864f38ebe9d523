"""Retiming math: which segments of an animation's time line to stretch, and by how much.

The time line is cut at every key time (of any track or rotation channel) into segments. A segment whose
samples (every 2 ms) or whose exact extremum exceed a velocity, acceleration or torque limit needs a
stretch by the factor f that excess would need if the shape were kept — velocity falls as 1/f,
acceleration as 1/f², the dynamic part of the torque (all but gravity) as 1/f² — aiming at :data:`AIM` of
the limit; the time added is rounded up to whole :data:`RESOLUTION`. Segments within the limits keep their
length exactly. Stretching changes the slopes a method picks at neighbouring keys, so a caller repeats
(check, stretch) until the motion passes, at most :data:`MAX_ROUNDS` times.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from servotween.controller.document.motion import Motion

from .feasibility import TorqueModel, Violation, sample_times
from .limits import JointLimits

AIM = 0.97
"""A stretched segment aims at this share of the limit it exceeded (a margin for the slopes re-picked)."""
MAX_ROUNDS = 40
"""Check-and-stretch rounds before giving up."""
RESOLUTION = 1e-3
"""s: time added to a segment is a whole number of these."""
MAX_STRETCH = 100.0
"""Retiming gives up when the animation would become this many times longer."""


def segment_needs(motion: Motion, joints: Sequence[str], scale: np.ndarray, limits: JointLimits,
                  keys: np.ndarray, fixable: Sequence[Violation], speed: float = 1.0,
                  torque: TorqueModel | None = None) -> np.ndarray:
    """Per segment between consecutive ``keys`` (shape (k,), s), the stretch factor its excess needs:
    1 for none, inf where no stretch helps (gravity alone beyond the actuator), shape (k − 1,).

    Args:
        motion: the compiled animation (file units); joints, scale, limits as for
            :func:`~.feasibility.limit_violations`; speed the playback speed.
        fixable: the exact violations found (their segments get at least what their ratio needs).
        torque: the robot's dynamics (:class:`~.feasibility.TorqueModel`); None skips torque.
    """
    index = {n: i for i, n in enumerate(joints)}
    cols = np.array([index[j] for j in motion.joints], dtype=int)
    k = scale[cols]
    t = sample_times(motion.span, avoid=keys)
    need = np.ones(t.size)
    qd = motion.sample(t, 1) * k * speed
    qdd = motion.sample(t, 2) * k * speed * speed
    rv = np.abs(qd) / limits.velocity[cols]
    ra = np.abs(qdd) / limits.acceleration[cols]
    need = np.maximum(need, np.where(rv > 1, rv / AIM, 1.0).max(axis=1, initial=1.0))
    need = np.maximum(need, np.where(ra > 1, np.sqrt(ra / AIM), 1.0).max(axis=1, initial=1.0))
    if torque is not None:
        n = len(joints)
        q = np.tile(torque.hold if torque.hold is not None else np.zeros(n), (t.size, 1))
        v = np.zeros_like(q)
        a = np.zeros_like(q)
        q[:, cols] = motion.sample(t) * k
        v[:, cols] = qd
        a[:, cols] = qdd
        effort = torque.required(q, v, a)[:, cols]
        gravity = torque.required(q, np.zeros_like(q), np.zeros_like(q))[:, cols]
        limit = torque.limit[cols]
        over = np.abs(effort) > limit
        if over.any():
            target = np.where(np.abs(gravity) < AIM * limit, AIM * limit, limit)
            room = target - np.abs(gravity)
            with np.errstate(divide="ignore", invalid="ignore"):
                grow = np.where(room > 0, np.sqrt(np.abs(effort - gravity) / np.where(room > 0, room, 1.0)), np.inf)
            need = np.maximum(need, np.where(over, np.maximum(grow, 1.0), 1.0).max(axis=1))
    seg = np.clip(np.searchsorted(keys, t, side="right") - 1, 0, keys.size - 2)
    out = np.ones(keys.size - 1)
    np.maximum.at(out, seg, need)
    for viol in fixable:                           # the exact extrema, which samples may straddle
        r = abs(viol.value / viol.limit) if viol.limit else math.inf
        f = r / AIM if viol.kind == "velocity" else math.sqrt(r / AIM)
        if viol.phase == "easing in":            # the segment the motion (a section of it) starts in
            hit = [int(np.clip(np.searchsorted(keys, motion.span[0], side="right") - 1, 0, keys.size - 2))]
        elif viol.phase == "easing out":         # the one it ends in
            hit = [int(np.clip(np.searchsorted(keys, motion.span[1], side="left") - 1, 0, keys.size - 2))]
        else:
            i = int(np.clip(np.searchsorted(keys, viol.time, side="right") - 1, 0, keys.size - 2))
            hit = [i] + ([i - 1] if i > 0 and abs(viol.time - keys[i]) <= 1e-9 else [])
        for i in hit:
            out[i] = max(out[i], f, 1.0 + RESOLUTION / max(keys[i + 1] - keys[i], RESOLUTION))
    return out


def stretched(keys: np.ndarray, need: np.ndarray, snap: Callable[[float], float] = float) -> np.ndarray:
    """New key times: each segment with need f > 1 longer by (f − 1) × its length, rounded up to whole
    :data:`RESOLUTION` (at least one); the others exactly as long as before. ``snap`` maps each new time
    to what a file will hold."""
    lengths = np.diff(keys)
    extra = np.where(need > 1.0, np.ceil(lengths * (need - 1.0) / RESOLUTION) * RESOLUTION, 0.0)
    extra = np.where((need > 1.0) & (extra < RESOLUTION), RESOLUTION, extra)
    new = keys[0] + np.concatenate([[0.0], np.cumsum(lengths + extra)])
    return np.array([snap(float(t)) for t in new])
