"""Writing an animation file back with new key times, as a round-trip edit of the original text.

Only the ``t:`` values change: each key's time is replaced where the file writes it (the position the
loader marks), so methods, eases, tangents, comments, quoting, flow or block style and blank lines stay as
the user wrote them, in YAML and in JSON alike; and, written to another folder, a ``robot:`` given as a path
relative to the file, so that it names the same robot config from there. A time the file does not write as a
plain number at its key (a YAML alias or tag) cannot be edited in place and is an error naming its line.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Iterator, Mapping


from .source import Field, Mark, MarkedDict, MarkedList, parse_text, read_text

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


def key_time_marks(text: str, name: str) -> Iterator[tuple[float, Mark]]:
    """Every key's time in a document and where its value is written: ``keyframes[i].t`` in order, then
    ``rotations.<name>.keys[i].t`` channel by channel."""
    root = parse_text(text, name)
    if not isinstance(root, MarkedDict):
        return
    frames = root.get("keyframes")
    if isinstance(frames, MarkedList):
        yield from _times(frames, name)
    rotations = root.get("rotations")
    if isinstance(rotations, MarkedDict):
        for channel in rotations.values():
            if isinstance(channel, MarkedDict) and isinstance(channel.get("keys"), MarkedList):
                yield from _times(channel["keys"], name)


def _times(items: MarkedList, name: str) -> Iterator[tuple[float, Mark]]:
    for i, item in enumerate(items):
        if isinstance(item, dict) and "t" in item:
            value = item["t"]
            # a JSON list's items are plain mappings, their positions read when asked (see source)
            marked = item if isinstance(item, MarkedDict) else items.twin(i)
            if not isinstance(marked, MarkedDict):
                continue
            mark = marked.value_mark("t")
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
    line_starts = _line_starts(text)
    edits: list[tuple[int, int, str]] = []
    for old, mark in key_time_marks(text, name):
        if old not in times or written_time(times[old]) == old:
            continue
        start = line_starts[mark.line - 1] + mark.column - 1
        match = _NUMBER.match(text, start)
        if match is None or _value(match.group()) != old:
            raise mark.error("cannot rewrite this key time in place (it is not written as a plain number "
                             "here); write it as a number and retry")
        edits.append((match.start(), match.end(), format_time(times[old])))
    out = text
    for start, end, new in sorted(edits, reverse=True):
        out = out[:start] + new + out[end:]
    return out


def _line_starts(text: str) -> list[int]:
    """Index of each line's first character, counting line breaks as YAML does (the loader's marks):
    ``\r\n``, ``\r``, ``\n``, NEL, LS and PS."""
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


def write_retimed(source: str | Path, times: Mapping[float, float], to: str | Path | None = None) -> str:
    """The text of the animation file ``source`` with its key times mapped through ``times``, to be written at
    ``to`` (default: in place of ``source``): a ``robot:`` written as a relative path is rewritten to name the
    same file from ``to``'s folder."""
    name = str(source)
    text = rewrite_times(read_text(source), name, times)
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
    start = _line_starts(text)[mark.line - 1] + mark.column - 1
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
