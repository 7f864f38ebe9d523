"""A glTF exported by Blender 3.4 (tests/data/blender: make.py built, keyed and exported it), imported and baked.

Two references, neither servotween's code:

- the glTF 2.0 specification's Appendix C, evaluated here from the raw accessors (pygltflib for the container,
  numpy for the bytes, scipy's Slerp and Rotation for the rotations): the import must bake within 10⁻³° of it,
  the exact channels (STEP, LINEAR) within float rounding, the CUBICSPLINE rotations within the map's
  tolerance;
- Blender's own evaluation of the same pose (``scene.frame_set``, every quarter frame). It differs from
  glTF's, for reasons measured here one by one: Blender lerps quaternion components and normalises (nlerp)
  where glTF slerps; it evaluates Bézier handles, whose lengths glTF cannot store (only the slopes); and its
  exporter writes each tangent from the normalised quaternion one frame along the handle.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from scipy.spatial.transform import Rotation, Slerp

from servotween.controller.cli.main import main
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.gltf import import_gltf, load_gltf_animation

DATA = Path(__file__).parent / "data" / "blender"
GLB, MAP = DATA / "arm.glb", DATA / "map.yaml"
POSE = json.loads((DATA / "blender_pose.json").read_text())
AXES = {bone: np.array(axis) for bone, axis in POSE["axes"].items()}
FPS = POSE["fps"]
TOLERANCE = 5e-4          # degrees: the map's default for CUBICSPLINE rotations


# -- an independent reading of the glTF and of its Appendix C ---------------------------------------------------

def accessor(gltf: pygltflib.GLTF2, index: int) -> np.ndarray:
    """A float accessor as (count, components), from the GLB's binary chunk (the exporter's layout: tight)."""
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    assert acc.componentType == pygltflib.FLOAT and view.byteStride in (None, 4 * n)
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    return np.frombuffer(gltf.binary_blob(), "<f4", acc.count * n, start).reshape(acc.count, n).astype(float)


def spec_angle(animation: str, bone: str, t: np.ndarray) -> np.ndarray:
    """The bone's angle (degrees) about its axis at times t, by Appendix C, unwrapped."""
    gltf = pygltflib.GLTF2.load(str(GLB))
    anim = next(a for a in gltf.animations if a.name == animation)
    node = [n.name for n in gltf.nodes].index(bone)
    channel = next(c for c in anim.channels if c.target.node == node and c.target.path == "rotation")
    sampler = anim.samplers[channel.sampler]
    x, out = accessor(gltf, sampler.input)[:, 0], accessor(gltf, sampler.output)
    tt = np.clip(t, x[0], x[-1])
    if sampler.interpolation == "STEP":
        q = out[np.searchsorted(x, tt, side="right") - 1]
    elif sampler.interpolation == "LINEAR":
        q = Slerp(x, Rotation.from_quat(out))(tt).as_quat()
    else:
        a, v, b = out[0::3], out[1::3], out[2::3]
        k = np.clip(np.searchsorted(x, tt, side="right") - 1, 0, x.size - 2)
        d = (x[k + 1] - x[k])[:, None]
        s = (tt[:, None] - x[k][:, None]) / d
        q = ((2 * s**3 - 3 * s**2 + 1) * v[k] + d * (s**3 - 2 * s**2 + s) * b[k]
             + (-2 * s**3 + 3 * s**2) * v[k + 1] + d * (s**3 - s**2) * a[k + 1])
        q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.degrees(np.unwrap(Rotation.from_quat(q).as_rotvec() @ AXES[bone]))


def blender_angle(animation: str, bone: str) -> tuple[np.ndarray, np.ndarray]:
    """Blender's evaluated pose of the bone: times and angle (degrees) about its axis."""
    d = POSE["actions"][animation]
    q = np.array(d["bones"][bone])[:, [1, 2, 3, 0]]
    return np.array(d["times"]), np.degrees(np.unwrap(Rotation.from_quat(q).as_rotvec() @ AXES[bone]))


def grid(motion) -> np.ndarray:
    t0, t1 = motion.span
    return np.linspace(t0, t1, int((t1 - t0) * 1000) + 1)


@pytest.fixture(scope="module", params=["show", "corners"])
def imported(request):
    done = import_gltf(GLB, MAP, request.param)
    return request.param, done, compile_animation(done.animation)


def test_every_joint_bakes_within_a_thousandth_of_a_degree_of_the_gltf_curve(imported):
    name, done, motion = imported
    t = grid(motion)
    pose = motion.sample(t)
    for j, joint in enumerate(motion.joints):
        assert np.max(np.abs(pose[:, j] - spec_angle(name, joint, t))) < 1e-3, joint


