"""Build a small armature like servotween's bundled arm in Blender, key it, export it as glTF, and write
Blender's own evaluation of the keyed pose.

Run (Blender 3.4, Debian's package; takes a few seconds):

    blender -b --factory-startup --python tests/data/blender/make.py

It writes, beside this script:

- ``arm.glb``: the armature with two actions, exported by Blender's glTF 2.0 exporter with its options fixed
  below (no sampling: Bézier keys become CUBICSPLINE, linear LINEAR, constant STEP);
- ``map.yaml``: the map from the bones to the bundled arm's joints (the axis of each, in the bone's frame);
- ``blender_pose.json``: per action, every quarter frame, each bone's rotation as Blender evaluates it
  (``scene.frame_set`` then the pose bone's ``rotation_quaternion``, normalised: w, x, y, z); the F-curves'
  keys as Blender holds them (per bone and quaternion component: frame, value, left and right handle, the
  interpolation), so a test can evaluate them independently; and the exporter's and Blender's versions.

The bones stand in a vertical chain, as the arm at its zero pose: Blender's bone frame has Y along the bone, so
a bone standing up (+Z) has local X = world X, local Y = world Z, local Z = world −Y. Each joint turns its bone
about the bundled arm's joint axis (the MJCF's, in the world frame at zero pose) expressed in the bone's frame.
The exporter writes bone rotations in the bones' own frames (the Y-up conversion only turns the root bone's
rest, which cancels Blender's vertical rest: the root node's rest rotation is the identity), so the glTF axis
is that same bone-frame vector. Non-bone objects, by contrast, have their vectors converted (x, y, z) ->
(x, z, −y) by the exporter's +Y Up option.

Actions:

- ``show``: what `check` passes on the bundled arm — Bézier keys with auto-clamped handles (base, elbow,
  wrist_pitch), Bézier keys with free handles drawn in line (shoulder: one slope on both sides, handles of
  different lengths), linear keys (wrist_roll: two, as a linear track's interior key is a corner; three keys in line are not quite in
  line once the exporter stores them as float32 quaternions, and `check` finds that corner), constant keys
  (gripper, held);
- ``corners``: free handles broken on purpose (shoulder: a different slope on each side of a key), linear
  keys with corners (elbow) and constant keys that step (gripper): `check` reports each.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import bpy
import mathutils

HERE = Path(__file__).resolve().parent
FPS = 24
# bone: (head z, tail z, y offset, parent, the joint's axis in the world frame at zero pose)
BONES = {
    "base": (0.04, 0.11, 0.0, None, (0, 0, 1)),
    "shoulder": (0.11, 0.26, 0.0, "base", (0, 1, 0)),
    "elbow": (0.26, 0.39, 0.0, "shoulder", (0, 1, 0)),
    "wrist_pitch": (0.39, 0.44, 0.0, "elbow", (0, 1, 0)),
    "wrist_roll": (0.44, 0.49, 0.0, "wrist_pitch", (0, 0, 1)),
    "gripper": (0.51, 0.56, 0.022, "wrist_roll", (-1, 0, 0)),
}

# Keys per action and bone: (frame, angle in degrees[, slope in / out in degrees per second, for FREE handles]).
SHOW = {
    "base": ("AUTO_CLAMPED", [(0, 0), (20, 45), (52, -30), (72, 10), (96, 0)]),
    "shoulder": ("FREE", [(0, 0, 0, 0), (30, 35, 40, 40), (60, 10, -50, -50), (96, 0, 0, 0)]),
    "elbow": ("AUTO_CLAMPED", [(0, 0), (24, -60), (56, 30), (96, 0)]),
    "wrist_pitch": ("AUTO_CLAMPED", [(0, 0), (48, 80), (96, 0)]),
    "wrist_roll": ("LINEAR", [(0, -30), (96, 40)]),
    "gripper": ("CONSTANT", [(0, 20), (48, 20), (96, 20)]),
}
CORNERS = {
    "base": ("AUTO_CLAMPED", [(0, 0), (48, 90), (96, 0)]),
    "shoulder": ("FREE", [(0, 0, 0, 0), (36, 40, 60, -20), (72, 20, 10, -40), (96, 0, 0, 0)]),
    "elbow": ("LINEAR", [(0, 0), (24, 30), (60, -40), (96, 0)]),
    "wrist_pitch": ("AUTO_CLAMPED", [(0, 0), (96, 30)]),
    "wrist_roll": ("AUTO_CLAMPED", [(0, 0), (96, 0)]),
    "gripper": ("CONSTANT", [(0, 20), (40, 40), (80, 10), (96, 10)]),
}
# Free handles: the shoulder's left handle reaches back this share of the segment before the key, its right
# handle forward this share of the one after (1/3 is the Bézier that equals the cubic Hermite).
FREE_REACH = {"show": (0.25, 0.45), "corners": (1 / 3, 1 / 3)}


def build_armature() -> tuple[bpy.types.Object, dict[str, mathutils.Vector]]:
    """The armature object and each bone's joint axis in the bone's own frame."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = FPS
    scene.frame_start, scene.frame_end = 0, 96
    data = bpy.data.armatures.new("arm")
    rig = bpy.data.objects.new("arm", data)
    scene.collection.objects.link(rig)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    for name, (z0, z1, y, parent, _) in BONES.items():
        bone = data.edit_bones.new(name)
        bone.head, bone.tail, bone.roll = (0, y, z0), (0, y, z1), 0.0
        if parent is not None:
            bone.parent = data.edit_bones[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    axes = {}
    for name, (*_, world) in BONES.items():
        rest = data.bones[name].matrix_local.to_3x3()
        axes[name] = (rest.inverted() @ mathutils.Vector(world)).normalized()
        rig.pose.bones[name].rotation_mode = "QUATERNION"
    return rig, axes


def quat(axis: mathutils.Vector, degrees: float) -> mathutils.Quaternion:
    return mathutils.Quaternion(axis, math.radians(degrees))


def key_action(rig, axes, name: str, keys: dict) -> bpy.types.Action:
    """An action keying each bone's rotation_quaternion with the handle type or interpolation given."""
    action = bpy.data.actions.new(name)
    rig.animation_data_create()
    rig.animation_data.action = action
    for bone, (kind, points) in keys.items():
        path = f'pose.bones["{bone}"].rotation_quaternion'
        curves = [action.fcurves.new(path, index=i, action_group=bone) for i in range(4)]
        for c, curve in enumerate(curves):
            curve.keyframe_points.add(len(points))
            for kp, point in zip(curve.keyframe_points, points):
                kp.co = (point[0], quat(axes[bone], point[1])[c])
                kp.interpolation = {"LINEAR": "LINEAR", "CONSTANT": "CONSTANT"}.get(kind, "BEZIER")
                if kind in ("AUTO_CLAMPED", "FREE"):
                    kp.handle_left_type = kp.handle_right_type = "AUTO_CLAMPED" if kind == "AUTO_CLAMPED" else "FREE"
            curve.update()
            if kind == "FREE":
                _free_handles(curve, axes[bone], points, c, FREE_REACH[name])
    return action


def _free_handles(curve, axis, points, c: int, reach: tuple[float, float]) -> None:
    """Handles of component c drawn from the angle's slopes in and out at each key (degrees per second)."""
    for i, (kp, point) in enumerate(zip(curve.keyframe_points, points)):
        frame, angle, slope_in, slope_out = point
        # d/dθ of the quaternion about axis by θ: (−sin(θ/2), cos(θ/2)·axis) / 2
        half = math.radians(angle) / 2
        dq = [-math.sin(half) / 2] + [math.cos(half) / 2 * a for a in axis]
        for side, slope, neighbour in (("left", slope_in, i - 1), ("right", slope_out, i + 1)):
            if 0 <= neighbour < len(points):
                dx = reach[0 if side == "left" else 1] * abs(points[neighbour][0] - frame)
            else:
                dx = 10.0 / 3
            sign = -1 if side == "left" else 1
            per_frame = math.radians(slope) / FPS * dq[c]
            setattr(kp, f"handle_{side}", (frame + sign * dx, kp.co[1] + sign * dx * per_frame))


def export(path: Path) -> None:
    bpy.ops.export_scene.gltf(
        filepath=str(path), export_format="GLB", export_yup=True, export_animations=True,
        export_frame_range=False, export_force_sampling=False, export_nla_strips=True,
        export_anim_single_armature=True, export_optimize_animation_size=False, export_reset_pose_bones=True,
        export_current_frame=False, export_skins=True, export_def_bones=False, export_apply=False,
        use_selection=False)


def evaluate(rig, action, step: float = 0.25) -> dict:
    """Blender's pose of every bone every ``step`` frames of ``action`` (frame_set: the depsgraph's evaluation)."""
    scene = bpy.context.scene
    rig.animation_data.action = action
    start, end = action.frame_range
    n = int(round((end - start) / step))
    times, bones = [], {b: [] for b in BONES}
    for k in range(n + 1):
        frame = start + k * step
        scene.frame_set(int(math.floor(frame)), subframe=frame - math.floor(frame))
        times.append(frame / FPS)
        for b in BONES:
            q = rig.pose.bones[b].rotation_quaternion.normalized()
            bones[b].append([q.w, q.x, q.y, q.z])
    curves = {b: [[[kp.co[0], kp.co[1], *kp.handle_left, *kp.handle_right, kp.interpolation]
                   for kp in action.fcurves.find(f'pose.bones["{b}"].rotation_quaternion', index=c).keyframe_points]
                  for c in range(4)] for b in BONES}
    return {"times": times, "bones": bones, "fcurves": curves}


def main() -> None:
    import io_scene_gltf2

    rig, axes = build_armature()
    actions = {name: key_action(rig, axes, name, keys) for name, keys in (("show", SHOW), ("corners", CORNERS))}
    for action in actions.values():
        action.use_fake_user = True
    rig.animation_data.action = actions["show"]
    export(HERE / "arm.glb")
    pose = {"blender": bpy.app.version_string, "exporter": ".".join(map(str, io_scene_gltf2.bl_info["version"])),
            "fps": FPS, "axes": {b: [round(x, 12) + 0.0 for x in a] for b, a in axes.items()},
            "actions": {name: evaluate(rig, action) for name, action in actions.items()}}
    (HERE / "blender_pose.json").write_text(json.dumps(pose) + "\n")
    lines = ["# The map from make.py's armature (arm.glb) to servotween's bundled arm: each bone turns about the",
             "# arm's joint axis, written in the bone's own frame (Y along the bone).", "units: deg", "joints:"]
    for b, a in axes.items():
        lines.append(f"  {b}: {{node: {b}, axis: [{', '.join(f'{round(x, 12) + 0.0:g}' for x in a)}]}}")
    (HERE / "map.yaml").write_text("\n".join(lines) + "\n")
    print("wrote", *(HERE / f for f in ("arm.glb", "map.yaml", "blender_pose.json")), file=sys.stderr)


main()
