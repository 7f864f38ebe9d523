"""Render the pictures of docs/robots.md with MuJoCo offscreen, annotated with Pillow.

For each bundled robot (sim/models/arm.xml, sim/models/head.xml):

- ``<robot>_zero.png``: the zero pose, the world axes (+x red, +y green, +z blue) and each joint named at its
  axis;
- ``<robot>_joints.png``: one panel per joint, turned +30° from a reference pose drawn as a ghost, with
  the path a point of the moved link takes (computed by forward kinematics, so the arrow cannot disagree
  with the model).

    MUJOCO_GL=egl python docs/make_robot_figures.py       # writes docs/robots/*.png

Needs an offscreen OpenGL platform (``MUJOCO_GL``: egl, the default here, or osmesa).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")    # a script of its own: headless rendering, before mujoco loads

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import font_manager  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

from servotween.sim.mjcf import load_model  # noqa: E402
from servotween.sim.offscreen import OffscreenRenderer  # noqa: E402

OUT = Path(__file__).with_name("robots")
ZERO_SIZE = (480, 360)
PANEL_SIZE = (240, 180)
TURN = 30.0
"""Degrees each joint is turned in its panel."""
AXIS_COLOURS = {"x": (214, 39, 40), "y": (44, 160, 44), "z": (31, 119, 180)}
PATH_COLOUR = (200, 30, 30)
TEXT = (20, 20, 20)


@dataclass(frozen=True)
class View:
    """A look-at camera: the point looked at (m), the direction towards the camera, distance (m), fovy (deg);
    for the zero-pose picture, where the world axes are drawn (m) and how long."""

    target: tuple[float, float, float]
    distance: float
    towards: tuple[float, float, float] = (0.55, -1.0, 0.5)
    fovy: float = 40.0
    axes_at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axes_length: float = 0.12


@dataclass(frozen=True)
class Panel:
    """One joint's panel: the pose it turns from (degrees by joint), the geom whose point traces the path
    (its centre, or ``offset`` in its frame) and the view."""

    joint: str
    view: View
    reference: dict[str, float] = field(default_factory=dict)
    probe: str = "jaw"
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


ROBOTS: dict[str, tuple[View, list[Panel]]] = {
    "arm": (View((0.0, 0.0, 0.25), 0.95), [
        Panel("base", View((0.12, 0.08, 0.2), 0.9, (0.5, -1.0, 1.5)), {"shoulder": 30, "elbow": 60}, "jaw",
              (0, 0, 0.025)),
        Panel("shoulder", View((0.1, 0.0, 0.27), 0.95), {}, "jaw", (0, 0, 0.025)),
        Panel("elbow", View((0.08, 0.0, 0.33), 0.75), {}, "jaw", (0, 0, 0.025)),
        Panel("wrist_pitch", View((0.03, 0.0, 0.43), 0.4), {}, "jaw", (0, 0, 0.025)),
        Panel("wrist_roll", View((0.0, 0.0, 0.46), 0.22, (0.55, -1.0, 1.4)), {}, "jaw", (0, 0, 0.025)),
        Panel("gripper", View((0.0, 0.0, 0.46), 0.22), {}, "jaw", (0, 0, 0.025)),
    ]),
    "head": (View((0.0, 0.0, 0.2), 0.55, (1.0, -0.75, 0.45), axes_at=(0.0, -0.13, 0.12), axes_length=0.07), [
        Panel("neck_yaw", View((0.02, 0.0, 0.25), 0.32, (1.0, -0.3, 0.7)), {}, "skull", (0.095, 0, 0)),
        Panel("neck_pitch", View((0.02, 0.0, 0.24), 0.32, (0.35, -1.0, 0.3)), {}, "nose"),
        Panel("neck_roll", View((0.0, 0.0, 0.25), 0.32, (1.0, -0.35, 0.3)), {}, "skull", (0, 0, 0.055)),
    ]),
}


def font(size: int, bold: bool = False) -> ImageFont.FreeTypeFont:
    path = font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans",
                                                             weight="bold" if bold else "normal"))
    return ImageFont.truetype(path, size)


class Camera:
    """A renderer looking as ``view`` says, through the model's ``overview`` camera moved there."""

    def __init__(self, model: mujoco.MjModel, size: tuple[int, int], view: View):
        self.model, self.size = model, size
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overview")
        target = np.array(view.target)
        back = np.array(view.towards) / np.linalg.norm(view.towards)
        right = np.cross([0.0, 0.0, 1.0], back)
        right /= np.linalg.norm(right)
        up = np.cross(back, right)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.column_stack([right, up, back]).ravel())
        model.cam_pos[cam] = target + view.distance * back
        model.cam_quat[cam] = quat
        model.cam_fovy[cam] = view.fovy
        model.cam_mode[cam] = mujoco.mjtCamLight.mjCAMLIGHT_FIXED
        self.position, self.rotation = target + view.distance * back, np.column_stack([right, up, back])
        self.focal = 0.5 * size[1] / math.tan(math.radians(view.fovy) / 2)
        self.renderer = OffscreenRenderer(model, size[0], size[1], "overview")

    def render(self, data: mujoco.MjData) -> np.ndarray:
        mujoco.mj_forward(self.model, data)
        return self.renderer.render(data).copy()

    def pixel(self, point: np.ndarray) -> tuple[float, float]:
        """Where a world point (m) appears in the image (pixels from the top left)."""
        x, y, z = self.rotation.T @ (np.asarray(point) - self.position)
        return self.size[0] / 2 + self.focal * x / -z, self.size[1] / 2 - self.focal * y / -z

    def close(self) -> None:
        self.renderer.close()


