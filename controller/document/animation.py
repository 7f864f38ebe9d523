"""The animation document (README, "Animation files"): parsed and validated into frozen dataclasses.

No curves are built here (that is :mod:`controller.motion`); this module only guarantees that what it
returns is well-formed: times finite and strictly increasing, poses numeric, methods and options known,
every joint keyed, rotation channels disjoint from joint tracks. Every object keeps the ``line`` and
``column`` (1-based) where the user wrote it, so later stages can raise a :class:`UserError` at it.

All values are in the file's ``units`` (``deg`` or ``rad``; slide joints are metres either way), times
in seconds, tangents in units per second. Rules beyond the file format's outline (README, "Further rules"):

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
from itertools import chain
from operator import attrgetter, itemgetter
from pathlib import Path
from typing import Literal, Mapping, cast

import numpy as np

import servotween.interp as curve

from servotween.controller.terms import UNITS, Units

from .bundled import bundled_robots, find_robot, shown
from .principles import (Anticipate, Joints, Layer, Modifier, Timing, check_timing, parse_anticipate,
                         parse_layers, parse_modifiers, parse_timing)
from .source import (Field, MarkedDict, describe, gc_paused, is_name, load_document, parse_document, suggest,
                     unknown)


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
class MethodSpec:
    """An interpolation method with all its options filled in (defaults included).

    Attributes:
        name: one of :data:`METHODS`.
        options: option name -> value (float for numbers, str for choices); every option of the method.
        line, column: where it was written (None for the built-in default).
    """

    name: str
    options: Mapping[str, float | str] = field(default_factory=dict)
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)

    def __hash__(self) -> int:
        return hash((self.name, tuple(sorted(self.options.items()))))

    @property
    def whole_track(self) -> bool:
        return self.name in WHOLE_TRACK_METHODS


@dataclass(frozen=True)
class Ease:
    """Slow-in/slow-out at a key: the motion arrives at (``in``), leaves (``out``) or both (``in_out``) with
    zero velocity, following ``curve`` (one of :data:`EASE_CURVES`)."""

    type: EaseType
    curve: str = DEFAULT_EASE_CURVE
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Keyframe:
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
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)
    pose_marks: Mapping[str, tuple[int, int]] = field(default_factory=dict, compare=False)
    anticipate: Anticipate | None = None

    @classmethod
    def plain(cls, t: float, pose: dict[str, float], line: int | None, column: int | None,
              pose_marks: Mapping[str, tuple[int, int]]) -> Keyframe:
        """``Keyframe(t, pose, {}, {}, {}, line, column, pose_marks)`` without the dataclass's per-field
        setattr (a third of the time of reading a long recorded file): the same object, field for field."""
        key = object.__new__(cls)
        key.__dict__.update({"t": t, "pose": pose, "ease": {}, "interpolation": {}, "tangent": {}, "line": line,
                             "column": column, "pose_marks": pose_marks, "anticipate": None})
        return key


@dataclass(frozen=True)
class RotationKey:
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
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Rotation:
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

    name: str
    joints: tuple[str, str, str]
    order: str
    interpolation: RotationMethod
    keys: tuple[RotationKey, ...]
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)
    joint_marks: tuple[tuple[int, int], ...] = field(default=(), compare=False)


@dataclass(frozen=True)
class RobotRef:
    """``robot:``: the robot an animation is written for, played and checked on when no ``--robot`` is given.

    Attributes:
        text: as written: a bundled robot's name (``head``) or a robot config's path relative to the file.
        path: the robot config it names (a file wins over a bundled name, as for ``--robot``).
        line, column: where it is written.
    """

    text: str
    path: Path
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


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
    with gc_paused():  # the document and the keys: one pause, at most one collection after
        return parse_animation(load_document(path), Path(path))


def parse_animation_text(text: str, path: str | Path) -> Animation:
    """:func:`load_animation` for the text of an animation file ``path`` (an edit not yet written)."""
    with gc_paused():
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
    units = top["units"].choice(UNITS, "units") if "units" in top else "deg"
    default = parse_method(top["interpolation"]) if "interpolation" in top else MethodSpec(DEFAULT_METHOD,
                                                                                          _defaults(DEFAULT_METHOD))
    listed, joint_methods = _parse_joints(top["joints"]) if "joints" in top else (None, {})
    rotations = _parse_rotations(top["rotations"]) if "rotations" in top else ()
    rotation_of = {j: r for r in rotations for j in r.joints}

    if "keyframes" not in top and not rotations:
        raise root.error("missing required field 'keyframes'")
    with gc_paused():
        keys, method_fields, first_seen, columns = _parse_keyframes(
            top.get("keyframes"), 0 if rotations else 1, listed, rotation_of, top.get("joints"))

    if listed is not None:
        for joint in listed:
            if joint in rotation_of:
                if joint in joint_methods:
                    raise joint_methods[joint][1].error(
                        f"joint {joint!r} is driven by rotation {rotation_of[joint].name!r}; "
                        "its interpolation is the rotation's")
        # A listed joint that no key sets (the README's example has some) is not animated: it holds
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
                     unkeyed={j: listed[j].line for j in unkeyed} if listed is not None else {}, robot=robot,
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
    return RobotRef(text, found, f.line, f.column)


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
    when all are plain and pose the same joints (see :meth:`_Keys.as_columns`).

    Keys of the plain form ``{t: NUMBER, pose: {joint: NUMBER, ...}}`` (every key of a recorded or
    motion-captured file) are checked on their raw values, in runs of many keys with array operations
    (:meth:`_Keys.run`), else one by one (:meth:`_Keys.plain`); same rules, no Field per value. Any other
    key, and any key that breaks a rule, goes through :func:`_parse_key` and the checks below it, which
    raise the error with its position; so the messages are the same either way.
    """
    if f is None:
        return [], {}, {}, None
    keys = _Keys(f, min_length, listed, rotation_of, joints_field)
    i, size = 0, _RUN_MIN
    while i < keys.n:
        stop = min(keys.n, i + size)
        if keys.run(i, stop):
            size = min(4 * size, _RUN_MAX)
        else:  # something in this run is not plain or breaks a rule: key by key
            for j in range(i, stop):
                keys.one(j)
            size = _RUN_MIN
        i = stop
    return keys.keys, keys.method_fields, keys.first_seen, keys.as_columns()


