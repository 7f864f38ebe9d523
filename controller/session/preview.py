"""The data of ``servotween preview``: an animation's curves as its figure shows them, one row per joint.

:func:`build_preview` computes everything the figure draws, as plain data in display units
(:mod:`.preview_data`): position and velocity over time, the interpolation method of each segment, the keys
and their eases. With a robot: in the config's units, with its limits (as ``play`` enforces them, see
:mod:`.robot`), the violations ``check`` finds, the torque each joint needs (inverse dynamics of the robot's
MJCF twin, when the config names one in ``sim.model``) and what playback adds to the curves, as ``check``
reports it: the slow-in and slow-out of the playback clock at the first and last keys (the velocity as played)
and, played more than once, the join from the last key back to the first (after the last key). With a
recorded run's telemetry: its reference and measured positions on top.

Choices:

- the robot is the one given, else (``file_robot``) the one the animation names (``robot:``), else none: the
  curves as written, in the animation's units, without limits; a recorded run needs a robot (the recording is
  in the config's units);
- the recorded run's time line starts with the blend-in, so it is shifted onto the animation's by the shift (a
  whole number of ticks) that best matches its reference column to the animation (:func:`align`); the legend
  says by how much; a run at another speed does not line up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from servotween.controller.document.animation import METHODS, Animation, MethodSpec, load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.controller.document.motion import BoundMotion, Motion
from servotween.controller.document.principles.keyed import keyed_animation
from servotween.controller.document.principles.layering import delay_of, follows_through
from servotween.controller.document.recording import Recording, read_recording
from servotween.controller.engine.feasibility import Violation
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.transition import PlaybackPlan
from servotween.controller.errors import UserError
from servotween.controller.terms import to_si, unit_factors

from .backends import make_twin
from .check import assess
from .preview_data import Key, Mark, Overlay, Played, Preview, Row, Segment
from .robot import check_joints, config_specs, joint_limits

if TYPE_CHECKING:
    from servotween.sim.twin import Twin

SAMPLE_DT = 0.004
"""Spacing (s) of the samples drawn, between..."""
MIN_SAMPLES, MAX_SAMPLES = 600, 6000
"""...this many and this many samples over the time range."""
KEY_EPS = 1e-7
"""A sample this long before each key (s), so a step or a corner is drawn where it happens."""
TORQUE_KEY_GAP = 1e-3
"""Torque samples keep this far (s) from keys, where a rotation channel's acceleration has a spike."""
ALIGN_ROWS = 400
"""Rows of a recording compared per candidate shift."""
SETTLING = "follow-through settling"
"""The label of a follow-through's motion after the joint's last key."""


def build_preview(animation: str | Path | Animation, robot: str | Path | None = None,
                  telemetry: str | Path | None = None, loops: int = 1,
                  file_robot: bool = False) -> tuple[Preview, list[str]]:
    """Everything the figure shows, in display units, and the compilation's warnings; ``animation`` is a file
    or an animation already read (a glTF scene through its map).

    ``loops`` is the number of times it is played (0: until stopped), as ``play --loop``: the ease-out and
    the loop join depend on it. ``file_robot``: without ``robot``, the robot the animation names
    (``robot:``), if it names one.

    Raises:
        UserError: a bad file, a joint the robot does not have, a recording without a robot or not of it.
    """
    with np.errstate(invalid="ignore", divide="ignore"):   # a one-key rotation channel's velocity is NaN
        return _build(animation, robot, telemetry, loops, file_robot)


@dataclass(frozen=True)
class _Shown:
    """How the animation's joints are shown: the units, the title, and with a robot what it adds.

    Attributes:
        factor: file units -> display units, per animation joint, shape (n,).
        units: the display unit per animation joint.
        title: the figure's title; alarm: limits are exceeded.
        robot_joints: the robot's joints (its command order), or () without a robot.
        scale: file units -> SI per robot joint; rows_of: each animation joint's robot joint (with a robot).
        limits: the robot's limits (SI), twin: its MJCF twin, plan: playback's additions (or None).
        marks, played: per animation joint, its violations and what playback adds (display units).
    """

    factor: np.ndarray
    units: list[str]
    title: str
    alarm: bool = False
    robot_joints: Sequence[str] = ()
    scale: np.ndarray = field(default_factory=lambda: np.ones(0))
    rows_of: list[int] = field(default_factory=list)
    limits: JointLimits | None = None
    twin: Twin | None = None
    plan: PlaybackPlan | None = None
    marks: dict[str, list[Mark]] = field(default_factory=dict)
    played: dict[str, list[Played]] = field(default_factory=dict)


