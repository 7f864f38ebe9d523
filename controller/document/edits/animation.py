"""Editing an animation file in place: pose values, key times, eases, methods, tangents, anticipation, keys
added and deleted, each as the smallest change to the file's text.

The same mechanism as :mod:`.writer` (which rewrites key times and adds eases): the loader marks where every
value is written, and only the characters of the value (or the entry, or the list item) that changes are
replaced; comments, quoting, flow or block style, blank lines and the order of everything else stay as the
user wrote them, in YAML and in JSON alike. A new value is written in flow style (``{type: in_out, curve:
sine}``, in JSON ``{"type": "in_out", "curve": "sine"}``); a new entry goes after the mapping's last entry (in
block style on a line of its own, indented like its siblings); a new keyframe is written like its neighbour
(``- t: 2\\n    pose: {base: 10}`` under block keys, ``{t: 2, pose: {base: 10}}`` in a flow list).

Every edit is verified: the edited text is parsed again and must hold exactly the document it should (the old
one with that one change); anything else (a value reached through a YAML alias, a tag, a comment inside a
value being replaced) is a :class:`UserError` at the line concerned, and the text is left as it was. Whether
the result is a valid animation is the loader's to say (:func:`~.animation.parse_animation_text`).

Paths are into the document: ``("keyframes", 3, "pose", "base")``; key indices are positions in the file's
``keyframes`` list.
"""

from __future__ import annotations

import copy
import json
import re
from typing import Any, Mapping, Sequence

from servotween.controller.errors import UserError

from ..source import Mark, MarkedDict, MarkedList, parse_text
from ..writer import _edited, _flow_end, _line_end, _line_starts, _next_line, format_time

Path = tuple
"""Where a value is in a document: mapping keys and list indices from the root."""

_PLAIN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
_YAML_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "nan", "inf"}


# ------------------------------------------------------------------------------------------------ the edits
def set_key_time(text: str, name: str, index: int, t: float) -> str:
    """Keyframe ``index``'s ``t`` set to ``t`` (s, written by :func:`~.writer.format_time`)."""
    return replace(text, name, ("keyframes", index, "t"), float(t))


def set_pose_value(text: str, name: str, index: int, joint: str, value: float) -> str:
    """Keyframe ``index``'s pose value of ``joint`` (file units); the joint must be in that pose."""
    return replace(text, name, ("keyframes", index, "pose", joint), float(value))


def set_anticipate(text: str, name: str, index: int, anticipate: Mapping[str, float] | None) -> str:
    """Keyframe ``index``'s ``anticipate`` set to ``{amount, time}``, or removed (None)."""
    value = None if anticipate is None else {k: float(v) for k, v in anticipate.items()}
    return set_entry(text, name, ("keyframes", index), "anticipate", value)


def set_ease(text: str, name: str, index: int, joint: str, ease: str | Mapping[str, str] | None) -> str:
    """The ease of ``joint`` at keyframe ``index``: ``in``, ``out``, ``in_out``, ``{type: ..., curve: ...}``, or
    None for none. The key's other joints keep theirs: the key's ``ease`` is written as one ease when every joint
    it poses has the same, else per joint (``{base: in, elbow: out}``), and removed when none has one."""
    return _per_joint(text, name, index, "ease", joint, None if ease is None else _ease_value(ease), _one_ease)


def set_interpolation(text: str, name: str, index: int, joint: str, method: str | Mapping[str, Any] | None
                      ) -> str:
    """The method of ``joint``'s segment that starts at keyframe ``index`` (a name or ``{method: NAME,
    option: value}``), or None for the track's own. Written as one method for the key when every joint it poses
    has the same, else per joint, and removed when none has one."""
    value = None if method is None else (dict(method) if isinstance(method, Mapping) else str(method))
    return _per_joint(text, name, index, "interpolation", joint, value, _one_method)


