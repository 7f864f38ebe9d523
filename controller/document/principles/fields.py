"""The animation principles in the file (docs/principles.md): what they say, parsed and validated.

``anticipate`` on a key, ``timing``, ``modifiers`` and ``layers`` become the frozen dataclasses below, each
keeping where it was written so later stages can name it. What they do is elsewhere: anticipation keys and
``timing`` make the keyed animation (:mod:`.keyed`), modifiers and layers change its compiled motion
(:mod:`.layering`), in that order.

Rules beyond the file format's outline:

- ``joints:`` of a modifier or layer names joint tracks: every joint it lists is animated by the keyframes (a
  layer may also name a joint an earlier clip layer added); a joint driven by a rotation channel is an error
  (modifiers and layers change joint tracks only, never orientations). Left out, it is every joint track (for
  a clip: every joint the clip animates).
- ``exaggerate``'s ``about: {joint: value}`` gives a value for every joint the modifier changes.
- ``overlap`` needs at least two joints (the first leads, the others trail).
- ``follow_through``: 0 < frequency <= :data:`MAX_FREQUENCY` Hz (above :data:`SMOOTH_FREQUENCY` Hz a warning:
  a servo at the usual 100 Hz control rate gets fewer than ten setpoints per period);
  0 < damping <= :data:`MAX_DAMPING` (over-damped, > 1, is allowed: a slow creep onto the track).
- a ``clip`` is another animation file, its path relative to this file's folder, in the same ``units``, with
  joint tracks only (no rotation channels) and at least two key times; it may use principles itself, but not
  include itself (directly or through other clips).
- ``fade: {in: s, out: s}`` (each default 0) works on both kinds of layer; ``weight``, ``loop`` and ``start``
  are a clip's (``start``: a time on this animation's time line, default its first key time).
- ``noise: {amplitude, frequency, seed}``: amplitude >= 0 (file units), 0 < frequency <= :data:`MAX_FREQUENCY`
  (knots per second), seed a whole number >= 0 (default 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Literal, Mapping, Union

import numpy as np

from servotween.controller.errors import UserError

from ..source import Field, suggest

if TYPE_CHECKING:
    from ..animation import Animation, Rotation

MAX_AMOUNT = 1.0
"""Largest anticipation ``amount``: back by the whole move."""
MAX_FACTOR = 3.0
"""Largest ``exaggerate`` factor."""
MAX_DELAY = 60.0
"""Longest ``overlap`` delay (s)."""
MAX_FREQUENCY = 100.0
"""Highest ``follow_through`` or ``noise`` frequency (Hz): beyond it, a typo more often than a motion."""
SMOOTH_FREQUENCY = 10.0
"""A ``follow_through`` faster than this (Hz) gets a warning: fewer than ten 100 Hz setpoints per period."""
MAX_DAMPING = 10.0
"""Largest ``follow_through`` damping ratio."""
MAX_WEIGHT = 10.0
"""Largest clip layer ``weight``."""

About = Union[Literal["first", "mean"], Mapping[str, float]]


@dataclass(frozen=True)
class Anticipate:
    """``anticipate: {amount, time}`` on a key: the move leaving it first goes the other way by amount × the
    move, reaching that extreme at rest ``time`` s after the key.

    Attributes:
        amount: in (0, :data:`MAX_AMOUNT`]; time: s, > 0 (and shorter than the segment: checked with the keys).
        path: the key's path (``keyframes[2]``); line, column: where ``anticipate`` is written;
        time_mark: (line, column) of its ``time`` value.
    """

    amount: float
    time: float
    path: str = field(default="", compare=False)
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)
    time_mark: tuple[int, int] | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Timing:
    """``timing: [[old, new], ...]``: every key time t becomes w(t), w piecewise linear through the pairs
    (both columns strictly increasing), slope 1 before the first pair and after the last.

    Attributes:
        old, new: the pairs' columns (s), each strictly increasing, the same length (>= 1).
    """

    old: tuple[float, ...]
    new: tuple[float, ...]
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)

    def warp(self, t) -> np.ndarray:
        """w(t) for times ``t`` (array-like, s)."""
        return _through(np.asarray(t, dtype=float), self.old, self.new)

    def unwarp(self, t) -> np.ndarray:
        """w⁻¹(t): the old time that ``timing`` moves to ``t``."""
        return _through(np.asarray(t, dtype=float), self.new, self.old)


def _through(t: np.ndarray, xs: tuple[float, ...], ys: tuple[float, ...]) -> np.ndarray:
    """Piecewise linear through (xs, ys), slope 1 outside."""
    inside = np.interp(t, xs, ys)
    return np.where(t < xs[0], t - xs[0] + ys[0], np.where(t > xs[-1], t - xs[-1] + ys[-1], inside))


@dataclass(frozen=True)
class Exaggerate:
    """``exaggerate: {factor, about}``: y = r + factor·(x − r) per joint; r the track's first key value
    (``first``), the mean of its key values (``mean``, keys as keyed: anticipation keys count), or the value
    given for the joint."""

    factor: float
    about: About
    joints: tuple[str, ...]
    line: int | None = field(default=None, compare=False)

    @property
    def label(self) -> str:
        return f"exaggerate × {self.factor:g}"


@dataclass(frozen=True)
class Overlap:
    """``overlap: d``: the k-th joint of ``joints`` plays k·d s later (the first leads)."""

    delay: float
    joints: tuple[str, ...]
    line: int | None = field(default=None, compare=False)

    @property
    def label(self) -> str:
        return f"overlap {self.delay:g} s"


@dataclass(frozen=True)
class FollowThrough:
    """``follow_through: {frequency, damping}``: each joint is a second-order system driven by its track."""

    frequency: float
    damping: float
    joints: tuple[str, ...]
    line: int | None = field(default=None, compare=False)

    @property
    def label(self) -> str:
        return f"follow_through {self.frequency:g} Hz, damping {self.damping:g}"


Modifier = Union[Exaggerate, Overlap, FollowThrough]


@dataclass(frozen=True)
class Fade:
    """A layer's weight ramps from 0 over ``fade_in`` s at its start and back to 0 over ``fade_out`` s at its
    end (min_jerk ramps); 0: no ramp."""

    fade_in: float = 0.0
    fade_out: float = 0.0


@dataclass(frozen=True)
class ClipLayer:
    """``clip: FILE``: another animation added on top: y = x + weight(t)·(c(t) − c(t₀)).

    Attributes:
        written: the path as the file writes it; clip: that animation, loaded.
        weight: its scale; loop: repeated until this animation's end; start: when it starts (s, None: the
            animation's first key time); fade: its ramps; joints: the clip's joints it adds to.
    """

    written: str
    clip: Animation
    weight: float
    loop: bool
    start: float | None
    fade: Fade
    joints: tuple[str, ...]
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)

    @property
    def label(self) -> str:
        return f"clip layer {self.written}"


@dataclass(frozen=True)
class NoiseLayer:
    """``noise: {amplitude, frequency, seed}``: smooth seeded noise added on top
    (:mod:`servotween.interp.shaping.noise`)."""

    amplitude: float
    frequency: float
    seed: int
    fade: Fade
    joints: tuple[str, ...]
    line: int | None = field(default=None, compare=False)

    @property
    def label(self) -> str:
        return "noise layer"


Layer = Union[ClipLayer, NoiseLayer]

MODIFIERS = ("exaggerate", "overlap", "follow_through")
LAYERS = ("clip", "noise")


@dataclass(frozen=True)
class Joints:
    """What a modifier's or layer's ``joints:`` may name: the joint tracks (in output order) and the joints
    driven by rotation channels."""

    tracks: tuple[str, ...]
    rotation_of: Mapping[str, Rotation]


# ------------------------------------------------------------------------------------------ anticipate

def parse_anticipate(f: Field, key_path: str) -> Anticipate:
    """``anticipate: {amount, time}`` of the key at ``key_path``."""
    entries = f.mapping(("amount", "time"), required=("amount", "time"))
    amount = entries["amount"].number()
    if not 0 < amount <= MAX_AMOUNT:
        raise entries["amount"].expected(f"an amount > 0 and <= {MAX_AMOUNT:g} (a share of the move)")
    time = entries["time"].number()
    if not time > 0:
        raise entries["time"].expected("a time > 0 s (when the anticipation is at its extreme, after the key)")
    tf = entries["time"]
    return Anticipate(amount, time, key_path, f.line, f.column, (tf.line, tf.column))


# ---------------------------------------------------------------------------------------------- timing

def parse_timing(f: Field) -> Timing:
    """``timing: [[old, new], ...]``, both columns strictly increasing, times >= 0."""
    pairs = f.sequence(min_length=1)
    old: list[float] = []
    new: list[float] = []
    for i, pf in enumerate(pairs):
        if not isinstance(pf.value, list) or len(pf.value) != 2:
            raise pf.expected("a pair [old time, new time]")
        a, b = (item.number(0.0) for item in pf.sequence())
        for column, value, name in ((old, a, "old"), (new, b, "new")):
            if column and value <= column[-1]:
                raise pf.error(f"{name} time {value:g} s is not after the previous pair's {column[-1]:g} s "
                               f"({pairs[i - 1].path}); both columns must strictly increase")
        old.append(a)
        new.append(b)
    return Timing(tuple(old), tuple(new), f.line, f.column)


def check_timing(timing: Timing, times: list[float], max_time: float, source: Path) -> None:
    """Every key time still in [0, max_time] once ``timing`` moves it (its first and last are enough)."""
    if not times:
        return
    lo, hi = (float(v) for v in timing.warp([min(times), max(times)]))
    if lo < 0 or hi > max_time:
        t, moved = (min(times), lo) if lo < 0 else (max(times), hi)
        raise UserError(f"timing: moves the key at t = {t:g} s to {moved:g} s; key times must stay in 0 .. "
                        f"{max_time:g} s", str(source), timing.line, timing.column)


# ------------------------------------------------------------------------------------------- modifiers

def parse_modifiers(f: Field, joints: Joints) -> tuple[Modifier, ...]:
    """``modifiers: [- exaggerate: {...}, - overlap: d, - follow_through: {...}]``, each with ``joints``."""
    out: list[Modifier] = []
    for item in f.sequence():
        entries = item.mapping((*MODIFIERS, "joints"))
        kind = _one_kind(item, entries, MODIFIERS, "modifier")
        names = _joint_list(entries.get("joints"), joints.tracks, joints, item)
        value = entries[kind]
        if kind == "exaggerate":
            out.append(_exaggerate(value, names, item.line))
        elif kind == "overlap":
            delay = value.number()
            if not 0 < delay <= MAX_DELAY:
                raise value.expected(f"a delay > 0 and <= {MAX_DELAY:g} s")
            if len(names) < 2:
                raise (entries["joints"] if "joints" in entries else item).error(
                    f"overlap needs at least two joints (the first leads, the others trail), got {len(names)}")
            out.append(Overlap(delay, names, item.line))
        else:
            settings = value.mapping(("frequency", "damping"), required=("frequency", "damping"))
            frequency = settings["frequency"].number()
            if not 0 < frequency <= MAX_FREQUENCY:
                raise settings["frequency"].expected(f"a frequency > 0 and <= {MAX_FREQUENCY:g} Hz")
            damping = settings["damping"].number()
            if not 0 < damping <= MAX_DAMPING:
                raise settings["damping"].expected(f"a damping ratio > 0 and <= {MAX_DAMPING:g} "
                                                   "(1: critically damped)")
            out.append(FollowThrough(frequency, damping, names, item.line))
    return tuple(out)


def _exaggerate(f: Field, joints: tuple[str, ...], line: int) -> Exaggerate:
    settings = f.mapping(("factor", "about"), required=("factor",))
    factor = settings["factor"].number()
    if not 0 < factor <= MAX_FACTOR:
        raise settings["factor"].expected(f"a factor > 0 and <= {MAX_FACTOR:g}")
    about: About = "first"
    if "about" in settings:
        af = settings["about"]
        if isinstance(af.value, dict):
            values: dict[str, float] = {}
            for j, vf in af.mapping().items():
                if j not in joints:
                    raise vf.error(f"joint {j!r} is not one this modifier changes ({', '.join(joints)})"
                                   f"{suggest(j, joints)}", at_key=True)
                values[j] = vf.number()
            missing = [j for j in joints if j not in values]
            if missing:
                raise af.error(f"no value for joint {missing[0]!r}: about: {{joint: value}} gives one for every "
                               f"joint the modifier changes ({', '.join(joints)})")
            about = values
        else:
            about = af.choice(("first", "mean"), "about")   # type: ignore[assignment]
    return Exaggerate(factor, about, joints, line)


# ---------------------------------------------------------------------------------------------- layers

def parse_layers(f: Field, joints: Joints, source: Path, units: str, within: tuple[Path, ...],
                 load_clip: Callable[[Field, Path, tuple[Path, ...]], Animation]
                 ) -> tuple[tuple[Layer, ...], tuple[str, ...]]:
    """``layers: [- clip: FILE ..., - noise: {...}]``; also the joints only clip layers animate, in order.

    ``within``: the files being loaded that include this one (a clip that is one of them is a cycle);
    ``load_clip``: how a clip's file is loaded (:func:`~.animation.load_clip`, whose parser calls this).
    """
    out: list[Layer] = []
    added: list[str] = []
    for item in f.sequence():
        entries = item.mapping(("clip", "noise", "joints", "fade", "weight", "loop", "start"))
        kind = _one_kind(item, entries, LAYERS, "layer")
        fade = _fade(entries["fade"]) if "fade" in entries else Fade()
        available = (*joints.tracks, *added)
        if kind == "noise":
            for name in ("weight", "loop", "start"):
                if name in entries:
                    raise entries[name].error(f"{name} is a clip layer's; a noise layer has amplitude", at_key=True)
            settings = entries["noise"].mapping(("amplitude", "frequency", "seed"),
                                                required=("amplitude", "frequency"))
            amplitude = settings["amplitude"].number(0.0)
            frequency = settings["frequency"].number()
            if not 0 < frequency <= MAX_FREQUENCY:
                raise settings["frequency"].expected(f"a frequency > 0 and <= {MAX_FREQUENCY:g} Hz")
            seed = settings["seed"].integer(0) if "seed" in settings else 0
            names = _joint_list(entries.get("joints"), available, joints, item)
            out.append(NoiseLayer(amplitude, frequency, seed, fade, names, item.line))
            continue
        cf = entries["clip"]
        written = cf.string()
        clip = load_clip(cf, (source.parent / written), within)
        if clip.units != units:
            raise cf.error(f"clip {written!r} is in {clip.units}, this animation in {units}; a clip must use "
                           "the same units")
        if clip.rotations:
            r = clip.rotations[0]
            raise cf.error(f"clip {written!r} has rotation channel {r.name!r} (line {r.line}); a clip layer adds "
                           "joint tracks only")
        span = clip.span
        if not span[1] > span[0]:
            raise cf.error(f"clip {written!r} has a single key time ({span[0]:g} s): nothing moves to add")
        offered = (*clip.track_joints, *clip.layer_joints)
        names = _joint_list(entries.get("joints"), offered, joints, item, f"the clip {written!r} animates")
        for j in names:
            if j in joints.rotation_of:
                r = joints.rotation_of[j]
                raise cf.error(f"clip {written!r} animates joint {j!r}, which rotation {r.name!r} (line {r.line}) "
                               "drives here; a layer adds to joint tracks only")
        added += [j for j in names if j not in available]
        weight = entries["weight"].number() if "weight" in entries else 1.0
        if "weight" in entries and not 0 < weight <= MAX_WEIGHT:
            raise entries["weight"].expected(f"a weight > 0 and <= {MAX_WEIGHT:g}")
        loop = False
        if "loop" in entries:
            if not isinstance(entries["loop"].value, bool):
                raise entries["loop"].expected("true or false")
            loop = entries["loop"].value
        start = entries["start"].number(0.0) if "start" in entries else None
        out.append(ClipLayer(written, clip, weight, loop, start, fade, names, item.line, item.column))
    return tuple(out), tuple(added)


def _fade(f: Field) -> Fade:
    settings = f.mapping(("in", "out"))
    return Fade(*(settings[k].number(0.0) if k in settings else 0.0 for k in ("in", "out")))


# ------------------------------------------------------------------------------------------------ shared

def _one_kind(item: Field, entries: dict[str, Field], kinds: tuple[str, ...], what: str) -> str:
    present = [k for k in kinds if k in entries]
    if len(present) != 1:
        got = f"got {' and '.join(present)}" if present else "got none"
        raise item.error(f"expected exactly one {what} ({', '.join(kinds)}) in each entry, {got}")
    return present[0]


def _joint_list(f: Field | None, available: tuple[str, ...], joints: Joints, owner: Field,
                where: str = "the keyframes animate") -> tuple[str, ...]:
    """A modifier's or layer's ``joints``: names among ``available`` (default: all of them), distinct."""
    if f is None:
        if not available:
            raise owner.error(f"no joint track to apply it to ({where} none)")
        return available
    names: list[str] = []
    for item in f.sequence(min_length=1):
        name = item.name()
        if name in names:
            raise item.error(f"joint {name!r} is listed twice")
        if name not in available:
            if name in joints.rotation_of:
                r = joints.rotation_of[name]
                raise item.error(f"joint {name!r} is driven by rotation {r.name!r} (line {r.line}); modifiers and "
                                 "layers change joint tracks only")
            raise item.error(f"joint {name!r} is not one {where}{suggest(name, available)}; "
                             f"those are: {', '.join(available)}")
        names.append(name)
    return tuple(names)

