"""servotween.interp: keyframe curves in numpy — times in; values and derivatives out.

Joint tracks: every interpolation method (:data:`METHODS`, :func:`build`) is a constructor that computes the
coefficients of one representation, :class:`PPoly` (breakpoints + per-segment polynomial coefficients for
D channels), which evaluates, differentiates, finds exact extrema and is joined by :func:`stack`;
:func:`apply_ease` re-shapes segments for slow-in/slow-out. Orientations: :class:`RotationCurve` (slerp or
squad through unit quaternions, scalar first) and Euler conversions in scipy's conventions.
No file formats, units or robots; numpy only.
"""

from .basic import constant, linear, step
from .cubic_spline import BOUNDARIES, cubic_spline
from .easing import CURVES as EASE_CURVES
from .easing import apply_ease, ease_curve
from .errors import InterpolationError
from .euler import euler_alternate, euler_axes, euler_from_quat, euler_rates, nearest_to, quat_from_euler, unwrap
from .hermite import HERMITE_BASIS, cubic_hermite, quintic_hermite
from .methods import METHODS, Method, build, get_method
from .polynomial import SOLVERS as POLYNOMIAL_SOLVERS
from .polynomial import RungeWarning, polynomial
from .ppoly import Extrema, PPoly, stack
from .quaternion import (quat_angle, quat_conjugate, quat_exp, quat_from_matrix, quat_from_rotvec,
                         quat_inverse, quat_log, quat_multiply, quat_normalize, quat_power, quat_rotate,
                         quat_shortest_path, quat_to_matrix, quat_to_rotvec, slerp)
from .rotation_curve import METHODS as ROTATION_METHODS
from .rotation_curve import RotationCurve
from .tangents import (cardinal, catmull_rom, catmull_rom_slopes, hermite_track, kochanek_bartels,
                       kochanek_bartels_slopes, pchip, pchip_slopes)

__all__ = [
    # the representation
    "PPoly", "Extrema", "stack", "InterpolationError",
    # methods by name, and each constructor
    "METHODS", "Method", "build", "get_method",
    "constant", "step", "linear", "polynomial", "POLYNOMIAL_SOLVERS", "RungeWarning",
    "cubic_spline", "BOUNDARIES",
    "HERMITE_BASIS", "cubic_hermite", "quintic_hermite", "hermite_track",
    "catmull_rom", "cardinal", "kochanek_bartels", "pchip",
    "catmull_rom_slopes", "kochanek_bartels_slopes", "pchip_slopes",
    # slow-in / slow-out
    "apply_ease", "ease_curve", "EASE_CURVES",
    # rotations: unit quaternions, scalar first (w, x, y, z); Euler sequences in scipy's convention
    "RotationCurve", "ROTATION_METHODS",
    "slerp",
    "quat_normalize", "quat_multiply", "quat_conjugate", "quat_inverse", "quat_exp", "quat_log",
    "quat_power", "quat_angle", "quat_rotate", "quat_shortest_path",
    "quat_to_matrix", "quat_from_matrix", "quat_to_rotvec", "quat_from_rotvec",
    "quat_from_euler", "euler_from_quat", "euler_alternate", "euler_axes", "euler_rates", "nearest_to", "unwrap",
]