def set_tangent(text: str, name: str, index: int, joint: str, tangent: float | Sequence[float] | None) -> str:
    """``joint``'s tangent at keyframe ``index``: a slope (units/s), ``[in, out]`` (broken), or None for none."""
    key = _root(text, name)["keyframes"][index]
    value: Any = None if tangent is None else (float(tangent) if isinstance(tangent, (int, float))
                                               else [float(x) for x in tangent])
    tangents = key.get("tangent")
    if isinstance(tangents, dict):
        if value is None and set(tangents) <= {joint}:
            return set_entry(text, name, ("keyframes", index), "tangent", None)
        return set_entry(text, name, ("keyframes", index, "tangent"), joint, value)
    if value is None:
        return text
    return set_entry(text, name, ("keyframes", index), "tangent", {joint: value})


def add_key(text: str, name: str, joint: str, t: float, value: float) -> tuple[str, int]:
    """A key of ``joint`` at time ``t`` with ``value``: added to the pose of the keyframe at that time (as the
    file writes it), else a new keyframe ``{t, pose: {joint: value}}`` inserted where the times stay in order.

    Returns:
        the text, and the index of the keyframe that holds the key.
    """
    frames = _root(text, name).get("keyframes")
    if not isinstance(frames, list):
        raise UserError("cannot add a key: the file has no keyframes list", name)
    t = float(format_time(t))
    times = [k.get("t") if isinstance(k, dict) else None for k in frames]
    for i, at in enumerate(times):
        if isinstance(at, (int, float)) and not isinstance(at, bool) and float(at) == t:
            if joint in frames[i].get("pose", {}):
                return set_pose_value(text, name, i, joint, value), i
            return set_entry(text, name, ("keyframes", i, "pose"), joint, float(value)), i
    index = sum(1 for at in times if isinstance(at, (int, float)) and not isinstance(at, bool) and at < t)
    return insert_item(text, name, ("keyframes",), index, {"t": t, "pose": {joint: float(value)}}), index


def delete_key(text: str, name: str, index: int, joint: str) -> str:
    """``joint``'s key at keyframe ``index`` removed: its pose entry and what the key says of it (its ease,
    method and tangent); the whole keyframe when it poses nothing else."""
    key = _root(text, name)["keyframes"][index]
    pose = key.get("pose", {})
    if set(pose) <= {joint}:
        return remove(text, name, ("keyframes", index))
    for field in ("ease", "interpolation"):
        if isinstance(key.get(field), dict) and joint in key[field]:
            one = _one_ease if field == "ease" else _one_method
            text = _per_joint(text, name, index, field, joint, None, one)
    if isinstance(key.get("tangent"), dict) and joint in key["tangent"]:
        text = set_tangent(text, name, index, joint, None)
    return remove(text, name, ("keyframes", index, "pose", joint))


# ------------------------------------------------------------------------------------------- the primitives
def replace(text: str, name: str, path: Path, value: Any) -> str:
    """``text`` with the value at ``path`` (an existing entry or item) replaced by ``value`` (written in flow
    style; a block collection becomes a flow value on its key's line).

    Raises:
        UserError: the value cannot be replaced in place (a comment inside it, an alias, a tag).
    """
    root, doc = _root(text, name), _Doc(text, name)
    parent = doc.container(root, path[:-1])
    start, end = doc.value_span(parent, path[-1])
    if doc.is_block(parent, path[-1]):
        start = text.index(":", doc.offset(parent.key_mark(path[-1]))) + 1
        if "#" in text[start:end]:
            raise doc.mark(parent, path[-1]).error(
                "cannot edit this value in place (a comment is written inside it); write it on one line without "
                "the comment and retry")
        new = " " + _flow(value, doc.json)
    else:
        new = _flow(value, doc.json)
    return doc.verified(_edited(text, [(start, end, new)]), root, path, value, doc.mark(parent, path[-1]))


def set_entry(text: str, name: str, mapping: Path, key: str, value: Any) -> str:
    """``text`` with entry ``key`` of the mapping at ``mapping`` set to ``value`` (replaced, or added after the
    mapping's last entry), or removed when ``value`` is None (unchanged if it is not there)."""
    node = _root(text, name)
    for step in mapping:
        node = node[step]
    if value is None:
        return remove(text, name, mapping + (key,)) if key in node else text
    if key in node:
        return replace(text, name, mapping + (key,), value)
    return insert_entry(text, name, mapping, key, value)


