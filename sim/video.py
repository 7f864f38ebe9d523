"""Offscreen video of a simulation: frames at a fixed simulated frame rate, written as .gif or .mp4, from any
camera of the model (or the free camera), at any size up to 4096 px, optionally stamped with a text per frame.

The OpenGL context is created explicitly on the platform ``MUJOCO_GL`` names, or EGL on Linux when it is unset
(headless, no display needed). ``mujoco.Renderer`` would instead use whatever platform was chosen when
``mujoco`` was first imported, which is GLFW (needs a display) unless ``MUJOCO_GL`` was set before that import;
creating the context here makes recording work whatever imported MuJoCo first, with no global state to set up.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np

from servotween.controller.errors import UserError
from servotween.controller.output import claim_output

from .offscreen import OffscreenRenderer

FORMATS: dict[str, tuple[float, tuple[int, int]]] = {
    ".gif": (25.0, (320, 240)),
    ".mp4": (30.0, (640, 480)),
}
"""Extension -> (default frames per second, default (width, height) in pixels). GIF delays are stored in
hundredths of a second, so 25 fps (4/100 s) plays true where 30 fps would not."""

CAMERA = "overview"
"""The camera a recording uses by default; a model without one is shown from MuJoCo's default free camera."""
FREE = "free"
"""The camera name that asks for MuJoCo's default free camera (looking at the whole model)."""
SIZES = (16, 4096)
"""Smallest and largest width or height of a video (pixels)."""


@dataclass(frozen=True)
class VideoSettings:
    """A video to record of a simulation.

    Attributes:
        path: the ``.gif`` or ``.mp4`` file.
        fps: frames per second of simulated time; None: per format (:data:`FORMATS`).
        size: (width, height) in pixels, each within :data:`SIZES` (even for an .mp4); None: per format.
        camera: one of the model's cameras, or :data:`FREE`; None: :data:`CAMERA` when the model has it, else
            the free camera.
        force: overwrite an existing file.
        stamp: None, or ``sim time -> text`` drawn on each frame's top left corner (e.g. the animation time).
    """

    path: str | os.PathLike
    fps: float | None = None
    size: tuple[int, int] | None = None
    camera: str | None = None
    force: bool = False
    stamp: Callable[[float], str] | None = None


def check_video_path(path: str | os.PathLike, force: bool = False) -> Path:
    """Validate an output path before anything runs: a known extension, a directory that exists, and no
    existing file unless ``force``.

    Raises:
        UserError: naming the path and what was expected.
    """
    out = Path(path)
    if out.suffix.lower() not in FORMATS:
        raise UserError(f"unsupported video format {out.suffix or '(none)'!r}: expected "
                        + " or ".join(FORMATS), file=os.fspath(path))
    return claim_output(out, force, "video")


