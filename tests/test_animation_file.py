"""The animation file: every validation rule names the right line and field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import _documents
from servotween.controller.document.animation import (
    DEFAULT_EASE_CURVE, DEFAULT_METHOD, Ease, MethodSpec, load_animation)
from servotween.controller.errors import UserError

DATA = Path(__file__).parent / "data"


def write(tmp_path, text: str, name: str = "anim.yaml") -> Path:
    return _documents.write(tmp_path, text, name)


def fails(tmp_path, text: str, line: int, *fragments: str) -> UserError:
    """Loading ``text`` raises a one-line UserError at ``line`` whose message has every fragment."""
    return _documents.fails_to_load(load_animation, write(tmp_path, text), line, *fragments)


KEYS = """keyframes:
  - t: 0
    pose: {a: 0, b: 1}
  - t: 1
    pose: {a: 2, b: 3}
"""


# -- the format's example and the model ----------------------------------------------------------------

def test_spec_example_loads():
    anim = load_animation(DATA / "example_wave.yaml")
    assert anim.name == "wave" and anim.units == "deg"
    assert anim.interpolation == MethodSpec("pchip") and anim.interpolation.line == 3
    assert anim.joints == ("base", "shoulder", "elbow", "neck_yaw", "neck_pitch", "neck_roll")
    assert anim.track_joints == ("base", "shoulder", "elbow")
    k0, k1, k2 = anim.keyframes
    assert (k0.t, k0.pose, k0.line) == (0.0, {"base": 0, "shoulder": 10, "elbow": -20}, 6)
    assert k1.pose == {"base": 45} and k1.ease == {"base": Ease("in_out", DEFAULT_EASE_CURVE)}
    assert k2.interpolation == {"elbow": MethodSpec("linear")} and k2.tangent == {"shoulder": 0.0}
    (head,) = anim.rotations
    assert head.name == "head" and head.order == "ZYX" and head.interpolation == "slerp"
    assert head.joints == ("neck_yaw", "neck_pitch", "neck_roll")
    assert head.keys[0].quat == (1.0, 0.0, 0.0, 0.0) and head.keys[0].euler is None
    assert head.keys[1].euler == (30.0, 10.0, 0.0) and head.keys[1].quat is None
    assert head.keys[1].line == 22
    assert anim.duration == 3.0


def test_tracks_resolve_precedence(tmp_path):
    anim = load_animation(write(tmp_path, """
interpolation: {method: cardinal, tension: 0.5}
joints: {a: {interpolation: linear}, b: {}, c: }
keyframes:
  - {t: 0, pose: {a: 0, b: 0, c: 0}}
  - {t: 1, pose: {a: 1, b: 1}, interpolation: step, tangent: {b: 2}}
  - {t: 2, pose: {a: 0, b: 0, c: 1}, interpolation: {a: hermite}}
  - {t: 3, pose: {a: 1, b: 1, c: 0}}
"""))
    a, b, c = anim.tracks()
    cardinal = MethodSpec("cardinal", {"tension": 0.5})
    assert a.method == MethodSpec("linear") and b.method == cardinal and anim.method("c") == cardinal
    assert a.segments == (MethodSpec("linear"), MethodSpec("step"), MethodSpec("hermite"))
    assert b.segments == (cardinal, MethodSpec("step"), cardinal)
    assert c.times == (0.0, 2.0, 3.0) and c.values == (0.0, 1.0, 0.0) and c.segments == (cardinal, cardinal)
    assert b.tangents == (None, 2.0, None, None)
    assert [k.line for k in c.keys] == [5, 7, 8]
    assert anim.joint_interpolation == {"a": MethodSpec("linear")}


def test_defaults(tmp_path):
    anim = load_animation(write(tmp_path, KEYS))
    assert anim.name == "anim" and anim.units == "deg"
    assert anim.interpolation.name == DEFAULT_METHOD == "pchip"
    assert anim.joints == ("a", "b") and anim.rotations == ()


def test_method_options_filled_with_defaults(tmp_path):
    anim = load_animation(write(tmp_path, "interpolation: kochanek_bartels\n" + KEYS))
    assert anim.interpolation.options == {"tension": 0.0, "continuity": 0.0, "bias": 0.0}
    anim = load_animation(write(tmp_path, "interpolation: {method: cubic_spline, boundary: clamped}\n" + KEYS))
    assert anim.interpolation.options == {"boundary": "clamped"}
    anim = load_animation(write(tmp_path, "interpolation: polynomial\n" + KEYS))
    assert anim.interpolation.options == {"solver": "barycentric"}
    assert hash(anim.interpolation) == hash(MethodSpec("polynomial", {"solver": "barycentric"}))


def test_order_of_first_appearance(tmp_path):
    anim = load_animation(write(tmp_path, """keyframes:
  - {t: 0, pose: {c: 0}}
  - {t: 1, pose: {a: 0, c: 1}}
  - {t: 2, pose: {b: 0}}
