"""Where the values of a document are written: :class:`Mark`, and the containers of a marked reading.

The marking reading of a document (:func:`~.source.parse_text`) gives :class:`MarkedDict` and
:class:`MarkedList` containers, which know where they, their keys and their entries start. Their positions
are kept as one integer per value (``line << 32 | column``, both 1-based) in a table per document, and
become a :class:`Mark` when asked for.

Lines are the format's own: YAML's (``\\n``, ``\\r\\n``, ``\\r``, NEL, U+2028, U+2029, as its reader
counts them) in a YAML file; ``\\n``, ``\\r\\n`` and a lone ``\\r`` in a JSON file (:func:`line_starts`).
Columns count characters (code points), from 1.
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass
from typing import Any

import numpy as np

from servotween.controller.errors import UserError


@dataclass(frozen=True)
class Mark:
    """A position in a file: 1-based line and column."""

    file: str
    line: int
    column: int

    def error(self, message: str) -> UserError:
        """A UserError at this position."""
        return UserError(message, self.file, self.line, self.column)


def pack(line: int, column: int) -> int:
    """A position as the tables store it."""
    return line << 32 | column


class Positions:
    """Where the values of one document start: ``line << 32 | column`` per value, in the order the reader
    placed its containers (see :meth:`place`)."""

    __slots__ = ("name", "data")

    def __init__(self, name: str):
        self.name = name
        self.data = array("q")

    def place(self, container: MarkedDict | MarkedList, entries: list[int]) -> None:
        """Store a container's own position then its entries' (see MarkedDict, MarkedList)."""
        container._pos = self
        container._base = len(self.data)
        self.data.extend(entries)

    def mark(self, i: int) -> Mark:
        value = self.data[i]
        return Mark(self.name, value >> 32, value & 0xFFFFFFFF)


class MarkedDict(dict):
    """A mapping of a marked reading, which knows where it, each of its keys and each value start.

    Attributes (computed on demand):
        mark: where the mapping starts.
        key_marks: key -> position of the key.
        value_marks: key -> position of the value.
    """

    # Positions live in the document's table: the mapping's own at _base, then key and value of the i-th
    # key written in the file at _base + 1 + 2i and _base + 2 + 2i. Keys taken from a YAML merge (<<)
    # follow the written ones in the mapping and keep their source's positions (_extra).
    __slots__ = ("_pos", "_base", "_slots", "_extra")
    _pos: Positions
    _base: int

    def __init__(self) -> None:
        super().__init__()
        self._slots: dict[Any, int] | None = None
        self._extra: dict[Any, int] | None = None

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
        """Table index of where ``key`` is written (its value's follows)."""
        if self._extra is not None and key in self._extra:
            return self._extra[key]
        if self._slots is None:
            self._slots = {k: i for i, k in enumerate(self)}
        return self._base + 1 + 2 * self._slots[key]


class MarkedList(list):
    """A sequence of a marked reading, which knows where it and each of its items start.

    Attributes (computed on demand):
        mark: where the sequence starts.
        item_marks: position of each item, same length as the list.
    """

    # Positions: the list's own at _base, item i at _base + 1 + i.
    __slots__ = ("_pos", "_base")
    _pos: Positions
    _base: int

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


def has_entry(container: Any, key: Any) -> bool:
    """Whether ``container`` (a mapping or a list) has the entry ``key`` (a key, or an index)."""
    if isinstance(container, dict):
        try:
            return key in container
        except TypeError:
            return False
    if isinstance(container, list):
        return type(key) is int and 0 <= key < len(container)
    return False


def line_starts(text: str) -> np.ndarray:
    """Offset of the first character of every line of a JSON text, lines ending at ``\\n``, ``\\r\\n`` or a
    lone ``\\r`` (int64, starting with 0)."""
    if text.isascii():
        codes: np.ndarray = np.frombuffer(text.encode("ascii"), dtype=np.uint8)
    else:
        codes = np.frombuffer(text.encode("utf-32-le", "surrogatepass"), dtype=np.uint32)
    newline = codes == 10
    lone_cr = codes == 13
    lone_cr[:-1] &= ~newline[1:]
    breaks = np.flatnonzero(newline | lone_cr) + 1
    return np.concatenate([np.zeros(1, dtype=np.int64), breaks.astype(np.int64)])


def packed_positions(starts: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """``line << 32 | column`` (1-based) of each character offset, given the text's :func:`line_starts`."""
    lines = np.searchsorted(starts, offsets, side="right")
    return (lines.astype(np.int64) << 32) | (offsets - starts[lines - 1] + 1)


def line_column(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of a JSON text (lines as :func:`line_starts` counts)."""
    value = int(packed_positions(line_starts(text), np.array([index], dtype=np.int64))[0])
    return value >> 32, value & 0xFFFFFFFF
