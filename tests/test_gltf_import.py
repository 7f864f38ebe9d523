"""glTF import on small files written here with pygltflib: what each channel becomes (against Appendix C
evaluated independently with numpy and scipy), the map's fields, and every error as one line at its place."""

from __future__ import annotations

import math

import numpy as np
import pygltflib
import pytest
from scipy.interpolate import CubicHermiteSpline
from scipy.spatial.transform import Rotation, Slerp

from servotween.controller.cli.main import main
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.gltf import import_gltf, load_gltf_animation
from servotween.controller.errors import UserError

from _gltf import Track, axis_quat, write_gltf

T = np.array([0.0, 0.5, 1.25, 2.0])
NODES = ["Base", "Slider", "Arm", "Head", None]


def scene(tmp_path, tracks, name="move", buffer="glb", nodes=NODES):
    return write_gltf(tmp_path / "scene", nodes, {name: tracks}, buffer)


def mapping(tmp_path, text: str):
    path = tmp_path / "map.yaml"
    path.write_text(text)
    return path


def fails(fn, *fragments, line=None):
    with pytest.raises(UserError) as e:
        fn()
    message = str(e.value)
    assert "\n" not in message
    for f in fragments:
        assert f in message, message
    if line is not None:
        assert e.value.line == line, message
    return e.value


# -- translation and scale components: exact ---------------------------------------------------------------

@pytest.mark.parametrize("buffer", ["glb", "bin", "datauri"])
def test_a_cubicspline_translation_is_a_hermite_track_with_broken_tangents(tmp_path, buffer):
    v = np.array([[0, 0.01, 0], [0.03, 0, 0], [0.01, 0, 0], [0.02, 0, 0]])
    a = np.array([[0, 0, 0], [0.05, 0, 0], [-0.02, 0, 0], [0.01, 0, 0]])       # per second
    b = np.array([[0.02, 0, 0], [-0.04, 0, 0], [0.03, 0, 0], [0, 0, 0]])
    path = scene(tmp_path, [Track(1, "translation", "CUBICSPLINE", T, v, a, b)], buffer=buffer)
    anim = load_gltf_animation(path, mapping(tmp_path, "joints:\n  slide: {node: Slider, translation: x}\n"))
    tangents = [k.tangent["slide"] for k in anim.keyframes]
    assert [type(m) for m in tangents] == [float, tuple, tuple, float]          # broken inside, one slope at the ends
    assert np.array([tangents[0], *tangents[1], *tangents[2], tangents[3]]) == pytest.approx(
        [0.02, 0.05, -0.04, -0.02, 0.03, 0.01], abs=1e-8)                          # float32 in the file
    t = np.linspace(0, 2, 2001)
    oracle = np.concatenate([[CubicHermiteSpline(T[k:k + 2], v[k:k + 2, 0], [b[k, 0], a[k + 1, 0]])(tt)
                              for tt in t if T[k] <= tt < T[k + 1] or (k == 2 and tt == 2)] for k in range(3)])
    np.testing.assert_allclose(compile_animation(anim).sample(t)[:, 0], oracle, atol=1e-9)


def test_step_and_linear_components_are_step_and_linear_tracks(tmp_path):
    v = np.array([[1.0, 2, 3], [1.5, 2, 3], [0.5, 2, 3], [1, 2, 3]])
    path = scene(tmp_path, [Track(1, "translation", "STEP", T, v), Track(0, "scale", "LINEAR", T, v)])
    anim = load_gltf_animation(path, mapping(tmp_path, """joints:
  slide: {node: Slider, translation: x}
  grip: {node: Base, scaling: x, scale: 10, offset: -5, direction: -1}
"""))
    assert anim.joint_interpolation["slide"].name == "step" and anim.joint_interpolation["grip"].name == "linear"
    motion = compile_animation(anim)
    assert motion.sample(0.49)[0] == 1.0 and motion.sample(0.5)[0] == 1.5 and motion.sample(1.3)[0] == 0.5
    t = np.linspace(0, 2, 101)
    np.testing.assert_allclose(motion.sample(t)[:, 1], -(10 * np.interp(t, T, v[:, 0])) - 5, atol=1e-9)


