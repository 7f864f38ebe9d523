"""A compiled animation: every joint's setpoint as a function of time.

`Motion` is in the animation's own units and joint order (what `bake` writes). `BoundMotion` is the
same motion mapped onto a robot: SI units (rad, m), the robot's joint order, and joints the animation
does not key held at a given pose. The playback engine only sees a `BoundMotion`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from servotween.interp.distinct import distinct
from servotween.interp.euler import euler_from_quat, nearest_to
from servotween.controller.terms import DEG

if TYPE_CHECKING:
    from servotween.interp.ppoly import PPoly
    from servotween.interp.rotation_curve import RotationCurve



@dataclass(frozen=True)
class RotationDrive:
    """An orientation channel realised by three joints through an Euler sequence.

    Attributes:
        name: the channel's name in the file.
        curve: the orientation over time.
        seq: Euler sequence (scipy convention) mapping the orientation to the three joint angles.
        columns: the three joints' indices in the Motion's joint order.
        ref_t, ref_angles: a grid of times (k,) and unwrapped joint angles (k, 3) in radians; each
            evaluation picks the 2π branch nearest the grid, so the joints never jump by a turn.
    """

    name: str
    curve: RotationCurve
    seq: str
    columns: tuple[int, int, int]
    ref_t: np.ndarray
    ref_angles: np.ndarray

    @classmethod
    def build(cls, name: str, curve: RotationCurve, seq: str, columns, grid_dt: float = 0.01,
              max_points: int = 100_000) -> "RotationDrive":
        """Sample the reference grid every ``grid_dt`` s (at most ``max_points`` samples)."""
        t0, t1 = curve.span
        n = min(max_points, max(2, int(np.ceil((t1 - t0) / grid_dt)) + 1))
        ref_t = np.linspace(t0, t1, n)
        ref = curve.euler(ref_t, seq)  # unwrapped along the grid
        return cls(name, curve, seq, tuple(columns), ref_t, ref)

    def angles(self, t) -> np.ndarray:
        """Joint angles in radians: shape (3,) for a scalar t, (n, 3) for times of shape (n,).

        Of the two Euler triples of the orientation, each up to whole turns, the one nearest the
        reference grid is taken, time by time (so times need not be sorted).
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        raw = euler_from_quat(self.curve(tt), self.seq)
        ref = np.empty_like(raw)
        for j in range(3):
            ref[:, j] = np.interp(tt, self.ref_t, self.ref_angles[:, j])
        best = nearest_to(raw, ref, self.seq)
        return best[0] if np.ndim(t) == 0 else best