_RUN_MIN, _RUN_MAX = 32, 16384
"""Keys checked together by _Keys.run: from the first, growing while runs pass, back to the minimum after
a run that did not (so a file of mixed keys costs one failed run per few dozen keys)."""

_MAPPINGS = frozenset((dict, MarkedDict))
_NUMBERS = frozenset((float, int))


class _Keys:
    """The keyframes list being read (see :func:`_parse_keyframes`)."""

    def __init__(self, f: Field, min_length: int, listed: Mapping[str, Field] | None,
                 rotation_of: Mapping[str, Rotation], joints_field: Field | None):
        self.f, self.listed, self.rotation_of, self.joints_field = f, listed, rotation_of, joints_field
        self.n = f.length(min_length)
        self.items = f.value
        self.lines, self.columns = f.item_lines_columns() if self.n else ([], [])
        self.pose_marks = f.item_key_marks("pose")
        self.keys: list[Keyframe] = []
        self.method_fields: dict[int, dict[str, Field]] = {}
        self.first_seen: dict[str, int] = {}
        self.good_names: set[tuple] = set()   # pose key sets already checked (the joints, in file order)
        # While every key so far came in runs posing the same joints: (times, values (m, joints), joints)
        # of each run, so that the tracks need not gather the keys again (see _columns).
        self.runs: list[tuple[np.ndarray, np.ndarray, tuple]] | None = []

    @property
    def previous_t(self) -> float:
        return self.keys[-1].t if self.keys else -math.inf

    def names_ok(self, names: tuple, at: int) -> bool:
        """Whether a pose's key set passes every per-joint rule (remembered; joints noted as first seen)."""
        if names in self.good_names:
            return True
        if not names or not _good_names(names, self.listed, self.rotation_of):
            return False
        self.good_names.add(names)
        for joint in names:
            self.first_seen.setdefault(joint, at)
        return True

    def run(self, start: int, stop: int) -> bool:
        """Keys start..stop as plain keys, if every one is plain and valid (else nothing is added)."""
        chunk = self.items[start:stop]
        try:
            if not set(map(type, chunk)) <= _MAPPINGS or set(map(len, chunk)) != {2}:
                return False
            times, poses = list(map(itemgetter("t"), chunk)), list(map(itemgetter("pose"), chunk))
            if not set(map(type, times)) <= _NUMBERS or not set(map(type, poses)) <= _MAPPINGS:
                return False
            t = np.array(times, dtype=float)
            values = list(chain.from_iterable(map(dict.values, poses)))
            value_types = set(map(type, values))
            if not value_types <= _NUMBERS:
                return False
            flat = np.array(values, dtype=float)
            if not np.isfinite(flat).all():
                return False
        except (KeyError, OverflowError):   # no t or pose; an integer too large for a float
            return False
        if not (np.isfinite(t).all() and t[0] > self.previous_t and t[0] >= 0 and t[-1] <= MAX_TIME
                and (np.diff(t) > 0).all()):
            return False
        names = list(map(tuple, poses))
        distinct = set(names)
        new = distinct - self.good_names
        for first in sorted(names.index(k) for k in new):   # in order of first appearance
            if not self.names_ok(names[first], start + first):
                return False
        if self.runs is not None:
            if len(distinct) == 1 and (not self.runs or self.runs[0][2] == names[0]):
                self.runs.append((t, flat.reshape(len(chunk), -1), names[0]))
            else:
                self.runs = None
        if int in value_types:
            poses = [dict(zip(p, map(float, p.values()))) for p in poses]
        else:
            poses = list(map(dict, poses))
        self.keys += map(Keyframe.plain, t.tolist(), poses, self.lines[start:stop], self.columns[start:stop],
                         map(self.pose_marks, range(start, stop)))
        return True

    def as_columns(self) -> tuple[np.ndarray, np.ndarray, tuple] | None:
        """(times (n,), values (n, joints), joints) when every key came in runs posing the same joints."""
        if not self.runs or sum(len(r[0]) for r in self.runs) != self.n:
            return None
        return (np.concatenate([r[0] for r in self.runs]), np.concatenate([r[1] for r in self.runs]),
                self.runs[0][2])

    def one(self, i: int) -> None:
        """Key ``i``: on its raw values when plain, else Field by Field (raising at its first error)."""
        self.runs = None
        key = self.plain(i)
        if key is None:
            key = _parse_checked_key(self.f, i, self.keys[-1] if self.keys else None, self.listed,
                                     self.rotation_of, self.joints_field, self.method_fields)
            for joint in key.pose:
                self.first_seen.setdefault(joint, i)
        self.keys.append(key)

    def plain(self, i: int) -> Keyframe | None:
        kf = self.items[i]
        if not (isinstance(kf, dict) and len(kf) == 2 and "pose" in kf and "t" in kf):
            return None
        t, pose = kf["t"], kf["pose"]
        if type(t) is int:
            t = float(t) if -MAX_TIME <= t <= MAX_TIME else math.nan
        if not (type(t) is float and 0.0 <= t <= MAX_TIME and t > self.previous_t
                and isinstance(pose, dict) and pose):
            return None
        values = _plain_numbers(pose)
        if values is None or not self.names_ok(tuple(values), i):
            return None
        return Keyframe.plain(t, values, self.lines[i], self.columns[i], self.pose_marks(i))


