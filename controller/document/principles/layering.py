"""Modifiers and layers: the last two steps of the principles, on the keyed animation's compiled motion.

Each joint track is one channel (x before a step, y after); every step's result is exact piecewise polynomial
coefficients (:mod:`servotween.interp.shaping.algebra`, :mod:`servotween.interp.shaping.response`,
:mod:`servotween.interp.shaping.noise`), so the motion played keeps exact extrema. Rotation channels pass through
unchanged. In the file's order:

- ``exaggerate``: y = r + factor·(x − r).
- ``overlap: d``: the k-th listed joint's curve moved k·d later (it holds its first value meanwhile); the
  animation ends (n − 1)·d later.
- ``follow_through``: the response of y'' + 2ζω y' + ω² y = ω² x from rest at x's first value, within
  10⁻⁵ of x's range of the exact solution, continued until it stays within 0.1 % of x's range of x's last
  value; the animation ends then if that is later.
- a ``clip`` layer: y = x + weight(t)·(c(t') − c(t₀)), t' = t − start + t₀ (t₀ the clip's first key time), with
  ``loop`` t' = t₀ + ((t − start) mod the clip's duration) until the animation's end; without ``loop`` the clip
  plays once and the animation lasts at least until it ends. weight(t) is ``weight`` times the fade ramps
  (min_jerk from 0 over ``fade.in`` s after ``start``, back to 0 over ``fade.out`` s before the layer's end).
  A joint only the clip animates gets x = c(t₀). What lies before the animation's first key time is cut.
- a ``noise`` layer: y = x + n(t), n the seeded curve of :func:`servotween.interp.shaping.noise.smooth_noise` over the
  animation's span (one column of draws per listed joint, in the list's order), times the fade ramps.

:func:`apply_principles` also keeps the motion after each step (:class:`Stage`), so ``check`` can say which
step a limit is first exceeded after and ``preview`` can draw the curve as keyed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from servotween.controller.errors import UserError
from servotween.interp import InterpolationError, PPoly, stack
from servotween.interp.shaping.algebra import added, affine, delayed, product, repeated, window
from servotween.interp.hermite import quintic_pieces
from servotween.interp.shaping.noise import smooth_noise
from servotween.interp.shaping.response import second_order_response

from ..animation import Animation
from ..motion import Motion
from .fields import (SMOOTH_FREQUENCY, ClipLayer, Exaggerate, Fade, FollowThrough, Layer, Modifier,
                         NoiseLayer, Overlap)

LONGEST_SETTLE = 600.0
"""A follow-through that would take longer than this (s) to settle after its track ends is an error."""
FOLLOW_TOLERANCE = 1e-5
"""The stored follow-through curve is within this share of the track's range of the exact solution."""
SETTLE = 1e-3
"""Follow-through goes on until the joint stays within this share of the track's range of its last value."""


@dataclass(frozen=True)
class Stage:
    """The motion after one step of the principles.

    Attributes:
        label: ``as keyed`` for the motion before any modifier or layer, else the step (``exaggerate × 1.5``,
            ``overlap 0.08 s``, ``follow_through 3 Hz, damping 0.3``, ``noise layer``, ``clip layer FILE``).
        line: where the step is written (None for ``as keyed``).
        motion: the motion after it.
    """

    label: str
    line: int | None
    motion: Motion


KEYED = "as keyed"


def apply_principles(keyed: Animation, motion: Motion, compile: Callable[[Animation], Motion]) -> Motion:
    """The motion played: ``motion`` (the keyed animation's, compiled) after ``keyed``'s modifiers and layers;
    ``motion`` itself when it has none. The result's ``stages`` holds the motion as keyed and after each step
    (empty when there are none).

    Args:
        keyed: the keyed animation (:func:`~.keyed.keyed_animation`).
        motion: its compiled motion (file units, ``keyed.joints`` order).
        compile: how a clip layer's animation is compiled (:func:`~.compile.compile_animation`, which calls this).
    """
    if not keyed.modifiers and not keyed.layers:
        return motion
    state = _Channels(keyed, motion, compile)
    stages = [Stage(KEYED, None, motion)]
    for step in (*keyed.modifiers, *keyed.layers):
        try:
            _STEPS[type(step)](state, step)
        except InterpolationError as e:
            raise UserError(f"{step.label}: {e}", str(keyed.source), step.line) from None
        stages.append(Stage(step.label, step.line, state.motion()))
    played = stages[-1].motion
    played.warnings = list(motion.warnings) + state.notes
    played.stages = tuple(stages)
    return played


class _Channels:
    """The joint tracks being changed: one one-channel curve per joint, and where the animation ends."""

    def __init__(self, keyed: Animation, motion: Motion, compile: Callable[[Animation], Motion]):
        self.keyed, self.base, self.compile = keyed, motion, compile
        tracks = motion.tracks
        self.curves: dict[str, PPoly] = {}
        if tracks is not None:
            for c, col in enumerate(motion.track_columns):
                self.curves[motion.joints[col]] = tracks.select([c])
        self.joints = list(motion.joints)
        self.start, self.end = motion.span
        self.notes: list[str] = []

    def motion(self) -> Motion:
        names = [j for j in self.joints if j in self.curves]
        tracks = stack([self.curves[j] for j in names]) if names else None
        out = Motion(self.joints, self.base.units, tracks, [self.joints.index(j) for j in names],
                     self.base.rotations, [*self.base.key_times.tolist(), self.end], name=self.base.name)
        out.warnings = list(self.base.warnings)
        return out

    def note(self, line: int | None, text: str) -> None:
        self.notes.append(f"{self.keyed.file}:{line}: {text}")


