"""The animation document (docs/animation.md): parsed and validated into frozen dataclasses.

No curves are built here (that is :mod:`controller.motion`); this module only guarantees that what it
returns is well-formed: times finite and strictly increasing, poses numeric, methods and options known,
every joint keyed, rotation channels disjoint from joint tracks. Every object keeps the ``line`` and
``column`` (1-based) where the user wrote it, so later stages can raise a :class:`UserError` at it.

All values are in the file's ``units`` (``deg`` or ``rad``; slide joints are metres either way), times
in seconds, tangents in units per second. Rules beyond the file format's outline (docs/animation.md):

- the default method, when the file sets none, is :data:`DEFAULT_METHOD` (``pchip``: never overshoots);
- an ``ease`` written as a bare type (``ease: in_out``) uses :data:`DEFAULT_EASE_CURVE` (``min_jerk``);
- a key's ``ease`` is one ease for every joint the key poses, or a mapping joint -> ease (only joints that
  the key poses); a mapping whose keys are ``type``/``curve`` is one ease, so no joint can be eased per
  joint under the name ``type`` or ``curve``;
- key times are in [0, :data:`MAX_TIME`] s;
- a key's ``interpolation`` or ``tangent`` may only name joints that the key poses (they apply to the
  segment that starts at that key of that joint's track); a key's ``interpolation: {method: ...}``
  mapping means one method for all joints the key poses, so no joint can be called ``method`` there;
- a track whose own method is whole-track (``cubic_spline``, ``polynomial``) cannot have one of its
  segments overridden by a key;
- a ``periodic`` cubic spline needs its last key's value equal to its first (as scipy requires);
- quaternions are normalised on reading (scalar first: w, x, y, z); Euler keys stay as written.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from itertools import chain, repeat
from operator import attrgetter, itemgetter
from pathlib import Path
from typing import Any, Callable, Literal, Mapping, cast

import numpy as np

import servotween.interp as curve

from servotween.controller.terms import UNITS, Units

from servotween.controller.errors import UserError

from .bundled import bundled_robots, find_robot, shown
from .principles import (Anticipate, Joints, Layer, Modifier, Timing, check_timing, parse_anticipate,
                         parse_layers, parse_modifiers, parse_timing)
from .source import (Field, KeyPositions, Lines, Located, Where, describe, load_document, nowhere, parse_document,
                     placed, suggest, unknown)


DEFAULT_METHOD = "pchip"
"""Method of every track when neither the file nor the joint sets one."""

EaseType = Literal["in", "out", "in_out"]
EASE_TYPES = ("in", "out", "in_out")
EASE_CURVES = tuple(curve.EASE_CURVES)
DEFAULT_EASE_CURVE = "min_jerk"
"""Curve of an ``ease`` given as a bare type: 10u³ − 15u⁴ + 6u⁵, zero velocity and acceleration at the key."""

Tangent = float | tuple[float, float]
"""A key's slope (units/s), or (in, out): a broken tangent, arriving and leaving with different slopes."""

RotationMethod = Literal["slerp", "squad"]
ROTATION_METHODS = tuple(curve.ROTATION_METHODS)

MAX_TIME = 1e6
"""Latest key time (s), about 11.6 days: times beyond this are a typo more often than an animation."""


@dataclass(frozen=True)
class _Option:
    """One option of a method: a number in [minimum, maximum] or one of ``choices``; ``default`` if unset."""

    default: float | str
    choices: tuple[str, ...] = ()
    minimum: float = -math.inf
    maximum: float = math.inf


_CHOICES = {"boundary": tuple(curve.BOUNDARIES), "solver": tuple(curve.POLYNOMIAL_SOLVERS)}


def _option(name: str, default) -> _Option:
    """How a file may set an option of the curve library: one of its choices, or (tension, continuity,
    bias) a number in [-1, 1]."""
    if name in _CHOICES:
        return _Option(default, _CHOICES[name])
    return _Option(float(default), minimum=-1.0, maximum=1.0)


METHODS: dict[str, dict[str, _Option]] = {
    m.name: {o: _option(o, d) for o, d in m.options.items()} for m in curve.METHODS.values()}
"""The interpolation methods (the curve library's registry) and how a file may set their options."""

WHOLE_TRACK_METHODS = tuple(m.name for m in curve.METHODS.values() if m.whole_track)
"""Methods defined by all keys of a track at once: not allowed on a key."""


@dataclass(frozen=True)
class MethodSpec(Located):
    """An interpolation method with all its options filled in (defaults included).

    Attributes:
        name: one of :data:`METHODS`.
        options: option name -> value (float for numbers, str for choices); every option of the method.
        line, column: where it was written (None for the built-in default).
    """

    name: str
    options: Mapping[str, float | str] = field(default_factory=dict)
    line: int | None = field(default_factory=nowhere, compare=False)
    column: int | None = field(default_factory=nowhere, compare=False)

    def __hash__(self) -> int:
        return hash((self.name, tuple(sorted(self.options.items()))))

    @property
    def whole_track(self) -> bool:
        return self.name in WHOLE_TRACK_METHODS


@dataclass(frozen=True)
class Ease(Located):
    """Slow-in/slow-out at a key: the motion arrives at (``in``), leaves (``out``) or both (``in_out``) with
    zero velocity, following ``curve`` (one of :data:`EASE_CURVES`)."""

    type: EaseType
    curve: str = DEFAULT_EASE_CURVE
    line: int | None = field(default_factory=nowhere, compare=False)
    column: int | None = field(default_factory=nowhere, compare=False)