def _plain_numbers(pose: dict) -> dict[str, float] | None:
    """``pose`` as joint -> float when every value is a finite int or float (not a bool), else None."""
    out = dict(pose)
    for joint, v in out.items():
        if type(v) is not float:
            if type(v) is not int:
                return None
            try:
                out[joint] = v = float(v)
            except OverflowError:
                return None
        if v - v != 0.0:   # inf or nan
            return None
    return out


def _good_names(names: tuple, listed: Mapping[str, Field] | None, rotation_of: Mapping[str, Rotation]) -> bool:
    """Whether these pose keys pass every per-joint rule (names, not a rotation's, in ``joints:``)."""
    return all(is_name(j) and j not in rotation_of and (listed is None or j in listed) for j in names)


def _parse_checked_key(f: Field, i: int, previous: Keyframe | None, listed: Mapping[str, Field] | None,
                       rotation_of: Mapping[str, Rotation], joints_field: Field | None,
                       method_fields: dict[int, dict[str, Field]]) -> Keyframe:
    """Key ``i`` of the keyframes list ``f`` through the Field-by-Field checks, which raise at the error."""
    key, pose_fields, methods = _parse_key(f.item(i), previous, f.item(i - 1) if i else None)
    for joint, pf in pose_fields.items():
        if joint in rotation_of:
            r = rotation_of[joint]
            raise pf.error(f"joint {joint!r} is driven by rotation {r.name!r} (line {r.line}); "
                           "a joint is keyed either in poses or by one rotation", at_key=True)
        if listed is not None and joint not in listed:
            raise pf.error(f"joint {joint!r} is not in the file's joints list "
                           f"(line {joints_field.line if joints_field is not None else None})"
                           f"{suggest(joint, listed)}; list it there or fix the name", at_key=True)
    if methods:
        method_fields[i] = methods
    return key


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
    return MethodSpec(name, options, f.line, f.column)


