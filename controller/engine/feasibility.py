"""Is an animation feasible on a robot? Position, velocity and acceleration limits, and torque.

Joint tracks are checked exactly: the extrema of a piecewise polynomial and of its derivatives are the
segment ends and the real roots of the next derivative (``PPoly.extrema``), and a jump at a key (a step
track's value, a linear track's slope) is an infinite velocity or acceleration. Rotation channels and
torque are checked on samples (every :data:`SAMPLE_DT` seconds, at most :data:`MAX_SAMPLES`). The torque
check computes the inverse dynamics on every :data:`COARSE`-th sample first and then on every sample between
two of them where the torque could come near a limit (:func:`effort_samples`): its result is that of every
sample.

What playback adds to the motion is checked too (:func:`playback_violations`): the ease-in of a motion that
starts moving, the ease-out of one that ends moving, and the loop join (see
:mod:`~servotween.controller.engine.transition`), planned exactly as the player plans them. At a playback
speed s every check applies to the motion played s times faster; reported values are the robot's (s·v,
s²·a), times are always the animation's own.

Which animation principle a violation comes from (:func:`attribute`): a motion compiled with modifiers or layers
keeps the motion as keyed and after each step (:class:`~servotween.controller.document.principles.layering.Stage`); a
violation of the motion itself (a joint beyond a position, velocity, acceleration or torque limit, or a jump) is
looked for on each stage in order with the same exact check, and the first stage that has it (the same joint,
the same quantity) is the step that made it. One already there as keyed comes from the keys and is not
attributed; nor is what playback adds (easing in or out, the loop join), which depends on the whole motion.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from .limits import JointLimits
from .transition import PlaybackPlan, Warp
from servotween.controller.document.key_ease import Corner
from servotween.controller.document.principles.layering import Stage
from servotween.controller.document.motion import BoundMotion, Motion
from servotween.interp.distinct import distinct

SAMPLE_DT = 0.002
"""Sampling step (s) for rotation channels and the torque check..."""
MAX_SAMPLES = 200_000
"""...at most this many samples (an animation longer than 400 s is sampled more coarsely)."""
COARSE = 10
"""The torque check's first pass takes every COARSE-th sample (20 ms); see :func:`effort_samples`."""
CURVATURE_SAFETY = 4.0
"""How many times the curvature the coarse samples show an interval between them is taken to bend by."""
NEAR = 0.01
"""An interval between coarse samples whose bound comes within this share of a limit is sampled in full..."""
COARSE_MOVE = 0.1
"""...and one over which a joint moves farther than this (rad or m; 0.052 rad at 150 °/s)."""

QUANTITIES = ("position", "velocity", "acceleration", "torque")


@dataclass(frozen=True)
class TorqueModel:
    """A robot's dynamics as the torque checks need them (SI, robot joint order, n joints).

    Attributes:
        hold: shape (n,), the pose of the robot joints the motion does not animate.
        required: ``(q, qd, qdd) -> effort``, arrays of shape (m, n): the torque or force each joint's actuator
            must give (the robot's inverse dynamics).
        limit: shape (n,), the largest |effort| per joint (inf for none).
        friction: shape (n,), the most Coulomb friction (friction loss) adds to each joint's effort, either way:
            the one part of the effort that is not smooth along a motion (it flips sign with a joint's
            velocity); None if unknown (the torque check then computes every sample).
    """

    hold: np.ndarray
    required: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    limit: np.ndarray
    friction: np.ndarray | None = None


@dataclass(frozen=True)
class Violation:
    """One limit a motion exceeds, in SI (rad, m, per s, per s², N·m or N).

    Attributes:
        joint: robot joint name.
        kind: what is exceeded, one of :data:`QUANTITIES`.
        value: the worst value reached (±inf for a jump at a key).
        limit: the limit it exceeds (signed: the bound on that side).
        time: when, seconds on the animation's time line.
        jump: for a jump at a key, its size (the value or slope's change), else None.
        phase: what playback adds there: ``"easing in"``, ``"easing out"`` or ``"loop join"`` (the join
            that follows ``time``, the last key); None for the motion itself.
    """

    joint: str
    kind: str
    value: float
    limit: float
    time: float
    jump: float | None = None
    phase: str | None = None

    @property
    def retimable(self) -> bool:
        """Whether slowing the motion down can remove it: a finite velocity, acceleration or torque excess of
        the motion itself (not a position, not a jump at a key, not the loop join)."""
        return self.kind != "position" and self.jump is None and self.phase != "loop join"


