"""Which animation principle a limit violation comes from: the first step after which it appears.

A motion compiled with modifiers or layers keeps the motion as keyed and after each step
(:class:`~servotween.controller.document.layering.Stage`). A violation of the motion itself (a joint beyond a
position, velocity, acceleration or torque limit, or a jump) is looked for on each stage in order, with the
same exact check (:func:`~.feasibility.limit_violations`, :func:`~.feasibility.torque_violations`): the first
stage that has it (the same joint, the same quantity) is the step that made it. One already there as keyed
comes from the keys, and is not attributed. What playback adds (easing in or out, the loop join) is not
attributed either: it depends on the whole motion, not on one step.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from servotween.controller.document.layering import Stage
from servotween.controller.document.motion import Motion

from .feasibility import Violation, limit_violations, torque_violations
from .limits import JointLimits


def attribute(motion: Motion, violations: Sequence[Violation], joints: Sequence[str], scale: np.ndarray,
              limits: JointLimits, speed: float = 1.0, hold: np.ndarray | None = None,
              required_effort: Callable | None = None, effort_limit: np.ndarray | None = None
              ) -> list[Stage | None]:
    """Per violation, the step it first appears after (None: as keyed, from playback, or no steps).

    Args: as :func:`~.feasibility.limit_violations` and :func:`~.feasibility.torque_violations` (``hold``,
        ``required_effort``, ``effort_limit``: None when torque is not checked).
    """
    stages = motion.stages
    if not stages or not violations:
        return [None] * len(violations)
    found: dict[int, set[tuple[str, str]]] = {}

    def has(i: int, v: Violation) -> bool:
        if i not in found:
            m = stages[i].motion
            here = limit_violations(m, joints, scale, limits, speed=speed)
            if required_effort is not None and effort_limit is not None and any(
                    u.quantity == "torque" for u in violations):
                here += torque_violations(m, joints, scale, hold if hold is not None else np.zeros(len(joints)),
                                          required_effort, effort_limit, speed=speed)
            found[i] = {(u.joint, u.quantity) for u in here}
        return (v.joint, v.quantity) in found[i]

    out: list[Stage | None] = []
    for v in violations:
        first = None
        if v.phase is None:
            first = next((i for i in range(len(stages)) if v.joint in stages[i].motion.joints and has(i, v)), None)
        out.append(stages[first] if first else None)
    return out
