"""Loading YAML/JSON documents with a line and column on every value, and typed access for validators.

:func:`load_document` turns a file into plain Python values — :class:`MarkedDict`, :class:`MarkedList`,
``str``, ``int``, ``float``, ``bool``, ``None`` — and returns the root as a :class:`Field`. A
:class:`Field` is a cursor (value, position, path such as ``keyframes[3].t``) whose typed accessors raise
:class:`UserError` rendered ``FILE:LINE:COLUMN: keyframes[3].t: expected a number, got 'abc'``.

Where every value starts is kept as one integer per value and becomes a :class:`Mark` only when a
message (or a caller) asks, so a file of 10⁵ keys loads at about the speed of its parser:

- YAML is composed by LibYAML's C parser when PyYAML has it (``yaml.__with_libyaml__``, LibYAML 0.2.6 or
  later: older versions have no nesting limit and overflow the C stack on deeply nested files), else by
  PyYAML's pure-Python parser. Only the safe subset is read (``SafeLoader``'s constructors: no arbitrary
  objects). When the C parser finds a syntax error, the pure-Python parser reads the file again for the
  message, so errors are the same with or without LibYAML.
- ``.json`` files are read by Python's json module (its C scanner, and its syntax errors). Positions are
  recorded for the mappings along the way and for the items of lists; inside one item of a list they are
  found when first asked for, by reading that item again on its own. A JSON file containing characters
  that YAML rejects or counts as line breaks (DEL, C1 controls, U+2028, U+2029, U+FFFE, U+FFFF, a CR
  alone) is read through the YAML composer instead, as before, so its messages and lines do not change.

Deviations from PyYAML's defaults, all in the user's favour:

- a duplicate key in a mapping is an error (YAML would silently keep the last one);
- ``1e3`` and ``1E-3`` are floats, as in YAML 1.2 and JSON (YAML 1.1 reads them as strings).

Paths in messages are 0-based list indices and mapping keys, e.g. ``keyframes[0].pose.base``.
"""

from __future__ import annotations

import difflib
import gc
import json
import json.decoder
import math
import re
from array import array
from contextlib import contextmanager
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from collections.abc import Mapping
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
import yaml

from servotween.controller.errors import UserError
from .bundled import shown

from .indentation import indentation_hint


@dataclass(frozen=True)
class Mark:
    """A position in a file: 1-based line and column."""

    file: str
    line: int
    column: int

    def error(self, message: str) -> UserError:
        """A UserError at this position."""
        return UserError(message, self.file, self.line, self.column)


class _Positions:
    """Where the values of one document start, one integer each, turned into lines and columns on demand.

    YAML documents store ``line << 32 | column`` (1-based) per value; JSON documents store the value's
    character offset into ``text``, lines being counted at ``\\n`` as json counts them.
    """

    __slots__ = ("name", "data", "text", "reader", "_starts")

    def __init__(self, name: str, text: str | None = None):
        self.name = name
        self.data = array("q")
        self.text = text
        self.reader: _JsonReader | None = None  # reads one JSON item again for the positions inside it
        self._starts: np.ndarray | None = None

    def place(self, container: MarkedDict | MarkedList, entries: list[int]) -> None:
        """Store a container's own position then its entries' (see MarkedDict, MarkedList)."""
        container._pos = self
        container._base = len(self.data)
        self.data.extend(entries)

    def reread(self, offset: int) -> MarkedDict | MarkedList:
        """The JSON container at ``offset`` with its entries' positions (see _JsonReader.reread)."""
        assert self.reader is not None, "only a JSON document is read again"
        return self.reader.reread(offset)

    def mark(self, i: int) -> Mark:
        line, column = self.line_column(self.data[i])
        return Mark(self.name, line, column)

    def line_column(self, value: int) -> tuple[int, int]:
        """(line, column) of a stored value."""
        if self.text is None:
            return value >> 32, value & 0xFFFFFFFF
        starts = self.line_starts()
        line = int(np.searchsorted(starts, value, side="right"))
        return line, value - int(starts[line - 1]) + 1

    def lines_columns(self, start: int, stop: int) -> tuple[list[int], list[int]]:
        """Lines and columns of the stored values start..stop, as lists."""
        values = np.frombuffer(self.data[start:stop], dtype=np.int64)  # a copy: the table may grow later
        if self.text is None:
            return (values >> 32).tolist(), (values & 0xFFFFFFFF).tolist()
        starts = self.line_starts()
        lines = np.searchsorted(starts, values, side="right")
        return lines.tolist(), (values - starts[lines - 1] + 1).tolist()

    def line_starts(self) -> np.ndarray:
        """Offset of the first character of every line of ``text``."""
        if self._starts is None:
            text = self.text or ""
            if text.isascii():
                breaks = np.flatnonzero(np.frombuffer(text.encode("ascii"), dtype=np.uint8) == 10) + 1
            else:
                breaks = np.fromiter((m.end() for m in re.finditer("\n", text)), dtype=np.int64)
            self._starts = np.concatenate([np.zeros(1, dtype=np.int64), breaks.astype(np.int64)])
        return self._starts


