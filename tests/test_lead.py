"""Lag compensation (controller/engine/lead.py): the kernels' moments, limits on what is sent, and tracking of
servos whose responses are computed by scipy, not by us."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from servotween.controller.engine.lead import Lead, Response, kernel
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.safety import SafetyFilter

PERIOD = 0.01


def moments(weights: dict[int, float]) -> tuple[float, float, float]:
    taps = np.array(list(weights))
    w = np.array(list(weights.values()))
    mean = float(w @ taps)
    return float(w.sum()), mean, float(w @ (taps - mean) ** 2)


@pytest.mark.parametrize("time, acceleration, period", [
    (0.0571, 0.00216, 0.01), (0.0571, 0.00402, 0.01), (0.0571, 0.00402, 0.002), (0.02, 0.001, 0.005),
    (0.0, 0.0, 0.01), (0.3, 0.08, 0.01),
])
def test_kernel_moments_are_the_response_at_the_middle_of_the_tick(time, acceleration, period):
    weights = kernel(Response(time, acceleration), period)
    total, mean, var = moments(weights)
    assert all(w >= 0 for w in weights.values())
    assert total == pytest.approx(1.0, abs=1e-12)
    assert mean == pytest.approx(time / period + 0.5, abs=1e-9)
    wanted = (2 * acceleration - time ** 2) / period ** 2
    frac = mean - math.floor(mean)
    assert var == pytest.approx(max(wanted, frac * (1 - frac)), rel=1e-6, abs=1e-9)


def test_a_first_order_servo_gets_a_plain_time_shift():
    # 2·acceleration < time²: no non-negative kernel has that variance; the narrowest one is a shift by
    # time + period/2, linearly interpolated between the two ticks around it.
    weights = kernel(Response(0.043, 0.0), 0.01)
    assert weights == pytest.approx({4: 0.2, 5: 0.8})


def test_response_values_are_checked():
    for bad in ({"time": -0.01}, {"time": 1.5}, {"acceleration": 0.2}, {"compliance": math.inf},
                {"time": math.nan}):
        with pytest.raises(ValueError):
            Response(**bad)


def limits(n: int = 2) -> JointLimits:
    return JointLimits.build([-1.0] * n, [1.0] * n, [2.0] * n, [10.0] * n)


def feasible_targets(n_ticks: int, seed: int, lim: JointLimits) -> np.ndarray:
    """Random desired positions through the safety filter: a target sequence within every limit."""
    rng = np.random.default_rng(seed)
    desired = np.cumsum(rng.normal(0, 0.05, (n_ticks, lim.n_joints)), axis=0)
    desired[::37] += rng.normal(0, 0.5, lim.n_joints)           # jumps
    safety = SafetyFilter(lim, np.zeros(lim.n_joints), min_dt=PERIOD)
    return np.array([safety.apply(d, PERIOD).copy() for d in desired] + [safety.apply(desired[-1], PERIOD).copy()
                                                                         for _ in range(300)])


def assert_within(cmd: np.ndarray, lim: JointLimits, start: np.ndarray) -> None:
    """Positions, and finite-difference velocities and accelerations at the control rate (from rest)."""
    seq = np.vstack([start, start, cmd])
    v = np.diff(seq, axis=0) / PERIOD
    a = np.diff(v, axis=0) / PERIOD
    assert np.all(seq >= lim.lower - 1e-12) and np.all(seq <= lim.upper + 1e-12)
    assert np.all(np.abs(v) <= lim.velocity * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(a) <= lim.acceleration * (1 + 1e-9) + 1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), time=st.floats(0, 0.2), acceleration=st.floats(0, 0.02),
       gravity=st.floats(0, 0.5))
def test_what_is_sent_respects_every_limit(seed, time, acceleration, gravity):
    lim = limits()
    targets = feasible_targets(400, seed, lim)
    # A gravity term that pushes the commands towards and past the upper limits.
    lead = Lead([Response(time, acceleration, gravity), None], PERIOD, lim,
                holding=lambda q: 1.0 + np.sin(5 * q))
    lead.reset(np.zeros(2))
    cmd = np.array([lead.step(t, PERIOD).copy() for t in targets])
    assert_within(cmd, lim, np.zeros(2))
    np.testing.assert_array_equal(cmd[:, 1], np.r_[np.zeros(lead.horizon), targets[:-lead.horizon or None, 1]])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), time=st.floats(0, 0.2), acceleration=st.floats(0, 0.02))
def test_without_gravity_a_feasible_target_passes_the_final_filter_untouched(seed, time, acceleration):
    # The kernel is a convex combination of shifted copies of a feasible sequence: feasible by construction.
    lim = limits(1)
    targets = feasible_targets(400, seed, lim)
    lead = Lead([Response(time, acceleration)], PERIOD, lim)
    lead.reset(np.zeros(1))
    for t in targets:
        lead.step(t, PERIOD)
    assert lead.clamp.events == []


def test_the_target_is_the_filtered_position_horizon_ticks_later_and_the_run_ends_at_rest():
    lim = limits(1)
    lead = Lead([Response(0.06, 0.003)], PERIOD, lim)
    lead.reset(np.array([0.2]))
    seen = []
    for k in range(200):
        lead.step(np.array([0.2 + 0.001 * min(k, 100)]), PERIOD)
        seen.append(lead.target[0])
    np.testing.assert_allclose(seen[:lead.horizon], 0.2)
    np.testing.assert_allclose(seen[lead.horizon:], 0.2 + 0.001 * np.minimum(np.arange(200 - lead.horizon), 100))
    assert lead.settled


# -- a servo computed by scipy: J·q̈ + c·q̇ = kp·(u − q) - g(q), u held over each tick ---------------------------

class ZohServo:
    """A linear second-order servo, advanced exactly over each tick with the goal held (scipy's expm)."""

    def __init__(self, kp: float, c: float, inertia: float, gravity: float = 0.0):
        self.kp, self.c, self.j, self.g = kp, c, inertia, gravity
        # state [q, v, u, 1]: u and the constant load are held over the tick
        a = np.zeros((4, 4))
        a[0, 1] = 1.0
        a[1] = [-kp / inertia, -c / inertia, kp / inertia, -gravity / inertia]
        self.step_matrix = expm(a * PERIOD)
        self.x = np.array([0.0, 0.0, 0.0, 1.0])

    def run(self, goals: np.ndarray) -> np.ndarray:
        """Positions at the start of each tick, the goal of the tick then held until the next."""
        out = np.empty(goals.size)
        for k, u in enumerate(goals):
            out[k] = self.x[0]
            self.x[2] = u
            self.x = self.step_matrix @ self.x
        return out


def smooth_motion(n: int = 600) -> np.ndarray:
    """0.5 rad at 0.7 Hz under a minimum-jerk envelope (rising over the first second, falling over the last)."""
    t = np.arange(n) * PERIOD
    u = np.clip(np.minimum(t, t[-1] - t), 0, 1)
    return 0.5 * u ** 3 * (10 - 15 * u + 6 * u * u) * np.sin(2 * np.pi * 0.7 * t)


@pytest.mark.parametrize("kp, c, inertia", [(21.0, 1.2, 0.045), (21.0, 1.2, 0.085), (40.0, 3.0, 0.05)])
def test_the_lead_takes_a_servo_computed_by_scipy_onto_its_target(kp, c, inertia):
    lim = JointLimits.build([-2.0], [2.0], [5.0], [50.0])
    target = smooth_motion()
    plain = ZohServo(kp, c, inertia).run(target)
    lead = Lead([Response(c / kp, inertia / kp)], PERIOD, lim)
    lead.reset(np.zeros(1))
    cmd, seen = [], []
    for f in np.r_[target, np.zeros(lead.horizon)]:
        cmd.append(lead.step(np.array([f]), PERIOD)[0])
        seen.append(lead.target[0])
    led = ZohServo(kp, c, inertia).run(np.array(cmd))
    before = np.abs(plain - target).max()
    after = np.abs(led - np.array(seen)).max()
    assert before > 0.1                                   # about 0.06 s of a 2.2 rad/s motion
    assert after < 0.12 * before, (before, after)      # measured: 0.036, 0.10, 0.11 of it


def test_the_gravity_term_removes_the_static_sag():
    kp, load = 21.0, 1.4                                  # N·m/rad; N·m on the joint, as the outstretched arm
    lim = JointLimits.build([-2.0], [2.0], [5.0], [50.0])
    target = np.full(300, 0.0)
    sagging = ZohServo(kp, 1.2, 0.05, load).run(target)
    lead = Lead([Response(1.2 / kp, 0.05 / kp, 1.0 / kp)], PERIOD, lim, holding=lambda q: np.array([load]))
    lead.reset(np.zeros(1))
    cmd = np.array([lead.step(np.array([f]), PERIOD)[0] for f in target])
    held = ZohServo(kp, 1.2, 0.05, load).run(cmd)
    assert sagging[-1] == pytest.approx(-load / kp, rel=1e-3)          # 3.8° below the goal
    assert abs(held[-1]) < 1e-6


def test_overslept_deadlines_keep_the_targets_on_the_control_grid():
    from servotween.controller.engine.player import Player
    from servotween.controller.engine.runner import LoopSettings, Pipeline, run

    from _fakes import JOINTS, FakeBackend, FakeClock, fake_motion

    class Rows:
        def __init__(self):
            self.target, self.cmd = [], []

        def write(self, time, lateness, target, cmd, meas, faults=""):
            self.target.append(np.array(target))
            self.cmd.append(np.array(cmd))

        def close(self):
            pass

    lim = JointLimits.build([-3.0] * 3, [3.0] * 3, [3.0] * 3, [15.0] * 3)

    def play(oversleep):
        clock = FakeClock(start=0.0)
        clock.oversleep.update(oversleep)
        rows = Rows()
        lead = Lead([Response(0.06, 0.003), Response(0.03), None], PERIOD, lim)
        run(FakeBackend(clock=clock), Pipeline(Player(fake_motion(1.0), lim),
                                               SafetyFilter(lim, np.zeros(3), min_dt=PERIOD), lead),
            LoopSettings(100, units="rad"), telemetry=rows)
        ticks = np.rint(np.array(clock.deadlines[:len(rows.target)]) / PERIOD).astype(int)
        return ticks, np.array(rows.target), np.array(rows.cmd)

    ticks, target, cmd = play({})
    late_ticks, late_target, late_cmd = play({50: 0.0351})        # tick 51 runs 35 ms late; 3 deadlines skipped
    assert late_ticks.size == ticks.size - 3 and len(JOINTS) == 3
    at = np.searchsorted(ticks, late_ticks)
    np.testing.assert_allclose(late_target, target[at], rtol=0, atol=1e-12)   # the same animation, on the grid
    after = late_ticks > 80                                                   # and, once past it, the same commands
    np.testing.assert_allclose(late_cmd[after], cmd[at][after], rtol=0, atol=1e-9)
    # What is sent keeps the velocity limit over the uneven ticks (the final filter's job around the gap).
    spacing = np.diff(late_ticks)[:, None] * PERIOD
    assert np.all(np.abs(np.diff(late_cmd, axis=0)) / spacing <= lim.velocity * (1 + 1e-9))


@pytest.mark.parametrize("policy", ["stop", "hold"])
def test_stop_and_hold_with_a_lead_end_at_rest_within_the_limits(policy):
    from servotween.controller.engine.backend import Fault
    from servotween.controller.engine.player import Player
    from servotween.controller.engine.runner import LoopSettings, Pipeline, run

    from _fakes import FakeBackend, fake_motion

    lim = JointLimits.build([-2.0, -2.0, -1.0], [2.0, 2.0, 1.0], [1.0, 1.0, 0.5], [5.0, 5.0, 2.5])
    backend = FakeBackend(health={100: ((), (Fault(0, "overheating"),))})
    lead = Lead([Response(0.06, 0.003), Response(0.03), None], PERIOD, lim)
    stats = run(backend, Pipeline(Player(fake_motion(2.0), lim), SafetyFilter(lim, np.zeros(3), min_dt=PERIOD), lead),
                LoopSettings(100, faults={"overheating": policy}))
    assert stats.failure is not None and stats.failure.policy == policy
    goals = np.array(backend.goals)
    assert_within(goals[1:], lim, goals[0])
    assert stats.duration < 2.0 and lead.settled
    np.testing.assert_allclose(goals[-1], goals[-2], atol=1e-12)             # at rest
