"""Long recorded files, and the readers against independent oracles.

Values are compared with ``json.loads`` and ``yaml.safe_load``; positions with where the test text writes
each value (found by hand in the text, or by ``json``'s ``raw_decode`` at the position, or by PyYAML's own
composer). Errors deep in a long file name their line; positions are looked for only when something asks.
"""

from __future__ import annotations

import gc
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from servotween.controller.document import compile as compile_module
from servotween.controller.document import source
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.source import (Field, Mark, MarkedDict, MarkedList, load_document,
                                                   parse_document, parse_text)
from servotween.controller.errors import UserError
from servotween.interp.methods import METHODS

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted(p for p in (ROOT / "configs").glob("*/*.*") if p.suffix in (".yaml", ".json")) + \
    [ROOT / "tests" / "data" / "example_wave.yaml"]
JOINTS = ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")
N = 2000
HAS_LIBYAML = getattr(yaml, "__with_libyaml__", False)
FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


# -- files ---------------------------------------------------------------------------------------------

def recording(n: int = N) -> tuple[list[float], list[list[float]]]:
    """Times at 120 Hz and a random walk per joint, 3 decimals (a motion-capture export)."""
    rng = np.random.default_rng(7)
    t = np.round(np.arange(n) / 120, 6).tolist()
    y = np.round(np.cumsum(rng.normal(0, 0.5, (n, len(JOINTS))), axis=0), 3).tolist()
    y[3][2] = 0                      # an integer, a negative zero and an exponent among the floats
    y[4][1] = -0.0
    y[5][0] = 1.5e-3
    return t, y


class Recording:
    """A recorded animation's text with key ``i`` written by ``rows[i]`` (one line in JSON, two in YAML)."""

    def __init__(self, fmt: str, n: int = N):
        self.fmt = fmt
        t, y = recording(n)
        self.t = t
        if fmt == "json":
            self.head = ['{', '  "name": "take 3",', '  "interpolation": "cubic_spline",',
                         f'  "joints": {json.dumps(list(JOINTS))},', '  "keyframes": [']
            self.rows = ["    " + json.dumps({"t": ti, "pose": dict(zip(JOINTS, yi))}) for ti, yi in zip(t, y)]
        else:
            self.head = ["name: take 3", "interpolation: cubic_spline", f"joints: [{', '.join(JOINTS)}]",
                         "keyframes:"]
            self.rows = [f"  - t: {ti!r}\n    pose: {{{', '.join(f'{j}: {v!r}' for j, v in zip(JOINTS, yi))}}}"
                         for ti, yi in zip(t, y)]

    def line(self, i: int) -> int:
        """The line where key ``i`` starts."""
        return len(self.head) + 1 + i * (1 if self.fmt == "json" else 2)

    def text(self) -> str:
        if self.fmt == "json":
            return "\n".join(self.head) + "\n" + ",\n".join(self.rows) + "\n  ]\n}\n"
        return "\n".join(self.head + self.rows) + "\n"

    def write(self, tmp_path: Path) -> Path:
        path = tmp_path / f"take.{self.fmt}"
        path.write_text(self.text(), encoding="utf-8")
        return path

    def oracle(self) -> object:
        """The document as json.loads / yaml.safe_load read it."""
        return json.loads(self.text()) if self.fmt == "json" else yaml.safe_load(self.text())


def position(text: str, start: int, what: str) -> tuple[int, int]:
    """1-based line and column of the first ``what`` at or after character ``start`` (lines at ``\\n``)."""
    i = text.index(what, start)
    return text.count("\n", 0, i) + 1, i - (text.rfind("\n", 0, i) + 1) + 1


def json_offset(text: str):
    """Mark -> character offset in a JSON text, lines ending at \\r\\n, \\r or \\n (counted here by hand)."""
    starts = [0] + [m.end() for m in re.finditer(r"\r\n|\r|\n", text)]
    return lambda mark: starts[mark.line - 1] + mark.column - 1


