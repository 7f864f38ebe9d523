"""`servotween check`: validate an animation file and its feasibility on the robot ``play`` would play it on
(``--robot``, else the file's ``robot:``, else the bundled arm); ``--robot none``: the file alone.

Exit 0 when the file is valid (and, with a robot, within every limit), 1 when a limit is exceeded, 2 for bad
input. What is checked and how each line reads: :mod:`servotween.controller.session.check`; what ``--fix -o
FILE`` writes: :mod:`servotween.controller.session.fix`.
"""

from __future__ import annotations

import argparse
import sys

from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import NO_ROBOT, load_robot_config, robot_of
from servotween.controller.document.gltf import GLTF_SUFFIXES, read_animation
from servotween.controller.errors import EXIT_OK, EXIT_VIOLATIONS, UserError
from servotween.controller.output import claim_output, open_output
from servotween.controller.session.check import CheckReport, count
from servotween.controller.session.fix import fixed
from servotween.controller.session.session import report
from .terminal import collector_paused


def run(args: argparse.Namespace) -> int:
    fix, output = args.fix, args.output
    if (fix or output) and args.robot == NO_ROBOT:
        raise UserError("check: --fix needs a robot, not --robot none (the limits to retime for)")
    if fix and not output:
        raise UserError("check: --fix needs -o FILE (where to write the retimed animation)")
    if output and not fix:
        raise UserError("check: -o is for --fix (the retimed animation)")
    section = (args.start, args.end) if (args.start, args.end) != (None, None) else None
    if fix and section is not None:
        raise UserError("check: --fix retimes the whole file: not with --from/--to")
    if fix and args.animation.lower().endswith(GLTF_SUFFIXES):
        raise UserError("check --fix rewrites an animation file: import the scene first (servotween import "
                        "SCENE --map MAP -o ANIM.yaml) and fix that file", args.animation)
    with collector_paused():
        anim = read_animation(args.animation, args.map, args.clip)
    if args.robot == NO_ROBOT:
        if section is not None:
            raise UserError("check: --from/--to check a section as play plays it: not with --robot none")
        motion = compile_animation(anim)
        _warnings(motion.warnings)
        print(f"{args.animation}: ok: {count(len(motion.joints), 'joint')}, {motion.duration:.3f} s, "
              f"{count(len(anim.keyframes), 'keyframe')}, {count(len(anim.rotations), 'rotation channel')}")
        return EXIT_OK
    config = load_robot_config(robot_of(args.robot, anim))
    if fix:
        claim_output(output, args.force, "animation")      # before any work
    found = report(anim, config, args.speed, args.loop, section)
    _warnings(found.motion.warnings)
    for line in found.lines():
        print(line)
    print(f"{args.animation}: {found.summary()}")
    if fix:
        return _fix(args.animation, found, output, args.force)
    return EXIT_OK if found.ok else EXIT_VIOLATIONS


def _warnings(lines: list[str]) -> None:
    for w in lines:
        print(f"servotween: warning: {w}", file=sys.stderr)


def _fix(path: str, found: CheckReport, output: str, force: bool) -> int:
    """``--fix``: write the animation eased and retimed to ``output``, then check what was written."""
    result = fixed(path, found, output)
    if result.text is None:
        print(f"{path}: {result.failure}")
        return EXIT_VIOLATIONS
    with open_output(output, force, "animation") as f:
        f.write(result.text)
    if not result.done:
        print(f"{output}: written unchanged: {path} is already within the limits")
        return EXIT_OK
    print(f"{output}: written: {path} {result.done}")
    rest = report(load_animation(output), found.config, found.speed, found.loops, twin=found.twin)
    for line in rest.lines():
        print(line)
    print(f"{output}: {rest.summary()}")
    if not rest.ok:
        print(f"{output}: what is left is not a matter of timing or easing (a jump in position at a key, or the "
              f"loop join); only --clamp plays it", file=sys.stderr)
    return EXIT_OK if rest.ok else EXIT_VIOLATIONS
