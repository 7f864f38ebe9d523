"""An animation written out in another form (docs/animation.md, "Baking"): `servotween bake`, its sampled setpoints as
CSV, and `servotween import`, a glTF scene's animation as an animation file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import IO

import numpy as np

from servotween.controller.document.compile import compile_animation
from servotween.controller.document.gltf import animation_text, import_gltf, read_animation
from servotween.controller.errors import EXIT_OK, UserError
from servotween.controller.output import open_output
from .terminal import collector_paused


def sample_times(span: tuple[float, float], rate_hz: float, start: int = 0, stop: int | None = None,
                 keys=None) -> np.ndarray:
    """Times from the first to the last key inclusive, every 1/rate_hz seconds (samples start..stop).

    The grid is t0 + k/rate (no accumulated rounding); when the span is not a whole number of periods
    the last key time is added as a final, shorter step. A grid time within 1e-9 s of one of ``keys``
    (sorted key times, s) is that key time exactly, so a key's row holds the key's own value (0.1 + 2/10
    is 0.30000000000000004, not 0.3).

    Returns:
        shape (n,), seconds.
    """
    total = sample_count(span, rate_hz)
    stop = total if stop is None else min(stop, total)
    t0, t1 = span
    k = np.arange(start, stop)
    t = t0 + k / rate_hz
    if stop == total and t.size:
        t[-1] = t1  # the last sample is the last key, exactly
    keys = np.asarray([] if keys is None else keys, dtype=float)
    if keys.size and t.size:
        j = np.searchsorted(keys, t)
        for cand in (np.maximum(j - 1, 0), np.minimum(j, keys.size - 1)):   # the keys either side
            near = np.abs(keys[cand] - t) <= 1e-9
            t[near] = keys[cand][near]
    return t


def sample_count(span: tuple[float, float], rate_hz: float) -> int:
    """How many samples :func:`sample_times` gives for the whole span."""
    t0, t1 = span
    n = int(np.floor((t1 - t0) * rate_hz + 1e-9))
    on_grid = t1 - (t0 + n / rate_hz) <= 1e-9
    return n + 1 if on_grid else n + 2


CHUNK = 100_000
"""Samples evaluated and written at a time (memory stays small, whatever the duration and rate)."""


def write_csv(out: IO[str], motion, rate_hz: float) -> None:
    """Write ``time,<joint>,…`` then one row per sample of ``motion``, in chunks of :data:`CHUNK`."""
    out.write(",".join(["time", *motion.joints]) + "\n")
    total = sample_count(motion.span, rate_hz)
    row = ",".join(["%.10g"] * (1 + len(motion.joints))) + "\n"
    for start in range(0, total, CHUNK):
        t = sample_times(motion.span, rate_hz, start, start + CHUNK, motion.key_times)
        block = np.column_stack([t, motion.sample(t)])
        # what np.savetxt(fmt="%.10g", delimiter=",") writes, formatted in one call instead of row by row
        out.write((row * block.shape[0]) % tuple(block.ravel().tolist()))


def run(args: argparse.Namespace) -> int:
    with collector_paused():
        anim = read_animation(args.animation, args.map, args.clip)
    motion = compile_animation(anim)
    for w in motion.warnings:
        print(f"servotween: warning: {w}", file=sys.stderr)
    if args.output:
        with open_output(args.output, args.force, "CSV") as f:
            write_csv(f, motion, args.rate)
        rows = sample_count(motion.span, args.rate)
        print(f"baked: {args.output} ({rows} row{'s' * (rows != 1)})")     # as play's `telemetry: t.csv (734 rows)`
    else:
        write_csv(sys.stdout, motion, args.rate)
    return EXIT_OK


def run_import(args: argparse.Namespace) -> int:
    """``servotween import``: the animation file of a glTF animation, what became of each joint on stderr."""
    if args.output and Path(args.output).suffix.lower() not in (".yaml", ".yml"):
        raise UserError("expected a .yaml file name: import writes an animation file in YAML", args.output)
    done = import_gltf(args.scene, args.map, args.clip)
    for line in done.report:
        print(f"servotween: {line}", file=sys.stderr)
    for note in done.notes:
        print(f"servotween: warning: {note}", file=sys.stderr)
    header = [f"Imported by `servotween import` from {args.scene} (glTF animation {done.clip!r}) with the map "
              f"{args.map}."]
    text = animation_text(done.animation, header)
    if args.output:
        with open_output(args.output, args.force, "animation") as f:
            f.write(text)
        print(f"{args.output}: wrote {done.animation.name!r}: {len(done.animation.joints)} joints, "
              f"{len(done.animation.keyframes)} keyframes, {done.animation.duration:.3f} s")
    else:
        sys.stdout.write(text)
    return EXIT_OK
