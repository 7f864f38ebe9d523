"""The MJCF twin's inverse dynamics, checked against MuJoCo's own forward dynamics.

``check`` and ``preview`` take the torque a motion needs from :meth:`Twin.required_effort`. Applied as a
generalised force in MuJoCo's forward dynamics, that torque must give back the acceleration asked for; and
a pose beyond a joint's range (a loop join that swings past it) must not count the range's spring as torque
the servo needs.
"""

from __future__ import annotations

from pathlib import Path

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


# ------------------------------------------------------------------------------ a robot in a scene

SCENE = Path(__file__).parent / "data" / "two_arm_scene.xml"
LEFT = list(zip([j for j, _ in JOINTS], ["left/waist", "left/shoulder", "left/elbow", "left/wrist_angle",
                                         "left/wrist_rotate", "left/gripper"]))
RIGHT = [(name, mj.replace("left/", "right/")) for name, mj in LEFT]
RESTING = np.radians([0.0, 60.0, 60.0, 18.64, 0.0, 0.0])     # the fingers rest on the table (1 mm into it)


def robot_contacts(twin: Twin, q: np.ndarray) -> list[tuple[str, str]]:
    """The contacts MuJoCo finds with the robot (the left arm) at pose ``q``, the rest of the scene at home."""
    m = twin.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qpos[[m.joint(mj).qposadr[0] for _, mj in LEFT]] = q
    mujoco.mj_forward(m, d)
    pairs = [(m.geom(c.geom[0]).name, m.geom(c.geom[1]).name) for c in d.contact[:d.ncon]]
    return [p for p in pairs if any(g.startswith("left/") for g in p)]


def test_in_a_scene_the_robot_needs_the_torque_it_needs_alone():
    # The left arm of the two-arm scene is the bundled arm's chain: with the scene's contacts (the cube
    # against its turntable, its fingers on the table, the other arm's jaws on the table) and the other
    # arm's mimic constraint left out, it needs exactly what the bare arm needs.
    scene, bare = Twin(SCENE, LEFT), Twin("builtin:arm", JOINTS)
    assert robot_contacts(scene, np.zeros(6)) == [("left/turntable", "cube")] * 2
    assert {"left/finger", "left/jaw"} <= {g for pair in robot_contacts(scene, RESTING) for g in pair}
    rng = np.random.default_rng(11)
    q = np.vstack([np.zeros(6), RESTING, rng.uniform(-1.0, 1.0, size=(6, 6))])
    qd = rng.uniform(-2.0, 2.0, size=q.shape)
    qd[:2, 0] = 1.5                                       # the waist turns: the turntable and fingers slide
    qdd = rng.uniform(-10.0, 10.0, size=q.shape)
    np.testing.assert_allclose(scene.required_effort(q, qd, qdd), bare.required_effort(q, qd, qdd),
                               rtol=1e-9, atol=1e-12)
    flags = mujoco.mjtDisableBit
    assert not scene.model.opt.disableflags & (flags.mjDSBL_CONTACT | flags.mjDSBL_EQUALITY)   # left as it was


def test_an_equality_coupling_a_held_joint_is_not_counted():
    # The right arm's second jaw mirrors its gripper through an equality constraint; the twin holds that
    # undriven jaw at its start pose, so the constraint would fight every gripper move. Left out, the
    # gripper needs what the left arm's identical jaw needs.
    right, left = Twin(SCENE, RIGHT), Twin(SCENE, LEFT)
    q = np.array([[0.0, 0.3, -0.4, 0.2, 0.1, 0.5]])
    qd = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 2.0]])
    qdd = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 20.0]])
    np.testing.assert_allclose(right.required_effort(q, qd, qdd)[0, 5], left.required_effort(q, qd, qdd)[0, 5],
                               rtol=1e-9)
