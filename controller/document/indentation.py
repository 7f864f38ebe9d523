"""What to indent: the common YAML indentation mistakes in words, for a syntax error the parser reports.

PyYAML names the parser's state for a mis-indented line ("expected <block end>, but found '<block mapping
start>'", "mapping values are not allowed here"), not the mistake. :func:`indentation_hint` reads the lines
before the one the parser stopped at as YAML's block structure does (a stack of open mappings and lists, each
at the column of its keys or of its ``-``) and, when that line does not fit the structure, says what to
indent where: a key indented less or more than its siblings, a list item that is not lined up with the
``-`` of its list (or stands where a key of a mapping is expected), a key at the column of a list's ``-``,
a first line indented when top-level keys start at column 1, a tab in the indentation.

Only block structure is modelled: flow collections (``{...}``, ``[...]``) and block scalars (``|``, ``>``)
are skipped whole, and a line the model cannot read gives no hint (the parser's own message stays).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_KEY = re.compile(r"""("(?:[^"\\]|\\.)*"|'(?:[^']|'')*'|[^\s'"{\[\]},#&*!|>%@`][^#]*?)[ \t]*:(?=\s|$)""")
_BLOCK_SCALAR = re.compile(r"[|>][-+0-9]*\s*(#.*)?$")


@dataclass(frozen=True)
class _Node:
    """A key or a list item's ``-`` as written on a line."""

    kind: str         # "key" or "item"
    column: int       # 1-based
    name: str         # the key as written, or "-"
    line: int
    opens: bool       # nothing follows on its line: its value is on the lines below

    @property
    def shown(self) -> str:
        return f"`{self.name}:`" if self.kind == "key" else "`-`"


@dataclass(frozen=True)
class _Line:
    number: int
    indent: str       # the leading whitespace
    nodes: tuple[_Node, ...]
    text: str         # the line without its indentation
    depth: int        # flow brackets opened and not closed on the line
    block_scalar: bool


def _read(number: int, raw: str) -> _Line | None:
    """A line of the document, or None for a blank line, a comment or a document marker."""
    body = raw.rstrip("\r\n")
    stripped = body.lstrip(" \t")
    if not stripped or stripped.startswith("#") or stripped.startswith(("---", "...")):
        return None
    indent = body[:len(body) - len(stripped)]
    column, rest, nodes = len(indent) + 1, stripped, []
    while rest == "-" or rest.startswith(("- ", "-\t")):
        after = rest[1:].lstrip(" \t")
        nodes.append(_Node("item", column, "-", number, not after or after.startswith("#")))
        column += len(rest) - len(after)
        rest = after
    block = False
    match = _KEY.match(rest)
    if match:
        value = rest[match.end():].strip()
        block = _BLOCK_SCALAR.match(value) is not None
        nodes.append(_Node("key", column, match.group(1), number, not value or value.startswith("#") or block))
    return _Line(number, indent, tuple(nodes), stripped, max(_depth(rest[match.end():] if match else rest), 0),
                 block)


def _depth(text: str) -> int:
    """Flow brackets a line opens less those it closes (quotes and comments skipped)."""
    depth, quote = 0, ""
    for i, c in enumerate(text):
        if quote:
            quote = "" if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c == "#" and (i == 0 or text[i - 1] in " \t"):
            break
        elif c in "{[":
            depth += 1
        elif c in "}]":
            depth -= 1
    return depth


def _structure(lines: list[str], upto: int) -> tuple[list[_Node], _Line | None, int | None, bool]:
    """The open nodes after the lines before line ``upto`` (1-based), the last line read, the column of the
    document's first node, and whether line ``upto`` is inside a flow collection or a block scalar."""
    stack: list[_Node] = []
    last: _Line | None = None
    root: int | None = None
    depth, scalar_column = 0, 0
    for number in range(1, upto):
        line = _read(number, lines[number - 1])
        if line is None:
            continue
        if depth:                                         # inside a flow collection spanning lines
            depth = max(depth + _depth(line.text), 0)
            continue
        if scalar_column and len(line.indent) + 1 > scalar_column:   # a block scalar's text
            continue
        scalar_column = 0
        if (last is not None and last.nodes and not last.nodes[-1].opens and last.depth == 0
                and len(line.indent) + 1 > last.nodes[-1].column):
            continue                                      # a plain scalar's next line
        for node in line.nodes:
            root = node.column if root is None else root
            _place(stack, node)
        last = line
        depth = line.depth
        if line.block_scalar and line.nodes:
            scalar_column = line.nodes[-1].column
    here = _read(upto, lines[upto - 1])
    inside = bool(depth) or bool(scalar_column and here is not None and len(here.indent) + 1 > scalar_column)
    return stack, last, root, inside


def _closes(node: _Node, opened: _Node) -> bool:
    """Whether ``node`` closes the open node ``opened``: it is further left, or a key at an item's column."""
    return opened.column > node.column or (opened.column == node.column and opened.kind == "item"
                                           and node.kind == "key")


def _place(stack: list[_Node], node: _Node) -> None:
    """Open ``node`` on the stack: close the deeper nodes, and its sibling at its column."""
    while stack and _closes(node, stack[-1]):
        stack.pop()
    if stack and stack[-1].column == node.column and stack[-1].kind == node.kind:
        stack.pop()
    stack.append(node)


