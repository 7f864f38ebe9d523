"""Animation files compiled to a Motion: keys, overrides, eases, step mixing, rotations, holds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator
from scipy.spatial.transform import Rotation

from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.principles.keyed import keyed_animation
from servotween.controller.errors import UserError

from _documents import fails_to_load, write

ANIMATIONS = Path(__file__).parents[1] / "configs" / "animations"
DATA = Path(__file__).parent / "data"


def motion_of(tmp_path, text: str, name: str = "a.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return compile_animation(load_animation(path))


@pytest.mark.parametrize("path", sorted(ANIMATIONS.iterdir()), ids=lambda p: p.name)
def test_examples_pass_through_their_keys(path):
    anim = keyed_animation(load_animation(path))             # anticipation keys inserted, `timing` applied
    motion = compile_animation(anim)
    keyed = motion.stages[0].motion if motion.stages else motion   # the curve before modifiers and layers
    for key in anim.keyframes:
        pose = keyed.sample(key.t)
        for joint, value in key.pose.items():
            assert pose[motion.joints.index(joint)] == pytest.approx(value, abs=1e-9)
    assert np.all(np.isfinite(motion.sample(np.linspace(*motion.span, 501))))


def test_spec_example(tmp_path):
    motion = compile_animation(load_animation(DATA / "example_wave.yaml"))
    base = motion.joints.index("base")
    # pchip over base's keys (0, 1.5, 3) with the eased key at rest on both sides
    assert motion.sample(1.5, 1)[base] == pytest.approx(0, abs=1e-12)
    assert motion.sample(1.5 - 1e-9, 1)[base] == pytest.approx(0, abs=1e-6)
    # holds before the first key and after the last one
    assert motion.sample(-1.0)[base] == 0 and motion.sample(10.0)[base] == pytest.approx(0, abs=1e-9)
    assert motion.sample(10.0, 1)[base] == 0
    # the unkeyed joints of the joints list are noted, not animated
    assert "gripper" not in motion.joints
    assert any("'gripper' is listed but never keyed" in w for w in motion.warnings)


def test_tracks_match_scipy_pchip_on_their_own_keys(tmp_path):
    motion = motion_of(tmp_path, """
keyframes:
  - {t: 0, pose: {a: 0, b: 5}}
  - {t: 0.7, pose: {a: 10}}
  - {t: 1.1, pose: {b: -3}}
  - {t: 2.5, pose: {a: 4, b: 8}}
  - {t: 3.0, pose: {a: -2}}
""")
    t = np.linspace(0, 3, 301)
    a = PchipInterpolator([0, 0.7, 2.5, 3.0], [0, 10, 4, -2])(t)
    # b's last key (2.5 s) comes before the animation's end, so b arrives there at rest: scipy's PCHIP
    # slopes with the last one 0
    xb, yb = [0, 1.1, 2.5], [5, -3, 8]
    slopes = PchipInterpolator(xb, yb).derivative()(xb)
    assert slopes[-1] != 0
    slopes[-1] = 0.0
    b = CubicHermiteSpline(xb, yb, slopes)(np.minimum(t, 2.5))
    np.testing.assert_allclose(motion.sample(t), np.column_stack([a, b]), atol=1e-12)


def test_key_override_replaces_one_segment(tmp_path):
    motion = motion_of(tmp_path, """
interpolation: catmull_rom
keyframes:
  - {t: 0, pose: {a: 0}}
  - {t: 1, pose: {a: 10}, interpolation: linear}
  - {t: 3, pose: {a: 0}}
  - {t: 4, pose: {a: 5}}
""")
    v = motion.sample(np.linspace(1.01, 2.99, 50), 1)[:, 0]
    np.testing.assert_allclose(v, -5.0)                      # linear from (1, 10) to (3, 0)
    assert motion.sample(0.5, 1)[0] != pytest.approx(10.0)    # the first segment stays Catmull-Rom


def test_step_mixed_with_linear_holds_each_key(tmp_path):
    motion = compile_animation(load_animation(ANIMATIONS / "violation_demo.yaml"))
    g = motion.joints.index("gripper")
    assert motion.sample(0.999)[g] == 0
    assert motion.sample(1.0)[g] == 45
    assert motion.sample(3.999)[g] == 0
    assert motion.sample(4.0)[g] == 20 and motion.sample(9.0)[g] == 20
    assert motion.span == (0.0, 4.0)


def test_step_track_ending_in_linear(tmp_path):
    motion = motion_of(tmp_path, """