@dataclass(frozen=True)
class Keyframe(Located):
    """One entry of ``keyframes``.

    Attributes:
        t: time (s), >= 0, greater than the previous key's.
        pose: joint -> value (file units); at least one joint, values finite.
        ease: joint -> slow-in/slow-out at this key (only joints in ``pose``; one ease written for the key
            is expanded to every joint of ``pose``); empty when the key has no ease.
        interpolation: joint -> method of the segment of that joint's track that starts here (only joints
            in ``pose``; a bare method on the key is expanded to every joint of ``pose``).
        tangent: joint -> slope (units/s) at this key for ``hermite`` (only joints in ``pose``): one number,
            or (in, out) for a broken tangent (the slope arriving at the key, the slope leaving it).
        line, column: where the key's mapping starts.
        pose_marks: joint -> (line, column) of its name in ``pose`` (for errors about that joint).
        anticipate: the key's ``anticipate``, or None (see :mod:`.principles`).
    """

    t: float
    pose: Mapping[str, float]
    ease: Mapping[str, Ease] = field(default_factory=dict)
    interpolation: Mapping[str, MethodSpec] = field(default_factory=dict)
    tangent: Mapping[str, Tangent] = field(default_factory=dict)
    line: int | None = field(default_factory=nowhere, compare=False)
    column: int | None = field(default_factory=nowhere, compare=False)
    pose_marks: Mapping[str, tuple[int, int]] = field(default_factory=dict, compare=False)
    anticipate: Anticipate | None = None

    _placed = ("line", "column", "pose_marks")

    def _positions(self, where: tuple[Where, int]) -> dict[str, Any]:
        key = where[0].child(where[1])
        mark = key.mark
        return {"line": mark.line, "column": mark.column, "pose_marks": KeyPositions(key.child("pose"))}

    @classmethod
    def read(cls, t: float, pose: Mapping[str, float], where: tuple[Where, int],
             ease: Mapping[str, Ease] | None = None, interpolation: Mapping[str, MethodSpec] | None = None,
             tangent: Mapping[str, Tangent] | None = None, anticipate: Anticipate | None = None) -> Keyframe:
        """``Keyframe(t, pose, ease, interpolation, tangent, anticipate=anticipate)`` as the keyframes reader makes
        it: its line, column and pose_marks found when first read from ``where`` (the keyframes list, and the
        key's index in it), and made without the dataclass's per-field setattr (in about half its time: 0.27 s
        per 100,000 keys)."""
        key = object.__new__(cls)
        key.__dict__.update({"t": t, "pose": pose, "ease": ease or {}, "interpolation": interpolation or {},
                             "tangent": tangent or {}, "anticipate": anticipate, "_where": where})
        return key


@dataclass(frozen=True)
class RotationKey(Located):
    """One key of a rotation channel: exactly one of ``quat`` and ``euler`` is set.

    Attributes:
        t: time (s), >= 0, strictly increasing along the channel.
        quat: unit quaternion (w, x, y, z), normalised from what the file says, or None.
        euler: three angles in the channel's ``order``, file units, as written, or None.
        ease: slow-in/slow-out at this key (the channel's angular velocity is zero on the eased side), or
            None; the same forms and meanings as a keyframe's ``ease``.
    """

    t: float
    quat: tuple[float, float, float, float] | None = None
    euler: tuple[float, float, float] | None = None
    ease: Ease | None = None
    line: int | None = field(default_factory=nowhere, compare=False)
    column: int | None = field(default_factory=nowhere, compare=False)


@dataclass(frozen=True)
class Rotation(Located):
    """An orientation channel interpolated on quaternions and realised by three joints.

    Attributes:
        name: the key under ``rotations``.
        joints: the three distinct joints, in the order of the Euler angles.
        order: scipy Euler sequence: three of ``xyz`` (extrinsic) or of ``XYZ`` (intrinsic), no axis twice
            in a row.
        interpolation: ``slerp`` (default) or ``squad``.
        keys: at least one key.
        line, column: where the channel's name is written.
        joint_marks: (line, column) of each joint's name in ``joints``.
    """

    _placed = ("line", "column", "joint_marks")

    name: str
    joints: tuple[str, str, str]
    order: str
    interpolation: RotationMethod
    keys: tuple[RotationKey, ...]
    line: int | None = field(default_factory=nowhere, compare=False)
    column: int | None = field(default_factory=nowhere, compare=False)
    joint_marks: tuple[tuple[int, int], ...] = field(default_factory=tuple, compare=False)

    def _positions(self, where: Where) -> dict[str, Any]:
        mark, joints = where.mark, where.child("joints")
        return {"line": mark.line, "column": mark.column,
                "joint_marks": tuple((m.line, m.column) for m in (joints.child(k).mark for k in range(3)))}


@dataclass(frozen=True)
class RobotRef(Located):
    """``robot:``: the robot an animation is written for, played and checked on when no ``--robot`` is given.

    Attributes:
        text: as written: a bundled robot's name (``head``) or a robot config's path relative to the file.
        path: the robot config it names (a file wins over a bundled name, as for ``--robot``).
        line, column: where it is written.
    """

    text: str
    path: Path
    line: int | None = field(default_factory=nowhere, compare=False)
    column: int | None = field(default_factory=nowhere, compare=False)


@dataclass(frozen=True)
class Track:
    """One joint's keys gathered from the keyframes, with the method of each segment resolved.

    Attributes:
        joint: the joint's name.
        method: the track's method (the joint's own, else the file's default).
        times, values: the keys that pose this joint, shape (n,), s and file units.
        segments: method of segment i (times[i] .. times[i+1]), length n − 1: the key's override, else
            ``method``. Never a whole-track method unless it is ``method`` itself.
        tangents: explicit slope per key (units/s): a number, (in, out) for a broken tangent, or None;
            length n.
        eases: ease per key or None, length n.
        keys: the keyframe each key comes from (for error positions), length n.
    """

    joint: str
    method: MethodSpec
    times: tuple[float, ...]
    values: tuple[float, ...]
    segments: tuple[MethodSpec, ...]
    tangents: tuple[Tangent | None, ...]
    eases: tuple[Ease | None, ...]
    keys: tuple[Keyframe, ...]


@dataclass(frozen=True)
class KeyedFrom:
    """Where a keyed animation's keyframes come from.

    Attributes:
        source: the animation as the file says it (with ``anticipate`` and ``timing``).
        paths: per keyframe of the keyed animation, ``("keyframes", j)`` (file key j) or
            ``("keyframes", j, "anticipate")`` (the key file key j's ``anticipate`` inserts).
    """

    source: "Animation"
    paths: tuple[tuple, ...]


