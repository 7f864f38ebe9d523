"""Each animation principle against an independent computation of its documented meaning: the keys moved by
hand for `timing` and `anticipate`, the formula for `exaggerate`, shifted samples for `overlap`, an ODE solver
and a closed form for `follow_through`, the clip and the generator's draws for the layers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.principles.layering import FOLLOW_TOLERANCE, SETTLE
from servotween.controller.cli.main import main

from _documents import write

BASE = """\
interpolation: {method}
keyframes:
  - t: 0.5
    pose: {{shoulder: 0, elbow: 10, wrist_pitch: -5}}
  - t: 1.5
    pose: {{shoulder: 60, elbow: 30}}
    ease: {ease}
  - t: 2.5
    pose: {{shoulder: 20, elbow: -10, wrist_pitch: 15}}
"""


def motion_of(tmp_path, text, name="a.yaml"):
    return compile_animation(load_animation(write(tmp_path, text, name)))


def grid(motion, n=2001, after=0.0):
    t0, t1 = motion.span
    return np.linspace(t0 - 0.2, t1 + 0.2 + after, n)


# ------------------------------------------------------------------------------------------- anticipate

@pytest.mark.parametrize("method", ["pchip", "catmull_rom", "cubic_spline", "linear"])
def test_anticipate_is_the_key_it_inserts_written_by_hand(tmp_path, method):
    base = BASE.format(method=method, ease="in")
    with_anticipation = base.replace("    pose: {shoulder: 0, elbow: 10, wrist_pitch: -5}\n",
                                     "    pose: {shoulder: 0, elbow: 10, wrist_pitch: -5}\n"
                                     "    anticipate: {amount: 0.25, time: 0.4}\n")
    # By hand: at 0.5 + 0.4 s, each joint of the key that moves on goes back by a quarter of its move
    # (shoulder 0 -> 60: -15; elbow 10 -> 30: 5; wrist_pitch -5 -> 15 at its next key, 2.5 s: -10), at rest.
    by_hand = base.replace("  - t: 1.5\n", "  - t: 0.9\n    pose: {shoulder: -15, elbow: 5, wrist_pitch: -10}\n"
                                           "    ease: in_out\n  - t: 1.5\n")
    m = motion_of(tmp_path, with_anticipation)
    h = motion_of(tmp_path, by_hand, "b.yaml")
    t = grid(m)
    assert np.array_equal(m.sample(t), h.sample(t))
    np.testing.assert_allclose(m.sample(0.9), [-15, 5, -10], atol=1e-12)
    np.testing.assert_allclose(m.sample(0.9, 1), 0.0, atol=1e-9)          # the extreme, at rest
    if method == "pchip":                                              # never beyond its keys: the extreme
        shoulder = m.tracks.select([0]).extrema(0.5, 1.5)
        assert shoulder.min[0] == pytest.approx(-15) and shoulder.t_min[0] == pytest.approx(0.9)


def test_the_inserted_key_keeps_the_keys_interpolation_for_the_joints_it_sets_one_for(tmp_path):
    text = ("keyframes:\n  - t: 0\n    pose: {shoulder: 0, elbow: 0}\n    interpolation: {elbow: linear}\n"
            "    anticipate: {amount: 0.5, time: 0.5}\n  - {t: 2, pose: {shoulder: 10, elbow: 10}}\n")
    anim = compile_animation(load_animation(write(tmp_path, text, "a.yaml")))
    keyed = anim.stages[0].motion if anim.stages else anim
    by_hand = compile_animation(load_animation(write(tmp_path, (
        "keyframes:\n  - t: 0\n    pose: {shoulder: 0, elbow: 0}\n    interpolation: {elbow: linear}\n"
        "  - t: 0.5\n    pose: {shoulder: -5, elbow: -5}\n    ease: in_out\n    interpolation: {elbow: linear}\n"
        "  - {t: 2, pose: {shoulder: 10, elbow: 10}}\n"), "b.yaml")))
    t = np.linspace(0, 2, 401)
    assert np.array_equal(keyed.sample(t), by_hand.sample(t))


# ----------------------------------------------------------------------------------------------- timing

def test_timing_is_the_keys_moved_by_hand(tmp_path):
    base = BASE.format(method="pchip", ease="in_out")
    timed = base + "timing: [[0.5, 0.5], [1.5, 2.5], [3, 3.5]]\n"
    # w: slope 1 before 0.5; 0.5 -> 0.5, 1.5 -> 2.5 (slope 2), 3 -> 3.5 (slope 2/3); slope 1 after.
    # Keys 0.5, 1.5, 2.5 become 0.5, 2.5, 2.5 + (2.5 - 1.5) * (1 / 1.5) = 3.1666...
    w = 2.5 + 1.0 * (3.5 - 2.5) / (3 - 1.5)
    by_hand = base.replace("t: 1.5", "t: 2.5").replace("  - t: 2.5\n    pose: {shoulder: 20",
                                                       f"  - t: {w!r}\n    pose: {{shoulder: 20")
    m, h = motion_of(tmp_path, timed), motion_of(tmp_path, by_hand, "b.yaml")
    assert m.span == pytest.approx((0.5, w), abs=1e-15)
    t = grid(m)
    np.testing.assert_allclose(m.sample(t), h.sample(t), rtol=0, atol=1e-9)


def test_timing_moves_anticipation_keys_and_rotation_keys_too(tmp_path):
    text = ("keyframes:\n  - t: 0\n    pose: {shoulder: 0}\n    anticipate: {amount: 0.5, time: 0.5}\n"
            "  - {t: 2, pose: {shoulder: 10}}\nrotations:\n  head:\n    joints: [neck_yaw, neck_pitch, neck_roll]\n"
            "    order: ZYX\n    keys: [{t: 0, euler: [0, 0, 0]}, {t: 1, euler: [20, 0, 0]}]\n"
            "timing: [[0, 0], [2, 4]]\n")
    anim = load_animation(write(tmp_path, text, "a.yaml"))
    from servotween.controller.document.principles.keyed import keyed_animation

    keyed = keyed_animation(anim)
    assert [k.t for k in keyed.keyframes] == [0, 1.0, 4.0]            # 0.5 -> 1, 2 -> 4 (slope 2)
    assert [k.t for k in keyed.rotations[0].keys] == [0, 2.0]
    assert keyed.key_path(1) == ("keyframes", 0, "anticipate") and keyed.key_path(2) == ("keyframes", 1)


# ------------------------------------------------------------------------------------------- exaggerate

@pytest.mark.parametrize("about, r", [("first", [0, 10, -5]), ("mean", [80 / 3, 10, 5]),
                                      ("{shoulder: 30, elbow: -2, wrist_pitch: 0}", [30, -2, 0])])
def test_exaggerate_is_r_plus_factor_times_the_distance_from_r(tmp_path, about, r):
    base = BASE.format(method="pchip", ease="in_out")
    m = motion_of(tmp_path, base + f"modifiers:\n  - exaggerate: {{factor: 1.7, about: {about}}}\n")
    x = motion_of(tmp_path, base, "plain.yaml")
    t = grid(m)
    np.testing.assert_allclose(m.sample(t), np.array(r) + 1.7 * (x.sample(t) - np.array(r)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(m.sample(t, 2), 1.7 * x.sample(t, 2), rtol=0, atol=1e-7)


# ---------------------------------------------------------------------------------------------- overlap

def test_overlap_is_the_shifted_samples_and_the_animation_grows(tmp_path):
    base = BASE.format(method="catmull_rom", ease="in_out")
    d = 0.15
    m = motion_of(tmp_path, base + f"modifiers:\n  - overlap: {d}\n    joints: [wrist_pitch, shoulder, elbow]\n")
    x = motion_of(tmp_path, base, "plain.yaml")
    assert m.span == pytest.approx((x.span[0], x.span[1] + 2 * d))
    t = grid(m)
    for k, joint in enumerate(["wrist_pitch", "shoulder", "elbow"]):
        c = m.joints.index(joint)
        shifted = x.sample(np.maximum(t - k * d, x.span[0]))[:, c]          # held at its first value meanwhile
        np.testing.assert_allclose(m.sample(t)[:, c], shifted, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------- follow_through

def integrate(x, frequency, damping, t_end, t0):
    """The ODE by scipy's DOP853 (rtol 1e-10), piece by piece of x (its kinks are the solver's steps)."""
    w = 2 * math.pi * frequency
    knots = [b for b in x.x if t0 < b < t_end]
    edges = [t0, *knots, t_end]
    state = [float(x(np.array([t0]))[0, 0]), 0.0]
    ts, ys = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        tt = np.linspace(a, b, 400)

        def f(t, s):
            return [s[1], w * w * (float(x(np.array([t]))[0, 0]) - s[0]) - 2 * damping * w * s[1]]

        sol = solve_ivp(f, (a, b), state, t_eval=tt, rtol=1e-10, atol=1e-10, method="DOP853")
        ts.append(tt)
        ys.append(sol.y[0])
        state = sol.y[:, -1]
    return np.concatenate(ts), np.concatenate(ys)


@pytest.mark.parametrize("damping", [0.15, 0.6, 1.0, 2.5])
def test_follow_through_is_the_odes_solution_within_its_tolerance(tmp_path, damping):
    base = BASE.format(method="pchip", ease="in")
    m = motion_of(tmp_path, base + f"modifiers:\n  - follow_through: {{frequency: 2.5, damping: {damping}}}\n"
                                   "    joints: [shoulder]\n")
    x = motion_of(tmp_path, base, "plain.yaml")
    track = x.tracks.select([0])
    size = 60.0                                                        # the shoulder's range
    t, solved = integrate(track, 2.5, damping, m.span[1], x.span[0])
    err = np.abs(m.sample(t)[:, 0] - solved)
    assert err.max() <= FOLLOW_TOLERANCE * size + 1e-7, err.max()
    # It goes on after the last key until settled within 0.1 % of the range of the last value, and stops there.
    assert m.span[1] > x.span[1]
    end = m.sample(m.span[1])[0]
    assert abs(end - 20) == pytest.approx(SETTLE * size, rel=1e-3) or abs(end - 20) < SETTLE * size
    late = t > m.span[1] - 1e-9
    assert not late.any() or np.all(np.abs(solved[late] - 20) <= SETTLE * size * 1.001)
    # The other joints are what they were (re-expanded on the new breakpoints: to rounding).
    tt = grid(x)
    np.testing.assert_allclose(m.sample(tt)[:, 1:], x.sample(tt)[:, 1:], rtol=0, atol=1e-9)


@pytest.mark.parametrize("method, ease", [("polynomial", "in_out"), ("pchip", "{type: in_out, curve: sine}"),
                                         ("linear", "{type: in, curve: quint}")])
def test_follow_through_of_high_degree_tracks_is_the_odes_solution(tmp_path, method, ease):
    """The particular solution of a degree-13 piece (a sine ease: degree 11 + 2), of a polynomial through all
    keys and of a piecewise quint ease, against the solver."""
    base = BASE.format(method=method, ease=ease)
    m = motion_of(tmp_path, base + "modifiers:\n  - follow_through: {frequency: 4, damping: 0.4}\n"
                                   "    joints: [shoulder]\n")
    x = motion_of(tmp_path, base, "plain.yaml")
    track = x.tracks.select([0])
    e = track.extrema()
    t, solved = integrate(track, 4.0, 0.4, m.span[1], x.span[0])
    err = np.abs(m.sample(t)[:, 0] - solved)
    assert err.max() <= FOLLOW_TOLERANCE * (e.max[0] - e.min[0]) + 1e-7, err.max()


@pytest.mark.parametrize("damping", [0.3, 1.0, 1.8])
def test_follow_through_of_a_step_is_the_closed_form_step_response(tmp_path, damping):
    A, f = 40.0, 1.5
    m = motion_of(tmp_path, "interpolation: step\nkeyframes:\n  - {t: 0, pose: {elbow: 0}}\n"
                            f"  - {{t: 1, pose: {{elbow: {A}}}}}\nmodifiers:\n"
                            f"  - follow_through: {{frequency: {f}, damping: {damping}}}\n")
    w = 2 * math.pi * f
    s = damping * w
    tau = np.linspace(0, 12, 6001)
    if damping < 1:
        wd = w * math.sqrt(1 - damping ** 2)
        exact = A * (1 - np.exp(-s * tau) * (np.cos(wd * tau) + s / wd * np.sin(wd * tau)))
    elif damping == 1:
        exact = A * (1 - np.exp(-w * tau) * (1 + w * tau))
    else:
        g = w * math.sqrt(damping ** 2 - 1)
        r1, r2 = -s + g, -s - g
        exact = A * (1 + (r2 * np.exp(r1 * tau) - r1 * np.exp(r2 * tau)) / (r1 - r2))
    inside = 1 + tau <= m.span[1]
    np.testing.assert_allclose(m.sample(1 + tau[inside])[:, 0], exact[inside], rtol=0, atol=FOLLOW_TOLERANCE * A)
    np.testing.assert_array_equal(m.sample(np.linspace(0, 0.999, 50))[:, 0], 0.0)   # at rest before the step
    # The end: the last time the exact response is more than 0.1 % of the range away from the step's value.
    settled = np.flatnonzero(np.abs(exact - A) > SETTLE * A)[-1]
    assert m.span[1] == pytest.approx(1 + tau[settled], abs=2 * (tau[1] - tau[0]))


def test_follow_through_keeps_exact_extrema_and_is_a_piecewise_polynomial(tmp_path):
    m = motion_of(tmp_path, BASE.format(method="pchip", ease="in_out")
                  + "modifiers:\n  - follow_through: {frequency: 2, damping: 0.2}\n    joints: [shoulder]\n")
    curve = m.tracks.select([0])
    e = curve.extrema()
    dense = curve(np.linspace(*curve.span, 200001))[:, 0]
    assert e.max[0] >= dense.max() - 1e-9 and e.max[0] - dense.max() < 1e-6
    assert e.max[0] > 60                                                 # it overshoots the key
    v = curve.derivative()                                              # C1: no velocity jump anywhere
    t, jumps = v.jumps()
    assert np.abs(jumps).max() < 1e-6


# ------------------------------------------------------------------------------------------------ layers

def min_jerk(u):
    u = np.clip(u, 0, 1)
    return 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5


def test_a_clip_layer_adds_the_clips_motion_less_its_first_pose_looped_weighted_and_faded(tmp_path):
    clip_text = ("interpolation: {method: cubic_spline, boundary: periodic}\nkeyframes:\n"
                 "  - {t: 0, pose: {shoulder: 2, wrist_pitch: 1}}\n  - {t: 0.8, pose: {shoulder: 5, wrist_pitch: 4}}\n"
                 "  - {t: 1.6, pose: {shoulder: 2, wrist_pitch: 1}}\n")
    write(tmp_path, clip_text, "breathe.yaml")
    base = BASE.format(method="pchip", ease="in_out")
    m = motion_of(tmp_path, base + "layers:\n  - clip: breathe.yaml\n    weight: 0.5\n    loop: true\n"
                                   "    start: 0.7\n    fade: {in: 0.6, out: 0.4}\n")
    x = motion_of(tmp_path, base, "plain.yaml")
    c = motion_of(tmp_path, clip_text, "breathe_again.yaml")
    t = np.linspace(x.span[0], x.span[1], 3001)
    start, end = 0.7, x.span[1]
    local = np.where(t < start, 0.0, np.mod(t - start, 1.6))
    weight = 0.5 * min_jerk((t - start) / 0.6) * min_jerk((end - t) / 0.4) * (t >= start)
    offset = c.sample(local) - c.sample(0.0)
    expected = x.sample(t).copy()
    for j in ("shoulder", "wrist_pitch"):
        expected[:, m.joints.index(j)] += weight * offset[:, c.joints.index(j)]
    np.testing.assert_allclose(m.sample(t), expected, rtol=0, atol=1e-9)
    assert m.joints == x.joints and m.span == x.span


def test_a_joint_only_the_clip_animates_moves_about_the_clips_first_pose(tmp_path):
    write(tmp_path, "keyframes:\n  - {t: 0, pose: {gripper: 10}}\n  - {t: 1, pose: {gripper: 30}}\n", "grip.yaml")
    m = motion_of(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0}}\n  - {t: 3, pose: {shoulder: 10}}\n"
                            "layers:\n  - clip: grip.yaml\n    start: 1\n")
    assert m.joints == ("shoulder", "gripper")
    c = motion_of(tmp_path, "keyframes:\n  - {t: 0, pose: {gripper: 10}}\n  - {t: 1, pose: {gripper: 30}}\n",
                  "grip2.yaml")
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(m.sample(t)[:, 1], c.sample(np.clip(t - 1, 0, 1))[:, 0], atol=1e-9)


def test_a_clip_longer_than_the_animation_makes_it_last_until_the_clip_ends(tmp_path):
    write(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0}}\n  - {t: 4, pose: {shoulder: 5}}\n", "long.yaml")
    m = motion_of(tmp_path, "keyframes:\n  - {t: 0, pose: {shoulder: 0}}\n  - {t: 1, pose: {shoulder: 10}}\n"
                            "layers:\n  - clip: long.yaml\n    start: 0.5\n")
    assert m.span == (0.0, 4.5)
    assert m.sample(4.5)[0] == pytest.approx(15)


def test_noise_is_catmull_rom_through_the_seeded_generators_draws(tmp_path):
    base = BASE.format(method="pchip", ease="in_out")
    layer = "layers:\n  - noise: {{amplitude: 2.5, frequency: 1.5, seed: {seed}}}\n    joints: [elbow, shoulder]\n"
    m = motion_of(tmp_path, base + layer.format(seed=7))
    again = motion_of(tmp_path, base + layer.format(seed=7), "again.yaml")
    other = motion_of(tmp_path, base + layer.format(seed=8), "other.yaml")
    x = motion_of(tmp_path, base, "plain.yaml")
    t0, t1 = x.span
    k = math.ceil((t1 - t0) * 1.5)
    knots = t0 + np.arange(k + 1) / 1.5
    draws = 2.5 * np.random.default_rng(7).uniform(-1.0, 1.0, size=(k + 1, 2))
    slopes = np.zeros_like(draws)
    slopes[1:-1] = (draws[2:] - draws[:-2]) / (knots[2:] - knots[:-2])[:, None]
    noise = CubicHermiteSpline(knots, draws, slopes)
    t = np.linspace(t0, t1, 2001)
    for col, joint in enumerate(["elbow", "shoulder"]):
        c = m.joints.index(joint)
        np.testing.assert_allclose(m.sample(t)[:, c] - x.sample(t)[:, c], noise(t)[:, col], rtol=0, atol=1e-9)
    c = m.joints.index("wrist_pitch")
    np.testing.assert_allclose(m.sample(t)[:, c], x.sample(t)[:, c], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(m.sample(t), again.sample(t))
    assert not np.allclose(m.sample(t), other.sample(t))


# ---------------------------------------------------------------------------------- check and bake

def test_check_names_the_modifier_a_violation_comes_from(tmp_path, capsys):
    base = ("keyframes:\n  - {t: 0, pose: {elbow: 0}}\n  - t: 1\n    pose: {elbow: 40}\n    ease: in_out\n"
            "  - {t: 2, pose: {elbow: 0}}\n")
    ok = write(tmp_path, base, "ok.yaml")
    assert main(["check", str(ok), "--robot", "arm"]) == 0
    capsys.readouterr()
    bad = write(tmp_path, base + "modifiers:\n  - exaggerate: {factor: 2.5}\n"
                                 "  - follow_through: {frequency: 2, damping: 0.3}\n", "bad.yaml")
    assert main(["check", str(bad), "--robot", "arm"]) == 1
    lines = capsys.readouterr().out.splitlines()
    # Exaggerated 2.5 times, the elbow is too fast; the follow-through's swing after the end then brakes too hard.
    assert any("joint 'elbow': velocity reaches" in line and line.endswith("(exaggerate × 2.5, line 8)")
               for line in lines), lines
    assert any("joint 'elbow': acceleration reaches" in line and line.endswith(
        "(follow_through 2 Hz, damping 0.3, line 9)") for line in lines), lines


def test_bake_writes_the_principled_motion(tmp_path, capsys):
    base = BASE.format(method="pchip", ease="in_out")
    path = write(tmp_path, base + "modifiers:\n  - exaggerate: {factor: 1.5}\n  - overlap: 0.1\n", "a.yaml")
    out = tmp_path / "a.csv"
    assert main(["bake", str(path), "-o", str(out)]) == 0
    capsys.readouterr()
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    x = motion_of(tmp_path, base, "plain.yaml")
    t = rows[:, 0]
    assert t[0] == pytest.approx(0.5) and t[-1] == pytest.approx(2.5 + 0.2)   # grown by (3 - 1) × 0.1 s
    r = np.array([0, 10, -5])
    for k in range(3):
        held = x.sample(np.maximum(t - 0.1 * k, 0.5))[:, k]
        np.testing.assert_allclose(rows[:, 1 + k], r[k] + 1.5 * (held - r[k]), rtol=1e-9, atol=1e-9)   # 10 digits


def test_check_fix_retimes_anticipation_keys_and_keeps_timing(tmp_path, capsys):
    """The anticipation (the whole move back in 0.2 s, 0.4 s after `timing`'s slope 2) is too fast for the
    shoulder: --fix stretches the segment to the inserted key and writes the keys back as the next key's `t` and
    the anticipation's `time`, through w⁻¹, the `timing` pairs untouched; the written file passes."""
    text = ("keyframes:\n  - t: 0\n    pose: {shoulder: 0}\n    ease: out\n"
            "    anticipate: {amount: 1, time: 0.2}\n  - t: 1\n    pose: {shoulder: 40}\n    ease: in\n"
            "timing: [[0, 0], [1, 2]]\n")
    path = write(tmp_path, text, "a.yaml")
    out = tmp_path / "fixed.yaml"
    assert main(["check", str(path), "--robot", "arm"]) == 1
    assert main(["check", str(path), "--robot", "arm", "--fix", "-o", str(out)]) == 0
    said = capsys.readouterr().out
    assert f"{out}: written: {path} retimed, 1 of 2 segments slowed" in said, said     # key 0 to the inserted key
    written = out.read_text()
    assert "timing: [[0, 0], [1, 2]]" in written and "amount: 1," in written
    t1 = float(written.split("  - t: ")[2].split("\n")[0])
    a = float(written.split("time: ")[1].split("}")[0])
    assert t1 > 1 and a > 0.2
    from servotween.controller.document.principles.keyed import keyed_animation

    keyed = keyed_animation(load_animation(out))
    slope = 2.0 / 1.0
    w = [min(t, 1) * slope + max(t - 1, 0) for t in (0, a, t1)]       # the keys, moved by w by hand
    np.testing.assert_allclose([k.t for k in keyed.keyframes], w, atol=1e-9)


def test_preview_draws_the_curve_as_keyed_beneath_the_curve_as_played(tmp_path):
    from servotween.controller.cli.preview import preview_figure

    base = BASE.format(method="pchip", ease="in_out")
    path = write(tmp_path, base + "modifiers:\n  - exaggerate: {factor: 1.5}\n", "a.yaml")
    fig = preview_figure(path, dpi=40)
    keyed = motion_of(tmp_path, base, "plain.yaml")
    position_axes = fig.axes[0::2]
    for c, ax in enumerate(position_axes):
        (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == "keyed"]
        t, y = line.get_xdata(), line.get_ydata()
        np.testing.assert_allclose(y, keyed.sample(t)[:, c], atol=1e-9)
        assert line.get_linestyle() != "-" and line.get_zorder() < 2 and line.get_linewidth() < 1.8   # dotted, thin, beneath
    plain = preview_figure(write(tmp_path, base, "b.yaml"), dpi=40)
    assert not [ln for ax in plain.axes for ln in ax.get_lines() if ln.get_gid() == "keyed"]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "as keyed (before modifiers and layers)" in labels