def insert_entry(text: str, name: str, mapping: Path, key: str, value: Any) -> str:
    """``text`` with ``key: value`` added after the last entry of the mapping at ``mapping`` (which lacks it)."""
    root, doc = _root(text, name), _Doc(text, name)
    target = doc.container(root, mapping)
    if not isinstance(target, MarkedDict) or not target:
        raise UserError(f"cannot add {key!r} here: expected a mapping with entries", name)
    entry = f"{_flow_key(key, doc.json)}: {_flow(value, doc.json)}"
    last = list(target)[-1]
    _, end = doc.value_span(target, last)
    if doc.flow(target):
        new = (end, end, f", {entry}")
    else:
        eol = _line_end(text, end)
        indent = " " * (target.key_mark(list(target)[0]).column - 1)
        new = (eol, eol, f"{doc.newline}{indent}{entry}")
    return doc.verified(_edited(text, [new]), root, mapping + (key,), value, target.key_mark(last), added=True)


def insert_item(text: str, name: str, sequence: Path, index: int, value: Any) -> str:
    """``text`` with ``value`` inserted into the list at ``sequence`` before item ``index`` (at the end for
    ``index == len``), written like the item next to it."""
    root, doc = _root(text, name), _Doc(text, name)
    target = doc.container(root, sequence)
    if not isinstance(target, MarkedList) or not target:
        raise UserError("cannot insert here: expected a list with items", name)
    n = len(target)
    near = min(index, n - 1)
    start, end = doc.value_span(target, near)
    item = doc.node(target, near)
    if doc.flow(target):
        line_start = doc.starts[target.item_mark(near).line - 1]
        own_line = text[line_start:start].strip() == ""
        indent = text[line_start:start]
        written = _flow(value, doc.json)
        if index < n:
            sep = f",{doc.newline}{indent}" if own_line else ", "
            new = (start, start, written + sep)
        else:
            new = (end, end, (f",{doc.newline}{indent}" if own_line else ", ") + written)
    else:
        dash = text.rindex("-", 0, start)
        line_start = doc.starts[target.item_mark(near).line - 1]
        indent = " " * (dash - line_start)
        inner = " " * (start - dash)
        if isinstance(item, MarkedDict) and isinstance(value, dict) and not doc.flow(item):
            body = f"{doc.newline}{indent}{inner}".join(
                f"{_flow_key(k, doc.json)}: {_flow(v, doc.json)}" for k, v in value.items())
        else:
            body = _flow(value, doc.json)
        block = f"{indent}-{inner[1:]}{body}"
        if index < n:              # above the comment lines written just above the item (they are its)
            at = doc.comments_above(line_start)
            new = (at, at, block + doc.newline)
        else:
            eol = _line_end(text, end)
            new = (eol, eol, doc.newline + block)
    mark = target.item_mark(near)
    return doc.verified(_edited(text, [new]), root, sequence + (index,), value, mark, added=True)


def remove(text: str, name: str, path: Path) -> str:
    """``text`` without the entry or list item at ``path`` (its lines, in block style; with its comma, in flow
    style); comments on lines of their own stay."""
    root, doc = _root(text, name), _Doc(text, name)
    parent = doc.container(root, path[:-1])
    last = path[-1]
    keys = list(parent) if isinstance(parent, MarkedDict) else list(range(len(parent)))
    i = keys.index(last)
    start, end = doc.value_span(parent, last)
    begin = doc.entry_start(parent, last)
    if doc.flow(parent):
        if i + 1 < len(keys):
            span = (begin, doc.entry_start(parent, keys[i + 1]))
        elif i > 0:
            span = (doc.value_span(parent, keys[i - 1])[1], end)
        else:
            span = (begin, end)
    else:
        line_start = doc.starts[doc.mark(parent, last).line - 1]
        head = text[line_start:begin]
        if head.strip() in ("", "-") and not (head.strip() == "-" and isinstance(parent, MarkedDict)):
            stop = _next_line(text, _line_end(text, end)) if _line_end(text, end) < len(text) else len(text)
            span = (line_start, stop)
        elif i + 1 < len(keys):      # the first entry of a list item (``- t: 1``): the next entry moves up
            span = (begin, doc.entry_start(parent, keys[i + 1]))
        else:
            raise doc.mark(parent, last).error("cannot remove the only entry of this list item in place")
    return doc.verified(_edited(text, [(span[0], span[1], "")]), root, path, None, doc.mark(parent, last),
                        removed=True)


