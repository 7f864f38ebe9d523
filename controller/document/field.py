"""Typed access to a loaded document for validators: :class:`Field`, and positions found when first read.

A :class:`Field` is a cursor over the plain values of a document (value, path such as ``keyframes[3].t``,
and where it is written), whose typed accessors raise :class:`UserError` rendered
``FILE:LINE:COLUMN: keyframes[3].t: expected a number, got 'abc'``.

Where a value is written is found only when something asks: its :class:`Document` reads the text again with
the marking reader (:func:`~.source.parse_text`) the first time, and keeps that reading. What is kept past
loading (the keys of an animation, its methods) keeps a :class:`Where` — the document and the keys that lead
to the value, not the document's values — and finds its line when first read (:class:`Located`).

Paths in messages are 0-based list indices and mapping keys, e.g. ``keyframes[0].pose.base``.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Iterable, Iterator, Sequence, TypeVar

from servotween.controller.errors import UserError

from .marks import Mark, MarkedDict, MarkedList, has_entry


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


class Document:
    """One document's marked reading, made by ``read`` (the marking reader on its text) when a position is
    first asked for, and kept."""

    __slots__ = ("name", "_read", "_root")

    def __init__(self, name: str, read: Callable[[], Any] | None = None, root: Field | None = None):
        """``read``: returns the marked values (:func:`~.source.parse_text`); or ``root``: a Field already
        over them (or over values without positions, with its mark)."""
        self.name = name
        self._read = read
        self._root = root

    def root(self) -> Field:
        """The document's root Field over its marked reading."""
        if self._root is None:
            assert self._read is not None
            value = self._read()
            mark = value.mark if isinstance(value, (MarkedDict, MarkedList)) else Mark(self.name, 1, 1)
            self._root = Field(value, mark)
        return self._root


class Where:
    """Where a value of a document (or its key: ``at_key``) is written, found when first asked for.

    Holds the document and the keys (and list indices) that lead from its root to the value.
    """

    __slots__ = ("_document", "_keys", "_at_key", "_mark")

    def __init__(self, document: Document, keys: tuple = (), at_key: bool = False):
        self._document, self._keys, self._at_key = document, keys, at_key
        self._mark: Mark | None = None

    @property
    def mark(self) -> Mark:
        if self._mark is None:
            f, found = self._resolve()
            self._mark = (f.key_mark if self._at_key else f.mark) if found else f.mark
        return self._mark

    def child(self, key: Any) -> Where:
        """Where the entry ``key`` of this value is written."""
        return Where(self._document, self._keys + (key,))

    def field(self) -> Field | None:
        """This value's Field in the document's marked reading (None if the keys do not lead there)."""
        f, found = self._resolve()
        return f if found else None

    def _resolve(self) -> tuple[Field, bool]:
        """The Field the keys lead to in the marked reading, or the last one they reach (and False)."""
        f = self._document.root()
        for key in self._keys:
            if not has_entry(f.value, key):
                return f, False
            f = f.entry(key)
        return f, True


class KeyPositions(Mapping):
    """key -> (line, column) where each key of one mapping of a document is written, found when first read.

    It holds where the mapping is (:class:`Where`), not the document's values: the many keys of a long file
    can each keep one cheaply.
    """

    __slots__ = ("_where", "_marks")

    def __init__(self, where: Where):
        self._where = where
        self._marks: dict[Any, tuple[int, int]] | None = None

    def _all(self) -> dict[Any, tuple[int, int]]:
        if self._marks is None:
            f = self._where.field()
            marks = {}
            if f is not None and isinstance(f.value, dict):
                for k in f.value:
                    m = f._child_key_mark(k)
                    marks[k] = (m.line, m.column)
            self._marks = marks
        return self._marks

    def __getitem__(self, key: Any) -> tuple[int, int]:
        return self._all()[key]

    def __iter__(self) -> Iterator:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())

    def __repr__(self) -> str:
        return repr(self._all())


class Lines(Mapping):
    """key -> the line where a value is written (from a :class:`Where` each), found when first read."""

    __slots__ = ("_wheres",)

    def __init__(self, wheres: Mapping[Any, Where]):
        self._wheres = dict(wheres)

    def __getitem__(self, key: Any) -> int:
        return self._wheres[key].mark.line

    def __iter__(self) -> Iterator:
        return iter(self._wheres)

    def __len__(self) -> int:
        return len(self._wheres)

    def __repr__(self) -> str:
        return repr(dict(self))