def _exaggerate(state: _Channels, m: Exaggerate) -> None:
    tracks = {tr.joint: tr for tr in state.keyed.tracks()}
    for j in m.joints:
        about = m.about
        if isinstance(about, str):
            values = tracks[j].values
            r = values[0] if about == "first" else float(np.mean(values))
        else:
            r = about[j]
        state.curves[j] = affine(state.curves[j], m.factor, r * (1.0 - m.factor))


def _overlap(state: _Channels, m: Overlap) -> None:
    for k, j in enumerate(m.joints):
        if k:
            state.curves[j] = delayed(state.curves[j], k * m.delay)
    state.end += (len(m.joints) - 1) * m.delay


def _follow_through(state: _Channels, m: FollowThrough) -> None:
    if m.frequency > SMOOTH_FREQUENCY:
        state.note(m.line, f"follow_through at {m.frequency:g} Hz: a servo at a 100 Hz control rate gets fewer "
                           "than ten setpoints per period; it may not follow")
    for j in m.joints:
        x = state.curves[j]
        e = x.extrema()
        size = float(e.max[0] - e.min[0])
        if size == 0:
            continue                                         # a joint that holds still has nothing to follow
        try:
            y = second_order_response(x, m.frequency, m.damping, tolerance=FOLLOW_TOLERANCE * size,
                                      settle=SETTLE * size, longest=LONGEST_SETTLE)
        except InterpolationError as e:
            raise InterpolationError(f"joint {j!r}: {e} within 0.1 % of its range (raise the damping)") from None
        state.curves[j] = y
        state.end = max(state.end, y.span[1])


def _clip(state: _Channels, layer: ClipLayer) -> None:
    clip = state.compile(layer.clip)
    state.notes += clip.warnings
    c0, c1 = clip.span
    start = state.start if layer.start is None else layer.start
    end = state.end if layer.loop else start + (c1 - c0)
    if not end > start:
        state.note(layer.line, f"{layer.label} starts at t = {start:g} s, after the animation's end "
                               f"({state.end:g} s): it adds nothing")
        return
    assert clip.tracks is not None
    first = clip.sample(c0)
    ramp = _ramp(start, end, layer.fade)
    for j in layer.joints:
        column = clip.joints.index(j)
        offset = affine(clip.tracks.select([list(clip.track_columns).index(column)]), 1.0, -first[column])
        placed = delayed(offset, start - c0)
        if layer.loop:
            placed = repeated(placed, c1 - c0, end)
        contribution = affine(placed, layer.weight, 0.0) if ramp is None else product(placed, affine(
            ramp, layer.weight, 0.0))
        if contribution.span[0] < state.start:
            contribution = window(contribution, state.start, max(contribution.span[1], state.start + 1e-9))
        if j in state.curves:
            state.curves[j] = added(state.curves[j], contribution)
        else:                                               # only the clip animates it: about its first pose
            state.curves[j] = affine(contribution, 1.0, first[column])
            state.joints.append(j)
    state.end = max(state.end, end)


def _noise(state: _Channels, layer: NoiseLayer) -> None:
    t0, t1 = state.start, state.end
    if not t1 > t0:
        return
    noise = smooth_noise(t0, t1, layer.frequency, layer.amplitude, layer.seed, len(layer.joints))
    ramp = _ramp(t0, t1, layer.fade)
    if ramp is not None:
        noise = product(noise, ramp)
    for k, j in enumerate(layer.joints):
        state.curves[j] = added(state.curves[j], noise.select([k]))


def _ramp(start: float, end: float, fade: Fade) -> PPoly | None:
    """1 on [start, end], rising from 0 over ``fade_in`` s after ``start`` and falling to 0 over ``fade_out``
    s before ``end`` (min_jerk: 10u³ − 15u⁴ + 6u⁵; overlapping ramps multiply), or None without a fade."""
    parts = []
    rest, up = (np.zeros((1, 1)),) * 3, (np.ones((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))
    if fade.fade_in > 0:
        rise = quintic_pieces(np.array([[fade.fade_in]]), rest, up)
        parts.append(PPoly(rise, [start, start + fade.fade_in]))
    if fade.fade_out > 0:
        fall = quintic_pieces(np.array([[fade.fade_out]]), up, rest)
        parts.append(PPoly(fall, [end - fade.fade_out, end]))
    if not parts:
        return None
    ramp = parts[0] if len(parts) == 1 else product(parts[0], parts[1])
    return window(ramp, start, end)


def delay_of(anim: Animation, joint: str) -> float:
    """How much later (s) the ``overlap`` modifiers make ``joint`` play."""
    return sum(m.joints.index(joint) * m.delay for m in anim.modifiers if isinstance(m, Overlap)
               and joint in m.joints)


def follows_through(anim: Animation, joint: str) -> bool:
    """Whether a ``follow_through`` modifier drives ``joint``."""
    return any(isinstance(m, FollowThrough) and joint in m.joints for m in anim.modifiers)


_STEPS: dict[type, Callable[[_Channels, Modifier | Layer], None]] = {
    Exaggerate: _exaggerate, Overlap: _overlap, FollowThrough: _follow_through,   # type: ignore[dict-item]
    ClipLayer: _clip, NoiseLayer: _noise}                                          # type: ignore[dict-item]
