"""A robot's MJCF model as a dynamics oracle: what ``check`` needs, without connecting to anything.

A simulated robot is its own twin; a hardware config names one with ``sim.model`` (the bundled arm is the
twin of the real arm), so torque can be checked offline before a real servo moves.
"""

from __future__ import annotations

import os
from typing import Mapping, Sequence

import mujoco
import numpy as np

from servotween.controller.engine.backend import JointSpec
from servotween.controller.terms import Units

from .drives import effort_limits, friction_loss, inverse_dynamics, joint_spec, reset_pose, resolve_drives
from .memo import EffortMemo
from .mjcf import load_model


class Twin:
    """The dynamics of a robot's MJCF model, for the joints a config drives.

    Args:
        model: ``builtin``, ``builtin:arm``, ``builtin:head`` or an MJCF path (see :mod:`.mjcf`).
        joints: (config joint name, MJCF joint name) pairs in command order.
        initial: the start pose of joints (by name, in ``units``); undriven joints rest there.
        relative_to: directory a relative model path is taken from.

    Raises:
        UserError: the model is missing or invalid. SetupError: a joint cannot be driven (see
        :func:`~servotween.sim.drives.resolve_drives`) or ``initial`` is wrong.
    """

    def __init__(self, model: str | os.PathLike, joints: Sequence[tuple[str, str]],
                 initial: Mapping[str, float] | None = None, units: Units = "rad",
                 relative_to: str | os.PathLike | None = None):
        self.model, self.model_path = load_model(model, relative_to)
        self._drives = resolve_drives(self.model, joints, self.model_path)
        data = mujoco.MjData(self.model)
        reset_pose(self.model, data, self._drives, initial or {}, units, self.model_path)
        self._rest = data.qpos.copy()
        self._joints = tuple(joint_spec(self.model, d) for d in self._drives)
        self._start = np.array([data.qpos[d.qpos] for d in self._drives])
        self._data = data                                   # scratch state for holding_effort
        self._qpos = np.array([d.qpos for d in self._drives], dtype=np.intp)
        self._dof = np.array([d.dof for d in self._drives], dtype=np.intp)
        self._bias = np.empty(self.model.nv)
        self._holding = np.empty(len(self._drives))
        # The joints' share of the bias force as a view where their addresses are contiguous (they usually are).
        self._bias_at = self._bias[_run_of(self._dof)] if isinstance(_run_of(self._dof), slice) else None
        self._qpos_view = data.qpos                         # a live view, fetched once
        self._memo: EffortMemo | None = None

    @property
    def joints(self) -> Sequence[JointSpec]:
        """The driven joints in command order; limits are the MJCF joint ranges (±inf when unlimited)."""
        return self._joints

    @property
    def start(self) -> np.ndarray:
        """The driven joints' start pose, shape (n,), SI."""
        return self._start.copy()

    def required_effort(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """Torque (N·m) or force (N) per joint to follow a trajectory; arrays of shape (k, n), SI.

        What the robot's actuators must provide to move its own chain: inertia, gravity, Coriolis and the
        joints' passive forces, undriven joints held at their start pose. The scene's contacts (a table, an
        object, a second arm, the robot's own links), its equality constraints and joint ranges are left out:
        see :func:`~servotween.sim.drives.inverse_dynamics` for what and why.
        """
        if self._memo is not None:
            return self._memo(position, velocity, acceleration)
        return self._inverse(position, velocity, acceleration)

    def remember(self) -> EffortMemo:
        """From now on, keep the efforts :meth:`required_effort` computes and compute only states not seen
        before (an editor re-checking an animation after each edit: most samples are unchanged). Returns the
        memo (its ``computed`` counts the rows computed)."""
        if self._memo is None:
            self._memo = EffortMemo(self._inverse, len(self._drives))
        return self._memo

    def _inverse(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        return inverse_dynamics(self.model, self._rest, self._drives, position, velocity, acceleration)

    def holding_effort(self, position: np.ndarray) -> np.ndarray:
        """Torque (N·m) or force (N) per joint that holds ``position`` (shape (n,), SI) at rest against gravity,
        undriven joints at their start pose.

        Cheap enough for every control tick (no allocation); the result is a view of an internal buffer,
        overwritten by the next call.
        """
        m, d = self.model, self._data
        self._qpos_view[self._qpos] = position
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_rne(m, d, 0, self._bias)              # qvel is 0: the bias force is gravity alone
        if self._bias_at is not None:
            return self._bias_at
        return np.take(self._bias, self._dof, out=self._holding)

    def servo_dynamics(self, actuators: Sequence[tuple[float, float]] | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each driven joint's position servo, linearised at the start pose: (stiffness, damping, inertia).

        Args:
            actuators: per driven joint, its actuator's (kp, kv) in actuator units (before the gear), as a
                simulated robot whose gains were set reports them; None: the MJCF's own.

        Returns:
            three arrays of shape (n,): stiffness kp (N·m/rad or N/m: the actuator's gain times gear²),
            damping (N·m·s/rad or N·s/m: the actuator's velocity gain kv times gear² plus the joint's own
            damping), and inertia (kg·m² or kg: the mass matrix's diagonal at the start pose, armature
            included). The goal a joint needs to follow ``q`` is then about
            ``q + damping/kp·q̇ + inertia/kp·q̈ + gravity/kp``.
        """
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[:] = self._rest
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        stiffness = np.empty(len(self._drives))
        damping = np.empty(len(self._drives))
        for i, drive in enumerate(self._drives):
            g2 = drive.gear * drive.gear
            kp, kv = ((m.actuator_gainprm[drive.actuator, 0], -m.actuator_biasprm[drive.actuator, 2])
                      if actuators is None else actuators[i])
            stiffness[i] = kp * g2
            damping[i] = kv * g2 + m.dof_damping[drive.dof]
        return stiffness, damping, full[self._dof, self._dof].copy()

    def effort_limits(self) -> np.ndarray:
        """Largest torque/force each joint's actuator exerts, shape (n,); inf where not force-limited."""
        return effort_limits(self.model, self._drives)

    def friction(self) -> np.ndarray:
        """The most Coulomb friction (friction loss) adds to each joint's :meth:`required_effort`, either way,
        shape (n,), N·m or N; inf where it is not known (see :func:`~.drives.friction_loss`)."""
        return friction_loss(self.model, self._drives)


def _run_of(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as a slice when it is an increasing run of consecutive integers, else unchanged."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index
