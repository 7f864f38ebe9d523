"""Clocks and the stepper: exact step counts, determinism, frame sinks, real-time pacing logic."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from servotween.sim.backend import MujocoBackend
from servotween.sim.clock import LockstepClock, RealtimeClock
from servotween.sim.stepper import Stepper

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]


def steps_taken(backend: MujocoBackend) -> float:
    return backend.data.time / backend.model.opt.timestep


@pytest.mark.parametrize("rate", [50.0, 100.0, 125.0, 200.0, 500.0])
def test_lockstep_takes_exactly_one_period_of_steps_per_tick(rate):
    backend = MujocoBackend("builtin")
    assert isinstance(backend.clock, LockstepClock)
    per_tick = round(1 / (rate * backend.model.opt.timestep))
    before = 0.0
    for k in range(1, 101):
        backend.clock.sleep_until(k / rate)
        after = steps_taken(backend)
        assert after - before == pytest.approx(per_tick, abs=1e-6)
        assert backend.clock.now() == pytest.approx(k / rate, abs=1e-9)
        before = after


def test_lockstep_never_steps_backwards_or_for_the_present():
    backend = MujocoBackend("builtin")
    backend.clock.sleep_until(0.1)
    backend.clock.sleep_until(0.05)
    backend.clock.sleep_until(0.1)
    assert steps_taken(backend) == pytest.approx(100)


def test_lockstep_is_deterministic():
    def play() -> np.ndarray:
        backend = MujocoBackend("builtin", [(n, n) for n in ARM], initial={"shoulder": 0.3})
        for k in range(1, 151):
            t = k / 100
            backend.write_goals(0.6 * np.sin(2 * np.pi * 0.7 * t + np.arange(6)))
            backend.clock.sleep_until(t)
        return backend.data.qpos.copy()

    first, second = play(), play()
    assert np.array_equal(first, second)
    assert np.abs(first).max() > 0.1  # it really moved


class FakeWall:
    """A wall clock that only moves when slept on or polled (each poll costs 0.1 ms)."""

    def __init__(self):
        self.t = 1000.0
        self.sleeps: list[float] = []

    def perf_counter(self) -> float:
        self.t += 1e-4
        return self.t

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.t += seconds


def test_realtime_steps_physics_then_sleeps_then_spins():
    backend = MujocoBackend("builtin")
    wall = FakeWall()
    clock = RealtimeClock(backend.stepper, perf_counter=wall.perf_counter, sleep=wall.sleep)
    assert clock.now() == pytest.approx(1e-4)
    clock.sleep_until(0.02)
    assert backend.data.time == pytest.approx(0.02)  # physics reached the deadline first
    assert len(wall.sleeps) == 1 and wall.sleeps[0] == pytest.approx(0.02 - 1e-3, abs=5e-4)
    assert 0.02 <= clock.now() < 0.0204  # then spun up to the deadline
    wall.t += 0.5  # the caller was late: no sleep, physics catches up
    clock.sleep_until(0.05)
    assert len(wall.sleeps) == 1 and backend.data.time == pytest.approx(0.05)


def test_realtime_restart_aligns_wall_and_sim_time():
    backend = MujocoBackend("builtin", realtime=True)
    assert isinstance(backend.clock, RealtimeClock)
    backend.clock.sleep_until(0.003)
    backend.open()  # restart: now() counts from the simulated time
    assert abs(backend.clock.now() - backend.data.time) < 0.05
    backend.close()


class Recorder:
    """A frame sink that records the simulated times it was handed."""

    def __init__(self, period: float):
        self.period = period
        self.next_time = 0.0
        self.times: list[float] = []

    def capture(self, data: mujoco.MjData) -> None:
        self.times.append(data.time)
        self.next_time += self.period


def test_stepper_feeds_frame_sinks_at_their_own_rate():
    backend = MujocoBackend("builtin")
    sink = Recorder(1 / 30)
    backend.stepper.frame_sinks.append(sink)
    hooks = []
    backend.stepper.after_advance.append(lambda: hooks.append(backend.data.time))
    for k in range(1, 101):
        backend.clock.sleep_until(k / 100)
    assert len(sink.times) == 31  # t = 0, 1/30, …, 1
    np.testing.assert_allclose(sink.times, np.arange(31) / 30, atol=0.5e-3)  # nearest 1 ms step
    assert len(hooks) == 100 and steps_taken(backend) == pytest.approx(1000)


def test_stepper_step_counts():
    model = mujoco.MjModel.from_xml_string("<mujoco><option timestep='0.002'/><worldbody/></mujoco>")
    stepper = Stepper(model, mujoco.MjData(model))
    assert stepper.steps_until(0.0101) == 5 and stepper.steps_until(0.0099) == 5 and stepper.steps_until(-1) == 0
    stepper.advance_to(0.0101)
    assert stepper.data.time == pytest.approx(0.010)
