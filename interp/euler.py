"""Euler angles ↔ quaternions in scipy's convention, continuity over time, and Euler rates.

A sequence is 3 axis letters, no two consecutive alike: uppercase ``"ZYX"`` is *intrinsic* (rotate about
the moving body axes Z, then Y, then X: ``R = R_Z(a) R_Y(b) R_X(c)``), lowercase ``"xyz"`` is *extrinsic*
(about the fixed axes x, then y, then z: ``R = R_z(c) R_y(b) R_x(a)``). That gives 12 Tait-Bryan
(``"ZYX"``) and 12 proper Euler (``"ZXZ"``) sequences, each intrinsic or extrinsic: the 24 conventions of
``scipy.spatial.transform.Rotation.from_euler`` / ``as_euler``. Angles are radians; quaternions are
scalar first ``(w, x, y, z)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ._checks import real_array
from .errors import InterpolationError
from .quaternion import quat_multiply, quat_normalize, quat_rotate, quat_to_matrix

_AXES = "xyz"


def _parse_seq(seq) -> tuple[list[int], bool]:
    """Axis indices (0..2) of ``seq`` and whether it is intrinsic."""
    ok = (isinstance(seq, str) and len(seq) == 3 and (seq.islower() or seq.isupper())
          and all(c in _AXES for c in seq.lower()) and seq[0] != seq[1] and seq[1] != seq[2])
    if not ok:
        raise InterpolationError(
            f"unknown Euler sequence {seq!r}: expected 3 of x,y,z (lowercase extrinsic) or X,Y,Z "
            "(uppercase intrinsic), no two consecutive alike")
    return [_AXES.index(c) for c in seq.lower()], seq.isupper()


def _as_angles(angles, what: str = "Euler angles") -> np.ndarray:
    a = real_array(angles, what)
    if a.ndim not in (1, 2) or a.shape[-1] != 3:
        raise InterpolationError(f"{what} must have shape (3,) or (n, 3), got {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a.reshape(-1, 3)).all(axis=1))
    if bad.size:
        where = "" if a.ndim == 1 else f" {bad[0]}"
        raise InterpolationError(f"{what}{where} not finite: {a.reshape(-1, 3)[bad[0]].tolist()}")
    return a


def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    """Quaternions (n, 4) of rotations by ``angle`` (n,) about basis axis ``axis``."""
    q = np.zeros(angle.shape + (4,))
    q[..., 0] = np.cos(angle / 2)
    q[..., 1 + axis] = np.sin(angle / 2)
    return q


def quat_from_euler(angles, seq: str) -> np.ndarray:
    """Unit quaternions of Euler angles, as ``Rotation.from_euler(seq, angles)``.

    Args:
        angles: radians, shape (3,) or (n, 3), in the order of the letters of ``seq``.
        seq: e.g. ``"ZYX"`` (intrinsic) or ``"xyz"`` (extrinsic), see the module docstring.
    Returns:
        shape (4,) or (n, 4), scalar first.
    """
    axes, intrinsic = _parse_seq(seq)
    a = _as_angles(angles)
    q = _elementary(axes[0], a[..., 0])
    for i in (1, 2):
        e = _elementary(axes[i], a[..., i])
        q = quat_multiply(q, e) if intrinsic else quat_multiply(e, q)
    return q


def euler_from_quat(q, seq: str) -> np.ndarray:
    """Euler angles of quaternions, as ``Rotation.as_euler(seq)`` (Bernardes & Viollet 2022).

    Ranges: first and third angle in [-π, π); second in [-π/2, π/2] (Tait-Bryan) or [0, π] (proper).
    At gimbal lock (second angle within 1e-7 rad of its singular value) only the sum or difference of
    the first and third angle is defined: like scipy, the third angle is set to 0 — but silently (scipy
    warns).

    Args:
        q: quaternions, shape (4,) or (n, 4), scalar first; normalised here (zero norm raises).
        seq: Euler sequence.
    Returns:
        radians, shape (3,) or (n, 3).
    """
    i, j, k = axes = _parse_seq(seq)[0]
    extrinsic = seq.islower()
    q = quat_normalize(q)
    if not extrinsic:
        i, j, k = axes[::-1]
    proper = i == k
    if proper:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2
    w, v = q[..., 0], q[..., 1:]
    if proper:
        a, b, c, d = w, v[..., i], v[..., j], v[..., k] * sign
    else:
        a, b, c, d = (w - v[..., j], v[..., i] + v[..., k] * sign,
                      v[..., j] + w, v[..., k] * sign - v[..., i])

    second = 2 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum, half_diff = np.arctan2(b, a), np.arctan2(d, c)
    at_zero, at_pi = np.abs(second) <= 1e-7, np.abs(second - np.pi) <= 1e-7
    regular = ~(at_zero | at_pi)
    # In gimbal lock the whole free rotation goes to the angle that is "first" in the extrinsic order.
    locked = np.where(at_zero, 2 * half_sum, 2 * half_diff * (-1 if extrinsic else 1))
    first_e = np.where(regular, half_sum - half_diff, locked if extrinsic else 0.0)
    third_e = np.where(regular, half_sum + half_diff, 0.0 if extrinsic else locked)
    if not proper:
        third_e = third_e * sign
        second = second - np.pi / 2
    out = np.stack([first_e, second, third_e] if extrinsic else [third_e, second, first_e], axis=-1)
    return (out + np.pi) % (2 * np.pi) - np.pi


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def euler_alternate(angles, seq: str) -> np.ndarray:
    """The other Euler triple of the same rotation: ``(a+π, π−b, c+π)`` for Tait-Bryan sequences,
    ``(a+π, −b, c+π)`` for proper Euler ones. Shape (3,) or (n, 3), radians, not wrapped."""
    axes = _parse_seq(seq)[0]
    a = _as_angles(angles)
    second = -a[..., 1] if axes[0] == axes[2] else np.pi - a[..., 1]
    return np.stack([a[..., 0] + np.pi, second, a[..., 2] + np.pi], axis=-1)


def nearest_to(angles, ref, seq: str | None = None) -> np.ndarray:
    """``angles`` (shape (m, d), radians) moved by whole turns to the values nearest ``ref`` (same shape), row by
    row; with an Euler ``seq`` (d = 3) also to the other triple of the same rotation (:func:`euler_alternate`)
    where that one is nearer (by the sum of the angles' distances)."""
    raw, ref = np.asarray(angles, dtype=float), np.asarray(ref, dtype=float)
    best = raw + 2 * np.pi * np.round((ref - raw) / (2 * np.pi))
    if seq is not None:
        other = euler_alternate(raw, seq)
        other = other + 2 * np.pi * np.round((ref - other) / (2 * np.pi))
        closer = np.abs(other - ref).sum(axis=1) < np.abs(best - ref).sum(axis=1)
        best[closer] = other[closer]
    return best


def _locked(a: np.ndarray, seq: str) -> np.ndarray:
    """Gimbal-lock mask (n,) of angle rows (n, 3): second angle within ~1e-7 rad of singular."""
    axes = _parse_seq(seq)[0]
    s = np.sin(a[..., 1]) if axes[0] == axes[2] else np.cos(a[..., 1])
    return np.abs(s) <= 1e-7


def unwrap(angles, seq: str, ref=None) -> np.ndarray:
    """Make a time series of Euler angles continuous, for joints that must not jump.

    Every rotation has two Euler triples (:func:`euler_alternate`), each up to multiples of 2π.
    Sample by sample this picks the triple closest to the previous sample (the first sample: closest
    to ``ref`` if given, else as given), so a spin past ±180° keeps counting (190°, not −170°) and a
    pitch past 90° in ``"ZYX"`` continues to 91° instead of flipping yaw and roll by 180°. In gimbal
    lock only the sum or difference of the first and third angle is defined: there the third angle
    keeps the value of the previous regular sample (or ``ref``; for a series that starts locked, of
    the next regular sample) and the first angle takes the rest, so holding a locked pose does not
    snap a joint to 0. Vectorised: the triple a sample takes is a running parity of pairwise choices.

    Args:
        angles: radians, shape (n, 3), in time order.
        seq: the Euler sequence of ``angles``.
        ref: optional (3,) radians, e.g. the joints' current positions.
    Returns:
        shape (n, 3), radians; each row is the same rotation as the input row.
    """
    a = _as_angles(angles)
    if a.ndim != 2:
        raise InterpolationError(f"Euler angles must have shape (n, 3) to unwrap, got {a.shape}")
    if a.shape[0] == 0:
        return a.copy()
    if ref is not None:
        r = _as_angles(ref, "reference angles")
        if r.shape != (3,):
            raise InterpolationError(f"reference angles must have shape (3,), got {r.shape}")
        a = np.vstack([r, a])
    lock = _locked(a, seq)
    if ref is not None:
        lock[0] = False  # the reference is a target, not a rotation to re-express
    out = a.copy()
    free = np.flatnonzero(~lock)
    if free.size:
        fa = a[free]
        fb = euler_alternate(fa, seq)
        dist = lambda x, y: np.sum(_wrap(x - y) ** 2, axis=-1)  # noqa: E731
        # switch[m]: free sample m takes the other triple than free sample m-1 (the relation is
        # symmetric, so the parity of the running count of switches says which triple it takes).
        switch = dist(fa[1:], fa[:-1]) > dist(fb[1:], fa[:-1])
        parity = np.concatenate([[False], np.cumsum(switch) % 2 == 1])
        out[free] = np.where(parity[:, None], fb, fa)
        locked = np.flatnonzero(lock)
        if locked.size:
            idx = np.arange(len(a))
            prev = np.maximum.accumulate(np.where(lock, -1, idx))
            nxt = np.minimum.accumulate(np.where(lock, len(a), idx)[::-1])[::-1]
            src = np.where(prev >= 0, prev, nxt)[locked]
            out[locked] = _relock(a[locked], out[src, 2], seq)
    out = np.unwrap(out, axis=0)
    return out[1:] if ref is not None else out


def _relock(a: np.ndarray, third: np.ndarray, seq: str) -> np.ndarray:
    """Re-express gimbal-locked rows (m, 3) with the given third angles (m,), same rotations."""
    q = quat_from_euler(a, seq)
    delta = third - a[:, 2]
    cands = [np.stack([a[:, 0] + s * delta, a[:, 1], third], axis=-1) for s in (1.0, -1.0)]
    match = [np.abs(np.sum(quat_from_euler(c, seq) * q, axis=-1)) for c in cands]
    return np.where((match[0] >= match[1])[:, None], cands[0], cands[1])


def euler_axes(angles, seq: str, frame: Literal["body", "world"] = "body") -> np.ndarray:
    """Jacobian J (n, 3, 3) with ω = J · d(angles)/dt: column m is the unit axis of angle m.

    ``frame="body"``: ω and the columns in the rotated (body) frame; ``"world"``: in the fixed frame.
    """
    axes, intrinsic = _parse_seq(seq)
    a = _as_angles(angles)
    if frame not in ("body", "world"):
        raise InterpolationError(f"frame must be 'body' or 'world', got {frame!r}")
    eye = np.eye(3)
    order = [0, 1, 2] if intrinsic else [2, 1, 0]  # as intrinsic: R = R_o0 R_o1 R_o2
    cols: list[np.ndarray] = [eye[0]] * 3
    partial = np.zeros(a.shape[:-1] + (4,))
    partial[..., 0] = 1.0
    for m in order:  # world axis of angle m = (product of the earlier rotations) · e_axis
        cols[m] = quat_rotate(partial, eye[axes[m]])
        partial = quat_multiply(partial, _elementary(axes[m], a[..., m]))
    J = np.stack(cols, axis=-1)
    if frame == "body":
        J = np.swapaxes(quat_to_matrix(partial), -1, -2) @ J
    return J


def euler_rates(angles, omega, seq: str, frame: Literal["body", "world"] = "body",
                tol: float = 1e-9) -> np.ndarray:
    """Euler angle rates d(angles)/dt (rad/s) that produce angular velocity ``omega``.

    Solves ``J(angles) · rates = omega`` where J's columns are the Euler axes (:func:`euler_axes`).

    Args:
        angles: radians, shape (3,) or (n, 3).
        omega: angular velocity, rad/s, same shape; in the BODY frame by default (what
            :meth:`RotationCurve.angular_velocity` returns), or the world frame with ``frame="world"``.
        seq: Euler sequence.
        tol: |det J| below which a sample counts as gimbal-locked.
    Returns:
        rad/s, same shape as ``angles``.
    Raises:
        InterpolationError: at gimbal lock (|det J| = |cos b| for Tait-Bryan, |sin b| for proper Euler
            sequences, below ``tol``), where the rates are undefined; the first such sample is named.
    """
    a = _as_angles(angles)
    w = _as_angles(omega, "angular velocity")
    if w.shape != a.shape:
        raise InterpolationError(f"angular velocity shape {w.shape} differs from angles shape {a.shape}")
    J = euler_axes(a, seq, frame)
    det = np.abs(np.linalg.det(J)).reshape(-1)
    bad = np.flatnonzero(det < tol)
    if bad.size:
        n = bad[0]
        raise InterpolationError(
            f"Euler rates undefined at sample {n}: {seq!r} angles {a.reshape(-1, 3)[n].tolist()} are in "
            f"gimbal lock (|det J| = {det[n]:.3g} < {tol:g})")
    return np.linalg.solve(J, w[..., None])[..., 0]