# -- a hinge: the angle about the axis ------------------------------------------------------------------------

def test_linear_rotation_takes_slerps_short_way_and_keeps_counting_past_180(tmp_path):
    angles = np.radians([170, -170, -10, 120])          # steps of +20° (across ±180°), +160°, +130°
    axis = [0, 0.6, 0.8]
    path = scene(tmp_path, [Track(2, "rotation", "LINEAR", T, axis_quat(axis, angles))])
    anim = load_gltf_animation(path, mapping(tmp_path, "joints:\n  arm: {node: Arm, axis: [0, 3, 4]}\n"))
    keys = [k.pose["arm"] for k in anim.keyframes]
    assert keys == pytest.approx([170, 190, 350, 480])
    t = np.linspace(0, 2, 401)
    truth = Slerp(T, Rotation.from_quat(axis_quat(axis, angles)))(t).as_rotvec() @ np.array(axis) / np.linalg.norm(axis)
    np.testing.assert_allclose(np.radians(compile_animation(anim).sample(t)[:, 0]) % (2 * np.pi),
                               np.unwrap(truth) % (2 * np.pi), atol=1e-6)      # float32 quaternions in the file


def test_cubicspline_rotation_stays_within_the_tolerance_and_keeps_its_keys(tmp_path):
    angles = np.radians([0, 100, -40, 30])
    q = axis_quat([1, 0, 0], angles)
    rate = np.radians([0, 50, -80, 0])[:, None]
    dq = np.column_stack([np.cos(angles / 2)[:, None] / 2 * [1, 0, 0], -np.sin(angles / 2) / 2]) * rate
    dq[2] *= 1.5                           # arrive and leave at different rates: a broken tangent
    path = scene(tmp_path, [Track(2, "rotation", "CUBICSPLINE", T, q, dq, dq * [[1], [1], [0.5], [1]])])
    for tolerance in (5e-4, 0.05):
        done = import_gltf(path, mapping(tmp_path, f"tolerance: {tolerance}\njoints:\n  arm: {{node: Arm, axis: [1, 0, 0]}}\n"))
        motion = compile_animation(done.animation)
        times = [k.t for k in done.animation.keyframes]
        assert set(np.round(T, 9)) <= set(np.round(times, 9))
        t = np.linspace(0, 2, 4001)
        s, k = _segments(t)
        d = (T[k + 1] - T[k])[:, None]
        a, b = dq, dq * [[1], [1], [0.5], [1]]
        p = ((2 * s**3 - 3 * s**2 + 1) * q[k] + d * (s**3 - 2 * s**2 + s) * b[k] + (-2 * s**3 + 3 * s**2) * q[k + 1]
             + d * (s**3 - s**2) * a[k + 1])
        truth = np.degrees(np.unwrap(Rotation.from_quat(p / np.linalg.norm(p, axis=1, keepdims=True)).as_rotvec()[:, 0]))
        assert np.max(np.abs(motion.sample(t)[:, 0] - truth)) <= 1.05 * tolerance
        assert f"(bound {tolerance:g}°)" in done.report[0]
    key = done.animation.keyframes[times.index(1.25)]
    assert isinstance(key.tangent["arm"], tuple)                         # the broken tangent is kept


def _segments(t):
    k = np.clip(np.searchsorted(T, t, side="right") - 1, 0, T.size - 2)
    return ((t - T[k]) / (T[k + 1] - T[k]))[:, None], k


def test_a_rotation_off_the_axis_is_warned_about_and_only_its_angle_about_the_axis_kept(tmp_path):
    q = (Rotation.from_rotvec(np.column_stack([np.radians([0, 30, 60, 0]), np.zeros(4), np.zeros(4)]))
         * Rotation.from_rotvec([0, np.radians(3), 0])).as_quat()
    path = scene(tmp_path, [Track(2, "rotation", "STEP", T, q)])
    m = mapping(tmp_path, "units: rad\njoints:\n  arm: {node: Arm, axis: [1, 0, 0]}\n")
    done = import_gltf(path, m)
    assert len(done.notes) == 1 and done.notes[0].startswith(f"{m}:3: joint 'arm': node 'Arm' turns off the axis")
    assert "by up to 3°" in done.notes[0] and "only its angle about the axis is kept" in done.notes[0]
    assert "off the axis by up to 3°" in done.report[0]
    assert compile_animation(done.animation).warnings[0] == done.notes[0]
    twist = [k.pose["arm"] for k in done.animation.keyframes]
    assert twist == pytest.approx(2 * np.arctan2(q[:, 0], q[:, 3]))


