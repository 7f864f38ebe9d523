"""The MuJoCo robot behind the emulated servos: one position actuator per servo, advanced on demand.

Servo gains (:meth:`Physics.set_gains`): the MJCF actuator of a joint is its servo at the model's factory
Position P/I/D Gain (P₀, I₀, D₀); P scales its stiffness, D adds damping and I an integral term, as
:mod:`servotween.sim.gains` maps them (the simulated robot maps them the same way). At the factory gains the
joint moves exactly as the MJCF says. The integral is sampled at each :meth:`Physics.set_goal` (every firmware
pass), bounded so that its torque stays within the actuator's force range.
"""

from __future__ import annotations

import os
from typing import Callable, Mapping, Sequence

import mujoco
import numpy as np

from servotween.sim.gains import REFERENCE, Integral, ServoGains, actuator_params
from servotween.sim.mjcf import load_model


FACTORY: ServoGains = REFERENCE
"""The gains of a servo at its factory Position P/I/D Gain (:meth:`Physics.set_gains`): the MJCF actuator."""


class Physics:
    """Drives named MJCF joints through their position actuators; physics time moves only in :meth:`advance_to`.

    Args:
        model: ``builtin``, ``builtin:NAME`` or an MJCF path (see ``sim.mjcf``).
        joints: MJCF joint names, one per emulated servo, in servo order.
        initial: start angles (rad) by joint name, over the model's ``home`` keyframe (else its reference pose).

    Raises:
        UserError: unknown model; ValueError: a joint missing, not a hinge/slide, or without a position actuator.
    """

    def __init__(self, model: str | os.PathLike, joints: Sequence[str],
                 initial: Mapping[str, float] | None = None):
        self.model, self.model_path = load_model(model)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.names = tuple(joints)
        self._joint = []
        self._act = []
        for name in self.names:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                known = ", ".join(m.joint(k).name for k in range(m.njnt))
                raise ValueError(f"the model {self.model_path} has no joint {name!r}; its joints are: {known}")
            if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                raise ValueError(f"MJCF joint {name!r} is neither a hinge nor a slide")
            acts = [a for a in range(m.nu) if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                    and m.actuator_trnid[a, 0] == j and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
                    and m.actuator_gainprm[a, 0] > 0]
            if len(acts) != 1:
                raise ValueError(f"MJCF joint {name!r} needs exactly one position actuator, has {len(acts)}")
            self._joint.append(j)
            self._act.append(acts[0])
        self._qpos = np.array([m.jnt_qposadr[j] for j in self._joint], dtype=int)
        self._dof = np.array([m.jnt_dofadr[j] for j in self._joint], dtype=int)
        self._acts = np.array(self._act, dtype=int)
        self._gear = np.array([m.actuator_gear[a, 0] for a in self._act])
        self._gains = {a: (m.actuator_gainprm[a].copy(), m.actuator_biasprm[a].copy()) for a in self._act}
        self._model_gains = dict(self._gains)      # the MJCF's own: the servos at their factory gains
        n = len(self.names)
        self.gains: list[ServoGains] = [FACTORY] * n
        """Each servo's gains as :meth:`set_gains` last took them."""
        for a in self._act:              # a servo's goal is not bounded by the joint's mechanical stops:
            m.actuator_ctrllimited[a] = 0    # a goal past a stop pushes against it, as on hardware
        self.torque = np.ones(len(self.names), dtype=bool)
        self.effort_limit = np.array([abs(self._gear[i]) * np.max(np.abs(m.actuator_forcerange[a]))
                                      if m.actuator_forcelimited[a] else np.inf for i, a in enumerate(self._act)])
        self._integral = Integral(self.effort_limit)
        self.range = np.array([m.jnt_range[j] if m.jnt_limited[j] else (-np.inf, np.inf) for j in self._joint])
        self.push: Callable[["Physics"], None] | None = None
        """Outside forces (a scripted hand): called before each advance, to set ``data.qfrc_applied`` for the
        physics time ahead; None: none."""
        self._reset(initial or {})

    def _reset(self, initial: Mapping[str, float]) -> None:
        m, d = self.model, self.data
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key >= 0:
            mujoco.mj_resetDataKeyframe(m, d, key)
        else:
            mujoco.mj_resetData(m, d)
        for name, value in initial.items():
            i = self.names.index(name)
            d.qpos[self._qpos[i]] = value
        for a in range(m.nu):                       # every position actuator holds where its joint starts
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_biastype[a] == \
                    mujoco.mjtBias.mjBIAS_AFFINE:
                j = m.actuator_trnid[a, 0]
                d.ctrl[a] = m.actuator_gear[a, 0] * d.qpos[m.jnt_qposadr[j]]
        mujoco.mj_forward(m, d)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics step (s)."""
        return float(self.model.opt.timestep)

    def advance_to(self, t: float) -> int:
        """Step to the physics step nearest ``t`` (s); returns the number of steps taken (0 if not ahead)."""
        n = int(round((t - self.data.time) / self.model.opt.timestep))
        if n > 0:
            if self.push is not None:
                self.push(self)
            mujoco.mj_step(self.model, self.data, nstep=n)
        return max(n, 0)

    def position(self) -> np.ndarray:
        """Joint positions (rad or m), shape (n,)."""
        return self.data.qpos[self._qpos].copy()

    def velocity(self) -> np.ndarray:
        """Joint velocities, shape (n,)."""
        return self.data.qvel[self._dof].copy()

    def effort(self) -> np.ndarray:
        """Actuator torque/force at each joint (N·m or N), shape (n,)."""
        return self.data.qfrc_actuator[self._dof].copy()

    def set_goal(self, i: int, value: float) -> None:
        """Position actuator target of servo ``i`` (joint units); past the joint's range it pushes on the stop.
        With an integral gain, the error's integral since the last call is added (see the module docstring)."""
        integral = self._integral
        if integral.ki[i]:
            d = self.data
            value = integral.target(i, value, d.qpos[self._qpos[i]], d.time)
        self.data.ctrl[self._acts[i]] = self._gear[i] * value

    def set_torque(self, i: int, on: bool) -> None:
        """Power servo ``i`` (its actuator's gains) or let its joint go limp (gains and bias zeroed)."""
        a = int(self._acts[i])
        gain, bias = self._gains[a]
        self.model.actuator_gainprm[a] = gain if on else 0.0
        self.model.actuator_biasprm[a] = bias if on else 0.0
        self.torque[i] = bool(on)
        self._integral.reset(i, self.data.time)

    def set_gains(self, i: int, gains: ServoGains) -> None:
        """Servo ``i``'s position controller gains against its factory gains, mapped onto its actuator by
        :meth:`~servotween.sim.gains.ServoGains.actuator`. Takes effect at once (at the next torque on when off);
        a changed integral gain restarts the integral."""
        a = int(self._acts[i])
        gain0, bias0 = self._model_gains[a]
        gain, bias, kp, ki = actuator_params(gains, gain0, bias0)
        self._gains[a] = (gain, bias)
        if self.torque[i]:
            self.model.actuator_gainprm[a] = gain
            self.model.actuator_biasprm[a] = bias
        self._integral.set_gain(i, kp, ki, float(self._gear[i]), self.data.time)
        self.gains[i] = gains

    def stiffness(self, i: int) -> tuple[float, float, float]:
        """Servo ``i``'s (kp, kv, ki) when powered: N·m/rad, N·m·s/rad, N·m/(rad·s) at the joint (gear²
        included; N/m, N·s/m, N/(m·s) for a slide)."""
        a = int(self._acts[i])
        gain, bias = self._gains[a]
        g2 = float(self._gear[i]) ** 2
        return float(gain[0]) * g2, -float(bias[2]) * g2, float(self._integral.ki[i])