def check_json_marks(text: str, value) -> int:
    """Every value and key of a marked JSON reading starts where json's raw_decode reads that value or key;
    returns how many were checked."""
    offset, decode = json_offset(text), json.JSONDecoder().raw_decode
    seen = 0

    def visit(v, mark: Mark) -> None:
        nonlocal seen
        assert decode(text, offset(mark))[0] == v, (mark, v)
        seen += 1
        if isinstance(v, MarkedDict):
            for k in v:
                assert decode(text, offset(v.key_mark(k)))[0] == k
                visit(v[k], v.value_mark(k))
        elif isinstance(v, MarkedList):
            for i, item in enumerate(v):
                visit(item, v.item_mark(i))

    if isinstance(value, (MarkedDict, MarkedList)):
        visit(value, value.mark)
    return seen


def check_yaml_marks(text: str, value) -> int:
    """Every value and key of a marked YAML reading starts where PyYAML's own composer (pure Python) says its
    node starts (documents without merge keys); returns how many were checked."""
    seen = 0

    def at(node) -> tuple[int, int]:
        return node.start_mark.line + 1, node.start_mark.column + 1

    def visit(v, node) -> None:
        nonlocal seen
        seen += 1
        if isinstance(v, MarkedDict):
            assert (v.mark.line, v.mark.column) == at(node)
            for (key_node, value_node), k in zip(node.value, v):
                assert (v.key_mark(k).line, v.key_mark(k).column) == at(key_node)
                mark = v.value_mark(k)
                if not (isinstance(value_node, yaml.ScalarNode) and value_node.value == ""):
                    assert (mark.line, mark.column) == at(value_node), (k, mark)
                visit(v[k], value_node)
        elif isinstance(v, MarkedList):
            assert (v.mark.line, v.mark.column) == at(node)
            for i, (item, item_node) in enumerate(zip(v, node.value)):
                assert (v.item_mark(i).line, v.item_mark(i).column) == at(item_node)
                visit(item, item_node)

    visit(value, yaml.compose(text, Loader=yaml.SafeLoader))
    return seen


def walk(f: Field, out: list | None = None) -> list:
    """Every value of a document with its path, type, position and key position, depth first."""
    out = [] if out is None else out
    v = f.value
    out.append((f.path, "mapping" if isinstance(v, dict) else "list" if isinstance(v, list) else repr(v),
                (f.line, f.column), (f.key_mark.line, f.key_mark.column)))
    if isinstance(v, dict):
        for key in v:
            walk(f._child(key), out)
    elif isinstance(v, list):
        for i in range(len(v)):
            walk(f.item(i), out)
    return out


def marked_root(text: str, name: str) -> Field:
    """The root Field over the marked reading, as parse_document's root is placed."""
    value = parse_text(text, name)
    return Field(value, value.mark if isinstance(value, (MarkedDict, MarkedList)) else Mark(name, 1, 1))


def outcome(load, *args):
    """What loading gives: ("ok", value) or ("error", one-line message)."""
    try:
        return "ok", load(*args)
    except UserError as e:
        assert "\n" not in str(e)
        return "error", str(e)


# -- a long recording ---------------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["json", "yaml"])
def test_a_recording_reads_as_the_format_s_own_loader_reads_it(tmp_path, fmt):
    rec = Recording(fmt)
    path = rec.write(tmp_path)
    root = load_document(path)
    assert root.value == rec.oracle() and type(root.value) is dict
    anim = load_animation(path)
    assert [k.t for k in anim.keyframes] == rec.t
    assert [dict(k.pose) for k in anim.keyframes] == [k["pose"] for k in rec.oracle()["keyframes"]]
    assert anim.keyframes[3].pose["elbow"] == 0.0 and type(anim.keyframes[3].pose["elbow"]) is float
    assert all(type(v) is float for k in anim.keyframes for v in k.pose.values())
    assert anim.joints == JOINTS and anim.interpolation.name == "cubic_spline"
    text = rec.text()
    for i in (0, 1, 3, 1234, N - 1):          # positions found in the text by hand
        key = anim.keyframes[i]
        start = text.index(rec.rows[i])
        assert (key.line, key.column) == (rec.line(i), 5)
        quote = '"' if fmt == "json" else ""
        assert dict(key.pose_marks) == {j: position(text, start, f"{quote}{j}{quote}:") for j in JOINTS}
    assert (anim.interpolation.line, anim.interpolation.column) == position(text, 0, "cubic_spline") \
        if fmt == "yaml" else position(text, 0, '"cubic_spline"')


