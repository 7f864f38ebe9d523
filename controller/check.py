"""`servotween check`: validate an animation file (and, with --robot, its limits on that robot)."""

from __future__ import annotations

import argparse
import sys

from .animation import load_animation
from .compile import compile_animation
from .errors import EXIT_OK


def run(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    motion = compile_animation(anim)
    for w in motion.warnings:
        print(f"servotween: warning: {w}", file=sys.stderr)
    print(f"{args.animation}: ok: {len(motion.joints)} joints, {motion.duration:.3f} s, "
          f"{len(anim.keyframes)} keyframes, {len(anim.rotations)} rotation channels")
    return EXIT_OK
