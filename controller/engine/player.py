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
from dataclasses import dataclass, field
from enum import Enum, IntEnum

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
    SEEKING = "seeking"
    STOPPING = "stopping"
    FINISHED = "finished"


_RAMP_SHARE = 0.5  # share of the acceleration limit a speed ramp may use
_MIN_DU = 1e-12    # τ steps shorter than this do not update the velocity estimate
_INF = math.inf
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
    curve, length, to = _onto_motion(snapshot.motion.state(at), motion, at, plan.ease_out if last_pass else None,
                                     velocity, acceleration)
    return PreparedMotion(snapshot.motion, limits, s, snapshot.loop, at, motion, plan, motion.state(t0),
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
    curve, length = plan_retarget(state, lambda T: motion.state(min(max(at + T, t0), end)), velocity,
                                  acceleration)
    return curve, length, ("motion", min(max(at + length, t0), end))


class Segment(IntEnum):
    """The stretch of the timeline the player is on (see the module docstring)."""

    BLEND = 0       # the quintic from the measured pose onto the first pose
    EASE_IN = 1     # the first stretch, its clock rate rising from 0
    MOTION = 2      # the motion at clock rate 1
    JOIN = 3        # the quintic from the last state back to the first
    EASE_OUT = 4    # the last stretch, its clock rate falling to 0
    END = 5         # done, holding the last pose
    RETARGET = 6    # a live edit's transition onto the new motion
    SEEK = 7        # a seek's move at rest onto the motion at the new time, in real time


_BLEND, _EASE_IN, _MOTION, _JOIN, _EASE_OUT, _END, _RETARGET, _SEEK = Segment   # plain names for the tick's hot path


@dataclass(slots=True)
class PlayerState:
    """Everything a :class:`Player` knows, in one place: what it plays, what it planned, where it is.

    Units: seconds, SI positions; "playback time" runs at the playback speed, "τ" is the animation's own time.

    Attributes:
        motion: the motion played (SI, robot joint order); ``start``, ``end`` its span (τ, s), ``duration``
            end − start, ``first_state`` its (position, velocity, acceleration) at ``start``, shape (n,) each.
        limits: the limits the transitions and the speed ramp are planned for (SI);
            ``inverse_acceleration`` 1 / their acceleration limits, per joint.
        plan: the warps (ease-in, ease-out) and the loop join for ``motion`` at ``target_speed``;
            ``join_length`` the join's length (playback time, s; 0 without one).
        loops: passes to play (0: until stopped); ``loop`` the current pass, 1-based.
        target_speed: the speed asked for; ``speed`` the speed now (it ramps towards the target, or 0 when
            paused or stopping), at most ``ramp_rate_cap`` per second.
        segment: where on the timeline the player is; ``time_in_segment`` how far into it (playback time, s).
        stretch_start, stretch_end: the current pass's stretch at clock rate 1 (τ, s).
        blend, blend_length: the blend-in from the measured pose (None when none was needed) and its length.
        retarget, retarget_length: a live edit's transition (segment RETARGET) and its length;
            ``retarget_to`` where it leads (``("motion", τ)``, ``("pass", 0)`` or ``("end", 0)``);
            ``retarget_from`` the animation time it started at (None: not on the motion).
        replan_pending: limits changed during a join or a warp: plan again when it ends, with
            ``replan_with`` when that plan still fits.
        switch: a committed edit (:meth:`Player.commit`), taken where the timeline reaches its point.
        seek_to: the animation time a :meth:`Player.seek` goes to, once the speed has ramped to 0 (None: no
            seek pending); a seek's move (segment SEEK) is ``retarget`` with ``retarget_from`` the time sought.
        started, paused, stopping, done: the control requests and the run's progress.
        elapsed: real time stepped through since :meth:`Player.start` (s); ``loop_ends`` when each completed
            pass ended (same base); ``last_tick`` the (elapsed, dt, τ step) of the last step.
        position: the last desired positions, shape (n,) (the buffer :meth:`Player.step` returns).
        chord_new, chord_old, chord_du: the last two distinct timeline positions and the τ step between
            them: the chord velocity the speed ramp is bounded by.
    """

    motion: BoundMotion
    start: float
    end: float
    duration: float
    first_state: tuple[np.ndarray, np.ndarray, np.ndarray]
    limits: JointLimits
    inverse_acceleration: list[float]
    plan: PlaybackPlan
    join_length: float
    loops: int
    target_speed: float
    ramp_rate_cap: float
    position: np.ndarray
    segment: Segment = Segment.BLEND
    time_in_segment: float = 0.0
    loop: int = 1
    stretch_start: float = 0.0
    stretch_end: float = 0.0
    speed: float = 0.0
    blend: PPoly | None = None
    blend_length: float = 0.0
    retarget: PPoly | None = None
    retarget_length: float = 0.0
    retarget_to: tuple[str, float] = ("pass", 0.0)
    retarget_from: float | None = None
    replan_pending: bool = False
    replan_with: PreparedLimits | None = None
    switch: PreparedMotion | None = None
    seek_to: float | None = None
    started: bool = False
    paused: bool = False
    stopping: bool = False
    done: bool = False
    elapsed: float = 0.0
    loop_ends: list[float] = field(default_factory=list)
    last_tick: tuple[float, float, float] = (0.0, 0.0, 0.0)
    chord_new: list[float] = field(default_factory=list)
    chord_old: list[float] = field(default_factory=list)
    chord_du: float = 1.0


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

    Its whole state is :attr:`state` (a :class:`PlayerState`); the methods below are the only writers.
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
        t0, t1 = (float(x) for x in motion.span)
        s = float(speed)
        plan = plan_playback(motion, limits.velocity / s, limits.acceleration / (s * s), loops=int(loops))
        self.state = PlayerState(
            motion=motion, start=t0, end=t1, duration=t1 - t0, first_state=motion.state(t0), limits=limits,
            inverse_acceleration=(1.0 / limits.acceleration).tolist(), plan=plan, join_length=_join_length(plan),
            loops=int(loops), target_speed=s, ramp_rate_cap=1.0 / ramp_time if ramp_time > 0 else math.inf,
            position=np.empty(motion.n_joints))
        self._reset_clock()

    # The parts of the state other modules read.
    @property
    def motion(self) -> BoundMotion:
        """The motion being played (SI, robot joint order)."""
        return self.state.motion

    @property
    def limits(self) -> JointLimits:
        """The limits the player plans for (SI)."""
        return self.state.limits

    @property
    def plan(self) -> PlaybackPlan:
        """The motion's ease-in, ease-out and loop join at the target speed."""
        return self.state.plan

    def _bind(self, motion: BoundMotion) -> None:
        """Take ``motion`` and plan what depends on it: span, first state, warps and the loop join."""
        st = self.state
        st.motion = motion
        st.start, st.end = (float(x) for x in motion.span)
        st.duration = st.end - st.start
        st.first_state = motion.state(st.start)
        self._plan()

    def _plan(self, prepared: PreparedLimits | None = None) -> None:
        """Plan the warps and the join (or take ``prepared``'s plan, when it is for this motion, these limits
        and this target speed)."""
        st = self.state
        if (prepared is not None and prepared.motion is st.motion and prepared.target == st.target_speed
                and prepared.limits.same(st.limits)):
            plan = prepared.plan
        else:
            plan = plan_playback(st.motion, *self._scaled_limits(), loops=st.loops)
        st.plan, st.join_length = plan, _join_length(plan)

    def _scaled_limits(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.state.target_speed
        return self.state.limits.velocity / s, self.state.limits.acceleration / (s * s)

    def _reset_clock(self) -> None:
        st = self.state
        st.segment = _BLEND
        st.time_in_segment = 0.0
        st.loop = 1
        st.stretch_start, st.stretch_end = st.start, st.end
        st.speed = st.target_speed
        st.paused = st.stopping = st.done = False
        st.elapsed = 0.0
        st.loop_ends = []

    # ------------------------------------------------------------------------------------ control
    def start(self, measured: np.ndarray) -> None:
        """Plan the blend-in from ``measured`` (shape (n,), SI, at rest) and rewind to its start."""
        st = self.state
        m = np.array(measured, dtype=float)
        if m.shape != st.position.shape or not np.all(np.isfinite(m)):
            raise ValueError(f"measured pose must be finite with shape {st.position.shape}, got {measured!r}")
        zero = np.zeros_like(m)
        st.blend = plan_transition((m, zero, zero), (st.first_state[0], zero, zero), *self._scaled_limits())
        st.blend_length = st.blend.span[1] if st.blend is not None else 0.0
        self._reset_clock()
        if st.blend is None:
            self._enter_pass()
        st.started = True
        self._evaluate()
        st.chord_new = st.position.tolist()
        st.chord_old = st.chord_new
        st.chord_du = 1.0

    def pause(self) -> None:
        """Ramp the speed to 0 and hold there until :meth:`resume`."""
        self.state.paused = True

    def resume(self) -> None:
        """Ramp the speed back to :attr:`target_speed`."""
        self.state.paused = False

    def toggle_pause(self) -> None:
        self.state.paused = not self.state.paused

    def set_speed(self, speed: float) -> None:
        """Request playback speed ``speed`` (> 0); reached through the ramp. Raises ValueError."""
        _check_speed(speed)
        self.state.target_speed = float(speed)

    def set_limits(self, limits: JointLimits, prepared: PreparedLimits | None = None) -> None:
        """Use ``limits`` (SI, same joints) from now on: the speed ramp's bound at once, and the transitions
        and warps planned from now on (planned again now, or when the join or warp under way ends; one under
        way keeps its plan: the safety filter has the last word). ``prepared``: that plan made off the control
        loop (:func:`prepare_limits`), taken instead of planning when it still fits. Raises ValueError on
        another joint count."""
        st = self.state
        self._check_joints(limits)
        if limits.same(st.limits):
            return                      # nothing to plan again (an edit of gains or speed only)
        if st.switch is not None:       # a committed edit planned for the old limits: take it now, in place
            self.replace_motion(st.switch.motion, limits=limits)
            return
        self._use_limits(limits)
        if st.segment in (_JOIN, _EASE_IN, _EASE_OUT):
            st.replan_pending = True
            st.replan_with = prepared
        else:
            self._plan(prepared)

    def _check_joints(self, limits: JointLimits) -> None:
        if limits.n_joints != self.state.limits.n_joints:
            raise ValueError(f"limits are for {limits.n_joints} joints, the player has "
                             f"{self.state.limits.n_joints}")

    def _use_limits(self, limits: JointLimits) -> None:
        """Take ``limits`` (SI, same joints) for what is planned from now on and the speed ramp's bound."""
        self.state.limits = limits
        self.state.inverse_acceleration = (1.0 / limits.acceleration).tolist()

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
        st = self.state
        if motion.n_joints != st.motion.n_joints:
            raise ValueError(f"motion drives {motion.n_joints} joints, the player {st.motion.n_joints}")
        st.switch = None                # a committed edit not yet reached: this newer one replaces it
        if limits is not None and not limits.same(st.limits):
            self._check_joints(limits)
            self._use_limits(limits)
            if st.done:
                self._plan()            # as set_limits would: nothing else is planned once done
        if not st.started:
            self._bind(motion)
            return 0.0
        if st.done:
            return 0.0
        seg = st.segment
        if seg == _SEEK or st.seek_to is not None:     # a seek goes onto the new motion at the time sought
            target = st.seek_to if st.seek_to is not None else st.retarget_from
            assert target is not None
            self._bind(motion)
            st.replan_pending = False
            st.seek_to = min(max(target, st.start), st.end)
            if seg == _SEEK:
                self._begin_seek()
            return 0.0
        state = self._kinematics()
        on_motion = seg in (_MOTION, _EASE_IN) or (
            seg == _RETARGET and st.retarget_from is not None)
        tau = self.animation_time if on_motion else None
        self._bind(motion)
        st.replan_pending = False
        velocity, acceleration = self._scaled_limits()
        if tau is not None:
            ret, length, to = _onto_motion(state, motion, tau, st.plan.ease_out if self._last_pass() else None,
                                           velocity, acceleration)
        else:
            end, to = self._where_it_leads(seg, motion)
            ret = plan_transition(state, end, velocity, acceleration)
            length = ret.span[1] if ret is not None else 0.0
        st.retarget, st.retarget_length, st.retarget_to, st.retarget_from = ret, length, to, tau
        st.time_in_segment = 0.0
        if ret is not None:
            st.segment = _RETARGET
        else:
            self._leave_retarget()
        self._evaluate()
        return length

    def _where_it_leads(self, seg: Segment, motion: BoundMotion
                        ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], tuple[str, float]]:
        """Off the motion (a blend-in, a join, the ease-out, a transition into one of them): the state an edit's
        transition onto ``motion`` (already bound) ends in, and where it leads then."""
        st = self.state
        zero = np.zeros_like(st.first_state[0])
        kind = st.retarget_to[0] if seg == _RETARGET else None
        if seg == _EASE_OUT or kind == "end":
            return (motion.state(st.end)[0], zero, zero), ("end", 0.0)
        if seg == _BLEND or (kind == "pass" and st.loop == 1):
            return (st.first_state[0], zero, zero), ("pass", 0.0)
        return st.first_state, ("pass", 0.0)            # a join, or a transition into one

    def snapshot(self) -> Snapshot:
        """Where the timeline is now, for :func:`prepare_motion` in another thread (cheap)."""
        st = self.state
        on_stretch = st.started and not st.done and st.segment == _MOTION and st.switch is None
        return Snapshot(st.motion, st.limits, st.target_speed, st.loops, st.loop,
                        st.stretch_start + st.time_in_segment if on_stretch else None, st.stretch_end)

    def commit(self, prepared: PreparedMotion) -> bool:
        """Schedule ``prepared`` (see :func:`prepare_motion`): the step that reaches its animation time switches
        to its motion and transition, planning nothing. Its limits take effect now (the speed ramp's bound);
        the old motion's own plan is not needed again before the switch.

        Returns:
            False, changing nothing, when it no longer fits: another motion, limits or target speed than it
            was planned for, another loop, or the timeline not on that stretch before its point (the caller
            then replaces the motion in place).
        """
        st = self.state
        if not (st.started and not st.done and st.segment == _MOTION and st.switch is None
                and prepared.old is st.motion and prepared.target == st.target_speed
                and prepared.loop == st.loop and st.stretch_start + st.time_in_segment < prepared.at
                <= st.stretch_end):
            return False
        if not prepared.limits.same(st.limits):
            self._use_limits(prepared.limits)
        st.replan_pending = False
        st.switch = prepared
        return True

    def _take_switch(self, u: float) -> float:
        """Switch to the committed edit, the timeline ``u`` s into the current stretch (at or past its point);
        returns the time into the segment it leads to."""
        st = self.state
        sw = st.switch
        assert sw is not None
        st.switch = None
        over = st.stretch_start + u - sw.at
        st.motion = sw.motion
        st.start, st.end = sw.span
        st.duration = st.end - st.start
        st.first_state = sw.first
        st.plan, st.join_length = sw.plan, _join_length(sw.plan)
        st.retarget, st.retarget_length, st.retarget_to, st.retarget_from = sw.curve, sw.length, sw.to, sw.at
        st.time_in_segment = over
        if sw.curve is not None:
            st.segment = _RETARGET
        else:
            self._leave_retarget()
        return st.time_in_segment

    def _leave_retarget(self) -> None:
        """Go where the transition of a live edit leads (the playback time past it is already in
        ``time_in_segment``)."""
        st = self.state
        kind, tau = st.retarget_to
        st.retarget = None
        if kind == "motion":
            ease_out = st.plan.ease_out
            st.stretch_start = st.start
            st.stretch_end = ease_out.start if (ease_out is not None and self._last_pass()) else st.end
            st.segment = _MOTION
            st.time_in_segment += tau - st.stretch_start
        elif kind == "end":
            self._finish()
        else:
            self._enter_pass()

    def _kinematics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of the timeline now, shape (n,) each, SI per unit of playback
        time."""
        st = self.state
        seg, u = st.segment, st.time_in_segment
        if seg == _MOTION:
            return st.motion.state(st.stretch_start + u)
        if seg in (_EASE_IN, _EASE_OUT):
            warp = st.plan.ease_in if seg == _EASE_IN else st.plan.ease_out
            assert warp is not None
            _, q, qd, qdd = warp.states(st.motion, np.array([u]))
            return q[0], qd[0], qdd[0]
        curve = {_BLEND: st.blend, _JOIN: st.plan.join, _RETARGET: st.retarget, _SEEK: st.retarget}.get(seg)
        if curve is None:
            pos = st.position.copy()
            return pos, np.zeros_like(pos), np.zeros_like(pos)
        t = np.array([u])
        return curve(t, 0)[0], curve(t, 1)[0], curve(t, 2)[0]

    def seek(self, tau: float) -> float:
        """Go to the animation time ``tau`` (s, within the motion's span): the speed ramps to 0 (as for a pause),
        then the joints move at rest onto the motion's pose at ``tau`` (a rest-to-rest quintic within 90 % of the
        limits, in real time), and playback goes on from ``tau``, the speed ramping up again unless paused. A
        jump of the playhead never jumps the robot. On the last pass of a motion that eases out, a time past the
        ease-out's start goes to that start. A later seek replaces one not yet under way (one under way ends its
        move first); a pending live edit (:meth:`commit`) is dropped for it.

        Returns:
            the animation time it goes to.

        Raises:
            ValueError: ``tau`` is not a number within the motion's span, or the player has not started or is
                done.
        """
        st = self.state
        if not (st.started and not st.done):
            raise ValueError("seek: the player is not playing (not started, or done)")
        if isinstance(tau, bool) or not isinstance(tau, (int, float, np.floating, np.integer)) \
                or not st.start <= tau <= st.end:
            raise ValueError(f"seek: expected an animation time within [{st.start:g}, {st.end:g}] s, got {tau!r}")
        tau = float(tau)
        ease_out = st.plan.ease_out
        if ease_out is not None and self._last_pass():
            tau = min(tau, ease_out.start)
        st.seek_to = tau
        st.switch = None
        if st.speed == 0.0:
            self._begin_seek()
        return tau

    def _begin_seek(self) -> None:
        """At rest with a seek pending, or during a seek's move: plan the move from here (the move's state, else
        at rest) onto the motion at the time sought."""
        st = self.state
        tau = st.seek_to
        assert tau is not None
        st.seek_to = None
        zero = np.zeros_like(st.position)
        here = self._kinematics() if st.segment == _SEEK else (st.position.copy(), zero, zero)
        curve = plan_transition(here, (st.motion.state(tau)[0], zero, zero), st.limits.velocity,
                                st.limits.acceleration)
        st.retarget, st.retarget_to, st.retarget_from = curve, ("motion", tau), tau
        st.retarget_length = curve.span[1] if curve is not None else 0.0
        st.segment, st.time_in_segment = _SEEK, 0.0
        if curve is None:
            self._end_seek()

    def _seek_step(self, dt: float) -> None:
        """A tick of a seek's move: real time, the speed held at 0."""
        st = self.state
        st.elapsed += dt
        st.time_in_segment += dt
        if st.time_in_segment >= st.retarget_length:
            self._end_seek()
        else:
            curve = st.retarget
            assert curve is not None
            curve.at(st.time_in_segment, st.position)

    def _end_seek(self) -> None:
        """The seek's move is done: on the motion at the time sought, at rest (the speed ramps up from 0)."""
        st = self.state
        st.time_in_segment = 0.0
        self._leave_retarget()
        self._evaluate()
        st.chord_old = st.chord_new = st.position.tolist()

    def stop(self) -> None:
        """Ramp the speed to 0, then be done (holding that pose). Overrides pause and resume."""
        st = self.state
        st.stopping = True
        if st.started and st.speed == 0.0:
            st.done = True

    # --------------------------------------------------------------------------------------- tick
    def step(self, dt: float) -> np.ndarray:
        """Advance by the real time ``dt`` (s, >= 0) since the previous tick.

        Returns:
            desired positions, shape (n,), SI — a view of an internal buffer, overwritten by the next
            call (copy it to keep it).
        """
        st = self.state
        if not st.started:
            raise RuntimeError("Player.step() before start()")
        if not 0.0 <= dt < _INF:
            raise ValueError(f"tick length must be finite and >= 0, got {dt}")
        if st.done or dt == 0:
            return st.position
        if st.segment == _SEEK:
            self._seek_step(dt)
            return st.position
        s = st.speed
        goal = 0.0 if (st.paused or st.stopping or st.seek_to is not None) else st.target_speed
        s_new = s if s == goal else self._ramped_speed(s, goal, dt)
        du = 0.5 * (s + s_new) * dt  # exact for the linear ramp within the tick
        st.speed = s_new
        st.last_tick = (st.elapsed, dt, du)
        st.elapsed += dt
        if du > 0:
            self._advance(du)
            self._evaluate()
            if du > _MIN_DU:
                st.chord_old = st.chord_new
                st.chord_new = st.position.tolist()
                st.chord_du = du
        if s_new == 0.0:
            if st.stopping:
                st.done = True
            elif st.seek_to is not None:
                self._begin_seek()
        return st.position

    def _ramped_speed(self, s: float, goal: float, dt: float) -> float:
        """The speed after a tick of ``dt`` s, from ``s`` towards ``goal`` (0 when paused, stopping or seeking)
        at the ramp's rate: at most ``ramp_rate_cap``, and slow enough that the velocity change it causes along the
        chord stays within :data:`_RAMP_SHARE` of each joint's acceleration limit."""
        st = self.state
        rate = st.ramp_rate_cap
        w = max(abs(x - y) * ia for x, y, ia in zip(st.chord_new, st.chord_old, st.inverse_acceleration))
        w /= st.chord_du
        if w > 0:
            rate = min(rate, _RAMP_SHARE / w)
        ds = rate * dt
        if abs(goal - s) <= ds * (1 + 1e-9):  # snap: no leftover of rounding
            return goal
        return s + ds if goal > s else s - ds

    def _last_pass(self) -> bool:
        return self.state.loops != 0 and self.state.loop >= self.state.loops

    def _enter_pass(self) -> None:
        """Begin the current loop's pass: its ease-in (first loop) or its stretch at clock rate 1."""
        st = self.state
        ein = st.plan.ease_in if st.loop == 1 else None
        ease_out = st.plan.ease_out
        st.stretch_start = ein.end if ein is not None else st.start
        st.stretch_end = ease_out.start if (ease_out is not None and self._last_pass()) else st.end
        st.segment = _EASE_IN if ein is not None else _MOTION

    def _finish(self) -> None:
        self.state.segment = _END
        self.state.done = True

    def _advance(self, du: float) -> None:
        """Move ``du`` s of playback time along the timeline, through as many segments as that crosses."""
        st = self.state
        u = st.time_in_segment + du
        while True:
            seg = st.segment
            if seg == _MOTION:
                if st.switch is not None and st.stretch_start + u >= st.switch.at:
                    u = self._take_switch(u)
                    continue
                if u < st.stretch_end - st.stretch_start:
                    break
                u, more = self._past_stretch(u)
            elif seg == _RETARGET:
                if u < st.retarget_length:
                    break
                st.time_in_segment = u - st.retarget_length
                self._leave_retarget()
                u, more = st.time_in_segment, True
            elif seg == _END:
                break
            else:
                u, more = self._past_planned(seg, u)
            if not more:
                break
        st.time_in_segment = u

    def _past_planned(self, seg: Segment, u: float) -> tuple[float, bool]:
        """On a planned segment (blend-in, warp, join) ``u`` s in: where the timeline goes once ``u`` is past
        its end (the time into the next segment, and whether to go on), else (``u``, False)."""
        st = self.state
        length = {_BLEND: st.blend_length, _JOIN: st.join_length,
                  _EASE_IN: st.plan.ease_in.duration if st.plan.ease_in is not None else 0.0,
                  _EASE_OUT: st.plan.ease_out.duration if st.plan.ease_out is not None else 0.0}[seg]
        if u < length:
            return u, False
        if seg == _EASE_OUT:
            self._finish()
            return length, False
        u -= length
        if seg == _BLEND:
            self._enter_pass()
        elif seg == _EASE_IN:
            st.segment = _MOTION
            self._replanned()
        else:                                       # the join
            self._enter_pass()
            self._replanned()
        return u, True

    def _past_stretch(self, u: float) -> tuple[float, bool]:
        """On the motion's stretch ``u`` s in: past its end, the ease-out, the end, or the next passes (whole
        middle cycles in one step) and the join; returns the time into the segment reached and whether to go
        on."""
        st = self.state
        length = st.stretch_end - st.stretch_start
        if u < length:
            return u, False
        if self._last_pass() or st.duration <= 0:
            if st.plan.ease_out is not None and st.duration > 0:
                st.segment = _EASE_OUT
                return u - length, True
            self._finish()
            return length, False
        u -= length
        remaining = (st.loops - st.loop) if st.loops else math.inf   # passes after this one
        period = st.duration + st.join_length
        skip = int(min(u // period, remaining - 1))
        for _ in range(max(0, skip)):
            self._end_loop(u)
            u -= period
        self._end_loop(u)
        if st.plan.join is not None:
            st.segment = _JOIN
        else:
            self._enter_pass()
        return u, True

    def _replanned(self) -> None:
        """Limits changed while a join or a warp was under way: plan what comes next with them now."""
        st = self.state
        if st.replan_pending:
            st.replan_pending = False
            self._plan(st.replan_with)
            st.replan_with = None

    def _end_loop(self, past: float) -> None:
        """The current loop ended ``past`` s of τ before the end of this tick's advance: record when."""
        st = self.state
        t, dt, du = st.last_tick
        st.loop_ends.append(t + dt * max(0.0, 1.0 - past / du) if du > 0 else t + dt)
        st.loop += 1

    def _evaluate(self) -> None:
        st = self.state
        seg, out, u = st.segment, st.position, st.time_in_segment
        if seg == _MOTION:
            st.motion.position(st.stretch_start + u, out)
        elif seg == _EASE_IN or seg == _EASE_OUT:
            warp = st.plan.ease_in if seg == _EASE_IN else st.plan.ease_out
            assert warp is not None
            st.motion.position(warp.tau_at(u), out)
        elif seg == _END:
            st.motion.position(st.end, out)
        else:
            curve = st.blend if seg == _BLEND else st.plan.join if seg == _JOIN else st.retarget
            assert curve is not None
            curve.at(u, out)

    # ------------------------------------------------------------------------------------- status
    @property
    def phase(self) -> Phase:
        st = self.state
        if st.done:
            return Phase.FINISHED
        if st.stopping:
            return Phase.STOPPING
        if st.paused and st.segment != _SEEK:       # a seek's move is under way even when paused
            return Phase.PAUSED
        return _PHASES[st.segment]

    @property
    def done(self) -> bool:
        """True once the last loop has ended or a stop has brought the speed to 0."""
        return self.state.done

    @property
    def loop(self) -> int:
        """The current loop, 1-based (a join counts to the loop it leads into)."""
        return self.state.loop

    @property
    def loop_end_times(self) -> tuple[float, ...]:
        """When each completed loop (but the last) ended: seconds of real time since :meth:`start`, the
        runner's time base (interpolated within the tick that crossed the end)."""
        return tuple(self.state.loop_ends)

    @property
    def animation_time(self) -> float | None:
        """Where the player is on the animation's own time line (s, the key times' base); None during the
        blend-in and the loop joins."""
        st = self.state
        seg, u = st.segment, st.time_in_segment
        if seg == _MOTION:
            return st.stretch_start + u
        if seg == _EASE_IN and st.plan.ease_in is not None:
            return st.plan.ease_in.tau_at(u)
        if seg == _EASE_OUT and st.plan.ease_out is not None:
            return st.plan.ease_out.tau_at(u)
        if seg == _END:
            return st.end
        if seg == _RETARGET and st.retarget_from is not None:
            return st.retarget_from + u
        if seg == _SEEK:
            return st.retarget_from
        return None

    @property
    def time_in_animation(self) -> float:
        """Seconds into the motion (0 … :attr:`duration`); 0 during the blend-in and joins."""
        t = self.animation_time
        return 0.0 if t is None else t - self.state.start

    @property
    def duration(self) -> float:
        """The motion's duration (s), first to last key."""
        return self.state.duration

    @property
    def speed(self) -> float:
        """The playback speed now (0 when paused or stopped)."""
        return self.state.speed

    @property
    def target_speed(self) -> float:
        """The requested playback speed (set_speed / constructor), whatever pause or stop do."""
        return self.state.target_speed

    @property
    def blend_in_duration(self) -> float:
        """Length of the planned blend-in in τ (s; 0 when none was needed, or before start)."""
        return self.state.blend_length

    @property
    def ease_in_duration(self) -> float:
        """Playback time (s) of the ease-in (0 when the motion starts at rest)."""
        ein = self.state.plan.ease_in
        return ein.duration if ein is not None else 0.0

    @property
    def ease_out_duration(self) -> float:
        """Playback time (s) of the ease-out (0 when the motion ends at rest or loops until stopped)."""
        eout = self.state.plan.ease_out
        return eout.duration if eout is not None else 0.0

    @property
    def join_duration(self) -> float:
        """Length of the loop join in τ (s; 0 when the motion wraps directly or does not loop)."""
        return self.state.join_length


_PHASES = {_BLEND: Phase.BLEND_IN, _EASE_IN: Phase.EASING_IN, _MOTION: Phase.PLAYING,
           _JOIN: Phase.JOINING, _EASE_OUT: Phase.EASING_OUT, _RETARGET: Phase.PLAYING, _SEEK: Phase.SEEKING,
           _END: Phase.FINISHED}


def _join_length(plan: PlaybackPlan) -> float:
    return plan.join.span[1] if plan.join is not None else 0.0


def _check_speed(speed) -> None:
    if isinstance(speed, bool) or not isinstance(speed, (int, float, np.floating, np.integer)) \
            or not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a number > 0, got {speed!r}")
