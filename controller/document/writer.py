"""Writing an animation file back with new key times or eases, as a round-trip edit of the original text.

Only what changes is edited: each key's time is replaced where the file writes it (the position the loader
marks), and an ease is added to a key as one entry next to its ``t`` (a new line under ``t:`` in block
style, ``, ease: ...`` after its value in flow style and JSON) or replaces the key's ``ease`` value where it
is written; written to another folder, a ``robot:`` given as a path relative to the file is rewritten so that
it names the same robot config from there. Methods, other eases, tangents, comments, quoting, flow or block
style and blank lines stay as the user wrote them, in YAML and in JSON alike. A time the file does not write
as a plain number at its key (a YAML alias or tag), or an ease that cannot be replaced without losing a
comment, cannot be edited in place and is an error naming its line.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import numpy as np


from .bundled import bundled_robot_name
from .marks import line_starts as json_line_starts
from .source import Field, Mark, MarkedDict, MarkedList, parse_text

_NUMBER = re.compile(r"[-+]?(?:\d[\d_]*(?:\.[\d_]*)?|\.\d[\d_]*)(?:[eE][-+]?\d+)?")


def format_time(t: float) -> str:
    """A key time as the writer puts it in a file: at most 9 decimals, no trailing zeros (``1.25``, ``3``)."""
    if not math.isfinite(t):
        raise ValueError(f"a key time must be finite, got {t!r}")
    text = f"{t:.9f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def written_time(t: float) -> float:
    """The time a file holds after :func:`format_time` (what reading the written file gives back)."""
    return float(format_time(t))


KeyPath = tuple
"""Where a key is in an animation document: ``("keyframes", i)`` or ``("rotations", channel, i)``."""


def key_mappings(text: str, name: str) -> Iterator[tuple[KeyPath, MarkedDict]]:
    """Every key of a document that has a ``t``, as written (with positions): ``keyframes[i]`` in order,
    then ``rotations.<channel>.keys[i]`` channel by channel."""
    root = parse_text(text, name)
    if not isinstance(root, MarkedDict):
        return
    frames = root.get("keyframes")
    if isinstance(frames, MarkedList):
        yield from _marked_items(frames, ("keyframes",))
    rotations = root.get("rotations")
    if isinstance(rotations, MarkedDict):
        for channel, value in rotations.items():
            if isinstance(value, MarkedDict) and isinstance(value.get("keys"), MarkedList):
                yield from _marked_items(value["keys"], ("rotations", channel))


def _marked_items(items: MarkedList, path: KeyPath) -> Iterator[tuple[KeyPath, MarkedDict]]:
    for i, item in enumerate(items):
        if isinstance(item, MarkedDict) and "t" in item:
            yield path + (i,), item


def key_time_marks(text: str, name: str) -> Iterator[tuple[float, Mark]]:
    """Every key's time in a document and where its value is written: ``keyframes[i].t`` in order, then
    ``rotations.<name>.keys[i].t`` channel by channel."""
    for _, key in key_mappings(text, name):
        value = key["t"]
        mark = key.value_mark("t")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise Field(value, mark, "t").expected("a number")
        yield float(value), mark


def rewrite_times(text: str, name: str, times: Mapping[float, float]) -> str:
    """``text`` with every key time ``t`` found in ``times`` replaced by :func:`format_time` of ``times[t]``.

    Args:
        text: the animation file's text.
        name: its file name (``.json`` selects JSON; used in messages).
        times: old key time -> new key time (s); times not in it are left as written.

    Raises:
        UserError: a time to change is not written as a plain number where its key is (an alias, a tag).
    """
    line_starts = _line_starts(text, name)
    edits = [_time_edit(text, line_starts, mark, old, times[old], "key time")
             for old, mark in key_time_marks(text, name) if old in times and written_time(times[old]) != old]
    return _edited(text, edits)


def _time_edit(text: str, line_starts: list[int], mark: Mark, old: float, new: float, what: str
               ) -> tuple[int, int, str]:
    """The edit that replaces the number ``old`` written at ``mark`` by :func:`format_time` of ``new``."""
    match = _NUMBER.match(text, line_starts[mark.line - 1] + mark.column - 1)
    if match is None or _value(match.group()) != old:
        raise mark.error(f"cannot rewrite this {what} in place (it is not written as a plain number here); write "
                         "it as a number and retry")
    return match.start(), match.end(), format_time(new)


def _edited(text: str, edits: list[tuple[int, int, str]]) -> str:
    """``text`` with each (start, end, new) edit applied (the spans do not overlap)."""
    out = text
    for start, end, new in sorted(edits, reverse=True):
        out = out[:start] + new + out[end:]
    return out


def rewrite_anticipation(text: str, name: str, times: Mapping[int, float]) -> str:
    """``text`` with the ``anticipate.time`` of each keyframe ``i`` in ``times`` replaced by
    :func:`format_time` of ``times[i]`` (where the file writes it; it must be a plain number there).

    Raises:
        UserError: a time to change is not written as a plain number (an alias, a tag).
    """
    line_starts = _line_starts(text, name)
    edits: list[tuple[int, int, str]] = []
    for path, key in key_mappings(text, name):
        if path[0] != "keyframes" or path[1] not in times:
            continue
        marked = key.get("anticipate")
        if not isinstance(marked, MarkedDict) or "time" not in marked:
            continue
        old, new = marked["time"], times[path[1]]
        if written_time(new) != old:
            edits.append(_time_edit(text, line_starts, marked.value_mark("time"), old, new, "anticipation time"))
    return _edited(text, edits)


def rewrite_eases(text: str, name: str, eases: Mapping[KeyPath, str]) -> str:
    """``text`` with the ease of each key in ``eases`` set to the value written there.

    Args:
        text: the animation file's text.
        name: its file name (``.json`` selects JSON; used in messages).
        eases: where a key is (:data:`KeyPath`) -> its new ``ease`` value as the file's syntax writes it
            (``in_out``, ``{elbow: in}``; in JSON ``"in_out"``, ``{"elbow": "in"}``).

    A key without an ``ease`` gets one entry next to its ``t`` (a new line under ``t:``, indented like it, in a
    block mapping; ``, ease: ...`` right after the ``t`` value in a flow mapping); a key with one has that
    value replaced (a block-style value by the flow value on the ``ease:`` line).

    Raises:
        UserError: the key's ``t`` is not written as a plain number, or its ease value cannot be replaced
            without losing a comment inside it.
    """
    line_starts = _line_starts(text, name)
    json = name.lower().endswith(".json")
    edits: list[tuple[int, int, str]] = []

    def offset(mark: Mark) -> int:
        return line_starts[mark.line - 1] + mark.column - 1

    for path, key in key_mappings(text, name):
        if path not in eases:
            continue
        value = eases[path]
        if "ease" in key:
            start = offset(key.value_mark("ease"))
            colon = text.rindex(":", 0, start)
            end, block = _value_end(text, start, offset(key.key_mark("ease")), key.value_mark("ease"))
            edits.append((colon + 1 if block else start, end, f" {value}" if block else value))
            continue
        t = key.value_mark("t")
        match = _NUMBER.match(text, offset(t))
        if match is None:
            raise t.error("cannot add an ease next to this key's time (it is not written as a plain number "
                          "here); write it as a number and retry")
        entry = f'"ease": {value}' if json else f"ease: {value}"
        if text[offset(key.mark)] == "{":                 # a flow mapping (every JSON object)
            edits.append((match.end(), match.end(), f", {entry}"))
        else:                                            # a block mapping: a line of its own under t
            eol = _line_end(text, match.end())
            newline = "\r\n" if text.startswith("\r\n", eol) else "\n"
            indent = " " * (key.key_mark("t").column - 1)
            edits.append((eol, eol, f"{newline}{indent}{entry}"))
    return _edited(text, edits)


_SCALAR = re.compile(r"""'(?:[^']|'')*'|"(?:[^"\\]|\\.)*"|[^\s,{}\[\]#]+""")