"""))
    assert anim.joints == ("c", "a", "b")


def test_json_equals_yaml(tmp_path):
    yaml_anim = load_animation(DATA / "example_wave.yaml")
    doc = {
        "name": "wave", "units": "deg", "interpolation": "pchip", "joints": ["base", "shoulder", "elbow"],
        "keyframes": [
            {"t": 0.0, "pose": {"base": 0, "shoulder": 10, "elbow": -20}},
            {"t": 1.5, "pose": {"base": 45}, "ease": "in_out"},
            {"t": 3.0, "pose": {"base": 0, "shoulder": 30, "elbow": 10}, "interpolation": {"elbow": "linear"},
             "tangent": {"shoulder": 0}},
        ],
        "rotations": {"head": {"joints": ["neck_yaw", "neck_pitch", "neck_roll"], "order": "ZYX",
                               "interpolation": "slerp",
                               "keys": [{"t": 0.0, "quat": [1, 0, 0, 0]}, {"t": 2.0, "euler": [30, 10, 0]}]}},
    }
    text = json.dumps(doc, indent="\t")
    json_anim = load_animation(write(tmp_path, text, "wave.json"))
    assert json_anim.keyframes == yaml_anim.keyframes and json_anim.rotations == yaml_anim.rotations
    assert json_anim.joints == yaml_anim.joints
    lines = text.splitlines()
    third = json_anim.keyframes[2]
    assert lines[third.line - 1][third.column - 1] == "{" and '"t": 3.0' in lines[third.line]


def test_json_error_names_line(tmp_path):
    path = write(tmp_path, '{"keyframes": [\n  {"t": 0, "pose": {"a": "x"}}\n]}', "bad.json")
    with pytest.raises(UserError) as info:
        load_animation(path)
    assert str(info.value) == f"{path}:2:26: keyframes[0].pose.a: expected a number, got 'x'"


# -- top level -------------------------------------------------------------------------------------

def test_unknown_top_level_field(tmp_path):
    fails(tmp_path, "name: x\nkeyframe: []\n", 2, "unknown top-level field 'keyframe'",
          "did you mean 'keyframes'")


def test_not_a_mapping(tmp_path):
    fails(tmp_path, "- 1\n- 2\n", 1, "expected a mapping, got a list")


def test_missing_keyframes(tmp_path):
    fails(tmp_path, "name: x\n", 1, "missing required field 'keyframes'")


def test_empty_keyframes(tmp_path):
    fails(tmp_path, "keyframes: []\n", 1, "keyframes: expected a list of at least 1 item, got 0")


def test_bad_units(tmp_path):
    fails(tmp_path, "units: degree\n" + KEYS, 1, "units: unknown units 'degree'", "did you mean 'deg'")


def test_bad_name(tmp_path):
    fails(tmp_path, "name: 12\n" + KEYS, 1, "name: expected a non-empty string, got 12")


# -- methods ---------------------------------------------------------------------------------------

def test_unknown_method_suggests(tmp_path):
    e = fails(tmp_path, "interpolation: cubic_spine\n" + KEYS, 1)
    assert e.message.startswith("interpolation: unknown method 'cubic_spine' (did you mean 'cubic_spline'?); "
                                "expected one of: step, linear, polynomial")


def test_method_mapping_needs_method(tmp_path):
    fails(tmp_path, "interpolation: {tension: 0.5}\n" + KEYS, 1, "missing required field 'method'")


def test_method_wrong_type(tmp_path):
    fails(tmp_path, "interpolation: 3\n" + KEYS, 1, "expected a method name or a mapping")


def test_unknown_option(tmp_path):
    fails(tmp_path, "interpolation: {method: cardinal, tensoin: 0.5}\n" + KEYS, 1,
          "interpolation.tensoin: unknown option of cardinal 'tensoin'", "did you mean 'tension'")


def test_option_on_method_without_options(tmp_path):
    fails(tmp_path, "interpolation: {method: linear, tension: 0.5}\n" + KEYS, 1, "linear takes no options")


def test_option_out_of_range(tmp_path):
    fails(tmp_path, "interpolation: {method: kochanek_bartels, bias: 2}\n" + KEYS, 1,
          "interpolation.bias: expected a number <= 1, got 2")


def test_option_wrong_type(tmp_path):
    fails(tmp_path, "interpolation:\n  method: cardinal\n  tension: high\n" + KEYS, 3,
          "interpolation.tension: expected a number, got 'high'")


def test_option_bad_choice(tmp_path):
    fails(tmp_path, "interpolation: {method: cubic_spline, boundary: not_a_knot}\n" + KEYS, 1,
          "unknown boundary 'not_a_knot'", "did you mean 'not-a-knot'")


@pytest.mark.parametrize("method", ["cubic_spline", "polynomial", "{method: cubic_spline, boundary: natural}"])
def test_whole_track_method_on_key_for_all_joints(tmp_path, method):
    fails(tmp_path, KEYS + f"    interpolation: {method}\n", 6,
          "keyframes[1].interpolation", "whole-track method", "not on a key")


def test_whole_track_method_on_key_for_one_joint(tmp_path):
    fails(tmp_path, KEYS + "    interpolation: {b: polynomial}\n", 6,
          "keyframes[1].interpolation.b", "polynomial is a whole-track method")


def test_key_cannot_override_whole_track_track(tmp_path):
    fails(tmp_path, """interpolation: cubic_spline