@pytest.mark.parametrize("fmt", ["json", "yaml"])
def test_a_valid_long_file_is_read_once(tmp_path, monkeypatch, fmt):
    """Loading, validating and compiling do not read the text again for positions; the first position asked
    for does, once for the whole document."""
    calls = []
    marking = source.parse_text
    monkeypatch.setattr(source, "parse_text", lambda *a, **k: calls.append(a) or marking(*a, **k))
    path = Recording(fmt, 500).write(tmp_path)
    anim = load_animation(path)
    compile_animation(anim)
    assert calls == []
    assert anim.keyframes[7].line == Recording(fmt).line(7)
    assert (anim.keyframes[8].line, anim.interpolation.line) == (Recording(fmt).line(8), 3 if fmt == "json" else 2)
    assert len(calls) == 1


def test_library_code_leaves_the_process_settings_alone(tmp_path, monkeypatch):
    """No garbage-collector or thread-switch setting is changed by reading, validating and compiling."""
    def forbidden(*args):
        raise AssertionError("library code changed a process-wide setting")

    for name in ("disable", "enable", "freeze", "unfreeze", "collect", "set_threshold"):
        monkeypatch.setattr(gc, name, forbidden)
    monkeypatch.setattr(sys, "setswitchinterval", forbidden)
    for fmt in ("json", "yaml"):
        rec = Recording(fmt, 300)
        rec.rows[5] = rec.rows[5].replace("base", "bsae")
        path = rec.write(tmp_path)
        with pytest.raises(UserError, match="joint 'bsae' is not in the file's joints list"):
            load_animation(path)
        compile_animation(load_animation(Recording(fmt, 300).write(tmp_path)))


def test_keys_with_eases_methods_and_tangents_among_plain_keys(tmp_path):
    rec = Recording("yaml", 300)
    rec.rows[10] = "  - {t: 0.08, pose: {base: 1, elbow: 2}, ease: in_out}"
    rec.rows[20] = "  - {t: 0.165, pose: {base: 3, shoulder: 1}, interpolation: {base: linear}, tangent: {shoulder: 0}}"
    text = rec.text().replace("interpolation: cubic_spline", "interpolation: hermite")
    path = tmp_path / "mixed.yaml"
    path.write_text(text)
    anim = load_animation(path)
    keys = anim.keyframes
    assert [k.t for k in keys] == [k["t"] for k in yaml.safe_load(text)["keyframes"]]
    assert keys[10].pose == {"base": 1.0, "elbow": 2.0} and set(keys[10].ease) == {"base", "elbow"}
    assert keys[10].ease["base"].type == "in_out" and keys[10].ease["base"].line == rec.line(10)
    assert keys[20].interpolation["base"].name == "linear" and keys[20].tangent == {"shoulder": 0.0}
    assert (keys[20].interpolation["base"].line, keys[20].interpolation["base"].column) == \
        position(text, text.index(rec.rows[20]), "linear")
    assert not keys[11].ease and not keys[19].interpolation and keys[21].tangent == {}
    assert (keys[10].line, keys[10].column) == (rec.line(10), 5)
    assert [t.joint for t in anim.tracks()] == list(JOINTS)
    base = anim.tracks()[0]
    assert base.segments[20].name == "linear" and base.eases[10].type == "in_out"
    motion = compile_animation(anim)
    assert np.isclose(motion.sample(np.array([0.08]))[0, 0], 1.0)


def test_without_libyaml_the_pure_parser_gives_the_same(tmp_path, monkeypatch):
    path = Recording("yaml").write(tmp_path)
    with_c = walk(load_document(path))
    marked_c = walk(marked_root(path.read_text(), str(path)))
    monkeypatch.setattr(yaml, "__with_libyaml__", False)
    assert walk(load_document(path)) == with_c
    assert walk(marked_root(path.read_text(), str(path))) == marked_c
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: 1\nb: c: d\n")
    with pytest.raises(UserError, match=r":2:5: YAML syntax error: mapping values are not allowed here"):
        load_document(bad)


