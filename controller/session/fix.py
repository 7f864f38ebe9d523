"""What ``play --retime`` plays and ``check --fix`` writes: an animation slowed where it exceeds a velocity,
acceleration or torque limit, and eased where its velocity jumps at a key.

:func:`retime` stretches the segments between keys that exceed a limit (the math in
:mod:`~servotween.controller.engine.retime`), round after round, each round checked as ``play`` will play it,
until none does. :func:`fixed` is ``check --fix``'s text: the file eased at each key where a velocity jumps
(:mod:`~servotween.controller.document.key_ease`), then retimed, as a minimal edit of the file's own text (an
``ease`` per such key, then the ``t:`` values), so comments and layout stay as written. What neither can fix:
a position beyond a limit (the poses themselves), a jump in position (a step is infinite at any speed), the
loop join, and a torque the actuator cannot give even at rest.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping

import numpy as np

from servotween.controller.document.animation import Animation, parse_animation_text
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.motion import Motion
from servotween.controller.document.source import read_text
from servotween.controller.document.principles.keyed import file_times
from servotween.controller.document.writer import rewrite_anticipation, rewrite_eases, write_retimed, written_time
from servotween.controller.engine.feasibility import Violation
from servotween.interp.distinct import distinct
from servotween.controller.engine.retime import MAX_ROUNDS, MAX_STRETCH, segment_needs, stretched

from .check import TIME_BASE, CheckReport, assess, count


@dataclass
class Retimed:
    """A retimed animation, or why there is none.

    Attributes:
        report: the check of the retimed animation (of the original when nothing could be done).
        times: old key time -> new key time (s), every key time.
        stretched: how many segments became longer, of ``segments``.
        before, after: the animation's duration (s), first to last key, before and after.
        failure: why retiming could not remove every velocity, acceleration and torque violation, or None.
    """

    report: CheckReport
    times: dict[float, float]
    stretched: int
    segments: int
    before: float
    after: float
    failure: str | None = None

    @property
    def anim(self) -> Animation:
        return self.report.anim

    @property
    def motion(self) -> Motion:
        return self.report.motion

    def describe(self) -> str:
        """``3 of 4 segments slowed: 3.000 s -> 3.840 s (+0.840 s, +28 %)``."""
        extra = self.after - self.before
        pct = 100.0 * extra / self.before if self.before > 0 else 0.0
        return (f"{self.stretched} of {count(self.segments, 'segment')} slowed: {self.before:.3f} s -> "
                f"{self.after:.3f} s (+{extra:.3f} s, +{pct:.0f} %)")


def key_times(anim: Animation) -> np.ndarray:
    """Every distinct key time of the keyframes and rotation channels, sorted, shape (k,), s: every key of every
    track and rotation channel sits at one of them."""
    times = [k.t for k in anim.keyframes] + [k.t for r in anim.rotations for k in r.keys]
    return distinct(np.asarray(times, dtype=float))


def with_key_times(anim: Animation, times: Mapping[float, float]) -> Animation:
    """``anim`` on another time line: each key time ``t`` replaced by ``times[t]`` (times not in the mapping
    stay), the same poses, methods and eases played on a different schedule.

    Raises:
        ValueError: the new key times do not strictly increase.
    """
    old = key_times(anim)
    new = np.array([times.get(float(t), float(t)) for t in old])
    if np.any(np.diff(new) <= 0):
        raise ValueError("new key times must strictly increase")
    frames = tuple(replace(k, t=times.get(k.t, k.t)) for k in anim.keyframes)
    rotations = tuple(replace(r, keys=tuple(replace(k, t=times.get(k.t, k.t)) for k in r.keys))
                      for r in anim.rotations)
    return replace(anim, keyframes=frames, rotations=rotations)


def retime(found: CheckReport) -> Retimed:
    """Stretch the segments of ``found``'s animation that exceed velocity, acceleration or torque limits,
    checking it as ``play`` will play it after each round, until none does (``play --retime`` and
    ``check --fix`` both)."""
    anim = found.anim
    old = key_times(anim)
    new = old.copy()
    before = float(old[-1] - old[0]) if old.size else 0.0
    segments = max(old.size - 1, 0)
    current = found
    failure = None
    for _ in range(MAX_ROUNDS):
        fixable = [v for v in current.violations if v.retimable]
        if not fixable or segments == 0:
            if fixable:
                failure = "a single key has no segment to slow down"
            break
        need = segment_needs(current.motion, current.names, current.scale, current.limits, new, fixable,
                             current.speed, current.torque)
        if not np.all(np.isfinite(need)):
            failure = _static_torque(fixable)
            break
        new = stretched(new, need, written_time)
        if new[-1] - new[0] > MAX_STRETCH * max(before, 1e-3):
            failure = f"it would become more than {MAX_STRETCH:g} times longer"
            break
        retimed = with_key_times(anim, dict(zip(old.tolist(), new.tolist())))
        section = found.section                 # a section's ends move with the keys around them
        moved = (float(np.interp(section[0], old, new)), float(np.interp(section[1], old, new))) if section else None
        current = assess(retimed, compile_animation(retimed), found.config, loops=found.loops, speed=found.speed,
                         twin=found.twin, section=moved)
    else:
        failure = f"still beyond the limits after {MAX_ROUNDS} rounds"
    times = dict(zip(old.tolist(), new.tolist()))
    slowed = int(np.sum(np.diff(new) > np.diff(old) + 1e-9)) if segments else 0
    after = float(new[-1] - new[0]) if new.size else 0.0
    return Retimed(current, times, slowed, segments, before, after, failure)


def what_plays_it(found: CheckReport, tried_retime: bool = False) -> str:
    """The flags that would play a refused animation, worded for a person: ``--retime`` when retiming fixes it
    (and has not been tried), else ``--clamp``, with why retiming cannot."""
    clamp = "--clamp plays it through the safety filter, which keeps every command within the limits"
    if all(v.retimable for v in found.violations) and not tried_retime:
        result = retime(found)
        if result.failure is None:
            return f"--retime plays it slowed where needed ({result.describe()}); {clamp}"
        return f"{clamp} (retiming cannot: {result.failure})"
    kinds = sorted({"a position beyond a limit" if v.kind == "position" else
                    "a jump at a key (check --fix -o FILE eases a jump in velocity)" if v.jump is not None else
                    "the loop join" if v.phase == "loop join" else "what is left after retiming"
                    for v in found.violations if not v.retimable or tried_retime})
    return f"{clamp} (retiming cannot fix {' or '.join(kinds)})"


def _static_torque(fixable: list[Violation]) -> str:
    torque = [v for v in fixable if v.kind == "torque"]
    v = torque[0] if torque else fixable[0]
    return (f"joint {v.joint!r} needs more torque than its actuator has even holding still near t = "
            f"{v.time:.3f} s ({TIME_BASE}): slowing down cannot fix that")


@dataclass(frozen=True)
class Fixed:
    """``check --fix``'s result for one file.

    Attributes:
        text: the file's text eased and retimed (None when nothing can be written: ``failure`` says why).
        done: what was done, for people (``eased at 1 key (line 12: ease: in_out) and retimed, ...``); empty when
            the file was already within the limits (``text`` is then the file as it is).
        failure: why no fixed file can be written (``not retimed: ...``: a position beyond a limit, retiming that
            cannot succeed).
    """

    text: str | None
    done: str
    failure: str | None = None


def fixed(path: str | Path, found: CheckReport, output: str | Path) -> Fixed:
    """The text ``check --fix`` writes to ``output`` for the animation file ``path`` that ``found`` checked:
    eased where a velocity jumps at a key, then retimed (module docstring)."""
    positions = [v for v in found.violations if v.kind == "position"]
    if positions:
        return Fixed(None, "", f"not retimed: {count(len(positions), 'position limit')} exceeded, which no retiming "
                               "can fix (the poses themselves are beyond the limits); edit the poses")
    name = str(path)
    text = read_text(path)
    eases = found.eases
    eased = ""
    if eases:
        text = rewrite_eases(text, name, {p: e.value for p, e in eases.items()})
        anim = parse_animation_text(text, path)
        found = assess(anim, compile_animation(anim), found.config, loops=found.loops, speed=found.speed,
                       twin=found.twin)
        eased = (f"eased at {count(len(eases), 'key')} ("
                 + "; ".join(f"line {e.line}: {e.entry}" for e in eases.values()) + ")")
    result = retime(found)
    if result.failure is not None:
        return Fixed(None, "", f"not {'eased and ' if eases else ''}retimed: {result.failure}")
    t_map, anticipation = file_times(found.anim, result.times)
    text = rewrite_anticipation(write_retimed(text, name, t_map, to=output), name, anticipation)
    if found.ok and not eases:
        return Fixed(text, "")
    done = [eased] if eases else []
    if result.stretched or not eases:
        done.append(f"retimed, {result.describe()}")
    return Fixed(text, " and ".join(done))