@dataclass(frozen=True)
class Animation:
    """A validated animation file.

    Attributes:
        name: ``name:``, else the file's stem.
        units: ``deg`` or ``rad``.
        interpolation: the file's default method.
        joints: output order of every joint the animation drives: the ``joints:`` list (or mapping) order,
            else first appearance in the keyframes; rotation joints not listed follow, by channel.
        joint_interpolation: joint -> its own default method (only joints that set one).
        keyframes: the keys in file order (= time order).
        rotations: the orientation channels in file order.
        source: the file it was read from.
        unkeyed: joints the ``joints:`` list names but no key sets -> the line that lists them; they are
            not animated (the robot holds them) and not in ``joints``.
        robot: the robot the file names (``robot:``), or None.
        notes: what reading it noted beyond the file format (a glTF import's warnings, one line each); the
            compiled Motion's warnings start with them.
        timing, modifiers, layers: the animation principles the file uses (:mod:`.principles`).
        layer_joints: joints only clip layers animate (not in ``joints``), in order of appearance.
        keyed_from: for a keyed animation (:func:`~.keyed.keyed_animation`: anticipation keys inserted,
            ``timing`` applied), the file's animation and where each of its keyframes comes from; else None.
    """

    name: str
    units: Units
    interpolation: MethodSpec
    joints: tuple[str, ...]
    joint_interpolation: Mapping[str, MethodSpec]
    keyframes: tuple[Keyframe, ...]
    rotations: tuple[Rotation, ...]
    source: Path
    unkeyed: Mapping[str, int | None] = field(default_factory=dict)
    robot: RobotRef | None = None
    notes: tuple[str, ...] = field(default=(), compare=False)
    timing: Timing | None = None
    modifiers: tuple[Modifier, ...] = ()
    layers: tuple[Layer, ...] = ()
    layer_joints: tuple[str, ...] = ()
    keyed_from: KeyedFrom | None = field(default=None, compare=False, repr=False)

    @property
    def file(self) -> str:
        """The file as messages name it: the path as given, or ``demo.yaml (bundled)`` for a bundled example
        (found once: every violation's line names it)."""
        name = self.__dict__.get("_file")
        if name is None:
            name = self.__dict__["_file"] = shown(self.source)
        return name

    @property
    def driven_joints(self) -> tuple[str, ...]:
        """Every joint the compiled motion drives: ``joints``, then ``layer_joints``."""
        return self.joints + self.layer_joints

    def key_path(self, i: int) -> tuple:
        """Where keyframe ``i`` is in the file: ``("keyframes", j)``, or ``("keyframes", j, "anticipate")`` for
        the key the ``anticipate`` of file key j inserts (in a keyed animation)."""
        return self.keyed_from.paths[i] if self.keyed_from is not None else ("keyframes", i)

    def first_use(self, joint: str) -> tuple[str, str, int | None, int | None]:
        """Where ``joint`` is first named: (file, path, line, column) of a key's pose entry, else a rotation's
        joints, else (for a joint only a clip layer animates) where the clip's file names it."""
        for i, key in enumerate(self.keyframes):
            if joint in key.pose:
                line, column = key.pose_marks.get(joint, (key.line, key.column))
                return self.file, f"keyframes[{i}].pose.{joint}", line, column
        for r in self.rotations:
            if joint in r.joints:
                k = r.joints.index(joint)
                line, column = r.joint_marks[k] if r.joint_marks else (r.line, r.column)
                return self.file, f"rotations.{r.name}.joints[{k}]", line, column
        for layer in self.layers:
            clip = getattr(layer, "clip", None)
            if clip is not None and joint in layer.joints:
                return clip.first_use(joint)
        return self.file, "joints", None, None

    def method(self, joint: str) -> MethodSpec:
        """The default method of ``joint``'s track: its own, else the file's."""
        return self.joint_interpolation.get(joint, self.interpolation)

    @property
    def track_joints(self) -> tuple[str, ...]:
        """Joints keyed in ``keyframes`` (not by a rotation), in output order (``layer_joints`` are not in
        ``joints``)."""
        driven = {j for r in self.rotations for j in r.joints}
        return tuple(j for j in self.joints if j not in driven)

    def tracks(self) -> tuple[Track, ...]:
        """One :class:`Track` per joint of :attr:`track_joints`, in that order (made once)."""
        cached = self.__dict__.get("_tracks")
        if cached is None:
            cached = self.__dict__["_tracks"] = _tracks(self)
        return cached

    def key_of(self, joint: str, t: float) -> Keyframe | RotationKey | None:
        """The key of ``joint``'s track (or of the rotation channel that drives it) at or last before time
        ``t``, the first key when ``t`` is earlier: where the segment that holds ``t`` starts (the last key
        at and after the track's end). None for a joint the animation does not key."""
        index = self.__dict__.get("_keys_of")
        if index is None:
            index = {tr.joint: (tr.times, tr.keys) for tr in self.tracks()}
            for r in self.rotations:
                times = tuple(k.t for k in r.keys)
                index.update((j, (times, r.keys)) for j in r.joints)
            self.__dict__["_keys_of"] = index
        if joint not in index:
            return None
        times, keys = index[joint]
        return keys[max(bisect.bisect_right(times, t) - 1, 0)]

    @property
    def duration(self) -> float:
        """Time of the last key of any track or channel (s)."""
        return self.span[1]

    @property
    def span(self) -> tuple[float, float]:
        """(first, last) key time of any track or channel (s): where the animation starts and ends."""
        lists: list[tuple[Keyframe, ...] | tuple[RotationKey, ...]] = [self.keyframes]
        lists += [r.keys for r in self.rotations]
        ends = [t for keys in lists if keys for t in (keys[0].t, keys[-1].t)]
        return min(ends), max(ends)