interpolation: step
keyframes:
  - {t: 0, pose: {a: 1}}
  - {t: 1, pose: {a: 2}, interpolation: linear}
  - {t: 2, pose: {a: 4}}
""")
    np.testing.assert_allclose(motion.sample(np.array([0.5, 1.0, 1.5, 2.0, 3.0]))[:, 0], [1, 2, 3, 4, 4])


@pytest.mark.parametrize("curve", ["sine", "quad", "cubic", "quint", "min_jerk"])
def test_ease_in_out_stops_at_the_key(tmp_path, curve):
    motion = motion_of(tmp_path, f"""
interpolation: linear
keyframes:
  - {{t: 0, pose: {{a: 0}}}}
  - {{t: 1.3, pose: {{a: 10}}, ease: {{type: in_out, curve: {curve}}}}}
  - {{t: 2, pose: {{a: 0}}}}
""")
    assert motion.sample(1.3, 1)[0] == pytest.approx(0, abs=1e-9)
    assert motion.sample(1.3 - 1e-7, 1)[0] == pytest.approx(0, abs=1e-4)
    assert motion.sample(1.3)[0] == pytest.approx(10)
    # the free ends keep the linear track's own slope
    assert motion.sample(1e-9, 1)[0] == pytest.approx(10 / 1.3, rel=1e-6)


def test_eased_pchip_stays_within_its_keys(tmp_path):
    # The wrist_roll keys: 69.54 at 0.59 s against keys of ±60 before the eased segments kept
    # pchip's monotonicity.
    motion = motion_of(tmp_path, """
keyframes:
  - {t: 0, pose: {wrist_roll: 0}}
  - {t: 1, pose: {wrist_roll: 60}, ease: in_out}
  - {t: 2, pose: {wrist_roll: -60}, ease: in_out}
  - {t: 3, pose: {wrist_roll: 60}, ease: in_out}
  - {t: 4, pose: {wrist_roll: 0}}
""")
    e = motion.tracks.extrema()
    assert e.max[0] == pytest.approx(60.0, abs=1e-9) and e.min[0] == pytest.approx(-60.0, abs=1e-9)


@pytest.mark.parametrize("name", ["demo.yaml", "easing.yaml", "pchip.yaml"])
def test_bundled_monotone_examples_never_leave_a_segments_keys(name):
    anim = load_animation(ANIMATIONS / name)
    motion = compile_animation(anim)
    for tr in anim.tracks():
        col = list(motion.joints).index(tr.joint)
        for (t0, t1), (y0, y1), spec in zip(zip(tr.times, tr.times[1:]), zip(tr.values, tr.values[1:]), tr.segments):
            assert spec.name in ("pchip", "linear", "step")
            e = motion.tracks.extrema(t0, t1)
            c = list(motion.track_columns).index(col)
            assert min(y0, y1) - 1e-9 <= e.min[c] and e.max[c] <= max(y0, y1) + 1e-9, (tr.joint, t0, t1)


def test_eased_rotation_keys_start_and_stop_at_rest(tmp_path):
    text = """
units: deg
rotations:
  gaze:
    joints: [yaw, pitch, roll]
    order: ZYX
    interpolation: squad
    keys:
      - {t: 0, euler: [0, 0, 0], ease: out}
      - {t: 1.2, euler: [40, 15, 0], ease: {type: in_out, curve: sine}}
      - {t: 2.0, euler: [-20, -10, 10]}
      - {t: 3.5, euler: [0, 0, 0], ease: in}
