"""A track that holds next to one of its end keys arrives at / leaves that key at rest, for every method.

Before its first key a track holds its first value, after its last key its last value. When that key is not
the animation's first (last), the track is built at rest there (as an animation tool's auto-clamped end
handle), so a held channel never jumps in velocity; a track that spans the whole animation keeps its
method's own end slopes (playback eases in and out there). The issue's wave was refused before ("velocity
jumps ... only the safety filter can play it") and `check --fix` could not help.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PchipInterpolator

from servotween.controller.document.bundled import bundled_path
from servotween.controller.session.check import assess
from servotween.controller.document import compile as compile_module
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.interp import METHODS, build

from _telemetry import read_telemetry
from _cli import run

ARM = str(bundled_path("robots/arm.yaml"))

# The issue's example: a pchip wave on the bundled arm whose shoulder's last key is at 3 s of a 4 s animation.
WAVE = """# robot: arm
name: wave
interpolation: pchip
keyframes:
  - t: 0
    pose: {base: 0, shoulder: 0, elbow: 0}
  - t: 1
    pose: {base: 30, shoulder: 40, elbow: -30}
  - t: 2
    pose: {base: -30, elbow: 30}
  - t: 3
    pose: {base: 30, shoulder: 20, elbow: -30}
  - t: 4
    pose: {base: 0, elbow: 0}
"""


# ------------------------------------------------------------------------------------ the issue's wave

def test_the_wave_passes_check_and_plays_without_clamp(tmp_path, capsys):
    wave = tmp_path / "wave.yaml"
    wave.write_text(WAVE)
    code, out, _ = run(capsys, "check", wave, "--robot", ARM)
    assert code == 0 and "ok on arm" in out and "jumps" not in out
    telemetry = tmp_path / "t.csv"
    code, _, err = run(capsys, "play", wave, "--fast", "--telemetry", telemetry)
    assert code == 0 and "not played" not in err and "commands limited" not in err
    header, rows, _ = read_telemetry(telemetry)
    t, target = rows[:, 0], rows[:, header.index("shoulder.target")]
    # What the robot was sent (playback time: the ease-in delays the animation a little): the shoulder
    # slows to rest at 20° and holds there; its speed changes by under 1 deg/s per tick around its last
    # key, where it used to drop by 30 deg/s at once.
    speed = np.diff(target) / np.diff(t)
    late = t[2:] > 2.5
    assert np.abs(np.diff(speed))[late].max() < 1.0
    assert target[-1] == pytest.approx(20.0, abs=1e-3) and abs(speed[-1]) < 1e-3


def test_without_the_rule_the_wave_is_the_issues_refusal(tmp_path, monkeypatch):
    """The same file built with the method's own end slopes at the held key: the jump the issue reported."""
    wave = tmp_path / "wave.yaml"
    wave.write_text(WAVE)
    anim = load_animation(wave)
    config = load_robot_config(ARM)
    monkeypatch.setattr(compile_module, "held_ends", lambda anim, times: (False, False))
    before = assess(anim, compile_animation(anim), config)
    monkeypatch.undo()
    after = assess(anim, compile_animation(load_animation(wave)), config)
    (jump,) = before.violations
    assert jump.joint == "shoulder" and jump.time == 3.0 and jump.jump == pytest.approx(np.radians(30), rel=1e-9)
    assert after.ok


# ------------------------------------------------------------------------------------ every method

KEYS_X = np.array([0.0, 0.7, 1.5, 2.4, 3.0])
KEYS_Y = np.array([[0.0, 5.0], [10.0, -3.0], [4.0, 8.0], [-2.0, 1.0], [6.0, 6.0]])


@pytest.mark.parametrize("name", list(METHODS))
@pytest.mark.parametrize("rest", [(True, False), (False, True), (True, True)])
def test_every_method_is_at_rest_at_a_held_end_and_keeps_its_keys(name, rest):
    y = KEYS_Y.copy()
    options = {"boundary": "periodic"} if name == "cubic_spline" else {}
    if options:
        y[-1] = y[0]
    curve = build(name, KEYS_X, y, rest=rest, **options)
    np.testing.assert_allclose(curve(KEYS_X), y, atol=1e-9)
    v = curve.derivative(1)
    if rest[0]:
        np.testing.assert_allclose(v(KEYS_X[0]), 0.0, atol=1e-12)
    if rest[1]:                                         # arriving: just before the last key
        np.testing.assert_allclose(v(np.nextafter(KEYS_X[-1], 0)), 0.0, atol=1e-9)
    own = build(name, KEYS_X, y, **options)
    if not METHODS[name].whole_track:                   # a local method changes the end segment only
        inner = np.linspace(KEYS_X[1], KEYS_X[-2], 200)
        np.testing.assert_allclose(curve(inner), own(inner), atol=1e-12)