def _tracks(anim: Animation) -> tuple[Track, ...]:
    """The tracks, gathered column by column: C-level passes over the keys, not one Python step per key."""
    every, joints = anim.keyframes, anim.track_joints
    checked = anim.__dict__.get("_columns")
    if checked is not None and set(checked[2]) == set(joints) and len(checked[0]) == len(every):
        return _tracks_of_columns(anim, *checked)
    poses = list(map(attrgetter("pose"), every))
    every_time = tuple(map(attrgetter("t"), every))
    columns: dict[str, tuple[float, ...]] = {}
    if len(joints) > 1 and sum(map(len, poses)) == len(every) * len(joints):  # every key poses every joint
        columns = dict(zip(joints, zip(*map(itemgetter(*joints), poses))))
    with_methods = any(map(attrgetter("interpolation"), every))
    with_tangents = any(map(attrgetter("tangent"), every))
    with_eases = any(map(attrgetter("ease"), every))
    out = []
    for joint in joints:
        method = anim.method(joint)
        if joint in columns:
            keys, times, values = every, every_time, columns[joint]
        else:
            keys = tuple(k for k in every if joint in k.pose)
            times = every_time if len(keys) == len(every) else tuple(map(attrgetter("t"), keys))
            values = tuple(map(itemgetter(joint), map(attrgetter("pose"), keys)))
        n = len(keys)
        out.append(Track(
            joint=joint,
            method=method,
            times=times,
            values=values,
            segments=(tuple(k.interpolation.get(joint, method) for k in keys[:-1]) if with_methods
                      else (method,) * max(n - 1, 0)),
            tangents=tuple(k.tangent.get(joint) for k in keys) if with_tangents else (None,) * n,
            eases=tuple(k.ease.get(joint) for k in keys) if with_eases else (None,) * n,
            keys=keys,
        ))
    return tuple(out)


def _tracks_of_columns(anim: Animation, t: np.ndarray, values: np.ndarray, names: tuple) -> tuple[Track, ...]:
    """The tracks of an animation whose keys are all plain and pose every joint, from the arrays its keys
    were checked with (times (n,), values (n, joints) in the order ``names``). Each track keeps its arrays
    (``__dict__["_arrays"]``: x, y read-only) for compilation."""
    every, n = anim.keyframes, len(anim.keyframes)
    times = tuple(t.tolist())
    t.flags.writeable = False
    out = []
    for joint in anim.track_joints:
        method = anim.method(joint)
        y = np.ascontiguousarray(values[:, names.index(joint)])
        y.flags.writeable = False
        track = Track(joint=joint, method=method, times=times, values=tuple(y.tolist()),
                      segments=(method,) * max(n - 1, 0), tangents=(None,) * n, eases=(None,) * n, keys=every)
        track.__dict__["_arrays"] = (t, y)
        out.append(track)
    return tuple(out)


def load_animation(path: str | Path) -> Animation:
    """Read and validate an animation file (YAML, or JSON by the .json extension).

    Raises:
        UserError: at the first problem, with file, line, column, the field's path and what was expected.
    """
    return parse_animation(load_document(path), Path(path))


def parse_animation_text(text: str, path: str | Path) -> Animation:
    """:func:`load_animation` for the text of an animation file ``path`` (an edit not yet written)."""
    return parse_animation(parse_document(text, shown(path), as_json=str(path).lower().endswith(".json")),
                           Path(path))


_TOP = ("name", "robot", "units", "interpolation", "joints", "keyframes", "rotations", "timing", "modifiers",
        "layers")
_KEY = ("t", "pose", "ease", "interpolation", "tangent", "anticipate")
_ROTATION = ("joints", "order", "interpolation", "keys")
_ROTATION_KEY = ("t", "quat", "euler", "ease")


def parse_animation(root: Field, source: Path, within: tuple[Path, ...] = ()) -> Animation:
    """Validate a loaded document (see :func:`controller.source.load_document`) as an animation.

    ``within``: the files (resolved) whose clip layers are loading this one, outermost first.
    """
    top = root.mapping(_TOP)
    name = top["name"].string() if "name" in top else source.stem
    robot = _parse_robot(top["robot"], source) if "robot" in top else None
    units = cast(Units, top["units"].choice(UNITS, "units")) if "units" in top else "deg"
    default = parse_method(top["interpolation"]) if "interpolation" in top else MethodSpec(DEFAULT_METHOD,
                                                                                          _defaults(DEFAULT_METHOD))
    listed, joint_methods = _parse_joints(top["joints"]) if "joints" in top else (None, {})
    rotations = _parse_rotations(top["rotations"]) if "rotations" in top else ()
    rotation_of = {j: r for r in rotations for j in r.joints}

    if "keyframes" not in top and not rotations:
        raise root.error("missing required field 'keyframes'")
    keys, method_fields, first_seen, columns = _parse_keyframes(
        top.get("keyframes"), 0 if rotations else 1, listed, rotation_of, top.get("joints"))

    if listed is not None:
        for joint in listed:
            if joint in rotation_of:
                if joint in joint_methods:
                    raise joint_methods[joint][1].error(
                        f"joint {joint!r} is driven by rotation {rotation_of[joint].name!r}; "
                        "its interpolation is the rotation's")
        # A listed joint that no key sets (the docs' example has some) is not animated: it holds
        # whatever pose the robot has, and `bake` leaves it out. Compilation notes it.
        unkeyed = tuple(j for j in listed if j not in first_seen and j not in rotation_of)
        order = [j for j in listed if j not in unkeyed]
    else:
        order, unkeyed = list(first_seen), ()
    order += [j for r in rotations for j in r.joints if j not in order]

    joint_sets = Joints(tuple(j for j in order if j not in rotation_of), rotation_of)
    timing = parse_timing(top["timing"]) if "timing" in top else None
    if timing is not None:
        check_timing(timing, [k.t for k in keys] + [k.t for r in rotations for k in r.keys], MAX_TIME, source)
    modifiers = parse_modifiers(top["modifiers"], joint_sets) if "modifiers" in top else ()
    layers, layer_joints = (parse_layers(top["layers"], joint_sets, source, units, (*within, source.resolve()),
                                         load_clip) if "layers" in top else ((), ()))

    anim = Animation(name=name, units=units, interpolation=default, joints=tuple(order),
                     joint_interpolation={j: spec for j, (spec, _) in joint_methods.items()},
                     keyframes=tuple(keys), rotations=rotations, source=source,
                     unkeyed=Lines({j: listed[j].where() for j in unkeyed}) if listed is not None else {}, robot=robot,
                     timing=timing, modifiers=modifiers, layers=layers, layer_joints=layer_joints)
    if columns is not None:
        anim.__dict__["_columns"] = columns   # private: what _tracks gathers, already gathered
    _check_tracks(anim, top["keyframes"] if keys else None, method_fields)
    return anim


