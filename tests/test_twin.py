"""The MJCF twin's inverse dynamics, checked against MuJoCo's own forward dynamics.

``check`` and ``preview`` take the torque a motion needs from :meth:`Twin.required_effort`. Applied as a
generalised force in MuJoCo's forward dynamics, that torque must give back the acceleration asked for; and
a pose beyond a joint's range (a loop join that swings past it) must not count the range's spring as torque
the servo needs.
"""

from __future__ import annotations

import mujoco
import numpy as np

from servotween.sim.twin import Twin

JOINTS = [(j, j) for j in ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")]


def test_required_effort_gives_back_the_acceleration_in_forward_dynamics():
    twin = Twin("builtin:arm", JOINTS)
    rng = np.random.default_rng(7)
    lo = np.array([s.lower for s in twin.joints])
    hi = np.array([s.upper for s in twin.joints])
    q = rng.uniform(lo * 0.8, hi * 0.8, size=(5, 6))
    qd = rng.uniform(-2.0, 2.0, size=(5, 6))
    qdd = rng.uniform(-10.0, 10.0, size=(5, 6))
    effort = twin.required_effort(q, qd, qdd)

    m = twin.model
    d = mujoco.MjData(m)
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j, _ in JOINTS]
    qpos = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j, _ in JOINTS]
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION     # the effort alone moves the joints
    for k in range(q.shape[0]):
        mujoco.mj_resetData(m, d)
        d.qpos[qpos] = q[k]
        d.qvel[dofs] = qd[k]
        d.qfrc_applied[dofs] = effort[k]
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qacc[dofs], qdd[k], rtol=1e-6, atol=1e-6)


def test_beyond_a_joint_range_the_range_is_not_counted_as_torque():
    twin = Twin("builtin:arm", JOINTS)
    base_range = twin.joints[0].upper
    inside = np.array([[base_range - 0.3, 0.2, -0.4, 0.1, 0.0, 0.0]])
    beyond = inside.copy()
    beyond[0, 0] = base_range + 0.2                     # the base turns about the vertical: same dynamics
    qd = np.array([[1.0, 0.5, 0.0, 0.0, 0.0, 0.0]])
    qdd = np.array([[-4.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(twin.required_effort(beyond, qd, qdd), twin.required_effort(inside, qd, qdd),
                               atol=1e-9)
    assert not twin.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_LIMIT    # the model is left as it was
