"""Loading YAML/JSON: values, positions (found when asked for), syntax errors, duplicate keys, typed field access."""

from __future__ import annotations

import pytest

from servotween.controller.errors import UserError
from servotween.controller.document.source import (
    Field, Mark, MarkedDict, MarkedList, describe, load_document, parse_text, suggest, unknown)


def write(tmp_path, text: str | bytes, name: str = "doc.yaml"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def error_of(path) -> UserError:
    with pytest.raises(UserError) as info:
        load_document(path)
    e = info.value
    assert "\n" not in str(e)
    assert str(e).startswith(str(path))
    return e


def test_values_and_marks(tmp_path):
    text = "a: 1\nb:\n  - x\n  - {c: 2.5}\n"
    path = write(tmp_path, text)
    root = load_document(path)
    assert type(root.value) is dict and root.value == {"a": 1, "b": ["x", {"c": 2.5}]}
    top = root.mapping()
    assert root.mark == Mark(str(path), 1, 1)
    assert top["b"].key_mark == Mark(str(path), 2, 1) and top["a"].mark == Mark(str(path), 1, 4)
    items = top["b"].sequence()
    assert [(f.line, f.column) for f in items] == [(3, 5), (4, 5)]
    assert items[1].mapping()["c"].mark == Mark(str(path), 4, 9)
    doc = parse_text(text, str(path))                    # the marking reading
    assert isinstance(doc, MarkedDict) and doc == root.value
    assert doc.mark == Mark(str(path), 1, 1)
    assert doc.key_marks["b"] == Mark(str(path), 2, 1)
    assert doc.value_marks["a"] == Mark(str(path), 1, 4)
    assert isinstance(doc["b"], MarkedList)
    assert [(m.line, m.column) for m in doc["b"].item_marks] == [(3, 5), (4, 5)]
    assert doc["b"][1].value_marks["c"].line == 4


def test_field_paths_and_errors(tmp_path):
    path = write(tmp_path, "keyframes:\n  - t: 0\n  - t: abc\n")
    root = load_document(path)
    t = root.mapping()["keyframes"].sequence()[1].mapping()["t"]
    assert t.path == "keyframes[1].t"
    with pytest.raises(UserError) as info:
        t.number()
    assert str(info.value) == f"{path}:3:8: keyframes[1].t: expected a number, got 'abc'"


def test_floats_with_exponent_and_no_dot(tmp_path):
    root = load_document(write(tmp_path, "a: 1e3\nb: -2.5E-2\nc: 12\nd: 1e\n"))
    assert root.value == {"a": 1000.0, "b": -0.025, "c": 12, "d": "1e"}


def test_syntax_error_has_position_and_one_line(tmp_path):
    e = error_of(write(tmp_path, "a: 1\nb: [1, 2\nc: 3\n"))
    assert e.line is not None and e.line >= 2 and e.column is not None
    assert "YAML syntax error" in e.message


def test_mapping_values_not_allowed(tmp_path):
    e = error_of(write(tmp_path, "a: 1\nb: c: d\n"))
    assert (e.line, e.column) == (2, 5)
    assert "mapping values are not allowed here" in e.message


def test_tab_indentation_is_a_syntax_error(tmp_path):
    e = error_of(write(tmp_path, "a:\n\tb: 1\n"))
    assert e.line == 2
    assert e.message == ("YAML indentation error: line 2 is indented with a tab, and YAML indents with spaces only: "
                         "indent `b:` with spaces, deeper than `a:` on line 1 (column 1)")


def test_a_tab_on_the_first_line(tmp_path):
    e = error_of(write(tmp_path, "\ta: 1\n"))
    assert (e.line, e.column) == (1, 1)
    assert e.message == ("YAML indentation error: line 1 is indented with a tab, and YAML indents with spaces "
                         "only: indent `a:` with spaces")


def test_duplicate_key_names_both_lines(tmp_path):
    e = error_of(write(tmp_path, "name: a\nunits: deg\nname: b\n"))
    assert (e.line, e.column) == (3, 1)
    assert "duplicate key 'name'" in e.message and "line 1" in e.message


def test_duplicate_key_in_flow_mapping(tmp_path):
    e = error_of(write(tmp_path, "pose: {base: 1, elbow: 2, base: 3}\n"))
    assert e.line == 1 and e.column == 27 and "'base'" in e.message


def test_merge_keys_explicit_wins(tmp_path):
    root = load_document(write(tmp_path, "d: &d {a: 1, b: 2}\ne:\n  <<: *d\n  b: 3\n"))
    assert root.value["e"] == {"a": 1, "b": 3}


def test_recursive_alias_is_an_error(tmp_path):
    e = error_of(write(tmp_path, "a: &x\n  - *x\n"))
    assert "recursive" in e.message


def test_unknown_tag(tmp_path):
    e = error_of(write(tmp_path, "a: !python/object:os.system echo\n"))
    assert e.line == 1 and "tag" in e.message
    e = error_of(write(tmp_path, "!thing {a: 1}\n"))
    assert "unsupported YAML tag" in e.message


def test_missing_file_and_directory(tmp_path):
    e = error_of(tmp_path / "nope.yaml")
    assert e.message == "no such file" and e.line is None
    e = error_of(tmp_path)
    assert "directory" in e.message


@pytest.mark.parametrize("text", ["", "   \n", "# only a comment\n"])
def test_empty_file(tmp_path, text):
    assert "empty" in error_of(write(tmp_path, text)).message


def test_more_than_one_document(tmp_path):
    e = error_of(write(tmp_path, "a: 1\n---\nb: 2\n"))
    assert e.line == 2 and "single document" in e.message


def test_binary_garbage(tmp_path):
    e = error_of(write(tmp_path, b"a: 1\nb: \xff\xfe\x00"))
    assert (e.line, e.column) == (2, 4) and "UTF-8" in e.message


def test_control_character(tmp_path):
    e = error_of(write(tmp_path, "a: 1\nb: x\x07\n"))
    assert (e.line, e.column) == (2, 5) and "U+0007" in e.message


def test_bom_is_dropped(tmp_path):
    assert load_document(write(tmp_path, "\ufeffa: 1\n".encode("utf-8"))).value == {"a": 1}


def test_deep_nesting_is_a_user_error(tmp_path):
    assert "deep" in error_of(write(tmp_path, "[" * 5000 + "]" * 5000)).message


def test_json_with_tabs_and_exponents(tmp_path):
    path = write(tmp_path, '{\n\t"a": 1e5,\n\t"b": [true, null, "x\\/y"]\n}\n', "doc.json")
    root = load_document(path)
    assert root.value == {"a": 100000.0, "b": [True, None, "x/y"]}
    assert root.mapping()["b"].mark == Mark(str(path), 3, 7)
    assert parse_text(path.read_text(), str(path)).value_marks["b"] == Mark(str(path), 3, 7)


def test_json_syntax_error_position(tmp_path):
    e = error_of(write(tmp_path, '{\n  "a": 1,\n  "b": \n}\n', "doc.json"))
    assert (e.line, e.column) == (4, 1) and e.message.startswith("JSON syntax error")


@pytest.mark.parametrize("text, position, message", [
    ('{"keyframes": [\n  {"t": 0},\n  {"t": 1},\n]}\n', (3, 11), "trailing comma before ']'; expected another value"),
    ('{"name": "x",\n}', (1, 13), "trailing comma before '}'; expected another \"key\": value"),
])
def test_json_trailing_comma_is_named_at_the_comma(tmp_path, text, position, message):
    e = error_of(write(tmp_path, text, "doc.json"))
    assert (e.line, e.column) == position
    assert e.message == f"JSON syntax error: {message}, or no comma (JSON allows no trailing comma)"


def test_json_rejects_nan_and_duplicates(tmp_path):
    assert "NaN" in error_of(write(tmp_path, '{"a": NaN}', "doc.json")).message
    e = error_of(write(tmp_path, '{"a": 1,\n "a": 2}', "doc.json"))
    assert e.line == 2 and "duplicate key 'a'" in e.message


def test_suggestions():
    assert suggest("cubic_spine", ["linear", "cubic_spline"]) == " (did you mean 'cubic_spline'?)"
    assert suggest("zzz", ["linear"]) == ""
    assert suggest(3, ["linear"]) == ""
    assert unknown("method", "cubic_spine", ["linear", "cubic_spline"]) == (
        "unknown method 'cubic_spine' (did you mean 'cubic_spline'?); expected one of: linear, cubic_spline")


def test_describe():
    assert describe(None) == "null" and describe(True) == "true" and describe(1.5) == "1.5"
    assert describe({}) == "a mapping" and describe([]) == "a list"
    assert describe("x" * 100) == repr("x" * 37 + "...")


def _field(value) -> Field:
    return Field(value, Mark("f.yaml", 3, 7), "x")


@pytest.mark.parametrize("value, fragment", [
    (True, "expected a number, got true"), ("1", "got '1'"), (None, "got null"),
    (float("nan"), "finite"), (float("inf"), "finite"), (10**400, "finite"),
])
def test_number_rejects(value, fragment):
    with pytest.raises(UserError) as info:
        _field(value).number()
    assert str(info.value).startswith("f.yaml:3:7: x: ") and fragment in str(info.value)


def test_number_bounds():
    assert _field(2).number(0, exclusive_minimum=True) == 2.0
    with pytest.raises(UserError, match="expected a number > 0, got 0"):
        _field(0).number(0, exclusive_minimum=True)
    with pytest.raises(UserError, match="expected a number <= 1, got 2"):
        _field(2).number(maximum=1)


def test_integer_and_choice():
    assert _field(3.0).integer() == 3
    with pytest.raises(UserError, match="whole number in 0..252, got 300"):
        _field(300).integer(0, 252)
    with pytest.raises(UserError, match="whole number, got 1.5"):
        _field(1.5).integer()
    assert _field("rad").choice(["deg", "rad"]) == "rad"
    with pytest.raises(UserError, match=r"unknown units 'degs' \(did you mean 'deg'\?\)"):
        _field("degs").choice(["deg", "rad"], "units")
    with pytest.raises(UserError, match="expected one of: deg, rad, got 5"):
        _field(5).choice(["deg", "rad"], "units")


def test_mapping_unknown_and_required(tmp_path):
    path = write(tmp_path, "keyframes:\n  - t: 1\n    pos: {}\n")
    key = load_document(path).mapping()["keyframes"].sequence()[0]
    with pytest.raises(UserError) as info:
        key.mapping(["t", "pose"])
    assert str(info.value) == (f"{path}:3:5: keyframes[0]: unknown field 'pos' (did you mean 'pose'?); "
                               "expected one of: t, pose")
    with pytest.raises(UserError) as info:
        key.mapping(None, required=["pose"])
    assert str(info.value) == f"{path}:2:5: keyframes[0]: missing required field 'pose'"


def test_non_string_key(tmp_path):
    root = load_document(write(tmp_path, "1: a\n"))
    with pytest.raises(UserError, match="expected a name as key, got 1"):
        root.mapping()


def test_keys_must_be_names(tmp_path):
    root = load_document(write(tmp_path, 'pose: {"a\\nb": 1}\n'))
    with pytest.raises(UserError) as info:
        root.mapping()["pose"].mapping()
    assert str(info.value) == f"{tmp_path / 'doc.yaml'}:1:8: pose['a\\nb']: expected a name as key, got 'a\\nb'"


def test_unusual_keys_are_quoted_in_paths(tmp_path):
    root = load_document(write(tmp_path, 'pose: {"left arm": x, a.b: y}\n'))
    left, dotted = root.mapping()["pose"].mapping().values()
    assert left.path == "pose['left arm']" and dotted.path == "pose['a.b']"