def pose(model: mujoco.MjModel, degrees: dict[str, float]) -> mujoco.MjData:
    data = mujoco.MjData(model)
    for name, value in degrees.items():
        data.qpos[model.joint(name).qposadr[0]] = math.radians(value)
    mujoco.mj_forward(model, data)
    return data


def robot_geoms(model: mujoco.MjModel) -> np.ndarray:
    """The geoms that move with a joint (not the floor or a pedestal)."""
    return np.flatnonzero(model.body_weldid[model.geom_bodyid] != 0)


def ghosted(camera: Camera, reference: mujoco.MjData, turned: mujoco.MjData) -> np.ndarray:
    """The turned pose, over a translucent copy of the reference pose."""
    model = camera.model
    moving = robot_geoms(model)
    alpha = model.geom_rgba[moving, 3].copy()
    model.geom_rgba[moving, 3] = 0.0
    empty = camera.render(reference).astype(float)
    model.geom_rgba[moving, 3] = alpha
    before, after = camera.render(reference).astype(float), camera.render(turned).astype(float)

    def seen(img):
        return np.abs(img - empty).max(axis=2) > 10

    out = after.copy()
    ghost = seen(before) & ~seen(after)
    out[ghost] = 0.55 * empty[ghost] + 0.45 * before[ghost]
    return out.astype(np.uint8)


def probe_point(model: mujoco.MjModel, data: mujoco.MjData, geom: str, offset) -> np.ndarray:
    g = model.geom(geom).id
    return data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3) @ np.asarray(offset, dtype=float)


def arrow(draw: ImageDraw.ImageDraw, points: list[tuple[float, float]], colour, width: int = 3,
          halo: bool = False) -> None:
    """A polyline with an arrow head at its last point (on a white halo, to stand out on the robot)."""
    (x0, y0), (x1, y1) = points[-3], points[-1]
    angle = math.atan2(y1 - y0, x1 - x0)
    head = [(x1 + 10 * math.cos(angle + s * 2.6), y1 + 10 * math.sin(angle + s * 2.6)) for s in (-1, 1)]
    if halo:
        draw.line(points, fill="white", width=width + 3, joint="curve")
        draw.polygon([(x1, y1), head[0], head[1]], outline="white", width=3)
    draw.line(points, fill=colour, width=width, joint="curve")
    draw.polygon([(x1, y1), head[0], head[1]], fill=colour)