@dataclass(frozen=True)
class _Curves:
    """The sampled curves, display units: times (m,); position and velocity (m, n); the motion as keyed (before
    modifiers and layers) and its positions (file units), or None; torque times (k,), torque (k, robot joints,
    SI) and the actuators' limits, or None."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    keyed: Motion | None = None
    keyed_position: np.ndarray | None = None
    torque_t: np.ndarray | None = None
    torque: np.ndarray | None = None
    effort_limit: np.ndarray | None = None


def _build(animation: str | Path | Animation, robot: str | Path | None, telemetry: str | Path | None, loops: int,
           file_robot: bool) -> tuple[Preview, list[str]]:
    anim = animation if isinstance(animation, Animation) else load_animation(animation)
    if robot is None and file_robot and anim.robot is not None:
        robot = anim.robot.path
    if telemetry and not robot:
        raise UserError("--telemetry needs a robot (--robot, or robot: in the animation): the robot config gives "
                        "the recording's joints and units")
    motion = compile_animation(anim)
    shown = _on_robot(anim, motion, robot, loops) if robot else _without_robot(anim, motion)
    joints = motion.joints
    recording = read_recording(telemetry, joints, shown.robot_joints) if telemetry else None
    shift, note = 0.0, ""
    if recording is not None:
        shift = align(recording, joints, lambda t: motion.sample(t) * shown.factor, motion.span)
        note = f"(run time − {shift:.2f} s)" if abs(shift) >= 5e-4 else ""
    time_range = _time_range(motion, shown.plan, recording, shift)
    curves = _curves(motion, shown, time_range)
    keys, segments = _keys_and_segments(keyed_animation(anim), motion, shown.factor)
    rows = []
    for c, j in enumerate(joints):
        overlay = None
        if recording is not None:
            overlay = Overlay(recording.time - shift, recording.reference[j], recording.measured[j])
        rows.append(_row(c, j, shown, curves, keys.get(j, ()), segments.get(j, ()), overlay))
    methods = tuple(dict.fromkeys(s.method for j in joints for s in segments.get(j, ())))
    label = None
    if recording is not None:
        label = f"run: {'target' if recording.reference_column == 'target' else 'command'}"
    preview = Preview(title=shown.title, rows=tuple(rows), methods=methods, torque=curves.torque is not None,
                      recorded_label=label, recorded_note=note, alarm=shown.alarm, time_range=time_range)
    return preview, list(motion.warnings)


def _without_robot(anim: Animation, motion: Motion) -> _Shown:
    """The curves as written: the animation's units, no limits."""
    n = len(motion.joints)
    title = f"{_title(anim, motion)} ({anim.units}; no robot: no limits)"
    return _Shown(np.ones(n), [anim.units] * n, title, marks={j: [] for j in motion.joints},
                  played={j: [] for j in motion.joints})


def _on_robot(anim: Animation, motion: Motion, robot: str | Path, loops: int) -> _Shown:
    """The wiring of ``check``: the config, its MJCF twin, its limits, the violations found and what playback
    adds, in the config's units."""
    joints = motion.joints
    config = load_robot_config(robot)
    check_joints(anim, config)
    twin = make_twin(config)
    specs = list(twin.joints) if twin is not None else config_specs(config)
    robot_joints = [s.name for s in specs]
    kinds = [s.kind for s in specs]
    scale = to_si(kinds, anim.units)
    to_units, unit_names = unit_factors(kinds, config.units)
    rows_of = [robot_joints.index(j) for j in joints]
    factor = np.array([scale[r] * to_units[r] for r in rows_of])
    limits = joint_limits(config, specs)
    assessed = assess(anim, motion, config, loops=loops, twin=twin)     # what `check` finds
    found, plan = assessed.violations, assessed.plan
    bound = motion.bind(robot_joints, scale, twin.start if twin is not None else np.zeros(len(specs)))
    marks: dict[str, list[Mark]] = {j: [] for j in joints}
    for v in found:
        r = robot_joints.index(v.joint)
        marks[v.joint].append(_mark(v, 1.0 if v.kind == "torque" else to_units[r], unit_names[r], kinds[r]))
    played = {j: _played(plan, bound, r, factor[c] / scale[r], motion.span[1])
              for c, (j, r) in enumerate(zip(joints, rows_of))}
    marks = {j: [_on_played(m, played[j]) for m in marks[j]] for j in joints}
    verdict = f"{_count(len(found), 'limit violation')}" if found else "within limits"
    title = f"{_title(anim, motion)} on {config.name} ({config.units}): {verdict}"
    return _Shown(factor, [unit_names[r] for r in rows_of], title, bool(found), robot_joints, scale, rows_of,
                  limits, twin, plan, marks, played)


