"""servotween.interp: keyframe curves in numpy — times in; values and derivatives out.

Every method is a constructor that computes coefficients of one representation, `PPoly`
(breakpoints + per-segment polynomial coefficients for D channels). No file formats, units or robots.
"""

from .errors import InterpolationError
from .hermite import HERMITE_BASIS, cubic_hermite, quintic_hermite
from .euler import euler_alternate, euler_axes, euler_from_quat, euler_rates, quat_from_euler, unwrap
from .ppoly import Extrema, PPoly, stack
from .quaternion import (quat_angle, quat_conjugate, quat_exp, quat_from_matrix, quat_from_rotvec,
                         quat_inverse, quat_log, quat_multiply, quat_normalize, quat_power, quat_rotate,
                         quat_shortest_path, quat_to_matrix, quat_to_rotvec, slerp)
from .rotation_curve import RotationCurve

__all__ = [
    "InterpolationError",
    "PPoly",
    "Extrema",
    "stack",
    "HERMITE_BASIS",
    "cubic_hermite",
    "quintic_hermite",
    # rotations: unit quaternions, scalar first (w, x, y, z); Euler sequences in scipy's convention
    "RotationCurve",
    "slerp",
    "quat_normalize", "quat_multiply", "quat_conjugate", "quat_inverse", "quat_exp", "quat_log",
    "quat_power", "quat_angle", "quat_rotate", "quat_shortest_path",
    "quat_to_matrix", "quat_from_matrix", "quat_to_rotvec", "quat_from_rotvec",
    "quat_from_euler", "euler_from_quat", "euler_alternate", "euler_axes", "euler_rates", "unwrap",
]
