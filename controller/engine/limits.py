"""Per-joint kinematic limits, in SI, in the robot's joint order."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class JointLimits:
    """Position, velocity and acceleration limits of n joints.

    Attributes:
        lower, upper: position limits, shape (n,), rad or m; ±inf means unlimited; lower < upper.
        velocity: largest speed, shape (n,), rad/s or m/s; finite and > 0.
        acceleration: largest acceleration, shape (n,), rad/s² or m/s²; finite and > 0.

    The arrays are float64 copies, read-only. Invalid limits raise ValueError naming the joint index.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def __post_init__(self):
        arrays = {}
        for field in ("lower", "upper", "velocity", "acceleration"):
            a = np.array(getattr(self, field), dtype=float)
            if a.ndim != 1:
                raise ValueError(f"{field} limits must have shape (n,), got {a.shape}")
            a.setflags(write=False)
            arrays[field] = a
            object.__setattr__(self, field, a)
        n = arrays["lower"].size
        if n == 0:
            raise ValueError("limits need at least one joint")
        for field, a in arrays.items():
            if a.size != n:
                raise ValueError(f"{field} limits have {a.size} joints, lower limits have {n}")
        lo, up = arrays["lower"], arrays["upper"]
        for j in range(n):
            if np.isnan(lo[j]) or np.isnan(up[j]) or not lo[j] < up[j]:
                raise ValueError(f"joint {j}: position limits must satisfy lower < upper, "
                                 f"got [{lo[j]}, {up[j]}]")
            for field in ("velocity", "acceleration"):
                x = arrays[field][j]
                if not (np.isfinite(x) and x > 0):
                    raise ValueError(f"joint {j}: {field} limit must be finite and > 0, got {x}")

    @classmethod
    def build(cls, lower: Sequence[float], upper: Sequence[float], velocity: Sequence[float],
              acceleration: Sequence[float]) -> "JointLimits":
        """Limits from sequences of length n (SI units as in the attributes)."""
        return cls(np.asarray(lower, dtype=float), np.asarray(upper, dtype=float),
                   np.asarray(velocity, dtype=float), np.asarray(acceleration, dtype=float))

    @property
    def n_joints(self) -> int:
        return self.lower.size

    def same(self, other: "JointLimits") -> bool:
        """Whether ``other`` holds the same limits (the same object, or equal values)."""
        return other is self or all(np.array_equal(getattr(self, f), getattr(other, f))
                                    for f in ("lower", "upper", "velocity", "acceleration"))

    def shifted(self, delta) -> "JointLimits":
        """These limits with the position limits moved by ``delta`` (shape (n,), SI; velocity and acceleration
        unchanged): the same range as seen by positions that are ``delta`` larger."""
        d = np.asarray(delta, dtype=float)
        return JointLimits(self.lower + d, self.upper + d, self.velocity, self.acceleration)
