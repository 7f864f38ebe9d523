"""The robot view: the robot's MJCF model (the config's ``sim.model``) set kinematically to a pose and
rendered offscreen as a JPEG.

A model of its own, never the simulated robot a session drives: posing it moves nothing. The OpenGL context is
created on the platform ``MUJOCO_GL`` names, EGL on Linux when unset (:mod:`servotween.sim.offscreen`), and
belongs to the thread that made the view: every call is made from that one thread.
"""

from __future__ import annotations

import io
from typing import Mapping

import mujoco
import numpy as np
from PIL import Image

from servotween.controller.document.config import RobotConfig
from servotween.controller.errors import UserError
from servotween.sim.drives import reset_pose, resolve_drives
from servotween.sim.mjcf import load_model
from servotween.sim.offscreen import OffscreenRenderer
from servotween.sim.video import CAMERA, cameras

SIZE = (480, 360)
"""The view's width and height (pixels)."""
QUALITY = 80
"""JPEG quality (Pillow's scale, 1 to 95)."""


class RobotView:
    """The robot posed and rendered.

    Args:
        config: the robot (its ``sim.model``, its joints' MJCF names, its ``sim.initial`` pose for the joints
            a pose leaves out).
        size: (width, height) in pixels.

    Raises:
        UserError: the config names no MJCF model (a hardware config without ``sim.model``), the model is
            invalid, or offscreen OpenGL is not usable (what to install or set).
    """

    def __init__(self, config: RobotConfig, size: tuple[int, int] = SIZE):
        if config.sim.model is None:
            raise UserError("no robot view: the robot config names no MJCF model (sim.model)", config.file)
        self.model, path = load_model(config.sim.model, config.source.parent)
        self._drives = resolve_drives(self.model, [(j.name, j.mujoco) for j in config.joints], path)
        self.data = mujoco.MjData(self.model)
        reset_pose(self.model, self.data, self._drives, config.sim.initial or {}, config.units, path)
        self.joints = tuple(d.name for d in self._drives)
        self._qpos = {d.name: d.qpos for d in self._drives}
        camera = CAMERA if CAMERA in cameras(self.model) else None
        self._renderer = OffscreenRenderer(self.model, size[0], size[1], camera)
        self.frames = 0

    def pose(self, positions: Mapping[str, float]) -> None:
        """Set joints to ``positions`` (joint name -> SI); the others keep theirs."""
        for name, value in positions.items():
            i = self._qpos.get(name)
            if i is not None:
                self.data.qpos[i] = value
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def jpeg(self) -> bytes:
        """The robot as posed now, as a JPEG."""
        pixels = self._renderer.render(self.data)
        out = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(pixels)).save(out, format="JPEG", quality=QUALITY)
        self.frames += 1
        return out.getvalue()

    def close(self) -> None:
        """Free the OpenGL context (from the thread that made the view). Safe to call twice."""
        self._renderer.close()
