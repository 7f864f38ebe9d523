"""Loading YAML/JSON documents: plain values at the speed of the parsers, a line and column when asked for.

:func:`load_document` turns a file into plain Python values — ``dict``, ``list``, ``str``, ``int``,
``float``, ``bool``, ``None`` — and returns the root as a :class:`Field`, whose typed accessors raise
:class:`UserError` rendered ``FILE:LINE:COLUMN: keyframes[3].t: expected a number, got 'abc'``.

One reader per format gives the values:

- YAML is composed by LibYAML's C parser when PyYAML has it (``yaml.__with_libyaml__``, LibYAML 0.2.6 or
  later: older versions have no nesting limit and overflow the C stack on deeply nested files), else by
  PyYAML's pure-Python parser, and built into values by :class:`_Builder` with ``SafeLoader``'s
  constructors (the safe subset: no arbitrary objects). When LibYAML finds a syntax error, or composes
  something PyYAML reads differently, PyYAML's parser reads the text instead, so values and messages are
  the same with or without LibYAML.
- JSON is read by Python's json module (its C decoder, and its syntax errors).

Where a value is written is found only when a message (or a caller) asks: the document's text is read
again by :func:`parse_text`, the marking reading, once per document (:class:`~.field.Document`). For
YAML that is the same reader recording every value's position; for JSON, the json module's pure-Python
decoder (the C decoder's twin: the same grammar and values) recording where every key and value starts.
A JSON file's lines end at ``\\n``, ``\\r\\n`` or a lone ``\\r``; a YAML file's as YAML counts them.

The document layer's other names (:class:`Field`, :class:`Mark`, the marked containers, ...) live in
:mod:`.field` and :mod:`.marks` and are importable from here.

Deviations from the parsers' defaults, all in the user's favour:

- a duplicate key in a mapping is an error (YAML and json would silently keep the last one);
- ``1e3`` and ``1E-3`` are floats, as in YAML 1.2 and JSON (PyYAML's YAML 1.1 resolver reads them as
  strings).
"""

from __future__ import annotations

import json
import json.decoder
import json.scanner
import re
from array import array
from functools import lru_cache, partial
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from servotween.controller.errors import UserError

from .bundled import shown
from .field import (Document, Field, KeyPositions, Lines, Located, Where, describe, is_name, nowhere, placed,
                    suggest, unknown)
from .marks import Mark, MarkedDict, MarkedList, Positions, line_column, line_starts, pack, packed_positions

__all__ = ["Document", "Field", "KeyPositions", "Lines", "Located", "Mark", "MarkedDict", "MarkedList", "Where",
           "describe", "is_name", "load_document", "nowhere", "parse_document", "parse_text", "placed",
           "read_text", "suggest", "unknown"]


def read_text(path: str | Path) -> str:
    """The file's text (UTF-8, an optional BOM dropped); unreadable or undecodable files raise UserError."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise UserError("no such file", name) from None
    except IsADirectoryError:
        raise UserError("is a directory, expected a file", name) from None
    except OSError as e:
        raise UserError(f"cannot read: {e.strerror or e}", name) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        column = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise UserError(f"not a text file: invalid UTF-8 byte 0x{data[e.start]:02x}", name, line,
                        column) from None


def load_document(path: str | Path) -> Field:
    """Read a YAML or JSON file (by its extension .json) and return its root as a Field.

    Raises:
        UserError: the file is missing, unreadable, not UTF-8 text, empty, or not valid YAML/JSON,
            or a mapping has a duplicate key.
    """
    return parse_document(read_text(path), shown(path), as_json=str(path).lower().endswith(".json"))


def parse_document(text: str, name: str, as_json: bool | None = None) -> Field:
    """:func:`load_document` for a document's text, named ``name`` in messages (its file, as :func:`shown`
    names it; ``as_json``: JSON rather than YAML, by default when ``name`` ends in .json).

    The values are plain (dict, list, scalars); positions are found when first asked for (see module doc).
    """
    as_json = _is_json(name, as_json)
    value = _parse_json(text, name, marked=False) if as_json else _parse_yaml(text, name, marked=False)
    return Field(value, document=Document(name, partial(parse_text, text, name, as_json)))


def parse_text(text: str, name: str, as_json: bool | None = None) -> Any:
    """The marking reading of a YAML (or JSON: ``as_json``, by default when ``name`` ends in .json) document:
    its values as :class:`MarkedDict`, :class:`MarkedList` and scalars, which know where they are written;
    ``name`` is how messages name the file.

    Raises:
        UserError: syntax errors (with position and YAML's/JSON's problem on one line), duplicate keys,
            unsupported tags, recursive aliases, an empty document, more than one document.
    """
    as_json = _is_json(name, as_json)
    if len(text) <= KEPT_CHARS:
        return _kept(text, name, as_json)
    return _parse_json(text, name, marked=True) if as_json else _parse_yaml(text, name, marked=True)


KEPT_CHARS = 1 << 20
"""Texts up to this many characters have their marked reading kept (:func:`_kept`); a longer one (a recorded
animation) is read again when asked, so that its reading is not held in memory after its document is gone."""


@lru_cache(maxsize=2)
def _kept(text: str, name: str, as_json: bool) -> Any:
    """:func:`parse_text`'s reading, the last two kept: an editor reads the text it just wrote once to verify
    the edit and again for the positions of its messages, and the next edit starts from that text. The
    values are shared, so nothing may change them (nothing does: readers copy what they change)."""
    return _parse_json(text, name, marked=True) if as_json else _parse_yaml(text, name, marked=True)


def _is_json(name: str, as_json: bool | None) -> bool:
    return name.lower().endswith(".json") if as_json is None else as_json


# -- YAML ------------------------------------------------------------------------------------------

_FLOAT_WITHOUT_DOT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e3`` as a float (YAML 1.2, JSON)."""


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_WITHOUT_DOT, list("-+0123456789."))

