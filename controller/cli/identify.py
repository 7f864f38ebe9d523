"""`servotween identify`: measure each joint's response with a short move and print (or store) its ``lead``.

The move and the fit are :mod:`servotween.controller.engine.identify`'s. The robot moves every joint at once by
at most ``--amplitude`` (default 10°, 1 cm for slide joints) around where it stands, for about 6 s, within
half its velocity and acceleration limits, at the config's ``gains`` (written first, as ``play`` writes them:
:func:`~.backends.apply_gains`; the output says which). The result is printed as a table and as the ``joints:`` lines to
add to the robot config; the config is never changed unless ``--write`` is given, and then the diff is
printed first.

Writing: only a joint's ``lead`` entry is written; everything else in the file (comments, order, layout) stays
as it is. A joint written as a block mapping gets (or has replaced) a ``lead: {…}`` line at its entries'
indentation; a joint written as a flow mapping without a ``lead`` gets ``lead: {…}, `` after its ``{``.
Anything else (a flow mapping that has a ``lead``, a JSON file) is left to the user, with the lines to add.
The result is parsed again and must read back the values written.
"""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from servotween.controller.document.config import LeadSettings, load_robot_config, parse_robot_config
from servotween.controller.document.source import Field, Mark, load_document, parse_text, read_text
from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.identify import DURATION, identify
from servotween.controller.engine.runner import StopFlag
from servotween.controller.errors import EXIT_HARDWARE, EXIT_INTERRUPTED, EXIT_OK, UserError
from servotween.controller.terms import DEG, unit_factors

from servotween.controller.session.backends import Connection, apply_gains, config_errors, make_robot, make_twin
from servotween.controller.document.bundled import bundled_robot_name
from servotween.controller.document.config import copy_hint, describe_robot, robot_of
from servotween.controller.session.robot import joint_limits
from .terminal import frozen_heap, stop_on_signals

SLIDE_PER_DEGREE = 0.001
"""Metres of slide-joint amplitude per degree of ``--amplitude`` (10° → 1 cm)."""


def run(args: argparse.Namespace) -> int:
    robot_path = robot_of(args.robot)
    config = load_robot_config(robot_path)
    bundled = bundled_robot_name(config.source) is not None
    if args.write and bundled:                          # before anything moves
        raise UserError(f"identify --write: {describe_robot(config.name, config.source)} is a read-only template; "
                        f"to store the result, {copy_hint(config.source)}")
    rate = args.rate or config.rate_hz
    twin = make_twin(config)                            # the model's gravity and inertia, before a bus is open
    holding = twin.holding_effort if twin is not None else None
    inertia = twin.servo_dynamics()[2] if twin is not None else None
    backend = make_robot(config, Connection(fast=args.fast, port=args.port, rate_hz=rate)).backend
    try:
        with config_errors(config):
            backend.open()
        specs = list(backend.joints)
        if twin is not None and [j.name for j in twin.joints] != [s.name for s in specs]:
            raise ValueError("the twin's joints are not the backend's, in the same order")
        limits = joint_limits(config, specs)
        amplitude = np.array([args.amplitude * (DEG if s.kind == "hinge" else SLIDE_PER_DEGREE) for s in specs])
        # as `play` writes them: the lead is for these
        gains = apply_gains(config, backend, lambda line: print(line, file=sys.stderr))
        print(f"identifying {config.name}: every joint moves by up to {args.amplitude:g}° around where it stands "
              f"for {DURATION:g} s, {measured_at(specs, gains)}", flush=True)
        flag = StopFlag()
        with stop_on_signals(flag), frozen_heap():
            fits, stats = identify(backend, limits, rate, amplitude, holding=holding, inertia=inertia, stop=flag)
    finally:
        backend.close()
    if stats.failure is not None:
        print(f"servotween: {stats.failure.describe()}", file=sys.stderr)
        return EXIT_HARDWARE
    if fits is None:
        print("servotween: identification stopped; nothing measured", file=sys.stderr)
        return EXIT_INTERRUPTED
    to_units, unit_names = unit_factors([s.kind for s in specs], config.units)
    leads: dict[str, LeadSettings] = {}
    print(f"{'joint':14s} {'lag':>8s} {'acceleration':>13s} {'compliance':>16s} {'trails by':>11s} "
          f"{'unexplained':>12s}")
    for spec, fit, scale, unit in zip(specs, fits, to_units, unit_names):
        r = fit.response
        leads[spec.name] = LeadSettings(r.time, r.acceleration, r.compliance * scale)
        per = "N·m" if spec.kind == "hinge" else "N"
        compliance = f"{r.compliance * scale:.4g} {unit}/{per}" if fit.gravity else "-"
        print(f"{spec.name:14s} {r.time * 1e3:6.1f} ms {r.acceleration:10.4g} s² {compliance:>16s} "
              f"{fit.lag_rms * scale:7.3f} {unit:3s} {fit.residual_rms * scale:8.3f} {unit:3s}")
    print("(trails by: RMS of goal − position during the move without lag compensation; unexplained: what the "
          "response leaves, RMS)")
    if config.playback.lead == "off":
        print(f"note: playback.lead is off in {config.file}: these apply once it is auto (the default)")
    if not args.write:
        print(f"\n{describe_robot(config.name, config.source)} is a read-only template: add each joint's `lead` to "
              f"a copy of it ({copy_hint(config.source)}; identify --write stores them there):\n" if bundled else
              f"\nAdd to {config.file} (each joint's `lead`), or run again with --write:\n")
        print(snippet(leads), end="")
        return EXIT_OK
    path = Path(config.source)
    old = path.read_text(encoding="utf-8")
    new = with_leads(path, leads)
    diff = difflib.unified_diff(old.splitlines(keepends=True), new.splitlines(keepends=True), str(path), str(path))
    sys.stdout.writelines(diff)
    path.write_text(new, encoding="utf-8")
    print(f"wrote {path}")
    return EXIT_OK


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


