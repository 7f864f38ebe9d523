"""Live: the connected robot follows the studio's playhead and playback, through the session's limited moves.

Every motion goes through a :class:`~servotween.controller.session.session.Session` (its check before
anything moves, its player and safety filter): the studio has no other way to command the robot, so no page
can send a command beyond the limits. What each control does:

- following the playhead (scrubbing): a playback of the animation, paused, seeking to each time the playhead
  is moved to (:meth:`Playback.seek <servotween.controller.session.playback.Playback.seek>`: the robot comes
  to rest, moves at rest within 90 % of its limits onto the pose at that time, and a later seek redirects the
  move), so a jump of the playhead never jumps the robot;
- play: the same playback resumed from there at the chosen speed (a loop range: a playback of that section,
  looping until paused); pause ramps it to rest along the animation's path;
- an edit: the playback is stopped where it is (ramping to rest along the old path) and started again on the
  edited animation, sought to where it stopped (and resumed if it was playing);
- a playback that would exceed the robot's limits is refused as ``play`` refuses it (the page shows why).

A playback that has ended (the animation played to its end) is started again by the next control: it blends
in from where the robot is. The methods block (a start is checked first) and are meant for one worker thread.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from servotween.controller.document.animation import Animation
from servotween.controller.session.playback import Playback
from servotween.controller.session.session import Session


class Live:
    """The robot following the studio (see the module docstring).

    Args:
        connect: opens the robot's session (called on first use).
        anim: the animation to follow.
        span: its compiled motion's span (s, animation time): where the playhead can be.
    """

    def __init__(self, connect: Callable[[], Session], anim: Animation, span: tuple[float, float]):
        self._connect = connect
        self.session: Session | None = None
        self.anim, self.span = anim, span
        self.playback: Playback | None = None
        self._loop: tuple[float, float] | None = None      # the section the playback plays, looping
        self.failure: str | None = None
        """Why the last playback ended early (a robot failure), once."""

    # --------------------------------------------------------------------------------------- controls
    def open(self) -> Session:
        """The robot's session, connected on first use (UserError, BackendError when it cannot be)."""
        if self.session is None:
            self.session = self._connect()
        return self.session

    def seek(self, time: float) -> None:
        """Follow the playhead to ``time`` (s, animation time): paused there."""
        pb = self._running(None)
        if pb is None or not self._within(time):
            pb = self._start(None)
        pb.pause()
        pb.seek(self._clamped(time))

    def play(self, time: float, speed: float, loop: tuple[float, float] | None = None) -> None:
        """Play from ``time`` at ``speed`` (a ``loop`` section (from, to): that section, looping)."""
        pb = self._running(loop)
        if pb is None:
            pb = self._start(loop)
            pb.seek(self._clamped(time))
        elif pb.status.phase in ("paused", "seeking") and abs((pb.status.animation_time or time) - time) > 1e-6:
            pb.seek(self._clamped(time))
        pb.set_speed(speed)
        pb.resume()

    def pause(self) -> None:
        """Ramp the playback to rest along the animation's path (it stays, paused)."""
        pb = self._running(self._loop)
        if pb is not None:
            pb.pause()

    def set_speed(self, speed: float) -> None:
        pb = self._running(self._loop)
        if pb is not None:
            pb.set_speed(speed)

    def follow(self, anim: Animation, span: tuple[float, float]) -> None:
        """The animation was edited (``span``: its motion's): a playback under way goes on with the new version
        from where it stops."""
        self.anim, self.span = anim, span
        pb = self._running(self._loop)
        if pb is None:
            return
        playing = pb.status.phase not in ("paused", "seeking") and pb.status.target_speed > 0
        speed, loop = pb.target_speed, self._loop
        pb.pause()
        self._end(pb)
        at = pb.status.animation_time
        fresh = self._start(loop)
        fresh.pause()
        if at is not None:
            fresh.seek(self._clamped(at))
        if playing:
            fresh.set_speed(speed)
            fresh.resume()

    def stop(self) -> None:
        """End the playback (the robot ramps to rest and holds there)."""
        if self.playback is not None:
            self._end(self.playback)
            self.playback = None

    def close(self) -> None:
        """Stop, and release the robot."""
        self.stop()
        if self.session is not None:
            self.session.close()
            self.session = None

    # ------------------------------------------------------------------------------------------- state
    def status(self) -> dict[str, object]:
        """Where the robot's playback is: ``phase``, ``time`` (animation time, or None), ``playing``."""
        pb = self.playback
        if pb is None:
            return {"phase": "idle", "time": None, "playing": False}
        s = pb.status
        return {"phase": s.phase, "time": s.animation_time,
                "playing": not s.done and s.phase not in ("paused", "seeking", "finished")}

    def measured(self) -> np.ndarray | None:
        """The robot's measured pose (SI, the session's joint order), or None when not connected."""
        session = self.session
        if session is None:
            return None
        pb = self.playback
        if pb is not None and not pb.done:
            return pb.measured
        try:
            return session.state().position
        except RuntimeError:          # a playback is still winding up
            return pb.measured if pb is not None else None

    # ------------------------------------------------------------------------------------------ helpers
    def _running(self, loop: tuple[float, float] | None) -> Playback | None:
        """The playback under way, if it plays the same section (else it is stopped)."""
        pb = self.playback
        if pb is None:
            return None
        if pb.done:
            self._finished(pb)
            return None
        if loop != self._loop:
            self.stop()
            return None
        return pb

    def _start(self, loop: tuple[float, float] | None) -> Playback:
        """A new playback of the animation (a section of it, looping), from where the robot is.

        Raises:
            Infeasible: it exceeds the robot's limits (nothing moves). UserError: a bad section.
        """
        session = self.open()
        if self.playback is not None:
            self._end(self.playback)
        self.playback = None
        self._loop = loop
        self.playback = session.start(self.anim, section=loop, loops=0 if loop is not None else 1)
        return self.playback

    def _end(self, pb: Playback) -> None:
        pb.stop()
        try:
            pb.wait()
        except Exception as e:        # noqa: BLE001 - the robot failed: said once, the next control starts again
            self.failure = str(e)

    def _finished(self, pb: Playback) -> None:
        try:
            pb.wait()
        except Exception as e:        # noqa: BLE001 - as above
            self.failure = str(e)
        self.playback = None

    def _span(self) -> tuple[float, float]:
        return self._loop if self._loop is not None else self.span

    def _within(self, time: float) -> bool:
        a, b = self._span()
        return a <= time <= b

    def _clamped(self, time: float) -> float:
        a, b = self._span()
        return min(max(float(time), a), b)
