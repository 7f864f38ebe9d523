"""Playback as a state machine advanced once per control tick (no threads, no I/O, no clock of its own).

The player walks a timeline ``[blend-in][ease-in][motion][join][motion]…[ease-out]`` with a playback
clock u that advances by ``s·dt`` per tick, where ``s`` is the playback speed. Pause, resume, speed changes
and stop only move the speed's target; ``s`` follows it at a bounded rate, so none of them makes a
velocity step.

- Blend-in: a quintic from the measured pose at rest to the motion's first pose at rest, as short as
  possible within 90 % of the limits (see :mod:`.transition`). Rest to rest, every joint moves
  monotonically from where it is to where the animation starts: no backswing.
- Ease-in / ease-out: when the motion starts (ends) moving, its first (last) stretch is played with a
  clock rate rising from 0 (falling to 0), planned within 90 % of the acceleration limits
  (:class:`~.transition.Warp`): the joints start and stop at rest on the animation's own path and the
  last key is reached exactly. Only the first loop eases in and only the last eases out.
- Loop joins: when a loop ends and another follows, a quintic of the same rule from the end state to
  the start state, unless the two are the same (then the timeline wraps directly).
- Speed ramp: per tick, |Δs| ≤ r·dt with r = min(1/ramp_time, ½·min_j a_j/|q̇_j|), q̇ the timeline's
  velocity (per unit u) at the current u, so the velocity change a ramp causes (q̇·ṡ) stays within half
  the acceleration limit. q̇ is the chord of the last u step (no extra curve evaluation per tick).
- Transitions are planned for the speed at planning time (limits divided by s and s²); at another
  speed, or where ramping adds to the motion's own acceleration, the SafetyFilter has the last word.
- When the last loop ends the player holds the last pose and is done; after stop() it holds the pose
  where the speed reached 0.
- Live edits: :meth:`Player.set_limits` takes new limits at any tick (speed ramps and transitions planned from
  then on use them); :meth:`Player.replace_motion` continues with an edited motion from the same animation
  time, through a quintic onto the new motion where it will be by the transition's end (see
  :func:`~.transition.plan_retarget`); during the blend-in or a join the transition goes where they were
  going, on the new motion, and during the ease-out to its last pose at rest.
- Live edits planned off the control loop: planning a motion and its transition takes milliseconds of Python,
  longer than a tick may wait. :meth:`Player.snapshot` (cheap, between ticks) says where the timeline is;
  :func:`prepare_motion` (any thread; it only reads the snapshot and the motion) plans the edit for a point
  of the current stretch a little ahead, :data:`PREPARE_AHEAD` s of wall time at the target speed;
  :meth:`Player.commit` (between ticks, cheap) schedules it when the player is still before that point on
  the same stretch, and the step that reaches the point switches: the transition starts from the old
  motion's exact state there (position, velocity and acceleration), so it joins without a step wherever the
  tick falls. When the commit finds the plan out of date it returns False and the caller replaces the motion
  in place (:meth:`Player.replace_motion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .limits import JointLimits
from servotween.controller.document.motion import BoundMotion
from servotween.interp import PPoly
from .transition import PlaybackPlan, Warp, plan_playback, plan_retarget, plan_transition


class Phase(Enum):
    """What the player is doing (PAUSED and STOPPING from the request on, while the speed ramps)."""

    BLEND_IN = "blend-in"
    EASING_IN = "easing in"
    PLAYING = "playing"
    EASING_OUT = "easing out"
    JOINING = "joining"
    PAUSED = "paused"
    STOPPING = "stopping"
    FINISHED = "finished"


_BLEND, _EASE_IN, _MOTION, _JOIN, _EASE_OUT, _END, _RETARGET = range(7)
_RAMP_SHARE = 0.5  # share of the acceleration limit a speed ramp may use
_MIN_DU = 1e-12    # τ steps shorter than this do not update the velocity estimate
PREPARE_AHEAD = 0.4
"""How far ahead (s of wall time, at the target speed) a prepared edit starts: the snapshot's age (the UI
callback's interval), the planning and the wait for the next commit must fit in it."""


