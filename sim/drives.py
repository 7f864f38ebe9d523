"""Which MJCF joints a robot config drives, and through which position actuators.

Shared by the simulated robot (:class:`~servotween.sim.backend.MujocoBackend`) and the dynamics twin a
hardware config may name (:class:`~servotween.sim.twin.Twin`). Problems raise
:class:`~servotween.controller.errors.SetupError` naming the config's joint; the command line adds the
config file and line.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import mujoco
import numpy as np

from servotween.controller.engine.backend import JointSpec
from servotween.controller.errors import SetupError
from servotween.controller.terms import DEG, JointKind, Units

KINDS: dict[int, JointKind] = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge",
                               int(mujoco.mjtJoint.mjJNT_SLIDE): "slide"}


@dataclass(frozen=True)
class Drive:
    """Where one driven joint lives in the model.

    Attributes:
        name: the config's joint name.
        joint: MJCF joint id.
        qpos, dof: its addresses in ``qpos`` and ``qvel``.
        actuator: its position actuator's id.
        gear: that actuator's gear (ctrl = gear × joint position).
    """

    name: str
    joint: int
    qpos: int
    dof: int
    actuator: int
    gear: float


def is_position_actuator(m: mujoco.MjModel, a: int) -> bool:
    """A position servo: fixed gain kp and affine bias −kp·q (−kv·q̇), as MJCF ``<position>`` compiles to."""
    return bool(m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
                and m.actuator_gainprm[a, 0] > 0
                and np.isclose(m.actuator_biasprm[a, 1], -m.actuator_gainprm[a, 0]))


def position_actuators(m: mujoco.MjModel, joint: int) -> list[int]:
    """Actuators with a joint transmission on ``joint``."""
    return [a for a in range(m.nu)
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_trnid[a, 0] == joint]


def position_driven(m: mujoco.MjModel) -> list[tuple[str, str]]:
    """(name, MJCF name) of every hinge/slide joint with exactly one position actuator, in model order."""
    names = []
    for j in range(m.njnt):
        acts = position_actuators(m, j)
        if int(m.jnt_type[j]) in KINDS and len(acts) == 1 and is_position_actuator(m, acts[0]):
            names.append((m.joint(j).name, m.joint(j).name))
    return names


def resolve_drives(m: mujoco.MjModel, pairs: Sequence[tuple[str, str]], model_path: object) -> list[Drive]:
    """The drive of each (config name, MJCF joint name) pair, in order.

    Raises:
        SetupError: a joint missing from the model, not a hinge or slide, without exactly one position
            actuator, or driven twice.
    """
    drives = [_drive(m, name, mj_name, model_path) for name, mj_name in pairs]
    seen: dict[int, str] = {}
    for (name, mj_name), d in zip(pairs, drives):
        if d.joint in seen:
            raise SetupError(f"joints {seen[d.joint]!r} and {name!r} both drive MJCF joint {mj_name!r}", joint=name)
        seen[d.joint] = name
    return drives


def joint_spec(m: mujoco.MjModel, d: Drive) -> JointSpec:
    """The engine's view of a drive: kind and the MJCF joint range (±inf when unlimited)."""
    lower, upper = m.jnt_range[d.joint] if m.jnt_limited[d.joint] else (-np.inf, np.inf)
    return JointSpec(name=d.name, kind=KINDS[int(m.jnt_type[d.joint])], lower=float(lower), upper=float(upper))


def reset_pose(m: mujoco.MjModel, data: mujoco.MjData, drives: Sequence[Drive], initial: Mapping[str, float],
               units: Units, model_path: object) -> None:
    """Start state: the ``home`` keyframe (else qpos0), every position actuator holding its joint, then the
    ``initial`` positions (by config or MJCF joint name, in ``units``; slide joints in metres); then mj_forward.

    Raises:
        SetupError (section ``sim.initial``): an unknown joint, or a value outside the joint's range.
    """
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(m, data, key)
    else:
        mujoco.mj_resetData(m, data)
    for a in range(m.nu):
        j = m.actuator_trnid[a, 0]
        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and int(m.jnt_type[j]) in KINDS \
                and is_position_actuator(m, a):
            data.ctrl[a] = m.actuator_gear[a, 0] * data.qpos[m.jnt_qposadr[j]]
    by_name = {d.name: d for d in drives}
    for name, value in initial.items():
        drive = by_name.get(name) or _undriven(m, name, by_name, model_path)
        slide = m.jnt_type[drive.joint] == mujoco.mjtJoint.mjJNT_SLIDE
        unit = "m" if slide else units
        si = DEG if unit == "deg" else 1.0
        lower, upper = m.jnt_range[drive.joint] if m.jnt_limited[drive.joint] else (-np.inf, np.inf)
        q = value * si
        if not lower <= q <= upper:
            raise SetupError(f"initial pose of joint {name!r} at {value:.6g} {unit} is outside the model's range "
                             f"[{lower / si:.6g}, {upper / si:.6g}] {unit}", section="sim.initial")
        data.qpos[drive.qpos] = q
        data.ctrl[drive.actuator] = drive.gear * q
    mujoco.mj_forward(m, data)


def _joint_names(m: mujoco.MjModel) -> list[str]:
    return [m.joint(j).name for j in range(m.njnt)]


