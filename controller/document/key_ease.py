"""Which eases remove the jumps in velocity at keys: the edit ``check`` names and ``check --fix`` writes.

A joint's velocity jumps at a key when the segment arriving there and the one leaving move at different
speeds (a linear corner, a Kochanek–Bartels corner, two methods meeting, a slerp corner): an infinite
acceleration, which no retiming removes. An ease on the key brings the eased side to rest, so the side that
moves needs it: ``in`` when only the arriving segment moves, ``out`` when only the leaving one does,
``in_out`` when both do. An ease the key already has is kept and extended (with its curve). A keyframe's
ease is written for the whole key (``ease: in_out``) when every joint it poses ends with the same one, else
per joint (``ease: {elbow: in}``); a rotation key's ease is its channel's.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Mapping, Sequence

import yaml

from .animation import DEFAULT_EASE_CURVE, Animation, Ease, Keyframe, RotationKey
from .writer import KeyPath

AT_REST = 1e-6
"""A side of a jump is at rest when its speed is at most this fraction of the jump."""


@dataclass(frozen=True)
class Corner:
    """A jump in one joint's velocity at a key (an infinite acceleration): what an ease on the key removes.

    Attributes:
        joint: the joint's name.
        time: the key's time, seconds on the animation's time line.
        before, after: the velocity arriving at and leaving the key (any unit per second, the same for both).
    """

    joint: str
    time: float
    before: float
    after: float


@dataclass(frozen=True)
class KeyEase:
    """The ease one key needs so that no velocity jumps there.

    Attributes:
        path: where the key is in the file (``("keyframes", i)`` or ``("rotations", channel, i)``).
        line: the key's line.
        value: the key's new ``ease`` value as the file's syntax writes it (``in_out``, ``{elbow: in}``; in
            JSON ``"in_out"``, ``{"elbow": "in"}``).
        json: whether the file is JSON.
    """

    path: KeyPath
    line: int | None
    value: str
    json: bool = False

    @property
    def entry(self) -> str:
        """The key's new entry as written: ``ease: in_out`` (JSON: ``"ease": "in_out"``)."""
        return f'"ease": {self.value}' if self.json else f"ease: {self.value}"


def key_eases(anim: Animation, corners: Sequence[Corner]) -> dict[KeyPath, KeyEase]:
    """For every key where a joint's velocity jumps (``corners``), the ease that removes every such jump."""
    frames = {id(k): i for i, k in enumerate(anim.keyframes)}
    channels = {id(k): (r.name, i) for r in anim.rotations for i, k in enumerate(r.keys)}
    sides: dict[int, dict[str, set[str]]] = {}          # id(key) -> joint -> the sides that move
    keys: dict[int, Keyframe | RotationKey] = {}
    for c in corners:
        key = anim.key_of(c.joint, c.time)
        if key is None or key.t != c.time:
            continue
        tol = AT_REST * abs(c.after - c.before)
        moving = {side for side, v in (("in", c.before), ("out", c.after)) if abs(v) > tol}
        keys[id(key)] = key
        sides.setdefault(id(key), {}).setdefault(c.joint, set()).update(moving)
    as_json = str(anim.source).lower().endswith(".json")
    out: dict[KeyPath, KeyEase] = {}
    for ident, key in keys.items():
        if isinstance(key, RotationKey):
            name, i = channels[ident]
            needed = set().union(*sides[ident].values())
            ease = _extended(key.ease, needed)
            out[("rotations", name, i)] = KeyEase(("rotations", name, i), key.line, _written(ease, as_json),
                                                  as_json)
        else:
            path = anim.key_path(frames[ident])
            if len(path) != 2:         # an inserted anticipation key: eased in_out already, at rest both sides
                continue
            eases = dict(key.ease)
            for joint, needed in sides[ident].items():
                eases[joint] = _extended(key.ease.get(joint), needed)
            out[path] = KeyEase(path, key.line, _written_for(key, eases, as_json), as_json)
    return dict(sorted(out.items(), key=lambda item: item[1].line or 0))


def _extended(ease: Ease | None, sides: set[str]) -> Ease:
    """``ease`` (or none) with the sides ``in``/``out`` added."""
    have = set() if ease is None else {"in_out": {"in", "out"}}.get(ease.type, {ease.type})
    both = have | sides
    kind = "in_out" if both == {"in", "out"} else next(iter(both))
    return Ease(kind, ease.curve if ease is not None else DEFAULT_EASE_CURVE)   # type: ignore[arg-type]


def _written_for(key: Keyframe, eases: Mapping[str, Ease], as_json: bool) -> str:
    """A keyframe's ease value: one for the key when every joint it poses has the same, else per joint."""
    values = [eases.get(j) for j in key.pose]
    if all(v is not None for v in values) and len(set(values)) == 1:
        return _written(values[0], as_json)                # type: ignore[arg-type]
    entries = [f"{_name(j, as_json)}: {_written(eases[j], as_json)}" for j in key.pose if j in eases]
    return "{" + ", ".join(entries) + "}"


def _written(ease: Ease, as_json: bool) -> str:
    """An ease as a value: ``in_out``, or ``{type: in_out, curve: sine}`` for a curve other than the default."""
    q = json.dumps if as_json else str
    if ease.curve == DEFAULT_EASE_CURVE:
        return q(ease.type)
    return "{" + f"{q('type')}: {q(ease.type)}, {q('curve')}: {q(ease.curve)}" + "}"


_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")


def _name(joint: str, as_json: bool) -> str:
    """A joint's name as a key of a flow mapping: plain in YAML when YAML reads it back as that name (not
    ``yes``, ``null``, ...), else double-quoted."""
    plain = not as_json and _PLAIN.fullmatch(joint) is not None and yaml.safe_load(joint) == joint
    return joint if plain else json.dumps(joint)