def corners(motion: Motion, joints: Sequence[str], scale: np.ndarray, limits: JointLimits,
            speed: float = 1.0) -> list[Corner]:
    """Every jump in velocity at a key of ``motion`` (SI, in the animation's time): each one that
    :func:`limit_violations` reports as an infinite acceleration (it reports only the largest per joint), in
    time order per joint.

    Args: as :func:`limit_violations`.
    """
    if speed != 1.0:
        limits = _at_speed(limits, speed)
    index = {name: i for i, name in enumerate(joints)}
    out: list[Corner] = []
    tracks = motion.tracks
    if tracks is not None:
        for c, col in enumerate(motion.track_columns):
            name = motion.joints[col]
            t, before, after, big = _key_jumps(tracks.select([c]).scaled(scale[index[name]]), 2)
            out += [Corner(name, float(t[k]), float(before[k]), float(after[k])) for k in np.flatnonzero(big)]
    for drive in motion.rotations:
        inner, before, after, big = _rotation_jumps(motion, drive, index, scale, limits)
        for c, col in enumerate(drive.columns):
            out += [Corner(motion.joints[col], float(inner[k]), float(before[k, c]), float(after[k, c]))
                    for k in np.flatnonzero(big[:, c])]
    return out


def limit_violations(motion: Motion, joints: Sequence[str], scale: np.ndarray,
                     limits: JointLimits, speed: float = 1.0) -> list[Violation]:
    """Every position, velocity and acceleration limit the motion exceeds (the worst per joint and kind).

    Args:
        motion: the compiled animation (file units).
        joints: robot joint names, length n; every motion joint is one of them.
        scale: shape (n,), file units → SI per robot joint.
        limits: the robot's limits (SI, robot order).
        speed: playback speed (the motion is checked as played that many times faster).
    """
    if speed != 1.0:
        slow = _at_speed(limits, speed)
        return [_from_speed(v, speed) for v in limit_violations(motion, joints, scale, slow)]
    index = {name: i for i, name in enumerate(joints)}
    out: list[Violation] = []
    tracks = motion.tracks
    if tracks is not None:
        for c, col in enumerate(motion.track_columns):
            name = motion.joints[col]
            r = index[name]
            curve = tracks.select([c]).scaled(scale[r])
            bounds = _bounds(limits, r)
            for nu, quantity in enumerate(QUANTITIES[:3]):
                worst = _worst_jump(curve, nu, name, quantity, bounds[quantity])
                if worst is not None:
                    out.append(worst)
                    continue  # an infinite value says all there is to say about this quantity
                e = curve.derivative(nu).extrema()
                lo, hi = bounds[quantity]
                v = _exceeds(name, quantity, e.min[0], e.t_min[0], e.max[0], e.t_max[0], lo, hi)
                if v is not None:
                    out.append(v)
    for drive in motion.rotations:
        out.extend(_rotation_violations(motion, drive, index, scale, limits))
    return out


def _rotation_jumps(motion, drive, index, scale, limits) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A rotation channel's corners at its interior keys (slerp's; at the first and last key the channel is at
    rest or playback eases in and out): the keys' times (k,), the joints' velocities before and after each
    (k, 3), SI per second, and which are jumps (k, 3): beyond 10⁻³ of the joint's velocity limit."""
    keys = drive.curve.x
    inner = keys[1:-1] if keys.size > 2 else keys[:0]
    inner = inner[(inner > motion.span[0]) & (inner < motion.span[1])]      # a section's: those inside it
    eps = 1e-6
    before = drive.angles(inner - eps) if inner.size else np.zeros((0, 3))
    at = drive.angles(inner) if inner.size else np.zeros((0, 3))
    after = drive.angles(inner + eps) if inner.size else np.zeros((0, 3))
    rows = [index[motion.joints[col]] for col in drive.columns]
    to_si = scale[rows] * motion.angle_scale                  # rad -> file units -> SI
    v_before, v_after = (at - before) / eps * to_si, (after - at) / eps * to_si
    big = np.abs(v_after - v_before) > 1e-3 * limits.velocity[rows]
    return inner, v_before, v_after, big