# -- three joints from one node -----------------------------------------------------------------------------

EULER = "rotations:\n  head: {node: Head, joints: [yaw, pitch, roll], order: ZYX}\n"


def test_a_linear_rotation_becomes_a_slerp_rotation_channel(tmp_path):
    r = Rotation.from_euler("ZYX", np.radians([[0, 0, 0], [40, 10, -5], [-20, 30, 10], [0, 0, 0]]))
    anim = load_gltf_animation(scene(tmp_path, [Track(3, "rotation", "LINEAR", T, r.as_quat())]), mapping(tmp_path, EULER))
    (channel,) = anim.rotations
    assert channel.joints == ("yaw", "pitch", "roll") and channel.interpolation == "slerp"
    t = np.linspace(0, 2, 201)
    truth = np.degrees(Slerp(T, r)(t).as_euler("ZYX"))
    np.testing.assert_allclose(compile_animation(anim).sample(t), truth, atol=1e-6)


@pytest.mark.parametrize("method", ["STEP", "CUBICSPLINE"])
def test_step_and_cubic_rotations_become_euler_angle_tracks(tmp_path, method):
    r = Rotation.from_euler("ZYX", np.radians([[0, 0, 0], [40, 10, -5], [-20, 30, 10], [0, 0, 0]]))
    q = r.as_quat()
    zero = np.zeros_like(q)
    track = Track(3, "rotation", method, T, q, zero, zero) if method == "CUBICSPLINE" else Track(3, "rotation", method, T, q)
    anim = load_gltf_animation(scene(tmp_path, [track]), mapping(tmp_path, EULER))
    assert anim.rotations == () and anim.joints == ("yaw", "pitch", "roll")
    t = np.linspace(0, 2, 801)
    s, k = _segments(t)
    if method == "STEP":
        truth = r[np.searchsorted(T, t, side="right") - 1].as_euler("ZYX")
        tolerance = 1e-5                   # the file's float32 quaternions
    else:
        p = (2 * s**3 - 3 * s**2 + 1) * q[k] + (-2 * s**3 + 3 * s**2) * q[k + 1]
        truth = Rotation.from_quat(p).as_euler("ZYX")
        tolerance = 1.05 * 5e-4
    assert np.max(np.abs(compile_animation(anim).sample(t) - np.degrees(truth))) <= tolerance


# -- what servotween's rules change, said ---------------------------------------------------------------------

def test_a_track_that_starts_after_the_others_is_noted_where_it_leaves_at_rest(tmp_path):
    later = np.array([0.5, 1.25, 2.0])
    v = np.array([[0.0, 0, 0], [0.02, 0, 0], [0.01, 0, 0]])
    path = scene(tmp_path, [Track(1, "translation", "LINEAR", later, v),
                            Track(2, "rotation", "LINEAR", T, axis_quat([1, 0, 0], np.radians([0, 10, 20, 30])))])
    done = import_gltf(path, mapping(tmp_path, "joints:\n  slide: {node: Slider, translation: x}\n"
                                               "  arm: {node: Arm, axis: [1, 0, 0]}\n"))
    (note,) = done.notes
    assert "joint 'slide': its first key (t = 0.5 s) is next to a hold, so it leaves it at rest" in note
    assert "where the glTF curve moves at 0.02667 per second" in note


def test_normalised_short_rotations_are_read(tmp_path):
    q = axis_quat([0, 0, 1], np.radians([0, 45, 90, 45]))
    anim = load_gltf_animation(scene(tmp_path, [Track(2, "rotation", "STEP", T, q, component=pygltflib.SHORT)]),
                               mapping(tmp_path, "joints:\n  arm: {node: Arm, axis: [0, 0, 1]}\n"))
    assert [k.pose["arm"] for k in anim.keyframes] == pytest.approx([0, 45, 90, 45], abs=0.01)


