"""`servotween record`: teach mode. Poses given to a compliant robot by hand become an animation file.

The loop is :func:`servotween.controller.session.teach.teach`: the chosen joints (``--joints``, default all) are
relaxed, the others hold; each Enter captures a keyframe (its time since the first capture, or ``k ×
--spacing``), or ``--continuous HZ`` samples a stream and keeps the fewest keys that reproduce it within
``--tolerance``. ``q`` (or the end of standard input) ends the recording and writes the file
(:func:`~servotween.controller.document.writer.recorded_text`); Ctrl-C ends it without writing (exit 130). The
output is never overwritten without ``--force``.

Input: keys from a terminal (cbreak: Enter, q), else lines from standard input (an empty line captures, ``q``
ends), or an :class:`~servotween.controller.session.teach.InputSource` given by a caller (scripts, tests). On a
simulated robot ``--viewer`` lets the joints be moved with the mouse (MuJoCo's perturbation: double-click a
link, Ctrl + drag).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

import numpy as np

from servotween.controller.document.animation import METHODS, load_animation
from servotween.controller.document.config import RobotConfig, load_robot_config, robot_of
from servotween.controller.document.source import suggest
from servotween.controller.document.writer import recorded_text, robot_reference
from servotween.controller.engine.backend import Backend
from servotween.controller.engine.runner import StopFlag
from servotween.controller.errors import EXIT_HARDWARE, EXIT_INTERRUPTED, EXIT_OK, UserError
from servotween.controller.output import claim_output, open_output
from servotween.controller.session.robot import joint_limits
from servotween.controller.session.session import connect
from servotween.controller.session.teach import InputSource, Sampling, keyframes, teach
from servotween.controller.terms import unit_factors

from .capture import CaptureKeys, CaptureLines
from .terminal import Keys, stop_on_signals


def add_arguments(s: argparse.ArgumentParser, positive: Callable[[str], float]) -> None:
    s.add_argument("--robot", help="robot config file, or a bundled robot: arm (default), head")
    s.add_argument("-o", "--output", required=True, metavar="FILE", help="the animation file to write (.yaml)")
    s.add_argument("--joints", help="comma-separated joints to relax and record (default: all)")
    s.add_argument("--spacing", type=positive, metavar="S", help="keyframes S seconds apart (default: the "
                   "time between captures)")
    s.add_argument("--continuous", type=positive, metavar="HZ", help="sample HZ times a second and keep the "
                   "fewest keyframes that reproduce the stream within --tolerance")
    s.add_argument("--tolerance", type=positive, metavar="TOL", help="--continuous: largest error allowed, in the "
                   "config's units (default 0.5 deg, 0.01 rad, 1 mm)")
    s.add_argument("--method", default="pchip", help="interpolation method of the file (default pchip)")
    s.add_argument("--port", help="serial port or pyserial URL (overrides the config)")
    s.add_argument("--rate", type=positive, help="control rate in Hz (default: config)")
    s.add_argument("--viewer", action="store_true", help="simulation only: open MuJoCo's viewer to move joints")
    s.add_argument("--fast", action="store_true", help="simulation only: lock-step (for scripted input)")
    s.add_argument("--force", action="store_true", help="overwrite an existing output file")


def run(args: argparse.Namespace, source: InputSource | None = None,
        on_tick: Callable[[Backend, float], None] | None = None) -> int:
    """Record (see the module docstring); ``source`` and ``on_tick`` let a script drive it."""
    config = load_robot_config(robot_of(args.robot))
    claim_output(args.output, args.force, "animation")
    chosen_names = _chosen(config, args.joints)
    _check_flags(args, config)
    sampling = Sampling(args.continuous, args.spacing)
    flag = StopFlag()
    with connect(config, fast=args.fast, port=args.port, rate_hz=args.rate, viewer=args.viewer) as session:
        specs = session.specs
        chosen = [session.joints.index(n) for n in chosen_names]
        to, unit_names = unit_factors([specs[i].kind for i in chosen], config.units)
        tolerance = args.tolerance
        if args.continuous is not None and tolerance is None:
            tolerance = {"deg": 0.5, "rad": 0.01}[config.units] if all(u != "m" for u in unit_names) else 0.001
        bounds = None
        if tolerance is not None:            # the keys are kept within the limits: known before recording
            limits = joint_limits(config, [specs[i] for i in chosen])
            bounds = (limits.velocity * to, limits.acceleration * to)
        what = (f"sampling {args.continuous:g} times a second; q ends" if args.continuous is not None
                else "Enter captures a keyframe, q ends and writes the file")
        print(f"recording {', '.join(chosen_names)} on {config.name}: torque off, move them by hand; {what}",
              flush=True)
        backend = session.backend
        with stop_on_signals(flag), Keys() as keys:
            src = source if source is not None else (CaptureKeys(keys) if keys.active else CaptureLines())
            hook = (lambda t: on_tick(backend, t)) if on_tick is not None else None
            rec = teach(session.robot, chosen, session.rate_hz, src, sampling=sampling, flag=flag, on_tick=hook,
                        say=lambda line: print(line, flush=True))
    if not rec.finished:
        print("servotween: interrupted: nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if rec.times.size == 0:
        raise UserError("nothing was captured: press Enter to capture a keyframe before q "
                        "(or record with --continuous HZ)")
    times, poses = keyframes(rec, np.asarray(to), spacing=args.spacing, tolerance=tolerance, method=args.method,
                             limits=bounds)
    text = recorded_text(Path(args.output).stem, config.units, args.method, chosen_names, times, poses,
                         robot_reference(config.source, Path(args.output)))
    with open_output(args.output, args.force, "animation") as f:
        f.write(text)
    load_animation(args.output)                     # what was written loads
    detail = (f" from {rec.times.size} samples within {tolerance:g} {unit_names[0] if unit_names else ''}"
              if args.continuous is not None else "")
    print(f"wrote {args.output}: {len(times)} keyframe{'s' * (len(times) != 1)}{detail}, "
          f"{times[-1] - times[0] if len(times) else 0.0:.2f} s")
    if rec.unpowered is not None:
        print(f"servotween: {args.output} is written, but powering {', '.join(chosen_names)} again failed: "
              f"{rec.unpowered}; they may still be without torque", file=sys.stderr)
        return EXIT_HARDWARE
    return EXIT_OK


def _check_flags(args: argparse.Namespace, config: RobotConfig) -> None:
    if args.method not in METHODS:
        raise UserError(f"--method: unknown method {args.method!r}{suggest(args.method, list(METHODS))}; "
                        f"expected one of: {', '.join(METHODS)}")
    if args.tolerance is not None and args.continuous is None:
        raise UserError("--tolerance: only with --continuous HZ")
    if args.continuous is not None and args.spacing is not None:
        raise UserError("--spacing: not with --continuous (sample times come from HZ)")
    rate = args.rate or config.rate_hz
    if args.continuous is not None and args.continuous > rate:
        raise UserError(f"--continuous {args.continuous:g}: at most the control rate, {rate:g} Hz")


def _chosen(config: RobotConfig, joints: str | None) -> list[str]:
    names = list(config.joint_names)
    if not joints:
        return names
    chosen = [j.strip() for j in joints.split(",") if j.strip()]
    for j in chosen:
        if j not in names:
            raise UserError(f"--joints: {config.name} has no joint {j!r}{suggest(j, names)}; its joints are: "
                            f"{', '.join(names)}")
    if len(set(chosen)) != len(chosen):
        raise UserError("--joints: a joint is named twice")
    return [n for n in names if n in chosen]