class MarkedDict(dict):
    """A mapping read from a file, which knows where it, each of its keys and each value start.

    Attributes (computed on demand):
        mark: where the mapping starts.
        key_marks: key -> position of the key.
        value_marks: key -> position of the value.
    """

    # Positions live in the document's table: the mapping's own at _base, then key and value of the i-th
    # key written in the file at _base + 1 + 2i and _base + 2 + 2i. Keys taken from a YAML merge (<<)
    # follow the written ones in the mapping and keep their source's positions (_extra).
    __slots__ = ("_pos", "_base", "_slots", "_extra", "_twins")
    _pos: _Positions
    _base: int

    def __init__(self) -> None:
        super().__init__()
        self._slots: dict[Any, int] | None = None
        self._extra: dict[Any, int] | None = None
        self._twins: dict[Any, Any] | None = None

    @property
    def mark(self) -> Mark:
        return self._pos.mark(self._base)

    def key_mark(self, key: Any) -> Mark:
        """Where ``key`` is written."""
        return self._pos.mark(self._entry(key))

    def value_mark(self, key: Any) -> Mark:
        """Where the value of ``key`` starts."""
        return self._pos.mark(self._entry(key) + 1)

    child_mark = value_mark

    @property
    def key_marks(self) -> dict[Any, Mark]:
        return {k: self.key_mark(k) for k in self}

    @property
    def value_marks(self) -> dict[Any, Mark]:
        return {k: self.value_mark(k) for k in self}

    def _entry(self, key: Any) -> int:
        if self._extra is not None and key in self._extra:
            return self._extra[key]
        if self._slots is None:
            self._slots = {k: i for i, k in enumerate(self)}
        return self._base + 1 + 2 * self._slots[key]

    def twin(self, key: Any) -> MarkedDict | MarkedList:
        """The value of ``key`` (a plain dict or list that a JSON scanner built) read again with positions."""
        if self._twins is None:
            self._twins = {}
        if key not in self._twins:
            self._twins[key] = self._pos.reread(self._pos.data[self._entry(key) + 1])
        return self._twins[key]


class MarkedList(list):
    """A sequence read from a file, which knows where it and each of its items start.

    Attributes (computed on demand):
        mark: where the sequence starts.
        item_marks: position of each item, same length as the list.
    """

    # Positions: the list's own at _base, item i at _base + 1 + i.
    __slots__ = ("_pos", "_base", "_twins")
    _pos: _Positions
    _base: int

    def __init__(self) -> None:
        super().__init__()
        self._twins: dict[int, Any] | None = None

    @property
    def mark(self) -> Mark:
        return self._pos.mark(self._base)

    def item_mark(self, i: int) -> Mark:
        """Where item ``i`` starts."""
        return self._pos.mark(self._base + 1 + i)

    child_mark = item_mark

    @property
    def item_marks(self) -> list[Mark]:
        return [self.item_mark(i) for i in range(len(self))]

    def item_lines_columns(self) -> tuple[list[int], list[int]]:
        """Line and column of every item, as two lists (one vectorised look-up for long lists)."""
        return self._pos.lines_columns(self._base + 1, self._base + 1 + len(self))

    def entry_key_marks(self, i: int, key: Any) -> KeyMarks:
        """Where the keys of the mapping ``self[i][key]`` are written (see :class:`KeyMarks`)."""
        inner = self[i].get(key)
        if isinstance(inner, MarkedDict):
            if inner._extra is not None:  # keys from a YAML merge: their positions are their source's
                return KeyMarks(inner._pos, 0, (), {k: inner._pos.line_column(inner._pos.data[inner._entry(k)])
                                                    for k in inner})
            return KeyMarks(inner._pos, inner._base, tuple(inner))
        return KeyMarks(self._pos, self._pos.data[self._base + 1 + i], (key,))

    def twin(self, i: int) -> MarkedDict | MarkedList:
        """Item ``i`` (a plain dict or list that a JSON scanner built) read again with positions."""
        if self._twins is None:
            self._twins = {}
        if i not in self._twins:
            self._twins[i] = self._pos.reread(self._pos.data[self._base + 1 + i])
        return self._twins[i]



class KeyMarks(Mapping):
    """key -> (line, column) where each key of one mapping of a document is written, found when first read.

    It holds the document's position table (and, for JSON, the text to read the mapping's item again),
    not the document's values: the many keys of a long file can each keep one cheaply.
    """

    __slots__ = ("_positions", "_at", "_keys", "_marks")

    def __init__(self, positions: _Positions, at: int, keys: tuple = (), marks: dict | None = None):
        """``keys``: the mapping's keys in file order when its entries start at table index ``at`` (YAML);
        else ``at`` is the character offset of the list item whose entry ``keys[0]`` is the mapping (JSON)."""
        self._positions, self._at, self._keys, self._marks = positions, at, keys, marks

    def _all(self) -> dict:
        if self._marks is None:
            pos, at = self._positions, self._at
            if pos.text is None:
                self._marks = {k: pos.line_column(pos.data[at + 1 + 2 * i]) for i, k in enumerate(self._keys)}
            else:
                inner = pos.reread(at).twin(self._keys[0])
                self._marks = ({k: pos.line_column(pos.data[inner._entry(k)]) for k in inner}
                               if isinstance(inner, MarkedDict) else {})
        return self._marks

    def __getitem__(self, key: Any) -> tuple[int, int]:
        return self._all()[key]

    def __iter__(self) -> Iterator:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


