"""`servotween check`: validate an animation file and its feasibility on a robot: the one ``play`` would play it
on (``--robot``, else the file's ``robot:``, else the bundled arm); ``--robot none``: the file alone.

Exit 0 when the file is valid (and, with a robot, within every limit), 1 when a limit is exceeded,
2 for bad input. Limits: the robot config's position, velocity and acceleration limits (defaults and the
model's range as for `play`), and the actuators' torque by inverse dynamics of the robot's MJCF twin
(``sim.model``: the simulated robot itself, or the model a hardware config names). Nothing is connected to:
a hardware config is checked offline.

What is checked is what ``play`` will do (:func:`assess`, which ``play`` runs before anything moves): the
motion at the playback speed, the ease-in of a motion that starts moving, the ease-out of one that ends
moving when it is played a finite number of times, and with ``--loop`` other than 1 the join from its last
key back to its first. Times are the animation's own (its key times), and say so.

Each violation's line starts ``FILE:LINE:`` with the line of the key where the violating segment starts
(for a jump, the key it jumps at; for the loop join, the last key), as every other message of servotween
names its line. A jump in velocity at a key names the ease that removes it
(:mod:`~servotween.controller.document.key_ease`).

``--fix -o FILE`` writes the animation eased where a velocity jumps at a key (the ease each such key needs,
added to the key's text) and retimed (:func:`retime`, the math in
:mod:`~servotween.controller.engine.retime`): only the segments between keys that exceed a velocity,
acceleration or torque limit are stretched, round after round until it passes; the file's text is edited in
place (an ``ease`` per such key, then the ``t:`` values). What it cannot fix: a position beyond a limit (the
poses themselves), a jump in position (a step is infinite at any speed), the loop join, and a torque the
actuator cannot give even at rest.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from servotween.controller.document.animation import Animation, load_animation, parse_animation_text
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import RobotConfig, load_robot_config
from servotween.controller.document.key_ease import Corner, KeyEase, key_eases
from servotween.controller.document.motion import Motion
from servotween.controller.document.source import read_text
from servotween.controller.document.timing import key_times, with_key_times
from servotween.controller.document.writer import KeyPath, rewrite_eases, write_retimed, written_time
from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.feasibility import (Violation, corners, limit_violations, playback_violations,
                                                     torque_violations)
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.retime import MAX_ROUNDS, MAX_STRETCH, segment_needs, stretched
from servotween.controller.engine.transition import PlaybackPlan, plan_playback
from servotween.controller.errors import EXIT_OK, EXIT_VIOLATIONS, UserError
from servotween.controller.output import claim_output, open_output
from servotween.controller.terms import to_si, unit_factors

from .backends import make_twin
from .bundled import NO_ROBOT, robot_of
from .robot import check_joints, config_specs, joint_limits
from .terminal import collector_paused

if TYPE_CHECKING:
    from servotween.sim.twin import Twin

TIME_BASE = "animation time"
"""How times in check's lines and play's warnings are named: seconds on the animation's key-time line."""