def _title(anim: Animation, motion: Motion) -> str:
    """The title's start: the animation's name, joints and duration."""
    return f"{anim.name}: {_count(len(motion.joints), 'joint')}, {motion.duration:.2f} s"


def _time_range(motion: Motion, plan: PlaybackPlan | None, recording: Recording | None,
                shift: float) -> tuple[float, float]:
    """The figure's time range (s): the animation's (a second around a single key), the loop join drawn after
    the last key, the recorded run shifted by ``shift`` onto the animation's time line, and room for the
    markers of the first and last keys."""
    t0, t1 = motion.span
    time_range = (t0, t1) if t1 > t0 else (t0 - 0.5, t1 + 0.5)
    if plan is not None and plan.join is not None:
        time_range = (time_range[0], t1 + float(plan.join.span[1]))
    if recording is not None:
        time_range = (min(time_range[0], float(recording.time[0] - shift)),
                      max(time_range[1], float(recording.time[-1] - shift)))
    pad = 0.015 * (time_range[1] - time_range[0])
    return (time_range[0] - pad, time_range[1] + pad)


def _curves(motion: Motion, shown: _Shown, time_range: tuple[float, float]) -> _Curves:
    """The curves sampled over ``time_range`` (keys included), and the torque with a twin."""
    t = _sample_times(time_range, motion.key_times)
    keyed = motion.stages[0].motion if motion.stages else None      # before modifiers and layers
    curves = _Curves(t, motion.sample(t) * shown.factor, motion.sample(t, 1) * shown.factor, keyed,
                     keyed.sample(t) if keyed is not None else None)
    twin = shown.twin
    if twin is None:
        return curves
    tq_t = _torque_times(t, motion.key_times)
    tq = _torque(motion, tq_t, twin.required_effort, twin.start, shown.scale, shown.rows_of)
    return replace(curves, torque_t=tq_t, torque=tq, effort_limit=twin.effort_limits())


def _row(c: int, j: str, shown: _Shown, curves: _Curves, keys: Sequence[Key], segments: Sequence[Segment],
         overlay: Overlay | None) -> Row:
    """Animation joint ``j`` (column ``c``) as its row draws it."""
    kw: dict = {}
    if shown.limits is not None:
        r = shown.robot_joints.index(j)
        k = shown.factor[c] / shown.scale[r]                       # SI -> display
        kw = {"limits": (shown.limits.lower[r] * k, shown.limits.upper[r] * k),
              "velocity_limit": shown.limits.velocity[r] * k}
    if curves.torque is not None and curves.effort_limit is not None:
        r = shown.robot_joints.index(j)
        kw.update(torque_t=curves.torque_t, torque=curves.torque[:, r], torque_limit=float(curves.effort_limit[r]),
                  torque_unit="N" if shown.units[c] == "m" else "N·m")
    keyed = curves.keyed
    if keyed is not None and curves.keyed_position is not None and j in keyed.joints:
        kw["keyed"] = curves.keyed_position[:, keyed.joints.index(j)] * shown.factor[c]
    return Row(joint=j, unit=shown.units[c], t=curves.t, position=curves.position[:, c],
               velocity=curves.velocity[:, c], keys=keys, segments=segments, marks=tuple(shown.marks[j]),
               recorded=overlay, played=tuple(shown.played[j]), **kw)