def nowhere() -> None:
    """The default of a position field of a :class:`Located` dataclass (``field(default_factory=nowhere)``:
    a plain default would be a class attribute, which hides the lookup of a position not yet found)."""
    return None


class Located:
    """Mixin of the frozen dataclasses made from a document that keep where they are written.

    Their position fields (:attr:`_placed`: ``line`` and ``column`` unless a class names more) may be left to
    be found when first read: :func:`placed` removes them and keeps a :class:`Where`; the first read of one
    of them fills them all in with :meth:`_positions`. Equality and hashing never look at them
    (``compare=False``).
    """

    _placed: ClassVar[tuple[str, ...]] = ("line", "column")

    def _positions(self, where: Any) -> dict[str, Any]:
        """The position fields' values, from where the object is written (a :class:`Where`, unless the class
        keeps something else)."""
        mark = where.mark
        return {"line": mark.line, "column": mark.column}

    if not TYPE_CHECKING:
        def __getattr__(self, name):
            where = self.__dict__.get("_where") if name in type(self)._placed else None
            if where is None:
                raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
            self.__dict__.update(self._positions(where))
            return self.__dict__[name]


L = TypeVar("L", bound=Located)


def placed(obj: L, where: Any) -> L:
    """``obj`` (a :class:`Located` just made) with its position fields found from ``where`` when first read."""
    state = obj.__dict__
    for name in type(obj)._placed:
        state.pop(name, None)
    state["_where"] = where
    return obj


class Field:
    """A value read from a file, with where it is and how the user names it.

    Attributes:
        value: the plain value: a dict, list or scalar (MarkedDict and MarkedList in a marked reading).
        mark: position of the value (found when first asked for).
        path: dotted path from the document root, e.g. ``keyframes[3].pose.base`` ('' at the root).
        key_mark: position of the key this value belongs to (``mark`` for list items and the root).
    """

    __slots__ = ("value", "path", "_mark", "_key_mark", "_parent", "_key", "_document")

    def __init__(self, value: Any, mark: Mark | None = None, path: str = "", key_mark: Mark | None = None,
                 parent: Field | None = None, key: Any = None, document: Document | None = None):
        """``mark`` and ``key_mark`` may be left out for the entry ``key`` of the container ``parent``, and for
        a document's root (``document``: where its positions are found)."""
        self.value = value
        self.path = path
        self._mark = mark
        self._key_mark = key_mark
        self._parent = parent
        self._key = key
        self._document = document

    @property
    def mark(self) -> Mark:
        if self._mark is None:
            if self._parent is not None:
                self._mark = self._parent._child_mark(self._key)
            else:
                assert self._document is not None, "a root Field is made with its mark or its document"
                self._mark = self._document.root().mark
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

    def where(self, at_key: bool = False) -> Where:
        """Where this value (or its key) is written, to be found when first asked for (see :class:`Where`)."""
        keys, f = [], self
        while f._parent is not None:
            keys.append(f._key)
            f = f._parent
        if f._document is None:   # a root made with its mark, over a marked reading or plain values
            f._document = Document(f.mark.file, root=f)
        return Where(f._document, tuple(reversed(keys)), at_key)

    def key_positions(self) -> Mapping[Any, tuple[int, int]]:
        """For a mapping: key -> (line, column) where each of its keys is written, found when first read."""
        return KeyPositions(self.where())

    def _marked(self) -> MarkedDict | MarkedList | None:
        """This value as a container of the document's marked reading, which knows its entries' positions."""
        v = self.value
        if isinstance(v, (MarkedDict, MarkedList)):
            return v
        if not isinstance(v, (dict, list)):
            return None
        if self._parent is None:
            marked = self._document.root().value if self._document is not None else None
        else:
            outer = self._parent._marked()
            marked = outer[self._key] if outer is not None and has_entry(outer, self._key) else None
        return marked if isinstance(marked, (MarkedDict, MarkedList)) else None

    def _child_mark(self, key: Any) -> Mark:
        marked = self._marked()
        return marked.child_mark(key) if marked is not None and has_entry(marked, key) else self.mark

    def _child_key_mark(self, key: Any) -> Mark:
        marked = self._marked()
        return marked.key_mark(key) if isinstance(marked, MarkedDict) and has_entry(marked, key) else self.mark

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

    def entry(self, key: Any) -> Field:
        """The entry ``key`` of a mapping, or item ``key`` of a list (no checks)."""
        return self._child(key) if isinstance(self.value, dict) else self.item(key)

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
