"""Setting each joint's ``lead`` in a robot config's text, keeping everything else as the user wrote it.

Only a joint's ``lead`` entry is written; everything else in the file (comments, order, layout) stays as it is.
A joint written as a block mapping gets (or has replaced) a ``lead: {…}`` line at its entries' indentation; a
joint written as a flow mapping without a ``lead`` gets ``lead: {…}, `` after its ``{``. Anything else (a flow
mapping that has a ``lead``, a JSON file) is left to the user, with the lines to add (:func:`snippet`). The
result is parsed again and must read back the values written (:func:`rounded`: four significant digits).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from servotween.controller.errors import UserError

from ..config import LeadSettings, parse_robot_config
from ..source import Field, Mark, load_document, parse_text, read_text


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
    time, acceleration, compliance = (float(f"{x:.4g}") for x in (lead.time, lead.acceleration, lead.compliance))
    return LeadSettings(time, acceleration, compliance)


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