def describe(value: Any) -> str:
    """A short rendering of a user's value for messages: ``'abc'``, ``12``, ``a mapping``, ``null``."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return repr(value if len(value) <= 40 else value[:37] + "...")
    if isinstance(value, (int, float)):
        return repr(value)
    return f"a {type(value).__name__} value"


def suggest(word: Any, choices: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to ``word``, or ``''``."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def unknown(kind: str, word: Any, choices: Sequence[str]) -> str:
    """The message for a name not in ``choices``.

    >>> unknown("method", "cubic_spine", ["linear", "cubic_spline"])
    "unknown method 'cubic_spine' (did you mean 'cubic_spline'?); expected one of: linear, cubic_spline"
    """
    return f"unknown {kind} {describe(word)}{suggest(word, choices)}; expected one of: {', '.join(choices)}"


def _under_previous(entries: dict[str, Field], child: Field) -> str:
    """For an unknown key right after a key with no value, written on a line of its own: the hint that it
    may belong under that key (indented too little), else ''."""
    if not entries:
        return ""
    name, previous = list(entries.items())[-1]
    if previous.value is not None:
        return ""
    above, mark = previous.key_mark, child.key_mark
    if mark.line <= above.line or mark.column != above.column:
        return ""
    return (f"; if it belongs to {name!r} (line {above.line}, which has no value), "
            f"indent it under that key (past column {above.column})")


_PLAIN_KEY = re.compile(r"[^\s.\[\]'\"]+")


def is_name(v: Any) -> bool:
    """Whether ``v`` can name a field or joint: a non-empty printable string without surrounding spaces."""
    return isinstance(v, str) and v != "" and v.strip() == v and v.isprintable()


class Field:
    """A value read from a file, with where it is and how the user names it.

    Attributes:
        value: the plain value (MarkedDict, MarkedList, a scalar, or inside a JSON list's item a plain
            dict or list).
        mark: position of the value (found when first asked for).
        path: dotted path from the document root, e.g. ``keyframes[3].pose.base`` ('' at the root).
        key_mark: position of the key this value belongs to (``mark`` for list items and the root).
    """

    __slots__ = ("value", "path", "_mark", "_key_mark", "_parent", "_key")

    def __init__(self, value: Any, mark: Mark | None = None, path: str = "", key_mark: Mark | None = None,
                 parent: Field | None = None, key: Any = None):
        """``mark`` and ``key_mark`` may be left out for the entry ``key`` of the container ``parent``."""
        self.value = value
        self.path = path
        self._mark = mark
        self._key_mark = key_mark
        self._parent = parent
        self._key = key

    @property
    def mark(self) -> Mark:
        if self._mark is None:
            assert self._parent is not None, "a Field without a parent is made with its mark"
            self._mark = self._parent._child_mark(self._key)
        return self._mark

    @property
    def key_mark(self) -> Mark:
        if self._key_mark is None:
            parent = self._parent
            self._key_mark = (parent._child_key_mark(self._key)
                              if parent is not None and isinstance(parent.value, dict) else self.mark)
        return self._key_mark

    @property
    def file(self) -> str:
        return self.mark.file

    @property
    def line(self) -> int:
        return self.mark.line

    @property
    def column(self) -> int:
        return self.mark.column

    def _marked(self) -> MarkedDict | MarkedList | None:
        """This value as a container that knows its entries' positions, or None."""
        v = self.value
        if isinstance(v, (MarkedDict, MarkedList)):
            return v
        if self._parent is None or not isinstance(v, (dict, list)):
            return None
        outer = self._parent._marked()
        return None if outer is None else outer.twin(self._key)

    def _child_mark(self, key: Any) -> Mark:
        marked = self._marked()
        return self.mark if marked is None else marked.child_mark(key)

    def _child_key_mark(self, key: Any) -> Mark:
        marked = self._marked()
        return marked.key_mark(key) if isinstance(marked, MarkedDict) else self.mark

    def error(self, message: str, at_key: bool = False) -> UserError:
        """A UserError ``PATH: MESSAGE`` at the value (or at its key)."""
        mark = self.key_mark if at_key else self.mark
        return mark.error(f"{self.path}: {message}" if self.path else message)

    def expected(self, what: str) -> UserError:
        """``PATH: expected WHAT, got VALUE``."""
        return self.error(f"expected {what}, got {describe(self.value)}")

    # -- containers --------------------------------------------------------------------------------

    def mapping(self, allowed: Sequence[str] | None = None, required: Sequence[str] = ()) -> dict[str, Field]:
        """The entries of a mapping with string keys, in file order.

        Args:
            allowed: the keys that may appear (None: any string key); an unknown key is an error at the key,
                with the closest allowed name suggested.
            required: keys that must appear (error at the mapping's start).
        """
        if not isinstance(self.value, dict):
            raise self.expected("a mapping")
        out: dict[str, Field] = {}
        for key in self.value:
            child = self._child(key)
            if not is_name(key):
                hint = " (YAML reads yes/no/on/off/true/false as booleans: quote the name)" \
                    if isinstance(key, bool) else ""
                raise child.error(f"expected a name as key, got {describe(key)}{hint}", at_key=True)
            if allowed is not None and key not in allowed:
                message = unknown("field" if self.path else "top-level field", key, list(allowed))
                message += _under_previous(out, child)
                raise child.key_mark.error(f"{self.path}: {message}" if self.path else message)
            out[key] = child
        for key in required:
            if key not in out:
                raise self.error(f"missing required field {key!r}")
        return out

    def _child(self, key: Any) -> Field:
        if isinstance(key, str) and _PLAIN_KEY.fullmatch(key):
            path = f"{self.path}.{key}" if self.path else key
        else:
            path = f"{self.path}[{describe(key)}]"
        return Field(self.value[key], None, path, None, self, key)

    def sequence(self, min_length: int = 0) -> list[Field]:
        """The items of a list."""
        return [self.item(i) for i in range(self.length(min_length))]

    def length(self, min_length: int = 0) -> int:
        """The length of a list of at least ``min_length`` items (the checks of :meth:`sequence`)."""
        if not isinstance(self.value, list):
            raise self.expected("a list")
        if len(self.value) < min_length:
            raise self.error(f"expected a list of at least {min_length} item{'s' * (min_length != 1)}, "
                             f"got {len(self.value)}")
        return len(self.value)

    def item(self, i: int) -> Field:
        """Item ``i`` of a list (no checks: see :meth:`sequence`)."""
        return Field(self.value[i], None, f"{self.path}[{i}]", None, self, i)

    def item_lines_columns(self) -> tuple[list[int], list[int]]:
        """Line and column of every item of a list, as two lists (vectorised for long lists)."""
        marked = self._marked()
        if isinstance(marked, MarkedList):
            return marked.item_lines_columns()
        marks = [f.mark for f in self.sequence()]
        return [m.line for m in marks], [m.column for m in marks]

    def item_key_marks(self, key: Any) -> Callable[[int], Mapping[Any, tuple[int, int]]]:
        """For a list of mappings: i -> where each key of the mapping ``value[i][key]`` is written, as
        (line, column), found when first read (see :class:`KeyMarks`)."""
        marked = self._marked()
        if isinstance(marked, MarkedList):
            return lambda i: marked.entry_key_marks(i, key)
        def eager(i: int) -> dict[Any, tuple[int, int]]:
            inner = self.item(i)._child(key)
            return {k: (inner._child_key_mark(k).line, inner._child_key_mark(k).column) for k in inner.value}
        return eager

    def __iter__(self) -> Iterator[Field]:
        return iter(self.sequence())

    # -- scalars -----------------------------------------------------------------------------------

    def number(self, minimum: float | None = None, maximum: float | None = None,
               exclusive_minimum: bool = False) -> float:
        """A finite number (int or float, not a boolean) within the optional bounds, as float."""
        v = self.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.expected("a number")
        try:
            x = float(v)
        except OverflowError:
            raise self.expected("a finite number") from None
        if not math.isfinite(x):
            raise self.expected("a finite number")
        if minimum is not None and (x <= minimum if exclusive_minimum else x < minimum):
            raise self.expected(f"a number {'>' if exclusive_minimum else '>='} {minimum:g}")
        if maximum is not None and x > maximum:
            raise self.expected(f"a number <= {maximum:g}")
        return x

    def integer(self, minimum: int | None = None, maximum: int | None = None) -> int:
        """A whole number (a float with an integral value is accepted) within the optional bounds."""
        v = self.value
        if isinstance(v, float) and math.isfinite(v) and v.is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.expected("a whole number")
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            lo = "" if minimum is None else f"{minimum}"
            hi = "" if maximum is None else f"{maximum}"
            raise self.expected(f"a whole number in {lo}..{hi}")
        return v

    def string(self) -> str:
        """A non-empty string."""
        if not isinstance(self.value, str) or not self.value.strip():
            raise self.expected("a non-empty string")
        return self.value

    def name(self) -> str:
        """A name: a non-empty string without surrounding spaces or control characters."""
        if not is_name(self.value):
            raise self.expected("a name")
        return self.value

    def choice(self, choices: Sequence[str], kind: str = "value") -> str:
        """One of the strings ``choices``; otherwise an error suggesting the closest."""
        if isinstance(self.value, str) and self.value in choices:
            return self.value
        if isinstance(self.value, str):
            raise self.error(unknown(kind, self.value, choices))
        raise self.expected(f"one of: {', '.join(choices)}")