keyframes:
  - t: 0
    pose: {a: 0}
    interpolation: linear
  - t: 1
    pose: {a: 1}
""", 5, "keyframes[0].interpolation", "joint 'a' uses cubic_spline (line 1)", "cannot override")


def test_key_cannot_override_joint_whole_track(tmp_path):
    fails(tmp_path, """joints:
  a: {interpolation: {method: polynomial, solver: vandermonde}}
keyframes:
  - t: 0
    pose: {a: 0}
    interpolation: {a: step}
  - t: 1
    pose: {a: 1}
""", 6, "keyframes[0].interpolation.a", "uses polynomial (line 2)")


def test_periodic_spline_needs_equal_ends(tmp_path):
    fails(tmp_path, """interpolation: {method: cubic_spline, boundary: periodic}
keyframes:
  - t: 0
    pose: {a: 0}
  - t: 1
    pose: {a: 5}
  - t: 2
    pose: {a: 1}
""", 8, "keyframes[2].pose.a", "periodic", "(0 at line 3), got 1")


def test_periodic_spline_with_equal_ends_loads(tmp_path):
    anim = load_animation(write(tmp_path, """interpolation: {method: cubic_spline, boundary: periodic}
keyframes: [{t: 0, pose: {a: 0}}, {t: 1, pose: {a: 5}}, {t: 2, pose: {a: 0}}]
"""))
    assert anim.tracks()[0].values == (0.0, 5.0, 0.0)


def test_key_interpolation_bad_type(tmp_path):
    fails(tmp_path, KEYS + "    interpolation: [linear]\n", 6,
          "keyframes[1].interpolation: expected a method for every joint")


# -- keyframes -------------------------------------------------------------------------------------

def test_keyframes_not_a_list(tmp_path):
    fails(tmp_path, "keyframes: {t: 0}\n", 1, "keyframes: expected a list, got a mapping")


def test_key_not_a_mapping(tmp_path):
    fails(tmp_path, "keyframes:\n  - 0\n", 2, "keyframes[0]: expected a mapping, got 0")


def test_unknown_key_field(tmp_path):
    fails(tmp_path, KEYS + "    eas: in\n", 6, "keyframes[1]: unknown field 'eas'", "did you mean 'ease'")


def test_missing_t(tmp_path):
    fails(tmp_path, "keyframes:\n  - pose: {a: 1}\n", 2, "keyframes[0]: missing required field 't'")


def test_missing_pose(tmp_path):
    fails(tmp_path, "keyframes:\n  - t: 0\n  - t: 1\n", 2, "missing required field 'pose'")


@pytest.mark.parametrize("value, fragment", [
    ("abc", "expected a number, got 'abc'"), (".nan", "expected a finite number"),
    (".inf", "expected a finite number"), ("-1", "expected a time from 0 to 1e+06 s, got -1"), ("2e6", "expected a time from 0 to 1e+06 s, got 2000000.0"), ("true", "expected a number, got true"),
])
def test_bad_time(tmp_path, value, fragment):
    fails(tmp_path, f"keyframes:\n  - t: 0\n    pose: {{a: 0}}\n  - t: {value}\n    pose: {{a: 1}}\n", 4,
          "keyframes[1].t: " + fragment)


def test_time_not_increasing_names_previous_key(tmp_path):
    fails(tmp_path, """keyframes:
  - t: 0
    pose: {a: 0}
  - t: 1.5
    pose: {a: 1}
  - t: 1.5
    pose: {a: 2}