def _keys_and_segments(anim: Animation, motion: Motion, factor: np.ndarray
                       ) -> tuple[dict[str, tuple[Key, ...]], dict[str, tuple[Segment, ...]]]:
    """Per joint: its keys (display units, as keyed) and its key-to-key segments labelled by method, where the
    motion plays them (later by an ``overlap``; a follow-through's settling after the last key is its own)."""
    keys: dict[str, tuple[Key, ...]] = {}
    segments: dict[str, tuple[Segment, ...]] = {}
    for tr in anim.tracks():
        f = factor[motion.joints.index(tr.joint)]
        keys[tr.joint] = tuple(Key(t, v * f, e.type if e else None, e.curve if e else None)
                               for t, v, e in zip(tr.times, tr.values, tr.eases))
        d = delay_of(anim, tr.joint)
        segments[tr.joint] = tuple(Segment(a + d, b + d, method_label(m))
                                   for a, b, m in zip(tr.times[:-1], tr.times[1:], tr.segments))
        if follows_through(anim, tr.joint) and motion.span[1] > tr.times[-1] + d:
            segments[tr.joint] += (Segment(tr.times[-1] + d, motion.span[1], SETTLING),)
    for rot in anim.rotations:
        times = np.array([k.t for k in rot.keys])
        values = motion.sample(times)
        for j in rot.joints:
            c = motion.joints.index(j)
            keys[j] = tuple(Key(float(t), float(v) * factor[c]) for t, v in zip(times, values[:, c]))
            segments[j] = tuple(Segment(float(a), float(b), f"{rot.interpolation} (rotation {rot.name})")
                                for a, b in zip(times[:-1], times[1:]))
    return keys, segments


def _played(plan: PlaybackPlan, bound: BoundMotion, r: int, k: float, t_end: float) -> list[Played]:
    """What playback adds for robot joint ``r``, in display units (SI × ``k``): the velocity as played
    over each warp (on the animation's time line) and the loop join's position and velocity after
    ``t_end``. A joint the warp leaves still (it does not move there) gets no line."""
    out = []
    for warp in (plan.ease_in, plan.ease_out):
        if warp is None:
            continue
        u = np.linspace(0.0, warp.duration, 200)
        tau, q, qd, _ = warp.states(bound, u)
        if np.ptp(q[:, r]) > 0:
            out.append(Played("easing " + warp.kind, tau, None, qd[:, r] * k))
    if plan.join is not None:
        u = np.linspace(0.0, float(plan.join.span[1]), 200)
        out.append(Played("loop join", t_end + u, plan.join(u)[:, r] * k, plan.join(u, 1)[:, r] * k))
    return out


def _on_played(mark: Mark, played: Sequence[Played]) -> Mark:
    """A violation of what playback adds, its cross put on the dotted line where that happens: the
    sample nearest its value (acceleration: the velocity where it changes fastest)."""
    phase = mark.phase
    line = next((p for p in played if p.kind == phase), None)
    if line is None or mark.jump:
        return mark
    if mark.kind == "position" and line.position is not None:
        i = int(np.argmin(np.abs(line.position - mark.value)))
        return replace(mark, point=(float(line.t[i]), float(line.position[i])))
    if mark.kind == "velocity":
        i = int(np.argmin(np.abs(line.velocity - mark.value)))
    elif mark.kind == "acceleration":
        i = int(np.argmax(np.abs(np.gradient(line.velocity, line.t)))) if line.t.size > 2 else 0
    else:
        return mark
    return replace(mark, point=(float(line.t[i]), float(line.velocity[i])))


def method_label(spec: MethodSpec) -> str:
    """A method's name and the options it sets away from their defaults, e.g. ``cardinal (tension 0.5)``."""
    changed = [(k, v) for k, v in spec.options.items() if k in METHODS[spec.name] and
               v != METHODS[spec.name][k].default]
    if not changed:
        return spec.name
    return f"{spec.name} ({', '.join(f'{k} {v:g}' if isinstance(v, float) else f'{k} {v}' for k, v in changed)})"