# -- loading ---------------------------------------------------------------------------------------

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


@contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while a document's many acyclic objects are made.

    With hundreds of thousands of new objects alive, the collector's repeated passes over all of them
    took more time than reading a long file. When the block made that many, they are moved straight
    to the oldest generation (``gc.freeze()`` then ``gc.unfreeze()``, unless the program froze objects
    itself: then one full collection), instead of being scanned three times over later, at random.
    """
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
        if gc.get_count()[0] > _MANY_OBJECTS:
            if gc.get_freeze_count() == 0:
                gc.freeze()
                gc.unfreeze()
            else:
                gc.collect()


_MANY_OBJECTS = 50_000
"""New tracked objects after which :func:`gc_paused` moves them to the oldest generation (small files: never)."""


def _one_line(text: str | None) -> str:
    return " ".join((text or "").split())


def _position(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of ``text``."""
    line = text.count("\n", 0, index) + 1
    return line, index - (text.rfind("\n", 0, index) + 1) + 1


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


def parse_text(text: str, name: str, as_json: bool | None = None) -> Any:
    """Parse a YAML (or JSON: ``as_json``, by default when ``name`` ends in .json) document into marked plain values;
    ``name`` is how messages name the file.

    Raises:
        UserError: syntax errors (with position and YAML's/JSON's problem on one line), duplicate keys,
            unsupported tags, recursive aliases, an empty document, more than one document.
    """
    if name.lower().endswith(".json") if as_json is None else as_json:
        return _parse_json(text, name)
    return _parse_yaml(text, name)