class Motion:
    """Setpoints of all joints of one animation, in file units.

    Args:
        joints: output joint order, length n.
        units: ``"deg"`` or ``"rad"`` (slide joints are metres in either).
        tracks: one PPoly whose channels are the keyed joints.
        track_columns: for each channel of ``tracks``, its index in ``joints``.
        rotations: orientation channels and the joints they drive.
        key_times: every key time of the file; the motion spans the first to the last (a curve's own
            span may end a rounding step later, e.g. a step track's hold piece).
    """

    def __init__(self, joints: Sequence[str], units: str, tracks: PPoly | None,
                 track_columns: Sequence[int], rotations: Sequence[RotationDrive] = (),
                 key_times: Sequence[float] = (), name: str = ""):
        self.joints = tuple(joints)
        self.units = units
        self.name = name
        self.tracks = tracks
        self.track_columns = np.asarray(track_columns, dtype=int)
        self.rotations = tuple(rotations)
        self.key_times = distinct(np.asarray(key_times, dtype=float))
        if self.key_times.size:
            self.span = (float(self.key_times[0]), float(self.key_times[-1]))
        else:
            spans = ([tracks.span] if tracks is not None else []) + [r.curve.span for r in self.rotations]
            if not spans:
                raise ValueError("a motion needs at least one track or rotation channel")
            self.span = (min(s[0] for s in spans), max(s[1] for s in spans))
        self.angle_scale = 1.0 if units == "rad" else 1.0 / DEG
        """Factor from radians (rotation channels) to the file's units."""
        self.warnings: list[str] = []  # one-line notes from compilation (file:line: message)
        self.stages: tuple = ()
        """With animation principles: the motion as keyed and after each modifier and layer
        (:class:`~.layering.Stage`, the last is this motion); empty without."""

    @property
    def duration(self) -> float:
        """Time from the first to the last key (s)."""
        return self.span[1] - self.span[0]

    def sample(self, t, nu: int = 0) -> np.ndarray:
        """Positions (nu=0), velocities (1) or accelerations (2), in file units (per s, per s²), in the order of
        :attr:`joints`.

        Args:
            t: a scalar or times of shape (m,), seconds.

        Returns:
            shape (n,) for a scalar, (m, n) for an array.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((tt.size, len(self.joints)))
        if self.tracks is not None:
            out[:, self.track_columns] = self.tracks(tt, nu)
        for r in self.rotations:
            out[:, list(r.columns)] = self._rotation(r, tt, nu) * self.angle_scale
        return out[0] if np.ndim(t) == 0 else out

    @staticmethod
    def _rotation(r: RotationDrive, tt: np.ndarray, nu: int, h: float = 1e-4) -> np.ndarray:
        """Euler joint angles of a rotation channel (radians) or their derivatives.

        Derivatives are central differences with step h, one-sided within h of the span's ends (the
        channel holds still outside its span, so a stencil across an end would see a false corner).
        """
        if nu == 0:
            return r.angles(tt)
        t0, t1 = r.curve.span
        inside = ((tt >= t0) & (tt <= t1))[:, None]
        lo = np.maximum(tt - h, t0)
        hi = np.minimum(tt + h, t1)
        f = r.angles if nu == 1 else (lambda t: Motion._rotation(r, t, nu - 1, h))
        d = (f(hi) - f(lo)) / (hi - lo)[:, None]
        return np.where(inside, d, 0.0)

    def section(self, t0: float, t1: float) -> "Motion":
        """The part of this motion from ``t0`` to ``t1`` (s, animation time, within :attr:`span`, t0 < t1): the
        same setpoints there, on the same time line. Its span is ``(t0, t1)`` and its key times the keys between
        plus ``t0`` and ``t1``, so it plays as an animation whose first and last keys are there: a blend-in to
        the pose at ``t0``, an ease-in (ease-out) where it moves at ``t0`` (``t1``), a loop join from ``t1`` back
        to ``t0``. A rotation channel keeps its curve (it is only evaluated inside the span).

        Raises:
            ValueError: the section is not within the span, or not ``t0 < t1``.
        """
        a, b = self.span
        if not (a <= t0 < t1 <= b):
            raise ValueError(f"a section needs {a:g} <= t0 < t1 <= {b:g}, got [{t0:g}, {t1:g}]")
        out = copy.copy(self)
        if self.tracks is not None:
            out.tracks = self.tracks.cropped(t0, t1)
        inner = self.key_times[(self.key_times > t0) & (self.key_times < t1)]
        out.key_times = np.concatenate([[float(t0)], inner, [float(t1)]])
        out.span = (float(t0), float(t1))
        out.warnings = list(self.warnings)
        return out

    def bind(self, robot_joints: Sequence[str], scale: Sequence[float] | np.ndarray, hold: np.ndarray) -> "BoundMotion":
        """Map onto a robot.

        Args:
            robot_joints: the robot's joint names, length r; every joint of this motion must be one.
            scale: per robot joint, the factor from file units to SI (π/180 for a hinge in a degree file,
                1 for rad files and slide joints).
            hold: shape (r,), SI positions for robot joints the motion does not animate.
        """
        index = {name: i for i, name in enumerate(robot_joints)}
        missing = [j for j in self.joints if j not in index]
        if missing:
            raise KeyError(missing[0])
        cols = np.array([index[j] for j in self.joints], dtype=int)
        return BoundMotion(self, cols, np.asarray(scale, dtype=float), np.asarray(hold, dtype=float))


class BoundMotion:
    """A Motion on a robot: SI units, the robot's joint order, unanimated joints held.

    Use :meth:`position` per control tick (one time, no array of times built).
    """

    def __init__(self, motion: Motion, columns: np.ndarray, scale: np.ndarray, hold: np.ndarray):
        self.motion = motion
        self.span = motion.span
        self._cols = columns
        self._hold = hold.copy()
        self._scale = scale[columns]
        tracks = motion.tracks
        self._tracks: PPoly | None = None
        if tracks is not None:
            cols = columns[motion.track_columns]
            self._tracks = tracks.scaled(scale[cols])
            self._track_cols = cols
        else:
            self._tracks = None
        self._rot = [(r, columns[list(r.columns)], scale[columns[list(r.columns)]] * motion.angle_scale)
                     for r in motion.rotations]
        # The common case: the tracks are every robot joint, in order; the tick then writes them in place.
        self._all_tracks = (self._tracks is not None and not self._rot
                            and np.array_equal(self._track_cols, np.arange(hold.size)))
        self._shift: np.ndarray | None = None       # added to the animated joints (SI, per animated column)
        self.base = self
        """The motion without :meth:`shifted`'s shift."""

    def shifted(self, delta: np.ndarray) -> "BoundMotion":
        """This motion with every animated joint moved by ``delta`` (shape (r,), SI; held joints keep their hold
        pose): what the same animation commands after a joint's zero moved by ``-delta``. Shifts do not add up:
        it is the shift of :attr:`base`."""
        d = np.asarray(delta, dtype=float)
        if d.shape != self._hold.shape or not np.all(np.isfinite(d)):
            raise ValueError(f"shift must be {self._hold.size} finite values, got {delta!r}")
        out = copy.copy(self.base)
        out.base = self.base
        out._shift = d[self._cols].copy() if np.any(d[self._cols]) else None
        return out

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """The lowest and highest position each robot joint takes over the span, shapes (r,), SI: exact for
        joint tracks (their extrema), every 2 ms for rotation channels; a held joint's hold pose."""
        lo, hi = self._hold.copy(), self._hold.copy()
        if self._tracks is not None:
            e = self._tracks.extrema(*self.span)
            lo[self._track_cols], hi[self._track_cols] = e.min, e.max
        t0, t1 = self.span
        times = np.append(np.arange(t0, t1, 0.002), t1)
        for r, cols, scale in self._rot:
            angles = r.angles(times) * scale
            lo[cols], hi[cols] = angles.min(axis=0), angles.max(axis=0)
        if self._shift is not None:
            lo[self._cols] += self._shift
            hi[self._cols] += self._shift
        return lo, hi

    @property
    def n_joints(self) -> int:
        return self._hold.size

    @property
    def animated(self) -> np.ndarray:
        """Robot joint indices this motion animates, shape (k,)."""
        return self._cols

    def position(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """Setpoints at time t (s), shape (r,), SI."""
        if self._all_tracks:
            assert self._tracks is not None
            out = self._tracks.at(t, out)
            if self._shift is not None:
                out += self._shift
            return out
        if out is None:
            out = self._hold.copy()
        else:
            out[:] = self._hold
        if self._tracks is not None:
            out[self._track_cols] = self._tracks.at(t)
        for r, cols, s in self._rot:
            out[cols] = r.angles(t) * s
        if self._shift is not None:
            out[self._cols] += self._shift
        return out

    def states(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at the times ``t`` (shape (m,)), each shape (m, r), SI."""
        tt = np.asarray(t, dtype=float).reshape(-1)
        out = [np.tile(self._hold, (tt.size, 1)), np.zeros((tt.size, self._hold.size)),
               np.zeros((tt.size, self._hold.size))]
        for nu, arr in enumerate(out):
            arr[:, self._cols] = self.motion.sample(tt, nu) * self._scale
        if self._shift is not None:
            out[0][:, self._cols] += self._shift
        return out[0], out[1], out[2]

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time t, each shape (r,), SI (per s, per s²)."""
        pos = self._hold.copy()
        vel = np.zeros_like(pos)
        acc = np.zeros_like(pos)
        m = self.motion
        for nu, out in ((0, pos), (1, vel), (2, acc)):
            out[self._cols] = m.sample(t, nu) * self._scale
        if self._shift is not None:
            pos[self._cols] += self._shift
        return pos, vel, acc