@pytest.mark.skipif(not HAS_LIBYAML, reason="PyYAML without LibYAML")
def test_libyaml_s_syntax_errors_get_pyyaml_s_messages(tmp_path, monkeypatch):
    path = tmp_path / "a.yaml"
    path.write_text("a: [1, 2\nb: 3\n")
    with_c = outcome(load_document, path)
    monkeypatch.setattr(yaml, "__with_libyaml__", False)
    assert with_c == outcome(load_document, path) and with_c[0] == "error" and "YAML syntax error" in with_c[1]


@pytest.mark.parametrize("method", [m for m in METHODS if not METHODS[m].whole_track])
def test_tracks_built_together_are_bit_for_bit_the_tracks_built_alone(tmp_path, monkeypatch, method):
    rec = Recording("yaml", 300)
    path = tmp_path / "a.yaml"
    path.write_text(rec.text().replace("interpolation: cubic_spline", f"interpolation: {method}"))
    anim = load_animation(path)
    together = compile_animation(anim)
    assert [len(g) for g in compile_module._plain_groups(anim.tracks())] == [len(JOINTS)]
    monkeypatch.setattr(compile_module, "_plain_groups", lambda tracks: [[tr] for tr in tracks])
    a, b = together.tracks, compile_animation(anim).tracks
    assert np.array_equal(a.c, b.c) and np.array_equal(a.x, b.x) and np.array_equal(a.end, b.end)


# -- the bundled files ---------------------------------------------------------------------------------

@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.name)
def test_bundled_files_read_as_the_format_s_own_loader_reads_them(tmp_path, path):
    text = path.read_text()
    oracle = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    assert load_document(path).value == oracle
    marked = parse_text(text, str(path))
    assert marked == oracle
    if path.suffix == ".json":
        assert check_json_marks(text, marked) > 10
    else:
        assert check_yaml_marks(text, marked) > 10
    for i, indent in enumerate((None, 2, "\t")):     # the same document as JSON, written three ways
        copy = json.dumps(oracle, indent=indent)
        assert parse_document(copy, f"copy{i}.json").value == oracle
        assert check_json_marks(copy, parse_text(copy, f"copy{i}.json")) > 10


# -- errors deep in a long file ---------------------------------------------------------------------------

ERRORS = {   # key 1500 rewritten (T: its time): JSON row, YAML rows, the message, where it points (JSON, YAML)
    "text value": ('{"t": T, "pose": {"base": 1, "elbow": "x"}}', "  - t: T\n    pose: {base: 1, elbow: x}",
                   "keyframes[1500].pose.elbow: expected a number, got 'x'", ('"x"', "x}")),
    "boolean": ('{"t": T, "pose": {"base": true}}', "  - t: T\n    pose: {base: true}",
                "keyframes[1500].pose.base: expected a number, got true", ("true", "true")),
    "infinite": ('{"t": T, "pose": {"base": 1e999}}', "  - t: T\n    pose: {base: 1e999}",
                 "keyframes[1500].pose.base: expected a finite number, got inf", ("1e999", "1e999")),
    "huge integer": ('{"t": T, "pose": {"base": 1' + "0" * 400 + '}}', "  - t: T\n    pose: {base: 1" + "0" * 400 + "}",
                     "keyframes[1500].pose.base: expected a finite number, got 1000", ("1000", "1000")),
    "text time": ('{"t": "T", "pose": {"base": 1}}', "  - t: 'T'\n    pose: {base: 1}",
                  "keyframes[1500].t: expected a number, got '", ('"1', "'1")),
    "negative time": ('{"t": -1, "pose": {"base": 1}}', "  - t: -1\n    pose: {base: 1}",
                      "keyframes[1500].t: expected a time from 0 to 1e+06 s, got -1", ("-1", "-1")),
    "unknown field": ('{"t": T, "pos": {"base": 1}}', "  - t: T\n    pos: {base: 1}",
                      "keyframes[1500]: unknown field 'pos' (did you mean 'pose'?)", ('"pos"', "pos")),
    "time goes back": ('{"t": 1.0, "pose": {"base": 1}}', "  - t: 1.0\n    pose: {base: 1}",
                       "keyframes[1500].t: time 1 s is not after the previous key's 12.4917 s (keyframes[1499], "
                       "line ", ("1.0", "1.0")),
    "unknown joint": ('{"t": T, "pose": {"sholder": 1}}', "  - t: T\n    pose: {sholder: 1}",
                      "joint 'sholder' is not in the file's joints list (line ",
                      ('"sholder"', "sholder")),
    "empty pose": ('{"t": T, "pose": {}}', "  - t: T\n    pose: {}",
                   "keyframes[1500].pose: expected a mapping joint -> value with at least one joint", ("{}", "{}")),
    "pose list": ('{"t": T, "pose": [1]}', "  - t: T\n    pose: [1]",
                  "keyframes[1500].pose: expected a mapping, got a list", ("[1]", "[1]")),
    "key list": ('[1]', "  - [1]", "keyframes[1500]: expected a mapping, got a list", ("[1]", "[1]")),
    "duplicate key": ('{"t": T, "pose": {"base": 1, "elbow": 2, "base": 3}}',
                      "  - t: T\n    pose: {base: 1, elbow: 2, base: 3}", "duplicate key 'base' (first at line",
                      ('"base": 3', "base: 3")),
    "missing pose": ('{"t": T}', "  - t: T", "keyframes[1500]: missing required field 'pose'", ('{"t"', "t: ")),
    "bad ease": ('{"t": T, "pose": {"base": 1}, "ease": "inout"}', "  - t: T\n    pose: {base: 1}\n    ease: inout",
                 "keyframes[1500].ease: unknown ease type 'inout' (did you mean 'in_out'?)", ('"inout"', "inout")),
}


