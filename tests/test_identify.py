"""Identification (controller/engine/identify.py) recovers known responses of fake servos whose motion scipy
computes exactly, and the lead it yields puts those servos on their targets."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from servotween.controller.document.motion import Motion
from servotween.controller.engine.backend import JointSpec, RobotState
from servotween.controller.engine.identify import excitation, identify
from servotween.controller.engine.lead import Lead
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import Player
from servotween.controller.engine.runner import LoopSettings, Pipeline, run
from servotween.controller.engine.safety import SafetyFilter
from servotween.interp import quintic_hermite

from _fakes import FakeClock

DEG = math.pi / 180
RATE = 100.0
LIMITS = JointLimits.build([-2.0, -2.0], [2.0, 2.0], [3.0, 3.0], [15.0, 15.0])


class LinearServos:
    """Joints whose state x follows ẋ = A·x + B·u (+ a constant), the goal u held between writes; advanced exactly
    over whatever time the lock-step clock moved (matrix exponential of the augmented system).

    Args:
        systems: per joint, (A, b, c): state matrix (m, m), input column (m,), constant column (m,); the
            position is x[0].
    """

    def __init__(self, systems):
        self._clock = FakeClock(start=0.0)
        self._systems = systems
        self._x = [np.zeros(len(b)) for _, b, _ in systems]
        self._u = np.zeros(len(systems))
        self._t = 0.0
        self._cache: dict[float, list[np.ndarray]] = {}

    @classmethod
    def first_order(cls, taus):
        return cls([(np.array([[-1 / tau]]), np.array([1 / tau]), np.zeros(1)) for tau in taus])

    @classmethod
    def second_order(cls, params):
        """params: per joint (kp, damping, inertia, load, load_slope): J·q̈ = kp·(u − q) − c·q̇ − (g0 + g1·q)."""
        systems = []
        for kp, c, j, g0, g1 in params:
            a = np.array([[0.0, 1.0], [-(kp + g1) / j, -c / j]])
            systems.append((a, np.array([0.0, kp / j]), np.array([0.0, -g0 / j])))
        return cls(systems)

    joints = property(lambda self: tuple(JointSpec(f"j{i}") for i in range(len(self._systems))))
    clock = property(lambda self: self._clock)

    def open(self):
        pass

    def close(self):
        pass

    def set_torque(self, enabled, joints=None):
        pass

    def _propagators(self, dt: float) -> list[np.ndarray]:
        key = round(dt, 12)
        if key not in self._cache:
            mats = []
            for a, b, c in self._systems:
                m = a.shape[0]
                big = np.zeros((m + 2, m + 2))
                big[:m, :m], big[:m, m], big[:m, m + 1] = a, b, c
                mats.append(expm(big * dt))
            self._cache[key] = mats
        return self._cache[key]

    def read_state(self) -> RobotState:
        now = self._clock.now()
        if now > self._t:
            for i, e in enumerate(self._propagators(now - self._t)):
                m = self._x[i].size
                self._x[i] = (e @ np.r_[self._x[i], self._u[i], 1.0])[:m]
            self._t = now
        return RobotState(now, np.array([x[0] for x in self._x]))

    def write_goals(self, positions):
        self._u = np.array(positions, dtype=float)


def test_the_move_stays_within_half_the_limits_and_the_amplitude_and_ends_where_it_starts():
    start = np.array([0.3, 1.9])                                  # the second joint near its upper limit
    t, pos, vel, acc = excitation(LIMITS, start, np.full(2, 10 * DEG))
    np.testing.assert_allclose(np.gradient(pos, t, axis=0)[2:-2], vel[2:-2], atol=2e-3)
    assert np.all(np.abs(vel) <= 0.5 * LIMITS.velocity + 0.2)      # the envelope's ramps add a little
    assert np.all(np.abs(acc) <= 0.5 * LIMITS.acceleration + 1.0)
    centre = pos[0]
    assert centre[0] == start[0] and centre[1] < start[1]          # moved inside the range
    assert np.all(np.abs(pos - centre) <= 10 * DEG + 1e-9) and np.all(pos <= LIMITS.upper)
    np.testing.assert_allclose(pos[-1], centre, atol=1e-12)
    np.testing.assert_allclose(vel[[0, -1]], 0, atol=1e-12)


def test_identification_recovers_the_lag_of_first_order_servos():
    taus = (0.03, 0.08)
    fits, stats = identify(LinearServos.first_order(taus), LIMITS, RATE, np.full(2, 10 * DEG))
    for tau, fit in zip(taus, fits):
        assert fit.response.time == pytest.approx(tau, rel=0.02)
        assert fit.response.acceleration < 1e-4
        assert fit.response.compliance == 0 and not fit.gravity
        assert fit.residual_rms < 0.01 * fit.lag_rms
    assert stats.ticks > 6 * RATE


def test_identification_recovers_inertia_and_compliance_of_second_order_servos():
    # The bundled arm's XM430 model (kp 21, kv + damping 1.2, armature 0.045 + link) and a stiffer servo, each
    # carrying a load that varies with the pose as gravity does (holding torque g0 + g1·q).
    params = [(21.0, 1.2, 0.06, 0.8, 1.5), (40.0, 3.0, 0.05, 0.0, 0.0)]
    servos = LinearServos.second_order(params)

    def holding(q):
        return np.array([g0 + g1 * x for (_, _, _, g0, g1), x in zip(params, q)])

    inertia = np.array([j for _, _, j, _, _ in params])
    fits, _ = identify(servos, LIMITS, RATE, np.full(2, 10 * DEG), holding=holding, inertia=inertia)
    for (kp, c, j, _, _), fit in zip(params, fits):
        assert fit.response.time == pytest.approx(c / kp, rel=0.03)
        assert fit.response.acceleration == pytest.approx(j / kp, rel=0.05)
    assert fits[0].gravity and fits[0].response.compliance == pytest.approx(1 / 21.0, rel=0.03)
    assert not fits[1].gravity and fits[1].response.compliance == 0      # a load that never changes: bias


def test_a_compliance_that_disagrees_with_the_inertia_is_not_taken_for_sag():
    # The model's gravity is three times what loads the servo: the fitted compliance is a third of 1/kp, which
    # acceleration / inertia (the same 1/kp) contradicts; without the inertia the fit would keep it.
    params = [(21.0, 1.2, 0.06, 0.8, 1.5)]
    lim = JointLimits.build([-2.0], [2.0], [3.0], [15.0])

    def wrong(q):
        return np.array([3 * (0.8 + 1.5 * q[0])])

    kept, _ = identify(LinearServos.second_order(params), lim, RATE, np.full(1, 10 * DEG), holding=wrong)
    assert kept[0].gravity and kept[0].response.compliance == pytest.approx(1 / 63.0, rel=0.05)
    checked, _ = identify(LinearServos.second_order(params), lim, RATE, np.full(1, 10 * DEG), holding=wrong,
                          inertia=np.array([0.06]))
    assert not checked[0].gravity and checked[0].response.compliance == 0
    assert checked[0].response.time == pytest.approx(1.2 / 21, rel=0.03)


def test_the_identified_lead_puts_the_servos_on_their_targets():
    def play(lead):
        y = np.array([[0.0, 0.0], [0.8, -0.6], [0.0, 0.0]])
        t = [0.0, 1.5, 3.0]
        curve = quintic_hermite(t, y, np.zeros_like(y), np.zeros_like(y))
        motion = Motion(["j0", "j1"], "rad", curve, [0, 1], key_times=t).bind(["j0", "j1"], [1, 1], np.zeros(2))
        backend = LinearServos.first_order((0.03, 0.08))
        return run(backend, Pipeline(Player(motion, LIMITS), SafetyFilter(LIMITS, np.zeros(2), min_dt=1 / RATE), lead),
                   LoopSettings(RATE, units="rad"))

    fits, _ = identify(LinearServos.first_order((0.03, 0.08)), LIMITS, RATE, np.full(2, 10 * DEG))
    plain = play(None)
    led = play(Lead([f.response for f in fits], 1 / RATE, LIMITS))
    assert np.all(plain.max_error > 0.02)
    assert np.all(led.max_error < 0.1 * plain.max_error), (plain.max_error, led.max_error)
    assert np.all(led.rms_error < 0.1 * plain.rms_error)