def test_pchip_at_rest_is_scipys_pchip_with_a_zero_end_slope():
    slopes = PchipInterpolator(KEYS_X, KEYS_Y).derivative()(KEYS_X)
    slopes[-1] = 0.0
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(build("pchip", KEYS_X, KEYS_Y, rest=(False, True))(t),
                               CubicHermiteSpline(KEYS_X, KEYS_Y, slopes)(t), atol=1e-12)


@pytest.mark.parametrize("boundary", ["natural", "clamped", "not-a-knot"])
@pytest.mark.parametrize("n", [2, 3, 4, 7, 40])
def test_a_spline_at_rest_is_scipys_with_that_end_clamped(boundary, n):
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.uniform(0.1, 1.0, n))
    y = rng.normal(size=(n, 2))
    t = np.linspace(x[0], x[-1], 400)
    for rest in ((True, False), (False, True), (True, True)):
        bc = tuple((1, np.zeros(2)) if r else boundary for r in rest)
        np.testing.assert_allclose(build("cubic_spline", x, y, rest=rest, boundary=boundary)(t),
                                   CubicSpline(x, y, bc_type=bc)(t), atol=1e-10)


def test_linear_and_polynomial_ease_their_held_end_segment_to_rest_with_zero_acceleration():
    for name in ("linear", "polynomial"):
        curve = build(name, KEYS_X, KEYS_Y, rest=(True, True))
        for nu in (1, 2):
            np.testing.assert_allclose(curve(KEYS_X[0], nu), 0.0, atol=1e-9)
            np.testing.assert_allclose(curve(np.nextafter(KEYS_X[-1], 0), nu), 0.0, atol=1e-6)


# ------------------------------------------------------------------------------------ in an animation

def motion_of(tmp_path, text):
    path = tmp_path / "a.yaml"
    path.write_text(text)
    return load_animation(path), compile_animation(load_animation(path))


def test_only_a_held_end_is_at_rest(tmp_path):
    _, motion = motion_of(tmp_path, """
keyframes:
  - {t: 0, pose: {a: 0}}
  - {t: 1, pose: {a: 10, b: 0}}
  - {t: 2, pose: {a: 20, b: 10}}
  - {t: 3, pose: {a: 40, b: 30}}
""")
    # a spans the animation: pchip's own end slopes; b holds before its first key (1 s): it leaves it at rest
    a_own = PchipInterpolator([0, 1, 2, 3], [0, 10, 20, 40]).derivative()
    assert motion.sample(0.0, 1)[0] == pytest.approx(a_own(0.0)) and motion.sample(0.0, 1)[0] > 0
    assert motion.sample(1.0, 1)[1] == 0.0 and motion.sample(0.5, 1)[1] == 0.0
    assert motion.sample(3.0, 1)[1] == pytest.approx(PchipInterpolator([1, 2, 3], [0, 10, 30]).derivative()(3.0))


def test_a_rotation_channel_that_ends_early_arrives_at_rest(tmp_path):
    anim, motion = motion_of(tmp_path, """
keyframes:
  - {t: 0, pose: {base: 0}}
  - {t: 3, pose: {base: 30}}
rotations:
  head:
    joints: [neck_yaw, neck_pitch, neck_roll]
    order: ZYX
    keys:
      - {t: 0, euler: [0, 0, 0]}
      - {t: 2, euler: [40, 10, 0]}
""")
    yaw = motion.joints.index("neck_yaw")
    assert abs(motion.sample(1.999, 1)[yaw]) < 1e-3 * abs(motion.sample(1.0, 1)[yaw])
    assert motion.sample(2.5)[yaw] == pytest.approx(40.0)