"""
    motion = motion_of(tmp_path, text)
    (drive,) = motion.rotations
    for t in (0.0, 1.2, 3.5):
        np.testing.assert_allclose(drive.curve.angular_velocity(np.array([t - 1e-9, t + 1e-9])), 0.0, atol=1e-6)
        np.testing.assert_allclose(motion.sample(t, 1), 0.0, atol=1e-2)          # the joints too (differenced)
    assert np.abs(motion.sample(2.0, 1)).max() > 10.0                           # the free key keeps moving
    plain = motion_of(tmp_path, text.replace(", ease: out", "").replace(", ease: in}", "}"), "plain.yaml")
    assert np.abs(plain.sample(0.0, 1)).max() > 10.0 and np.abs(plain.sample(3.5, 1)).max() > 10.0
    for t in (0.0, 1.2, 2.0, 3.5):                                             # the keys are still the keys
        np.testing.assert_allclose(motion.sample(t), plain.sample(t), atol=1e-9)


def test_rotation_channel_realises_its_keys(tmp_path):
    anim = load_animation(ANIMATIONS / "head_look.yaml")
    motion = compile_animation(anim)
    (gaze,) = anim.rotations
    for key in gaze.keys:
        angles = motion.sample(key.t)
        expected = key.euler if key.euler is not None else (0.0, 0.0, 0.0)
        r_got = Rotation.from_euler("ZYX", angles, degrees=True)
        r_want = Rotation.from_euler("ZYX", expected, degrees=True)
        assert (r_got.inv() * r_want).magnitude() < 1e-9
    # continuous: no joint moves more than a few degrees between 1 ms samples
    t = np.linspace(*motion.span, 5501)
    assert np.max(np.abs(np.diff(motion.sample(t), axis=0))) < 1.0


def test_rotation_past_180_degrees_does_not_jump(tmp_path):
    motion = motion_of(tmp_path, """
rotations:
  spin:
    joints: [y, p, r]
    order: ZYX
    keys:
      - {t: 0, euler: [0, 0, 0]}
      - {t: 1, euler: [120, 0, 0]}
      - {t: 2, euler: [240, 0, 0]}
""")
    t = np.linspace(0, 2, 2001)
    yaw = motion.sample(t)[:, 0]
    assert np.max(np.abs(np.diff(yaw))) < 0.5
    assert yaw[-1] == pytest.approx(240.0)


def test_polynomial_past_eight_keys_warns_with_file_and_line(tmp_path):
    keys = "\n".join(f"  - {{t: {i}, pose: {{a: {(-1) ** i}}}}}" for i in range(10))
    motion = motion_of(tmp_path, "interpolation: polynomial\nkeyframes:\n" + keys + "\n")
    assert any("a.yaml:1:" in w and "Runge" in w for w in motion.warnings)


@pytest.mark.parametrize("n, where, fragment", [
    (101, "file", "joint 'a', method polynomial: a polynomial takes at most 100 keys (degree 99), got 101"),
    (3000, "file", "got 3000; a track this long needs a piecewise method"),
    (40, "joint", "joint 'a', method polynomial: a degree-39 polynomial through these 40 keys cannot be represented"),
])
def test_a_polynomial_it_cannot_hold_is_a_one_line_error_at_its_method(tmp_path, n, where, fragment):
    values = np.random.default_rng(n).normal(size=n)
    keys = "\n".join(f"  - {{t: {i * 0.25}, pose: {{a: {v:.6f}, b: 0}}}}" for i, v in enumerate(values))
    if where == "file":
        head, line = "name: many\ninterpolation: polynomial\n", 2
    else:
        head, line = "joints:\n  b: {}\n  a: {interpolation: {method: polynomial}}\n", 3
    path = write(tmp_path, head + "keyframes:\n" + keys + "\n", "many.yaml")
    fails_to_load(lambda p: compile_animation(load_animation(p)), path, line, fragment)


def test_curve_errors_name_the_file(tmp_path):
    with pytest.raises(UserError) as e:
        motion_of(tmp_path, """
interpolation: {method: cubic_spline, boundary: periodic}
keyframes:
  - {t: 0, pose: {a: 0}}
  - {t: 1, pose: {a: 1}}
""")
    assert "a.yaml" in str(e.value) and "\n" not in str(e.value)


def test_a_method_on_the_last_key_is_noted(tmp_path):
    motion = compile_animation(load_animation(DATA / "example_wave.yaml"))  # SPEC's example sets one
    assert any("joint 'elbow': interpolation at its last key (t = 3 s) has no effect" in w
               for w in motion.warnings)