""", 6, "keyframes[2].t: time 1.5 s is not after the previous key's 1.5 s (keyframes[1], line 4)")


@pytest.mark.parametrize("pose, fragment", [
    ("[1, 2]", "keyframes[0].pose: expected a mapping, got a list"),
    ("{}", "keyframes[0].pose: expected a mapping joint -> value with at least one joint"),
    ("{a: x}", "keyframes[0].pose.a: expected a number, got 'x'"),
    ("{a: .nan}", "keyframes[0].pose.a: expected a finite number, got nan"),
    ("{a: yes}", "keyframes[0].pose.a: expected a number, got true"),
    ("{a: null}", "keyframes[0].pose.a: expected a number, got null"),
    ("{1: 2}", "expected a name as key, got 1"),
])
def test_bad_pose(tmp_path, pose, fragment):
    fails(tmp_path, f"keyframes:\n  - t: 0\n    pose: {pose}\n", 3, fragment)


def test_ease_forms(tmp_path):
    anim = load_animation(write(tmp_path, KEYS.replace("pose: {a: 0, b: 1}", "pose: {a: 0, b: 1}\n    ease: out")
                                + "    ease: {type: in, curve: sine}\n"))
    assert anim.keyframes[0].ease == {"a": Ease("out", "min_jerk"), "b": Ease("out", "min_jerk")}
    assert anim.keyframes[1].ease == {"a": Ease("in", "sine"), "b": Ease("in", "sine")}
    assert anim.keyframes[1].ease["a"].line == 7


def test_per_joint_ease(tmp_path):
    anim = load_animation(write(tmp_path, KEYS + "    ease: {a: in_out, b: {type: out, curve: quad}}\n"))
    ease = anim.keyframes[1].ease
    assert ease == {"a": Ease("in_out", "min_jerk"), "b": Ease("out", "quad")}
    assert (ease["a"].line, ease["a"].column) == (6, 15)
    a, b = anim.tracks()
    assert a.eases == (None, Ease("in_out", "min_jerk")) and b.eases == (None, Ease("out", "quad"))
    only = load_animation(write(tmp_path, KEYS + "    ease: {b: in}\n"))
    assert only.keyframes[1].ease == {"b": Ease("in", "min_jerk")}
    assert only.tracks()[0].eases == (None, None)


@pytest.mark.parametrize("ease, fragment", [
    ("{a: in, c: out}", "keyframes[1].ease.c: 'c' is neither a joint this key poses (a, b) nor a field of an "
                        "ease (type, curve); a key's ease per joint"),
    ("{typ: in_out}", "'typ' is neither a joint this key poses (a, b) nor a field of an ease (type, curve) "
                      "(did you mean 'type'?)"),
    ("{type: in, a: out}", "keyframes[1].ease.a: an ease is either one for the key ({type: ..., curve: ...}) or "
                           "one per joint ({joint: ease, ...}), not both: 'a' is a joint, type a field of an ease"),
    ("{a: inn}", "keyframes[1].ease.a: unknown ease type 'inn' (did you mean 'in'?)"),
    ("{a: {type: in, curve: cubix}}", "keyframes[1].ease.a.curve: unknown ease curve 'cubix'"),
    ("{}", "keyframes[1].ease: expected one of in, out, in_out, a mapping {type: ..., curve: ...} or a "
           "mapping joint -> ease, got an empty mapping"),
])
def test_bad_per_joint_ease(tmp_path, ease, fragment):
    fails(tmp_path, KEYS + f"    ease: {ease}\n", 6, fragment)


@pytest.mark.parametrize("ease, fragment", [
    ("inout", "unknown ease type 'inout' (did you mean 'in_out'?)"),
    ("{type: in, curve: cubix}", "keyframes[1].ease.curve: unknown ease curve 'cubix'"),
    ("{curve: sine}", "keyframes[1].ease: missing required field 'type'"),
    ("{type: in, shape: sine}", "keyframes[1].ease: unknown field 'shape'"),
    ("3", "keyframes[1].ease: expected one of in, out, in_out"),
])
def test_bad_ease(tmp_path, ease, fragment):
    fails(tmp_path, KEYS + f"    ease: {ease}\n", 6, fragment)


def test_key_interpolation_for_unposed_joint(tmp_path):
    fails(tmp_path, KEYS + "    interpolation: {c: linear}\n", 6,
          "keyframes[1].interpolation.c: joint 'c' has no value in this key's pose")


def test_key_interpolation_unknown_method(tmp_path):
    fails(tmp_path, KEYS + "    interpolation: {a: lienar}\n", 6, "unknown method 'lienar'",
          "did you mean 'linear'")


def test_tangent_for_unposed_joint(tmp_path):
    fails(tmp_path, KEYS + "    tangent: {c: 0}\n", 6, "keyframes[1].tangent.c: joint 'c' has no value")


def test_tangent_not_a_number(tmp_path):
    fails(tmp_path, KEYS + "    tangent:\n      a: fast\n", 7,
          "keyframes[1].tangent.a: expected a slope (units/s) or a broken tangent [in, out], got 'fast'")


def test_broken_tangent_is_arriving_then_leaving(tmp_path):
    anim = load_animation(write(tmp_path, KEYS + "    tangent: {a: [2, -1.5], b: 4}\n"))
    assert anim.keyframes[1].tangent == {"a": (2.0, -1.5), "b": 4.0}
    assert anim.tracks()[0].tangents == (None, (2.0, -1.5))


@pytest.mark.parametrize("value, line, fragment", [
    ("[1, 2, 3]", 6, "keyframes[1].tangent.a: expected a slope (units/s) or a broken tangent [in, out], got 3 items"),
    ("[1]", 6, "got 1 items"),
    ("[1, .nan]", 6, "keyframes[1].tangent.a[1]: expected a finite number"),
    ("[1, fast]", 6, "keyframes[1].tangent.a[1]: expected a number, got 'fast'"),
    ("{in: 1, out: 2}", 6, "keyframes[1].tangent.a: expected a slope (units/s) or a broken tangent [in, out], got a mapping"),
])
def test_bad_broken_tangent(tmp_path, value, line, fragment):
    fails(tmp_path, KEYS + f"    tangent: {{a: {value}}}\n", line, fragment)


# -- joints ----------------------------------------------------------------------------------------

def test_joint_listed_twice(tmp_path):
    fails(tmp_path, "joints:\n  - a\n  - b\n  - a\n" + KEYS, 4, "joints[2]: joint 'a' is listed twice (first at line 2)")


def test_unlisted_joint_keyed(tmp_path):
    fails(tmp_path, "joints: [a, bb]\n" + KEYS, 4, "keyframes[0].pose.b: joint 'b' is not in the file's joints list "
          "(line 1) (did you mean 'bb'?)")


def test_listed_joint_never_keyed_is_not_animated(tmp_path):
    # The format's example (example_wave.yaml) lists joints that no key sets: they load, are left out of the
    # output order, and are remembered with the line that lists them.
    path = tmp_path / "a.yaml"
    path.write_text("joints: [a, b, gripper]\n" + KEYS)
    anim = load_animation(path)
    assert "gripper" not in anim.joints
    assert anim.unkeyed == {"gripper": 1}

def test_listed_joint_order_is_output_order(tmp_path):
    assert load_animation(write(tmp_path, "joints: [b, a]\n" + KEYS)).joints == ("b", "a")


def test_joint_mapping_bad_settings(tmp_path):
    fails(tmp_path, "joints:\n  a: {interp: linear}\n  b: {}\n" + KEYS, 2, "joints.a: unknown field 'interp'",
          "did you mean 'interpolation'")
    fails(tmp_path, "joints:\n  a: {interpolation: splin}\n  b: {}\n" + KEYS, 2, "joints.a.interpolation: unknown method")


def test_joints_bad_type(tmp_path):
    fails(tmp_path, "joints: base\n" + KEYS, 1, "joints: expected a list of joint names or a mapping")
    fails(tmp_path, "joints: []\n" + KEYS, 1, "joints: expected a list of at least 1 item")
    fails(tmp_path, "joints: [a, 3]\n" + KEYS, 1, "joints[1]: expected a name, got 3")


def test_joint_whole_track_method_allowed(tmp_path):
    anim = load_animation(write(tmp_path, "joints:\n  a: {interpolation: cubic_spline}\n  b:\n" + KEYS))
    assert anim.method("a").name == "cubic_spline" and anim.method("b").name == DEFAULT_METHOD


# -- rotations -------------------------------------------------------------------------------------

ROT = """rotations:
  head:
    joints: [yaw, pitch, roll]
    order: ZYX
    keys:
      - {t: 0, quat: [2, 0, 0, 0]}
      - {t: 1, euler: [10, 0, 0]}
