"""Small fakes for the runner tests: a lock-step clock and a backend (I/O), a motion and the real pipeline."""

from __future__ import annotations

import numpy as np

from servotween.controller.engine.backend import BackendError, Capabilities, Fault, JointSpec, RobotState
from servotween.controller.document.motion import Motion
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import Player
from servotween.controller.engine.runner import Pipeline
from servotween.controller.engine.safety import SafetyFilter
from servotween.interp import quintic_hermite

JOINTS = (JointSpec("base"), JointSpec("elbow"), JointSpec("lift", "slide"))


class FakeClock:
    """Lock-step clock: ``sleep_until`` jumps to the deadline, plus an optional oversleep.

    Attributes:
        deadlines: every deadline asked for, in order.
        oversleep: tick index (0-based call of sleep_until) -> extra seconds slept at that call.
        jitter: seconds added to every sleep (a clock that always wakes a little late).
    """

    def __init__(self, start: float = 100.0, jitter: float = 0.0):
        self.t = start
        self.deadlines: list[float] = []
        self.oversleep: dict[int, float] = {}
        self.jitter = jitter

    def now(self) -> float:
        return self.t

    def sleep_until(self, deadline: float) -> None:
        extra = self.oversleep.get(len(self.deadlines), 0.0)
        self.deadlines.append(deadline)
        self.t = max(self.t, deadline) + self.jitter + extra


class FakeBackend:
    """Joints follow the goal with a first-order lag of one tick while powered; records every call.

    Args:
        fail_after: raise BackendError on this many-th write_goals (1-based), None never.
        health: read index (0-based count of read_state calls) -> (stale joints, faults) to report at that read.
    """

    def __init__(self, start=(0.0, 0.0, 0.0), clock: FakeClock | None = None, fail_after: int | None = None,
                 health: dict[int, tuple[tuple[int, ...], tuple[Fault, ...]]] | None = None):
        self._pos = np.array(start, dtype=float)
        self._goal = self._pos.copy()
        self._clock = FakeClock() if clock is None else clock
        self.fail_after = fail_after
        self.health = dict(health or {})
        self.calls: list[tuple] = []
        self.goals: list[np.ndarray] = []
        self.powered = np.zeros(len(JOINTS), dtype=bool)
        self.reads = 0
        self.closed = 0

    @property
    def joints(self):
        return JOINTS

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(wall_clock=False)

    @property
    def clock(self):
        return self._clock

    @property
    def torque(self) -> bool:
        return bool(self.powered.all())

    def open(self):
        pass

    def close(self):
        self.closed += 1

    def read_state(self) -> RobotState:
        self._pos += np.where(self.powered, 0.5 * (self._goal - self._pos), 0.0)
        self.calls.append(("read",))
        stale_joints, faults = self.health.get(self.reads, ((), ()))
        self.reads += 1
        stale = None
        if stale_joints:
            stale = np.zeros(len(JOINTS), dtype=bool)
            stale[list(stale_joints)] = True
        return RobotState(self._clock.now(), self._pos.copy(), stale=stale, faults=tuple(faults))

    def write_goals(self, positions) -> None:
        self.calls.append(("write",))
        self.goals.append(np.array(positions, dtype=float))
        if self.fail_after is not None and len(self.goals) >= self.fail_after:
            raise BackendError("port /dev/fake: no status packet from ID 2", joint="elbow", servo_id=2)
        self._goal = np.array(positions, dtype=float)

    def set_torque(self, enabled: bool, joints=None) -> None:
        self.calls.append(("torque", enabled) if joints is None else ("torque", enabled, tuple(joints)))
        self.powered[slice(None) if joints is None else list(joints)] = enabled


def fake_motion(duration: float = 2.0):
    """A BoundMotion on JOINTS: base 0→30°, elbow 0→-45° (rest-to-rest quintics), lift held at 0.05 m."""
    y = np.array([[0.0, 0.0], [30.0, -45.0]])
    curve = quintic_hermite([0.0, duration], y, np.zeros_like(y), np.zeros_like(y))
    motion = Motion(["base", "elbow"], "deg", curve, [0, 1], key_times=[0.0, duration], name="fake")
    return motion.bind([j.name for j in JOINTS], [np.pi / 180, np.pi / 180, 1.0], np.array([0.0, 0.0, 0.05]))


LIMITS = JointLimits.build([-np.inf] * 3, [np.inf] * 3, [3.0, 3.0, 0.5], [15.0, 15.0, 2.5])
"""Limits for JOINTS (SI): wide enough that the fake motion plays as written."""


def pipeline(duration: float = 2.0, start=(0.0, 0.0, 0.0), lead=None, limits: JointLimits = LIMITS) -> Pipeline:
    """The real Player and SafetyFilter on :func:`fake_motion`, as the runner drives them."""
    return Pipeline(Player(fake_motion(duration), limits), SafetyFilter(limits, np.array(start, dtype=float)), lead)