def test_a_tangent_at_a_held_end_is_noted_as_having_no_effect(tmp_path):
    _, motion = motion_of(tmp_path, """
interpolation: hermite
keyframes:
  - {t: 0, pose: {a: 0, b: 0}}
  - {t: 1, pose: {a: 10, b: 5}, tangent: {a: 4, b: 3}}
  - {t: 2, pose: {b: 0}}
""")
    assert motion.sample(np.nextafter(1.0, 0), 1)[0] == pytest.approx(0.0, abs=1e-9)
    notes = [w for w in motion.warnings if "tangent" in w]
    assert len(notes) == 1 and notes[0].startswith(f"{tmp_path / 'a.yaml'}:5: joint 'a': tangent at t = 1 s "
                                                   "has no effect: the track holds after this key")


def test_a_step_track_does_not_hide_the_velocity_a_motion_ends_with(tmp_path):
    """The step's one-ulp hold piece after the last key made every joint read 0 velocity there, so no
    ease-out was planned for a joint still moving at the last key."""
    anim, motion = motion_of(tmp_path, """
joints: {gripper: {interpolation: step}, base: {interpolation: linear}}
keyframes:
  - {t: 0, pose: {gripper: 0, base: 0}}
  - {t: 2, pose: {gripper: 10, base: 10}}
""")
    assert motion.tracks.span == (0.0, 2.0)
    assert motion.sample(2.0, 1)[1] == pytest.approx(5.0) and motion.sample(2.0)[0] == 10.0
    found = assess(anim, motion, load_robot_config(ARM))
    assert found.plan.ease_out is not None                   # base still moves at the last key: eased out
    (step,) = [v for v in found.violations if v.jump is not None]   # the gripper's step at its last key
    assert (step.joint, step.kind, step.time) == ("gripper", "velocity", 2.0)


# ------------------------------------------------------------------------------------ properties

methods = st.sampled_from(["pchip", "catmull_rom", "cardinal", "hermite", "linear", "cubic_spline",
                           "polynomial", "kochanek_bartels"])


@settings(max_examples=60, deadline=None)
@given(method=methods, values=st.lists(st.integers(-60, 60), min_size=2, max_size=6),
       first=st.integers(0, 2), cut=st.integers(0, 2), gaps=st.lists(st.integers(1, 9), min_size=9, max_size=9))
def test_a_held_end_key_never_jumps_in_velocity_and_check_agrees(tmp_path_factory, method, values, first, cut,
                                                                 gaps):
    """A track (elbow) keyed from key `first` to `cut` keys before the end, beside one that spans the animation:
    its velocity is 0 at each held end key, never jumps there, and the exact check of the compiled curve
    finds what dense samples of it find."""
    n = len(values)
    times = np.cumsum([0] + gaps[: n + first + cut - 1]) * 0.25
    lines = ["keyframes:"]
    for i, t in enumerate(times):
        pose = {"base": float(i % 3)}
        k = i - first
        if 0 <= k < n:
            pose["elbow"] = float(values[k])
        lines.append(f"  - {{t: {t:g}, pose: {{{', '.join(f'{j}: {v:g}' for j, v in pose.items())}}}}}")
    path = tmp_path_factory.mktemp("held") / "a.yaml"
    path.write_text(f"interpolation: pchip\njoints: {{base: {{}}, elbow: {{interpolation: {method}}}}}\n"
                    + "\n".join(lines) + "\n")
    anim = load_animation(path)
    motion = compile_animation(anim)
    h = motion.joints.index("elbow")
    track = next(tr for tr in anim.tracks() if tr.joint == "elbow")
    curve = motion.tracks.select([h])
    t_sides, left, right = curve.sides(1)
    scale = max(1.0, float(np.abs(curve.derivative(1).c[-1]).max()))
    for held, t_key in ((first > 0, track.times[0]), (cut > 0, track.times[-1])):
        if held and len(track.times) > 1:
            k = int(np.flatnonzero(t_sides == t_key)[0])
            assert abs(left[k, 0]) <= 1e-9 * scale and abs(right[k, 0]) <= 1e-9 * scale
    config = load_robot_config(ARM)
    found = assess(anim, motion, config)
    for c in found.corners:
        assert c.joint != "elbow" or c.time not in (track.times[0], track.times[-1])
    # The exact velocity extremum the check uses is what dense samples of the compiled curve reach.
    t = np.linspace(*motion.span, 20001)
    sampled = np.abs(motion.sample(t, 1)[:, h]).max()
    e = curve.derivative(1).extrema()
    exact = max(abs(e.min[0]), abs(e.max[0]))
    assert sampled <= exact * (1 + 1e-9) + 1e-9 and exact <= sampled * 1.01 + 1e-6
