"""servotween.interp: keyframe curves in numpy — times in; values and derivatives out.

Every method is a constructor that computes coefficients of one representation, `PPoly`
(breakpoints + per-segment polynomial coefficients for D channels). No file formats, units or robots.
"""

from .errors import InterpolationError
from .hermite import HERMITE_BASIS, cubic_hermite, quintic_hermite
from .ppoly import Extrema, PPoly, stack

__all__ = [
    "InterpolationError",
    "PPoly",
    "Extrema",
    "stack",
    "HERMITE_BASIS",
    "cubic_hermite",
    "quintic_hermite",
]