@dataclass(frozen=True)
class Snapshot:
    """Where a player's timeline was at one moment between ticks (:meth:`Player.snapshot`); read-only.

    Attributes:
        motion, limits, target, loops, loop: what it plays, its limits, target speed, loop count and
            current loop.
        tau: the animation time on the current stretch at clock rate 1 (s); None anywhere else (blend-in,
            warps, joins, a live edit's transition, done).
        stretch_end: where that stretch ends (s of τ: the ease-out's start on the last pass, else the
            motion's end).
    """

    motion: BoundMotion
    limits: JointLimits
    target: float
    loops: int
    loop: int
    tau: float | None
    stretch_end: float


@dataclass(frozen=True)
class PreparedMotion:
    """An edit planned off the control loop by :func:`prepare_motion`, for :meth:`Player.commit`.

    Attributes:
        old: the motion it replaces (the snapshot's); ``limits`` the limits it is planned for, ``target`` the
            target speed, ``loop`` the loop it switches in.
        at: the animation time (s) on the old motion's stretch where it switches.
        motion, plan, first, span: the new motion, its warps and join, its first state and span.
        curve, length, to: the transition from the old motion's state at ``at`` onto the new motion (None
            when they are the same state), its length (s of playback time), and where it leads.
    """

    old: BoundMotion
    limits: JointLimits
    target: float
    loop: int
    at: float
    motion: BoundMotion
    plan: PlaybackPlan
    first: tuple[np.ndarray, np.ndarray, np.ndarray]
    span: tuple[float, float]
    curve: PPoly | None
    length: float
    to: tuple[str, float]


@dataclass(frozen=True)
class PreparedLimits:
    """The plan (warps, loop join) of the motion playing under new limits, made off the control loop by
    :func:`prepare_limits` for :meth:`Player.set_limits`; used only if the player still plays that motion at
    that target speed."""

    motion: BoundMotion
    limits: JointLimits
    target: float
    plan: PlaybackPlan


def prepare_limits(snapshot: Snapshot, limits: JointLimits) -> PreparedLimits:
    """Plan the snapshot's motion for ``limits`` as :meth:`Player.set_limits` would. Pure: safe in any thread."""
    s = snapshot.target
    return PreparedLimits(snapshot.motion, limits, s, plan_playback(snapshot.motion, limits.velocity / s,
                                                                    limits.acceleration / (s * s),
                                                                    loops=snapshot.loops))


def prepare_motion(snapshot: Snapshot, motion: BoundMotion, limits: JointLimits | None = None,
                   ahead: float = PREPARE_AHEAD) -> PreparedMotion | None:
    """Plan replacing the snapshot's motion with ``motion`` (and its limits with ``limits``, if given) at the
    animation time ``ahead`` s of wall time (at the target speed) past the snapshot, as
    :meth:`Player.replace_motion` would plan it there. Pure: safe in any thread.

    Returns:
        the plan, or None when the snapshot is not on a stretch at clock rate 1 with that much of it left (the
        caller then replaces the motion in place).
    """
    if snapshot.tau is None or motion.n_joints != snapshot.motion.n_joints:
        return None
    at = snapshot.tau + ahead * snapshot.target
    if at > snapshot.stretch_end:
        return None
    limits = snapshot.limits if limits is None else limits
    s = snapshot.target
    velocity, acceleration = limits.velocity / s, limits.acceleration / (s * s)
    t0, t1 = (float(x) for x in motion.span)
    plan = plan_playback(motion, velocity, acceleration, loops=snapshot.loops)
    last_pass = snapshot.loops != 0 and snapshot.loop >= snapshot.loops
    curve, length, to = _onto_motion(snapshot.motion.sample(at), motion, at, plan.ease_out if last_pass else None,
                                     velocity, acceleration)
    return PreparedMotion(snapshot.motion, limits, s, snapshot.loop, at, motion, plan, motion.sample(t0),
                          (t0, t1), curve, length, to)


def _onto_motion(state: tuple[np.ndarray, np.ndarray, np.ndarray], motion: BoundMotion, at: float,
                 ease_out: Warp | None, velocity: np.ndarray,
                 acceleration: np.ndarray) -> tuple[PPoly | None, float, tuple[str, float]]:
    """The transition from ``state`` onto ``motion`` where it will be when the transition ends, its clock
    running on from the animation time ``at`` (s), within this pass's stretch at clock rate 1 (up to
    ``ease_out``'s start when given, the last pass's: past it the join, the ease-out or the end go on from the
    stretch's end state, so a transition that would end later ends there). Returns the transition (None: none
    needed), its length (s of playback time) and where it leads (``("motion", animation time)``)."""
    t0, t1 = (float(x) for x in motion.span)
    end = ease_out.start if ease_out is not None else t1
    end = max(t0, end)
    curve, length = plan_retarget(state, lambda T: motion.sample(min(max(at + T, t0), end)), velocity,
                                  acceleration)
    return curve, length, ("motion", min(max(at + length, t0), end))


