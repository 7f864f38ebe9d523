"""The check ``check`` and ``play`` run before anything moves: every limit playing an animation on a robot would
exceed, as ``play`` would play it.

Limits: the robot config's position, velocity and acceleration limits (defaults and the model's range as for
``play``), and the actuators' torque by inverse dynamics of the robot's MJCF twin (``sim.model``: the simulated
robot itself, or the model a hardware config names). Nothing is connected to: a hardware config is checked
offline.

What is checked is what ``play`` will do: the motion at the playback speed, the ease-in of a motion that starts
moving, the ease-out of one that ends moving when it is played a finite number of times, and with a loop count
other than 1 the join from its last key back to its first. Times are the animation's own (its key times), and
say so.

Each violation's line starts ``FILE:LINE:`` with the line of the key where the violating segment starts (for a
jump, the key it jumps at; for the loop join, the last key), as every other message of servotween names its
line. A jump in velocity at a key names the ease that removes it
(:mod:`~servotween.controller.document.key_ease`); :mod:`.fix` writes it, and retimes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from servotween.controller.document.animation import Animation, Keyframe
from servotween.controller.document.config import RobotConfig
from servotween.controller.document.gltf import GLTF_SUFFIXES
from servotween.controller.document.key_ease import Corner, KeyEase, key_eases
from servotween.controller.document.principles.keyed import keyed_animation
from servotween.controller.document.principles.layering import Stage
from servotween.controller.document.motion import Motion
from servotween.controller.document.writer import KeyPath
from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.feasibility import (TorqueModel, Violation, attribute, corners,
                                                     limit_violations, playback_violations, torque_violations)
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.transition import PlaybackPlan, plan_playback
from servotween.controller.errors import UserError
from servotween.controller.terms import to_si, unit_factors, unit_name

from .backends import make_twin
from .robot import config_specs, joint_limits

if TYPE_CHECKING:
    from servotween.sim.twin import Twin

TIME_BASE = "animation time"
"""How times in check's lines and play's warnings are named: seconds on the animation's key-time line."""