def _parse_robot(f: Field, source: Path) -> RobotRef:
    """``robot:``: a bundled robot's name or a robot config's path relative to the animation file."""
    if not isinstance(f.value, str) or not f.value.strip():
        raise f.expected("a bundled robot's name or a robot config file's path (relative to this file)")
    text = f.value
    found = find_robot(text, source.parent)
    if found is None:
        names = bundled_robots()
        if Path(text).suffix or "/" in text or "\\" in text:          # written as a path
            raise f.error(f"no such file: {text} (a path is relative to this file's folder); expected a robot "
                          f"config file or a bundled robot: {', '.join(names)}")
        raise f.error(f"{text!r}: no such file next to this animation, and not a bundled robot"
                      f"{suggest(text, names)}; bundled robots: {', '.join(names)}")
    return placed(RobotRef(text, found), f.where())


def load_clip(f: Field, path: Path, within: tuple[Path, ...]) -> Animation:
    """The animation a clip layer names (``f``: its ``clip`` field), loaded; ``within``: the files including it,
    this one last. A clip that is one of them, or a missing file, is an error at ``f``."""
    resolved = path.resolve()
    if resolved in within:
        chain_ = " -> ".join(p.name for p in (*within[within.index(resolved):], resolved))
        raise f.error(f"clip {f.value!r} includes itself ({chain_}); a clip cannot layer the animation it is in")
    if not path.is_file():
        raise f.error(f"clip file {f.value!r} not found (looked for {path})")
    return parse_animation(load_document(path), path, within)


def _parse_keyframes(f: Field | None, min_length: int, listed: Mapping[str, Field] | None,
                     rotation_of: Mapping[str, Rotation], joints_field: Field | None
                     ) -> tuple[list[Keyframe], dict[int, dict[str, Field]], dict[str, int],
                                tuple[np.ndarray, np.ndarray, tuple] | None]:
    """The keyframes, the fields of the methods that keys set (key index -> joint -> field), for each
    joint the index of the first key that poses it (in order of appearance), and the keys as columns
    (times (n,), values (n, joints), joints) when no key sets more than ``t`` and ``pose`` and all pose
    the same joints (see :func:`_tracks_of_columns`). See :class:`_Keyframes`."""
    if f is None:
        return [], {}, {}, None
    return _Keyframes(f, min_length, listed, rotation_of, joints_field).read()


_NUMBER_TYPES = frozenset((int, float))
_EXTRAS = frozenset(_KEY) - {"t", "pose"}


class _Keyframes:
    """The keyframes list being read, every rule checked over all keys at once.

    Each rule runs over the keys as arrays (times, pose values) or once per distinct set of keys (a key's
    fields, a pose's joints); a key's ease, interpolation and tangent are read Field by Field, for the keys
    that have them. The error raised is the one at the first key that breaks a rule, for the first rule
    it breaks in the order a key is read (its fields, ``t``, ``pose``, the pose's values, ease,
    interpolation, tangent, the pose's joints against ``joints:`` and the rotations); a message is made
    only for the key it is about, so its line is found only then.
    """

    def __init__(self, f: Field, min_length: int, listed: Mapping[str, Field] | None,
                 rotation_of: Mapping[str, Rotation], joints_field: Field | None):
        self.f, self.listed, self.rotation_of, self.joints_field = f, listed, rotation_of, joints_field
        self.n = f.length(min_length)
        self.items: list = f.value
        self.limit = self.n                      # the keys before it break no rule found so far
        self.error: UserError | None = None      # the one at key ``limit``
        self.joint_error: tuple[int, UserError] | None = None   # the first key whose pose names a joint wrongly

    def problem(self, i: int, error: UserError | Callable[[], object]) -> None:
        """Key ``i`` breaks a rule: its error, or a check that raises (or makes) it, run only if no earlier key
        breaks one; kept then."""
        if i < self.limit:
            self.limit, self.error = i, error if isinstance(error, UserError) else _error_of(error)

    def key(self, i: int) -> Field:
        return self.f.item(i)

    def read(self) -> tuple[list[Keyframe], dict[int, dict[str, Field]], dict[str, int],
                            tuple[np.ndarray, np.ndarray, tuple] | None]:
        with_extras = self.check_fields()
        times = self.check_times()
        poses = list(map(itemgetter("pose"), self.items[:self.limit]))
        pose_sets = self.check_poses(poses)
        values, value_types = self.check_values(poses[:self.limit])
        extras = self.read_extras(with_extras)
        if self.joint_error is not None and self.joint_error[0] < self.limit:
            raise self.joint_error[1]
        if self.error is not None:
            raise self.error
        return self.keys(times, poses, extras, value_types), {i: e[3] for i, e in extras.items() if e[3]}, \
            self.first_seen(pose_sets), self.columns(times, values, pose_sets, extras)

    def check_fields(self) -> list[int]:
        """Each key is a mapping of known fields with ``t`` and ``pose``; returns the keys with more fields."""
        items = self.items
        if not set(map(type, items)) <= {dict}:
            i = next(i for i, v in enumerate(items) if type(v) is not dict)
            self.problem(i, lambda: self.key(i).mapping())
        field_sets = list(map(tuple, items[:self.limit]))
        distinct = dict.fromkeys(field_sets)
        for fields in distinct:
            i = field_sets.index(fields)
            try:
                self.key(i).mapping(_KEY, required=("t", "pose"))
            except UserError as e:
                self.problem(i, e)
        more = {fields for fields in distinct if not _EXTRAS.isdisjoint(fields)}
        return [i for i, fields in enumerate(field_sets) if fields in more] if more else []

    def check_times(self) -> np.ndarray:
        """Every key's time is a number from 0 to MAX_TIME, after the previous key's; returns them (s)."""
        times = list(map(itemgetter("t"), self.items[:self.limit]))
        t, bad, _ = _finite_numbers(times)
        if bad < len(times):
            self.problem(bad, lambda: _parse_time(self.key(bad).mapping()["t"]))
        outside = np.flatnonzero((t < 0) | (t > MAX_TIME))
        if outside.size:
            i = int(outside[0])
            self.problem(i, lambda: _parse_time(self.key(i).mapping()["t"]))
        back = np.flatnonzero(t[1:] <= t[:-1])
        if back.size:
            i = int(back[0]) + 1
            self.problem(i, lambda: self.key(i).mapping()["t"].error(
                f"time {t[i]:g} s is not after the previous key's {t[i - 1]:g} s ({self.key(i - 1).path}, "
                f"line {self.key(i - 1).line}); key times must strictly increase"))
        return t

    def check_poses(self, poses: list) -> dict[tuple, int]:
        """Each pose is a mapping of at least one joint, names as keys, each joint keyed in poses (not by a
        rotation) and, with a ``joints:`` list, listed there; returns each distinct set of joints (in file
        order) -> the first key posing it."""
        if not set(map(type, poses)) <= {dict}:
            i = next(i for i, v in enumerate(poses) if type(v) is not dict)
            self.problem(i, lambda: self.key(i).mapping()["pose"].mapping())
        joint_sets = list(map(tuple, poses[:self.limit]))
        firsts = {names: joint_sets.index(names) for names in dict.fromkeys(joint_sets)}
        for i in firsts.values():
            pf = self.key(i).mapping()["pose"]
            try:
                entries = pf.mapping()
                if not entries:
                    raise pf.expected("a mapping joint -> value with at least one joint")
            except UserError as e:
                self.problem(i, e)
                continue
            for joint, jf in entries.items():
                error = _joint_error(jf, joint, self.listed, self.rotation_of, self.joints_field)
                if error is not None and (self.joint_error is None or i < self.joint_error[0]):
                    self.joint_error = (i, error)
        return firsts

    def check_values(self, poses: list) -> tuple[np.ndarray, set[type]]:
        """Every pose value is a finite number; returns them all, key by key, and their types."""
        values = list(chain.from_iterable(map(dict.values, poses)))
        flat, bad, types = _finite_numbers(values)
        if bad < len(values):
            i = int(np.searchsorted(np.cumsum(list(map(len, poses))), bad, side="right"))
            self.problem(i, lambda: [pf.number() for pf in self.key(i).mapping()["pose"].mapping().values()])
        return flat, types

    def read_extras(self, keys: list[int]) -> dict[int, tuple[dict, dict, dict, dict[str, Field], Anticipate | None]]:
        """The ease, interpolation and tangent (and method fields) of the given keys, read Field by Field up
        to the first key that breaks a rule (an error in them is the first)."""
        last = self.joint_error[0] if self.joint_error is not None else self.n   # its extras come first
        out = {}
        for i in keys:
            if i >= self.limit or i > last:
                break
            kf = self.key(i)
            out[i] = _parse_key(kf.mapping(), self.items[i]["pose"], kf.path)
        return out

    def keys(self, times: np.ndarray, poses: list, extras: dict[int, tuple], value_types: set[type]
             ) -> list[Keyframe]:
        where = self.f.where()
        if int in value_types:
            poses = [dict(zip(p, map(float, p.values()))) for p in poses]
        t = times.tolist()
        keys = list(map(Keyframe.read, t, poses, zip(repeat(where), range(self.n))))
        for i, (ease, interpolation, tangent, _, anticipate) in extras.items():
            keys[i] = Keyframe.read(t[i], poses[i], (where, i), ease, interpolation, tangent, anticipate)
        return keys

    def first_seen(self, pose_sets: dict[tuple, int]) -> dict[str, int]:
        out: dict[str, int] = {}
        for names, i in pose_sets.items():     # in order of first appearance
            for joint in names:
                out.setdefault(joint, i)
        return out

    def columns(self, times: np.ndarray, values: np.ndarray, pose_sets: dict[tuple, int], extras: dict
                ) -> tuple[np.ndarray, np.ndarray, tuple] | None:
        if len(pose_sets) != 1 or extras:
            return None
        names = next(iter(pose_sets))
        return times, values.reshape(self.n, len(names)), names