def _value_end(text: str, start: int, key_start: int, mark: Mark) -> tuple[int, bool]:
    """Where the value that starts at ``start`` (its position ``mark``) ends, and whether it is written on the
    lines below its key (which starts at ``key_start``): then it ends with the last of the lines indented at
    least as far as it."""
    if text[start] in "{[":
        return _flow_end(text, start, mark), False
    if _line_end(text, key_start) < start:
        end = _line_end(text, start)
        i = _next_line(text, end)
        while i < len(text):
            stop = _line_end(text, i)
            line = text[i:stop]
            if line.strip():
                if len(line) - len(line.lstrip(" ")) < mark.column - 1:
                    break
                end = stop
            i = _next_line(text, stop)
        if "#" in text[start:end]:
            raise mark.error("cannot rewrite this ease in place (a comment is written inside it); write it on "
                             "one line, e.g. ease: {type: in_out, curve: sine}, and retry")
        return end, True
    match = _SCALAR.match(text, start)
    if match is None:
        raise mark.error("cannot rewrite this ease in place; write it as a plain value and retry")
    return match.end(), False


def _flow_end(text: str, start: int, mark: Mark, what: str = "rewrite this ease") -> int:
    """The end (one past the closing bracket) of the flow collection that opens at ``start``; a UserError at
    ``mark`` saying "cannot ``what`` in place" when a comment is written inside it or it does not close."""
    depth, i = 0, start
    while i < len(text):
        c = text[i]
        if c in "'\"":
            match = _SCALAR.match(text, i)
            i = match.end() if match is not None else i + 1
            continue
        if c == "#" and text[i - 1] in " \t":
            raise mark.error(f"cannot {what} in place (a comment is written inside it); write it on one line "
                             "without the comment and retry")
        if c in "{[":
            depth += 1
        elif c in "}]":
            depth -= 1
            if depth == 0:
                return i + 1
        i += 1
    raise mark.error(f"cannot {what} in place (its brackets do not close)")


def _line_end(text: str, i: int) -> int:
    """Index of the line break that ends the line holding index ``i`` (len(text) on the last line)."""
    ends = [j for j in (text.find("\n", i), text.find("\r", i)) if j >= 0]
    return min(ends) if ends else len(text)


