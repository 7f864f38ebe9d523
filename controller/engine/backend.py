"""The contract between the playback engine and a robot: what every backend provides and guarantees.

``sim`` (MuJoCo) and ``hardware`` (Dynamixel) implement :class:`Backend`; the engine imports neither. All
values are SI: radians for hinge joints, metres for slide joints, seconds, N·m or N, amperes. Arrays are
float64 of shape ``(n_joints,)`` in the order of :attr:`Backend.joints`.

Guarantees every backend keeps (``tests/test_backend_conformance.py`` checks each of them on every backend):

1. **Life cycle.** ``open()`` → ``read_state()`` → ``write_goals(measured)`` → ``set_torque(True)`` → ticks of
   ``read_state()``/``write_goals()`` → ``set_torque(False)`` or hold → ``close()``. ``close()`` is safe to call
   twice and after a failed ``open()``.
2. **Limits after open.** :attr:`Backend.joints` is final once ``open()`` returns: a servo's own position
   limits live in its EEPROM, so the limits a backend imposes may only be known then. The engine merges them
   with the config's after ``open()``.
3. **No jump at torque on.** Enabling torque never moves a joint: the goal last written is latched (the engine
   writes the measured pose first).
4. **Per-joint torque.** ``set_torque(enabled, joints)`` powers or relaxes only the named joints; a relaxed
   joint is compliant and still reported by ``read_state()``.
5. **Health.** ``read_state()`` never hides a failure: a joint whose reading failed this tick is marked
   ``stale`` (its last good value is reported) and each hardware error flag appears in ``faults`` by name (see
   :data:`~servotween.controller.terms.FAULTS`). A bus that fails outright raises :class:`BackendError`.
6. **Units.** Positions, velocities and efforts are SI whatever the robot config's units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Collection, Protocol, Sequence, runtime_checkable

import numpy as np

from servotween.controller.errors import BackendError
from servotween.controller.terms import JointKind

__all__ = ["Backend", "BackendError", "Capabilities", "Clock", "Fault", "GainControl", "JointSpec", "RobotState"]


@dataclass(frozen=True)
class JointSpec:
    """One driven joint as the backend knows it.

    Attributes:
        name: the robot config's joint name.
        kind: ``"hinge"`` (radians) or ``"slide"`` (metres).
        lower, upper: position limits the hardware or model itself imposes (SI), or ±inf.
        servo_id: the Dynamixel ID driving it, or None (a simulated joint).
    """

    name: str
    kind: JointKind = "hinge"
    lower: float = -np.inf
    upper: float = np.inf
    servo_id: int | None = None

    def label(self) -> str:
        """How messages name the joint: ``'elbow'`` or ``'elbow' (ID 3)``."""
        return f"{self.name!r}" + (f" (ID {self.servo_id})" if self.servo_id is not None else "")


@dataclass(frozen=True)
class Capabilities:
    """What a backend measures and can do.

    Attributes:
        velocity: ``RobotState.velocity`` is filled.
        effort: ``RobotState.effort`` (N·m / N) is filled.
        current: ``RobotState.current`` (A) is filled.
        wall_clock: ticks run on the wall clock (else on simulated time, lock-step).
        effort_joints, current_joints: where ``effort`` / ``current`` is set but not every joint measures it
            (servos of different models on one bus), the indices of the joints that do; the others read NaN.
            None: every joint.
    """

    velocity: bool = False
    effort: bool = False
    current: bool = False
    wall_clock: bool = True
    effort_joints: tuple[int, ...] | None = None
    current_joints: tuple[int, ...] | None = None


@dataclass(frozen=True)
class Fault:
    """A fault of one joint, as read this tick.

    Attributes:
        joint: index into :attr:`Backend.joints`.
        name: one of :data:`~servotween.controller.terms.FAULTS`.
        detail: what the backend knows (the SDK's message, the error register's value), for people.
    """

    joint: int
    name: str
    detail: str = ""


@dataclass
class RobotState:
    """Measured state at one instant.

    Attributes:
        time: the backend clock's time of the reading (s).
        position: measured positions, shape (n,), SI; for a stale joint, its last good reading.
        velocity: measured velocities, shape (n,), SI per second, or None if the backend has none.
        effort: measured torque (N·m) or force (N), shape (n,), or None.
        current: measured motor current (A), shape (n,), or None.
        stale: shape (n,) bool, True where this tick's reading failed; None when every reading is fresh.
        faults: the joints' faults this tick (empty when all is well).
    """

    time: float
    position: np.ndarray
    velocity: np.ndarray | None = None
    effort: np.ndarray | None = None
    current: np.ndarray | None = None
    stale: np.ndarray | None = None
    faults: tuple[Fault, ...] = ()


class Clock(Protocol):
    """The backend's time base: wall time for hardware, simulated time in lock-step."""

    def now(self) -> float:
        """Seconds since an arbitrary origin, monotonic."""
        ...

    def sleep_until(self, deadline: float) -> None:
        """Return at (or, for a real clock, as soon after as possible) ``deadline`` seconds."""
        ...


class Backend(Protocol):
    """A robot the engine can stream setpoints to (see the module docstring for the guarantees)."""

    @property
    def joints(self) -> Sequence[JointSpec]:
        """The driven joints, in command order; final after :meth:`open`."""
        ...

    @property
    def capabilities(self) -> Capabilities:
        """What :meth:`read_state` fills and which extras exist."""
        ...

    @property
    def clock(self) -> Clock:
        """The time base ticks are scheduled on."""
        ...

    def open(self) -> None:
        """Connect (open the port, load the model) and learn the hardware's limits.

        Raises:
            SetupError: the robot is not as the config says (a wrong model), naming the joint.
            BackendError: the connection failed, or a part does not answer (a missing servo), naming the joint.
        """
        ...

    def close(self) -> None:
        """Release the port/model. Safe to call twice and after a failed :meth:`open`."""
        ...

    def read_state(self) -> RobotState:
        """Measured state of all joints. Raises BackendError when the bus fails outright."""
        ...

    def write_goals(self, positions: np.ndarray) -> None:
        """Command goal positions for all joints at once, shape (n,), SI."""
        ...

    def set_torque(self, enabled: bool, joints: Collection[int] | None = None) -> None:
        """Power (``True``) or relax the joints at these indices (all when None); never moves a joint."""
        ...



@runtime_checkable
class GainControl(Protocol):
    """An optional capability: the servos' position-controller gains can be changed while running.

    Gains are in the Dynamixel control table's own units, the raw values of Position P/I/D Gain (addresses
    84/82/80 on X-series servos, 0..16383; the e-Manual's K_P = P/128, K_I = I/65536, K_D = D/16), whatever
    the backend: a simulated robot maps them onto its actuators' stiffness, damping and an integral term (see
    its docs).
    """

    def set_gains(self, joint: int, p: int, i: int, d: int) -> None:
        """Write joint ``joint``'s (index into :attr:`Backend.joints`) Position P, I and D gains; takes effect at
        once, torque on or off, and never moves the joint by itself. Raises BackendError on a bus failure."""
        ...