def test_exact_channels_are_exact_and_cubic_rotations_stay_within_the_tolerance(imported):
    name, done, motion = imported
    t = grid(motion)
    pose = motion.sample(t)
    kinds = {line.split(":")[0]: line for line in done.report}
    for j, joint in enumerate(motion.joints):
        error = np.max(np.abs(pose[:, j] - spec_angle(name, joint, t)))
        if "CUBICSPLINE" in kinds[joint]:
            assert error <= 1.05 * TOLERANCE, (joint, error)        # 64 samples a piece find the largest within 5 %
        else:
            assert error < 1e-8, (joint, error)   # the same formula: only the 10 digits the file keeps


def test_the_gltf_keys_are_kept_as_keys(imported):
    name, done, motion = imported
    gltf = pygltflib.GLTF2.load(str(GLB))
    anim = next(a for a in gltf.animations if a.name == name)
    for channel in anim.channels:
        bone = gltf.nodes[channel.target.node].name
        times = accessor(gltf, anim.samplers[channel.sampler].input)[:, 0]
        keyed = [k.t for k in done.animation.keyframes if bone in k.pose]
        assert set(np.round(times, 8)) <= set(np.round(keyed, 8)), bone


def test_blender_differs_where_its_evaluation_differs_from_gltf(imported):
    """The measured difference, and its causes: each one reproduced from Blender's own data."""
    name, done, motion = imported
    d = POSE["actions"][name]
    for joint in motion.joints:
        t, blender = blender_angle(name, joint)
        kind = d["fcurves"][joint][0][0][6]
        ours = motion.sample(t)[:, motion.joints.index(joint)]
        ours_vs_blender = float(np.max(np.abs(ours - blender)))
        ours_vs_spec = float(np.max(np.abs(ours - spec_angle(name, joint, t))))
        if kind == "CONSTANT":                               # both hold each key: the same
            assert ours_vs_blender < 1e-5
        elif kind == "LINEAR":                               # Blender: nlerp of the keys; glTF: slerp
            assert np.max(np.abs(blender - nlerp_angle(name, joint, t))) < 1e-4   # Blender computes in float32
        else:                                                # Blender: its Bézier handles, normalised
            assert np.max(np.abs(blender - bezier_angle(name, joint, t))) < 1e-4
        assert ours_vs_spec < 1e-3 and ours_vs_blender <= STATED[(name, joint)]


# Blender's evaluation against the import's bake (degrees), as docs/blender.md states them: the largest
# difference of each joint; its cause in the comment.
STATED = {
    ("show", "base"): 0.32,          # auto-clamped handles, uneven key spacing: not 1/3 of the interval
    ("show", "shoulder"): 3.8,       # free handles of other lengths than 1/3 (glTF keeps their slopes only)
    ("show", "elbow"): 0.5,          # auto-clamped, uneven spacing
    ("show", "wrist_pitch"): 1.3e-4,  # auto-clamped, even spacing: handles at 1/3; the exporter's tangents
    ("show", "wrist_roll"): 0.44,    # linear, 70° in one segment: nlerp against slerp
    ("show", "gripper"): 1e-5,       # constant: the same
    ("corners", "base"): 1.9e-4,     # auto-clamped, even spacing
    ("corners", "shoulder"): 0.037,  # free handles at 1/3: only the exporter's normalised tangents differ
    ("corners", "elbow"): 0.44,      # linear, 70° in one segment: nlerp against slerp
    ("corners", "wrist_pitch"): 2.4e-4,  # auto-clamped, two keys
    ("corners", "wrist_roll"): 1e-5,     # no motion
    ("corners", "gripper"): 1e-5,        # constant
}


def test_the_stated_differences_from_blender_are_the_measured_ones(imported):
    name, done, motion = imported
    for joint in motion.joints:
        t, blender = blender_angle(name, joint)
        measured = float(np.max(np.abs(motion.sample(t)[:, motion.joints.index(joint)] - blender)))
        assert measured <= STATED[(name, joint)], (joint, measured)
        assert measured >= 0.5 * STATED[(name, joint)] or STATED[(name, joint)] <= 1e-5, (joint, measured)


def nlerp_angle(name: str, joint: str, t: np.ndarray) -> np.ndarray:
    """What Blender does with LINEAR quaternion F-curves: lerp each component, then normalise."""
    keys = POSE["actions"][name]["fcurves"][joint]
    frames = np.array([k[0] for k in keys[0]])
    q = np.column_stack([np.interp(t * FPS, frames, [k[1] for k in keys[c]]) for c in range(4)])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.degrees(np.unwrap(Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_rotvec() @ AXES[joint]))


def bezier_angle(name: str, joint: str, t: np.ndarray) -> np.ndarray:
    """Blender's Bézier F-curves of the quaternion's components at times t (the curve x(u) = frame solved
    by bisection), normalised."""
    keys = POSE["actions"][name]["fcurves"][joint]
    q = np.column_stack([[_bezier(keys[c], f) for f in t * FPS] for c in range(4)])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.degrees(np.unwrap(Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_rotvec() @ AXES[joint]))