def _next_line(text: str, eol: int) -> int:
    """Index of the first character of the line after the break at ``eol``."""
    if text.startswith("\r\n", eol):
        return eol + 2
    return eol + 1


def _line_starts(text: str, name: str) -> list[int]:
    """Index of each line's first character, counting line breaks as the loader's marks do: in JSON ``\r\n``,
    ``\r`` and ``\n``; in YAML also NEL, LS and PS."""
    if name.lower().endswith(".json"):
        return json_line_starts(text).tolist()
    starts = [0]
    n = len(text)
    for i, c in enumerate(text):
        if c in "\n\x85\u2028\u2029" or (c == "\r" and (i + 1 >= n or text[i + 1] != "\n")):
            starts.append(i + 1)
    return starts


def _value(token: str) -> float | None:
    try:
        return float(token.replace("_", ""))
    except ValueError:
        return None


def write_retimed(text: str, source: str | Path, times: Mapping[float, float],
                  to: str | Path | None = None) -> str:
    """``text``, the animation file ``source``'s (as read, or as edited), with its key times mapped through
    ``times``, to be written at ``to`` (default: in place of ``source``): a ``robot:`` written as a relative
    path is rewritten to name the same file from ``to``'s folder."""
    name = str(source)
    text = rewrite_times(text, name, times)
    if to is None or Path(to).resolve().parent == Path(source).resolve().parent:
        return text
    root = parse_text(text, name)
    robot = root.get("robot") if isinstance(root, MarkedDict) else None
    if not isinstance(robot, str) or Path(robot).is_absolute():
        return text
    named = Path(source).parent / robot
    if not named.is_file():                      # a bundled robot's name: valid anywhere
        return text
    moved = os.path.relpath(named.resolve(), Path(to).resolve().parent)
    return _rewrite_string(text, name, root.value_mark("robot"), robot, moved)


def _rewrite_string(text: str, name: str, mark: Mark, old: str, new: str) -> str:
    """``text`` with the top-level string ``old`` written at ``mark`` replaced by ``new`` (JSON-quoted, which
    YAML reads the same).

    Raises:
        UserError: it is not written as a plain or quoted scalar there.
    """
    start = _line_starts(text, name)[mark.line - 1] + mark.column - 1
    line_end = len(text) if (end := text.find("\n", start)) < 0 else end
    quote = text[start:start + 1]
    if quote in ("'", '"'):
        close = start + 1
        while close < line_end and (text[close] != quote or text[close - 1] == "\\"):
            close += 1
        stop = close + 1
    else:                                        # a plain scalar: to a comment, a flow separator or the line end
        match = re.compile(r"\s+#|,|}").search(text, start, line_end)
        stop = match.start() if match else line_end
        while stop > start and text[stop - 1] in " \t\r":
            stop -= 1
    out = text[:start] + json.dumps(new) + text[stop:]
    again = parse_text(out, name)
    if not (isinstance(again, MarkedDict) and again.get("robot") == new):
        raise mark.error(f"cannot rewrite robot: {old} for the new file's folder; write it as {json.dumps(new)}")
    return out


# ---------------------------------------------------------------------------- a recorded animation's file
RECORD_DECIMALS = 4
"""A recorded file's positions and times have this many decimals (config units, seconds)."""


def recorded_text(name: str, units: str, method: str, joints: Sequence[str], times: np.ndarray,
                   poses: np.ndarray, robot: str) -> str:
    """The animation file (YAML) for keys at ``times`` with ``poses`` (config units) of ``joints``, recorded on
    ``robot`` (its ``robot:``: a bundled robot's name, or the config's path relative to the file)."""
    lines = [f"# Recorded by `servotween record` on robot {robot}.",
             f"name: {name}", f"robot: {json.dumps(robot) if _needs_quotes(robot) else robot}", f"units: {units}",
             f"interpolation: {method}",
             f"joints: [{', '.join(joints)}]", "keyframes:"]
    for t, pose in zip(times, poses):
        entries = ", ".join(f"{j}: {recorded_number(v)}" for j, v in zip(joints, pose))
        lines.append(f"  - {{t: {recorded_number(t)}, pose: {{{entries}}}}}")
    return "\n".join(lines) + "\n"


def _needs_quotes(text: str) -> bool:
    """Whether ``text`` must be quoted to read back as itself, a YAML string."""
    import yaml

    try:
        return yaml.safe_load(text) != text or "#" in text
    except yaml.YAMLError:
        return True


def robot_reference(config_path: Path, output: Path) -> str:
    """How a recorded file names the robot it was recorded on: a bundled robot's name, else the config's path
    relative to the file's folder."""
    return bundled_robot_name(config_path) or os.path.relpath(config_path.resolve(), output.resolve().parent)


def recorded_number(x: float) -> str:
    """A recorded position or time as the file holds it: :data:`RECORD_DECIMALS` decimals, no trailing zeros."""
    text = f"{round(float(x), RECORD_DECIMALS):.{RECORD_DECIMALS}f}".rstrip("0")
    return text + "0" if text.endswith(".") else text