@pytest.mark.parametrize("fmt", ["json", "yaml"])
@pytest.mark.parametrize("case", sorted(ERRORS))
def test_error_at_key_1500_names_its_line(tmp_path, fmt, case):
    json_row, yaml_rows, fragment, at = ERRORS[case]
    rec = Recording(fmt, 1510)
    rec.rows[1500] = ("    " + json_row if fmt == "json" else yaml_rows).replace("T", repr(rec.t[1500]))
    path = rec.write(tmp_path)
    kind, message = outcome(load_animation, path)
    assert kind == "error"
    text = rec.text()
    key_start = text.index(rec.rows[1500])
    line, column = position(text, key_start, at[fmt == "yaml"])
    assert line in (rec.line(1500), rec.line(1500) + 1, rec.line(1500) + 2)
    assert message.startswith(f"{path}:{line}:{column}: ") and fragment in message, message


@pytest.mark.parametrize("fmt", ["json", "yaml"])
def test_the_first_key_that_breaks_a_rule_is_reported(tmp_path, fmt):
    """Errors at keys 900 (a text value), 400 (a time going back) and 700 (an unknown joint): key 400's; at one
    key, the first rule in the order a key is read (its fields, t, pose, values, ease, joints)."""
    rec = Recording(fmt, 1000)

    def key(i: int, body: dict) -> str:
        if fmt == "json":
            return "    " + json.dumps(body)
        return "  - " + "\n    ".join(f"{k}: {json.dumps(v)}" for k, v in body.items())

    rec.rows[900] = key(900, {"t": rec.t[900], "pose": {"base": "x"}})
    rec.rows[700] = key(700, {"t": rec.t[700], "pose": {"bsae": 1}})
    rec.rows[400] = key(400, {"t": 1.0, "pose": {"base": 1}})
    kind, message = outcome(load_animation, rec.write(tmp_path))
    assert kind == "error" and f":{rec.line(400)}:" in message and "keyframes[400].t: time 1 s" in message
    rec.rows[400] = key(400, {"t": rec.t[400], "pose": {"base": 1}})
    _, message = outcome(load_animation, rec.write(tmp_path))
    assert "joint 'bsae' is not in the file's joints list" in message
    assert f":{rec.line(700) + (fmt == 'yaml')}:" in message
    rec.rows[700] = key(700, {"t": rec.t[700], "pose": {"bsae": "x"}, "ease": "in"})    # the value comes first
    _, message = outcome(load_animation, rec.write(tmp_path))
    assert "keyframes[700].pose.bsae: expected a number, got 'x'" in message
    rec.rows[700] = key(700, {"t": rec.t[700], "pose": {"bsae": 1}, "ease": "sideways"})   # then the ease
    _, message = outcome(load_animation, rec.write(tmp_path))
    assert "keyframes[700].ease: unknown ease type 'sideways'" in message
    rec.rows[700] = key(700, {"t": -1, "pos": {"base": 1}})          # its fields before its time
    _, message = outcome(load_animation, rec.write(tmp_path))
    assert "keyframes[700]: unknown field 'pos'" in message
    rec.rows[600] = key(600, {"t": rec.t[600], "pose": {"base": 1}, "ease": "sideways"})  # an ease before
    _, message = outcome(load_animation, rec.write(tmp_path))
    assert "keyframes[600].ease: unknown ease type 'sideways'" in message