def _bezier(keys, frame: float) -> float:
    frames = [k[0] for k in keys]
    i = min(max(np.searchsorted(frames, frame, side="right") - 1, 0), len(keys) - 2)
    (x0, y0, _, _, hx0, hy0, _), (x1, y1, gx1, gy1, _, _, _) = keys[i], keys[i + 1]
    lo, hi = 0.0, 1.0
    cubic = lambda p0, p1, p2, p3, u: ((1 - u)**3 * p0 + 3 * u * (1 - u)**2 * p1   # noqa: E731
                                       + 3 * u**2 * (1 - u) * p2 + u**3 * p3)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cubic(x0, hx0, gx1, x1, mid) < frame else (lo, mid)
    return cubic(y0, hy0, gy1, y1, 0.5 * (lo + hi))


def test_the_exporter_writes_each_tangent_from_the_normalised_quaternion_one_frame_along_the_handle():
    """Why a Bézier with handles at exactly 1/3 still differs from glTF's curve (corners' shoulder)."""
    gltf = pygltflib.GLTF2.load(str(GLB))
    anim = next(a for a in gltf.animations if a.name == "corners")
    node = [n.name for n in gltf.nodes].index("shoulder")
    channel = next(c for c in anim.channels if c.target.node == node)
    out = accessor(gltf, anim.samplers[channel.sampler].output)
    keys = POSE["actions"]["corners"]["fcurves"]["shoulder"]
    for k in range(1, len(keys[0]) - 1):
        value = np.array([keys[c][k][1] for c in range(4)])
        ahead = np.array([keys[c][k][1] + (keys[c][k][5] - keys[c][k][1]) / (keys[c][k][4] - keys[c][k][0])
                          for c in range(4)])
        tangent = FPS * (ahead / np.linalg.norm(ahead) - value)         # w, x, y, z
        np.testing.assert_allclose(out[3 * k + 2], tangent[[1, 2, 3, 0]], atol=1e-5)


# -- the commands -------------------------------------------------------------------------------------------

def test_the_show_action_passes_check_on_the_bundled_arm_and_plays(capsys, tmp_path):
    assert main(["check", str(GLB), "--map", str(MAP), "--animation", "show", "--robot", "arm"]) == 0
    assert "ok on arm" in capsys.readouterr().out
    telemetry = tmp_path / "t.csv"
    code = main(["play", str(GLB), "--map", str(MAP), "--animation", "show", "--fast", "--telemetry", str(telemetry)])
    assert code == 0, capsys.readouterr().err
    header = telemetry.read_text().splitlines()[0].split(",")
    shoulder = np.loadtxt(telemetry, delimiter=",", skiprows=1, usecols=header.index("shoulder.meas"))
    motion = compile_animation(load_gltf_animation(GLB, MAP, "show"))
    assert len(shoulder) >= 100 * motion.duration
    assert np.max(shoulder) > 30                     # it moved: the shoulder goes up to 35°


def test_check_reports_the_corners_action_at_its_keys(capsys):
    assert main(["check", str(GLB), "--map", str(MAP), "--animation", "corners", "--robot", "arm"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert any("joint 'shoulder': velocity jumps" in line and "the key's tangent is broken on purpose" in line
               and "`ease: {shoulder: in_out}` on this key removes it in the file `servotween import` writes" in line
               for line in out)
    assert any("joint 'elbow': velocity jumps" in line for line in out)
    assert any("joint 'gripper': position jumps by -30 deg at t = 3.333 s" in line for line in out)


def test_import_writes_the_animation_that_play_reads(capsys, tmp_path):
    out = tmp_path / "show.yaml"
    assert main(["import", str(GLB), "--map", str(MAP), "--animation", "show", "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith(f"{out}: wrote 'show': 6 joints, ")
    assert "servotween: shoulder: node 'shoulder' rotation about [0, 0, -1], CUBICSPLINE → hermite" in captured.err
    written = load_animation(out)
    direct = load_gltf_animation(GLB, MAP, "show")
    assert written.keyframes == direct.keyframes and written.joints == direct.joints
    assert written.joint_interpolation == direct.joint_interpolation
    t = grid(compile_animation(direct))
    np.testing.assert_array_equal(compile_animation(written).sample(t), compile_animation(direct).sample(t))
    assert main(["import", str(GLB), "--map", str(MAP), "-o", str(out)]) == 2            # never overwritten
    assert "--force" in capsys.readouterr().err


def test_the_rig_is_the_bundled_arm_standing_up():
    """make.py's bones turn about the bundled arm's joint axes: base and wrist_roll about the bone (Y), the
    pitch joints about the bone's −Z (the world's Y for a bone standing up), the gripper about −X."""
    assert {b: a.tolist() for b, a in AXES.items()} == {
        "base": [0, 1, 0], "shoulder": [0, 0, -1], "elbow": [0, 0, -1], "wrist_pitch": [0, 0, -1],
        "wrist_roll": [0, 1, 0], "gripper": [-1, 0, 0]}
    assert math.isclose(POSE["fps"], 24) and POSE["blender"].startswith("3.4") and POSE["exporter"] == "3.4.50"