@dataclass
class Feasibility:
    """What :func:`assess` found: the violations and what is needed to describe them.

    Attributes:
        violations: every limit exceeded (the motion's own, then what playback adds), SI.
        plan: the player's ease-in, ease-out and loop join for this motion, speed and loop count.
        torque_checked: whether torque was checked (the config names an MJCF twin).
        corners: every jump in velocity at a key (the violations name the largest per joint).
        section: the part of the animation checked (``play --from --to``; animation time, s), None for all of it;
            ``motion`` is that part.
    """

    anim: Animation
    motion: Motion
    config: RobotConfig
    specs: list[JointSpec]
    limits: JointLimits
    scale: np.ndarray
    twin: Twin | None
    plan: PlaybackPlan
    violations: list[Violation]
    speed: float = 1.0
    loops: int = 1
    corners: tuple[Corner, ...] = ()
    section: tuple[float, float] | None = None

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.specs]

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def torque_checked(self) -> bool:
        return self.twin is not None

    @property
    def eases(self) -> dict[KeyPath, KeyEase]:
        """The ease each key where a velocity jumps needs (what ``--fix`` writes), by where the key is."""
        return key_eases(self.anim, self.corners)

    def located(self) -> list[tuple[int | None, str]]:
        """Per violation: the line of the key where its segment starts (None if unknown) and what it is, in
        the config's units, times in animation time."""
        to_units, unit = unit_factors([s.kind for s in self.specs], self.config.units)
        names = self.names
        eases = self.eases if any(v.jump is not None for v in self.violations) else {}
        by_line = {e.line: e for e in eases.values()}
        out = []
        for v in self.violations:
            key = self.anim.key_of(v.joint, self.anim.span[1] if v.phase == "loop join" else v.time)
            line = None if key is None else key.line
            ease = by_line.get(line) if v.jump is not None and v.quantity == "acceleration" else None
            out.append((line, describe(v, to_units[names.index(v.joint)], unit[names.index(v.joint)], ease)))
        return out

    def lines(self) -> list[str]:
        """One line per violation, ``FILE:LINE: joint ...`` (see :meth:`located`)."""
        return [f"{self.anim.file}{'' if line is None else f':{line}'}: {text}" for line, text in self.located()]

    def summary(self) -> str:
        """``ok on arm (…)`` or ``3 limit violations on arm (…)``."""
        m, a = self.motion, self.anim
        what = (f"{_count(len(m.joints), 'joint')}, {m.duration:.3f} s, {_count(len(a.keyframes), 'keyframe')}, "
                f"{_count(len(a.rotations), 'rotation channel')}")
        how = [f"section {self.section[0]:g} to {self.section[1]:g} s ({TIME_BASE})"] if self.section else []
        how += [f"speed {self.speed:g}"] if self.speed != 1.0 else []
        if self.loops != 1:
            how.append("looping until stopped" if self.loops == 0 else f"{self.loops} loops")
        eases = [f"eases {k} over {w.duration:.3f} s" for k, w in (("in", self.plan.ease_in),
                                                                   ("out", self.plan.ease_out)) if w is not None]
        if self.plan.join is not None:
            eases.append(f"loop join {self.plan.join.span[1]:.3f} s")
        torque = ("torque checked by inverse dynamics of the MJCF twin" if self.torque_checked
                  else "torque not checked (the config names no MJCF twin in sim.model)")
        verdict = _count(len(self.violations), "limit violation") if self.violations else "ok"
        extra = "; ".join(how + (["playback " + ", ".join(eases)] if eases else []) + [torque])
        return f"{verdict} on {self.config.name} ({what}; {extra})"


def robot_specs(config: RobotConfig, twin: Twin | None) -> list[JointSpec]:
    """The robot's joints as known without connecting: the twin's (MJCF ranges), else the config's."""
    return list(twin.joints) if twin is not None else config_specs(config)


def section_of(motion: Motion, start: float | None, end: float | None,
               file: str | None = None) -> tuple[float, float] | None:
    """``--from START --to END`` as the section of ``motion`` to play (animation time, s): a missing end is the
    first or last key; None when neither is given (all of it).

    Raises:
        UserError: a time outside the first to last key, or not START < END (``file``: the animation, for a
            new version of it while playing).
    """
    if start is None and end is None:
        return None
    t0, t1 = motion.span
    for flag, value in (("--from", start), ("--to", end)):
        if value is not None and not t0 <= value <= t1:
            raise UserError(f"{flag} {value:g}: outside the animation, whose keys run from {t0:g} to {t1:g} s "
                            f"({TIME_BASE})", file)
    a, b = t0 if start is None else start, t1 if end is None else end
    if not a < b:
        raise UserError(f"--from {a:g} --to {b:g}: expected --from before --to (a section of the animation, "
                        f"from {t0:g} to {t1:g} s, {TIME_BASE})", file)
    return a, b


def assess(anim: Animation, motion: Motion, config: RobotConfig, *, loops: int = 1, speed: float = 1.0,
           twin: Twin | None = None, section: tuple[float, float] | None = None) -> Feasibility:
    """Every limit playing ``motion`` on the robot would exceed: the check both ``check`` and ``play`` run.

    Args:
        anim, motion: the animation and its compiled motion (the animation's joints are the robot's).
        config: the robot.
        loops: how many times it will play (0: until stopped): the ease-out and the loop join depend on it.
        speed: the playback speed.
        twin: the MJCF twin for torque (default: the config's ``sim.model``, loaded; none if it names none).
        section: only this part of it is played (see :func:`section_of`): it is what is checked, and the
            result's ``motion``.
    """
    if section is not None:
        motion = motion.section(*section)
    if twin is None:
        twin = make_twin(config)
    specs = robot_specs(config, twin)
    names = [s.name for s in specs]
    scale = to_si([s.kind for s in specs], anim.units)
    limits = joint_limits(config, specs)
    hold = twin.start if twin is not None else np.zeros(len(specs))
    found = limit_violations(motion, names, scale, limits, speed=speed)
    effort = effort_limit = None
    if twin is not None:
        effort, effort_limit = twin.required_effort, twin.effort_limits()
        found += torque_violations(motion, names, scale, hold, effort, effort_limit, speed=speed)
    bound = motion.bind(names, scale, hold)
    plan = plan_playback(bound, limits.velocity / speed, limits.acceleration / speed ** 2, loops=loops)
    found += playback_violations(bound, plan, names, limits, effort, effort_limit, speed=speed)
    return Feasibility(anim, motion, config, specs, limits, scale, twin, plan, found, speed, loops,
                       tuple(corners(motion, names, scale, limits, speed)), section)


