"""The one error type of the curve library."""


class InterpolationError(ValueError):
    """Bad arguments to a curve constructor or evaluator.

    The message says what was given and what was expected, e.g.
    ``"times must be strictly increasing: t[3] = 1.0 <= t[2] = 1.0"``.
    """
