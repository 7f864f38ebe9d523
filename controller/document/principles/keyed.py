"""The keyed animation: the file's keys with anticipation keys inserted and ``timing`` applied.

The first two steps of the principles, in their order (docs/principles.md), as a change of
the document: what follows (interpolation, modifiers, layers) sees plain keys.

- ``anticipate: {amount, time}`` on key i inserts one key, for every joint key i poses that has a later key
  (Δ = p_next − p_i): at t_i + time, value p_i − amount·Δ, eased ``in_out`` (min_jerk: at rest at its
  extreme), with key i's ``interpolation`` for the joints it sets one for (so the segment's method joins key
  i, the inserted key and the next key). ``time`` must be shorter than the segment of every such joint (to its
  next key), and the inserted key cannot fall on another key's time. In messages the inserted key is
  ``keyframes[i].anticipate``, at the line of that ``anticipate``.
- ``timing`` then moves every key time t (keyframes, inserted keys and rotation keys) to w(t). Layers and
  modifiers are not moved: their times (a clip's ``start``, fades, an ``overlap`` delay) are on the time line
  after ``timing``.

Retiming a keyed animation (``check --fix``, ``play --retime``) moves its keys; :func:`file_times` says what
the file's own times become so that the file, keyed again, has exactly the retimed keys: t → w⁻¹(new time)
for a file key, ``anticipate.time`` → w⁻¹(new time) − (its key's new file time) for an inserted one.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Mapping

from servotween.controller.errors import UserError

from ..animation import DEFAULT_EASE_CURVE, Animation, Ease, Keyframe, KeyedFrom


def keyed_animation(anim: Animation) -> Animation:
    """``anim`` with its anticipation keys inserted and its ``timing`` applied (``anim`` itself when it has
    neither); made once per animation.

    Raises:
        UserError: an ``anticipate`` that does not fit its segment, at its ``time``.
    """
    cached = anim.__dict__.get("_keyed")
    if cached is not None:
        return cached
    if anim.timing is None and all(k.anticipate is None for k in anim.keyframes):
        keyed = anim
    else:
        keyed = _keyed(anim)
    anim.__dict__["_keyed"] = keyed
    return keyed


def _keyed(anim: Animation) -> Animation:
    entries: list[tuple[Keyframe, tuple]] = []
    for i, key in enumerate(anim.keyframes):
        if key.anticipate is None:
            entries.append((key, ("keyframes", i)))
            continue
        entries.append((replace(key, anticipate=None), ("keyframes", i)))
        entries.append((_anticipation_key(anim, i, key), ("keyframes", i, "anticipate")))
    entries.sort(key=lambda e: e[0].t)
    for (a, pa), (b, pb) in zip(entries, entries[1:]):
        if b.t == a.t:                                # one of the two is inserted: the other key is at its time
            inserted, other = (pb, pa) if len(pb) == 3 else (pa, pb)
            mark = anim.keyframes[inserted[1]].anticipate
            assert mark is not None
            named = f"keyframes[{other[1]}]" + (".anticipate's key" if len(other) == 3 else "")
            raise UserError(f"{mark.path}.anticipate.time: the anticipation key would fall at t = {a.t:g} s, where "
                            f"{named} is; key times must differ", str(anim.source),
                            *(mark.time_mark or (mark.line, mark.column)))
    frames = [k for k, _ in entries]
    rotations = anim.rotations
    timing = anim.timing
    if timing is not None:
        moved = timing.warp([k.t for k in frames]).tolist()
        frames = [replace(k, t=t) for k, t in zip(frames, moved)]
        rotations = tuple(replace(r, keys=tuple(replace(k, t=float(t)) for k, t in
                                                zip(r.keys, timing.warp([k.t for k in r.keys]))))
                          for r in anim.rotations)
    return replace(anim, keyframes=tuple(frames), rotations=rotations, timing=None,
                   keyed_from=KeyedFrom(anim, tuple(p for _, p in entries)))


def _anticipation_key(anim: Animation, i: int, key: Keyframe) -> Keyframe:
    """The key ``key``'s (file key ``i``) ``anticipate`` inserts."""
    a = key.anticipate
    assert a is not None
    where = (str(anim.source), *(a.time_mark or (a.line, a.column)))
    tracks = {tr.joint: tr for tr in anim.tracks()}
    pose: dict[str, float] = {}
    for joint, value in key.pose.items():
        tr = tracks.get(joint)
        if tr is None:
            continue
        k = tr.times.index(key.t)
        if k + 1 >= len(tr.times):
            continue                                  # the joint's last key: no move leaves it
        span = tr.times[k + 1] - key.t
        if not a.time < span:
            nxt = tr.keys[k + 1]
            raise UserError(f"{a.path}.anticipate.time: expected a time shorter than the segment it anticipates, "
                            f"{span:g} s (to the next key of joint {joint!r}, at t = {nxt.t:g} s, line {nxt.line}), "
                            f"got {a.time:g}", *where)
        pose[joint] = value - a.amount * (tr.values[k + 1] - value)
    if not pose:
        raise UserError(f"{a.path}.anticipate: no joint of this key has a later key: there is no move to "
                        "anticipate", str(anim.source), a.line, a.column)
    ease = Ease("in_out", DEFAULT_EASE_CURVE, a.line, a.column)
    return Keyframe(key.t + a.time, pose, {j: ease for j in pose},
                    {j: m for j, m in key.interpolation.items() if j in pose}, {}, a.line, a.column,
                    {j: (a.line or 0, a.column or 0) for j in pose})


def file_times(keyed: Animation, times: Mapping[float, float]) -> tuple[dict[float, float], dict[int, float]]:
    """What a keyed animation's retimed key times (old keyed time -> new, every key time) make of its file:
    (file key time -> new file key time, for every ``t:`` the file writes; file key index -> new
    ``anticipate.time``, for every key with one)."""
    origin = keyed.keyed_from
    if origin is None:
        return dict(times), {}
    source = origin.source
    timing = source.timing

    def back(t: float) -> float:
        return float(timing.unwarp(t)) if timing is not None else t

    t_map: dict[float, float] = {}
    anticipated: dict[int, float] = {}
    for key, path in zip(keyed.keyframes, origin.paths):
        new = back(times.get(key.t, key.t))
        if len(path) == 2:
            t_map[source.keyframes[path[1]].t] = new
        else:
            anticipated[path[1]] = new
    for r, rs in zip(keyed.rotations, source.rotations):
        for k, ks in zip(r.keys, rs.keys):
            t_map[ks.t] = back(times.get(k.t, k.t))
    lead = {i: t_map[source.keyframes[i].t] for i in anticipated}
    return t_map, {i: anticipated[i] - lead[i] for i in anticipated}
