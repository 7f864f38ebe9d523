"""`servotween identify`: measure each joint's response with a short move and print (or store) its ``lead``.

The move and the fit are :mod:`servotween.controller.session.identify`'s. The robot moves every joint at once by
at most ``--amplitude`` (default 10°, 1 cm for slide joints) around where it stands, for about 6 s, within
half its velocity and acceleration limits, at the config's ``gains`` (written first, as ``play`` writes them;
the output says which). The result is printed as a table and as the ``joints:`` lines to add to the robot
config; the config is never changed unless ``--write`` is given, and then the diff is printed first. Writing
changes only each joint's ``lead`` (:func:`servotween.controller.document.edits.config.with_leads`).
"""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path
from typing import Sequence

from servotween.controller.document.bundled import bundled_robot_name
from servotween.controller.document.config import copy_hint, describe_robot, load_robot_config, robot_of
from servotween.controller.document.edits.config import snippet, with_leads
from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.identify import DURATION
from servotween.controller.engine.runner import StopFlag
from servotween.controller.errors import EXIT_HARDWARE, EXIT_INTERRUPTED, EXIT_OK, UserError
from servotween.controller.session.identify import Identified, identifying

from .terminal import frozen_heap, stop_on_signals


def run(args: argparse.Namespace) -> int:
    config = load_robot_config(robot_of(args.robot))
    bundled = bundled_robot_name(config.source) is not None
    if args.write and bundled:                          # before anything moves
        raise UserError(f"identify --write: {describe_robot(config.name, config.source)} is a read-only template; "
                        f"to store the result, {copy_hint(config.source)}")
    with identifying(config, fast=args.fast, port=args.port, rate_hz=args.rate) as probe:
        print(f"identifying {config.name}: every joint moves by up to {args.amplitude:g}° around where it stands "
              f"for {DURATION:g} s, {measured_at(probe.specs, probe.gains)}", flush=True)
        flag = StopFlag()
        with stop_on_signals(flag), frozen_heap():
            found = probe.measure(args.amplitude, stop=flag)
    if found.stats.failure is not None:
        print(f"servotween: {found.stats.failure.describe()}", file=sys.stderr)
        return EXIT_HARDWARE
    if found.fits is None:
        print("servotween: identification stopped; nothing measured", file=sys.stderr)
        return EXIT_INTERRUPTED
    _table(found)
    if config.playback.lead == "off":
        print(f"note: playback.lead is off in {config.file}: these apply once it is auto (the default)")
    if not args.write:
        print(f"\n{describe_robot(config.name, config.source)} is a read-only template: add each joint's `lead` to "
              f"a copy of it ({copy_hint(config.source)}; identify --write stores them there):\n" if bundled else
              f"\nAdd to {config.file} (each joint's `lead`), or run again with --write:\n")
        print(snippet(found.leads()), end="")
        return EXIT_OK
    path = Path(config.source)
    old = path.read_text(encoding="utf-8")
    new = with_leads(path, found.leads())
    diff = difflib.unified_diff(old.splitlines(keepends=True), new.splitlines(keepends=True), str(path), str(path))
    sys.stdout.writelines(diff)
    path.write_text(new, encoding="utf-8")
    print(f"wrote {path}")
    return EXIT_OK


def _table(found: Identified) -> None:
    """Each joint's response in the config's units, and how far it trails uncompensated."""
    assert found.fits is not None
    print(f"{'joint':14s} {'lag':>8s} {'acceleration':>13s} {'compliance':>16s} {'trails by':>11s} "
          f"{'unexplained':>12s}")
    for spec, fit, scale, unit in zip(found.specs, found.fits, found.to_units, found.unit_names):
        r = fit.response
        per = "N·m" if spec.kind == "hinge" else "N"
        compliance = f"{r.compliance * scale:.4g} {unit}/{per}" if fit.gravity else "-"
        print(f"{spec.name:14s} {r.time * 1e3:6.1f} ms {r.acceleration:10.4g} s² {compliance:>16s} "
              f"{fit.lag_rms * scale:7.3f} {unit:3s} {fit.residual_rms * scale:8.3f} {unit:3s}")
    print("(trails by: RMS of goal − position during the move without lag compensation; unexplained: what the "
          "response leaves, RMS)")


def measured_at(specs: Sequence[JointSpec], gains: Sequence[tuple[int, int, int] | None] | None) -> str:
    """Which gains the move runs at: ``at the servos' own gains`` or ``at gains shoulder P 1600 I 0 D 0, …``
    (joints without ``gains`` in the config: ``own``)."""
    if gains is None or all(g is None for g in gains):
        return "at the servos' own gains (the config sets no `gains`)" if gains is not None else (
            "at the servos' own gains")
    shown = [f"P {g[0]} I {g[1]} D {g[2]}" if g is not None else "own" for g in gains]
    if len(set(shown)) == 1:
        return f"at gains {shown[0]} on every joint"
    return "at gains " + ", ".join(f"{s.name} {x}" for s, x in zip(specs, shown))
