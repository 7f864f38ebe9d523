"""Rotations in servotween.interp: quaternion algebra, Euler conventions, RotationCurve.

scipy.spatial.transform is the oracle (tests only; interp itself is numpy only).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from servotween.interp.errors import InterpolationError
from servotween.interp.euler import (
    euler_alternate,
    euler_from_quat,
    euler_rates,
    quat_from_euler,
    unwrap,
)
from servotween.interp.quaternion import (
    quat_angle,
    quat_conjugate,
    quat_exp,
    quat_from_matrix,
    quat_from_rotvec,
    quat_inverse,
    quat_log,
    quat_multiply,
    quat_normalize,
    quat_power,
    quat_rotate,
    quat_shortest_path,
    quat_to_matrix,
    quat_to_rotvec,
    slerp,
)
from servotween.interp.rotation_curve import RotationCurve

SEQS = [s for a, b, c in itertools.product("xyz", repeat=3) if a != b and b != c
        for s in (a + b + c, (a + b + c).upper())]
PROPER = {s for s in SEQS if s[0].lower() == s[2].lower()}


def R(q) -> Rotation:
    return Rotation.from_quat(q, scalar_first=True)


def assert_same_rotation(a, b, atol=1e-12):
    """Component-wise after aligning signs (stricter than |dot| ≈ 1, which is only quadratic)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(a, sign * b, rtol=0, atol=atol)


def random_quats(rng, n):
    return quat_normalize(rng.normal(size=(n, 4)))


coord = st.floats(-1, 1, allow_nan=False)
quats = st.tuples(coord, coord, coord, coord).map(np.array).filter(lambda q: np.linalg.norm(q) > 0.1)


# ---------------------------------------------------------------- quaternion algebra

def test_algebra_matches_scipy():
    rng = np.random.default_rng(0)
    p, q = random_quats(rng, 500), random_quats(rng, 500)
    v = rng.normal(size=(500, 3))
    assert_same_rotation(quat_multiply(p, q), (R(p) * R(q)).as_quat(scalar_first=True))
    assert_same_rotation(quat_conjugate(q), R(q).inv().as_quat(scalar_first=True))
    np.testing.assert_allclose(quat_to_matrix(q), R(q).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(quat_rotate(q, v), R(q).apply(v), atol=1e-13)
    canon = np.where(q[:, :1] < 0, -q, q)
    np.testing.assert_allclose(quat_to_rotvec(canon), R(q).as_rotvec(), atol=1e-13)
    assert_same_rotation(quat_from_rotvec(R(q).as_rotvec()), q)
    np.testing.assert_allclose(quat_angle(p, q), (R(p).inv() * R(q)).magnitude(), atol=1e-13)
    inv = quat_inverse(3.0 * q)
    np.testing.assert_allclose(quat_multiply(3.0 * q, inv), np.tile([1.0, 0, 0, 0], (500, 1)), atol=1e-14)


def test_from_matrix_round_trip_including_half_turns():
    rng = np.random.default_rng(1)
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 100), np.pi - 10.0 ** -rng.uniform(0, 12, 100)])
    q = quat_from_rotvec(axes * angles[:, None])
    q2 = quat_from_matrix(quat_to_matrix(q))
    assert np.all(q2[:, 0] >= 0)
    assert_same_rotation(q2, q, atol=1e-12)
    assert quat_from_matrix(np.eye(3)).shape == (4,)