@pytest.mark.parametrize("fmt", ["json", "yaml"])
def test_syntax_error_at_key_1500(tmp_path, fmt):
    rec = Recording(fmt, 1510)
    rec.rows[1500] = rec.rows[1500].replace(", ", " ", 1) if fmt == "json" else rec.rows[1500].replace("pose:", "pose", 1)
    kind, message = outcome(load_document, rec.write(tmp_path))
    assert kind == "error"
    assert ("JSON syntax error" if fmt == "json" else "YAML syntax error") in message
    assert f":{rec.line(1500) + (fmt == 'yaml')}:" in message


def test_json_duplicates_report_the_first_in_the_file(tmp_path):
    cases = [('{"a": {"b": 1, "b": 2}, "a": 3}', "b", (1, 16), 1),    # inside a mapping, before the outer one's
             ('{"k": [1, {"x": {"y": 1, "y": 2}, "x": 0}]}', "y", (1, 26), 1),   # inside an item of a list
             ('{"k": [{"x": 1}, {"x": 1, "x": 2}], "k": 0}', "x", (1, 27), 1),
             ('{"k": [{"a": "x:y"}, {"b": 1, "b": 2}]}', "b", (1, 31), 1),   # a colon in a string before it
             ('{"a": 1,\n "a": {"b": 1, "b": 2}}', "a", (2, 2), 1)]          # the outer key is written first
    for text, key, (line, column), first in cases:
        kind, message = outcome(parse_document, text, "d.json")
        assert message == (f"d.json:{line}:{column}: duplicate key {key!r} (first at line {first}); each key may "
                           "appear once in a mapping"), (text, message)
    kind, message = outcome(parse_document, '{"k": [{"x": 1, "x": 2}], \n "z": }', "d.json")
    assert message == "d.json:2:7: JSON syntax error: Expecting value"       # a syntax error later wins
    text = '{"k": [{"a:b": "c:d", "e": [{"f": ":"}]}, {"a:b": 1}]}'            # colons in strings only
    assert parse_document(text, "d.json").value == json.loads(text)


def test_json_that_yaml_could_not_read_is_read_as_json(tmp_path):
    """Valid JSON that YAML refuses: a key and its colon on different lines, a long key."""
    path = tmp_path / "a.json"
    path.write_text('{"a"\n  : [1,\n2], "' + "k" * 1100 + '": {"b": "\\ud83d\\ude00"}}')
    root = load_document(path)
    assert root.value == json.loads(path.read_text())
    assert root.mapping()["a"].sequence()[1].mark.line == 3
    assert check_json_marks(path.read_text(), parse_text(path.read_text(), str(path))) == 6


def test_json_lines_end_at_newlines_and_carriage_returns_only(tmp_path):
    """NEL, U+2028 and U+2029 are characters of a string, not line breaks, and read as themselves; a lone CR
    and CR LF end a line as LF does."""
    text = '{"name": "a\x85b\u2028c\u2029",\r "keyframes": [{"t": 0, "pose": {"x": 1}},\r\n  {"t": 1, "pose": {"x": "no"}}]}'
    path = tmp_path / "a.json"
    path.write_text(text, newline="")
    assert load_document(path).value["name"] == "a\x85b\u2028c\u2029"
    kind, message = outcome(load_animation, path)
    assert message.startswith(f"{path}:3:26: keyframes[1].pose.x: expected a number, got 'no'")
    assert check_json_marks(text, parse_text(text, "a.json")) == 11
    kind, message = outcome(parse_document, '{"a": 1,\r\r "b": }', "d.json")
    assert message == "d.json:3:7: JSON syntax error: Expecting value"