def panel(model: mujoco.MjModel, spec: Panel) -> Image.Image:
    camera = Camera(model, PANEL_SIZE, spec.view)
    try:
        reference = pose(model, spec.reference)
        turned = pose(model, {**spec.reference, spec.joint: spec.reference.get(spec.joint, 0.0) + TURN})
        image = Image.fromarray(ghosted(camera, reference, turned))
        path = [camera.pixel(probe_point(model, pose(model, {**spec.reference, spec.joint: a}), spec.probe,
                                         spec.offset))
                for a in np.linspace(0.0, TURN, 16)]
    finally:
        camera.close()
    draw = ImageDraw.Draw(image)
    arrow(draw, path, PATH_COLOUR, halo=True)
    draw.text((8, 6), f"{spec.joint} +{TURN:g}°", font=font(15, bold=True), fill=TEXT)
    if spec.reference:
        start = ", ".join(f"{k} {v:g}°" for k, v in spec.reference.items())
        draw.text((8, 26), f"from {start}", font=font(11), fill=TEXT)
    draw.rectangle([0, 0, PANEL_SIZE[0] - 1, PANEL_SIZE[1] - 1], outline=(160, 160, 160))
    return image


def zero_pose(model: mujoco.MjModel, name: str, view: View) -> Image.Image:
    camera = Camera(model, ZERO_SIZE, view)
    try:
        data = pose(model, {})
        image = Image.fromarray(camera.render(data))
        origin = np.array(view.axes_at)
        draw = ImageDraw.Draw(image)
        small, label = font(13, bold=True), font(13)
        for i, axis in enumerate("xyz"):
            tip = origin.copy()
            tip[i] += view.axes_length
            arrow(draw, [camera.pixel(origin + f * (tip - origin)) for f in (0.0, 0.5, 1.0)],
                  AXIS_COLOURS[axis], width=3)
            x, y = camera.pixel(origin + 1.18 * (tip - origin))
            draw.text((x - 5, y - 8), f"+{axis}", font=small, fill=AXIS_COLOURS[axis])
        anchors = [(model.joint(j).name, data.xanchor[j], data.xaxis[j]) for j in range(model.njnt)]
        right = max(camera.pixel(a)[0] for _, a, _ in anchors) + 60
        ys = spread([camera.pixel(a)[1] for _, a, _ in anchors], 22, 16, ZERO_SIZE[1] - 16)
        for (name, anchor, axis), y in zip(anchors, ys):
            x0, y0 = camera.pixel(anchor)
            draw.line([(x0, y0), (right - 4, y)], fill=(90, 90, 90), width=1)
            draw.ellipse([x0 - 3, y0 - 3, x0 + 3, y0 + 3], fill=(90, 90, 90))
            draw.text((right, y - 8), f"{name} ({axis_name(axis)})", font=label, fill=TEXT)
    finally:
        camera.close()
    draw.text((8, 6), f"{name}: zero pose", font=font(15, bold=True), fill=TEXT)
    return image


def spread(ys: list[float], gap: float, low: float, high: float) -> list[float]:
    """Label heights near ``ys`` (pixels) at least ``gap`` apart, in the same order, within [low, high]."""
    order = sorted(range(len(ys)), key=lambda i: -ys[i])        # from the bottom up
    out = list(ys)
    last = high + gap
    for i in order:
        out[i] = min(ys[i], last - gap)
        last = out[i]
    shift = max(0.0, low - min(out))
    return [y + shift for y in out]


def axis_name(axis: np.ndarray) -> str:
    i = int(np.argmax(np.abs(axis)))
    return ("+" if axis[i] > 0 else "−") + "xyz"[i]


def save(image: Image.Image, path: Path) -> None:
    """As a 128-colour PNG: a third of the size, and the pictures look the same."""
    image.quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(path, optimize=True)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    for name, (view, panels) in ROBOTS.items():
        model, _ = load_model(f"builtin:{name}")
        save(zero_pose(model, name, view), OUT / f"{name}_zero.png")
        tiles = [panel(model, p) for p in panels]
        columns = 3
        rows = math.ceil(len(tiles) / columns)
        sheet = Image.new("RGB", (columns * PANEL_SIZE[0], rows * PANEL_SIZE[1]), "white")
        for i, tile in enumerate(tiles):
            sheet.paste(tile, ((i % columns) * PANEL_SIZE[0], (i // columns) * PANEL_SIZE[1]))
        save(sheet, OUT / f"{name}_joints.png")
        for png in (f"{name}_zero.png", f"{name}_joints.png"):
            print(f"{OUT / png}: {(OUT / png).stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main()