"""


def test_rotation_only_animation(tmp_path):
    anim = load_animation(write(tmp_path, ROT))
    assert anim.keyframes == () and anim.joints == ("yaw", "pitch", "roll") and anim.tracks() == ()
    assert anim.rotations[0].keys[0].quat == (1.0, 0.0, 0.0, 0.0)  # normalised
    assert anim.rotations[0].interpolation == "slerp" and anim.duration == 1.0


def test_huge_quaternions_are_normalised_not_zeroed(tmp_path):
    anim = load_animation(write(tmp_path, ROT.replace("[2, 0, 0, 0]", "[1e200, 0, 0, 1e200]")))
    assert anim.rotations[0].keys[0].quat == pytest.approx((0.5 ** 0.5, 0.0, 0.0, 0.5 ** 0.5))


def test_rotation_joints_may_be_listed_for_order(tmp_path):
    anim = load_animation(write(tmp_path, "joints: [roll, a, b]\n" + KEYS + ROT))
    assert anim.joints == ("roll", "a", "b", "yaw", "pitch")
    assert anim.track_joints == ("a", "b")


def test_rotation_joint_cannot_have_track_interpolation(tmp_path):
    fails(tmp_path, "joints:\n  a:\n  b:\n  yaw: {interpolation: linear}\n" + KEYS + ROT, 4,
          "joints.yaw.interpolation: joint 'yaw' is driven by rotation 'head'")


def test_rotation_joint_collides_with_track(tmp_path):
    fails(tmp_path, KEYS.replace("{a: 2, b: 3}", "{a: 2, pitch: 3}") + ROT, 5,
          "keyframes[1].pose.pitch: joint 'pitch' is driven by rotation 'head' (line 7)")


def test_rotations_collide(tmp_path):
    fails(tmp_path, ROT + """  tail:
    joints: [wag, roll, curl]
    order: xyz
    keys: [{t: 0, euler: [0, 0, 0]}]