def _parse_yaml(text: str, name: str, use_libyaml: bool = True) -> Any:
    """YAML with LibYAML's parser when there is one; its syntax errors are read again by PyYAML's."""
    # Tabs (PyYAML is stricter about them) and byte-order marks inside the text (LibYAML skips them) are
    # left to PyYAML, so that every document reads the same with or without LibYAML.
    c_loader = _c_loader() if use_libyaml and "\t" not in text and "\ufeff" not in text else None
    if c_loader is not None:
        try:
            return _build_yaml(c_loader, text, name)
        except (yaml.YAMLError, RecursionError, _PyYAMLDiffers):
            pass  # the pure-Python parser's messages and marks are the ones users (and the tests) know
    try:
        return _build_yaml(_Loader, text, name)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        hint = None if mark is None or isinstance(e, yaml.constructor.ConstructorError) else \
            indentation_hint(text, mark.line + 1)
        if hint is not None:
            line, column, message = hint
            raise UserError(f"YAML indentation error: {message}", name, line, column) from None
        what = _one_line(e.problem) or _one_line(e.context)
        if e.problem and e.context:
            what += f" ({_one_line(e.context)})"
        if "'\\t'" in (e.problem or "") or "tab character" in (e.problem or ""):
            what += "; expected spaces: YAML does not allow tabs for indentation"
        kind = "YAML error" if isinstance(e, yaml.constructor.ConstructorError) else "YAML syntax error"
        if mark is None:
            raise UserError(f"{kind}: {what}", name) from None
        raise UserError(f"{kind}: {what}", name, mark.line + 1, mark.column + 1) from None
    except yaml.reader.ReaderError as e:
        line, column = _position(text, e.position)
        raise UserError(f"YAML syntax error: {_one_line(e.reason)} {_describe_char(e.character)}",
                        name, line, column) from None
    except yaml.YAMLError as e:
        raise UserError(f"YAML syntax error: {_one_line(str(e))}", name) from None
    except RecursionError:
        raise UserError("the document is nested too deeply", name) from None


def _build_yaml(loader_class: type, text: str, name: str) -> Any:
    loader = loader_class(text)
    try:
        with gc_paused():
            node = loader.get_single_node()
            if node is None:
                raise UserError("the file is empty, expected a document", name)
            return _Builder(loader, name, None if loader_class is _Loader else text).build(node)
    finally:
        loader.dispose()


class _PyYAMLDiffers(Exception):
    """LibYAML composed something PyYAML reads differently (see _Builder): read it with PyYAML."""


def _check_json(text: str, name: str) -> None:
    """Raise json's own syntax error for ``text``, if it has one."""
    try:
        json.loads(text, parse_constant=_reject_json_constant)
    except json.JSONDecodeError as e:
        comma = _trailing_comma(text, e.pos)
        if comma is not None:
            item = "value" if text[e.pos] == "]" else '"key": value'
            raise UserError(f"JSON syntax error: trailing comma before {text[e.pos]!r}; expected another {item}, "
                            "or no comma (JSON allows no trailing comma)", name, *_position(text, comma)) from None
        raise UserError(f"JSON syntax error: {e.msg}", name, e.lineno, e.colno) from None
    except ValueError as e:
        raise UserError(f"JSON syntax error: {e}", name) from None
    except RecursionError:
        raise UserError("JSON syntax error: nesting too deep", name) from None


