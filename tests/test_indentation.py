"""A mis-indented YAML file says what to indent where, at the mis-indented line.

PyYAML's messages for these ("expected <block end>, but found '<block mapping start>'", "mapping values are
not allowed here") name the parser's state; each mistake below is one a user makes in an animation file.
"""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from servotween.controller.document.animation import load_animation
from servotween.controller.document.indentation import indentation_hint
from servotween.controller.errors import UserError

MISTAKES = [
    ("a key indented less than its siblings",
     "keyframes:\n  - t: 0\n    pose: {base: 0}\n  - t: 1\n   pose: {base: 10}\n",
     (5, 4), "`pose:` is indented less than `t:` on line 4: indent `pose:` to line up with `t:` (column 5)"),
    ("a key indented more than a sibling that has a value",
     "keyframes:\n  - t: 0\n    pose: {base: 0}\n  - t: 1\n      pose: {base: 10}\n",
     (5, 7), "`pose:` is indented more than `t:` on line 4, which already has a value on its line: indent "
             "`pose:` to line up with `t:` (column 5)"),
    ("a joint indented between two levels (nearest, then the line above)",
     "keyframes:\n  - t: 0\n    pose:\n      base: 0\n     elbow: 3\n",
     (5, 6), "`elbow:` is indented less than `base:` on line 4: indent `elbow:` to line up with `base:` (column 7)"),
    ("a list item indented under a mapping",
     "keyframes:\n  - t: 0\n    pose: {base: 0}\n    - t: 1\n      pose: {base: 10}\n",
     (4, 5), "the list item `- t: 1` is indented more than the `-` on line 2: indent its `-` to line up with that "
             "one (column 3)"),
    ("a list item a space off its list",
     "keyframes:\n- t: 0\n  pose: {base: 0}\n - t: 1\n   pose: {base: 10}\n",
     (4, 2), "the list item `- t: 1` is indented more than the `-` on line 2: indent its `-` to line up with that "
             "one (column 1)"),
    ("a list item among a mapping's keys",
     "joints:\n  base: {}\n  - shoulder\nkeyframes:\n  - {t: 0, pose: {base: 0}}\n",
     (3, 3), "the list item `- shoulder` stands among the keys of a mapping (`base:` on line 2): write it as a "
             "key, or every entry there as a `- ` item"),
    ("a key at the column of the list's dash",
     "keyframes:\n  - t: 0\n  pose: {base: 0}\n",
     (3, 3), "`pose:` is at the column of the `-` on line 2: to add it to that list item, line up with `t:` "
             "(column 5); to start a new item, write `- pose: ...`"),
    ("a top-level key indented",
     "name: wave\n interpolation: pchip\nkeyframes:\n  - {t: 0, pose: {base: 0}}\n",
     (2, 2), "`interpolation:` is indented more than `name:` on line 1, which already has a value on its line: "
             "indent `interpolation:` to line up with `name:` (column 1)"),
    ("an indented first line",
     "  name: wave\ninterpolation: pchip\nkeyframes:\n  - {t: 0, pose: {base: 0}}\n",
     (1, 3), "`name:` is indented 2 spaces, but the keys at the top of the document start in column 1, like "
             "`interpolation:` on line 2: unindent `name:` (and the lines that belong with it) to column 1"),
    ("a tab",
     "keyframes:\n  - t: 0\n\tpose: {base: 0}\n",
     (3, 1), "line 3 is indented with a tab, and YAML indents with spaces only: indent `pose:` with spaces to line "
             "up with `t:` on line 2 (column 5)"),
    ("a tab under a key that opens a block",
     "keyframes:\n  - t: 0\n    pose:\n\t  base: 0\n",
     (4, 1), "line 4 is indented with a tab, and YAML indents with spaces only: indent `base:` with spaces, deeper "
             "than `pose:` on line 3 (column 5)"),
    ("after a block scalar and a flow mapping over lines",
     "name: |\n  a long\n   text\nkeyframes:\n  - {t: 0,\n     pose: {base: 0}}\n  - t: 1\n   pose: {base: 1}\n",
     (8, 4), "`pose:` is indented less than `t:` on line 7: indent `pose:` to line up with `t:` (column 5)"),
]


@pytest.mark.parametrize("text, where, message", [m[1:] for m in MISTAKES], ids=[m[0] for m in MISTAKES])
def test_the_mistake_says_what_to_indent(tmp_path, text, where, message):
    path = tmp_path / "a.yaml"
    path.write_text(text)
    with pytest.raises(UserError) as info:
        load_animation(path)
    e = info.value
    assert (e.line, e.column) == where
    assert e.message == f"YAML indentation error: {message}"
    assert str(e) == f"{path}:{where[0]}:{where[1]}: YAML indentation error: {message}"


@pytest.mark.parametrize("text, fragment", [
    ("a: 1\nb: c: d\n", "YAML syntax error: mapping values are not allowed here"),
    ("a: 1\nb: [1, 2\nc: 3\n", "YAML syntax error"),
    ("a: 'unclosed\n", "YAML syntax error"),
])
def test_other_syntax_errors_keep_yamls_message(tmp_path, text, fragment):
    path = tmp_path / "a.yaml"
    path.write_text(text)
    with pytest.raises(UserError) as info:
        load_animation(path)
    assert info.value.message.startswith(fragment) and "indent" not in info.value.message


def test_a_key_under_a_key_with_no_value_is_suggested_there(tmp_path):
    path = tmp_path / "a.yaml"
    path.write_text("keyframes:\n  - t: 0\n    pose:\n    base: 0\n")
    with pytest.raises(UserError) as info:
        load_animation(path)
    assert (info.value.line, info.value.column) == (4, 5)
    assert info.value.message.endswith("; if it belongs to 'pose' (line 3, which has no value), indent it under "
                                       "that key (past column 5)")


scalars = st.one_of(st.integers(-100, 100), st.text("abc xyz:#-'\"", min_size=1, max_size=8), st.booleans(),
                    st.none(), st.floats(allow_nan=False))
names = st.text("abcdefgh_ -", min_size=1, max_size=6)
trees = st.recursive(scalars, lambda children: st.one_of(st.lists(children, max_size=3),
                                                          st.dictionaries(names, children, max_size=3)),
                     max_leaves=16)


def _node_lines(text: str) -> set[int]:
    """The lines on which YAML starts a key or a value (not the second line of a folded scalar)."""
    lines: set[int] = set()
    stack = [yaml.compose(text)]
    while stack:
        node = stack.pop()
        lines.add(node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            stack += [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            stack += node.value
    return lines


@settings(max_examples=200, deadline=None)
@given(tree=st.one_of(st.dictionaries(names, trees, min_size=1, max_size=4), st.lists(trees, min_size=1, max_size=4)),
       indent=st.sampled_from([2, 3, 4]), width=st.sampled_from([8, 80]), flow=st.sampled_from([False, None]))
def test_every_line_of_a_valid_document_fits_its_structure(tree, indent, width, flow):
    """The block structure read from the lines agrees with YAML's: no line where a valid document starts a
    key or a value is called mis-indented (block style, values folded over lines, flow style)."""
    text = yaml.safe_dump(tree, default_flow_style=flow, indent=indent, width=width, sort_keys=False)
    for line in sorted(_node_lines(text)):
        assert indentation_hint(text, line) is None, (text, line)
