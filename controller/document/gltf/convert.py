"""A glTF animation, through a map, as an :class:`~..animation.Animation` that keeps glTF's meaning.

What each glTF channel becomes (glTF 2.0, Appendix C; :mod:`.curves`):

| glTF channel | animation track | how close |
|---|---|---|
| STEP (any path) | ``step`` keys | exact |
| LINEAR translation / scale component | ``linear`` keys | exact |
| LINEAR rotation, hinge about ``axis`` | ``linear`` keys of the angle | exact for a rotation about the axis |
| LINEAR rotation, three joints | a rotation channel, ``slerp`` | exact |
| CUBICSPLINE translation / scale component | ``hermite`` keys, tangents [in, out] = the file's a_k, b_k | exact |
| CUBICSPLINE rotation, hinge or three joints | ``hermite`` keys of the angles, keys added | within ``tolerance`` |

A hinge's angle is the twist of the node's rotation q about the axis a: θ = 2·atan2(q_xyz·a, q_w), made
continuous across keys (slerp's shortest arc for LINEAR, so a step of more than 180° between keys is taken
the short way, as glTF does). The part of the rotation off the axis (the swing, an angle) is dropped; its
largest value is reported, and warned about above :data:`OFF_AXIS_WARNING_DEG`. A CUBICSPLINE rotation is
componentwise Hermite then normalised; its angle is no cubic of time (normalising does not change a twist
angle, but atan2 of two cubics is no cubic), so every glTF key is kept with the curve's value and its own
arriving and leaving slopes there, and a key is added in the middle of any segment whose Hermite cubic
strays more than the map's ``tolerance`` (default 5·10⁻⁴°) from the curve (measured at 64 points per segment).

Three joints of a rotation channel take the Euler angles of the node's rotation in the map's ``order``.
Numbers are rounded to 10 significant digits, as the animation file is written (far below float32's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from servotween.interp import (InterpolationError, euler_from_quat, euler_rates, nearest_to, quat_conjugate,
                               quat_multiply, unwrap)

from ..animation import DEFAULT_METHOD, METHODS, Animation, Keyframe, MethodSpec, Rotation, RotationKey, Tangent
from .container import Channel, Clip, Scene
from .curves import Keys, cubic_rate, fit_hermite, sample
from .mapping import GltfMap, JointMap, RotationMap, load_map

OFF_AXIS_WARNING_DEG = 0.5
"""A hinge whose node turns off its axis by more than this (degrees) is warned about."""
GRID = 256
"""Points per segment along which an angle of a CUBICSPLINE rotation is followed to keep it continuous."""
GRID_STEP = math.radians(10)
"""Largest turn (rad) of the rotation between two of those points (more are added where it turns faster)."""
_METHOD = {"STEP": "step", "LINEAR": "linear", "CUBICSPLINE": "hermite"}


@dataclass(frozen=True)
class GltfImport:
    """What an import made: the animation, the glTF animation's name, one line per joint saying what became
    of its channel, and the warnings (also in ``animation.notes``)."""

    animation: Animation
    clip: str
    report: tuple[str, ...]
    notes: tuple[str, ...]


def load_gltf_animation(scene: str | Path, map_path: str | Path, animation: str | None = None) -> Animation:
    """The animation ``animation`` (default: the first) of a glTF file, through the map ``map_path``.

    Raises:
        UserError: in the map at its line; in the glTF naming the file and what was expected.
    """
    return import_gltf(scene, map_path, animation).animation


def import_gltf(scene: str | Path, map_path: str | Path, animation: str | None = None) -> GltfImport:
    """:func:`load_gltf_animation` with its report."""
    sc = Scene(scene)
    gmap = load_map(map_path, sc)
    clip = sc.clip(animation)
    tracks: list[tuple[JointMap | RotationMap, Keys, str]] = []
    channels: list[tuple[RotationMap, Channel]] = []
    report, notes = [], []
    for jm in gmap.joints:
        ch = _channel(sc, clip, jm, jm.node, jm.path)
        keys, line, warnings = _joint_keys(sc, gmap, jm, ch)
        tracks.append((jm, keys, _method(ch)))
        report.append(line)
        notes += warnings
    for rm in gmap.rotations:
        ch = _channel(sc, clip, rm, rm.node, "rotation")
        if ch.interpolation == "LINEAR":
            channels.append((rm, ch))
            report.append(f"{rm.name}: node {sc.node_label(rm.node)}'s rotation, LINEAR → rotation channel "
                          f"({rm.order}, slerp), {ch.times.size} keys, exact")
            continue
        keys, line, warnings = _euler_keys(sc, gmap, rm, ch)
        tracks.append((rm, keys, _method(ch)))
        report.append(line)
        notes += warnings
    used = {(m.node, m.path) for m in gmap.joints} | {(m.node, "rotation") for m in gmap.rotations}
    unused = [f"{sc.node_label(c.node)} {c.path}" for c in clip.channels if (c.node, c.path) not in used]
    if unused:
        report.append(f"not mapped (left out): {', '.join(unused)}")
    anim = _animation(sc, gmap, clip, tracks, channels, notes)
    return GltfImport(anim, clip.name, tuple(report), anim.notes)


def _method(ch: Channel) -> str:
    """The track method of a channel: its interpolation's (a channel of one key holds it: ``step``)."""
    return _METHOD[ch.interpolation] if ch.times.size > 1 else "step"