@dataclass
class CheckReport:
    """What :func:`assess` found: the violations and what is needed to describe them.

    Attributes:
        anim, motion: the animation and its compiled motion as checked (a section's, with one).
        config, specs, limits: the robot: its config, its joints as known without connecting, its limits (SI).
        scale: shape (n,), the animation's units -> SI per robot joint.
        ok: no violation.
        violations: every limit exceeded (the motion's own, then what playback adds), SI: each has ``joint``,
            ``kind`` (position, velocity, acceleration, torque), ``time`` (animation time, s), ``value`` and
            ``limit``.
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
    torque: TorqueModel | None
    plan: PlaybackPlan
    violations: list[Violation]
    speed: float = 1.0
    loops: int = 1
    corners: tuple[Corner, ...] = ()
    section: tuple[float, float] | None = None
    _causes: list[Stage | None] | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.specs]

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def torque_checked(self) -> bool:
        return self.torque is not None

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
        frames: dict[int, KeyPath] = {id(k): ("keyframes", i) for i, k in enumerate(self.anim.keyframes)}
        frames.update((id(k), ("rotations", r.name, i)) for r in self.anim.rotations for i, k in enumerate(r.keys))
        imported = str(self.anim.source).lower().endswith(GLTF_SUFFIXES)
        out = []
        for v, cause in zip(self.violations, self.causes()):
            key = self.anim.key_of(v.joint, self.anim.span[1] if v.phase == "loop join" else v.time)
            line = key.line if key is not None else cause.line if cause is not None else None
            corner = v.jump is not None and v.kind == "acceleration"
            ease = eases.get(frames.get(id(key), ())) if corner else None
            broken = key.tangent.get(v.joint) if corner and isinstance(key, Keyframe) else None
            written = None
            if isinstance(broken, tuple):        # as the file writes it: its units per second
                kind = self.specs[names.index(v.joint)].kind
                written = f"[{broken[0]:g}, {broken[1]:g}] {unit_name(kind, self.anim.units)}/s"
            j = names.index(v.joint)
            text = describe(v, to_units[j], unit[j], Remedy(ease, written, imported))
            out.append((line, text if cause is None else f"{text} ({cause.label}, line {cause.line})"))
        return out

    def causes(self) -> list[Stage | None]:
        """Per violation, the modifier or layer after which it first appears (a
        :class:`~servotween.controller.document.principles.layering.Stage`), or None (see
        :func:`~servotween.controller.engine.feasibility.attribute`); found once."""
        if self._causes is None:
            self._causes = attribute(self.motion, self.violations, self.names, self.scale, self.limits, self.speed,
                                     self.torque)
        return self._causes

    def lines(self) -> list[str]:
        """One line per violation, ``FILE:LINE: joint ...`` (see :meth:`located`)."""
        return [f"{self.anim.file}{'' if line is None else f':{line}'}: {text}" for line, text in self.located()]

    def summary(self) -> str:
        """``ok on arm (…)`` or ``3 limit violations on arm (…)``."""
        m, a = self.motion, self.anim
        written = a.keyed_from.source if a.keyed_from is not None else a     # the keys the file writes
        what = (f"{count(len(m.joints), 'joint')}, {m.duration:.3f} s, {count(len(written.keyframes), 'keyframe')}, "
                f"{count(len(a.rotations), 'rotation channel')}")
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
        verdict = count(len(self.violations), "limit violation") if self.violations else "ok"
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
           twin: Twin | None = None, section: tuple[float, float] | None = None) -> CheckReport:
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
    anim = keyed_animation(anim)
    if section is not None:
        motion = motion.section(*section)
    if twin is None:
        twin = make_twin(config)
    specs = robot_specs(config, twin)
    names = [s.name for s in specs]
    scale = to_si([s.kind for s in specs], anim.units)
    limits = joint_limits(config, specs)
    hold = twin.start if twin is not None else np.zeros(len(specs))
    torque = (TorqueModel(hold, twin.required_effort, twin.effort_limits(), twin.friction()) if twin is not None
              else None)
    found = limit_violations(motion, names, scale, limits, speed=speed)
    if torque is not None:
        found += torque_violations(motion, names, scale, torque, speed=speed)
    bound = motion.bind(names, scale, hold)
    plan = plan_playback(bound, limits.velocity / speed, limits.acceleration / speed ** 2, loops=loops)
    found += playback_violations(bound, plan, names, limits, torque, speed=speed)
    return CheckReport(anim, motion, config, specs, limits, scale, twin, torque, plan, found, speed, loops,
                       tuple(corners(motion, names, scale, limits, speed)), section)


def count(n: int, noun: str) -> str:
    """``1 joint``, ``3 joints``."""
    return f"{n} {noun}{'s' * (n != 1)}"


def when(v: Violation, digits: int = 3) -> str:
    """Where a violation is, named in animation time: ``at t = 1.420 s (animation time)``, ``… easing
    in)``, or for the loop join ``in the loop join after t = 4.000 s (animation time)``."""
    t = f"{v.time:.{digits}f} s"
    if v.phase == "loop join":
        return f"in the loop join after t = {t} ({TIME_BASE})"
    return f"at t = {t} ({TIME_BASE}{', ' + v.phase if v.phase else ''})"


@dataclass(frozen=True)
class Remedy:
    """What a violation's line says removes a jump in velocity at a key.

    Attributes:
        ease: the ease on the key that removes it (what ``check --fix`` writes), or None.
        broken: the key's broken tangent as the file writes it (``[20, -5] deg/s``), or None.
        imported: the animation comes from a glTF scene, so the ease goes in its imported file.
    """

    ease: KeyEase | None = None
    broken: str | None = None
    imported: bool = False


def describe(v: Violation, to_units: float, unit: str, remedy: Remedy = Remedy()) -> str:
    """One line, in the config's units: what exceeds which limit, where; for a jump in velocity, what removes
    it (``remedy``)."""
    suffix = {"position": unit, "velocity": f"{unit}/s", "acceleration": f"{unit}/s²",
              "torque": "N·m" if unit != "m" else "N"}[v.kind]
    k = 1.0 if v.kind == "torque" else to_units
    if v.jump is not None:
        what = {"velocity": "position", "acceleration": "velocity"}[v.kind]
        per = {"velocity": unit, "acceleration": f"{unit}/s"}[v.kind]
        where = ("in the file `servotween import` writes (check --fix on that file writes it)" if remedy.imported
                 else "(check --fix writes it)")
        fix = (f"`{remedy.ease.entry}` on this key removes it {where}, or only the safety filter can play it: "
               "--clamp" if remedy.ease is not None else "only the safety filter can play it: --clamp")
        if remedy.broken is not None:
            fix = (f"the key's tangent is broken on purpose, [in, out] = {remedy.broken}: one slope for both "
                   f"removes it; {fix}")
        return f"joint {v.joint!r}: {what} jumps by {v.jump * k:.4g} {per} {when(v)} (infinite {v.kind}; {fix})"
    side = "max" if v.value > v.limit else "min"
    value, limit = _distinct(v.value * k, v.limit * k)
    return f"joint {v.joint!r}: {v.kind} reaches {value} {suffix} {when(v)}, beyond {side} {limit} {suffix}"


def _distinct(value: float, limit: float) -> tuple[str, str]:
    """Both numbers to 4 significant digits, or as many more (up to 10) as it takes to tell them apart."""
    for digits in range(4, 11):
        a, b = f"{value:.{digits}g}", f"{limit:.{digits}g}"
        if a != b:
            break
    return a, b
