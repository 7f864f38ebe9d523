"""What the page draws, computed by servotween: the keys, the sampled curves, the limits and ``check``'s
violations of an animation on a robot, as one JSON-ready mapping.

The page never interpolates. Every curve it draws is sampled here from the compiled motion
(:func:`~servotween.controller.document.compile.compile_animation`): each joint's position and velocity on a
grid of :data:`MAX_SAMPLES` points at most (every control tick for short animations), as played and, for an
animation with modifiers or layers, as keyed too (the motion before them). The violations are those
``check`` finds (:func:`~servotween.controller.session.check.assess`, the same call, with the robot's MJCF
twin for the torque), each with its joint, kind, time and ``check``'s line (``FILE:LINE: joint ...``).

Units: the animation's (positions in its units, velocities per second), times in seconds on the animation's
time line. A key is drawn at ``at``, its time after ``timing`` (the time the curve passes through it); ``t``
is what the file writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from servotween.controller.document.animation import (EASE_CURVES, METHODS, WHOLE_TRACK_METHODS, Animation, Ease,
                                                     MethodSpec)
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import RobotConfig
from servotween.controller.document.motion import Motion
from servotween.controller.session.check import CheckReport, assess
from servotween.controller.session.robot import check_joints
from servotween.controller.terms import to_si, unit_name

if TYPE_CHECKING:
    from servotween.sim.twin import Twin

MAX_SAMPLES = 1200
"""Most samples per curve (a grid finer than the graph's pixels draws nothing more)."""
EASE_TYPES = ("in", "out", "in_out")
LOCAL_METHODS = tuple(m for m in METHODS if m not in WHOLE_TRACK_METHODS)
"""The methods a key may set for the segment that starts at it."""
METHOD_OPTIONS = {name: {o: spec.default for o, spec in METHODS[name].items() if not spec.choices}
                  for name in LOCAL_METHODS if any(not spec.choices for spec in METHODS[name].values())}
"""Per local method with numeric options (``cardinal``'s tension; ``kochanek_bartels``'s tension, continuity,
bias, each in [-1, 1]): each option's default, for the side panel's fields."""


@dataclass(frozen=True)
class Checked:
    """An animation compiled and checked on the robot: what :func:`scene` draws."""

    anim: Animation
    motion: Motion
    report: CheckReport


def check(anim: Animation, config: RobotConfig, twin: Twin | None) -> Checked:
    """Compile ``anim`` and check it on ``config`` as ``check`` does (at the config's playback speed, played
    once).

    Raises:
        UserError: a curve cannot be built, or the animation keys a joint the robot does not have.
    """
    check_joints(anim, config)
    motion = compile_animation(anim)
    report = assess(anim, motion, config, speed=config.playback.speed, twin=twin)
    return Checked(anim, motion, report)


def grid(motion: Motion, rate_hz: float) -> np.ndarray:
    """The sample times of a motion's curves: every control tick from the first key to the last, or
    :data:`MAX_SAMPLES` evenly spaced when that is more."""
    t0, t1 = motion.span
    n = int(min(MAX_SAMPLES, max(2, math.floor((t1 - t0) * rate_hz + 1e-9) + 1)))
    times = np.linspace(t0, t1, n)
    return times


def scene(checked: Checked, config: RobotConfig) -> dict[str, Any]:
    """The page's model of the animation (see the module docstring): ``joints`` (with limits in the
    animation's units), ``keys``, ``curves``, ``violations``, ``span``."""
    anim, motion, report = checked.anim, checked.motion, checked.report
    times = grid(motion, config.rate_hz)
    played = _curves(motion, times)
    keyed = _curves(motion.stages[0].motion, times) if motion.stages else None
    specs = {s.name: s for s in report.specs}
    names = report.names
    limits = report.limits
    joints = []
    for j in motion.joints:
        spec = specs[j]
        r = names.index(j)
        k = 1.0 / float(to_si([spec.kind], anim.units)[0])
        joints.append({
            "name": j, "unit": unit_name(spec.kind, anim.units),
            "min": _finite(limits.lower[r] * k), "max": _finite(limits.upper[r] * k),
            "velocity": _finite(limits.velocity[r] * k),
            "method": _method(anim.method(j)) if j in anim.track_joints else None,
            "keyed": j in anim.track_joints,
        })
    warp = anim.timing.warp if anim.timing is not None else None
    keys = []
    for i, key in enumerate(anim.keyframes):
        keys.append({
            "index": i, "t": key.t, "at": float(warp(key.t)) if warp is not None else key.t, "line": key.line,
            "pose": dict(key.pose),
            "ease": {j: _ease(e) for j, e in key.ease.items()},
            "method": {j: _method(m) for j, m in key.interpolation.items()},
            "tangent": {j: list(v) if isinstance(v, tuple) else v for j, v in key.tangent.items()},
            "anticipate": ({"amount": key.anticipate.amount, "time": key.anticipate.time}
                           if key.anticipate is not None else None),
        })
    lines = report.lines()
    violations = [{"joint": v.joint, "kind": v.kind, "time": v.time, "phase": v.phase, "text": text,
                   "line": line}
                  for v, text, (line, _) in zip(report.violations, lines, report.located())]
    return {
        "name": anim.name, "file": anim.file, "units": anim.units, "span": list(motion.span),
        "rate": config.rate_hz, "robot": config.name,
        "joints": joints, "keys": keys, "violations": violations, "summary": report.summary(),
        "curves": {"t": _rounded(times, 5), "played": played, "keyed": keyed},
        "principles": bool(motion.stages), "timing": anim.timing is not None,
        "methods": list(LOCAL_METHODS), "method_options": METHOD_OPTIONS, "eases": list(EASE_TYPES),
        "ease_curves": list(EASE_CURVES),
    }


def _curves(motion: Motion, times: np.ndarray) -> dict[str, dict[str, list[float]]]:
    """Per joint of ``motion``: its positions and velocities at ``times``."""
    p, v = motion.sample(times), motion.sample(times, 1)
    return {j: {"p": _rounded(p[:, c], 5), "v": _rounded(v[:, c], 4)} for c, j in enumerate(motion.joints)}


def _rounded(values: np.ndarray, digits: int) -> list[float]:
    return np.round(values, digits).tolist()


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _ease(e: Ease) -> str | dict[str, str]:
    return e.type if e.curve == "min_jerk" else {"type": e.type, "curve": e.curve}


def _method(m: MethodSpec) -> str | dict[str, Any]:
    """A method as a file writes it: its name, or ``{method, option: value}`` for the options it sets."""
    defaults = {k: o.default for k, o in METHODS[m.name].items()}
    options = {k: v for k, v in m.options.items() if v != defaults.get(k)}
    return {"method": m.name, **options} if options else m.name