def test_parse_text_of_a_json_scalar_and_empty_containers():
    assert parse_text('  "x"  ', "a.json") == "x"
    assert parse_text("[]", "a.json") == [] and parse_text("{}", "a.json").mark.line == 1
    assert parse_text('{"a": [], "b": {}}', "a.json") == {"a": [], "b": {}}
    assert parse_document('  "x"', "a.json").mark == Mark("a.json", 1, 1)


def test_deeply_nested_json():
    deep = "[" * 400 + "]" * 400
    assert parse_document(deep, "d.json").value == json.loads(deep)
    kind, message = outcome(parse_text, deep, "d.json")          # the marking reading: Python's recursion
    assert kind == "ok" or message == "d.json: the document is nested too deeply"
    kind, message = outcome(parse_document, "[" * 100_000 + "]" * 100_000, "d.json")
    assert kind == "error" and message.startswith("d.json: JSON syntax error: nesting too deep")


# -- fuzzing against the oracles -----------------------------------------------------------------------

json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=False, allow_infinity=False),
              st.text(st.characters(blacklist_categories=("Cs",)), max_size=6)),
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.text(max_size=3), children, max_size=4)),
    max_leaves=20)


@FUZZ
@given(value=json_values, indent=st.sampled_from([None, 0, 2, "\t"]), ascii_only=st.booleans(),
       cut=st.one_of(st.none(), st.floats(0, 1)), extra=st.sampled_from(["", " ", ",", "}", "\n]", '"a"', "\r"]))
def test_json_reads_as_json_loads_with_every_value_where_it_is_written(value, indent, ascii_only, cut, extra):
    text = json.dumps(value, indent=indent, ensure_ascii=ascii_only)
    if cut is not None:
        text = text[:int(len(text) * cut)] + extra
    try:
        expected = json.loads(text)
    except (ValueError, RecursionError):
        kind, message = outcome(parse_document, text, "doc.json")
        assert kind == "error" and message.startswith("doc.json:") and "JSON syntax error" in message
        return
    assert parse_document(text, "doc.json").value == expected
    marked = parse_text(text, "doc.json")
    assert marked == expected
    check_json_marks(text, marked)


yaml_trees = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=False),
              st.sampled_from(["1e3", "0x1F", "012", "1:30", "2001-12-14", "~", "yes", "-.inf", "<<", "a b"]),
              st.text(max_size=5)),
    lambda children: st.one_of(st.lists(children, max_size=3),
                               st.dictionaries(st.text(max_size=3), children, max_size=3)),
    max_leaves=15)

_EXPONENT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


def _plain(value) -> bool:
    """Whether a YAML 1.1 reading of ``value`` has no string that this project reads as a float (1e3)."""
    if isinstance(value, dict):
        return all(_plain(k) and _plain(v) for k, v in value.items())
    if isinstance(value, list):
        return all(map(_plain, value))
    return not (isinstance(value, str) and _EXPONENT.match(value))


@FUZZ
@given(value=yaml_trees, flow=st.sampled_from([None, True, False]), cut=st.one_of(st.none(), st.floats(0, 1)),
       extra=st.sampled_from(["", "\n- x", ": y", "\n  &a [*a]", " #c", "\n\t", "\n? k\n: v", "{", "!!set {}"]))
def test_yaml_reads_as_safe_load_the_same_with_and_without_libyaml(monkeypatch, value, flow, cut, extra):
    text = yaml.safe_dump(value, default_flow_style=flow, allow_unicode=True)
    if cut is not None:
        text = text[:int(len(text) * cut)] + extra
    fast = outcome(lambda: walk(parse_document(text, "d.yaml")))
    marked = outcome(lambda: walk(marked_root(text, "d.yaml")))
    assert fast == marked
    with monkeypatch.context() as m:
        m.setattr(yaml, "__with_libyaml__", False)
        assert outcome(lambda: walk(parse_document(text, "d.yaml"))) == fast
    if fast[0] == "ok" and "<<" not in text:
        try:
            oracle = yaml.safe_load(text)
        except yaml.YAMLError:
            return
        if _plain(oracle):
            assert parse_document(text, "d.yaml").value == oracle