def _finite_numbers(values: list) -> tuple[np.ndarray, int, set[type]]:
    """``values`` as floats up to the first that is not a finite number (an int or float, not a boolean), the
    index of that one (``len(values)`` if none), and the values' types."""
    types = set(map(type, values))
    if types <= _NUMBER_TYPES:
        try:
            x = np.array(values, dtype=float)
        except OverflowError:                # an integer beyond the floats
            pass
        else:
            bad = np.flatnonzero(~np.isfinite(x))
            return (x[:bad[0]], int(bad[0]), types) if bad.size else (x, len(values), types)
    first = next(i for i, v in enumerate(values) if not _finite_number(v))
    return np.array(values[:first], dtype=float), first, types


def _finite_number(v: object) -> bool:
    if type(v) not in _NUMBER_TYPES:
        return False
    try:
        return math.isfinite(v)  # type: ignore[arg-type]
    except OverflowError:
        return False


def _error_of(check: Callable[[], object]) -> UserError:
    """The UserError that ``check`` raises or returns: the check of one value that the arrays found to break
    a rule, run for its message."""
    try:
        made = check()
    except UserError as e:
        return e
    if isinstance(made, UserError):
        return made
    raise AssertionError("a rule the keyframes broke in arrays passed for its message")


def _joint_error(pf: Field, joint: str, listed: Mapping[str, Field] | None, rotation_of: Mapping[str, Rotation],
                 joints_field: Field | None) -> UserError | None:
    """The error for a pose's ``joint`` that a rotation drives, or that the ``joints:`` list lacks; else None."""
    if joint in rotation_of:
        r = rotation_of[joint]
        return pf.error(f"joint {joint!r} is driven by rotation {r.name!r} (line {r.line}); "
                        "a joint is keyed either in poses or by one rotation", at_key=True)
    if listed is not None and joint not in listed:
        return pf.error(f"joint {joint!r} is not in the file's joints list "
                        f"(line {joints_field.line if joints_field is not None else None})"
                        f"{suggest(joint, listed)}; list it there or fix the name", at_key=True)
    return None


def _defaults(method: str) -> dict[str, float | str]:
    return {k: o.default for k, o in METHODS[method].items()}