def _channel(sc: Scene, clip: Clip, m: JointMap | RotationMap, node: int, path: str) -> Channel:
    ch = clip.channel(node, path)
    if ch is not None:
        return ch
    here = sorted({c.path for c in clip.channels if c.node == node})
    animated = sorted({sc.node_label(c.node) for c in clip.channels})
    what = f"animates its {', '.join(here)}" if here else "does not animate it"
    raise m.error(f"node {sc.node_label(node)} has no {path} channel in animation {clip.name!r} (which {what}); "
                  f"the nodes it animates: {', '.join(animated) or 'none'}")


def _unit(gmap: GltfMap) -> float:
    """Radians -> the map's units."""
    return 180.0 / math.pi if gmap.units == "deg" else 1.0


def _joint_keys(sc: Scene, gmap: GltfMap, jm: JointMap, ch: Channel) -> tuple[Keys, str, list[str]]:
    """One joint's keys in its units (angles in the map's units, else the channel's), its report line and
    warnings."""
    label = f"{jm.joint}: node {sc.node_label(jm.node)}"
    notes: list[str] = []
    if jm.drive != "axis":
        c = jm.component
        keys = Keys(ch.times, ch.values[:, c:c + 1])
        if ch.interpolation == "CUBICSPLINE":
            assert ch.in_tangents is not None and ch.out_tangents is not None
            keys = Keys(ch.times, ch.values[:, c:c + 1], ch.in_tangents[:, c:c + 1], ch.out_tangents[:, c:c + 1])
        line = (f"{label} {ch.path}.{'xyz'[c]}, {ch.interpolation} → {_method(ch)}, "
                f"{ch.times.size} keys, exact")
        return _scaled(keys, jm.direction * jm.scale, jm.offset), line, notes
    keys, off = _hinge(ch, jm.axis, math.radians(gmap.tolerance))
    unit = _unit(gmap)
    line = f"{label} rotation about {_vector(jm.axis)}, {ch.interpolation} → {_method(ch)}, "
    if keys.inserted is not None:
        added = int(keys.inserted.sum())
        line += (f"{ch.times.size} keys + {added} added, within {math.degrees(keys.distance):.2g}° of the glTF "
                 f"curve (bound {gmap.tolerance:g}°)")
    else:
        line += f"{ch.times.size} keys, exact about the axis"
    line += f"; off the axis by up to {math.degrees(off):.3g}°"
    if math.degrees(off) > OFF_AXIS_WARNING_DEG:
        assert jm.mark is not None
        notes.append(f"{jm.mark.file}:{jm.mark.line}: joint {jm.joint!r}: node {sc.node_label(jm.node)} turns off "
                     f"the axis {_vector(jm.axis)} by up to {math.degrees(off):.3g}° (above "
                     f"{OFF_AXIS_WARNING_DEG:g}°); only its angle about the axis is kept: check the axis, or map "
                     "the node's rotation to three joints (rotations:)")
    notes += _unfollowed(sc, f"joint {jm.joint!r}", keys, gmap.tolerance)
    return _scaled(keys, jm.direction * jm.scale * unit, jm.offset), line, notes