# ------------------------------------------------------------------------------------------------ helpers
def _root(text: str, name: str) -> Any:
    root = parse_text(text, name)
    if not isinstance(root, MarkedDict):
        raise UserError("expected an animation document (a mapping at the top)", name)
    return root


def _per_joint(text: str, name: str, index: int, field: str, joint: str, value: Any, one: Any) -> str:
    """Set ``joint``'s part of a key's per-joint field (``ease``, ``interpolation``): what the key says for each
    joint it poses is read (``one`` tells a single value for the key from a per-joint mapping), ``joint``'s is
    changed, and the field is written back as one value when every posed joint has the same, else per joint."""
    key = _root(text, name)["keyframes"][index]
    pose = list(key.get("pose", {}))
    raw = key.get(field)
    current: dict[str, Any] = {}
    if raw is not None:
        current = {j: _plain(raw) for j in pose} if one(raw) else {j: _plain(v) for j, v in raw.items()}
    if value is None:
        current.pop(joint, None)
    else:
        current[joint] = value
    if not current:
        return set_entry(text, name, ("keyframes", index), field, None)
    values = [current.get(j) for j in pose]
    if all(v is not None for v in values) and all(v == values[0] for v in values) and (len(pose) > 1 or
                                                                                         raw is None or one(raw)):
        written: Any = values[0]
    else:
        written = {j: current[j] for j in pose if j in current}
    if raw is not None and _plain(raw) == written:
        return text
    return set_entry(text, name, ("keyframes", index), field, written)


def _one_ease(raw: Any) -> bool:
    """A key's ``ease`` is one ease for the key (not per joint)."""
    return not isinstance(raw, dict) or any(k in ("type", "curve") for k in raw)


def _one_method(raw: Any) -> bool:
    """A key's ``interpolation`` is one method for the key (not per joint)."""
    return not isinstance(raw, dict) or "method" in raw


def _ease_value(ease: str | Mapping[str, str]) -> Any:
    return dict(ease) if isinstance(ease, Mapping) else str(ease)


def _plain(value: Any) -> Any:
    """A document's value as plain dicts and lists (marks dropped)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def _flow_key(key: str, as_json: bool) -> str:
    return json.dumps(key) if as_json or not _plain_word(key) else key


def _plain_word(s: str) -> bool:
    return bool(_PLAIN_NAME.match(s)) and s.lower() not in _YAML_WORDS


def _flow(value: Any, as_json: bool) -> str:
    """``value`` in flow style: YAML (plain words, ``{a: 1}``) or JSON."""
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, (int, float)):
        return format_time(float(value))
    if isinstance(value, str):
        return json.dumps(value) if as_json or not _plain_word(value) else value
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_flow_key(k, as_json)}: {_flow(v, as_json)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_flow(v, as_json) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} in a document")


_QUOTED = re.compile(r"""'(?:[^']|'')*'|"(?:[^"\\]|\\.)*\"""")