def parse_method(f: Field, on_key: bool = False) -> MethodSpec:
    """A method: a name (``pchip``) or a mapping ``{method: NAME, option: value, ...}``.

    ``on_key``: the method is set on a key, where whole-track methods are not allowed.
    """
    if isinstance(f.value, str):
        name_field, option_fields = f, {}
    elif isinstance(f.value, dict):
        entries = f.mapping(required=("method",))
        name_field = entries.pop("method")
        option_fields = entries
    else:
        raise f.expected("a method name or a mapping {method: NAME, option: value}")
    name = name_field.choice(list(METHODS), "method")
    if on_key and name in WHOLE_TRACK_METHODS:
        raise name_field.error(f"{name} is a whole-track method: set it in the file's or the joint's "
                               "interpolation, not on a key")
    allowed = METHODS[name]
    options = _defaults(name)
    for key, of in option_fields.items():
        if key not in allowed:
            if not allowed:
                raise of.error(f"{name} takes no options", at_key=True)
            raise of.error(unknown(f"option of {name}", key, list(allowed)), at_key=True)
        spec = allowed[key]
        if spec.choices:
            options[key] = of.choice(spec.choices, key)
        else:
            options[key] = of.number(spec.minimum, spec.maximum)
    return placed(MethodSpec(name, options), f.where())


EASE_FIELDS = ("type", "curve")


def parse_ease(f: Field) -> Ease:
    """``in`` | ``out`` | ``in_out``, or ``{type: ..., curve: ...}`` (curve default :data:`DEFAULT_EASE_CURVE`)."""
    if isinstance(f.value, dict):
        entries = f.mapping(EASE_FIELDS, required=("type",))
        kind = entries["type"].choice(EASE_TYPES, "ease type")
        curve = entries["curve"].choice(EASE_CURVES, "ease curve") if "curve" in entries else DEFAULT_EASE_CURVE
        return placed(Ease(cast(EaseType, kind), curve), f.where())
    if isinstance(f.value, str):
        return placed(Ease(cast(EaseType, f.choice(EASE_TYPES, "ease type")), DEFAULT_EASE_CURVE), f.where())
    raise f.expected(f"one of {', '.join(EASE_TYPES)} or a mapping {{type: ..., curve: ...}}")


def parse_key_ease(f: Field, pose: Mapping[str, float]) -> dict[str, Ease]:
    """A keyframe's ``ease``: one ease (:func:`parse_ease`) for every joint of ``pose``, or a mapping
    joint -> ease for some of them.

    A mapping is one ease when its keys are among ``type`` and ``curve``, per joint when none is; a mapping
    that mixes them, or names a joint the key does not pose, is an error at that key with the closest name.
    """
    if not isinstance(f.value, dict):
        one = parse_ease(f)
        return {j: one for j in pose}
    if not f.value:
        raise f.error(f"expected one of {', '.join(EASE_TYPES)}, a mapping {{type: ..., curve: ...}} or a "
                      "mapping joint -> ease, got an empty mapping")
    if any(k in EASE_FIELDS for k in f.value):        # one ease: {type: ..., curve: ...}
        entries = f.mapping()
        posed = [k for k in f.value if k not in EASE_FIELDS and k in pose]
        if posed:
            raise entries[posed[0]].error(
                f"an ease is either one for the key ({{type: ..., curve: ...}}) or one per joint ({{joint: ease, "
                f"...}}), not both: {posed[0]!r} is a joint, {', '.join(k for k in f.value if k in EASE_FIELDS)} "
                "a field of an ease", at_key=True)
        one = parse_ease(f)
        return {j: one for j in pose}
    entries = f.mapping()
    eases = {}
    for joint, ef in entries.items():
        if joint not in pose:
            raise ef.error(f"{joint!r} is neither a joint this key poses ({', '.join(pose)}) nor a field of an "
                           f"ease ({', '.join(EASE_FIELDS)}){suggest(joint, [*pose, *EASE_FIELDS])}; a key's "
                           "ease per joint names joints of its pose", at_key=True)
        eases[joint] = parse_ease(ef)
    return eases


def _parse_joints(f: Field) -> tuple[dict[str, Field], dict[str, tuple[MethodSpec, Field]]]:
    """``joints:`` as a list of names or a mapping name -> {interpolation: ...}.

    Returns (name -> its field, name -> (its own method, the method's field)).
    """
    listed: dict[str, Field] = {}
    methods: dict[str, tuple[MethodSpec, Field]] = {}
    if isinstance(f.value, list):
        for item in f.sequence(min_length=1):
            joint = item.name()
            if joint in listed:
                raise item.error(f"joint {joint!r} is listed twice (first at line {listed[joint].line})")
            listed[joint] = item
    elif isinstance(f.value, dict):
        entries = f.mapping()
        if not entries:
            raise f.expected("at least one joint")
        for joint, jf in entries.items():
            listed[joint] = jf
            if jf.value is None:
                continue
            settings = jf.mapping(("interpolation",))
            if "interpolation" in settings:
                methods[joint] = (parse_method(settings["interpolation"]), settings["interpolation"])
    else:
        raise f.expected("a list of joint names or a mapping joint -> {interpolation: ...}")
    return listed, methods


def _parse_time(f: Field) -> float:
    t = f.number()
    if not 0 <= t <= MAX_TIME:
        raise f.expected(f"a time from 0 to {MAX_TIME:g} s")
    return t


def _parse_key(entries: dict[str, Field], pose: Mapping[str, float], path: str
               ) -> tuple[dict[str, Ease], dict[str, MethodSpec], dict[str, Tangent], dict[str, Field],
                          Anticipate | None]:
    """A keyframe's ease, interpolation and tangent (its ``entries``, ``pose`` already read), the field of each
    joint's method (joint -> field), and its ``anticipate`` (the key at ``path``)."""
    ease = parse_key_ease(entries["ease"], pose) if "ease" in entries else {}

    interpolation: dict[str, MethodSpec] = {}
    method_fields: dict[str, Field] = {}
    if "interpolation" in entries:
        f = entries["interpolation"]
        if isinstance(f.value, str) or (isinstance(f.value, dict) and "method" in f.value):
            spec = parse_method(f, on_key=True)
            interpolation = {j: spec for j in pose}
            method_fields = {j: f for j in pose}
        elif isinstance(f.value, dict):
            for joint, mf in f.mapping().items():
                _require_posed(mf, joint, pose, "interpolation")
                interpolation[joint] = parse_method(mf, on_key=True)
                method_fields[joint] = mf
        else:
            raise f.expected("a method for every joint of the key, or a mapping joint -> method")

    tangent: dict[str, Tangent] = {}
    if "tangent" in entries:
        for joint, tf in entries["tangent"].mapping().items():
            _require_posed(tf, joint, pose, "tangent")
            tangent[joint] = parse_tangent(tf)
    anticipate = parse_anticipate(entries["anticipate"], path) if "anticipate" in entries else None
    return ease, interpolation, tangent, method_fields, anticipate