""", 9, "rotations.tail.joints[1]: joint 'roll' is already driven by rotation 'head' (line 2)")


@pytest.mark.parametrize("order", ["ZY", "ZYXZ", "ZyX", "ZZY", "XYY", "abc", "12"])
def test_bad_euler_order(tmp_path, order):
    fails(tmp_path, ROT.replace("order: ZYX", f"order: {order}"), 4,
          "rotations.head.order: expected an Euler sequence of 3 axes")


@pytest.mark.parametrize("order", ["xyz", "XYX", "zxz", "YZX"])
def test_good_euler_order(tmp_path, order):
    assert load_animation(write(tmp_path, ROT.replace("order: ZYX", f"order: {order}"))).rotations[0].order == order


def test_rotation_joints_must_be_three_distinct(tmp_path):
    fails(tmp_path, ROT.replace("[yaw, pitch, roll]", "[yaw, pitch]"), 3, "expected a list of 3 joint names, got 2")
    fails(tmp_path, ROT.replace("[yaw, pitch, roll]", "[yaw, pitch, yaw]"), 3, "joint 'yaw' appears twice")


def test_rotation_missing_and_unknown_fields(tmp_path):
    fails(tmp_path, ROT.replace("    order: ZYX\n", ""), 3, "rotations.head: missing required field 'order'")
    fails(tmp_path, ROT.replace("    order: ZYX\n", "    order: ZYX\n    interp: slerp\n"), 5,
          "rotations.head: unknown field 'interp'", "did you mean 'interpolation'")
    fails(tmp_path, ROT.replace("    order: ZYX\n", "    order: ZYX\n    interpolation: slurp\n"), 5,
          "unknown rotation interpolation 'slurp'", "did you mean 'slerp'")


@pytest.mark.parametrize("key, fragment", [
    ("{t: 1, quat: [0, 0, 0, 0]}", "quat: the quaternion has zero length"),
    ("{t: 1, quat: [1, 0, 0]}", "quat: expected a quaternion [w, x, y, z], got 3 items"),
    ("{t: 1, quat: 1}", "quat: expected a quaternion [w, x, y, z], got 1"),
    ("{t: 1, quat: [1, 0, 0, .nan]}", "quat[3]: expected a finite number"),
    ("{t: 1, euler: [1, 0]}", "euler: expected three Euler angles [a, b, c], got 2 items"),
    ("{t: 1, euler: [1, 0, x]}", "euler[2]: expected a number, got 'x'"),
    ("{t: 1, quat: [1, 0, 0, 0], euler: [0, 0, 0]}", "exactly one of 'quat' [w, x, y, z] and 'euler' [a, b, c], got both"),
    ("{t: 1}", "rotations.head.keys[1]: expected exactly one of 'quat'"),
    ("{t: 0, euler: [0, 0, 0]}", "keys[1].t: time 0 s is not after the previous key's 0 s (rotations.head.keys[0], line 6)"),
    ("{t: 1, eul: [0, 0, 0]}", "unknown field 'eul'"),
])
def test_bad_rotation_key(tmp_path, key, fragment):
    fails(tmp_path, ROT.replace("{t: 1, euler: [10, 0, 0]}", key), 7, fragment)


def test_rotation_keys_take_ease_like_joint_keys(tmp_path):
    anim = load_animation(write(tmp_path, ROT.replace("{t: 0, quat: [2, 0, 0, 0]}", "{t: 0, quat: [2, 0, 0, 0], ease: out}")
                                .replace("{t: 1, euler: [10, 0, 0]}", "{t: 1, euler: [10, 0, 0], ease: {type: in, curve: sine}}")))
    first, second = anim.rotations[0].keys
    assert first.ease == Ease("out", DEFAULT_EASE_CURVE) and second.ease == Ease("in", "sine")
    assert second.ease.line == 7


@pytest.mark.parametrize("ease, fragment", [
    ("inout", "rotations.head.keys[1].ease: unknown ease type 'inout' (did you mean 'in_out'?)"),
    ("{type: in, curve: cubix}", "rotations.head.keys[1].ease.curve: unknown ease curve 'cubix'"),
    ("{curve: sine}", "rotations.head.keys[1].ease: missing required field 'type'"),
    ("3", "rotations.head.keys[1].ease: expected one of in, out, in_out"),
])
def test_bad_ease_on_a_rotation_key(tmp_path, ease, fragment):
    fails(tmp_path, ROT.replace("{t: 1, euler: [10, 0, 0]}", f"{{t: 1, euler: [10, 0, 0], ease: {ease}}}"), 7, fragment)


def test_rotation_needs_a_key(tmp_path):
    fails(tmp_path, ROT.split("    keys:")[0] + "    keys: []\n", 5,
          "rotations.head.keys: expected a list of at least 1 item")


def test_boolean_joint_name_hints_quoting(tmp_path):
    fails(tmp_path, "keyframes:\n  - t: 0\n    pose:\n      on: 1\n", 4, "expected a name as key, got true",
          "quote the name")


# -- positions kept past loading ---------------------------------------------------------------------------

POSITIONS = """name: where
robot: arm
interpolation: {method: hermite}
joints: [base, elbow, gripper]
keyframes:
  - t: 0
    pose: {base: 0, elbow: 1}
  - t: 1
    pose:
      base: 2
      elbow: 3
    ease: {base: in_out}
    interpolation: {elbow: linear}