def _unfollowed(sc: Scene, who: str, keys: Keys, tolerance: float) -> list[str]:
    """The warning for a curve the added keys could not follow within the tolerance (keys 10⁻⁴ s apart)."""
    if keys.distance <= math.radians(tolerance):
        return []
    return [f"{sc.source}: {who}: its curve turns too fast between keys to follow within {tolerance:g}°: it "
            f"stays within {math.degrees(keys.distance):.3g}°"]


def _hinge(ch: Channel, axis: np.ndarray, tolerance: float) -> tuple[Keys, float]:
    """The angle (rad) about ``axis`` as keys, and the largest angle off the axis (rad)."""
    q = ch.values
    off = float(np.max(_off_axis(q, axis)))
    angles = np.unwrap(_twist(q, axis))
    if ch.interpolation != "CUBICSPLINE" or ch.times.size == 1:
        return Keys(ch.times, angles[:, None]), off
    grids = _grids(ch, lambda p: _twist(p, axis)[:, None], lambda a, ref: np.unwrap(np.vstack([ref, a]), axis=0)[1:],
                   angles[0:1])

    def curve(k: int, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, dp = sample(ch, k, t), cubic_rate(ch, k, t)
        y, w, dy, dw = p[:, :3] @ axis, p[:, 3], dp[:, :3] @ axis, dp[:, 3]
        return _nearest(_twist(p, axis)[:, None], grids[k], t), (2 * (w * dy - y * dw) / (w * w + y * y))[:, None]

    for k in range(ch.times.size - 1):
        off = max(off, float(np.max(_off_axis(sample(ch, k, grids[k][0]), axis))))
    return fit_hermite(ch.times, curve, tolerance), off


def _twist(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The angle (rad, in (−2π, 2π]) of quaternions (m, 4) (x, y, z, w) about a unit axis: 2·atan2(v·a, w)."""
    return 2.0 * np.arctan2(q[:, :3] @ axis, q[:, 3])


def _off_axis(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The angle (rad) of the swing left when the twist about ``axis`` is taken out of q (m, 4)."""
    kept = np.hypot(q[:, :3] @ axis, q[:, 3]) / np.linalg.norm(q, axis=1)
    return 2.0 * np.arccos(np.minimum(kept, 1.0))


def _grids(ch: Channel, angles, unwrap_from, start: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per segment of a CUBICSPLINE rotation: times (at least GRID) and the angles along them (·, d),
    continuous from ``start`` (d,) at the first key on, segment after segment. Where the rotation turns more
    than :data:`GRID_STEP` between two times, times are added between them (down to 10⁻⁹ s apart), so that
    a fast turn is followed, not skipped."""
    out = []
    ref = start
    for k in range(ch.times.size - 1):
        t = np.linspace(ch.times[k], ch.times[k + 1], GRID)
        for _ in range(60):
            q = sample(ch, k, t)
            q = q / np.linalg.norm(q, axis=1, keepdims=True)
            turn = 2 * np.arccos(np.minimum(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 1.0))
            wide = (turn > GRID_STEP) & (np.diff(t) > 1e-9)
            if not wide.any():
                break
            t = np.sort(np.concatenate([t, 0.5 * (t[:-1] + t[1:])[wide]]))
        a = unwrap_from(angles(sample(ch, k, t)), ref)
        out.append((t, a))
        ref = a[-1]
    return out


def _nearest(raw: np.ndarray, grid: tuple[np.ndarray, np.ndarray], t: np.ndarray, seq: str | None = None
             ) -> np.ndarray:
    """Angles (m, d) ``raw`` moved by whole turns (and, for Euler angles, to the other triple of the same
    rotation) to the ones nearest the continuous ``grid`` at times t."""
    gt, ga = grid
    ref = np.column_stack([np.interp(t, gt, ga[:, j]) for j in range(ga.shape[1])])
    return nearest_to(raw, ref, seq)


def _euler_keys(sc: Scene, gmap: GltfMap, rm: RotationMap, ch: Channel) -> tuple[Keys, str, list[str]]:
    """A STEP or CUBICSPLINE rotation's Euler angles as keys of its three joints (map units), its report line
    and warnings."""
    wxyz = lambda p: p[:, [3, 0, 1, 2]]          # noqa: E731  glTF's (x, y, z, w) as (w, x, y, z)
    angles = unwrap(euler_from_quat(wxyz(ch.values), rm.order), rm.order)
    line = f"{rm.name}: node {sc.node_label(rm.node)}'s rotation as {rm.order} angles of {', '.join(rm.joints)}, "
    if ch.interpolation == "STEP" or ch.times.size == 1:
        return (_scaled(Keys(ch.times, angles), _unit(gmap), 0.0),
                line + f"{ch.interpolation} → {_method(ch)}, {ch.times.size} keys, exact", [])
    grids = _grids(ch, lambda p: euler_from_quat(wxyz(p), rm.order),
                   lambda a, ref: unwrap(a, rm.order, ref), angles[0])

    def curve(k: int, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, dq = wxyz(sample(ch, k, t)), wxyz(cubic_rate(ch, k, t))
        norm = np.linalg.norm(q, axis=1, keepdims=True)
        unit = q / norm
        rate = (dq - unit * np.sum(unit * dq, axis=1, keepdims=True)) / norm      # d/dt of q / |q|
        omega = 2 * quat_multiply(quat_conjugate(unit), rate)[:, 1:]             # body frame
        angles = _nearest(euler_from_quat(unit, rm.order), grids[k], t, rm.order)
        try:
            return angles, euler_rates(angles, omega, rm.order, "body")
        except InterpolationError:
            raise rm.error(f"node {sc.node_label(rm.node)}'s rotation passes through gimbal lock of {rm.order} "
                           f"near t = {t[0]:g} s, where its angles have no rates; map it in another order") from None

    keys = fit_hermite(ch.times, curve, math.radians(gmap.tolerance))
    assert keys.inserted is not None
    line += (f"CUBICSPLINE → hermite, {ch.times.size} keys + {int(keys.inserted.sum())} added, within "
             f"{math.degrees(keys.distance):.2g}° of the glTF curve (bound {gmap.tolerance:g}°)")
    return _scaled(keys, _unit(gmap), 0.0), line, _unfollowed(sc, f"rotation {rm.name!r}", keys, gmap.tolerance)


def _scaled(keys: Keys, gain: float, offset: float) -> Keys:
    """Keys of value × gain + offset (slopes × gain)."""
    return replace(keys, values=keys.values * gain + offset,
                   arriving=None if keys.arriving is None else keys.arriving * gain,
                   leaving=None if keys.leaving is None else keys.leaving * gain)


def _r(x: float) -> float:
    """``x`` to 10 significant digits, as the animation file writes it (and -0.0 as 0.0)."""
    return float(f"{float(x):.10g}") + 0.0


def _vector(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def _animation(sc: Scene, gmap: GltfMap, clip: Clip, tracks, channels, notes: list[str]) -> Animation:
    """The Animation of the tracks (joint or rotation map, Keys, method) and the LINEAR rotation channels."""
    starts = [float(k.times[0]) for _, k, _ in tracks] + [float(c.times[0]) for _, c in channels]
    ends = [float(k.times[-1]) for _, k, _ in tracks] + [float(c.times[-1]) for _, c in channels]
    start, end = _r(min(starts)), _r(max(ends))
    poses: dict[float, dict[str, float]] = {}
    slopes: dict[float, dict[str, Tangent]] = {}
    methods: dict[str, MethodSpec] = {}
    for m, keys, method in tracks:
        names = [m.joint] if isinstance(m, JointMap) else list(m.joints)
        for j, joint in enumerate(names):
            methods[joint] = MethodSpec(method, {o: spec.default for o, spec in METHODS[method].items()})
            times = [_r(t) for t in keys.times]
            held = (times[0] > start, times[-1] < end)
            for i, t in enumerate(times):
                poses.setdefault(t, {})[joint] = _r(keys.values[i, j])
                if keys.leaving is None or keys.arriving is None:
                    continue
                arriving, leaving = _r(keys.arriving[i, j]), _r(keys.leaving[i, j])
                tangent = _tangent(i, len(times), arriving, leaving, held)
                if tangent is not None:
                    slopes.setdefault(t, {})[joint] = tangent
            notes += _held_notes(sc, joint, keys, j, method, held)
    keyframes = tuple(Keyframe(t, poses[t], {}, {}, slopes.get(t, {}), None, None, {}) for t in sorted(poses))
    rotations = tuple(Rotation(rm.name, rm.joints, rm.order, "slerp", tuple(
        RotationKey(_r(t), quat=_quat(q)) for t, q in zip(ch.times, ch.values))) for rm, ch in channels)
    for rm, ch in channels:
        if _r(ch.times[0]) > start or _r(ch.times[-1]) < end:
            notes.append(f"{sc.source}: rotation {rm.name!r}: its keys span {ch.times[0]:g} to {ch.times[-1]:g} s of "
                         f"the animation's {start:g} to {end:g} s: next to a hold its end segment is eased to rest "
                         "(servotween's rule for held ends), where glTF's slerp would move on at its own speed")
    order = [j for m, _, _ in tracks for j in ([m.joint] if isinstance(m, JointMap) else m.joints)]
    order += [j for rm, _ in channels for j in rm.joints]
    by_map = [jm.joint for jm in gmap.joints] + [j for rm in gmap.rotations for j in rm.joints]
    joints = tuple(sorted(order, key=by_map.index))
    default = MethodSpec(DEFAULT_METHOD, {o: spec.default for o, spec in METHODS[DEFAULT_METHOD].items()})
    return Animation(name=gmap.name or clip.name, units=gmap.units, interpolation=default, joints=joints,
                     joint_interpolation=methods, keyframes=keyframes, rotations=rotations, source=sc.source,
                     notes=tuple(notes))


def _tangent(i: int, n: int, arriving: float, leaving: float, held: tuple[bool, bool]) -> Tangent | None:
    """Key i of n's tangent as the file writes it: one slope where both sides agree or only one side belongs
    to a segment, else [in, out]; nothing on a side next to a hold (the track is at rest there)."""
    slope_in = None if i == 0 or (i == n - 1 and held[1]) else arriving
    slope_out = None if i == n - 1 or (i == 0 and held[0]) else leaving
    if slope_in is None or slope_out is None:
        return slope_out if slope_in is None else slope_in
    return slope_in if slope_in == slope_out else (slope_in, slope_out)


def _held_notes(sc: Scene, joint: str, keys: Keys, j: int, method: str, held: tuple[bool, bool]) -> list[str]:
    """What servotween's held-end rule changes in a track that starts after the animation or ends before it:
    the end segment comes to rest there, where the glTF curve moves on."""
    out = []
    t, v = keys.times, keys.values[:, j]
    for side, (key, other) in enumerate(((0, 1), (-1, -2))):
        if not held[side] or method == "step" or t.size < 2:
            continue
        if method == "hermite":
            assert keys.leaving is not None and keys.arriving is not None
            slope = float(keys.leaving[0, j] if side == 0 else keys.arriving[-1, j])
        else:
            slope = float((v[key] - v[other]) / (t[key] - t[other]))
        if abs(slope) > 1e-9:
            which, verb = ("first", "leaves") if side == 0 else ("last", "arrives at")
            out.append(f"{sc.source}: joint {joint!r}: its {which} key (t = {t[key]:g} s) is next to a hold, so it "
                       f"{verb} it at rest (servotween's rule for held ends) where the glTF curve moves at "
                       f"{slope:.4g} per second")
    return out


def _quat(q: np.ndarray) -> tuple[float, float, float, float]:
    """glTF's (x, y, z, w) as a normalised (w, x, y, z), rounded."""
    x, y, z, w = q / np.linalg.norm(q)
    return _r(w), _r(x), _r(y), _r(z)
