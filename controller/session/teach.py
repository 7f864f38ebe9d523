"""Teach mode's loop: poses given to a compliant robot by hand, captured as samples.

:func:`teach` relaxes the chosen joints of an open robot (torque off: compliant, still measured), holds the
others where they are, and reads the pose every control tick until its input says :data:`QUIT`: the relaxed
joints' goals follow their measured positions, so turning their torque on again at the end does not move them.
Keyframe mode records the pose at each :data:`CAPTURE`; continuous mode samples it a given number of times a
second. :func:`keyframes` turns a capture into the keys a file holds: one per capture, or the fewest samples
whose curve reproduces the stream within a tolerance (:func:`servotween.interp.reduce.fewest_keys`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

import numpy as np

from servotween.controller.document.writer import RECORD_DECIMALS, recorded_number
from servotween.controller.engine.runner import StopFlag
from servotween.controller.errors import BackendError, UserError

from .backends import Robot

CAPTURE, QUIT = "capture", "quit"
"""What an input source says: capture a keyframe; end the recording."""
LIMIT_SHARE = 0.95
"""A stream's keys keep its curve within this share of the joints' velocity and acceleration limits."""


class InputSource(Protocol):
    """Where the user's commands come from: :data:`CAPTURE` and :data:`QUIT` events."""

    def poll(self, t: float) -> list[str]:
        """The events since the last call; ``t`` is the recording's time (s). Never blocks."""
        ...


@dataclass
class Capture:
    """What a teach session captured, in SI.

    Attributes:
        times: seconds since the recording started, shape (m,): when each reading began (the backend's time of
            the reading; in a stream, after a reading that failed, that one's).
        poses: the chosen joints' positions, shape (m, k), SI.
        captured: the recording times (s) of the Enter presses (keyframe mode).
        finished: ended by the user (q, the end of input, the viewer closed), not by a signal.
        spans: how long each reading took (s), shape (m,): the positions were taken between ``times`` and
            ``times + spans`` (a bus read samples when its request arrives, and its reply may come late).
        unpowered: why powering the relaxed joints again at the end failed (the bus's error), or None: the
            capture is kept, the joints may still be without torque.
    """

    times: np.ndarray
    poses: np.ndarray
    captured: list[float]
    spans: np.ndarray
    finished: bool = True
    unpowered: BackendError | None = None


@dataclass(frozen=True)
class Sampling:
    """How a recording takes its keys: one per capture (keyframe mode: ``spacing`` s apart, else at their capture
    times), or ``continuous_hz`` samples a second (continuous mode)."""

    continuous_hz: float | None = None
    spacing: float | None = None

    def key_times(self, since_first: np.ndarray) -> np.ndarray:
        """Keyframe mode: the key times (s) of captures taken ``since_first`` s after the first, shape (m,)."""
        return self.spacing * np.arange(since_first.size) if self.spacing is not None else since_first