def _mark(v: Violation, to_units: float, unit: str, kind: str) -> Mark:
    """A violation as the figure describes it: one short line in display units."""
    per = {"position": unit, "velocity": f"{unit}/s", "acceleration": f"{unit}/s²",
           "torque": "N" if kind == "slide" else "N·m"}[v.kind]
    if v.jump is not None:
        what = {"velocity": ("position", unit), "acceleration": ("velocity", f"{unit}/s")}[v.kind]
        return Mark(v.kind, v.time, v.value, f"{what[0]} jumps {_num(v.jump * to_units)} {what[1]} at "
                    f"{v.time:.2f} s (∞ {v.kind})", jump=True)
    side = "max" if v.value > v.limit else "min"
    value = v.value * to_units
    where = f"in the loop join after {v.time:.2f} s" if v.phase == "loop join" else (
        f"at {v.time:.2f} s{' ' + v.phase if v.phase else ''}")
    return Mark(v.kind, v.time, value, f"{v.kind} {_num(value)} {per} {where}: beyond "
                f"{side} {_num(v.limit * to_units)}", phase=v.phase)


def _sample_times(time_range: tuple[float, float], key_times: np.ndarray) -> np.ndarray:
    a, b = time_range
    n = int(np.clip(math.ceil((b - a) / SAMPLE_DT) + 1, MIN_SAMPLES, MAX_SAMPLES))
    t = np.concatenate([np.linspace(a, b, n), key_times, key_times - KEY_EPS])
    return np.unique(t[(t >= a) & (t <= b)])


def _torque_times(t: np.ndarray, key_times: np.ndarray) -> np.ndarray:
    if not key_times.size:
        return t
    i = np.searchsorted(key_times, t)
    below = key_times[np.maximum(i - 1, 0)]
    above = key_times[np.minimum(i, key_times.size - 1)]
    kept = t[np.minimum(np.abs(t - below), np.abs(above - t)) > TORQUE_KEY_GAP]
    return kept if kept.size else t


def _torque(motion: Motion, t: np.ndarray, required: Callable, hold: np.ndarray, scale: np.ndarray,
            rows_of: Sequence[int]) -> np.ndarray:
    """Torque (N·m or N) of every robot joint along the motion, shape (m, robot joints): inverse dynamics,
    joints the motion does not animate held at ``hold`` (SI)."""
    cols = np.asarray(rows_of, dtype=int)
    q = np.tile(np.asarray(hold, dtype=float), (t.size, 1))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    for nu, arr in ((0, q), (1, qd), (2, qdd)):
        arr[:, cols] = motion.sample(t, nu) * scale[cols]
    return required(q, qd, qdd)


def align(recording: Recording, joints: Sequence[str], planned: Callable[[np.ndarray], np.ndarray],
          span: tuple[float, float]) -> float:
    """The shift (s) from the run's time line to the animation's (animation time = run time − shift).

    Candidates put the animation's first key at one of the run's ticks (all of the animation inside the
    run when the run is long enough, else in the run's first half); the one whose reference column is
    nearest the animation (squared error relative to each joint's range, over the overlap) wins.
    """
    time = recording.time
    t0, t1 = span
    duration = t1 - t0
    ref = np.stack([recording.reference[j] for j in joints], axis=1)
    grid = np.linspace(t0, t1, 200) if duration > 0 else np.array([t0])
    curve = planned(grid)
    size = np.maximum(curve.max(axis=0) - curve.min(axis=0), 1e-9)
    if time[-1] - time[0] >= duration:
        starts = time[time <= time[-1] - duration + 1e-9]
    else:
        starts = time[: max(1, time.size // 2)]
    rows = np.unique(np.linspace(0, time.size - 1, min(ALIGN_ROWS, time.size)).astype(int))
    ts, rs = time[rows], ref[rows]

    def cost(start: float) -> float:
        inside = (ts >= start - 1e-9) & (ts <= start + duration + 1e-9)
        if not inside.any():
            return math.inf
        err = (rs[inside] - planned(ts[inside] - start + t0)) / size
        return float(np.mean(err ** 2))

    step = max(1, starts.size // 300)
    coarse = range(0, starts.size, step)
    best = min(coarse, key=lambda i: cost(starts[i]))
    fine = range(max(0, best - step), min(starts.size, best + step + 1))
    best = min(fine, key=lambda i: cost(starts[i]))
    return float(starts[best] - t0)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' * (n != 1)}"


def _num(x: float) -> str:
    return f"{x:.4g}".replace("-", "−")