rotations:
  head:
    joints: [yaw, pitch, roll]
    order: ZYX
    keys:
      - {t: 0, quat: [1, 0, 0, 0], ease: out}
      - t: 1
        euler: [10, 0, 0]
"""


def _at(text: str, fragment: str, nth: int = 0, quote: str = "") -> tuple[int, int]:
    """(line, column) of the ``nth`` occurrence of ``fragment`` (with ``quote`` around it in JSON)."""
    i = -1
    for _ in range(nth + 1):
        i = text.index(quote + fragment + quote, i + 1)
    return text.count("\n", 0, i) + 1, i - (text.rfind("\n", 0, i) + 1) + 1


@pytest.mark.parametrize("fmt", ["yaml", "json"])
def test_every_kept_position_is_where_the_file_writes_it(tmp_path, fmt):
    """Keys, pose entries, methods, eases, rotations and their keys, the robot and unkeyed joints keep the line
    and column where the file writes them (found when first read), in YAML and in JSON."""
    import yaml

    text = POSITIONS if fmt == "yaml" else json.dumps(yaml.safe_load(POSITIONS), indent=2)
    anim = load_animation(write(tmp_path, text, f"anim.{fmt}"))
    q = '"' if fmt == "json" else ""
    key0, key1 = anim.keyframes
    k0 = _at(text, f"{q}t{q}: 0")
    k1 = _at(text, f"{q}t{q}: 1")
    if fmt == "json":       # a JSON key's mapping starts at its brace, a YAML one at its first key
        k0 = (k0[0] - 1, k0[1] - 2)
        k1 = (k1[0] - 1, k1[1] - 2)
    assert (key0.line, key0.column) == k0 and (key1.line, key1.column) == k1
    assert dict(key1.pose_marks) == {"base": _at(text, "base", 2, q), "elbow": _at(text, "elbow", 2, q)}
    assert (key1.ease["base"].line, key1.ease["base"].column) == _at(text, "in_out", 0, q)
    assert (key1.interpolation["elbow"].line, key1.interpolation["elbow"].column) == _at(text, "linear", 0, q)
    spec, (line, column) = anim.interpolation, _at(text, "interpolation", 0, q)
    assert spec.name == "hermite" and (spec.line, spec.column) == (line, column + len(f"{q}interpolation{q}: "))
    assert (anim.robot.line, anim.robot.column) == _at(text, "arm", 0, q)
    assert anim.unkeyed == {"gripper": _at(text, "gripper", 0, q)[0]}
    head = anim.rotations[0]
    assert (head.line, head.column) == _at(text, "head", 0, q)
    assert head.joint_marks == tuple(_at(text, j, 0, q) for j in ("yaw", "pitch", "roll"))
    assert head.keys[1].line == _at(text, "euler", 0, q)[0] - (1 if fmt == "yaml" else 2)
    assert head.keys[0].ease.line == _at(text, f"{q}ease{q}: {q}out{q}")[0]
