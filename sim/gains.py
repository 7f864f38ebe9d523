"""A Dynamixel position controller's P, I and D gains on a MuJoCo position actuator.

The MJCF actuator of a joint stands for its servo at reference Position P/I/D Gain values (P₀, I₀, D₀) (a
model's factory values), with stiffness kp₀ and damping kv₀ (actuator units, before the gear). The X-series
e-Manual's position controller works on the error in pulses with K_P = P/128, K_I = I/65536 and K_D = D/16,
its I and D terms per millisecond of its loop. Stiffness is linear in P, so kp = kp₀·P/P₀; the D term
K_D·(error change per ms) against K_P·error is a damping of kp₀·(128/P₀)·(D/16)·1 ms, added to kv₀ for D − D₀;
the I term K_I·(error summed per ms) is an integral gain ki = kp₀·(128/P₀)·(I/65536)/1 ms = kp₀·1.953·I/P₀ per
second, for I − I₀. At the reference gains the joint moves exactly as the MJCF says.

A position actuator has no integral of its own: :class:`Integral` sums the error (target − position) over
simulated time and adds it to the actuator's target (as ki/kp of it), bounded so that its torque stays within
the actuator's force range (no wind-up past what the servo could push). Both the simulated robot
(:class:`~servotween.sim.backend.MujocoBackend`) and the Dynamixel emulator's physics use this module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MS = 1e-3
"""The firmware's I and D terms count per millisecond (s)."""


@dataclass(frozen=True)
class ServoGains:
    """A servo's Position P, I and D Gain (raw control-table values) and the reference gains (P₀, I₀, D₀) its
    MJCF actuator stands for."""

    p: float
    i: float
    d: float
    reference: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def actuator(self, kp0: float, kv0: float) -> tuple[float, float, float]:
        """(kp, kv, ki) of an actuator whose stiffness and damping at the reference gains are ``kp0``, ``kv0``:
        kp = kp₀·P/P₀, kv = kv₀ + kp₀·8 (D − D₀)/P₀·1 ms, ki = kp₀·(128/65536)(I − I₀)/P₀ / 1 ms (each never
        below 0; no ki without stiffness); the actuator as it is when P₀ is not positive. Actuator units
        (before the gear): N/rad, N·s/rad, N/(rad·s) (N/m, N·s/m, N/(m·s) for a slide)."""
        p0, i0, d0 = self.reference
        if p0 <= 0:
            return kp0, kv0, 0.0
        kp = max(0.0, kp0 * self.p / p0)
        kv = max(0.0, kv0 + kp0 * 8.0 * (self.d - d0) / p0 * MS)
        ki = max(0.0, kp0 * (128.0 / 65536.0) * (self.i - i0) / p0 / MS) if kp > 0 else 0.0
        return kp, kv, ki


def actuator_params(gains: ServoGains, gain0: np.ndarray,
                    bias0: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """A position actuator's ``gainprm`` and ``biasprm`` rows (copies of ``gain0``, ``bias0``, its MJCF ones, at the
    reference gains) for ``gains`` (:meth:`ServoGains.actuator`), with its stiffness kp and integral gain ki
    (actuator units)."""
    kp, kv, ki = gains.actuator(float(gain0[0]), -float(bias0[2]))
    gain, bias = gain0.copy(), bias0.copy()
    gain[0], bias[1], bias[2] = kp, -kp, -kv
    return gain, bias, kp, ki


REFERENCE = ServoGains(1.0, 0.0, 0.0)
"""The reference gains themselves: the MJCF actuator as it is."""


class Integral:
    """The integral terms of n position servos, in joint units.

    Each servo's ∫(target − position) dt (rad·s or m·s) is summed each time its target is set
    (:meth:`target`): the error then, over the simulated time since its last sample. It is bounded so that
    ki·∫ stays within the servo's effort limit, and restarts from 0 at :meth:`reset` (torque on or off) and
    when the servo's integral gain changes (:meth:`set_gain`).

    Args:
        effort_limit: the largest torque (N·m) or force (N) each servo's actuator exerts at its joint, shape
            (n,); inf where it is not force-limited (then the integral is unbounded).
    """

    def __init__(self, effort_limit: np.ndarray):
        self.effort_limit = np.asarray(effort_limit, dtype=float).copy()
        n = self.effort_limit.shape[0]
        self.integral = np.zeros(n)
        """∫(target − position) dt of each servo (rad·s or m·s)."""
        self.ki = np.zeros(n)
        """Integral gain at the joint, N·m/(rad·s) or N/(m·s); 0: no integral term."""
        self.rate = np.zeros(n)
        """ki/kp (1/s): the share of the integral added to the target."""
        self.sampled = np.zeros(n)
        """Simulated time (s) of each servo's last sample."""
        self.bound = np.full(n, np.inf)
        """effort_limit/ki: the integral's bound (rad·s or m·s), where ki is not 0."""

    def set_gain(self, i: int, kp: float, ki: float, gear: float, now: float) -> None:
        """Servo ``i``'s actuator stiffness ``kp`` and integral gain ``ki`` (actuator units, as
        :meth:`ServoGains.actuator` gives them) through ``gear``, at simulated time ``now`` (s); a changed integral
        gain restarts the integral."""
        ki_joint = ki * float(gear) ** 2
        if ki_joint != self.ki[i]:
            self.reset(i, now)
        self.ki[i] = ki_joint
        self.bound[i] = self.effort_limit[i] / ki_joint if ki_joint else np.inf
        self.rate[i] = ki / kp if kp > 0 else 0.0

    def reset(self, i: int, now: float) -> None:
        """Servo ``i``'s integral back to 0, sampled from ``now`` (s)."""
        self.integral[i] = 0.0
        self.sampled[i] = now

    def target(self, i: int, goal: float, position: float, now: float) -> float:
        """The actuator target (joint units) for servo ``i`` whose goal is ``goal`` and position ``position``
        at simulated time ``now`` (s): the goal plus ki/kp of the integral, once the error since the last
        sample is added to it. The goal itself where the servo has no integral gain."""
        if not self.ki[i]:
            return goal
        bound = self.bound[i]                              # the integral's torque within the force range
        total = self.integral[i] + (goal - position) * (now - self.sampled[i])
        self.integral[i] = min(bound, max(-bound, total))
        self.sampled[i] = now
        return goal + self.rate[i] * self.integral[i]

    def targets(self, idx: np.ndarray, goals: np.ndarray, positions: np.ndarray, now: float) -> np.ndarray:
        """:meth:`target` of the servos at indices ``idx`` (int, shape (m,)), each with an integral gain, at once:
        their goals and positions (shape (m,)) in, their actuator targets (shape (m,)) out."""
        bound = self.bound[idx]
        total = self.integral[idx] + (goals - positions) * (now - self.sampled[idx])
        integral = np.minimum(bound, np.maximum(-bound, total))
        self.integral[idx] = integral
        self.sampled[idx] = now
        return goals + self.rate[idx] * integral
