"""`servotween bake`: the sampled setpoints of an animation as CSV (SPEC.md)."""

from __future__ import annotations

import argparse
import io
import sys

import numpy as np

from .animation import load_animation
from .compile import compile_animation
from .errors import EXIT_OK
from .output import open_output


def sample_times(span: tuple[float, float], rate_hz: float) -> np.ndarray:
    """Times from the first to the last key inclusive, every 1/rate_hz seconds.

    The grid is t0 + k/rate (no accumulated rounding); when the span is not a whole number of periods
    the last key time is added as a final, shorter step.

    Returns:
        shape (n,), seconds.
    """
    t0, t1 = span
    n = int(np.floor((t1 - t0) * rate_hz + 1e-9))
    t = t0 + np.arange(n + 1) / rate_hz
    if t1 - t[-1] > 1e-9:
        return np.append(t, t1)
    t[-1] = t1  # on the grid up to rounding: end exactly on the last key
    return t


def write_csv(out: io.TextIOBase, joints, t: np.ndarray, values: np.ndarray) -> None:
    """Write ``time,<joint>,…`` then one row per time (values shape (n, len(joints)))."""
    out.write(",".join(["time", *joints]) + "\n")
    block = np.column_stack([t, values])
    np.savetxt(out, block, delimiter=",", fmt="%.10g")


def run(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    motion = compile_animation(anim)
    for w in motion.warnings:
        print(f"servotween: warning: {w}", file=sys.stderr)
    t = sample_times(motion.span, args.rate)
    values = motion.pose(t)
    if args.output:
        with open_output(args.output, force=args.force) as f:
            write_csv(f, motion.joints, t, values)
    else:
        write_csv(sys.stdout, motion.joints, t, values)
    return EXIT_OK