def test_exp_log_exact_near_identity():
    r = np.array([[1e-100, 0, 0], [3e-12, -1e-12, 2e-12], [1e-6, 2e-6, 0], [0, 0, 0]])
    q = quat_from_rotvec(r)
    np.testing.assert_allclose(quat_to_rotvec(q), r, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(quat_exp(np.zeros(3)), [1, 0, 0, 0])
    np.testing.assert_array_equal(quat_log(np.array([1.0, 0, 0, 0])), [0, 0, 0])


def test_power():
    rng = np.random.default_rng(2)
    q = random_quats(rng, 100)
    q = np.where(q[:, :1] < 0, -q, q)
    half = quat_power(q, 0.5)
    assert_same_rotation(quat_multiply(half, half), q)
    np.testing.assert_allclose(quat_angle(quat_power(q, 0.3), np.array([1.0, 0, 0, 0])),
                               0.3 * quat_angle(q, np.array([1.0, 0, 0, 0])), atol=1e-13)


def test_shortest_path_flips_signs_only():
    rng = np.random.default_rng(3)
    q = random_quats(rng, 50)
    s = quat_shortest_path(q)
    assert np.all(np.sum(s[1:] * s[:-1], axis=1) >= 0)
    assert_same_rotation(s, q)
    np.testing.assert_array_equal(s[0], q[0])


def test_normalize_errors():
    with pytest.raises(InterpolationError, match="^quaternion 2 has zero norm$"):
        quat_normalize([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(InterpolationError, match=r"^quaternion 1 is not finite: \[nan, 0.0, 0.0, 1.0\]$"):
        quat_normalize([[1, 0, 0, 0], [np.nan, 0, 0, 1]])
    with pytest.raises(InterpolationError, match="^quaternion has zero norm$"):
        quat_normalize([0, 0, 0, 0])
    with pytest.raises(InterpolationError, match=r"shape \(4,\) or \(n, 4\), got \(3,\)"):
        quat_normalize([1, 0, 0])


# ---------------------------------------------------------------- slerp

def test_slerp_matches_scipy_for_all_angles():
    rng = np.random.default_rng(4)
    u = np.linspace(0, 1, 101)
    # generic pairs, near-identical pairs (incl. dot > 0.9995) and near-opposite pairs
    for half in [None, 1e-10, 1e-7, 0.01, 0.03, np.pi / 2 - 1e-6]:
        for _ in range(20):
            q0 = random_quats(rng, 1)[0]
            if half is None:
                q1 = random_quats(rng, 1)[0]
            else:
                axis = rng.normal(size=3)
                q1 = quat_multiply(q0, quat_exp(half * axis / np.linalg.norm(axis)))
            ref = Slerp([0, 1], R(np.stack([q0, q1])))(u).as_quat(scalar_first=True)
            assert_same_rotation(slerp(q0, q1, u), ref, atol=1e-12)


def test_slerp_negates_q1_when_dot_negative():
    q0 = np.array([1.0, 0, 0, 0])
    q1 = -quat_from_rotvec([0, 0, np.radians(100)])  # w < 0: the 260° way if not negated
    mid = slerp(q0, q1, 0.5)
    assert quat_angle(q0, mid) == pytest.approx(np.radians(50), abs=1e-12)


@settings(max_examples=150, deadline=None)
@given(quats, quats, st.floats(0, 1))
def test_slerp_unit_norm_and_endpoints(a, b, u):
    q0, q1 = quat_normalize(a), quat_normalize(b)
    out = slerp(q0, q1, u)
    assert abs(np.linalg.norm(out) - 1) < 1e-12
    assert_same_rotation(slerp(q0, q1, 0.0), q0)
    assert_same_rotation(slerp(q0, q1, 1.0), q1)


@settings(max_examples=100, deadline=None)
@given(quats, quats)
def test_slerp_takes_the_short_way(a, b):
    q0, q1 = quat_normalize(a), quat_normalize(b)
    total = quat_angle(q0, q1)
    assert total <= np.pi + 1e-12
    path = slerp(q0, q1, np.linspace(0, 1, 201))
    from_start = quat_angle(q0[None], path)
    # proportional to u (constant speed along one great circle), never beyond the shortest angle
    np.testing.assert_allclose(from_start, np.linspace(0, 1, 201) * total, atol=1e-9)
    assert np.sum(quat_angle(path[:-1], path[1:])) == pytest.approx(total, abs=1e-9)


# ---------------------------------------------------------------- Euler angles

@pytest.mark.parametrize("seq", SEQS)
def test_euler_matches_scipy(seq):
    rng = np.random.default_rng(abs(hash(seq)) % 2**32)
    angles = rng.uniform(-np.pi, np.pi, (300, 3))
    np.testing.assert_allclose(quat_from_euler(angles, seq),
                               Rotation.from_euler(seq, angles).as_quat(scalar_first=True), atol=1e-15)
    q = random_quats(rng, 300)
    np.testing.assert_allclose(euler_from_quat(q, seq), R(q).as_euler(seq), atol=1e-13)
    assert quat_from_euler(angles[0], seq).shape == (4,)
    assert euler_from_quat(q[0], seq).shape == (3,)


@pytest.mark.parametrize("seq", SEQS)
def test_euler_near_and_at_gimbal_lock(seq):
    rng = np.random.default_rng(abs(hash(seq + "g")) % 2**32)
    singular = [0.0, np.pi] if seq in PROPER else [-np.pi / 2, np.pi / 2]
    angles = rng.uniform(-np.pi, np.pi, (400, 3))
    offsets = np.concatenate([np.zeros(100), rng.choice([-1, 1], 300) * 10.0 ** -rng.uniform(3, 10, 300)])
    angles[:, 1] = rng.choice(singular, 400) + offsets
    if seq in PROPER:  # keep the second angle in its range [0, π]
        angles[:, 1] = np.where(angles[:, 1] < 0, -angles[:, 1], angles[:, 1])
        angles[:, 1] = np.where(angles[:, 1] > np.pi, 2 * np.pi - angles[:, 1], angles[:, 1])
    q = quat_from_euler(angles, seq)
    ours = euler_from_quat(q, seq)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns on gimbal lock; we do not
        theirs = R(q).as_euler(seq)
    # compared as rotations: exact unless within scipy's lock threshold (1e-7 rad), treated as locked
    back = quat_from_euler(ours, seq)
    far = np.abs(offsets) > 1e-6
    assert_same_rotation(back[far], q[far], atol=1e-10)
    assert_same_rotation(back, q, atol=1e-7)
    diff = (ours - theirs + np.pi) % (2 * np.pi) - np.pi                # and angle by angle, mod 2π
    np.testing.assert_allclose(diff, 0, atol=1e-9)
    exact = offsets == 0
    np.testing.assert_array_equal(ours[exact, 2], 0.0)  # locked: third angle 0, like scipy


def test_euler_gimbal_lock_does_not_warn():
    q = quat_from_euler([0.3, np.pi / 2, 0.2], "ZYX")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = euler_from_quat(q, "ZYX")
    np.testing.assert_allclose(out, [0.1, np.pi / 2, 0.0], atol=1e-12)


@pytest.mark.parametrize("seq", SEQS)
def test_euler_alternate_is_the_same_rotation(seq):
    angles = np.random.default_rng(5).uniform(-np.pi, np.pi, (50, 3))
    assert_same_rotation(quat_from_euler(euler_alternate(angles, seq), seq), quat_from_euler(angles, seq))


@pytest.mark.parametrize("bad", ["ZYQ", "ZZX", "XyZ", "zy", "xyzx", "", 3])
def test_bad_euler_sequence(bad):
    msg = (f"unknown Euler sequence {bad!r}: expected 3 of x,y,z (lowercase extrinsic) or X,Y,Z "
           "(uppercase intrinsic), no two consecutive alike")
    with pytest.raises(InterpolationError) as err:
        quat_from_euler([0, 0, 0], bad)
    assert str(err.value) == msg


def test_bad_euler_angles():
    with pytest.raises(InterpolationError, match=r"shape \(3,\) or \(n, 3\), got \(2,\)"):
        quat_from_euler([0, 0], "ZYX")
    with pytest.raises(InterpolationError, match=r"Euler angles 1 not finite: \[0.0, inf, 0.0\]"):
        quat_from_euler([[0, 0, 0], [0, np.inf, 0]], "ZYX")


# ---------------------------------------------------------------- unwrap

@pytest.mark.parametrize("seq", ["ZYX", "xyz", "ZXZ", "yxy"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_unwrap_slow_spin_past_180(seq, axis):
    """A 2-turn spin of one angle: raw Euler angles jump by 2π (or flip branch), unwrapped ones do not."""
    n = 721
    spin = np.linspace(-np.pi / 3, 4 * np.pi, n)
    angles = np.tile([0.4, 0.7, -0.3], (n, 1))
    angles[:, axis] = spin
    q = quat_from_euler(angles, seq)
    raw = euler_from_quat(q, seq)
    out = unwrap(raw, seq, ref=angles[0])
    step = np.abs(np.diff(out, axis=0)).max()
    assert step < 2 * (spin[1] - spin[0]) + 1e-9
    assert np.abs(np.diff(raw, axis=0)).max() > 3  # the raw angles did jump
    assert_same_rotation(quat_from_euler(out, seq), q)
    np.testing.assert_allclose(out[0], angles[0], atol=1e-12)


def test_unwrap_gimbal_hold_keeps_reference_split():
    """Holding a pose with pitch exactly 90°: scipy would command roll 0; unwrap keeps the keyed roll."""
    key = np.array([0.5, np.pi / 2, 0.3])
    raw = euler_from_quat(np.tile(quat_from_euler(key, "ZYX"), (5, 1)), "ZYX")
    np.testing.assert_allclose(raw[:, 2], 0.0)
    np.testing.assert_allclose(unwrap(raw, "ZYX", ref=key), np.tile(key, (5, 1)), atol=1e-12)


def test_unwrap_reference_picks_the_turn():
    raw = np.array([[0.1, 0.2, 0.3]])
    np.testing.assert_allclose(unwrap(raw, "ZYX", ref=[2 * np.pi, 0, 0]), [[0.1 + 2 * np.pi, 0.2, 0.3]])


# ---------------------------------------------------------------- Euler rates

@pytest.mark.parametrize("seq", SEQS)
def test_euler_rates_invert_angular_velocity(seq):
    rng = np.random.default_rng(abs(hash(seq + "r")) % 2**32)
    a = rng.uniform(-np.pi, np.pi, (20, 3))
    a[:, 1] = rng.uniform(0.3, np.pi - 0.3, 20) if seq in PROPER else rng.uniform(-1.2, 1.2, 20)
    rate = rng.normal(size=(20, 3))
    h = 1e-6
    q0, q1 = quat_from_euler(a - h * rate, seq), quat_from_euler(a + h * rate, seq)
    w_body = quat_to_rotvec(quat_multiply(quat_conjugate(q0), q1)) / (2 * h)
    w_world = quat_to_rotvec(quat_multiply(q1, quat_conjugate(q0))) / (2 * h)
    np.testing.assert_allclose(euler_rates(a, w_body, seq), rate, atol=1e-8)
    np.testing.assert_allclose(euler_rates(a, w_world, seq, frame="world"), rate, atol=1e-8)


def test_euler_rates_gimbal_lock_raises():
    with pytest.raises(InterpolationError, match=r"^Euler rates undefined at sample 1: 'ZYX' angles "
                                                 r"\[0.0, 1.5707963267948966, 0.0\] are in gimbal lock"):
        euler_rates([[0, 0, 0], [0, np.pi / 2, 0]], [[1, 0, 0], [1, 0, 0]], "ZYX")


# ---------------------------------------------------------------- RotationCurve

def uneven_keys(rng, k=8):
    return np.cumsum(rng.uniform(0.05, 2.0, k)) - 1.0, random_quats(rng, k)


def test_slerp_curve_matches_scipy_uneven_keys():
    rng = np.random.default_rng(6)
    x, q = uneven_keys(rng, 12)
    curve = RotationCurve(x, q)
    t = np.linspace(x[0] - 0.5, x[-1] + 0.5, 10001)
    ref = Slerp(x, R(q))(np.clip(t, x[0], x[-1])).as_quat(scalar_first=True)
    assert_same_rotation(curve(t), ref, atol=1e-9)
    assert curve.span == (x[0], x[-1])
    np.testing.assert_array_equal(curve.x, x)
    assert curve.times is curve.x


def test_slerp_curve_angular_velocity_is_constant_per_segment():
    rng = np.random.default_rng(7)
    x, q = uneven_keys(rng, 6)
    curve = RotationCurve(x, q)
    t = np.linspace(x[0], x[-1], 3001)
    seg = np.clip(np.searchsorted(x, t, side="right") - 1, 0, len(x) - 2)
    rel = (R(q[:-1]).inv() * R(q[1:])).as_rotvec() / np.diff(x)[:, None]  # scipy: shortest rotvec
    np.testing.assert_allclose(curve.angular_velocity(t), rel[seg], atol=1e-12)


@pytest.mark.parametrize("method", ["slerp", "squad"])
@pytest.mark.parametrize("frame", ["body", "world"])
def test_angular_velocity_matches_finite_differences(method, frame):
    rng = np.random.default_rng(8)
    x, q = uneven_keys(rng, 8)
    curve = RotationCurve(x, q, method)
    t = np.linspace(x[0], x[-1], 4001)
    t = t[np.min(np.abs(t[:, None] - x[None]), axis=1) > 1e-5]  # slerp has corners at keys
    h = 1e-6
    qa, qb = curve(t - h), curve(t + h)
    rel = quat_multiply(quat_conjugate(qa), qb) if frame == "body" else quat_multiply(qb, quat_conjugate(qa))
    fd = quat_to_rotvec(rel) / (2 * h)  # central difference: O(h²) + rounding ~1e-10/h
    np.testing.assert_allclose(curve.angular_velocity(t, frame=frame), fd, atol=2e-8)


def test_squad_matches_reference_formula():
    """The reference's literal formula (with shortest-path slerp) for key steps up to ~70°.

    (For large steps the inner points s_i, s_i+1 can end up with a negative dot; RotationCurve then
    keeps the signs of the keys instead of re-flipping, which keeps it continuous — see the property
    test below.)
    """
    rng = np.random.default_rng(9)
    x = np.cumsum(rng.uniform(0.05, 2.0, 7))
    steps = rng.normal(size=(6, 3))
    steps *= rng.uniform(0.05, 0.6, (6, 1)) / np.linalg.norm(steps, axis=1, keepdims=True)
    q = [random_quats(rng, 1)[0]]
    for v in steps:
        q.append(quat_multiply(q[-1], quat_exp(v)))
    q = np.array(q)
    curve = RotationCurve(x, q, "squad")
    # inner points from scipy: log(p) = rotvec(p)/2
    rv = lambda a, b: (R(a).inv() * R(b)).as_rotvec() / 2  # noqa: E731
    s = q.copy()
    for i in range(1, len(q) - 1):
        s[i] = (R(q[i]) * Rotation.from_rotvec(-2 * (rv(q[i], q[i + 1]) + rv(q[i], q[i - 1])) / 4)
                ).as_quat(scalar_first=True)
    s *= np.sign(np.sum(s * q, axis=1))[:, None]  # s_i carries the sign of q_i (scipy may flip it)
    for i in range(len(x) - 1):
        u = np.linspace(0, 1, 51)
        t = x[i] + u * (x[i + 1] - x[i])
        ref = slerp(slerp(q[i], q[i + 1], u), slerp(s[i], s[i + 1], u), 2 * u * (1 - u))
        assert_same_rotation(curve(t), ref, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(quats, min_size=2, max_size=6),
       st.lists(st.floats(0.05, 3.0), min_size=6, max_size=6),
       st.sampled_from(["slerp", "squad"]))
@example([np.array([0.0, 0, 0, 1]), np.array([0.0, 0, 0, 1]), np.array([0.0, 0, 1, 0])], [1.0] * 6,
         "squad")  # a 180° key step: re-flipping signs inside squad made this jump
@example([np.array([0.0, 0, 0, 1]), np.array([1.0, 0, 0, 1]), np.array([1.0, 0, 0, 1])],
         [3.0, 0.05078125, 1, 1, 1, 1], "squad")  # uneven keys: sharp speed peak after a key
def test_curve_passes_through_keys_unit_and_continuous(keys, steps, method):
    q = np.stack(keys)
    x = np.concatenate([[0.0], np.cumsum(steps[: len(q) - 1])])
    curve = RotationCurve(x, q, method)
    assert_same_rotation(curve(x), quat_normalize(q), atol=1e-12)
    t = np.linspace(-0.5, x[-1] + 0.5, 2001)
    out = curve(t)
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-12)
    # continuity (incl. across keys): the step between samples is bounded by the peak angular speed
    # (taken on a 10x finer grid with the keys, as the peak can fall between samples)
    fine = np.union1d(np.linspace(t[0], t[-1], 20001), x)
    speed = np.linalg.norm(curve.angular_velocity(fine), axis=1).max()
    dt = t[1] - t[0]
    assert np.all(quat_angle(out[:-1], out[1:]) <= speed * dt * 1.02 + 1e-12)
    eps = 1e-9
    assert np.all(quat_angle(curve(x[1:-1] - eps), curve(x[1:-1] + eps)) < 1e-6)


def test_squad_is_c1_for_even_keys():
    rng = np.random.default_rng(10)
    q = random_quats(rng, 6)
    x = np.arange(6.0) * 0.7
    curve = RotationCurve(x, q, "squad")
    eps = 1e-9
    left, right = curve.angular_velocity(x[1:-1] - eps), curve.angular_velocity(x[1:-1] + eps)
    np.testing.assert_allclose(left, right, atol=1e-6)
    slerp_curve = RotationCurve(x, q)  # slerp has a velocity corner at every interior key
    assert np.all(np.linalg.norm(slerp_curve.angular_velocity(x[1:-1] - eps)
                                 - slerp_curve.angular_velocity(x[1:-1] + eps), axis=1) > 1e-3)


def test_hold_outside_span_and_shapes():
    q = quat_from_euler(np.array([[0, 0, 0], [1, 0.2, 0], [2, 0, 0.3]]), "ZYX")
    curve = RotationCurve([1.0, 2.0, 4.0], q, "squad")
    assert curve(0.0).shape == (4,)
    assert_same_rotation(curve(-3.0), q[0])
    assert_same_rotation(curve(9.0), q[2])
    np.testing.assert_array_equal(curve.angular_velocity([0.5, 4.5]), np.zeros((2, 3)))
    assert curve.angular_velocity(2.5).shape == (3,)
    assert curve(np.zeros((2, 3))).shape == (2, 3, 4)
    assert curve.euler(2.5, "ZYX").shape == (3,)


def test_single_key_is_constant():
    curve = RotationCurve([2.0], [[0, 0, 0, 2.0]])
    np.testing.assert_array_equal(curve([0.0, 2.0, 5.0]), np.tile([0, 0, 0, 1.0], (3, 1)))
    np.testing.assert_array_equal(curve.angular_velocity([0.0, 2.0]), np.zeros((2, 3)))
    assert curve.span == (2.0, 2.0)


def test_curve_euler_is_continuous_over_spin_past_180():
    """A head turning 1.5 turns in yaw with some pitch: the yaw joint must count on, not jump."""
    yaw = np.radians([0, 100, 200, 300, 400, 540])
    keys = quat_from_euler(np.stack([yaw, np.full(6, 0.2), np.full(6, -0.1)], axis=1), "ZYX")
    for method in ["slerp", "squad"]:
        curve = RotationCurve(np.arange(6.0), keys, method)
        t = np.linspace(-0.5, 5.5, 3001)
        angles = curve.euler(t, "ZYX")
        assert np.abs(np.diff(angles, axis=0)).max() < 0.01
        np.testing.assert_allclose(angles[-1], [yaw[-1], 0.2, -0.1], atol=1e-12)
        assert_same_rotation(quat_from_euler(angles, "ZYX"), curve(t))


def test_curve_short_way_between_keys():
    """Keys given with opposite signs still turn the short way (100°, not 260°)."""
    q1 = -quat_from_rotvec([0, 0, np.radians(100)])
    curve = RotationCurve([0.0, 1.0], [[1, 0, 0, 0], q1])
    np.testing.assert_allclose(curve.angular_velocity(0.5), [0, 0, np.radians(100)], atol=1e-12)


@pytest.mark.parametrize("args, msg", [
    (([0.0, 1.0, 1.0], np.eye(4)[:3]), r"^times must be strictly increasing: t\[2\] = 1.0 <= t\[1\] = 1.0$"),
    (([0.0, np.nan], np.eye(4)[:2]), r"^times must be finite: t\[1\] = nan$"),
    (([0.0, 1.0, 2.0], [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]]), r"^quaternion 2 has zero norm$"),
    (([0.0, 1.0], np.eye(4)[:3]), r"^key quaternions must have shape \(2, 4\) for 2 key times, got \(3, 4\)$"),
    (([], np.zeros((0, 4))), r"^key times must be a non-empty 1-D array, got shape \(0,\)$"),
])
def test_curve_bad_input(args, msg):
    with pytest.raises(InterpolationError, match=msg):
        RotationCurve(*args)


def test_curve_bad_method_and_times():
    with pytest.raises(InterpolationError, match="^unknown rotation interpolation 'cubic': expected slerp or squad$"):
        RotationCurve([0.0, 1.0], np.eye(4)[:2], "cubic")
    curve = RotationCurve([0.0, 1.0], np.eye(4)[:2])
    with pytest.raises(InterpolationError, match=r"^evaluation times must be finite: t\[1\] = nan$"):
        curve([0.0, np.nan])
    with pytest.raises(InterpolationError, match="^frame must be 'body' or 'world', got 'fixed'$"):
        curve.angular_velocity(0.5, frame="fixed")
    with pytest.raises(InterpolationError, match="unknown Euler sequence 'ZYQ'"):
        curve.euler(0.5, "ZYQ")


# -- slow-in / slow-out on rotation channels ---------------------------------------------------------

def _eased_case(method, curves):
    rng = np.random.default_rng(21)
    t = np.cumsum(rng.uniform(0.4, 2.0, 6))
    q = Rotation.from_rotvec(rng.normal(scale=0.8, size=(6, 3))).as_quat(scalar_first=True)
    arrive = np.array([False, True, False, True, True, True])
    leave = np.array([True, True, False, False, False, False])
    return t, q, arrive, leave, RotationCurve(t, q, method, arrive=arrive, leave=leave, ease_curves=curves)


@pytest.mark.parametrize("method", ["slerp", "squad"])
@pytest.mark.parametrize("curves", ["min_jerk", ["sine", None, "quad", "cubic", "quint", "sine"]])
def test_eased_rotation_keys_are_at_rest_and_free_keys_keep_their_rate(method, curves):
    t, q, arrive, leave, eased = _eased_case(method, curves)
    plain = RotationCurve(t, q, method)
    eps = 1e-9
    for k in range(t.size):
        before, after = np.array([t[k] - eps]), np.array([t[k] + eps])
        if k > 0:
            w = eased.angular_velocity(before)[0]
            want = 0.0 if arrive[k] else plain.angular_velocity(before)[0]
            np.testing.assert_allclose(w, want, atol=1e-6)
        if k < t.size - 1:
            w = eased.angular_velocity(after)[0]
            want = 0.0 if leave[k] else plain.angular_velocity(after)[0]
            np.testing.assert_allclose(w, want, atol=1e-6)
    # the keys and each segment's path are kept: only the timing within a segment changes
    assert np.allclose(np.abs(np.sum(eased(t) * plain(t), axis=1)), 1.0, atol=1e-12)
    tt = np.linspace(t[0], t[-1], 2001)
    i = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, t.size - 2)
    seg_grid = [np.linspace(t[j], t[j + 1], 4001) for j in range(t.size - 1)]
    for j in range(t.size - 1):
        on = plain(seg_grid[j])
        got = eased(tt[i == j])
        nearest = np.max(np.abs(got @ on.T), axis=1)         # |cos(half angle)| to the plain path
        assert np.all(nearest > np.cos(2e-3))


@pytest.mark.parametrize("method", ["slerp", "squad"])
def test_eased_angular_velocity_is_the_derivative_of_the_orientation(method):
    t, q, _, _, eased = _eased_case(method, ["sine", None, "quad", "cubic", "quint", "sine"])
    tt = np.linspace(t[0] + 0.01, t[-1] - 0.01, 301)
    h = 1e-6
    dq = quat_multiply(quat_conjugate(eased(tt - h)), eased(tt + h))
    finite = 2 * quat_log(dq) / (2 * h)                          # body rate by central difference
    np.testing.assert_allclose(eased.angular_velocity(tt), finite, atol=2e-5)


def test_rotation_ease_arguments_are_checked():
    t, q = [0.0, 1.0, 2.0], np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    with pytest.raises(InterpolationError, match="unknown ease curve 'sin'"):
        RotationCurve(t, q, arrive=np.array([False, True, False]), ease_curves="sin")
    with pytest.raises(InterpolationError, match=r"arrive flags must be a bool array of shape \(3,\)"):
        RotationCurve(t, q, arrive=np.array([True, False]))


def test_nearest_to_moves_by_whole_turns_and_to_the_other_triple_where_that_is_nearer():
    from servotween.interp import euler_alternate, nearest_to, quat_from_euler

    rng = np.random.default_rng(7)
    ref = rng.uniform(-6, 6, (200, 3))
    raw = ref + rng.normal(0, 0.05, ref.shape) + 2 * np.pi * rng.integers(-3, 4, ref.shape)
    moved = nearest_to(raw, ref)
    turns = (moved - raw) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)          # by whole turns
    assert np.abs(moved - ref).max() <= np.pi                             # to the nearest
    other = euler_alternate(raw, "ZYX")                   # the same rotations, written the other way
    near = nearest_to(other, ref, "ZYX")
    assert np.abs(near - ref).max() < 0.3                 # found back near the reference
    q, q0 = quat_from_euler(near, "ZYX"), quat_from_euler(raw, "ZYX")
    np.testing.assert_allclose(np.abs(np.sum(q * q0, axis=1)), 1.0, atol=1e-12)   # and still those rotations