class Player:
    """Plays a BoundMotion: ``start(measured)`` once, then ``step(dt)`` every tick.

    Args:
        motion: what to play (SI, robot joint order).
        limits: the robot's limits (SI); they shape the transitions and the speed ramps.
        loops: how many times to play the motion; 0 plays until :meth:`stop`.
        speed: playback speed factor (> 0), 1 = as authored.
        ramp_time: seconds the speed takes to go from 0 to 1 at most (>= 0; 0: as fast as the
            acceleration rule allows).

    Raises:
        ValueError: on a bad argument (message says which).
    """

    def __init__(self, motion: BoundMotion, limits: JointLimits, loops: int = 1, speed: float = 1.0,
                 ramp_time: float = 0.5):
        if isinstance(loops, bool) or not isinstance(loops, (int, np.integer)) or loops < 0:
            raise ValueError(f"loops must be a whole number >= 0, got {loops!r}")
        _check_speed(speed)
        if not (math.isfinite(ramp_time) and ramp_time >= 0):
            raise ValueError(f"ramp_time must be a number of seconds >= 0, got {ramp_time!r}")
        if motion.n_joints != limits.n_joints:
            raise ValueError(f"motion drives {motion.n_joints} joints, limits are for {limits.n_joints}")
        self.limits = limits
        self._loops = int(loops)
        self._target = float(speed)
        self._rate_cap = 1.0 / ramp_time if ramp_time > 0 else math.inf
        self._inv_acc = (1.0 / limits.acceleration).tolist()
        self._seg = _BLEND
        self._bind(motion)
        self._ret: PPoly | None = None   # a live edit's transition (segment _RETARGET), its length, where it
        self._tr = 0.0                   # leads and the animation time it started at (None: not on the motion)
        self._ret_to: tuple[str, float] = ("pass", 0.0)
        self._ret_tau: float | None = None
        self._replan = False             # limits changed during a join or warp: plan again when it ends
        self._replan_with: PreparedLimits | None = None   # with this plan, if it still fits then
        self._switch: PreparedMotion | None = None   # a committed edit, taken where the timeline reaches it
        self._out = np.empty(motion.n_joints)
        self._blend: PPoly | None = None
        self._tb = 0.0
        self._started = False
        self._reset_clock()

    def _bind(self, motion: BoundMotion) -> None:
        """Take ``motion`` and plan what depends on it: span, first state, warps and the loop join."""
        self.motion = motion
        self._t0, self._t1 = (float(x) for x in motion.span)
        self._dur = self._t1 - self._t0
        self._first = motion.sample(self._t0)
        self._plan()

    def _plan(self, prepared: PreparedLimits | None = None) -> None:
        """Plan the warps and the join (or take ``prepared``'s plan, when it is for this motion, these limits
        and this target speed)."""
        if (prepared is not None and prepared.motion is self.motion and prepared.target == self._target
                and prepared.limits.same(self.limits)):
            self.plan: PlaybackPlan = prepared.plan
        else:
            self.plan = plan_playback(self.motion, *self._scaled_limits(), loops=self._loops)
        self._join = self.plan.join
        self._tj = self._join.span[1] if self._join is not None else 0.0
        self._ein: Warp | None = self.plan.ease_in
        self._eout: Warp | None = self.plan.ease_out

    def _scaled_limits(self) -> tuple[np.ndarray, np.ndarray]:
        s = self._target
        return self.limits.velocity / s, self.limits.acceleration / (s * s)

    def _reset_clock(self) -> None:
        self._seg = _BLEND
        self._u = 0.0          # time within the current timeline segment (s of playback time)
        self._loop = 1
        self._m0, self._m1 = self._t0, self._t1   # the current pass's stretch at clock rate 1 (τ, s)
        self._s = self._target
        self._paused = False
        self._stopping = False
        self._done = False
        self._elapsed = 0.0    # real time (s) stepped through since start()
        self._loop_ends: list[float] = []

    # ------------------------------------------------------------------------------------ control
    def start(self, measured: np.ndarray) -> None:
        """Plan the blend-in from ``measured`` (shape (n,), SI, at rest) and rewind to its start."""
        m = np.array(measured, dtype=float)
        if m.shape != self._out.shape or not np.all(np.isfinite(m)):
            raise ValueError(f"measured pose must be finite with shape {self._out.shape}, got {measured!r}")
        zero = np.zeros_like(m)
        self._blend = plan_transition((m, zero, zero), (self._first[0], zero, zero), *self._scaled_limits())
        self._tb = self._blend.span[1] if self._blend is not None else 0.0
        self._reset_clock()
        if self._blend is None:
            self._enter_pass()
        self._started = True
        self._evaluate()
        self._q_new = self._out.tolist()   # the last two distinct timeline positions and their τ step:
        self._q_old = self._q_new          # the chord velocity estimate for the speed ramp
        self._du_old = 1.0

    def pause(self) -> None:
        """Ramp the speed to 0 and hold there until :meth:`resume`."""
        self._paused = True

    def resume(self) -> None:
        """Ramp the speed back to :attr:`target_speed`."""
        self._paused = False

    def toggle_pause(self) -> None:
        self._paused = not self._paused

    def set_speed(self, speed: float) -> None:
        """Request playback speed ``speed`` (> 0); reached through the ramp. Raises ValueError."""
        _check_speed(speed)
        self._target = float(speed)

    def set_limits(self, limits: JointLimits, prepared: PreparedLimits | None = None) -> None:
        """Use ``limits`` (SI, same joints) from now on: the speed ramp's bound at once, and the transitions
        and warps planned from now on (planned again now, or when the join or warp under way ends; one under
        way keeps its plan: the safety filter has the last word). ``prepared``: that plan made off the control
        loop (:func:`prepare_limits`), taken instead of planning when it still fits. Raises ValueError on
        another joint count."""
        self._check_joints(limits)
        if limits.same(self.limits):
            return                      # nothing to plan again (an edit of gains or speed only)
        if self._switch is not None:    # a committed edit planned for the old limits: take it now, in place
            self.replace_motion(self._switch.motion, limits=limits)
            return
        self._use_limits(limits)
        if self._seg in (_JOIN, _EASE_IN, _EASE_OUT):
            self._replan = True
            self._replan_with = prepared
        else:
            self._plan(prepared)

    def _check_joints(self, limits: JointLimits) -> None:
        if limits.n_joints != self.limits.n_joints:
            raise ValueError(f"limits are for {limits.n_joints} joints, the player has {self.limits.n_joints}")

    def _use_limits(self, limits: JointLimits) -> None:
        """Take ``limits`` (SI, same joints) for what is planned from now on and the speed ramp's bound."""
        self.limits = limits
        self._inv_acc = (1.0 / limits.acceleration).tolist()

    def replace_motion(self, motion: BoundMotion, limits: JointLimits | None = None) -> float:
        """Continue with ``motion`` (an edited animation, same joints) from the same animation time.

        On the motion (playing, easing in): a quintic from the present state (position, velocity,
        acceleration) onto ``motion`` where it will be when the quintic ends, the animation's clock running on
        (at most to the end of this pass's stretch at full clock rate, where the join, the ease-out or the
        end take over). During the blend-in or a loop join: onto where they lead on ``motion`` (its first
        pose at rest, its first state). During the ease-out: onto its last pose at rest, and done. Every
        transition is as short as 90 % of the limits (at the current target speed) allow; warps and joins
        are planned again for the new motion. Before :meth:`start` the motion is simply replaced; once done,
        nothing changes.

        ``limits``: new limits taken at the same time, as :meth:`set_limits` first would take them (the motion
        is planned once, for them).

        Returns:
            the transition's length in playback time (s; 0 when none was needed or nothing changed).
        """
        if motion.n_joints != self.motion.n_joints:
            raise ValueError(f"motion drives {motion.n_joints} joints, the player {self.motion.n_joints}")
        self._switch = None             # a committed edit not yet reached: this newer one replaces it
        if limits is not None and not limits.same(self.limits):
            self._check_joints(limits)
            self._use_limits(limits)
            if self._done:
                self._plan()            # as set_limits would: nothing else is planned once done
        if not self._started:
            self._bind(motion)
            return 0.0
        if self._done:
            return 0.0
        seg = self._seg
        state = self._state()
        on_motion = seg in (_MOTION, _EASE_IN) or (seg == _RETARGET and self._ret_tau is not None)
        tau = self.animation_time if on_motion else None
        self._bind(motion)
        self._replan = False
        velocity, acceleration = self._scaled_limits()
        zero = np.zeros_like(self._first[0])
        ret: PPoly | None
        if tau is not None:
            ret, length, to = _onto_motion(state, motion, tau, self._eout if self._last_pass() else None,
                                           velocity, acceleration)
        else:
            kind = self._ret_to[0] if seg == _RETARGET else None
            if seg == _EASE_OUT or kind == "end":
                end: tuple[np.ndarray, np.ndarray, np.ndarray] = (motion.sample(self._t1)[0], zero, zero)
                to = ("end", 0.0)
            elif seg == _BLEND or (kind == "pass" and self._loop == 1):
                end, to = (self._first[0], zero, zero), ("pass", 0.0)
            else:                                   # a join, or a transition into one
                end, to = self._first, ("pass", 0.0)
            ret = plan_transition(state, end, velocity, acceleration)
            length = ret.span[1] if ret is not None else 0.0
        self._ret, self._tr, self._ret_to, self._ret_tau = ret, length, to, tau
        if ret is not None:
            self._seg, self._u = _RETARGET, 0.0
        else:
            self._u = 0.0
            self._leave_retarget()
        self._evaluate()
        return length

    def snapshot(self) -> Snapshot:
        """Where the timeline is now, for :func:`prepare_motion` in another thread (cheap)."""
        on_stretch = self._started and not self._done and self._seg == _MOTION and self._switch is None
        return Snapshot(self.motion, self.limits, self._target, self._loops, self._loop,
                        self._m0 + self._u if on_stretch else None, self._m1)

    def commit(self, prepared: PreparedMotion) -> bool:
        """Schedule ``prepared`` (see :func:`prepare_motion`): the step that reaches its animation time switches
        to its motion and transition, planning nothing. Its limits take effect now (the speed ramp's bound);
        the old motion's own plan is not needed again before the switch.

        Returns:
            False, changing nothing, when it no longer fits: another motion, limits or target speed than it
            was planned for, another loop, or the timeline not on that stretch before its point (the caller
            then replaces the motion in place).
        """
        if not (self._started and not self._done and self._seg == _MOTION and self._switch is None
                and prepared.old is self.motion and prepared.target == self._target
                and prepared.loop == self._loop and self._m0 + self._u < prepared.at <= self._m1):
            return False
        if not prepared.limits.same(self.limits):
            self._use_limits(prepared.limits)
        self._replan = False
        self._switch = prepared
        return True

    def _take_switch(self, u: float) -> float:
        """Switch to the committed edit, the timeline ``u`` s into the current stretch (at or past its point);
        returns the time into the segment it leads to."""
        sw = self._switch
        assert sw is not None
        self._switch = None
        over = self._m0 + u - sw.at
        self.motion = sw.motion
        self._t0, self._t1 = sw.span
        self._dur = self._t1 - self._t0
        self._first = sw.first
        self.plan = sw.plan
        self._join = sw.plan.join
        self._tj = self._join.span[1] if self._join is not None else 0.0
        self._ein, self._eout = sw.plan.ease_in, sw.plan.ease_out
        self._ret, self._tr, self._ret_to, self._ret_tau = sw.curve, sw.length, sw.to, sw.at
        self._u = over
        if sw.curve is not None:
            self._seg = _RETARGET
        else:
            self._leave_retarget()
        return self._u

    def _leave_retarget(self) -> None:
        """Go where the transition of a live edit leads (the playback time past it is already in ``_u``)."""
        kind, tau = self._ret_to
        self._ret = None
        if kind == "motion":
            self._m0 = self._t0
            self._m1 = self._eout.start if (self._eout is not None and self._last_pass()) else self._t1
            self._seg = _MOTION
            self._u += tau - self._m0
        elif kind == "end":
            self._finish()
        else:
            self._enter_pass()

    def _state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of the timeline now, shape (n,) each, SI per unit of playback
        time."""
        seg, u = self._seg, self._u
        if seg == _MOTION:
            return self.motion.sample(self._m0 + u)
        if seg in (_EASE_IN, _EASE_OUT):
            warp = self._ein if seg == _EASE_IN else self._eout
            assert warp is not None
            _, q, qd, qdd = warp.states(self.motion, np.array([u]))
            return q[0], qd[0], qdd[0]
        curve = {_BLEND: self._blend, _JOIN: self._join, _RETARGET: self._ret}.get(seg)
        if curve is None:
            pos = self._out.copy()
            return pos, np.zeros_like(pos), np.zeros_like(pos)
        t = np.array([u])
        return curve(t, 0)[0], curve(t, 1)[0], curve(t, 2)[0]

    def stop(self) -> None:
        """Ramp the speed to 0, then be done (holding that pose). Overrides pause and resume."""
        self._stopping = True
        if self._started and self._s == 0.0:
            self._done = True

    # --------------------------------------------------------------------------------------- tick
    def step(self, dt: float) -> np.ndarray:
        """Advance by the real time ``dt`` (s, >= 0) since the previous tick.

        Returns:
            desired positions, shape (n,), SI — a view of an internal buffer, overwritten by the next
            call (copy it to keep it).
        """
        if not self._started:
            raise RuntimeError("Player.step() before start()")
        if not (dt >= 0 and dt != math.inf):
            raise ValueError(f"tick length must be finite and >= 0, got {dt}")
        if self._done or dt == 0:
            return self._out
        s = self._s
        goal = 0.0 if (self._paused or self._stopping) else self._target
        if s != goal:
            rate = self._rate_cap
            w = max(abs(x - y) * ia for x, y, ia in zip(self._q_new, self._q_old, self._inv_acc))
            w /= self._du_old
            if w > 0:
                rate = min(rate, _RAMP_SHARE / w)
            ds = rate * dt
            if abs(goal - s) <= ds * (1 + 1e-9):  # snap: no leftover of rounding
                s_new = goal
            else:
                s_new = s + ds if goal > s else s - ds
        else:
            s_new = s
        du = 0.5 * (s + s_new) * dt  # exact for the linear ramp within the tick
        self._s = s_new
        self._tick = (self._elapsed, dt, du)
        self._elapsed += dt
        if du > 0:
            self._advance(du)
            self._evaluate()
            if du > _MIN_DU:
                self._q_old = self._q_new
                self._q_new = self._out.tolist()
                self._du_old = du
        if self._stopping and s_new == 0.0:
            self._done = True
        return self._out

    def _last_pass(self) -> bool:
        return self._loops != 0 and self._loop >= self._loops

    def _enter_pass(self) -> None:
        """Begin the current loop's pass: its ease-in (first loop) or its stretch at clock rate 1."""
        ein = self._ein if self._loop == 1 else None
        self._m0 = ein.end if ein is not None else self._t0
        self._m1 = self._eout.start if (self._eout is not None and self._last_pass()) else self._t1
        self._seg = _EASE_IN if ein is not None else _MOTION

    def _finish(self) -> None:
        self._seg = _END
        self._done = True

    def _advance(self, du: float) -> None:
        u = self._u + du
        while True:
            seg = self._seg
            if seg == _BLEND:
                if u < self._tb:
                    break
                u -= self._tb
                self._enter_pass()
            elif seg == _EASE_IN:
                assert self._ein is not None
                if u < self._ein.duration:
                    break
                u -= self._ein.duration
                self._seg = _MOTION
                self._replanned()
            elif seg == _MOTION:
                if self._switch is not None and self._m0 + u >= self._switch.at:
                    u = self._take_switch(u)
                    continue
                length = self._m1 - self._m0
                if u < length:
                    break
                if self._last_pass() or self._dur <= 0:
                    if self._eout is not None and self._dur > 0:
                        u -= length
                        self._seg = _EASE_OUT
                        continue
                    u = length
                    self._finish()
                    break
                u -= length
                remaining = (self._loops - self._loop) if self._loops else math.inf   # passes after this one
                period = self._dur + self._tj
                skip = int(min(u // period, remaining - 1))       # whole middle cycles in one tick
                for _ in range(max(0, skip)):
                    self._end_loop(u)
                    u -= period
                self._end_loop(u)
                if self._join is not None:
                    self._seg = _JOIN
                else:
                    self._enter_pass()
            elif seg == _JOIN:
                if u < self._tj:
                    break
                u -= self._tj
                self._enter_pass()
                self._replanned()
            elif seg == _RETARGET:
                if u < self._tr:
                    break
                self._u = u - self._tr
                self._leave_retarget()
                u = self._u
            elif seg == _EASE_OUT:
                assert self._eout is not None
                if u < self._eout.duration:
                    break
                u = self._eout.duration
                self._finish()
                break
            else:
                break
        self._u = u

    def _replanned(self) -> None:
        """Limits changed while a join or a warp was under way: plan what comes next with them now."""
        if self._replan:
            self._replan = False
            self._plan(self._replan_with)
            self._replan_with = None

    def _end_loop(self, past: float) -> None:
        """The current loop ended ``past`` s of τ before the end of this tick's advance: record when."""
        t, dt, du = self._tick
        self._loop_ends.append(t + dt * max(0.0, 1.0 - past / du) if du > 0 else t + dt)
        self._loop += 1

    def _evaluate(self) -> None:
        seg, out = self._seg, self._out
        if seg == _MOTION:
            self.motion.position(self._m0 + self._u, out)
        elif seg == _BLEND:
            assert self._blend is not None
            self._blend.at(self._u, out)
        elif seg == _JOIN:
            assert self._join is not None
            self._join.at(self._u, out)
        elif seg == _EASE_IN:
            assert self._ein is not None
            self.motion.position(self._ein.tau_at(self._u), out)
        elif seg == _EASE_OUT:
            assert self._eout is not None
            self.motion.position(self._eout.tau_at(self._u), out)
        elif seg == _RETARGET:
            ret = self._ret
            assert ret is not None
            ret.at(self._u, out)
        else:
            self.motion.position(self._t1, out)

    # ------------------------------------------------------------------------------------- status
    @property
    def phase(self) -> Phase:
        if self._done:
            return Phase.FINISHED
        if self._stopping:
            return Phase.STOPPING
        if self._paused:
            return Phase.PAUSED
        return {_BLEND: Phase.BLEND_IN, _EASE_IN: Phase.EASING_IN, _MOTION: Phase.PLAYING,
                _JOIN: Phase.JOINING, _EASE_OUT: Phase.EASING_OUT, _RETARGET: Phase.PLAYING}[self._seg]

    @property
    def done(self) -> bool:
        """True once the last loop has ended or a stop has brought the speed to 0."""
        return self._done

    @property
    def loop(self) -> int:
        """The current loop, 1-based (a join counts to the loop it leads into)."""
        return self._loop

    @property
    def loop_end_times(self) -> tuple[float, ...]:
        """When each completed loop (but the last) ended: seconds of real time since :meth:`start`, the
        runner's time base (interpolated within the tick that crossed the end)."""
        return tuple(self._loop_ends)

    @property
    def animation_time(self) -> float | None:
        """Where the player is on the animation's own time line (s, the key times' base); None during the
        blend-in and the loop joins."""
        seg = self._seg
        if seg == _MOTION:
            return self._m0 + self._u
        if seg == _EASE_IN and self._ein is not None:
            return self._ein.tau_at(self._u)
        if seg == _EASE_OUT and self._eout is not None:
            return self._eout.tau_at(self._u)
        if seg == _END:
            return self._t1
        if seg == _RETARGET and self._ret_tau is not None:
            return self._ret_tau + self._u
        return None

    @property
    def time_in_animation(self) -> float:
        """Seconds into the motion (0 … :attr:`duration`); 0 during the blend-in and joins."""
        t = self.animation_time
        return 0.0 if t is None else t - self._t0

    @property
    def duration(self) -> float:
        """The motion's duration (s), first to last key."""
        return self._dur

    @property
    def speed(self) -> float:
        """The playback speed now (0 when paused or stopped)."""
        return self._s

    @property
    def target_speed(self) -> float:
        """The requested playback speed (set_speed / constructor), whatever pause or stop do."""
        return self._target

    @property
    def blend_in_duration(self) -> float:
        """Length of the planned blend-in in τ (s; 0 when none was needed, or before start)."""
        return self._tb

    @property
    def ease_in_duration(self) -> float:
        """Playback time (s) of the ease-in (0 when the motion starts at rest)."""
        return self._ein.duration if self._ein is not None else 0.0

    @property
    def ease_out_duration(self) -> float:
        """Playback time (s) of the ease-out (0 when the motion ends at rest or loops until stopped)."""
        return self._eout.duration if self._eout is not None else 0.0

    @property
    def join_duration(self) -> float:
        """Length of the loop join in τ (s; 0 when the motion wraps directly or does not loop)."""
        return self._tj


def _check_speed(speed) -> None:
    if isinstance(speed, bool) or not isinstance(speed, (int, float, np.floating, np.integer)) \
            or not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a number > 0, got {speed!r}")