def teach(robot: Robot, chosen: Sequence[int], rate_hz: float, source: InputSource, *,
          sampling: Sampling = Sampling(), flag: StopFlag | None = None,
          on_tick: Callable[[float], None] | None = None, say: Callable[[str], None] = print) -> Capture:
    """Relax the ``chosen`` joints of an open robot, hold the others, and record until :data:`QUIT` (or the
    robot's own interface asks for a stop: a viewer window closed).

    Every control tick (``rate_hz``, on the backend's clock) reads the state and writes goals: the hold pose
    for held joints, the measured position for relaxed ones. Keyframe mode records the pose at each
    :data:`CAPTURE` (and says each key with its time as the file will hold it); continuous mode records it
    every 1/``sampling.continuous_hz`` s. A sample's time is the backend's
    time of its reading (``RobotState.time``: when a bus read's request went out, the physics time of a
    simulation), not when the tick ran, and how long the reading took is kept with it (``spans``; after a
    reading that failed, from that one's request: a late reply to it may have answered this one).
    ``on_tick(t)`` runs after each tick's writes (a script's hook). At the end the relaxed joints are powered
    again where they are; if the bus fails then, the capture is still returned, with the error
    (:attr:`Capture.unpowered`).
    """
    flag = flag or StopFlag()
    backend = robot.backend
    clock = backend.clock
    state = backend.read_state()
    goals = state.position.copy()
    backend.write_goals(goals)
    backend.set_torque(True)
    relaxed = list(chosen)
    backend.set_torque(False, relaxed)
    idx = np.asarray(relaxed, dtype=int)
    period = 1.0 / rate_hz
    sample_every = None if sampling.continuous_hz is None else 1.0 / sampling.continuous_hz
    times: list[float] = []
    spans: list[float] = []
    poses: list[np.ndarray] = []
    captured: list[float] = []
    t0 = clock.now()
    k = 0
    next_sample = 0.0
    missed: float | None = None       # the request time of the last tick's reading, when it failed
    finished = False
    unpowered: BackendError | None = None
    try:
        while not flag.requested:
            k += 1
            clock.sleep_until(t0 + k * period)
            before = clock.now()
            state = backend.read_state()
            t = state.time - t0
            # The reading was taken between its request and its reply, or, after a reading that failed, perhaps
            # at that one's request (a late reply to it may have answered this one).
            start = t if missed is None else missed
            span = t + (clock.now() - before) - start
            goals[idx] = state.position[idx]
            backend.write_goals(goals)
            fresh = state.stale is None or not state.stale[idx].any()     # a failed reading is no sample
            missed = t if state.stale is not None and state.stale.any() else None
            if sample_every is not None and fresh and t >= next_sample - 1e-9:
                times.append(start)
                spans.append(span)
                poses.append(state.position[idx].copy())
                # The next on the HZ grid, but never closer than 3/4 of a period after a late one: samples
                # bunched by a late tick would read the same motion twice, a key's worth of jitter apart.
                next_sample = max(next_sample + sample_every, t + 0.75 * sample_every)
            for event in source.poll(t):
                if event == QUIT:
                    finished = True
                    flag.request()
                elif event == CAPTURE and sample_every is None and not fresh:
                    say("no keyframe: this tick's reading failed; press Enter again")
                elif event == CAPTURE and sample_every is None and sampling.spacing is None and captured and (
                        t <= captured[-1]):      # two presses read at once: one key time, twice
                    say(f"no keyframe: keyframe {len(captured) - 1} was captured at this time already")
                elif event == CAPTURE and sample_every is None:
                    times.append(t)
                    spans.append(span)
                    poses.append(state.position[idx].copy())
                    captured.append(t)
                    written = sampling.key_times(np.asarray(captured) - captured[0])[-1]
                    say(f"keyframe {len(captured) - 1} at {recorded_number(written)} s")      # its t: in the file
            if on_tick is not None:
                on_tick(t)
            if robot.stop_requested():
                finished = True
                flag.request()
    finally:
        if not flag.aborted:
            try:
                state = backend.read_state()
                goals[idx] = state.position[idx]
                backend.write_goals(goals)
                backend.set_torque(True, relaxed)
            except BackendError as exc:      # what was recorded is kept: the file is written, then this said
                unpowered = exc
    k_joints = len(relaxed)
    return Capture(np.array(times), np.array(poses).reshape(-1, k_joints), captured, np.array(spans),
                   finished, unpowered)


# --------------------------------------------------------------------------------------------- the file
def keyframes(rec: Capture, scale: np.ndarray, *, spacing: float | None = None,
              tolerance: float | None = None, method: str = "pchip",
              limits: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Key times (s, from 0) and poses (config units, shape (n, k)) of a recording.

    Keyframe mode: one key per capture, at its time since the first (or ``index × spacing``). Continuous mode
    (``tolerance`` given): the fewest samples whose ``method`` curve comes within ``tolerance`` of every
    sample somewhere while its reading was under way (``rec.spans``), the rounding of the file's values
    included; with ``limits`` (velocity and acceleration per joint, config units) the curve is also kept within
    :data:`LIMIT_SHARE` of them where the samples allow (a motion recorded within them gives a file ``check``
    passes).
    """
    from servotween.interp import InterpolationError
    from servotween.interp.reduce import fewest_keys

    values = rec.poses * scale
    t = Sampling(spacing=spacing).key_times(rec.times - (rec.times[0] if rec.times.size else 0.0))
    if tolerance is None or t.size <= 2:
        return t, values
    margin = 0.5 * 10.0 ** -RECORD_DECIMALS
    try:
        bounds = {} if limits is None else {"velocity": LIMIT_SHARE * limits[0],
                                            "acceleration": LIMIT_SHARE * limits[1]}
        keep = fewest_keys(t, values, max(tolerance - margin, 0.5 * tolerance), method, late=rec.spans, **bounds)
    except InterpolationError as e:
        raise UserError(f"--method {method}: {e}; choose another method or a larger --tolerance") from None
    return t[keep], values[keep]
