"""Fault policies in the control loop: warn plays on, stop ramps down, hold brakes in place, abort ends at once."""

from __future__ import annotations

import numpy as np
import pytest

from servotween.controller.engine.backend import Fault
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import Player
from servotween.controller.engine.runner import LoopSettings, Pipeline, run
from servotween.controller.engine.safety import SafetyFilter

from _fakes import FakeBackend, fake_motion

LIMITS = JointLimits.build([-2.0, -2.0, -1.0], [2.0, 2.0, 1.0], [1.0, 1.0, 0.5], [5.0, 5.0, 2.5])


def play(backend, faults=None, duration=2.0):
    motion = fake_motion(duration)
    state = backend.read_state()
    player = Player(motion, LIMITS)
    safety = SafetyFilter(LIMITS, state.position, min_dt=0.01)
    reports = []
    stats = run(backend, Pipeline(player, safety), LoopSettings(100, faults=faults), on_fault=reports.append)
    return stats, reports, np.array(backend.goals)


def test_a_stale_reading_is_reported_once_and_playback_goes_on():
    backend = FakeBackend(health={50: ((1,), ()), 51: ((1,), ())})
    stats, reports, _ = play(backend)
    assert [(r.joint, r.fault, r.policy) for r in reports] == [("'elbow'", "stale", "warn")]
    assert stats.failure is None and not stats.interrupted
    assert stats.stale_readings == 2
    assert stats.duration > 2.0                               # the whole animation played


def test_stop_ramps_the_playback_to_rest_and_names_the_fault():
    backend = FakeBackend(health={60: ((), (Fault(1, "overload", "error 0x20"),))})
    stats, reports, goals = play(backend)
    assert stats.failure is not None and stats.failure.fault == "overload" and stats.failure.policy == "stop"
    assert "overload" in stats.failure.describe() and "'elbow'" in stats.failure.describe()
    assert stats.duration < 2.0                               # stopped before the end of the animation
    v = np.diff(goals[1:], axis=0) * 100
    assert np.all(np.abs(np.diff(v, axis=0)) * 100 <= LIMITS.acceleration * (1 + 1e-9) + 1e-9)
    assert np.allclose(v[-1], 0.0)                            # at rest at the end


def test_hold_brakes_every_joint_where_it_is():
    backend = FakeBackend(health={100: ((), (Fault(0, "overheating"),))})
    stats, _, goals = play(backend, faults={"overheating": "hold"})
    assert stats.failure is not None and stats.failure.policy == "hold"
    v = np.diff(goals[1:], axis=0) * 100
    at = 100                                                 # the write after the faulty read
    speed_then = np.abs(v[at - 2])
    stopped = int(np.argmax(np.all(np.abs(v[at:]) < 1e-12, axis=1)))
    assert speed_then.max() > 0.1                            # it was moving
    # braking at the acceleration limit: the stop takes about v / a seconds (a few ticks more to land exactly
    # on the braking point), sooner than the stop policy's ramp of the playback speed
    assert stopped / 100 <= (speed_then / LIMITS.acceleration).max() + 0.1
    _, _, ramped = play(FakeBackend(health={100: ((), (Fault(0, "overheating"),))}))
    assert len(goals) < len(ramped)
    assert np.all(np.abs(np.diff(v, axis=0)) * 100 <= LIMITS.acceleration * (1 + 1e-9) + 1e-9)


def test_abort_sends_nothing_more():
    backend = FakeBackend(health={30: ((), (Fault(2, "electrical_shock"),))})
    stats, reports, goals = play(backend)
    assert stats.failure is not None and stats.failure.policy == "abort" and stats.aborted
    # reads 0 and 1 come before the first tick, so read 30 is tick 29's: the latched pose and ticks 1..28
    assert len(goals) == 1 + 28
    assert reports[0].fault == "electrical_shock"


@pytest.mark.parametrize("policy", ["warn", "stop", "hold", "abort"])
def test_the_config_chooses_the_policy(policy):
    backend = FakeBackend(health={20: ((), (Fault(0, "input_voltage"),))})
    stats, reports, _ = play(backend, faults={"input_voltage": policy}, duration=0.5)
    assert reports[0].policy == policy
    assert (stats.failure is None) == (policy == "warn")