_C_LOADER: list[type | None] = []   # the LibYAML loader class once made (None: this LibYAML is too old)


def _c_loader() -> type | None:
    """:class:`_Loader` on LibYAML's C parser, or None when PyYAML has no LibYAML (or one before 0.2.6)."""
    if not getattr(yaml, "__with_libyaml__", False):
        return None
    if not _C_LOADER:
        from yaml._yaml import get_version

        cls = None
        if tuple(get_version()) >= (0, 2, 6):
            class _CLoader(yaml.CSafeLoader):
                """CSafeLoader that also reads ``1e3`` as a float, as :class:`_Loader` does."""

            _CLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_WITHOUT_DOT, list("-+0123456789."))
            cls = _CLoader
        _C_LOADER.append(cls)
    return _C_LOADER[0]


_MERGE_TAG = "tag:yaml.org,2002:merge"
_STR_TAG = "tag:yaml.org,2002:str"
_CONTAINER_TAGS = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")
_PLAIN_SCALAR_TAGS = frozenset(f"tag:yaml.org,2002:{t}" for t in ("null", "bool", "int", "float"))
"""Tags whose SafeConstructor function is called directly (it returns the value; no bookkeeping needed)."""


def _one_line(text: str | None) -> str:
    return " ".join((text or "").split())


