"""The Backend contract, checked the same way on every backend (see controller/engine/backend.py).

Each backend joins through a :class:`Harness` in :data:`HARNESSES`: how to make one, how long its joints take
to reach a goal, and how to make one of its joints report a fault (None where the backend cannot have one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pytest

from servotween.controller.engine.backend import Backend, Capabilities, Fault, JointSpec, RobotState
from servotween.controller.terms import FAULTS, JOINT_KINDS

from _fakes import FakeBackend


@dataclass(frozen=True)
class Harness:
    """How the suite drives one backend.

    Attributes:
        make: a new, unopened backend.
        settle: seconds of its clock a joint needs to reach a goal 0.2 rad away.
        tolerance: how close (rad or m) a powered joint gets to its goal after ``settle``.
        inject_fault: make joint 0 report a fault at the next read, or None where the backend has none.
    """

    make: Callable[[], Backend]
    settle: float
    tolerance: float
    inject_fault: Callable[[Backend], None] | None = None


def _fake() -> Backend:
    return FakeBackend(start=(0.1, -0.2, 0.03))


def _fake_fault(backend) -> None:
    backend.health[backend.reads] = ((0,), (Fault(0, "overload", "error register 0x20"),))


def _mujoco() -> Backend:
    from servotween.sim.backend import MujocoBackend

    return MujocoBackend("builtin:arm")


def _dynamixel() -> Backend:
    """The Dynamixel backend on the real dynamixel-sdk, over TCP to an emulated arm (stopped at close)."""
    from servotween.hardware.backend import DynamixelBackend
    from servotween.hardware.settings import BusSettings, ServoJoint
    from servotween.sim.emulator import Emulator

    from _dxl import ARM, TEST_SLACK_S, arm_servos

    emulator = Emulator(arm_servos(), tcp_port=0).start()

    class OnEmulator(DynamixelBackend):
        def close(self) -> None:
            try:
                super().close()
            finally:
                emulator.stop()

    backend = OnEmulator([ServoJoint(name, i + 1, "XM430-W350") for i, name in enumerate(ARM)],
                         BusSettings(emulator.url), 100, slack_s=TEST_SLACK_S)
    backend.emulator = emulator
    return backend


def _dynamixel_fault(backend) -> None:
    import time

    emulator = backend.emulator
    emulator.faults.overload(1, emulator.now())            # ID 1 drives joint 0
    deadline = time.monotonic() + 1.0
    while not emulator.servo(1).hardware_error and time.monotonic() < deadline:
        time.sleep(0.002)                                  # latched at the servo's next firmware pass


HARNESSES = {
    "fake": Harness(_fake, settle=0.2, tolerance=1e-6, inject_fault=_fake_fault),
    "mujoco": Harness(_mujoco, settle=1.0, tolerance=0.05),
    "dynamixel": Harness(_dynamixel, settle=1.0, tolerance=0.05, inject_fault=_dynamixel_fault),
}


@pytest.fixture(params=sorted(HARNESSES))
def harness(request) -> Harness:
    return HARNESSES[request.param]


@pytest.fixture
def backend(harness):
    b = harness.make()
    b.open()
    yield b
    b.close()


def wait(backend, seconds: float) -> RobotState:
    """Let the backend's clock run ``seconds``, reading each 10 ms as a control loop would; the last state."""
    clock = backend.clock
    end = clock.now() + seconds
    state = backend.read_state()
    while True:
        before = clock.now()
        if before >= end:                    # a wall clock gets there
            return state
        clock.sleep_until(min(end, before + 0.01))
        state = backend.read_state()
        if clock.now() <= before:            # the deadline is closer than a simulated clock's resolution
            return state


def start(backend) -> RobotState:
    """The engine's start sequence: read, latch the measured pose as goal, torque on."""
    state = backend.read_state()
    backend.write_goals(state.position)
    backend.set_torque(True)
    return state


def test_joints_and_capabilities_are_declared(backend):
    joints = list(backend.joints)
    assert joints and all(isinstance(j, JointSpec) for j in joints)
    assert len({j.name for j in joints}) == len(joints)
    for j in joints:
        assert j.kind in JOINT_KINDS and j.lower < j.upper
    assert isinstance(backend.capabilities, Capabilities)


def test_readings_are_si_arrays_of_the_declared_shape(backend):
    n = len(backend.joints)
    caps = backend.capabilities
    state = backend.read_state()
    assert state.position.shape == (n,) and state.position.dtype == float
    assert np.all(np.isfinite(state.position))
    for field, declared, where in (("velocity", caps.velocity, None), ("effort", caps.effort, caps.effort_joints),
                                   ("current", caps.current, caps.current_joints)):
        value = getattr(state, field)
        assert (value is not None) == declared, field
        if value is not None:
            measured = np.zeros(n, dtype=bool)
            measured[list(range(n)) if where is None else list(where)] = True
            assert value.shape == (n,) and np.all(np.isfinite(value[measured])), field
            assert np.all(np.isnan(value[~measured])), field      # a joint that does not measure it says so
    later = wait(backend, 0.05)
    assert later.time >= state.time


def test_torque_on_after_latching_the_measured_pose_does_not_move(backend, harness):
    before = start(backend)
    after = wait(backend, harness.settle)
    np.testing.assert_allclose(after.position, before.position, atol=harness.tolerance)


def test_goals_are_radians_or_metres_whatever_the_config_units(backend, harness):
    state = start(backend)
    goal = state.position.copy()
    goal[0] += 0.2                          # 0.2 rad (11.5°): in degrees it would be a 0.2° nudge
    backend.write_goals(goal)
    after = wait(backend, harness.settle)
    assert abs(after.position[0] - goal[0]) <= harness.tolerance


def test_torque_can_be_relaxed_per_joint(backend, harness):
    state = start(backend)
    backend.set_torque(False, [0])
    goal = state.position + 0.2
    backend.write_goals(goal)
    after = wait(backend, harness.settle)
    assert abs(after.position[0] - goal[0]) > 0.1           # the relaxed joint does not follow its goal
    np.testing.assert_allclose(after.position[1:], goal[1:], atol=harness.tolerance)   # the others do
    backend.set_torque(True, [0])
    backend.write_goals(after.position)                      # latch where it is before powering on again
    again = wait(backend, harness.settle)
    assert abs(again.position[0] - after.position[0]) <= max(harness.tolerance, 0.05)


def test_a_healthy_reading_reports_no_fault(backend):
    start(backend)
    state = wait(backend, 0.05)
    assert state.faults == ()
    assert state.stale is None or not state.stale.any()


def test_faults_are_reported_by_name_on_their_joint(backend, harness):
    if harness.inject_fault is None:
        pytest.skip("this backend has no faults to inject (a simulation's readings never fail)")
    start(backend)
    harness.inject_fault(backend)
    state = backend.read_state()
    assert state.faults and all(f.name in FAULTS for f in state.faults)
    assert {f.joint for f in state.faults} == {0}
    if state.stale is not None:
        assert state.stale.shape == (len(backend.joints),)


def test_close_is_safe_twice(harness):
    b = harness.make()
    b.open()
    b.close()
    b.close()