def _rotation_violations(motion, drive, index, scale, limits) -> list[Violation]:
    """A rotation channel's joints, sampled; slerp's corners at interior keys are reported as velocity jumps
    (the largest per joint)."""
    inner, before, after, big = _rotation_jumps(motion, drive, index, scale, limits)
    jumps = after - before
    t = sample_times(motion.span, avoid=drive.curve.x)
    out = []
    for c, col in enumerate(drive.columns):
        name = motion.joints[col]
        r = index[name]
        bounds = _bounds(limits, r)
        jumped = bool(big[:, c].any())
        k = int(np.argmax(np.abs(jumps[:, c]))) if jumped else 0
        for nu, quantity in enumerate(QUANTITIES[:3]):
            if quantity == "acceleration" and jumped:
                jump = float(jumps[k, c])
                lo, hi = bounds[quantity]
                out.append(Violation(name, quantity, float(np.copysign(np.inf, jump)), hi if jump > 0 else lo,
                                     float(inner[k]), jump=jump))
                continue
            values = motion.sample(t, nu)[:, col] * scale[r]
            out.extend(_sampled(name, quantity, t, values, *bounds[quantity]))
    return out


def torque_violations(motion: Motion, joints: Sequence[str], scale: np.ndarray, torque: TorqueModel,
                      speed: float = 1.0) -> list[Violation]:
    """Joints whose actuators cannot produce the torque the motion needs (sampled inverse dynamics).

    Args:
        motion, joints, scale: as for :func:`limit_violations`.
        torque: the robot's dynamics.
        speed: playback speed (velocities × speed, accelerations × speed²).
    """
    t = sample_times(motion.span, avoid=motion.key_times)
    index = {name: i for i, name in enumerate(joints)}
    cols = np.array([index[j] for j in motion.joints], dtype=int)
    q = np.tile(np.asarray(torque.hold, dtype=float), (t.size, 1))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    for nu, arr in ((0, q), (1, qd), (2, qdd)):
        arr[:, cols] = motion.sample(t, nu) * scale[cols] * speed ** nu
    breaks = [motion.key_times] + ([motion.tracks.x] if motion.tracks is not None else [])
    breaks += [drive.curve.x for drive in motion.rotations]
    friction = torque.friction[cols] if torque.friction is not None else np.full(cols.size, np.inf)
    at, values = effort_samples(t, np.sort(np.concatenate(breaks)), q[:, cols],
                                lambda i: torque.required(q[i], qd[i], qdd[i])[:, cols], torque.limit[cols], friction)
    out = []
    for c, r in enumerate(cols):
        lim = torque.limit[r]
        out.extend(_sampled(joints[r], "torque", t[at], values[:, c], -lim, lim))
    return out