def _parse_json(text: str, name: str) -> Any:
    """JSON read by the json module's scanner, positions recorded as described in the module's docstring."""
    if _read_as_yaml(text):
        return _parse_json_as_yaml(text, name)
    positions = _Positions(name, text)
    reader = _JsonReader(text, positions)
    try:
        with gc_paused():
            return reader.document()
    except _Duplicate as dup:
        _check_json(text, name)   # a syntax error anywhere is reported first, as it always was
        line, column = positions.line_column(dup.offset)
        first_line, _ = positions.line_column(dup.first)
        raise UserError(f"duplicate key {describe(dup.key)} (first at line {first_line}); "
                        "each key may appear once in a mapping", name, line, column) from None
    except (_NotJson, _DuplicateKey, StopIteration, ValueError, IndexError):
        _check_json(text, name)
    except RecursionError:
        pass
    return _parse_json_as_yaml(text, name)  # nested too deeply for this reader: as it was always read


def _parse_json_as_yaml(text: str, name: str) -> Any:
    """The JSON checked by the json module, its values and positions read by the YAML composer."""
    _check_json(text, name)
    return _parse_yaml(text.replace("\t", " "), name)  # tabs are whitespace in JSON, not YAML indentation


_YAML_SPECIAL = (b"\x7f", "\u2028".encode(), "\u2029".encode(), "\ufffe".encode(), "\uffff".encode())
_C1_CONTROL = re.compile(rb"\xc2[\x80-\x9f]")
_LONE_CR = re.compile(rb"\r(?!\n)")


def _read_as_yaml(text: str) -> bool:
    """Whether ``text`` has a character that YAML rejects or counts as a line break where JSON does not.

    (DEL, C1 controls, U+FFFE, U+FFFF; NEL, U+2028, U+2029 and a CR not followed by LF.) Control
    characters below U+0020 other than whitespace are not valid JSON, so json reports them.
    """
    if text.isascii():
        return "\x7f" in text or ("\r" in text and _LONE_CR.search(text.encode("ascii")) is not None)
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError:  # a lone surrogate
        return True
    return (any(s in data for s in _YAML_SPECIAL) or _C1_CONTROL.search(data) is not None
            or (b"\r" in data and _LONE_CR.search(data) is not None))


def _reject_json_constant(word: str) -> None:
    raise ValueError(f"{word} is not valid JSON")


def _trailing_comma(text: str, index: int) -> int | None:
    """Index of the comma just before the ``]`` or ``}`` at ``index`` (whitespace between), else None."""
    if index >= len(text) or text[index] not in "]}":
        return None
    before = len(text[:index].rstrip())
    return before - 1 if before and text[before - 1] == "," else None


def _describe_char(c: Any) -> str:
    code = ord(c) if isinstance(c, str) and len(c) == 1 else c
    return f"(character U+{code:04X})" if isinstance(code, int) else ""


def load_document(path: str | Path) -> Field:
    """Read a YAML or JSON file (by its extension .json) and return its root as a Field.

    Raises:
        UserError: the file is missing, unreadable, not UTF-8 text, empty, or not valid YAML/JSON,
            or a mapping has a duplicate key.
    """
    return parse_document(read_text(path), shown(path), as_json=str(path).lower().endswith(".json"))


def parse_document(text: str, name: str, as_json: bool | None = None) -> Field:
    """:func:`load_document` for a document's text, named ``name`` in messages (its file, as :func:`shown`
    names it; ``as_json``: JSON rather than YAML, by default when ``name`` ends in .json)."""
    value = parse_text(text, name, as_json=as_json)
    mark = value.mark if isinstance(value, (MarkedDict, MarkedList)) else Mark(name, 1, 1)
    return Field(value, mark)


def _yaml_position(node: yaml.Node) -> int:
    m = node.start_mark
    return (m.line + 1) << 32 | (m.column + 1)


def _is_empty(node: yaml.Node) -> bool:
    """Whether ``node`` is an empty plain scalar (nothing written: a null)."""
    return (isinstance(node, yaml.ScalarNode) and node.value == "" and not node.style
            and node.start_mark.index == node.end_mark.index)