def run(args: argparse.Namespace) -> int:
    fix = getattr(args, "fix", False)
    output = getattr(args, "output", None)
    if (fix or output) and args.robot == NO_ROBOT:
        raise UserError("check: --fix needs a robot, not --robot none (the limits to retime for)")
    if fix and not output:
        raise UserError("check: --fix needs -o FILE (where to write the retimed animation)")
    if output and not fix:
        raise UserError("check: -o is for --fix (the retimed animation)")
    start, end = getattr(args, "start", None), getattr(args, "end", None)
    if fix and (start is not None or end is not None):
        raise UserError("check: --fix retimes the whole file: not with --from/--to")
    with collector_paused():
        anim = load_animation(args.animation)
    motion = compile_animation(anim)
    section = section_of(motion, start, end)
    for w in motion.warnings:
        print(f"servotween: warning: {w}", file=sys.stderr)
    robot = None if args.robot == NO_ROBOT else robot_of(args.robot, anim)   # as play (and none: no robot)
    if robot is None:
        if section is not None:
            raise UserError("check: --from/--to check a section as play plays it: not with --robot none")
        summary = (f"{_count(len(motion.joints), 'joint')}, {motion.duration:.3f} s, "
                   f"{_count(len(anim.keyframes), 'keyframe')}, "
                   f"{_count(len(anim.rotations), 'rotation channel')}")
        print(f"{args.animation}: ok: {summary}")
        return EXIT_OK

    config = load_robot_config(robot)
    check_joints(anim, config)
    if fix:
        claim_output(output, getattr(args, "force", False), "animation")      # before any work
    loops = getattr(args, "loop", 1)
    speed = getattr(args, "speed", None) or 1.0
    found = assess(anim, motion, config, loops=loops, speed=speed, section=section)
    for line in found.lines():
        print(line)
    print(f"{args.animation}: {found.summary()}")
    if fix and output:
        return fix_file(args.animation, found, output, getattr(args, "force", False))
    return EXIT_OK if found.ok else EXIT_VIOLATIONS


@dataclass
class Retimed:
    """A retimed animation, or why there is none.

    Attributes:
        feasibility: the check of the retimed animation (of the original when nothing could be done).
        times: old key time -> new key time (s), every key time.
        stretched: how many segments became longer, of ``segments``.
        before, after: the animation's duration (s), first to last key, before and after.
        failure: why retiming could not remove every velocity, acceleration and torque violation, or None.
    """

    feasibility: Feasibility
    times: dict[float, float]
    stretched: int
    segments: int
    before: float
    after: float
    failure: str | None = None

    @property
    def anim(self) -> Animation:
        return self.feasibility.anim

    @property
    def motion(self) -> Motion:
        return self.feasibility.motion

    def describe(self) -> str:
        """``3 of 4 segments slowed: 3.000 s -> 3.840 s (+0.840 s, +28 %)``."""
        extra = self.after - self.before
        pct = 100.0 * extra / self.before if self.before > 0 else 0.0
        return (f"{self.stretched} of {_count(self.segments, 'segment')} slowed: {self.before:.3f} s -> "
                f"{self.after:.3f} s (+{extra:.3f} s, +{pct:.0f} %)")


def retime(found: Feasibility) -> Retimed:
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
        twin = current.twin
        need = segment_needs(current.motion, current.names, current.scale, current.limits, new, fixable,
                             current.speed, twin.start if twin is not None else None,
                             twin.required_effort if twin is not None else None,
                             twin.effort_limits() if twin is not None else None)
        if not np.all(np.isfinite(need)):
            failure = _static_torque(current, fixable)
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