def effort_samples(t: np.ndarray, breaks: np.ndarray, position: np.ndarray, effort: Callable[[np.ndarray], np.ndarray],
                   limit: np.ndarray, friction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples of a motion's effort the torque check needs: every one that can be a joint's worst beyond its
    limit, so the worst value and its time come out as from every sample (an effort within its limits
    everywhere is found so too).

    First every :data:`COARSE`-th sample (and the last), then every sample between two of them (an interval)
    where the effort could come near a limit: an interval that holds a break of the motion (a key, a curve's
    breakpoint: the acceleration jumps there, and with it the effort), one over which a joint moves more than
    :data:`COARSE_MOVE` (faster than a robot's velocity limits allow: the effort may then change faster than the
    coarse samples can show), and one whose bound reaches within :data:`NEAR` of a limit. The bound is the
    higher (lower) end of the interval, plus how far a smooth effort bends between them,
    ``CURVATURE_SAFETY × κ·h²/8`` with κ the largest second difference of the coarse samples at its ends and
    their neighbours, plus twice the joint's friction (which may flip between any two samples). A joint
    without a limit asks for no samples; an unknown friction (inf) asks for all.

    Args:
        t: the sample times, shape (m,), increasing.
        breaks: times where the motion's acceleration may jump, sorted.
        position: the joints' positions at every sample, shape (m, n), SI.
        effort: indices into ``t`` (k,) -> the effort at those samples, shape (k, n).
        limit: shape (n,), the largest |effort| per joint (inf: none).
        friction: shape (n,), see :attr:`TorqueModel.friction` (inf: unknown).

    Returns:
        the indices computed (k,), increasing, and the effort there, shape (k, n).
    """
    m = t.size
    if m <= 4 * COARSE:
        every = np.arange(m)
        return every, effort(every)
    coarse = np.arange(0, m, COARSE)
    if coarse[-1] != m - 1:
        coarse = np.append(coarse, m - 1)
    ends = effort(coarse)
    tc = t[coarse]
    h = np.diff(tc)[:, None]
    bend = np.zeros_like(ends)              # |second difference| at each coarse sample (the ends: the next one's)
    bend[1:-1] = np.abs(2.0 * ((ends[2:] - ends[1:-1]) / h[1:] - (ends[1:-1] - ends[:-2]) / h[:-1])
                        / (h[1:] + h[:-1]))
    bend[0], bend[-1] = bend[1], bend[-2]
    kappa = np.maximum(bend[:-1], bend[1:])                 # per interval: its ends and their neighbours
    kappa[1:] = np.maximum(kappa[1:], bend[:-2])
    kappa[:-1] = np.maximum(kappa[:-1], bend[2:])
    slack = CURVATURE_SAFETY * kappa * h * h / 8.0 + 2.0 * friction + NEAR * limit
    bounded = np.isfinite(limit)
    near = ((np.maximum(ends[:-1], ends[1:]) + slack >= limit)
            | (np.minimum(ends[:-1], ends[1:]) - slack <= -limit))[:, bounded].any(axis=1)
    near |= np.searchsorted(breaks, tc[1:], side="right") > np.searchsorted(breaks, tc[:-1], side="left")
    near |= np.abs(np.diff(position[coarse], axis=0)).max(axis=1, initial=0.0) > COARSE_MOVE
    inside = np.zeros(m, dtype=bool)                        # the samples of the intervals to sample in full
    interval = np.minimum(np.arange(m) // COARSE, near.size - 1)
    inside[near[interval]] = True
    inside[coarse] = False
    more = np.flatnonzero(inside)
    if not more.size:
        return coarse, ends
    at = np.concatenate([coarse, more])
    order = np.argsort(at, kind="stable")
    return at[order], np.concatenate([ends, effort(more)])[order]


def playback_violations(motion: BoundMotion, plan: PlaybackPlan, joints: Sequence[str], limits: JointLimits,
                        torque: TorqueModel | None = None, speed: float = 1.0) -> list[Violation]:
    """The limits what playback adds to the motion exceeds: its ease-in, ease-out and loop join.

    Args:
        motion: the motion on the robot (SI, robot order; joints it does not animate held).
        plan: the player's plan for it (:func:`~servotween.controller.engine.transition.plan_playback`, made
            with the limits divided by speed and speed²).
        joints: robot joint names, length n.
        torque: the robot's dynamics (see :func:`torque_violations`); None skips torque.
        speed: playback speed.

    The warps run along the motion's own path (no new positions), so they are checked for velocity,
    acceleration and torque on samples every :data:`SAMPLE_DT` s of playback time (at least
    :data:`~servotween.controller.engine.transition.WARP_SAMPLES`); the join's position, velocity and
    acceleration exactly, its torque on samples. Each violation's ``time`` is the animation time of the
    worst sample (the last key for the join) and its ``phase`` says which part it is.
    """
    out: list[Violation] = []
    for warp in (plan.ease_in, plan.ease_out):
        if warp is not None:
            out += _warp_violations(motion, warp, joints, limits, torque, speed)
    if plan.join is not None:
        out += _join_violations(motion, plan.join, joints, limits, torque, speed)
    return out


def _warp_violations(motion, warp: Warp, joints, limits, torque: TorqueModel | None, speed) -> list[Violation]:
    from .transition import WARP_SAMPLES

    m = max(WARP_SAMPLES, min(MAX_SAMPLES, int(np.ceil(warp.duration / SAMPLE_DT)) + 1))
    u = np.linspace(0.0, warp.duration, m)
    tau, q, qd, qdd = warp.states(motion, u)
    qd, qdd = qd * speed, qdd * speed * speed
    phase = "easing in" if warp.kind == "in" else "easing out"
    found: list[Violation] = []
    for r in motion.animated:
        bounds = _bounds(limits, r)
        for quantity, values in (("velocity", qd[:, r]), ("acceleration", qdd[:, r])):
            found += _sampled(joints[r], quantity, tau, values, *bounds[quantity])
    if torque is not None:
        effort = torque.required(q, qd, qdd)
        for r in motion.animated:
            found += _sampled(joints[r], "torque", tau, effort[:, r], -torque.limit[r], torque.limit[r])
    return [replace(v, phase=phase) for v in found]


def _join_violations(motion, join, joints, limits, torque: TorqueModel | None, speed) -> list[Violation]:
    t_end = float(motion.span[1])
    found: list[Violation] = []
    for r in motion.animated:
        bounds = _bounds(limits, r)
        for nu, quantity in enumerate(QUANTITIES[:3]):
            e = join.select([r]).derivative(nu).extrema()
            k = speed ** nu
            lo, hi = bounds[quantity]
            v = _exceeds(joints[r], quantity, e.min[0] * k, t_end, e.max[0] * k, t_end, lo, hi)
            if v is not None:
                found.append(v)
    if torque is not None:
        T = join.span[1]
        u = np.linspace(0.0, T, max(33, min(MAX_SAMPLES, int(np.ceil(T / SAMPLE_DT)) + 1)))
        effort = torque.required(join(u), join(u, 1) * speed, join(u, 2) * speed * speed)
        for r in motion.animated:
            found += _sampled(joints[r], "torque", np.full(u.size, t_end), effort[:, r], -torque.limit[r],
                              torque.limit[r])
    return [replace(v, phase="loop join") for v in found]


# ----------------------------------------------------------------------------------------------- helpers

def _at_speed(limits: JointLimits, speed: float) -> JointLimits:
    """The limits a motion played ``speed`` times faster must meet in its own time."""
    return JointLimits(limits.lower, limits.upper, limits.velocity / speed, limits.acceleration / speed ** 2)


def _from_speed(v: Violation, speed: float) -> Violation:
    """A violation found against :func:`_at_speed` limits, in the robot's terms."""
    k = {"position": 1.0, "velocity": speed, "acceleration": speed * speed}.get(v.kind, 1.0)
    jump_k = {"velocity": 1.0, "acceleration": speed}.get(v.kind, 1.0)   # a position step stays a step
    return replace(v, value=v.value * k, limit=v.limit * k, jump=None if v.jump is None else v.jump * jump_k)