def indentation_hint(text: str, line: int) -> tuple[int, int, str] | None:
    """What to indent, for a YAML syntax error at ``line`` (1-based): (line, column, message) of the
    mis-indented line, or None when that line's indentation fits the lines before it."""
    lines = text.splitlines()
    if not 1 <= line <= len(lines):
        return None
    here = _read(line, lines[line - 1])
    if here is None:
        return None
    stack, last, root, inside = _structure(lines, line)
    if inside:
        return None
    if "\t" in here.indent:
        return line, 1, _tab(here, last)
    if not here.nodes:
        return None
    return _misplaced(here, stack, last, root)


def _tab(here: _Line, last: _Line | None) -> str:
    name = here.nodes[0].shown if here.nodes else "it"
    message = f"line {here.number} is indented with a tab, and YAML indents with spaces only: indent {name} with spaces"
    if last is None or not last.nodes:
        return message
    parent = last.nodes[-1]
    if parent.opens:
        return f"{message}, deeper than {parent.shown} on line {parent.line} (column {parent.column})"
    return f"{message} to line up with {parent.shown} on line {parent.line} (column {parent.column})"


def _misplaced(here: _Line, stack: list[_Node], last: _Line | None, root: int | None
               ) -> tuple[int, int, str] | None:
    """The message for the first node of line ``here`` when it does not fit the open nodes ``stack``, else
    None."""
    node = here.nodes[0]
    if node.kind == "key":
        at_item = _key_at_item_column(node, stack)
        if at_item is not None:
            return at_item
    opened = list(stack)
    while opened and _closes(node, opened[-1]):
        opened.pop()
    closed = len(opened) < len(stack)
    top = opened[-1] if opened else None
    if top is None:
        return _off_the_top(node, stack, root)
    if top.column == node.column:
        if top.kind == node.kind:
            return None                                   # a sibling
        if node.kind == "item" and top.opens:
            return None                                   # a list as the value of the key above, at its column
    elif not closed and top.opens and last is not None and top is last.nodes[-1]:
        return None                                       # the first line of the value of the node above
    return _off_column(here, node, stack, top)


def _key_at_item_column(node: _Node, stack: list[_Node]) -> tuple[int, int, str] | None:
    """A key at the column of an open list's ``-`` that no key of the same column owns: its message."""
    for i in range(len(stack) - 1, -1, -1):
        item = stack[i]
        if item.kind == "item" and item.column == node.column:
            owner = stack[i - 1] if i else None
            if owner is None or owner.kind != "key" or owner.column != node.column:
                return _key_at_item(node, item, stack)
            return None
    return None


def _off_the_top(node: _Node, stack: list[_Node], root: int | None) -> tuple[int, int, str] | None:
    """A node that closes every open one: the document's first key was indented, if it is not at ``root``."""
    if root is None or node.column == root or not stack:
        return None
    first = stack[0]
    return (first.line, first.column, f"{first.shown} is indented {first.column - 1} spaces, but the keys at "
            f"the top of the document start in column {node.column}, like {node.shown} on line {node.line}: "
            f"unindent {first.shown} (and the lines that belong with it) to column {node.column}")


def _off_column(here: _Line, node: _Node, stack: list[_Node], top: _Node) -> tuple[int, int, str] | None:
    """A node between the columns of the open nodes of its kind: line it up with the nearest one."""
    same = [n for n in stack if n.kind == node.kind and n.column != node.column]
    if not same:
        if node.kind == "item" and top.kind == "key":
            return (node.line, node.column, f"the list item `{_short(here.text)}` stands among the keys of a "
                    f"mapping ({top.shown} on line {top.line}): write it as a key, or every entry there as a `- ` "
                    "item")
        return None
    target = min(same, key=lambda n: (abs(n.column - node.column), -n.column))
    more = "more" if node.column > target.column else "less"
    if node.kind == "item":
        return (node.line, node.column, f"the list item `{_short(here.text)}` is indented {more} than the `-` on "
                f"line {target.line}: indent its `-` to line up with that one (column {target.column})")
    why = ", which already has a value on its line" if more == "more" and not target.opens else ""
    return (node.line, node.column, f"{node.shown} is indented {more} than {target.shown} on line {target.line}"
            f"{why}: indent {node.shown} to line up with {target.shown} (column {target.column})")


def _short(text: str) -> str:
    """A line's text for a message: up to its comment, at most 30 characters."""
    text = text.split(" #")[0].rstrip()
    return text if len(text) <= 30 else text[:27] + "..."


def _key_at_item(node: _Node, item: _Node, stack: list[_Node]) -> tuple[int, int, str]:
    """A key written at the column of a list's ``-``: it belongs to that item, or starts a new one."""
    inside = [n for n in stack if n.kind == "key" and n.column > item.column and n.line >= item.line]
    where = f"line up with {inside[0].shown} (column {inside[0].column})" if inside else \
        f"indent it past the `-` (column {item.column + 2})"
    return (node.line, node.column, f"{node.shown} is at the column of the `-` on line {item.line}: to add it to "
            f"that list item, {where}; to start a new item, write `- {node.name}: ...`")