def _position(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of ``text``, lines counted at ``\\n``."""
    line = text.count("\n", 0, index) + 1
    return line, index - (text.rfind("\n", 0, index) + 1) + 1


def _parse_yaml(text: str, name: str, marked: bool) -> Any:
    """YAML with LibYAML's parser when there is one; its syntax errors are read again by PyYAML's."""
    # Tabs (PyYAML is stricter about them) and byte-order marks inside the text (LibYAML skips them) are
    # left to PyYAML, so that every document reads the same with or without LibYAML.
    c_loader = _c_loader() if "\t" not in text and "\ufeff" not in text else None
    if c_loader is not None:
        try:
            return _build_yaml(c_loader, text, name, marked)
        except (yaml.YAMLError, RecursionError, _PyYAMLDiffers):
            pass  # the pure-Python parser's messages and marks are the ones users (and the tests) know
    try:
        return _build_yaml(_Loader, text, name, marked)
    except yaml.MarkedYAMLError as e:
        raise _yaml_error(text, name, e) from None
    except yaml.reader.ReaderError as e:
        line, column = _position(text, e.position)
        raise UserError(f"YAML syntax error: {_one_line(e.reason)} {_describe_char(e.character)}",
                        name, line, column) from None
    except yaml.YAMLError as e:
        raise UserError(f"YAML syntax error: {_one_line(str(e))}", name) from None
    except RecursionError:
        raise UserError("the document is nested too deeply", name) from None


def _yaml_error(text: str, name: str, e: yaml.MarkedYAMLError) -> UserError:
    """PyYAML's error as one line at its position (an indentation mistake in words, when it is one)."""
    from .indentation import indentation_hint     # only for a document that does not parse

    mark = e.problem_mark or e.context_mark
    hint = None if mark is None or isinstance(e, yaml.constructor.ConstructorError) else \
        indentation_hint(text, mark.line + 1)
    if hint is not None:
        line, column, message = hint
        return UserError(f"YAML indentation error: {message}", name, line, column)
    what = _one_line(e.problem) or _one_line(e.context)
    if e.problem and e.context:
        what += f" ({_one_line(e.context)})"
    if "'\\t'" in (e.problem or "") or "tab character" in (e.problem or ""):
        what += "; expected spaces: YAML does not allow tabs for indentation"
    kind = "YAML error" if isinstance(e, yaml.constructor.ConstructorError) else "YAML syntax error"
    if mark is None:
        return UserError(f"{kind}: {what}", name)
    return UserError(f"{kind}: {what}", name, mark.line + 1, mark.column + 1)


def _describe_char(c: Any) -> str:
    code = ord(c) if isinstance(c, str) and len(c) == 1 else c
    return f"(character U+{code:04X})" if isinstance(code, int) else ""


def _build_yaml(loader_class: type, text: str, name: str, marked: bool) -> Any:
    loader = loader_class(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise UserError("the file is empty, expected a document", name)
        libyaml = None if loader_class is _Loader else text
        return _Builder(loader, name, libyaml, Positions(name) if marked else None).build(node)
    finally:
        loader.dispose()


class _PyYAMLDiffers(Exception):
    """LibYAML composed something PyYAML reads differently (see _Builder): read it with PyYAML."""


def _yaml_position(node: yaml.Node) -> int:
    m = node.start_mark
    return pack(m.line + 1, m.column + 1)


def _hashable(value: Any) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def _is_empty(node: yaml.Node) -> bool:
    """Whether ``node`` is an empty plain scalar (nothing written: a null)."""
    return (isinstance(node, yaml.ScalarNode) and node.value == "" and not node.style
            and node.start_mark.index == node.end_mark.index)


class _Builder:
    """Turns a composed YAML node tree into values: plain ones, or (``positions`` given) MarkedDict and
    MarkedList recording where every value starts.

    For a tree that LibYAML composed (``text`` given), it keeps to what PyYAML would have given: an empty
    value after ``key:`` is marked right after the colon (LibYAML marks one in a flow mapping at the next
    token), and it raises _PyYAMLDiffers where the two parsers differ in more than that (block scalars,
    whose headers LibYAML reads more leniently; explicit ``?`` keys without a value; empty keys). The
    decisions do not depend on whether positions are recorded, so both readings agree.
    """

    def __init__(self, loader: yaml.SafeLoader, name: str, text: str | None, positions: Positions | None):
        self.loader = loader
        self.name = name
        self.text = text
        self.positions = positions
        self.constructors = loader.yaml_constructors
        self.done: dict[int, Any] = {}      # id(node) -> container: aliases share one value, as in PyYAML
        self.building: set[int] = set()     # containers on the current path: an alias to one is recursive

    def mark(self, node: yaml.Node) -> Mark:
        m = node.start_mark
        return Mark(self.name, m.line + 1, m.column + 1)

    def build(self, node: yaml.Node) -> Any:
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node)
        key = id(node)
        if key in self.done:
            return self.done[key]
        if key in self.building:
            raise self.mark(node).error("a YAML alias refers to its own parent (a recursive document)")
        self.building.add(key)
        try:
            value: Any
            if isinstance(node, yaml.MappingNode):
                value = self.mapping(node)
            elif isinstance(node, yaml.SequenceNode):
                value = self.sequence(node)
            else:
                value = self.loader.construct_object(node, deep=True)
            if node.tag not in _CONTAINER_TAGS:
                raise self.mark(node).error(f"unsupported YAML tag {node.tag!r}")
        finally:
            self.building.discard(key)
        self.done[key] = value
        return value

    def scalar(self, node: yaml.ScalarNode) -> Any:
        tag = node.tag
        style = node.style
        if style and style in "|>" and self.text is not None:
            raise _PyYAMLDiffers
        if tag == _STR_TAG:
            if not style and not node.value and self.text is not None:
                raise _PyYAMLDiffers  # an empty plain scalar as a string: tagged `!`, which PyYAML reads as null
            return node.value
        if tag in _PLAIN_SCALAR_TAGS:
            return self.constructors[tag](self.loader, node)
        return self.loader.construct_object(node, deep=True)

    def sequence(self, node: yaml.SequenceNode) -> list:
        build = self.build
        if self.positions is None:
            return [build(item) for item in node.value]
        out = MarkedList(build(item) for item in node.value)
        self.positions.place(out, [_yaml_position(node), *map(_yaml_position, node.value)])
        return out

    def mapping(self, node: yaml.MappingNode) -> dict:
        record = self.positions is not None
        out: dict = MarkedDict() if record else {}
        entries = [_yaml_position(node)] if record else []
        merged: list[tuple[dict, Any]] = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merged.extend(self.merge_sources(value_node))
                continue
            key = self.key(node, key_node, out)
            out[key] = self.build(value_node)
            at = self.value_position(node, key_node, value_node)
            if at is not None:
                entries += (_yaml_position(key_node), at)
        for source, key in merged:  # YAML merge keys (<<): explicit keys win, earlier sources win
            if key not in out:
                out[key] = source[key]
                if isinstance(out, MarkedDict) and isinstance(source, MarkedDict):
                    out._extra = {**(out._extra or {}), key: source._entry(key)}
        if isinstance(out, MarkedDict):
            assert self.positions is not None
            self.positions.place(out, entries)
        return out

    def key(self, node: yaml.MappingNode, key_node: yaml.Node, out: dict) -> Any:
        """The key written at ``key_node`` in the mapping ``node``: a scalar, not yet in ``out``."""
        if self.text is not None and _is_empty(key_node):
            raise _PyYAMLDiffers
        key = self.build(key_node)
        if isinstance(key, (dict, list)) or not _hashable(key):
            raise self.mark(key_node).error(f"expected a name as key, got {describe(key)}")
        if key in out:
            raise self.duplicate(node, key_node, key)
        return key

    def value_position(self, node: yaml.MappingNode, key_node: yaml.Node, value_node: yaml.Node) -> int | None:
        """Where the value of ``key_node`` starts, or None when positions are not recorded; for an empty value
        in a tree LibYAML composed, where PyYAML marks it (decided whether recorded or not)."""
        if self.text is not None and _is_empty(value_node):
            at = self.empty_value_position(node, key_node, value_node)
            return at if self.positions is not None else None
        return _yaml_position(value_node) if self.positions is not None else None

    def duplicate(self, node: yaml.MappingNode, key_node: yaml.Node, key: Any) -> UserError:
        """The error for ``key`` written a second time (at ``key_node``) in the mapping ``node``."""
        first = next(k for k, _ in node.value if k.tag != _MERGE_TAG and self.build(k) == key)
        return self.mark(key_node).error(f"duplicate key {describe(key)} (first at line {first.start_mark.line + 1}); "
                                         "each key may appear once in a mapping")

    def empty_value_position(self, node: yaml.MappingNode, key_node: yaml.Node, value_node: yaml.Node) -> int:
        """Where PyYAML marks the empty value of ``key_node`` in a mapping that LibYAML composed."""
        text, end = self.text or "", key_node.end_mark
        i = end.index
        while text.startswith(" ", i):
            i += 1
        if text.startswith(":", i):                    # right after the colon
            return pack(end.line + 1, end.column + i - end.index + 2)
        if node.flow_style and text.startswith((",", "}"), i):  # {a, b}: at the next token, as both do
            return _yaml_position(value_node)
        raise _PyYAMLDiffers

    def merge_sources(self, node: yaml.Node) -> list[tuple[dict, Any]]:
        nodes = node.value if isinstance(node, yaml.SequenceNode) else [node]
        pairs: list[tuple[dict, Any]] = []
        for n in nodes:
            source = self.build(n)
            if not isinstance(source, dict):
                raise self.mark(n).error(f"a merge key (<<) expects a mapping, got {describe(source)}")
            pairs.extend((source, k) for k in source)
        return pairs


# -- JSON ------------------------------------------------------------------------------------------

class _DuplicateKey(Exception):
    """A mapping read by json's C decoder has a key twice (where: the marking reading finds it)."""


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise _DuplicateKey
    return out


def _reject_json_constant(word: str) -> None:
    raise ValueError(f"{word} is not valid JSON")


def _parse_json(text: str, name: str, marked: bool) -> Any:
    """JSON's values by the json module's C decoder; ``marked``: read again with positions (_JsonMarks)."""
    try:
        value = json.loads(text, object_pairs_hook=_unique_pairs, parse_constant=_reject_json_constant)
    except _DuplicateKey:
        _check_json(text, name)   # a syntax error anywhere is reported first
        marked = True             # the marking reading raises at the first duplicate in the file
    except (ValueError, RecursionError) as e:
        raise _json_error(text, name, e) from None
    if not marked:
        return value
    try:
        return _JsonMarks(text, name).document()
    except RecursionError:
        raise UserError("the document is nested too deeply", name) from None


def _check_json(text: str, name: str) -> None:
    """Raise json's own syntax error for ``text``, if it has one."""
    try:
        json.loads(text, parse_constant=_reject_json_constant)
    except (ValueError, RecursionError) as e:
        raise _json_error(text, name, e) from None


def _json_error(text: str, name: str, e: Exception) -> UserError:
    """json's error as one line, at its position (a trailing comma at the comma)."""
    if isinstance(e, json.JSONDecodeError):
        comma = _trailing_comma(text, e.pos)
        if comma is not None:
            item = "value" if text[e.pos] == "]" else '"key": value'
            return UserError(f"JSON syntax error: trailing comma before {text[e.pos]!r}; expected another {item}, "
                             "or no comma (JSON allows no trailing comma)", name, *line_column(text, comma))
        return UserError(f"JSON syntax error: {e.msg}", name, *line_column(text, e.pos))
    if isinstance(e, RecursionError):
        return UserError("JSON syntax error: nesting too deep", name)
    return UserError(f"JSON syntax error: {e}", name)


def _trailing_comma(text: str, index: int) -> int | None:
    """Index of the comma just before the ``]`` or ``}`` at ``index`` (whitespace between), else None."""
    if index >= len(text) or text[index] not in "]}":
        return None
    before = len(text[:index].rstrip())
    return before - 1 if before and text[before - 1] == "," else None


# The json module's pure-Python decoder, the twin of its C one (not in the type stubs).
_decoder: Any = json.decoder
_scanner: Any = json.scanner
_skip_space = _decoder.WHITESPACE.match
_scanstring = _decoder.scanstring


class _JsonMarks:
    """Reads valid JSON with the json module's pure-Python decoder, recording where every value and key starts.

    The decoder's own object and array readers (``json.decoder.JSONObject``, ``JSONArray``) do the reading;
    this class only wraps the scanner they call for each value, noting the value's offset (and the key's,
    which starts where the previous entry's separator ends), and turns what they return into MarkedDict and
    MarkedList. A key written twice raises at its second occurrence, the first in the file's order.
    """

    def __init__(self, text: str, name: str):
        self.text = text
        self.name = name
        self.positions = Positions(name)   # character offsets while reading, then line << 32 | column
        self.starts = line_starts(text)
        decoder: Any = json.JSONDecoder(parse_constant=_reject_json_constant)
        decoder.parse_object = self.parse_object
        decoder.parse_array = self.parse_array
        self.scan = _scanner.py_make_scanner(decoder)

    def document(self) -> Any:
        """The document's values (marked containers, scalars)."""
        start = _skip_space(self.text, 0).end()
        value, _ = self.scan(self.text, start)
        data = np.frombuffer(self.positions.data, dtype=np.int64)
        self.positions.data = array("q", packed_positions(self.starts, data).tobytes())
        return value

    def parse_object(self, s_and_end: tuple[str, int], strict: bool, scan_once: Any, object_hook: Any,
                     object_pairs_hook: Any, memo: dict) -> tuple[MarkedDict, int]:
        s, end = s_and_end                  # end: just after the {
        entries = [end - 1]
        seen: dict[str, int] = {}
        after = [end]                       # where the next key's whitespace starts

        def value(s: str, i: int) -> tuple[Any, int]:
            k = _skip_space(s, after[0]).end()
            key = _scanstring(s, k + 1, strict)[0]
            if key in seen:
                raise self.duplicate(key, k, seen[key])
            seen[key] = k
            entries.append(k)
            entries.append(i)
            v, stop = scan_once(s, i)
            after[0] = _skip_space(s, stop).end() + 1     # past the comma
            return v, stop

        pairs, stop = _decoder.JSONObject(s_and_end, strict, value, None, list, memo)
        out = MarkedDict()
        out.update(pairs)
        self.positions.place(out, entries)
        return out, stop

    def parse_array(self, s_and_end: tuple[str, int], scan_once: Any) -> tuple[MarkedList, int]:
        entries = [s_and_end[1] - 1]

        def item(s: str, i: int) -> tuple[Any, int]:
            entries.append(i)
            return scan_once(s, i)

        values, stop = _decoder.JSONArray(s_and_end, item)
        out = MarkedList(values)
        self.positions.place(out, entries)
        return out, stop

    def duplicate(self, key: str, offset: int, first: int) -> UserError:
        line, column = line_column(self.text, offset)
        first_line, _ = line_column(self.text, first)
        return UserError(f"duplicate key {describe(key)} (first at line {first_line}); "
                         "each key may appear once in a mapping", self.name, line, column)
