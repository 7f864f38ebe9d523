"""Compile a validated Animation into a Motion: one PPoly for all joint tracks, plus rotation channels.

Per track: build the track's own method over all its keys; a key's local override replaces the segment
that starts at that key by the same segment of the overriding method (built over the same keys, so its
slopes see the neighbours); eases then retime the eased segments. All tracks are stacked onto the union
of their key times, so a control tick evaluates every joint with one search and one dot product.

A track (or rotation channel) that holds before its first key because that key comes after the animation's
start, or after its last key because that key comes before the animation's end, is built at rest at that
key (:func:`held_ends`; ``interp.methods.build``'s ``rest``), so a held channel never jumps in velocity; a
track that spans the whole animation keeps its method's own end slopes (playback eases in and out there).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from servotween.interp import InterpolationError, PPoly, RotationCurve, quat_from_euler, stack
from servotween.interp.easing import apply_ease
from servotween.interp.methods import build

from .animation import Animation, MethodSpec, Rotation, Tangent, Track
from servotween.controller.errors import UserError
from servotween.controller.terms import DEG
from .principles.keyed import keyed_animation
from .principles.layering import apply_principles
from .motion import Motion, RotationDrive


def compile_animation(anim: Animation) -> Motion:
    """Build the Motion of an animation (file units, ``anim.driven_joints`` order).

    The animation principles apply in their order (docs/principles.md): the keyed animation
    (:func:`~.keyed.keyed_animation`: anticipation keys, ``timing``) is interpolated, then its modifiers and
    layers change the motion (:func:`~.layering.apply_principles`, which keeps the motion as keyed in
    ``Motion.stages``).

    Raises:
        UserError: a curve cannot be built (the message names the joint and the key's line).
    Warnings raised by curve constructors (e.g. Runge's phenomenon) are kept in ``Motion.warnings``
    as one-line messages with the file and line.
    """
    keyed = keyed_animation(anim)
    return apply_principles(keyed, _compile(keyed), compile_animation)


def held_ends(anim: Animation, times) -> tuple[bool, bool]:
    """(before, after): whether a track or channel keyed at ``times`` (increasing, s) holds before its first
    key (that key comes after the animation's first key) and after its last key (it comes before the
    animation's last key); the track is built at rest at such a key."""
    start, end = anim.span
    return bool(times[0] > start), bool(times[-1] < end)


def _compile(anim: Animation) -> Motion:
    notes = list(anim.notes)        # what reading it noted (a glTF import's warnings)
    notes += [f"{anim.file}:{line}: joint {j!r} is listed but never keyed: it is not animated (the robot "
              "holds it where it is)" for j, line in anim.unkeyed.items()]
    tracks = anim.tracks()
    for tr in tracks:  # a key's method applies to the segment that starts there; none starts at the last
        spec = tr.keys[-1].interpolation.get(tr.joint)
        if spec is not None:
            notes.append(f"{anim.file}:{spec.line or tr.keys[-1].line}: joint {tr.joint!r}: interpolation at "
                         f"its last key (t = {tr.times[-1]:g} s) has no effect: no segment starts there")
        notes += _held_tangent_notes(anim, tr)
    arrays: dict[int, np.ndarray] = {}  # id(tuple of times) -> array: tracks keyed by the same keys share one
    curves: list[PPoly] = []
    columns: list[int] = []
    for group in _plain_groups(tracks):
        curve = _build_together(anim, group, arrays) if len(group) > 1 else None
        if curve is not None:
            curves.append(curve)
            columns += [anim.joints.index(tr.joint) for tr in group]
            continue
        for tr in group:
            curves.append(_compile_track(anim, tr, notes, arrays))
            columns.append(anim.joints.index(tr.joint))
    drives = [_compile_rotation(anim, r) for r in anim.rotations]
    key_times = [k.t for k in anim.keyframes] + [k.t for r in anim.rotations for k in r.keys]
    motion = Motion(anim.joints, anim.units, _ending_at(stack(curves), anim.span[1]) if curves else None,
                    columns, drives, key_times, name=anim.name)
    motion.warnings = notes
    return motion


def _held_tangent_notes(anim: Animation, tr: Track) -> list[str]:
    """A note for each explicit tangent at a held end key: the track is at rest there instead."""
    if len(tr.times) < 2 or tr.method.name != "hermite":
        return []
    out = []
    for held, k, side in zip(held_ends(anim, tr.times), (0, -1), ("leaves", "arrives at")):
        arriving, leaving = _slopes(tr.tangents[k])
        if held and (leaving if k == 0 else arriving) not in (None, 0.0):   # the side next to the hold
            key = tr.keys[k]
            out.append(f"{anim.file}:{key.line}: joint {tr.joint!r}: tangent at t = {tr.times[k]:g} s has no "
                       f"effect: the track holds {'before' if k == 0 else 'after'} this key, so it {side} it "
                       "at rest")
    return out


def _ending_at(tracks: PPoly, end: float) -> PPoly:
    """The stacked tracks without a step track's one-ulp hold piece after the animation's last key (its
    constants become the curve's end value), so that every channel's velocity and acceleration at the last
    key are the ones it arrives with, as playback's ease-out and loop join need them."""
    if tracks.x.size > 2 and tracks.x[-2] == end:
        return PPoly(tracks.c[:, :-1], tracks.x[:-1], tracks.c[-1, -1, :])
    return tracks


def _plain_groups(tracks: tuple[Track, ...]) -> list[list[Track]]:
    """The tracks in groups that can be built as one multi-channel curve: same keys (the same tuple of
    times), same local method, no segment overridden, no ease, no tangent; every other track alone.

    A local method (the Hermite family, linear, step) computes every channel elementwise, so building the
    group gives each channel bit for bit what building it alone gives (tests/test_large_documents.py checks
    it); the whole-track methods solve a system, whose rounding can differ with the number of channels.
    """
    groups: dict[object, list[Track]] = {}
    for i, tr in enumerate(tracks):
        plain = (not tr.method.whole_track and tr.segments.count(tr.method) == len(tr.segments)
                 and tr.eases.count(None) == len(tr.eases) and tr.tangents.count(None) == len(tr.tangents))
        groups.setdefault((id(tr.times), tr.method) if plain else i, []).append(tr)
    return list(groups.values())


def _build_together(anim: Animation, group: list[Track], arrays: dict[int, np.ndarray]) -> PPoly | None:
    """The tracks of one plain group as one curve (a channel per track, each what building it alone gives),
    or None when building them raises a warning or an error, or overflows: then each is built alone, for
    its own message."""
    spec = group[0].method
    x = _times(group[0], arrays)
    y = np.ascontiguousarray(np.column_stack([tr.__dict__["_arrays"][1] if "_arrays" in tr.__dict__
                                              else np.asarray(tr.values, dtype=float) for tr in group]))
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
        warnings.simplefilter("always")
        try:
            curve = build(spec.name, x, y, rest=held_ends(anim, x), **spec.options)
        except InterpolationError:
            return None
    if caught or not np.all(np.isfinite(curve.c)):
        return None
    return curve


def _where(anim: Animation, line: int | None, column: int | None = None) -> dict:
    return {"file": anim.file, "line": line, "column": column}


def _times(tr: Track, arrays: dict[int, np.ndarray]) -> np.ndarray:
    kept = tr.__dict__.get("_arrays")   # a track made from the keys' own arrays (animation._tracks_of_columns)
    if kept is not None:
        return kept[0]
    x = arrays.get(id(tr.times))
    if x is None:
        x = arrays[id(tr.times)] = np.asarray(tr.times, dtype=float)
        x.flags.writeable = False  # shared by the tracks of the same keys
    return x


def _build(anim: Animation, tr: Track, spec: MethodSpec, notes: list[str], arrays: dict[int, np.ndarray]
           ) -> PPoly:
    x = _times(tr, arrays)
    kept = tr.__dict__.get("_arrays")
    y = kept[1] if kept is not None else np.asarray(tr.values, dtype=float)
    slopes = slopes_in = None
    if spec.name == "hermite":
        arriving, leaving = zip(*map(_slopes, tr.tangents))
        slopes = np.array([math.nan if m is None else m for m in leaving])
        if arriving != leaving:
            slopes_in = np.array([math.nan if m is None else m for m in arriving])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            curve = build(spec.name, x, y, slopes=slopes, slopes_in=slopes_in, rest=held_ends(anim, x),
                          **spec.options)
        except InterpolationError as e:
            line, column = (spec.line, spec.column) if spec.line is not None else (tr.keys[0].line, None)
            raise UserError(f"joint {tr.joint!r}, method {spec.name}: {e}", **_where(anim, line, column)) from None
    for w in caught:
        where = f"{anim.file}:{spec.line or tr.keys[0].line}"
        notes.append(f"{where}: joint {tr.joint!r}: {w.message}")
    return curve


def _slopes(tangent: Tangent | None) -> tuple[float | None, float | None]:
    """(arriving, leaving) slope of a key's tangent: a broken tangent's two, else its one slope twice."""
    return tangent if isinstance(tangent, tuple) else (tangent, tangent)


def _compile_track(anim: Animation, tr: Track, notes: list[str], arrays: dict[int, np.ndarray]) -> PPoly:
    with np.errstate(all="ignore"):
        try:
            base = _build(anim, tr, tr.method, notes, arrays)
            if len(tr.times) >= 2 and tr.segments.count(tr.method) != len(tr.segments):
                base = _mix(tr, {s: (base if s == tr.method else _build(anim, tr, s, notes, arrays))
                                 for s in set(tr.segments) | {tr.method}})
            if tr.eases.count(None) != len(tr.eases) and len(tr.times) >= 2:
                arrive = np.array([e is not None and e.type in ("in", "in_out") for e in tr.eases])
                leave = np.array([e is not None and e.type in ("out", "in_out") for e in tr.eases])
                curves = [e.curve if e is not None else None for e in tr.eases]
                base = apply_ease(base, arrive, leave, curves, times=_times(tr, arrays))
        except InterpolationError as e:
            raise UserError(f"joint {tr.joint!r}: {e}", **_where(anim, tr.keys[0].line)) from None
    if not np.all(np.isfinite(base.c)):
        raise UserError(f"joint {tr.joint!r}: the curve overflows (keys too close together for their values, "
                        "or values too large)", **_where(anim, tr.keys[0].line))
    return base


def _mix(tr: Track, built: dict[MethodSpec, PPoly]) -> PPoly:
    """Segment i (key i to key i + 1) from the curve of ``tr.segments[i]``.

    Every constructor puts one piece between consecutive keys; a step track also ends with a one-ulp
    piece that holds the last key's value, which the mixed track keeps when its last segment is a step.
    """
    n = len(tr.times)
    k = max(p.degree for p in built.values())
    c = np.zeros((k + 1, n - 1, 1))
    for i, spec in enumerate(tr.segments):
        src = built[spec].c[:, i, :]
        c[k + 1 - src.shape[0]:, i, :] = src
    x = np.asarray(tr.times, dtype=float)
    last = built[tr.segments[-1]]
    if last.n_segments == n:  # the step's hold piece
        c = np.concatenate([c, np.zeros((k + 1, 1, 1))], axis=1)
        c[k, -1, 0] = tr.values[-1]
        x = np.append(x, last.x[-1])
    return PPoly(c, x, [tr.values[-1]])


def _compile_rotation(anim: Animation, r: Rotation) -> RotationDrive:
    to_rad = DEG if anim.units == "deg" else 1.0
    quats = []
    for k in r.keys:
        if k.quat is not None:
            quats.append(np.asarray(k.quat, dtype=float))
        else:
            quats.append(quat_from_euler(np.asarray(k.euler, dtype=float) * to_rad, r.order))
    eases = [k.ease for k in r.keys]
    arrive = np.array([e is not None and e.type in ("in", "in_out") for e in eases])
    leave = np.array([e is not None and e.type in ("out", "in_out") for e in eases])
    if len(r.keys) > 1:
        before, after = held_ends(anim, [k.t for k in r.keys])
        leave[0] |= before
        arrive[-1] |= after
    try:
        curve = RotationCurve([k.t for k in r.keys], np.array(quats), method=r.interpolation, arrive=arrive,
                              leave=leave, ease_curves=[e.curve if e is not None else None for e in eases])
    except InterpolationError as e:
        raise UserError(f"rotation {r.name!r}: {e}", **_where(anim, r.line, r.column)) from None
    columns = [anim.joints.index(j) for j in r.joints]
    return RotationDrive.build(r.name, curve, r.order, columns)
