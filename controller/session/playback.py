"""A playback under way: the handle :meth:`Session.start <.session.Session.start>` returns, and the one
:meth:`Session.play <.session.Session.play>` hands to its ``on_tick`` callback.

Its controls may be called from any thread: each is queued and applied by the control loop between two ticks
(within :data:`~.run.UI_INTERVAL` s), never inside one, so a control never races the tick. A control is
validated when it is called (a bad speed or time raises at once); what it does is the player's (see
:class:`~servotween.controller.engine.player.Player`): pause, resume, speed changes and stops ramp the
playback speed, a seek comes to rest, moves at rest onto the pose at the time sought and goes on from there.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from servotween.controller.document.config import MAX_SPEED
from servotween.controller.engine.player import Phase, Player
from servotween.controller.engine.runner import StopFlag
from servotween.controller.errors import UserError

if TYPE_CHECKING:
    from .result import RunResult


@dataclass(frozen=True)
class PlaybackStatus:
    """Where a playback is, read between two ticks.

    Attributes:
        phase: what the player does (``blend-in``, ``playing``, ``paused``, ``seeking``, ``finished``, ...).
        animation_time: where it is on the animation's time line (s); None during the blend-in and loop joins.
        time_in_animation: seconds into the animation (0 ... duration; 0 during the blend-in and joins).
        duration: the animation's duration (s), first to last key (a section's).
        loop, loops: the current pass (1-based) and how many it plays (0: until stopped).
        speed, target_speed: the playback speed now and the one asked for.
        ticks, late_ticks: control ticks run so far, and how many of them were late.
        loop_end_times: when each completed pass ended (s since the run started).
        done: the run has ended.
    """

    phase: str
    animation_time: float | None
    time_in_animation: float
    duration: float
    loop: int
    loops: int
    speed: float
    target_speed: float
    ticks: int
    late_ticks: int
    loop_end_times: tuple[float, ...]
    done: bool


class Playback:
    """Controls of a playback under way, and its outcome once done (made by the session).

    Args:
        player: the run's player (read and controlled between ticks only, by the loop's thread).
        stop: the run's stop flag.
        loops: the pass count the run plays.
    """

    def __init__(self, player: Player, stop: StopFlag, loops: int):
        self._player = player
        self._stop = stop
        self._loops = loops
        self._commands: deque[Callable[[Player], object]] = deque()
        self._target = player.target_speed
        self._finished = threading.Event()
        self._result: RunResult | None = None
        self._error: BaseException | None = None
        self._status = self._read(0, 0, False)
        self._thread: threading.Thread | None = None
        self.measured: np.ndarray | None = None
        """The robot's measured positions at the last pass between ticks (shape (n,), SI, command order), None
        before the first tick."""

    # ------------------------------------------------------------------ controls (any thread)
    def pause(self) -> None:
        """Ramp the speed to 0 and hold there until :meth:`resume`."""
        self._commands.append(Player.pause)

    def resume(self) -> None:
        """Ramp the speed back to the target speed."""
        self._commands.append(Player.resume)

    def toggle_pause(self) -> None:
        """Pause when playing, resume when paused."""
        self._commands.append(Player.toggle_pause)

    def set_speed(self, speed: float) -> None:
        """Ramp to playback speed ``speed`` (> 0, at most 100).

        Raises:
            UserError: not a number in (0, 100].
        """
        if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not (
                math.isfinite(speed) and 0 < speed <= MAX_SPEED):
            raise UserError(f"set_speed: expected a number > 0 and <= {MAX_SPEED:g}, got {speed!r}")
        self._target = float(speed)
        self._commands.append(lambda p: p.set_speed(float(speed)))

    @property
    def target_speed(self) -> float:
        """The speed last asked for (by :meth:`set_speed`, or the run's), even before the loop applies it."""
        return self._target

    def seek(self, time: float) -> None:
        """Go to the animation time ``time`` (s, between the first and the last key): the playback comes to
        rest, the robot moves at rest (within 90 % of its limits) onto the pose at ``time``, and playback goes
        on from there (paused if it was).

        Raises:
            UserError: not a time within the animation.
        """
        motion = self._player.motion
        t0, t1 = (float(x) for x in motion.span)
        if isinstance(time, bool) or not isinstance(time, (int, float)) or not (t0 <= time <= t1):
            raise UserError(f"seek: expected an animation time within [{t0:g}, {t1:g}] s, got {time!r}")
        self._commands.append(lambda p: p.seek(float(time)) if not p.done else None)

    def stop(self) -> None:
        """Ramp to rest along the animation's path and end the run (its outcome is ``stopped``)."""
        self._stop.request()

    def abort(self) -> None:
        """End at once: nothing more is sent, the servos hold the last goal (its outcome is ``aborted``)."""
        self._stop.abort()

    def wait(self, timeout: float | None = None) -> RunResult:
        """Block until the run has ended; its result.

        Raises:
            TimeoutError: still running after ``timeout`` s.
            BackendError, UserError: what ended the run, raised again here.
        """
        if not self._finished.wait(timeout):
            raise TimeoutError(f"the playback is still running after {timeout} s")
        if self._thread is not None:
            self._thread.join()
        if self._error is not None:
            raise self._error
        assert self._result is not None
        return self._result

    # ------------------------------------------------------------------ state
    @property
    def status(self) -> PlaybackStatus:
        """Where the playback was at the last pass between ticks."""
        return self._status

    @property
    def done(self) -> bool:
        """The run has ended (:meth:`wait` returns at once)."""
        return self._finished.is_set()

    # ------------------------------------------------------------------ the loop's side
    def between_ticks(self, ticks: int, late: int, measured: np.ndarray | None = None) -> None:
        """Apply the queued controls and note the status and the last measured pose (the control loop's thread,
        between two ticks)."""
        while self._commands:
            self._commands.popleft()(self._player)
        self._status = self._read(ticks, late, False)
        if measured is not None:
            self.measured = measured

    def finish(self, result: RunResult | None, error: BaseException | None = None) -> None:
        """The run has ended with ``result`` (or ``error``)."""
        self._result, self._error = result, error
        ticks = result.stats.ticks if result is not None else self._status.ticks
        late = result.stats.late_ticks if result is not None else self._status.late_ticks
        self._status = self._read(ticks, late, True)
        self._finished.set()

    def _read(self, ticks: int, late: int, done: bool) -> PlaybackStatus:
        p = self._player
        phase = p.phase
        return PlaybackStatus(phase.value if isinstance(phase, Phase) else str(phase), p.animation_time,
                              p.time_in_animation, p.duration, p.loop, self._loops, p.speed, p.target_speed, ticks,
                              late, p.loop_end_times, done)