def cameras(model: mujoco.MjModel) -> list[str]:
    """The names of the model's cameras, in model order (unnamed ones left out)."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam))
    return [n for n in names if n]


def check_video(settings: VideoSettings, model: mujoco.MjModel) -> tuple[Path, tuple[int, int], str | None]:
    """Validate a recording before anything runs: its path, size and camera.

    Returns:
        the path, the (width, height) and the camera to render (None: the free camera).

    Raises:
        UserError: a bad path (:func:`check_video_path`), a size out of :data:`SIZES` (or odd for an .mp4), a
            camera the model does not have (the message lists those it has).
    """
    path = check_video_path(settings.path, settings.force)
    ext = path.suffix.lower()
    width, height = settings.size or FORMATS[ext][1]
    lo, hi = SIZES
    if not (lo <= width <= hi and lo <= height <= hi):
        raise UserError(f"video size {width}x{height}: expected a width and height from {lo} to {hi} pixels")
    if ext == ".mp4" and (width % 2 or height % 2):
        raise UserError(f"video size {width}x{height}: an .mp4 (H.264, 4:2:0) needs an even width and height")
    own = cameras(model)
    camera = settings.camera
    if camera is None:
        return path, (width, height), CAMERA if CAMERA in own else None
    if camera == FREE:
        return path, (width, height), None
    if camera not in own:
        close = difflib.get_close_matches(camera, own + [FREE], n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise UserError(f"camera {camera!r}: the model has no such camera{hint}; its cameras: "
                        f"{', '.join(own + [FREE])} ({FREE}: MuJoCo's free camera, looking at the whole model)")
    return path, (width, height), camera


class VideoRecorder:
    """Renders a camera offscreen every ``1/fps`` s of simulated time and streams it to a file.

    A :class:`~servotween.sim.stepper.FrameSink`: the stepper calls :meth:`capture` at the physics step nearest
    each frame time, so the frame rate is independent of the control rate. The first frame is at ``start``.

    Args:
        model: the compiled model (its offscreen buffer is enlarged to the video's size if it is smaller).
        settings: the file (``.gif`` with Pillow, ``.mp4`` H.264 via imageio-ffmpeg), frame rate, size, camera.
        start: simulated time (s) of the first frame.

    Attributes:
        stamp: None, or ``sim time -> text`` drawn on each frame's top left corner (the settings', e.g. the
            animation time).

    Raises:
        UserError: bad settings (see :func:`check_video`); no usable offscreen OpenGL (see
            :func:`~servotween.sim.gl.gl_platform`).
    """

    def __init__(self, model: mujoco.MjModel, settings: VideoSettings, *, start: float = 0.0):
        self.path, (width, height), camera = check_video(settings, model)
        ext = self.path.suffix.lower()
        self.fps = float(settings.fps or FORMATS[ext][0])
        self._renderer: OffscreenRenderer | None = OffscreenRenderer(model, width, height, camera)
        self.stamp: Callable[[float], str] | None = settings.stamp
        self._font: Any = None
        if self.path.exists():
            self.path.unlink()  # force was given: replace, never append
        self._gif: Any = None
        self._mp4: Any = None
        import imageio.v2 as imageio_v2     # here: a run without a video does not import them
        import imageio.v3 as iio

        if ext == ".gif":
            self._gif = iio.imopen(self.path, "w", plugin="pillow")
        else:   # sizes are even (check_video): no resizing to macro blocks
            self._mp4 = imageio_v2.get_writer(self.path, fps=self.fps, codec="libx264", quality=7,
                                              pixelformat="yuv420p", macro_block_size=1)
        self._next = float(start)
        self._index = 0
        self._start = float(start)
        self.frames = 0

    @property
    def next_time(self) -> float:
        """Simulated time (s) of the next frame."""
        return self._next

    def capture(self, data: mujoco.MjData) -> None:
        """Render ``data`` as the next frame and schedule the one after."""
        if self._renderer is None:
            raise ValueError(f"video {self.path} is closed")
        frame = self._renderer.render(data)
        if self.stamp is not None:
            frame = self._stamped(frame, self.stamp(float(data.time)))
        if self._gif is not None:
            # quantised to a palette as it arrives: a GIF is held in memory until close, 1 byte per pixel
            self._gif.write(frame, duration=1000.0 / self.fps, loop=0, bits=8)
        else:
            self._mp4.append_data(frame)
        self.frames += 1
        self._index += 1
        self._next = self._start + self._index / self.fps

    def _stamped(self, frame: np.ndarray, text: str) -> np.ndarray:
        """``frame`` with ``text`` drawn on its top left corner, light on a dark box, a twentieth of its height
        high (at least 10 px)."""
        from PIL import Image, ImageDraw, ImageFont

        height = frame.shape[0]
        if self._font is None:
            size = max(10, height // 20)
            try:
                self._font = ImageFont.load_default(size)
            except (TypeError, ImportError, OSError):      # no FreeType: the fixed bitmap font
                self._font = ImageFont.load_default()
        pad = max(2, height // 80)
        left, top, right, bottom = self._font.getbbox(text)
        box = (2 * pad + left - pad, 2 * pad + top - pad, 2 * pad + right + pad, 2 * pad + bottom + pad)
        out = np.array(frame)                   # the frame is the renderer's buffer: drawn on a copy
        h, w = min(out.shape[0], box[3] + 1), min(out.shape[1], box[2] + 1)
        corner = Image.fromarray(np.ascontiguousarray(out[:h, :w]))      # only the corner goes through Pillow
        draw = ImageDraw.Draw(corner)
        draw.rectangle(box, fill=(20, 20, 20))
        draw.text((2 * pad, 2 * pad), text, fill=(245, 245, 245), font=self._font)
        out[:h, :w] = np.asarray(corner)
        return out

    def close(self) -> None:
        """Finish and close the file. Safe to call twice."""
        if self._gif is not None:
            self._gif.close()
            self._gif = None
        if self._mp4 is not None:
            self._mp4.close()
            self._mp4 = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