def _static_torque(found: Feasibility, fixable: list[Violation]) -> str:
    torque = [v for v in fixable if v.quantity == "torque"]
    v = torque[0] if torque else fixable[0]
    return (f"joint {v.joint!r} needs more torque than its actuator has even holding still near t = "
            f"{v.time:.3f} s (animation time): slowing down cannot fix that")


def fix_file(path: str, found: Feasibility, output: str, force: bool) -> int:
    """``check --fix``: write the animation eased where a velocity jumps at a key and retimed to ``output``;
    the exit code (0: it passes)."""
    positions = [v for v in found.violations if v.quantity == "position"]
    if positions:
        print(f"{path}: not retimed: {_count(len(positions), 'position limit')} exceeded, which no retiming "
              f"can fix (the poses themselves are beyond the limits); edit the poses")
        return EXIT_VIOLATIONS
    text = read_text(path)
    eases = found.eases
    eased = ""
    if eases:
        text = rewrite_eases(text, path, {p: e.value for p, e in eases.items()})
        anim = parse_animation_text(text, path)
        found = assess(anim, compile_animation(anim), found.config, loops=found.loops, speed=found.speed,
                       twin=found.twin)
        eased = (f"eased at {_count(len(eases), 'key')} ("
                 + "; ".join(f"line {e.line}: {e.entry}" for e in eases.values()) + ")")
    result = retime(found)
    if result.failure is not None:
        print(f"{path}: not {'eased and ' if eases else ''}retimed: {result.failure}")
        return EXIT_VIOLATIONS
    text = write_retimed(text, path, result.times, to=output)
    with open_output(output, force, "animation") as f:
        f.write(text)
    if found.ok and not eases:
        print(f"{output}: written unchanged: {path} is already within the limits")
        return EXIT_OK
    done = [eased] if eases else []
    if result.stretched or not eases:
        done.append(f"retimed, {result.describe()}")
    print(f"{output}: written: {path} {' and '.join(done)}")
    written = load_animation(output)                 # what the file now says, checked as a user would
    rest = assess(written, compile_animation(written), found.config, loops=found.loops, speed=found.speed,
                  twin=found.twin)
    for line in rest.lines():
        print(line)
    print(f"{output}: {rest.summary()}")
    if not rest.ok:
        print(f"{output}: what is left is not a matter of timing or easing (a jump in position at a key, or the "
              f"loop join); only --clamp plays it", file=sys.stderr)
    return EXIT_OK if rest.ok else EXIT_VIOLATIONS


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' * (n != 1)}"


def when(v: Violation, digits: int = 3) -> str:
    """Where a violation is, named in animation time: ``at t = 1.420 s (animation time)``, ``… easing
    in)``, or for the loop join ``in the loop join after t = 4.000 s (animation time)``."""
    t = f"{v.time:.{digits}f} s"
    if v.phase == "loop join":
        return f"in the loop join after t = {t} ({TIME_BASE})"
    return f"at t = {t} ({TIME_BASE}{', ' + v.phase if v.phase else ''})"


def describe(v: Violation, to_units: float, unit: str, ease: KeyEase | None = None) -> str:
    """One line, in the config's units: what exceeds which limit, where; for a jump in velocity, the ease on
    the key that removes it."""
    suffix = {"position": unit, "velocity": f"{unit}/s", "acceleration": f"{unit}/s²",
              "torque": "N·m" if unit != "m" else "N"}[v.quantity]
    k = 1.0 if v.quantity == "torque" else to_units
    if v.jump is not None:
        what = {"velocity": "position", "acceleration": "velocity"}[v.quantity]
        per = {"velocity": unit, "acceleration": f"{unit}/s"}[v.quantity]
        fix = (f"`{ease.entry}` on this key removes it (check --fix writes it), or only the safety filter can "
               "play it: --clamp" if ease is not None else "only the safety filter can play it: --clamp")
        return f"joint {v.joint!r}: {what} jumps by {v.jump * k:.4g} {per} {when(v)} (infinite {v.quantity}; {fix})"
    side = "max" if v.value > v.limit else "min"
    value, limit = _distinct(v.value * k, v.limit * k)
    return (f"joint {v.joint!r}: {v.quantity} reaches {value} {suffix} {when(v)}, beyond {side} {limit} {suffix}")


def _distinct(value: float, limit: float) -> tuple[str, str]:
    """Both numbers to 4 significant digits, or as many more (up to 10) as it takes to tell them apart."""
    for digits in range(4, 11):
        a, b = f"{value:.{digits}g}", f"{limit:.{digits}g}"
        if a != b:
            break
    return a, b