EASE_FIELDS = ("type", "curve")


def parse_ease(f: Field) -> Ease:
    """``in`` | ``out`` | ``in_out``, or ``{type: ..., curve: ...}`` (curve default :data:`DEFAULT_EASE_CURVE`)."""
    if isinstance(f.value, dict):
        entries = f.mapping(EASE_FIELDS, required=("type",))
        kind = entries["type"].choice(EASE_TYPES, "ease type")
        curve = entries["curve"].choice(EASE_CURVES, "ease curve") if "curve" in entries else DEFAULT_EASE_CURVE
        return Ease(cast(EaseType, kind), curve, f.line, f.column)
    if isinstance(f.value, str):
        return Ease(cast(EaseType, f.choice(EASE_TYPES, "ease type")), DEFAULT_EASE_CURVE, f.line, f.column)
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


def _parse_key(kf: Field, previous: Keyframe | None, previous_field: Field | None
               ) -> tuple[Keyframe, dict[str, Field], dict[str, Field]]:
    """A keyframe, its pose fields and the field of each joint's method (joint -> field)."""
    entries = kf.mapping(_KEY, required=("t", "pose"))
    t = _parse_time(entries["t"])
    if previous is not None and t <= previous.t:
        raise entries["t"].error(
            f"time {t:g} s is not after the previous key's {previous.t:g} s "
            f"({previous_field.path if previous_field is not None else ''}, "
            f"line {previous.line}); key times must strictly increase")
    pose_fields = entries["pose"].mapping()
    if not pose_fields:
        raise entries["pose"].expected("a mapping joint -> value with at least one joint")
    pose = {j: pf.number() for j, pf in pose_fields.items()}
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
    anticipate = parse_anticipate(entries["anticipate"], kf.path) if "anticipate" in entries else None
    key = Keyframe(t, pose, ease, interpolation, tangent, kf.line, kf.column,
                   {j: (pf.key_mark.line, pf.key_mark.column) for j, pf in pose_fields.items()}, anticipate)
    return key, pose_fields, method_fields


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
        rotation = Rotation(name, cast(tuple[str, str, str], joints), order, cast(RotationMethod, method),
                            tuple(keys), rf.key_mark.line, rf.key_mark.column,
                            tuple((jf.line, jf.column) for jf in joint_fields))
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
        return RotationKey(t, quat=quat, ease=ease, line=kf.line, column=kf.column)
    e = _numbers(entries["euler"], 3, "three Euler angles [a, b, c]")
    return RotationKey(t, euler=cast(tuple[float, float, float], tuple(e)), ease=ease, line=kf.line,
                       column=kf.column)


def _numbers(f: Field, n: int, what: str) -> list[float]:
    if not isinstance(f.value, list) or len(f.value) != n:
        got = f"{len(f.value)} items" if isinstance(f.value, list) else describe(f.value)
        raise f.error(f"expected {what}, got {got}")
    return [item.number() for item in f.sequence()]