class _Builder:
    """Turns a composed YAML node tree into MarkedDict/MarkedList/scalars.

    For a tree that LibYAML composed (``text`` given), it keeps to what PyYAML would have given: an empty
    value after ``key:`` is marked right after the colon (LibYAML marks one in a flow mapping at the next
    token), and it raises _PyYAMLDiffers where the two parsers differ in more than that (block scalars,
    whose headers LibYAML reads more leniently; explicit ``?`` keys without a value; empty keys).
    """

    def __init__(self, loader: yaml.SafeLoader, name: str, text: str | None = None):
        self.loader = loader
        self.text = text
        self.positions = _Positions(name)
        self.constructors = loader.yaml_constructors
        self.done: dict[int, Any] = {}      # id(node) -> container: aliases share one value, as in PyYAML
        self.building: set[int] = set()     # containers on the current path: an alias to one is recursive

    def mark(self, node: yaml.Node) -> Mark:
        m = node.start_mark
        return Mark(self.positions.name, m.line + 1, m.column + 1)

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

    def sequence(self, node: yaml.SequenceNode) -> MarkedList:
        out = MarkedList()
        entries = [_yaml_position(node)]
        for item in node.value:
            out.append(self.build(item))
            entries.append(_yaml_position(item))
        self.positions.place(out, entries)
        return out

    def mapping(self, node: yaml.MappingNode) -> MarkedDict:
        out = MarkedDict()
        entries = [_yaml_position(node)]
        merged: list[tuple[MarkedDict, Any]] = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merged.extend(self.merge_sources(value_node))
                continue
            if self.text is not None and _is_empty(key_node):
                raise _PyYAMLDiffers
            key = self.build(key_node)
            if isinstance(key, (dict, list)):
                raise self.mark(key_node).error(f"expected a name as key, got {describe(key)}")
            try:
                hash(key)
            except TypeError:
                raise self.mark(key_node).error(f"expected a name as key, got {describe(key)}") from None
            if key in out:
                first = entries[1 + 2 * list(out).index(key)] >> 32
                raise self.mark(key_node).error(
                    f"duplicate key {describe(key)} (first at line {first}); "
                    "each key may appear once in a mapping")
            out[key] = self.build(value_node)
            entries.append(_yaml_position(key_node))
            entries.append(self.empty_value_position(node, key_node, value_node) if self.text is not None
                           and _is_empty(value_node) else _yaml_position(value_node))
        for source, key in merged:  # YAML merge keys (<<): explicit keys win, earlier sources win
            if key not in out:
                out[key] = source[key]
                if out._extra is None:
                    out._extra = {}
                out._extra[key] = source._entry(key)
        self.positions.place(out, entries)
        return out

    def empty_value_position(self, node: yaml.MappingNode, key_node: yaml.Node, value_node: yaml.Node) -> int:
        """Where PyYAML marks the empty value of ``key_node`` in a mapping that LibYAML composed."""
        text, end = self.text or "", key_node.end_mark
        i = end.index
        while text.startswith(" ", i):
            i += 1
        if text.startswith(":", i):                    # right after the colon
            return (end.line + 1) << 32 | (end.column + i - end.index + 2)
        if node.flow_style and text.startswith((",", "}"), i):  # {a, b}: at the next token, as both do
            return _yaml_position(value_node)
        raise _PyYAMLDiffers

    def merge_sources(self, node: yaml.Node) -> list[tuple[MarkedDict, Any]]:
        nodes = node.value if isinstance(node, yaml.SequenceNode) else [node]
        pairs: list[tuple[MarkedDict, Any]] = []
        for n in nodes:
            source = self.build(n)
            if not isinstance(source, MarkedDict):
                raise self.mark(n).error(f"a merge key (<<) expects a mapping, got {describe(source)}")
            pairs.extend((source, k) for k in source)
        return pairs


# -- JSON --------------------------------------------------------------------------------------------

_WS = re.compile(r"[ \t\n\r]*")
_COLON = re.compile(r"[ \t\n\r]*:[ \t\n\r]*")
_NEXT_MEMBER = re.compile(r'[ \t\n\r]*(?:,[ \t\n\r]*(?=")|(\}))')
_NEXT_ITEM = re.compile(r"[ \t\n\r]*(?:,[ \t\n\r]*|(\]))")
_LEAF, _ONE, _SPINE, _ALL = range(4)
"""How a container's entries are read: by json's C scanner (no inner positions); this container's entries
only; mappings all the way down with list items by the scanner; everything."""
_MEMBER_MODE = {_ONE: _LEAF, _SPINE: _SPINE, _ALL: _ALL}
_ITEM_MODE = {_ONE: _LEAF, _SPINE: _LEAF, _ALL: _ALL}


class _NotJson(Exception):
    """This reader stopped: the json module says why (or, if it accepts the text, the YAML path reads it)."""


class _DuplicateKey(Exception):
    """A mapping read by json's scanner has a key twice (where: read the item again with positions)."""


class _Duplicate(Exception):
    """A key written twice: the second at ``offset``, the first at ``first``."""

    def __init__(self, key: str, offset: int, first: int):
        super().__init__(key)
        self.key, self.offset, self.first = key, offset, first


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise _DuplicateKey
    return out


_JSON = json.JSONDecoder(object_pairs_hook=_unique_pairs, parse_constant=_reject_json_constant)
_JSON_DICTS = json.JSONDecoder(parse_constant=_reject_json_constant)
_scanstring = json.decoder.scanstring  # type: ignore[attr-defined]  # json's C string scanner (not in the stubs)


def _skip(pattern: re.Pattern, s: str, i: int) -> int:
    """The index after what ``pattern`` (which may match nothing) matches at ``i``."""
    m = pattern.match(s, i)
    return i if m is None else m.end()


