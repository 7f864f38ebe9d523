"""Render a model's camera to an RGB array without a window, on an explicitly chosen OpenGL platform."""

from __future__ import annotations

import importlib
import os
import sys

import mujoco
import numpy as np

from servotween.controller.errors import UserError

from .gl import PLATFORMS, gl_platform, unusable


def _context_class(platform: str | None) -> type:
    """MuJoCo's GLContext class for ``platform``, checked to be usable before one is created.

    Raises:
        UserError: the platform is unknown or its library is missing (what to install or set).
    """
    if platform is None:
        if mujoco.GLContext is None:
            raise unusable(None)
        return mujoco.GLContext
    if platform not in PLATFORMS:
        raise unusable(platform)
    if platform == "glfw" and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise unusable(platform, "DISPLAY is not set")
    bound = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if platform in ("egl", "osmesa") and bound and bound != platform:
        raise UserError(f"MUJOCO_GL={platform}: PYOPENGL_PLATFORM={bound} contradicts it; unset PYOPENGL_PLATFORM "
                        f"or set it to {platform}")
    try:
        module = importlib.import_module(f"mujoco.{platform}")
    except Exception as exc:  # library missing, PYOPENGL_PLATFORM clash, no EGL device, …
        raise unusable(platform, str(exc)) from None
    if platform == "osmesa":
        # PyOpenGL binds OSMesa lazily: without the library the entry point is a null function, and creating
        # a context would fail half-built (MuJoCo's GLContext then complains again when collected).
        from OpenGL import osmesa

        if not osmesa.OSMesaCreateContextExt:
            raise unusable(platform)
    return module.GLContext


class OffscreenRenderer:
    """Renders ``camera`` of ``model`` at ``width`` x ``height`` pixels into a (height, width, 3) uint8 array.

    Args:
        camera: a camera name of the model, or None for MuJoCo's default free camera (which looks at the whole
            model).

    A model whose offscreen buffer (``<visual><global offwidth offheight>``) is smaller than the image gets it
    enlarged to the image (a visual setting of ``model``; nothing else reads it).

    Raises:
        ValueError: ``camera`` is not one of the model's cameras.
        UserError: no usable OpenGL platform (what to install or set ``MUJOCO_GL`` to).
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera: str | None):
        camera_id = -1 if camera is None else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if camera is not None and camera_id < 0:
            raise ValueError(f"the model has no camera {camera!r}")
        glob = model.vis.global_
        glob.offwidth, glob.offheight = max(glob.offwidth, width), max(glob.offheight, height)
        self._model = model
        platform = gl_platform()
        context_class = _context_class(platform)
        try:
            self._gl = context_class(width, height)
            self._gl.make_current()
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        except Exception as exc:  # context creation failed: no GPU/driver, no display for glfw, …
            raise unusable(platform, f"cannot create an OpenGL context: {exc}") from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=10_000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        if camera_id >= 0:
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self._camera.fixedcamid = camera_id
        else:
            mujoco.mjv_defaultFreeCamera(model, self._camera)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The image of ``data`` now, shape (height, width, 3), uint8, top row first (a view into a reused
        buffer: copy it to keep it)."""
        self._gl.make_current()
        mujoco.mjv_updateScene(self._model, data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return self._pixels[::-1]

    def close(self) -> None:
        """Free the GL resources. Safe to call twice."""
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
            self._gl.free()