def test_unmapped_channels_are_listed_in_the_report(tmp_path):
    path = scene(tmp_path, [Track(2, "rotation", "STEP", T, axis_quat([0, 0, 1], T)),
                            Track(1, "translation", "STEP", T, np.zeros((4, 3)))])
    done = import_gltf(path, mapping(tmp_path, "joints:\n  arm: {node: Arm, axis: [0, 0, 1]}\n"))
    assert done.report[-1] == "not mapped (left out): 'Slider' translation"


# -- the map's errors: one line at the map's line -------------------------------------------------------------

@pytest.mark.parametrize("text, line, fragments", [
    ("joints:\n  arm: {node: Amr, axis: [1, 0, 0]}\n", 2,
     ["joints.arm.node: no node named 'Amr' in", "(did you mean 'Arm'?); its nodes: 'Base', 'Slider', 'Arm', 'Head'"]),
    ("joints:\n  arm: {node: 7, axis: [1, 0, 0]}\n", 2, ["no node #7: the file has 5 nodes (#0 to #4)"]),
    ("joints:\n  arm: {node: Arm, axis: [0, 0, 0]}\n", 2, ["joints.arm.axis: the axis [0.0, 0.0, 0.0] has zero length"]),
    ("joints:\n  arm: {node: Arm, axis: [0, 1]}\n", 2, ["expected an axis [x, y, z] in the node's local frame"]),
    ("joints:\n  arm: {node: Arm}\n", 2, ["expected exactly one of axis: [x, y, z] (a hinge), translation: x|y|z"]),
    ("joints:\n  arm: {node: Arm, axis: [1, 0, 0], translation: x}\n", 2, ["got axis and translation"]),
    ("joints:\n  arm: {node: Slider, translation: w}\n", 2, ["unknown translation component 'w'"]),
    ("joints:\n  arm: {node: Arm, axis: [1, 0, 0], direction: 2}\n", 2, ["joints.arm.direction: expected 1 or -1"]),
    ("joints:\n  arm: {node: Arm, axis: [1, 0, 0], scale: 0}\n", 2, ["joints.arm.scale: expected a number > 0"]),
    ("joints:\n  arm: {node: Arm, axes: [1, 0, 0]}\n", 2, ["unknown field 'axes' (did you mean 'axis'?)"]),
    ("joints:\n  arm: {node: Arm, axis: [1, 0, 0]}\nrotations:\n  h: {node: Head, joints: [arm, b, c], order: ZYX}\n",
     4, ["joint 'arm' is mapped twice (first at line 2)"]),
    ("rotations:\n  h: {node: Head, joints: [a, b], order: ZYX}\n", 2, ["expected a list of 3 joint names, got 2"]),
    ("rotations:\n  h: {node: Head, joints: [a, b, c], order: ZZX}\n", 2, ["expected an Euler sequence"]),
    ("tolerance: 0\njoints:\n  arm: {node: Arm, axis: [1, 0, 0]}\n", 1, ["tolerance: expected a number > 0"]),
    ("joints:\n  arm: {node: Slider, axis: [1, 0, 0]}\n", 2,
     ["joints.arm: node 'Slider' has no rotation channel in animation 'move' (which animates its translation); "
      "the nodes it animates: 'Arm', 'Slider'"]),
    ("units: grad\njoints: {}\n", 1, ["unknown units 'grad'"]),
])
def test_map_errors_are_located(tmp_path, text, line, fragments):
    path = scene(tmp_path, [Track(2, "rotation", "STEP", T, axis_quat([0, 0, 1], T)),
                            Track(1, "translation", "STEP", T, np.zeros((4, 3)))])
    m = mapping(tmp_path, text)
    e = fails(lambda: load_gltf_animation(path, m), *fragments, line=line)
    assert e.file == str(m)


def test_a_name_two_nodes_share_needs_the_index(tmp_path):
    path = scene(tmp_path, [Track(0, "rotation", "STEP", T, axis_quat([0, 0, 1], T))], nodes=["Bone", "Bone"])
    fails(lambda: load_gltf_animation(path, mapping(tmp_path, "joints:\n  a: {node: Bone, axis: [0, 0, 1]}\n")),
          "2 nodes are named 'Bone' (#0, #1); name one by its index (node: N)", line=2)
    anim = load_gltf_animation(path, mapping(tmp_path, "joints:\n  a: {node: 0, axis: [0, 0, 1]}\n"))
    assert anim.joints == ("a",)


