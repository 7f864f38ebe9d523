"""The MuJoCo robot: the engine's :class:`~servotween.controller.engine.backend.Backend` on a simulated model."""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Collection, Mapping, Sequence

import mujoco
import numpy as np

from servotween.controller.engine.backend import Capabilities, JointSpec, RobotState
from servotween.controller.terms import Units

from .clock import LockstepClock, RealtimeClock
from .drives import effort_limits, inverse_dynamics, joint_spec, position_driven, reset_pose, resolve_drives
from .gains import Integral, ServoGains, actuator_params
from .mjcf import load_model
from .stepper import Stepper

if TYPE_CHECKING:
    from .video import VideoRecorder, VideoSettings
    from .viewer import Viewer


REFERENCE_GAINS = (800, 0, 0)
"""The Dynamixel Position (P, I, D) gains a model's actuator stands for unless told otherwise: the XM430-W350's
factory values, which the bundled robots' actuators are modelled on."""


class MujocoBackend:
    """A simulated robot: position servos on the hinge/slide joints of an MJCF model.

    Args:
        model: ``builtin``, ``builtin:arm``, ``builtin:head`` or an MJCF path (see :mod:`.mjcf`; a relative path
            is taken from the working directory: resolve a robot config's with :func:`.mjcf.resolve_model`).
        joints: (config joint name, MJCF joint name) pairs in command order; None drives every joint that has
            a position actuator, under its MJCF name, in model order.
        initial: start positions by config (or MJCF) joint name, SI; they override the MJCF's ``home``
            keyframe (or, without one, its reference pose ``qpos0``) joint by joint, and are held.
        realtime: True paces physics on the wall clock (:class:`.RealtimeClock`); False runs lock-step on
            simulated time as fast as possible (:class:`.LockstepClock`).
        viewer: open MuJoCo's interactive window in :meth:`open` (see :attr:`stop_requested`).
        video: a video to record from :meth:`open` to :meth:`close` (:class:`.video.VideoSettings`: the
            ``.gif``/``.mp4`` file, frame rate, size, camera, whether to overwrite, a stamp), or None.
        initial_units: the unit of ``initial`` for hinge joints, ``rad`` (SI, the default) or ``deg`` (a robot
            config's units); slide joints are metres either way.
        reference_gains: per driven joint, the Dynamixel Position (P, I, D) gains its MJCF actuator stands for
            (what :meth:`set_gains` scales from); default :data:`REFERENCE_GAINS` for every joint.

    Raises:
        UserError: model missing or invalid (with its file and line); bad video settings (path, size, camera).
        SetupError: a mapped joint absent from the model, not a hinge/slide, or without a position actuator
            (naming the joint); an ``initial`` name unknown or value out of range (section ``sim.initial``).

    Joints without a driven name keep their actuators holding the start pose. The model's own joint limits,
    damping, friction and actuator force limits apply; nothing here adds limits of its own.
    """

    def __init__(self, model: str | os.PathLike, joints: Sequence[tuple[str, str]] | None = None,
                 initial: Mapping[str, float] | None = None, realtime: bool = False, *,
                 viewer: bool = False, video: VideoSettings | None = None, initial_units: Units = "rad",
                 reference_gains: Sequence[tuple[int, int, int]] | None = None):
        self.model, self.model_path = load_model(model)
        self.data = mujoco.MjData(self.model)
        if initial_units not in ("rad", "deg"):
            raise ValueError(f"initial_units must be 'rad' or 'deg', got {initial_units!r}")
        pairs = list(joints) if joints is not None else position_driven(self.model)
        self._drives = resolve_drives(self.model, pairs, self.model_path)
        self._joints = tuple(joint_spec(self.model, d) for d in self._drives)
        self._gains = {d.actuator: (self.model.actuator_gainprm[d.actuator].copy(),
                                    self.model.actuator_biasprm[d.actuator].copy()) for d in self._drives}
        self._model_gains = dict(self._gains)       # the MJCF's own, what set_gains scales from
        self._reference = (list(reference_gains) if reference_gains is not None
                           else [REFERENCE_GAINS] * len(self._drives))
        if len(self._reference) != len(self._drives):
            raise ValueError(f"{len(self._reference)} reference gains for {len(self._drives)} joints")
        self._qpos_idx = np.array([d.qpos for d in self._drives], dtype=int)
        self._dof_idx = np.array([d.dof for d in self._drives], dtype=int)
        self._act_idx = np.array([d.actuator for d in self._drives], dtype=int)
        self._gear = np.array([d.gear for d in self._drives])
        self._unit_gear = bool(np.all(self._gear == 1.0))
        self._shape = self._qpos_idx.shape
        # Live views of the state arrays, fetched once (each attribute read makes a new view).
        d = self.data
        self._qpos_view, self._qvel_view, self._frc_view, self._ctrl_view = d.qpos, d.qvel, d.qfrc_actuator, d.ctrl
        reset_pose(self.model, self.data, self._drives, initial or {}, initial_units, self.model_path)
        self.stepper = Stepper(self.model, self.data)
        self._clock = RealtimeClock(self.stepper) if realtime else LockstepClock(self.stepper)
        self._want_viewer = viewer
        if video is not None:
            from .video import check_video  # imageio only when recording
            check_video(video, self.model)
        self._video = video
        self.viewer: Viewer | None = None
        self.recorder: VideoRecorder | None = None
        self._frames = 0
        self._powered = np.ones(len(self._drives), dtype=bool)
        self._goals = self._ctrl_view[self._act_idx] / self._gear     # the last goals written (SI)
        self._integral = Integral(effort_limits(self.model, self._drives))
        self._integrating = np.zeros(0, dtype=int)    # joints whose integral term runs: powered, with I
        self._integrating_qpos = self._integrating_act = self._integrating           # their qpos, ctrl indices
        self._integrating_gear = np.zeros(0)

    # -- Backend -----------------------------------------------------------------------------------------

    @property
    def joints(self) -> Sequence[JointSpec]:
        """The driven joints in command order; limits are the MJCF joint ranges (±inf when unlimited)."""
        return self._joints

    @property
    def capabilities(self) -> Capabilities:
        """Velocity (qvel) and effort (qfrc_actuator) are measured; lock-step runs on simulated time."""
        return Capabilities(velocity=True, effort=True, current=False,
                            wall_clock=isinstance(self._clock, RealtimeClock))

    @property
    def clock(self) -> LockstepClock | RealtimeClock:
        """The clock that also advances the physics; the only way simulated time moves."""
        return self._clock

    def open(self) -> None:
        """Open the viewer and the video file if asked for, and start the real-time clock at the sim time.

        Raises BackendError if the viewer or offscreen rendering cannot start.
        """
        if self._want_viewer and self.viewer is None:
            from .viewer import Viewer
            self.viewer = Viewer(self.model, self.data)
            self.stepper.after_advance.append(self.viewer.maybe_sync)
            self.viewer.maybe_sync()
        if self._video is not None and self.recorder is None:
            from .video import VideoRecorder
            self.recorder = VideoRecorder(self.model, self._video, start=float(self.data.time))
            self.stepper.frame_sinks.append(self.recorder)
        if isinstance(self._clock, RealtimeClock):
            self._clock.restart()

    def close(self) -> None:
        """Finish the video and close the viewer. Safe to call twice."""
        if self.recorder is not None:
            self.stepper.frame_sinks.remove(self.recorder)
            self._frames = self.recorder.frames
            self.recorder.close()
            self.recorder = None
        if self.viewer is not None:
            self.stepper.after_advance.remove(self.viewer.maybe_sync)
            self.viewer.close()
            self.viewer = None

    def read_state(self) -> RobotState:
        """Positions (qpos), velocities (qvel) and actuator torque/force (qfrc_actuator) of the driven joints,
        SI, at simulated time ``data.time``."""
        dof = self._dof_idx                 # index arrays: each read is one gather (a slice would be a view, copied)
        return RobotState(self.data.time, self._qpos_view[self._qpos_idx], self._qvel_view[dof], self._frc_view[dof])

    def write_goals(self, positions: np.ndarray) -> None:
        """Set the position actuators' targets, shape (n,), SI; the model's ctrlrange clamps them."""
        goals = np.asarray(positions, dtype=float)
        # A NaN or ±inf anywhere makes the sum non-finite (joint angles cannot overflow it); summed as Python
        # floats, a fifth of numpy's cost on a handful of joints.
        if goals.shape != self._shape or not math.isfinite(sum(goals.tolist())):
            raise ValueError(f"goals must be {len(self._drives)} finite values, got {goals!r}")
        self._ctrl_view[self._act_idx] = goals if self._unit_gear else self._gear * goals
        self._goals[...] = goals

    def set_torque(self, enabled: bool, joints: Collection[int] | None = None) -> None:
        """On: the actuators' gains (the MJCF's, or those of :meth:`set_gains`), holding the last goal written.
        Off: their gains and bias zeroed, so they exert no force and the joints go limp (the joints' own damping,
        armature and friction, the gearbox's share, remain). Either way a joint's integral term (an I gain, see
        :meth:`set_gains`) restarts from 0. ``joints``: indices into :attr:`joints`, all when None."""
        for i in range(len(self._drives)) if joints is None else joints:
            a = self._drives[i].actuator
            gain, bias = self._gains[a]
            self.model.actuator_gainprm[a] = gain if enabled else 0.0
            self.model.actuator_biasprm[a] = bias if enabled else 0.0
            self._powered[i] = bool(enabled)
            self._integral.reset(i, float(self.data.time))
        self._integrate_which()

    # -- extras --------------------------------------------------------------------------------------------

    def set_gains(self, joint: int, p: int, i: int, d: int) -> None:
        """Dynamixel Position P/I/D gains (raw control-table values) onto joint ``joint``'s actuator
        (:class:`~servotween.controller.engine.backend.GainControl`).

        The MJCF actuator is the servo at its reference gains (P₀, I₀, D₀) (``reference_gains``), and the gains
        map as :mod:`.gains` says (as the Dynamixel emulator maps them): P scales the stiffness,
        ``kp = kp_MJCF × P / P₀``; D adds damping as the firmware's D term would, K_D = D/16 acting on the error
        rate per millisecond against K_P = P/128, ``kv = kv_MJCF + kp_MJCF × 8 (D − D₀) / P₀ × 1 ms`` (never
        below 0); I adds an integral term, K_I = I/65536 on the error summed per millisecond,
        ``ki = kp_MJCF × 1.953 (I − I₀) / P₀`` per second: the error's integral, summed every physics step and
        bounded so that its torque stays within the actuator's force range, is added to the actuator's target
        (ki/kp of it). Takes effect at once (or at the next torque on); a changed integral gain restarts the
        integral (as torque on and off do)."""
        drive = self._drives[joint]
        gain0, bias0 = self._model_gains[drive.actuator]
        gain, bias, kp, ki = actuator_params(ServoGains(p, i, d, self._reference[joint]), gain0, bias0)
        self._gains[drive.actuator] = (gain, bias)
        if self._powered[joint]:
            self.model.actuator_gainprm[drive.actuator] = gain
            self.model.actuator_biasprm[drive.actuator] = bias
        self._integral.set_gain(joint, kp, ki, drive.gear, float(self.data.time))
        self._integrate_which()

    def _integrate_which(self) -> None:
        """Which joints' integral terms run (powered, with an integral gain); the stepper's before-step hook
        only while there are any (without, the physics steps exactly as without this term)."""
        was = self._integrating
        self._integrating = np.flatnonzero(self._powered & (self._integral.ki != 0))
        for i in sorted(set(was.tolist()) - set(self._integrating.tolist())):   # stopped: its goal again
            self._ctrl_view[self._act_idx[i]] = self._gear[i] * self._goals[i]
        self._integrating_qpos = self._qpos_idx[self._integrating]
        self._integrating_act = self._act_idx[self._integrating]
        self._integrating_gear = self._gear[self._integrating]
        self.stepper.before_step = self._integrate if self._integrating.size else None

    def _integrate(self) -> None:
        """Before each physics step: each integrating joint's integral sampled, its actuator target moved by it."""
        idx = self._integrating
        targets = self._integral.targets(idx, self._goals[idx], self._qpos_view[self._integrating_qpos],
                                         float(self.data.time))
        self._ctrl_view[self._integrating_act] = self._integrating_gear * targets

    def actuator_gains(self, joint: int) -> tuple[float, float]:
        """(kp in N·m/rad or N/m, kv in N·m·s/rad or N·s/m) that joint ``joint``'s actuator has when powered."""
        gain, bias = self._gains[self._drives[joint].actuator]
        return float(gain[0]), -float(bias[2])

    def integral_gain(self, joint: int) -> float:
        """Joint ``joint``'s integral gain at the joint, N·m/(rad·s) or N/(m·s): 0 without an I gain."""
        return float(self._integral.ki[joint])

    def integral_effort(self, joint: int) -> float:
        """The torque (N·m) or force (N) joint ``joint``'s integral term (an I gain) adds at the joint now:
        ki × the error's integral; 0 without an I gain, and within the actuator's force range."""
        integral = self._integral
        return float(integral.ki[joint] * integral.integral[joint])

    @property
    def torque_enabled(self) -> bool:
        """Whether every driven joint is powered."""
        return bool(self._powered.all())

    @property
    def powered(self) -> np.ndarray:
        """Per joint, whether it is powered, shape (n,) bool (a copy)."""
        return self._powered.copy()

    def required_effort(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """Torque (N·m) or force (N) each driven joint needs to follow a trajectory (inverse dynamics), shape
        (k, n) like the SI inputs; undriven joints are held at rest where they are now; contacts, equality
        constraints and joint ranges are left out (see :func:`~.drives.inverse_dynamics`). The simulation's
        own state is not touched."""
        return inverse_dynamics(self.model, self.data.qpos.copy(), self._drives, position, velocity, acceleration)

    def effort_limits(self) -> np.ndarray:
        """Largest torque/force each driven joint's actuator can exert at the joint, shape (n,); inf where
        the actuator is not force-limited."""
        return effort_limits(self.model, self._drives)

    @property
    def video_frames(self) -> int:
        """Frames of the video recorded so far (0 without one, or before :meth:`open`); the count stays after
        :meth:`close`."""
        return self._frames if self.recorder is None else self.recorder.frames

    @property
    def stop_requested(self) -> bool:
        """True once the user closed the viewer window: the caller should stop playback smoothly."""
        return self.viewer is not None and self.viewer.closed

