"""Live tuning: new versions of the robot config and of the animation, applied to a playback under way.

Called from the playback's UI callback (between ticks, never inside one) with versions that have already
been loaded and validated off the control loop (:mod:`~servotween.controller.document.watch`). What it does
with a new version:

- robot config: the changes to live-tunable values (:func:`is_live`) take effect at once and without a step —
  ``playback.speed`` through the player's speed ramp; ``joints.<j>.limits`` through
  :meth:`Player.set_limits <.player.Player.set_limits>` and :meth:`SafetyFilter.set_limits
  <.safety.SafetyFilter.set_limits>`; ``joints.<j>.gains`` written through the backend's
  :class:`~.backend.GainControl`; ``joints.<j>.offset`` (on a backend that maps offsets to servo ticks) as a
  blend onto the motion moved by the change (below). Each applied change is said as one line,
  ``path old -> new`` in the config's own units. Any other change (port, backend, the joint set, ids, rate,
  units, …) needs a restart: it is reported once, ``needs a restart: backend sim -> dynamixel``, and not
  applied.
- offsets: the backend keeps the offsets it was opened with, so the run goes on in that frame; a joint whose
  offset changed by Δ (SI) then has to be commanded Δ further for the same animation value
  (``ticks = centre + direction·(angle + offset)/resolution``). The motion played becomes the animation moved
  by Δ (:meth:`BoundMotion.shifted <servotween.controller.document.motion.BoundMotion.shifted>`), reached
  through :meth:`Player.replace_motion <.player.Player.replace_motion>`'s quintic (from the present position,
  velocity and acceleration, as short as 90 % of the limits allow, never a step), and the config's position
  limits move with it; the servo's own range does not. An offset that would take the animation outside the
  joint's limits in the new frame is rejected at its line. Telemetry stays in the frame the run started in.
- animation: the new motion replaces the old one from the same animation time, blended in
  (:meth:`Player.replace_motion <.player.Player.replace_motion>`); each change is said as
  ``animation: keyframes[3].pose.base 40 -> 35``.

A version that loads but cannot be applied (limits whose range misses the robot's own) is rejected with its
one-line error; playback goes on with the last good version.

What it costs the control loop: planning a new motion and the transition onto it takes milliseconds of
Python, more than a tick may wait. So the watching thread, once a version has loaded, plans it too
(:meth:`LiveTuning.prepare_animation`, :meth:`LiveTuning.prepare_config`) against where the player was at the
last UI callback (:meth:`LiveTuning.observe`), for a point of the animation a little ahead
(:func:`~.player.prepare_motion`); applying it between ticks then only schedules that plan
(:meth:`Player.commit <.player.Player.commit>`). In a blend-in, a loop join or a warp, or too close to a
stretch's end, the watching thread waits for the next stretch (at most :data:`PREPARE_WAIT`). Where the plan
no longer fits (the player has moved on past its point, the speed or the limits changed meanwhile, or it
waited in vain), the version is applied in place as before: nothing is lost, it only costs that tick its
planning time.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence, TypeAlias

import numpy as np

from servotween.controller.document.animation import Animation
from servotween.controller.document.config import RobotConfig
from servotween.controller.document.diff import Change, diff
from servotween.controller.document.motion import BoundMotion, Motion
from servotween.controller.document.watch import DocumentWatch, Rejected
from servotween.controller.engine.backend import Backend, GainControl, JointSpec
from servotween.controller.engine.lead import Lead
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import (Player, PreparedLimits, PreparedMotion, prepare_limits,
                                                 prepare_motion)
from servotween.controller.engine.safety import SafetyFilter
from servotween.controller.errors import UserError
from servotween.controller.terms import to_si, unit_factors

from .backends import gains_of, offsets_of
from .messages import Messages
from .robot import shifted_limits


@dataclasses.dataclass(frozen=True)
class Ahead:
    """A version's motion change, planned in the watching thread (see :meth:`LiveTuning.prepare_animation`).

    Attributes:
        bound: the animation as bound (before the offsets' shift) the version plays.
        shift: the offsets' shift it was planned with (SI, backend order).
        config: the config in force it was planned against (config versions; None for an animation).
        limits: the limits it was planned for (config versions; None for an animation).
        motion: the player's plan (None when the player was not where one can be made: applied in place).
        plan: for a config version that changes the limits and not the offsets, the playing motion's plan under
            them (else None).
    """

    bound: BoundMotion
    shift: np.ndarray
    config: RobotConfig | None
    limits: JointLimits | None
    motion: PreparedMotion | None
    plan: PreparedLimits | None = None


PREPARE_WAIT = 1.0
"""How long (s) the watching thread waits for the player to be where an edit can be planned ahead (a stretch of
the animation with room left: past a blend-in, a loop join or a warp) before leaving it to be planned in place."""
PREPARE_POLL = 0.05
"""How often (s) it looks again meanwhile."""

MAX_LINES = 12
"""At most this many change lines per new version; the rest are counted in one more line."""

LIVE_JOINT_FIELDS = ("limits", "gains", "offset")
"""A joint's fields that take effect while playing (under ``joints.<joint>``)."""
LIVE_FIELDS = (("playback", "speed"),)
"""Other paths that take effect while playing."""


def is_live(change: Change, joints: Sequence[str]) -> bool:
    """Whether a config change can take effect while playing (else it needs a restart).

    Live: ``playback.speed`` and, for a joint being driven (one of ``joints``), anything under its
    ``limits`` and ``gains``, and its ``offset``. Everything else — the backend and its sections (port, baud
    rate, model), the joint set, ids, models, MJCF names, directions, leads, ``rate_hz``, ``units``,
    ``playback.torque``, ``playback.faults`` and ``playback.lead`` — is read once at start.
    """
    parts = change.parts
    if parts[:2] in LIVE_FIELDS:
        return True
    return (len(parts) >= 3 and parts[0] == "joints" and parts[1] in joints and parts[2] in LIVE_JOINT_FIELDS)


@dataclass(frozen=True)
class Tuned:
    """The run live tuning changes, and what it needs to know of it.

    Attributes:
        player, safety, lead: the run's pipeline (``lead``: its lag compensation, whose final filter takes new
            limits too; None without one).
        backend: the open backend (a :class:`~servotween.controller.engine.backend.GainControl` if it can change
            gains while running).
        specs: its joints, in command order.
        hold: shape (n,), SI: where the joints an animation does not key are held (binding new versions).
        offsets: the backend maps the config's offsets to servo ticks (Dynamixel); on a simulated robot an
            offset changes nothing.
    """

    player: Player
    safety: SafetyFilter
    backend: Backend
    specs: tuple[JointSpec, ...]
    hold: np.ndarray
    lead: Lead | None = None
    offsets: bool = False

    def limits_of(self, config: RobotConfig, shift: np.ndarray) -> JointLimits:
        """The limits the engine enforces (SI, backend order) under ``config`` when the backend's offsets lag the
        config's by ``shift`` (SI, (n,): the config's position limits move by it, the backend's own range does
        not). Raises UserError."""
        return shifted_limits(config, self.specs, shift)

    def offsets_of(self, config: RobotConfig) -> np.ndarray | None:
        """Per joint the config's offset as the backend takes it (SI), or None where offsets map nothing."""
        return offsets_of(config, self.specs) if self.offsets else None

    def bind(self, version: Version) -> BoundMotion:
        """A loaded animation version's motion on this robot (SI, backend order)."""
        _, anim, motion = version
        return motion.bind([s.name for s in self.specs], to_si([s.kind for s in self.specs], anim.units),
                           self.hold)


Version: TypeAlias = "tuple[Any, Animation, Motion]"
"""A loaded animation version: (its parsed document, the Animation, its compiled Motion)."""


class LiveTuning:
    """Applies new versions to a running player, safety filter and backend.

    Args:
        run: what it tunes (:class:`Tuned`).
        config: the robot config in force.
        trees: the parsed documents of the config and of the animation as they started (for diffs; None where
            a file could not be read again).
        messages: ``info`` for an applied change (one line), ``warn`` for a rejection or a restart notice.
        prepare_wait: how long (s) the watching thread's plans wait for the player to be where they can be made
            (see :data:`PREPARE_WAIT`).
    """

    def __init__(self, run: Tuned, config: RobotConfig, trees: tuple[Any, Any], messages: Messages,
                 prepare_wait: float = PREPARE_WAIT):
        self.run = run
        self.player, self.safety, self.backend, self.lead = run.player, run.safety, run.backend, run.lead
        self.config = config
        self._started_tree = self._config_tree = trees[0]
        self._animation_tree = trees[1]
        self._say, self._warn = messages.info, messages.warn
        self._restart_said: set[str] = set()
        self._gains_warned = False
        self._lead_warned = False
        self._offsets_warned = False
        self._gains = list(gains_of(config, run.specs))
        self._start_offsets = run.offsets_of(config)
        self._bound = run.player.motion              # the animation as bound, before any offset's shift
        self.shift = np.zeros(self._bound.n_joints)
        """How far (SI, backend order) the motion played is moved from the animation: the config's offsets
        minus those the backend started with."""
        self._units = unit_factors([s.kind for s in run.specs], config.units)
        self.applied = 0
        """How many versions took effect."""
        self.prepared = 0
        """How many of them took effect through a plan made in the watching thread (the rest were planned in
        place, between two ticks)."""
        self.snapshot = run.player.snapshot()
        """Where the player was at the last :meth:`observe` (read by the watching thread)."""
        self._prepare_wait = prepare_wait

    def observe(self) -> None:
        """Note where the player is now, for the plans the watching thread makes (between ticks; cheap)."""
        self.snapshot = self.player.snapshot()

    # ------------------------------------------------------------------------- planned off the control loop
    def prepare_animation(self, version: Version) -> Ahead | None:
        """Plan a loaded animation version's motion change (in the watching thread; reads, changes nothing)."""
        try:
            bound, shift = self.run.bind(version), self.shift
            return Ahead(bound, shift, None, None, self._ahead(self._moved(bound, shift), None))
        except Exception:      # noqa: BLE001 - only a head start: applied in place (and reported) without it
            return None

    def prepare_config(self, new: RobotConfig) -> Ahead | None:
        """Plan a loaded config version's motion change, when its offsets move the motion, or the playing
        motion under its limits, when only they change (in the watching thread; reads, changes nothing); None
        when neither changes, or it does not apply."""
        try:
            config, bound = self.config, self._bound
            effective = self._effective(new, config)
            shift = self._shift_of(effective)
            limits = self.run.limits_of(effective, shift)
            if np.array_equal(shift, self.shift):
                if limits.same(self.player.limits):
                    return None
                return Ahead(bound, shift, config, limits, None, prepare_limits(self.snapshot, limits))
            return Ahead(bound, shift, config, limits, self._ahead(self._moved(bound, shift), limits))
        except Exception:      # noqa: BLE001 - only a head start: applied in place (and reported) without it
            return None

    def _ahead(self, motion: BoundMotion, limits: JointLimits | None) -> PreparedMotion | None:
        """The player's plan for ``motion`` from the latest snapshot, waiting up to :data:`PREPARE_WAIT` for
        one where it can be made."""
        waited = 0.0
        while True:
            prepared = prepare_motion(self.snapshot, motion, limits)
            if prepared is not None or waited >= self._prepare_wait:
                return prepared
            time.sleep(PREPARE_POLL)
            waited += PREPARE_POLL

    def _commit(self, ahead: Ahead | None, bound: BoundMotion, shift: np.ndarray, limits: JointLimits | None
                ) -> bool:
        """Schedule ``ahead``'s plan if it was made for exactly this change; False: plan in place."""
        if ahead is None or ahead.motion is None or ahead.bound is not bound or not np.array_equal(ahead.shift,
                                                                                                   shift):
            return False
        if limits is not None and not (ahead.limits is not None and ahead.limits.same(limits)):
            return False
        if not self.player.commit(ahead.motion):
            return False
        self.prepared += 1
        return True

    # ------------------------------------------------------------------------------------ robot config
    def config_version(self, tree: Any, new: RobotConfig, ahead: Ahead | None = None) -> None:
        """A new robot config (its parsed document and its validated form; ``ahead``: its motion change as
        :meth:`prepare_config` planned it, if it did)."""
        joints = self.config.joint_names
        for c in diff(self._started_tree, tree):
            if not is_live(c, joints) and c.describe() not in self._restart_said:
                self._restart_said.add(c.describe())
                self._warn(f"servotween: needs a restart: {c.describe()} (not applied)")
        live = [c for c in diff(self._config_tree, tree) if is_live(c, joints)]
        if not live:
            self._config_tree = tree
            return
        effective = self._effective(new)
        shift = self._shift_of(effective)
        try:
            limits = self.run.limits_of(effective, shift)
            gains = list(gains_of(effective, self.run.specs))
            self._check_offsets(effective, shift, limits)
        except UserError as e:
            self._warn(f"servotween: {e} (not applied: playing on with the last good version)")
            return
        self.player.set_speed(effective.playback.speed)
        self.safety.set_limits(limits)
        if self.lead is not None:
            self.lead.clamp.set_limits(limits)
        self._write_gains(gains)
        if not np.array_equal(shift, self.shift):           # the limits and the moved motion, planned once
            fresh = ahead is not None and ahead.config is self.config
            self.shift = shift
            if not (fresh and self._commit(ahead, self._bound, shift, limits)):
                self.player.replace_motion(self._played(self._bound), limits=limits)
        else:          # plans nothing when they are unchanged; takes the plan ahead only if it is for the
            # motion playing, these limits and the target speed (the player checks)
            self.player.set_limits(limits, ahead.plan if ahead is not None else None)
        self.config, self._config_tree = effective, tree
        self.applied += 1
        self._lines("", live)
        if self._start_offsets is None and not self._offsets_warned and any(c.parts[2:3] == ("offset",)
                                                                           for c in live):
            self._offsets_warned = True
            self._warn("servotween: note: an offset maps a joint's angle to servo ticks; a simulated robot has "
                       "none, so it changes nothing here")

    def _effective(self, new: RobotConfig, config: RobotConfig | None = None) -> RobotConfig:
        """The config in force (or ``config``) with the new version's live values: its playback speed, and each
        driven joint's limits, gains and offset (a joint the new version lacks keeps its own)."""
        config = self.config if config is None else config
        joints = []
        for j in config.joints:
            if j.name in new.joint_names:
                n = new.joint(j.name)
                j = dataclasses.replace(j, limits=n.limits, gains=n.gains, offset=n.offset,
                                        offset_line=n.offset_line, offset_column=n.offset_column)
            joints.append(j)
        playback = dataclasses.replace(config.playback, speed=new.playback.speed)
        return dataclasses.replace(config, joints=tuple(joints), playback=playback)

    def _shift_of(self, config: RobotConfig) -> np.ndarray:
        """The motion's shift under ``config``'s offsets (zero where the backend maps none)."""
        offsets = self.run.offsets_of(config)
        if offsets is None or self._start_offsets is None:
            return np.zeros_like(self.shift)
        return np.asarray(offsets, dtype=float) - self._start_offsets

    def _check_offsets(self, config: RobotConfig, shift: np.ndarray, limits: JointLimits) -> None:
        """Refuse offsets that would take the animation outside a joint's limits: UserError at the offset.
        ``limits`` are the engine's (the start frame); the animation is checked in its own frame, where the new
        offset moves the servo's range."""
        moved = np.flatnonzero(shift != self.shift)
        if not moved.size:
            return
        lo, hi = self._bound.extent()
        own = limits.shifted(-shift)
        names = [s.name for s in self.run.specs]
        for i in moved.tolist():
            low, high = own.lower[i], own.upper[i]
            slack = 1e-9 * max(1.0, abs(low), abs(high))
            if low - slack <= lo[i] and hi[i] <= high + slack:
                continue
            j = config.joint(names[i])
            k, unit = self._units[0][i], f" {self._units[1][i]}"
            value, side, limit = (lo[i], "min", low) if lo[i] < low - slack else (hi[i], "max", high)
            raise UserError(f"joints.{j.name}.offset: {j.offset:g} would put the animation outside the joint's "
                            f"limits: it reaches {value * k:.6g}{unit}, beyond {side} {limit * k:.6g}{unit} with "
                            "this offset", config.file, j.offset_line or j.line,
                            j.offset_column if j.offset_line else j.column)

    def _played(self, bound: BoundMotion) -> BoundMotion:
        """What the player plays for an animation bound as ``bound``: moved by the offsets' shift."""
        return self._moved(bound, self.shift)

    @staticmethod
    def _moved(bound: BoundMotion, shift: np.ndarray) -> BoundMotion:
        return bound.shifted(shift) if np.any(shift) else bound

    def _write_gains(self, gains: list[tuple[int, int, int] | None]) -> None:
        changed = [(i, g) for i, (g, old) in enumerate(zip(gains, self._gains)) if g is not None and g != old]
        self._gains = gains
        if not changed:
            return
        if not isinstance(self.backend, GainControl):
            if not self._gains_warned:
                self._gains_warned = True
                self._warn("servotween: warning: this robot's backend cannot change servo gains while playing; "
                           "gains not applied")
            return
        for i, (p, ki, d) in changed:
            self.backend.set_gains(i, p, ki, d)
        if self.lead is None:
            return
        follows = self.lead.remodel()
        if self._lead_warned:
            return
        if not follows:
            self._lead_warned = True
            self._warn("servotween: note: the lag compensation keeps the responses it started with (a `lead:` "
                       "is for the gains it was measured at: `servotween identify` measures it again)")
        elif self.lead.cut:
            self._lead_warned = True
            self._warn("servotween: note: the lag compensation looks ahead as far as the gains at start needed: "
                       "it leads less than these gains need until playback restarts")

    # --------------------------------------------------------------------------------------- animation
    def animation_version(self, tree: Any, version: Version, ahead: Ahead | None = None) -> None:
        """A new animation (its parsed document and what ``bind`` turns into the motion to play; ``ahead``: its
        motion change as :meth:`prepare_animation` planned it, if it did)."""
        changes = diff(self._animation_tree, tree)
        self._animation_tree = tree
        if not changes:
            return
        self._bound = ahead.bound if ahead is not None else self.run.bind(version)
        if not self._commit(ahead, self._bound, self.shift, None):
            self.player.replace_motion(self._played(self._bound))
        self.applied += 1
        self._lines("animation: ", changes)

    def _lines(self, prefix: str, changes: list[Change]) -> None:
        for c in changes[:MAX_LINES]:
            self._say(prefix + c.describe())
        if len(changes) > MAX_LINES:
            self._say(f"{prefix}… and {len(changes) - MAX_LINES} more changes")


class LiveSession:
    """The watch on the robot config and the animation, and the tuning their new versions feed.

    :meth:`poll` (from the UI callback) applies what the watch has loaded since the last call; :meth:`stop`
    ends the watch. Made by :func:`start_live`.
    """

    def __init__(self, watch: DocumentWatch, tuning: LiveTuning, warn: Callable[[str], None]):
        self.watch, self.tuning, self._warn = watch, tuning, warn

    def poll(self) -> None:
        for item in self.watch.poll():
            if isinstance(item, Rejected):
                self._warn(f"servotween: {item.error} (not applied: playing on with the last good version)")
            elif item.key == "config":
                tree, config, ahead = item.value
                self.tuning.config_version(tree, config, ahead)
            else:
                tree, anim, motion, ahead = item.value
                for note in motion.warnings:
                    self._warn(f"servotween: warning: {note}")
                self.tuning.animation_version(tree, (tree, anim, motion), ahead)
        self.tuning.observe()

    def stop(self) -> None:
        self.watch.stop()


def start_live(animation_path: str | Path | None, run: Tuned, config: RobotConfig, check: Check,
               messages: Messages, watch_config: bool = True) -> LiveSession:
    """Watch ``config``'s file (unless not ``watch_config``: a read-only bundled config) and the animation file
    (unless None: an animation that is not an animation file, such as a glTF scene read through its map), and
    tune the playback ``run`` with what they become.

    Args:
        animation_path: the animation file, or None to watch the config alone (an animation that is not an
            animation file, such as a glTF scene read through its map).
        check: (animation, motion, config) -> the (animation, motion) to play, raising UserError when the
            animation does not fit the robot (a joint it lacks, a limit it would exceed); it may return a
            retimed version.
        messages: as for :class:`LiveTuning`.

    A new config version is (parsed document, RobotConfig, Ahead or None); a new animation version is (parsed
    document, Animation, Motion, Ahead or None), compiled, checked against the robot, bound and planned in the
    watching thread.
    """
    from servotween.controller.document.animation import parse_animation
    from servotween.controller.document.config import parse_robot_config
    from servotween.controller.document.source import load_document

    def load_config(path: Path) -> tuple[Any, RobotConfig, Ahead | None]:
        root = load_document(path)
        new = parse_robot_config(root, path)
        return root.value, new, tuning.prepare_config(new)

    def load_animation(path: Path) -> tuple[Any, Animation, Motion, Ahead | None]:
        root = load_document(path)
        anim, motion = check(*_compiled(parse_animation(root, path)), tuning.config)   # the limits in force
        return root.value, anim, motion, tuning.prepare_animation((root.value, anim, motion))

    files: dict[str, tuple[Any, Callable[[Path], Any]]] = {}
    if animation_path is not None:
        files["animation"] = (animation_path, load_animation)
    if watch_config:
        files["config"] = (config.source, load_config)
    watch = DocumentWatch(files)
    watch.start()
    if watch.failure is not None:
        messages.warn(f"servotween: warning: live tuning is off: cannot watch the files ({watch.failure})")
    tuning = LiveTuning(run, config, (_tree(config.source), None if animation_path is None else _tree(animation_path)),
                        messages)
    return LiveSession(watch, tuning, messages.warn)


Check = Callable[["Animation", "Motion", RobotConfig], "tuple[Animation, Motion]"]
"""A new animation version's check: (animation, motion, config in force) -> what to play, or UserError."""


def _compiled(anim: Any) -> tuple[Any, Any]:
    from servotween.controller.document.compile import compile_animation

    return anim, compile_animation(anim)


def _tree(path: Any) -> Any:
    """The parsed document of a file already loaded once (None if it cannot be read again)."""
    from servotween.controller.document.source import load_document

    try:
        return load_document(path).value
    except UserError:
        return None