def _drive(m: mujoco.MjModel, name: str, mj_name: str, model_path: object) -> Drive:
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, mj_name)
    if j < 0:
        listed = ", ".join(n for n in _joint_names(m) if n) or "(none)"
        raise SetupError(f"joint {name!r}: the model {model_path} has no joint {mj_name!r}; its joints are: {listed}",
                         joint=name)
    if int(m.jnt_type[j]) not in KINDS:
        kind = mujoco.mjtJoint(m.jnt_type[j]).name.removeprefix("mjJNT_").lower()
        raise SetupError(f"joint {name!r}: MJCF joint {mj_name!r} is a {kind} joint; "
                         "only hinge and slide joints can be driven", joint=name)
    acts = position_actuators(m, j)
    if not acts:
        raise SetupError(f"joint {name!r}: MJCF joint {mj_name!r} in {model_path} has no actuator; "
                         "add <position joint=\"" + mj_name + "\" .../> to its <actuator> section", joint=name)
    positional = [a for a in acts if is_position_actuator(m, a)]
    if len(positional) != 1:
        what = "no position actuator" if not positional else "more than one position actuator"
        raise SetupError(f"joint {name!r}: MJCF joint {mj_name!r} in {model_path} has {what} "
                         "(a <position> actuator with joint transmission is needed)", joint=name)
    a = positional[0]
    return Drive(name=name, joint=j, qpos=int(m.jnt_qposadr[j]), dof=int(m.jnt_dofadr[j]), actuator=a,
                 gear=float(m.actuator_gear[a, 0]))


def _undriven(m: mujoco.MjModel, name: str, driven: Mapping[str, Drive], model_path: object) -> Drive:
    """An ``initial`` entry naming an MJCF joint that is not driven (it is held at that value)."""
    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name) < 0:
        known = ", ".join(sorted(set(driven) | {n for n in _joint_names(m) if n}))
        raise SetupError(f"initial pose names unknown joint {name!r}; known joints: {known}", section="sim.initial")
    return _drive(m, name, name, model_path)


def effort_limits(m: mujoco.MjModel, drives: Sequence[Drive]) -> np.ndarray:
    """Largest torque/force each drive's actuator exerts at the joint, shape (n,); inf where not force-limited."""
    lim = np.full(len(drives), np.inf)
    for i, d in enumerate(drives):
        if m.actuator_forcelimited[d.actuator]:
            lim[i] = abs(d.gear) * np.max(np.abs(m.actuator_forcerange[d.actuator]))
    return lim


def friction_loss(m: mujoco.MjModel, drives: Sequence[Drive]) -> np.ndarray:
    """The most Coulomb friction adds to each drive's effort in :func:`inverse_dynamics`, either way, shape (n,):
    its joint's ``frictionloss`` (a box constraint on the joint's own force); inf for every drive when a tendon
    has friction loss (its share at a joint depends on the pose)."""
    if m.ntendon and np.any(m.tendon_frictionloss > 0):
        return np.full(len(drives), np.inf)
    return np.array([float(m.dof_frictionloss[d.dof]) for d in drives])


LEFT_OUT = (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_EQUALITY
            | mujoco.mjtDisableBit.mjDSBL_LIMIT)
"""The constraints :func:`inverse_dynamics` disables (``MjModel.opt.disableflags``) for its pass: contacts,
equality constraints, joint and tendon ranges. The model's flags are restored afterwards."""


def inverse_dynamics(m: mujoco.MjModel, rest: np.ndarray, drives: Sequence[Drive], position: np.ndarray,
                     velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
    """Torque (N·m) or force (N) each drive needs to move the robot's own chain along a trajectory, shape (k, n).

    Counted: the inertia of everything the joints carry (armature included), gravity, Coriolis and
    centrifugal forces, and the joints' own passive forces (damping, springs, friction loss). Undriven joints
    are held at rest at ``rest`` (a full ``qpos``): a body mounted on the robot's links is carried, other
    kinematic trees (a second arm, a free object) do not load the robot's joints.

    Left out (:data:`LEFT_OUT`), as MuJoCo constraints whose force a prescribed motion does not define:
    contacts (with a table, an object, another arm or the robot's own links: a pose that touches something
    turns MuJoCo's soft contacts into arbitrary forces, 10¹⁴ N·m for a turntable 0.1 mm into its mount; what
    pushing an object costs is not counted, and a gripper resting on the table counts as holding itself up),
    equality constraints (they would couple a joint held at rest to a driven one: a mimic jaw, a weld to a
    mocap body), and joint and tendon ranges (beyond a range the limit's spring would be counted; a pose
    beyond a range is a position problem, reported as such).

    Args:
        position, velocity, acceleration: shape (k, n), SI, one row per sample time.
    """
    d = mujoco.MjData(m)
    qpos = np.array([x.qpos for x in drives], dtype=int)
    dof = np.array([x.dof for x in drives], dtype=int)
    position = np.asarray(position, dtype=float)
    k = position.shape[0]
    q = np.tile(np.asarray(rest, dtype=float), (k, 1))     # whole states, row k for sample k: the loop
    q[:, qpos] = position                                     # below only copies rows into MuJoCo's arrays
    qd, qdd = np.zeros((k, m.nv)), np.zeros((k, m.nv))
    qd[:, dof], qdd[:, dof] = velocity, acceleration
    force = np.empty((k, m.nv))
    qpos_, qvel_, qacc_, qfrc = d.qpos, d.qvel, d.qacc, d.qfrc_inverse
    flags = m.opt.disableflags
    m.opt.disableflags = flags | LEFT_OUT
    try:
        for i in range(k):
            qpos_[:], qvel_[:], qacc_[:] = q[i], qd[i], qdd[i]
            mujoco.mj_inverse(m, d)
            force[i] = qfrc
    finally:
        m.opt.disableflags = flags
    return force[:, dof]