def _bounds(limits: JointLimits, r: int) -> dict[str, tuple[float, float]]:
    v, a = limits.velocity[r], limits.acceleration[r]
    return {"position": (limits.lower[r], limits.upper[r]), "velocity": (-v, v), "acceleration": (-a, a)}


def _key_jumps(curve, nu: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The one-channel curve's (nu − 1)-th derivative before and after each interior breakpoint (for the
    position, nu = 1, also at the last one: the value the curve holds from there, a step's last key), shape
    (k,) each with the times, and which are jumps (beyond 10⁻⁹ of its largest value at a breakpoint, at least
    1): each makes the nu-th derivative infinite (nu >= 1)."""
    t, left, right = curve.sides(nu - 1)
    before, after = left[:, 0], right[:, 0]
    if nu == 1:
        reach = np.polyval(curve.c[:, -1, 0], curve.x[-1] - curve.x[-2])   # the last segment, at its end
        t, before, after = np.append(t, curve.x[-1]), np.append(before, reach), np.append(after, curve.end[0])
    scale_ = max(1.0, float(np.max(np.abs(curve.derivative(nu - 1).c[-1]))))
    return t, before, after, np.abs(after - before) > 1e-9 * scale_


def _worst_jump(curve, nu: int, name: str, quantity: str, bounds: tuple[float, float]) -> Violation | None:
    """A jump of the (nu − 1)-th derivative at a key makes the nu-th infinite (nu >= 1): the largest (its limit:
    the bound of ``bounds`` on the jump's side)."""
    if nu == 0:
        return None
    t, left, right, big = _key_jumps(curve, nu)
    if not big.any():
        return None
    jump = right - left
    k = int(np.argmax(np.abs(jump) * big))
    j = float(jump[k])
    return Violation(name, quantity, float(np.copysign(np.inf, j)), bounds[1] if j > 0 else bounds[0], float(t[k]),
                     jump=j)


def _exceeds(name, quantity, vmin, tmin, vmax, tmax, lo, hi) -> Violation | None:
    over = vmax - hi if np.isfinite(hi) else -np.inf
    under = lo - vmin if np.isfinite(lo) else -np.inf
    if max(over, under) <= 1e-12 * max(1.0, abs(lo), abs(hi)):
        return None
    if over >= under:
        return Violation(name, quantity, float(vmax), float(hi), float(tmax))
    return Violation(name, quantity, float(vmin), float(lo), float(tmin))


def _sampled(name, quantity, t, values, lo, hi) -> list[Violation]:
    i, j = int(np.argmin(values)), int(np.argmax(values))
    v = _exceeds(name, quantity, values[i], t[i], values[j], t[j], lo, hi)
    return [] if v is None else [v]


def sample_times(span: tuple[float, float], avoid=()) -> np.ndarray:
    """Every SAMPLE_DT over the span, less the samples within 1 ms of a time in ``avoid`` (keys, where a
    rotation channel's velocity may have a corner that samples of derivatives would blow up). When that
    leaves none (keys closer than 2 ms, or a single key), the midpoints between the avoided times, or the
    span's ends."""
    n = min(MAX_SAMPLES, max(2, int(np.ceil((span[1] - span[0]) / SAMPLE_DT)) + 1))
    t = np.linspace(span[0], span[1], n)
    avoid = distinct(np.asarray(avoid, dtype=float))
    if not avoid.size:
        return t
    i = np.searchsorted(avoid, t)
    below, above = avoid[np.maximum(i - 1, 0)], avoid[np.minimum(i, avoid.size - 1)]
    nearest = np.minimum(np.abs(t - below), np.abs(above - t))
    kept = t[nearest > 1e-3]
    if kept.size:
        return kept
    mid = 0.5 * (avoid[:-1] + avoid[1:])
    mid = mid[(mid >= span[0]) & (mid <= span[1])]
    return mid if mid.size else t


# ------------------------------------------------------------------------------------------- attribution

def attribute(motion: Motion, violations: Sequence[Violation], joints: Sequence[str], scale: np.ndarray,
              limits: JointLimits, speed: float = 1.0, torque: TorqueModel | None = None) -> list[Stage | None]:
    """Per violation, the step it first appears after (None: as keyed, from playback, or no steps).

    Args: as :func:`limit_violations` and :func:`torque_violations` (``torque``: None when torque is not
        checked).
    """
    stages = motion.stages
    if not stages or not violations:
        return [None] * len(violations)
    found: dict[int, set[tuple[str, str]]] = {}

    def has(i: int, v: Violation) -> bool:
        if i not in found:
            m = stages[i].motion
            here = limit_violations(m, joints, scale, limits, speed=speed)
            if torque is not None and any(u.kind == "torque" for u in violations):
                here += torque_violations(m, joints, scale, torque, speed=speed)
            found[i] = {(u.joint, u.kind) for u in here}
        return (v.joint, v.kind) in found[i]

    out: list[Stage | None] = []
    for v in violations:
        first = None
        if v.phase is None:
            first = next((i for i in range(len(stages)) if v.joint in stages[i].motion.joints and has(i, v)), None)
        out.append(stages[first] if first else None)
    return out