# -- the glTF's errors: one line naming the file -------------------------------------------------------------

def test_gltf_errors_name_the_file_and_what_was_expected(tmp_path):
    m = mapping(tmp_path, "joints:\n  arm: {node: Arm, axis: [0, 0, 1]}\n")
    good = scene(tmp_path, [Track(2, "rotation", "STEP", T, axis_quat([0, 0, 1], T))])
    fails(lambda: load_gltf_animation(good, m, "mvoe"), f"{good}: no animation named 'mvoe' (did you mean 'move'?)")
    empty = write_gltf(tmp_path / "empty", NODES, {})
    fails(lambda: load_gltf_animation(empty, m), f"{empty}: the file has no animations")
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"not a glb at all")
    fails(lambda: load_gltf_animation(bad, m), f"{bad}: not a glTF 2.0 file")
    fails(lambda: load_gltf_animation(tmp_path / "none.glb", m), "none.glb: no such file")
    gltf = pygltflib.GLTF2.load(str(good))
    gltf.animations[0].samplers[0].output = gltf.animations[0].samplers[0].input    # SCALAR times as values
    gltf.save_binary(str(tmp_path / "mismatch.glb"))
    fails(lambda: load_gltf_animation(tmp_path / "mismatch.glb", m),
          "animations[0] ('move') channels[0] (node 'Arm', rotation): samplers[0]: output accessor 0: type SCALAR; "
          "expected VEC4")
    gltf = pygltflib.GLTF2.load(str(good))
    gltf.accessors[1].count = 3
    gltf.save_binary(str(tmp_path / "count.glb"))
    fails(lambda: load_gltf_animation(tmp_path / "count.glb", m),
          "accessor count mismatch: the input has 4 keys, the output 3 values; expected 4")
    gltf.accessors[1].count = 4
    gltf.animations[0].channels[0].target.path = "pointer"
    gltf.save_binary(str(tmp_path / "path.glb"))
    fails(lambda: load_gltf_animation(tmp_path / "path.glb", m), "unsupported target path 'pointer'")
    split = scene(tmp_path, [Track(2, "rotation", "STEP", T, axis_quat([0, 0, 1], T))], buffer="bin")
    split.with_suffix(".bin").unlink()
    fails(lambda: load_gltf_animation(split, m), "cannot read buffer 0 (looked for", "keep the .bin beside the .gltf")


def test_the_commands_take_a_gltf_only_with_a_map(tmp_path, capsys):
    path = scene(tmp_path, [Track(2, "rotation", "LINEAR", T, axis_quat([0, 0, 1], np.radians([0, 10, 20, 10])))])
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"servotween: {path}: a glTF scene needs --map MAP.yaml, which names the node (and axis) that " \
                  "drives each joint; see docs/blender.md"
    m = mapping(tmp_path, "joints:\n  base: {node: Arm, axis: [0, 0, 1]}\n")
    anim = tmp_path / "a.yaml"
    anim.write_text("keyframes:\n  - {t: 0, pose: {base: 0}}\n")
    assert main(["bake", str(anim), "--map", str(m)]) == 2
    assert "--map is for a glTF scene (.gltf or .glb); this is an animation file" in capsys.readouterr().err
    assert main(["check", str(path), "--map", str(m), "--robot", "arm", "--fix", "-o", str(tmp_path / "o.yaml")]) == 2
    assert "check --fix rewrites an animation file: import the scene first" in capsys.readouterr().err
    assert main(["bake", str(path), "--map", str(m), "--rate", "2"]) == 0
    rows = np.array([line.split(",") for line in capsys.readouterr().out.splitlines()[1:]], float)
    np.testing.assert_allclose(rows, [[0, 0], [0.5, 10], [1, 16.6666667], [1.5, 16.6666667], [2, 10]], atol=1e-6)
    png = tmp_path / "p.png"
    assert main(["preview", str(path), "--map", str(m), "-o", str(png)]) == 0 and png.stat().st_size > 1000


