"""What ``servotween preview`` draws, as plain data in display units: a :class:`Preview` is the figure (title,
legend, one :class:`Row` per joint); a row holds the joint's sampled curves, its keys (:class:`Key`), the
interpolation method of each segment (:class:`Segment`), the violations found (:class:`Mark`), what playback
adds (:class:`Played`) and a recorded run (:class:`Overlay`).

:func:`~.preview.build_preview` fills it; the command line draws it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class Key:
    """A key of one joint: time (s), value (display units), ease type and curve (or None)."""

    t: float
    value: float
    ease: str | None = None
    curve: str | None = None


@dataclass(frozen=True)
class Segment:
    """Key to key (s): the method label drawn in one colour."""

    t0: float
    t1: float
    method: str


@dataclass(frozen=True)
class Mark:
    """A violation on this row, display units.

    Attributes:
        kind: ``position``, ``velocity``, ``acceleration`` or ``torque``; acceleration is drawn on the
            velocity axis.
        time: when (s); value: the worst value (±inf for a jump at a key); text: one short line.
        jump: True for a jump at a key (an infinite velocity or acceleration).
        phase: ``easing in``, ``easing out`` or ``loop join`` for what playback adds, else None.
        point: where the cross goes (time, value on its axis) when not at (time, value): on what playback
            adds (the loop join runs after the last key) or, for acceleration, on the velocity curve.
    """

    kind: str
    time: float
    value: float
    text: str
    jump: bool = False
    point: tuple[float, float] | None = None
    phase: str | None = None


@dataclass(frozen=True)
class Played:
    """What playback adds to a joint's curve (display units).

    Attributes:
        kind: ``easing in``, ``easing out`` (the clock slows at the first or last key: the joint follows
            the curve's path, ``velocity`` is its velocity as played, at animation times ``t``) or
            ``loop join`` (from the last key back to the first; ``t`` runs on after the last key).
        t: times (s), shape (m,); position: shape (m,) or None (a warp keeps the curve's positions);
        velocity: shape (m,).
    """

    kind: str
    t: np.ndarray
    position: np.ndarray | None
    velocity: np.ndarray


@dataclass(frozen=True)
class Overlay:
    """A recorded run on the animation's time line: times (m,), reference and measured positions (m,)."""

    time: np.ndarray
    reference: np.ndarray
    measured: np.ndarray


@dataclass(frozen=True)
class Row:
    """Everything drawn for one joint (display units; times in seconds on the animation's time line).

    Attributes:
        t: sample times, shape (m,), increasing (keys included, and a sample just before each key so
            steps are drawn upright).
        position, velocity: shape (m,).
        limits: (lower, upper) position limits, ±inf for none, or None without a robot.
        velocity_limit: the largest speed, or None.
        torque_t, torque: sample times (k,) and the torque the joint needs, shape (k,), or None.
        torque_limit: the actuator's largest |torque| (inf for none), or None.
        played: what playback adds (slow-in, slow-out, loop join), drawn dotted.
        keyed: the position as keyed, before modifiers and layers, shape (m,), or None (none, or a joint only
            a layer animates).
    """

    joint: str
    unit: str
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    keys: Sequence[Key]
    segments: Sequence[Segment]
    limits: tuple[float, float] | None = None
    velocity_limit: float | None = None
    torque_t: np.ndarray | None = None
    torque: np.ndarray | None = None
    torque_limit: float | None = None
    torque_unit: str = "N·m"
    marks: Sequence[Mark] = ()
    recorded: Overlay | None = None
    played: Sequence[Played] = ()
    keyed: np.ndarray | None = None


@dataclass(frozen=True)
class Preview:
    """A whole figure: title, rows, and what the legend explains.

    Attributes:
        methods: method labels in the order their colours are given.
        torque: draw the torque column.
        recorded_label: legend text of the recorded run's reference line, or None without a run.
        recorded_note: how the run was put on the animation's time line (shown in the legend).
        alarm: the title in red (limits exceeded).
        time_range: the x range (s), or None for matplotlib's.
    """

    title: str
    rows: Sequence[Row]
    methods: Sequence[str]
    torque: bool = False
    recorded_label: str | None = None
    recorded_note: str = ""
    alarm: bool = False
    time_range: tuple[float, float] | None = None