class _Doc:
    """One text and where its values are written (offsets from the loader's marks)."""

    def __init__(self, text: str, name: str):
        self.text, self.name = text, name
        self.json = name.lower().endswith(".json")
        self.starts = _line_starts(text, name)
        self.newline = "\r\n" if "\r\n" in text else "\n"

    def offset(self, mark: Mark) -> int:
        return self.starts[mark.line - 1] + mark.column - 1

    def node(self, container: Any, step: Any) -> Any:
        """The child at ``step``, with positions (a JSON list item is read again for them)."""
        child = container[step]
        if isinstance(child, (dict, list)) and not isinstance(child, (MarkedDict, MarkedList)):
            return container.twin(step)
        return child

    def container(self, root: Any, path: Path) -> Any:
        node = root
        for step in path:
            node = self.node(node, step)
        return node

    def comments_above(self, line_start: int) -> int:
        """The start of the run of comment lines that ends just above the line at ``line_start`` (itself when
        there is none)."""
        at = line_start
        while at > 0:
            previous = self.text.rfind("\n", 0, at - 1) + 1
            if not self.text[previous:at].strip().startswith("#"):
                break
            at = previous
        return at

    def mark(self, container: Any, step: Any) -> Mark:
        return container.value_mark(step) if isinstance(container, MarkedDict) else container.item_mark(step)

    def entry_start(self, container: Any, step: Any) -> int:
        """Where an entry (its key) or a list item starts."""
        if isinstance(container, MarkedDict):
            return self.offset(container.key_mark(step))
        return self.offset(container.item_mark(step))

    def flow(self, container: Any) -> bool:
        """A flow collection (``{...}``, ``[...]``; every JSON one)."""
        return self.json or self.text[self.offset(container.mark)] in "{["

    def is_block(self, container: Any, step: Any) -> bool:
        """The value at ``step`` is a block collection (written on the lines below its key)."""
        child = self.node(container, step)
        return isinstance(container, MarkedDict) and isinstance(child, (MarkedDict, MarkedList)) \
            and not self.flow(child)

    def value_span(self, container: Any, step: Any) -> tuple[int, int]:
        """(start, end) of the text of the value at ``step``: a scalar, a flow collection with its brackets, or
        a block collection's lines (to the end of its last line's content)."""
        text = self.text
        mark = self.mark(container, step)
        start = self.offset(mark)
        child = self.node(container, step)
        if isinstance(child, (MarkedDict, MarkedList)) and not self.flow(child):
            column = (container.key_mark(step).column if isinstance(container, MarkedDict)
                      else self._dash_column(start)) - 1
            return start, self._block_end(start, column, isinstance(child, MarkedList))
        c = text[start:start + 1]
        if c in ("{", "["):
            return start, _flow_end(self.text, start, mark, "edit this value")
        if c in ("'", '"'):
            match = _QUOTED.match(text, start)
            if match is None:
                raise mark.error("cannot edit this value in place (its quotes do not close)")
            return start, match.end()
        stop = _line_end(text, start)
        flow = self.flow(container)
        i = start
        while i < stop:
            ch = text[i]
            if (flow and ch in ",}]") or (ch == "#" and i > start and text[i - 1] in " \t"):
                break
            i += 1
        while i > start and text[i - 1] in " \t":
            i -= 1
        return start, i

    def _dash_column(self, start: int) -> int:
        """1-based column of the ``-`` of the block list item whose content starts at ``start``."""
        dash = self.text.rindex("-", 0, start)
        return dash - self.text.rfind("\n", 0, dash)

    def _block_end(self, start: int, column: int, sequence: bool) -> int:
        """End of a block collection starting at ``start`` whose key (or list dash) is at 0-based ``column``:
        its lines are those indented deeper (a list's items may sit at the key's own column)."""
        text = self.text
        end = _line_end(text, start)
        i = _next_line(text, end) if end < len(text) else len(text)
        while i < len(text):
            stop = _line_end(text, i)
            line = text[i:stop]
            stripped = line.lstrip(" ")
            if stripped.strip():
                indent = len(line) - len(stripped)
                if not (indent > column or (sequence and indent == column and stripped.startswith("-"))):
                    break
                end = stop
            if stop >= len(text):
                break
            i = _next_line(text, stop)
        return end

    def verified(self, new: str, root: Any, path: Path, value: Any, mark: Mark, added: bool = False,
                 removed: bool = False) -> str:
        """``new`` if it parses to exactly ``root`` with the one change at ``path``; else a UserError at
        ``mark`` (the text is not changed)."""
        expected = _plain(root)
        parent = expected
        for step in path[:-1]:
            parent = parent[step]
        written = _numbers(copy.deepcopy(value))
        if removed:
            del parent[path[-1]]
        elif added and isinstance(parent, list):
            parent.insert(path[-1], written)
        else:
            parent[path[-1]] = written
        try:
            got = _plain(parse_text(new, self.name))
        except UserError:
            got = None
        if got != expected:
            where = ".".join(str(s) for s in path)
            raise mark.error(f"cannot edit {where} in place (it is written through an alias, a tag or in a form "
                             "this edit does not keep); edit the file by hand")
        return new


def _numbers(value: Any) -> Any:
    """A new value as a file holds it once written: plain dicts and lists, each float as
    :func:`~.writer.format_time` writes it."""
    if isinstance(value, dict):
        return {k: _numbers(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_numbers(v) for v in value]
    if isinstance(value, float):
        return float(format_time(value))
    return value