def test_import_without_output_writes_to_standard_output(tmp_path, capsys):
    path = scene(tmp_path, [Track(2, "rotation", "STEP", T, axis_quat([0, 0, 1], np.radians([0, 10, 20, 10])))])
    assert main(["import", str(path), "--map", str(mapping(tmp_path, "joints:\n  base: {node: Arm, axis: [0, 0, 1]}\n"))]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[1:4] == ['name: "move"', "units: deg", "joints:"]
    assert "  - {t: 0.5, pose: {base: 9.999999971}}" in out                   # 10° through a float32 quaternion
    assert math.isclose(float(out.split("t: 2.0, pose: {base: ")[1].split("}")[0]), 10.0, abs_tol=1e-6)


def test_a_channel_of_one_key_holds_it(tmp_path):
    one = np.array([0.5])
    q = axis_quat([0, 0, 1], np.radians([30]))
    path = scene(tmp_path, [Track(2, "rotation", "CUBICSPLINE", one, q, np.zeros((1, 4)), np.zeros((1, 4))),
                            Track(3, "rotation", "CUBICSPLINE", one, q, np.zeros((1, 4)), np.zeros((1, 4))),
                            Track(1, "translation", "CUBICSPLINE", one, np.full((1, 3), 0.1), np.zeros((1, 3)),
                                  np.zeros((1, 3)))])
    anim = load_gltf_animation(path, mapping(tmp_path, "joints:\n  arm: {node: Arm, axis: [0, 0, 1]}\n"
                                                       "  slide: {node: Slider, translation: x}\n" + EULER))
    (key,) = anim.keyframes
    assert key.t == 0.5 and key.pose == pytest.approx({"arm": 30, "slide": 0.1, "yaw": 30, "pitch": 0, "roll": 0})
    assert compile_animation(anim).sample(0.5) == pytest.approx([30, 0.1, 30, 0, 0])


def test_an_empty_map_and_an_output_that_is_not_yaml_are_refused(tmp_path, capsys):
    path = scene(tmp_path, [Track(2, "rotation", "STEP", T, axis_quat([0, 0, 1], T))])
    fails(lambda: load_gltf_animation(path, mapping(tmp_path, "joints: {}\n")), "the map drives no joint", line=1)
    m = mapping(tmp_path, "joints:\n  base: {node: Arm, axis: [0, 0, 1]}\n")
    assert main(["import", str(path), "--map", str(m), "-o", str(tmp_path / "a.json")]) == 2
    assert "expected a .yaml file name: import writes an animation file in YAML" in capsys.readouterr().err


def test_a_turn_too_fast_to_follow_is_warned_about_with_the_distance_it_keeps(tmp_path):
    """Componentwise Hermite between q and nearly −q passes close to zero: the angle spins a whole turn in
    about a millisecond, which keys 10⁻⁴ s apart cannot follow within the tolerance."""
    q = np.array([[0, 0, 0.001, 1], [0, 0, 0.001, -1]]) / math.hypot(0.001, 1)
    path = scene(tmp_path, [Track(2, "rotation", "CUBICSPLINE", np.array([0.0, 1.0]), q, np.zeros((2, 4)),
                                  np.zeros((2, 4)))])
    done = import_gltf(path, mapping(tmp_path, "joints:\n  arm: {node: Arm, axis: [0, 0, 1]}\n"))
    (note,) = done.notes
    assert note.startswith(f"{path}: joint 'arm': its curve turns too fast between keys to follow within 0.0005°")
    stays = float(note.rsplit("within ", 1)[1].rstrip("°"))
    t = np.linspace(0, 1, 200001)
    p = (2 * t**3 - 3 * t**2 + 1)[:, None] * q[0] + (-2 * t**3 + 3 * t**2)[:, None] * q[1]
    truth = np.degrees(np.unwrap(2 * np.arctan2(p[:, 2], p[:, 3])))
    ours = compile_animation(done.animation).sample(t)[:, 0]
    assert abs(truth[-1] - truth[0]) == pytest.approx(360, abs=0.5)            # a whole turn, followed
    assert abs(ours[-1] - truth[-1]) < 1e-6 and stays < 0.05
    assert np.max(np.abs(ours - truth)) <= 1.1 * stays