def parse_tangent(f: Field) -> Tangent:
    """A key's tangent for one joint: a slope (units/s), or ``[in, out]`` (a broken tangent: the slope arriving
    at the key and the slope leaving it)."""
    if isinstance(f.value, list):
        slopes = _numbers(f, 2, "a slope (units/s) or a broken tangent [in, out]")
        return slopes[0], slopes[1]
    if isinstance(f.value, bool) or not isinstance(f.value, (int, float)):
        raise f.expected("a slope (units/s) or a broken tangent [in, out]")
    return f.number()


def _require_posed(f: Field, joint: str, pose: Mapping[str, float], what: str) -> None:
    if joint not in pose:
        raise f.error(f"joint {joint!r} has no value in this key's pose; a key's {what} applies to the "
                      "segment of that joint's track that starts at the key", at_key=True)


def _check_tracks(anim: Animation, keys_field: Field | None, method_fields: dict[int, dict[str, Field]]) -> None:
    """Cross-key rules: no key overrides a whole-track method; periodic splines end where they start."""
    for fields in method_fields.values():   # in key order
        for joint, mf in fields.items():
            own = anim.method(joint)
            if own.whole_track:
                where = f"line {own.line}" if own.line else "the default"
                raise mf.error(f"joint {joint!r} uses {own.name} ({where}), a whole-track method; "
                               "a key cannot override one of its segments")
    for joint in anim.track_joints:
        method = anim.method(joint)
        if method.name == "cubic_spline" and method.options["boundary"] == "periodic":
            posed = [i for i, k in enumerate(anim.keyframes) if joint in k.pose]
            first, last = (anim.keyframes[posed[i]].pose[joint] for i in (0, -1))
            if len(posed) < 2 or not math.isclose(first, last, rel_tol=1e-12, abs_tol=1e-9):
                assert keys_field is not None  # a track has keys
                value = keys_field.item(posed[-1]).mapping()["pose"].mapping()[joint]
                raise value.error(
                    f"a periodic cubic_spline needs at least two keys and the last value equal to the first "
                    f"({first:g} at line {anim.keyframes[posed[0]].line}), got {last:g}")


def _parse_rotations(f: Field) -> tuple[Rotation, ...]:
    rotations: list[Rotation] = []
    owner: dict[str, Rotation] = {}
    for name, rf in f.mapping().items():
        entries = rf.mapping(_ROTATION, required=("joints", "order", "keys"))
        joint_fields = entries["joints"].sequence()
        if len(joint_fields) != 3:
            raise entries["joints"].error(f"expected a list of 3 joint names, got {len(joint_fields)} items")
        joints = tuple(j.name() for j in joint_fields)
        for j, jf in zip(joints, joint_fields):
            if joints.count(j) > 1:
                raise jf.error(f"joint {j!r} appears twice; a rotation needs three distinct joints")
            if j in owner:
                raise jf.error(f"joint {j!r} is already driven by rotation {owner[j].name!r} "
                               f"(line {owner[j].line}); a joint belongs to one rotation at most")
        order = parse_order(entries["order"])
        method = entries["interpolation"].choice(ROTATION_METHODS, "rotation interpolation") \
            if "interpolation" in entries else "slerp"
        keys: list[RotationKey] = []
        key_fields = entries["keys"].sequence(min_length=1)
        for i, kf in enumerate(key_fields):
            key = _parse_rotation_key(kf)
            if keys and key.t <= keys[-1].t:
                raise kf.mapping()["t"].error(
                    f"time {key.t:g} s is not after the previous key's {keys[-1].t:g} s ({key_fields[i - 1].path}, "
                    f"line {keys[-1].line}); key times must strictly increase")
            keys.append(key)
        rotation = placed(Rotation(name, cast(tuple[str, str, str], joints), order, cast(RotationMethod, method),
                                   tuple(keys)), rf.where(at_key=True))
        owner.update((j, rotation) for j in joints)
        rotations.append(rotation)
    return tuple(rotations)


def parse_order(f: Field) -> str:
    """A rotation channel's ``order``: an Euler sequence in scipy's convention (e.g. ``ZYX``)."""
    order = f.value
    ok = (isinstance(order, str) and len(order) == 3
          and (set(order) <= set("xyz") or set(order) <= set("XYZ"))
          and order[0] != order[1] and order[1] != order[2])
    if not ok:
        raise f.expected("an Euler sequence of 3 axes, all of XYZ (intrinsic) or all of xyz (extrinsic), "
                         "no axis twice in a row, e.g. ZYX")
    return order


def _parse_rotation_key(kf: Field) -> RotationKey:
    entries = kf.mapping(_ROTATION_KEY, required=("t",))
    t = _parse_time(entries["t"])
    if ("quat" in entries) == ("euler" in entries):
        raise kf.error("expected exactly one of 'quat' [w, x, y, z] and 'euler' [a, b, c]"
                       + (", got both" if "quat" in entries else ""))
    ease = parse_ease(entries["ease"]) if "ease" in entries else None
    if "quat" in entries:
        q = _numbers(entries["quat"], 4, "a quaternion [w, x, y, z]")
        norm = math.hypot(*q)   # no overflow for huge components
        if not norm > 1e-9:
            raise entries["quat"].error("the quaternion has zero length; expected [w, x, y, z] with w = 1 "
                                        "for no rotation")
        quat = cast(tuple[float, float, float, float], tuple(c / norm for c in q))
        return placed(RotationKey(t, quat=quat, ease=ease), kf.where())
    e = _numbers(entries["euler"], 3, "three Euler angles [a, b, c]")
    return placed(RotationKey(t, euler=cast(tuple[float, float, float], tuple(e)), ease=ease), kf.where())


def _numbers(f: Field, n: int, what: str) -> list[float]:
    if not isinstance(f.value, list) or len(f.value) != n:
        got = f"{len(f.value)} items" if isinstance(f.value, list) else describe(f.value)
        raise f.error(f"expected {what}, got {got}")
    return [item.number() for item in f.sequence()]