def flow(lead: LeadSettings) -> str:
    """``{time: 0.0572, acceleration: 0.00223, compliance: 2.8}`` (zero terms left out, 4 significant digits)."""
    parts = [f"time: {lead.time:.4g}"]
    if lead.acceleration:
        parts.append(f"acceleration: {lead.acceleration:.4g}")
    if lead.compliance:
        parts.append(f"compliance: {lead.compliance:.4g}")
    return "{" + ", ".join(parts) + "}"


def rounded(lead: LeadSettings) -> LeadSettings:
    """The values as :func:`flow` writes them."""
    return LeadSettings(*(float(f"{x:.4g}") for x in (lead.time, lead.acceleration, lead.compliance)))


def snippet(leads: Mapping[str, LeadSettings]) -> str:
    """The ``joints:`` lines to add to a robot config, one ``lead`` per joint."""
    return "joints:\n" + "".join(f"  {name}:\n    lead: {flow(lead)}\n" for name, lead in leads.items())


def with_leads(path: str | Path, leads: Mapping[str, LeadSettings]) -> str:
    """The text of the robot config at ``path`` with each joint's ``lead`` set.

    Raises:
        UserError: the file cannot be edited this way (at the joint's line, saying what to add by hand).
    """
    name = str(path)
    if name.lower().endswith(".json"):
        raise UserError("--write edits YAML configs only; add each joint's \"lead\" by hand", name)
    text = read_text(path)
    lines = text.splitlines(keepends=True)
    joints = load_document(path).mapping()["joints"].mapping()
    # Edit from the bottom up, so the line numbers of the joints still to edit stay right.
    for joint in sorted(leads, key=lambda j: -joints[j].key_mark.line):
        _set_lead(lines, joints[joint], joint, flow(leads[joint]))
    new = "".join(lines)
    config = parse_robot_config(_root(new, name), Path(path))
    for joint, lead in leads.items():
        got = config.joint(joint).lead
        if not isinstance(got, LeadSettings) or got != rounded(lead):
            raise UserError(f"joint {joint!r}: could not write its lead; add it by hand", name,
                            joints[joint].key_mark.line)
    return new


def _root(text: str, name: str) -> Field:
    value = parse_text(text, name)
    return Field(value, getattr(value, "mark", Mark(name, 1, 1)))


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def _set_lead(lines: list[str], jf: Field, joint: str, value: str) -> None:
    key_line = jf.key_mark.line - 1
    by_hand = UserError(f"joint {joint!r} is not written as a block mapping; add `lead: {value}` to it by hand",
                        jf.file, jf.key_mark.line)
    if not isinstance(jf.value, dict):
        raise by_hand
    start = lines[jf.line - 1]
    if start[jf.column - 1:jf.column] == "{":                   # a flow mapping: {id: 1, limits: {...}}
        if "lead" in jf.value:
            raise by_hand
        at = jf.column
        lines[jf.line - 1] = start[:at] + f"lead: {value}, " + start[at:]
        return
    entries = jf.mapping()
    first = next(iter(entries.values()))
    indent = " " * (first.key_mark.column - 1)
    new_line = f"{indent}lead: {value}\n"
    if "lead" not in entries:
        lines.insert(key_line + 1, new_line)
        return
    lf = entries["lead"]
    at = lf.key_mark.line - 1
    depth = _indent(lines[at])
    end = at + 1                                               # the value's lines are indented deeper
    while end < len(lines) and (not lines[end].strip() or _indent(lines[end]) > depth):
        end += 1
    while end > at + 1 and not lines[end - 1].strip():        # keep blank lines after the entry
        end -= 1
    lines[at:end] = [new_line]