class _JsonReader:
    """Reads JSON as ``json.loads`` does (same grammar, values and scanner), recording where values start.

    The containers it reads itself become MarkedDict/MarkedList; a container read by json's scanner stays a
    plain dict/list until :meth:`reread` reads it again for its entries' positions. Stops with _NotJson
    (or the scanner's own exception) where the text is not JSON, with _Duplicate at a key written twice
    (the first in the file's order, as the YAML composer found it).

    The items of a long list are read by json's scanner building its dicts itself, which keeps the last
    of a duplicate key silently; :meth:`no_duplicates` then checks the whole list at once by counting.
    """

    def __init__(self, text: str, positions: _Positions):
        self.text = text
        self.positions = positions
        positions.reader = self
        # json's C scanners (scan_once is not in the type stubs): building dicts itself, or through
        # _unique_pairs (a Python call per mapping, half again the time of the scan, to find duplicates)
        self.scan = _JSON_DICTS.scan_once  # type: ignore[attr-defined]
        self.scan_unique = _JSON.scan_once  # type: ignore[attr-defined]

    def document(self) -> Any:
        s = self.text
        value, end = self.value(_skip(_WS, s, 0), _SPINE)
        if _skip(_WS, s, end) != len(s):
            raise _NotJson
        return value

    def reread(self, offset: int) -> MarkedDict | MarkedList:
        """The container at ``offset`` with its entries' positions (entries by the scanner)."""
        return self.value(offset, _ONE)[0]

    def value(self, i: int, mode: int) -> tuple[Any, int]:
        c = self.text[i:i + 1]
        if mode != _LEAF:
            if c == "{":
                return self.mapping(i, _MEMBER_MODE[mode])
            if c == "[":
                return self.sequence(i, _ITEM_MODE[mode])
        return self.scan(self.text, i)  # a scalar, or a container already checked (see sequence)

    def mapping(self, i: int, mode: int) -> tuple[MarkedDict, int]:
        s = self.text
        out = MarkedDict()
        entries = [i]
        j = _skip(_WS, s, i + 1)
        if s.startswith("}", j):
            self.positions.place(out, entries)
            return out, j + 1
        while True:
            if not s.startswith('"', j):
                raise _NotJson
            key, k = _scanstring(s, j + 1)
            colon = _COLON.match(s, k)
            if colon is None:
                raise _NotJson
            if key in out:
                raise _Duplicate(key, j, entries[1 + 2 * list(out).index(key)])
            v = colon.end()
            out[key], k = self.value(v, mode)
            entries.append(j)
            entries.append(v)
            after = _NEXT_MEMBER.match(s, k)
            if after is None:
                raise _NotJson
            if after.group(1):
                self.positions.place(out, entries)
                return out, after.end()
            j = after.end()

    def sequence(self, i: int, mode: int) -> tuple[MarkedList, int]:
        s = self.text
        out = MarkedList()
        entries = [i]
        j = _skip(_WS, s, i + 1)
        if s.startswith("]", j):
            self.positions.place(out, entries)
            return out, j + 1
        append, mark, after_item, scan = out.append, entries.append, _NEXT_ITEM.match, self.scan
        while True:
            mark(j)
            if mode == _LEAF:  # the long lists of a file (keys, samples): one scanner call per item
                value, k = scan(s, j)
            else:
                value, k = self.value(j, mode)
            append(value)
            after = after_item(s, k)
            if after is None:
                raise _NotJson
            if after.group(1):
                if mode == _LEAF:
                    self.no_duplicates(out, entries[1:], i, after.end())
                self.positions.place(out, entries)
                return out, after.end()
            j = after.end()

    def no_duplicates(self, items: list, offsets: list[int], start: int, stop: int) -> None:
        """Raise _Duplicate if an item of the list ``text[start:stop]`` (read by the scanner) wrote a key twice.

        The colons of the list's text are its keys' plus those inside strings, while the items' mappings
        hold their keys less the duplicates: the two counts agree only when there is neither, the usual
        case. Otherwise the items are read again, in order, finding duplicates as they come.
        """
        if self.text.count(":", start, stop) == _count_keys(items):
            return
        for j in offsets:
            try:
                self.scan_unique(self.text, j)
            except _DuplicateKey:
                self.value(j, _ALL)  # raises _Duplicate at the first key written twice
                raise


def _count_keys(values: list) -> int:
    """How many keys the mappings in ``values`` and everything inside them hold (plain JSON values), level
    by level with C-level passes."""
    n = 0
    while values:
        kinds = set(map(type, values))
        if dict not in kinds and list not in kinds:
            break
        dicts = values if kinds == {dict} else [v for v in values if type(v) is dict]
        lists = [v for v in values if type(v) is list] if list in kinds else []
        n += sum(map(len, dicts))
        values = list(chain(chain.from_iterable(map(dict.values, dicts)), chain.from_iterable(lists)))
    return n


