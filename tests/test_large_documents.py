"""Long recorded files: the fast readers give exactly what the slow ones give, and errors deep in a file
name their line.

The fast paths are json's C scanner with positions found on demand, LibYAML's parser, and key-by-key
checks on raw values. Each is compared with the path it replaces (the YAML composer reading JSON,
PyYAML's pure-Python parser, Field-by-Field checks), forced here by monkeypatching: same values, same
line and column for every value and key, same error messages.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from servotween.controller.document import animation, source
from servotween.controller.document import compile as compile_module
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.source import Field, load_document, parse_text
from servotween.controller.errors import UserError
from servotween.interp.methods import METHODS

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted((ROOT / "configs").glob("*/*.*")) + [ROOT / "tests" / "data" / "example_wave.yaml"]
JOINTS = ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")
N = 2000
HAS_LIBYAML = source._c_loader() is not None
DIFF = settings(max_examples=60, deadline=None,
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


# -- the old paths ---------------------------------------------------------------------------------------

@pytest.fixture
def legacy(monkeypatch):
    """A context in which documents are read the way they were before the fast paths: PyYAML's pure
    parser, JSON through the YAML composer, every key checked Field by Field."""
    def enter():
        ctx = monkeypatch.context()
        m = ctx.__enter__()
        m.setattr(yaml, "__with_libyaml__", False)
        m.setattr(source, "_parse_json", source._parse_json_as_yaml)
        m.setattr(animation._Keys, "run", lambda self, start, stop: False)
        m.setattr(animation._Keys, "plain", lambda self, i: None)
        return ctx
    return enter


def outcome(load, path: Path):
    """What loading gives: ("ok", value) or ("error", one-line message)."""
    try:
        return "ok", load(path)
    except UserError as e:
        assert "\n" not in str(e)
        return "error", str(e)


def both(legacy, load, path: Path):
    """(fast, old) outcomes of ``load(path)``."""
    fast = outcome(load, path)
    ctx = legacy()
    try:
        old = outcome(load, path)
    finally:
        ctx.__exit__(None, None, None)
    return fast, old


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


def document(path: Path) -> list:
    """Every value of the file with its positions (see walk)."""
    return walk(load_document(path))


def same_animation(a, b) -> None:
    assert a.keyframes == b.keyframes and a.rotations == b.rotations and a.joints == b.joints
    assert [(k.line, k.column) for k in a.keyframes] == [(k.line, k.column) for k in b.keyframes]
    assert [dict(k.pose_marks) for k in a.keyframes] == [dict(k.pose_marks) for k in b.keyframes]
    assert [(r.line, [k.line for k in r.keys]) for r in a.rotations] == \
           [(r.line, [k.line for k in r.keys]) for r in b.rotations]
    assert (a.interpolation, a.joint_interpolation, a.unkeyed) == (b.interpolation, b.joint_interpolation,
                                                                  b.unkeyed)
    assert a.tracks() == b.tracks()
    ma, mb = compile_animation(a), compile_animation(b)
    t = np.linspace(*ma.span, 997)
    assert np.array_equal(ma.sample(t), mb.sample(t)) and ma.warnings == mb.warnings


# -- same results ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["json", "yaml"])
def test_recording_reads_as_before(tmp_path, legacy, fmt):
    path = Recording(fmt).write(tmp_path)
    (kind, fast), (_, old) = both(legacy, document, path)
    assert kind == "ok" and fast == old and len(fast) > 9 * N
    (kind, fast), (_, old) = both(legacy, load_animation, path)
    assert kind == "ok"
    same_animation(fast, old)
    assert [k.line for k in fast.keyframes[:3]] == [Recording(fmt).line(i) for i in range(3)]
    assert fast.keyframes[3].pose["elbow"] == 0.0 and type(fast.keyframes[3].pose["elbow"]) is float


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.name)
def test_bundled_files_read_as_before(tmp_path, legacy, path):
    (kind, fast), (_, old) = both(legacy, document, path)
    assert kind == "ok" and fast == old
    if path.parent.name == "animations" or path.name == "example_wave.yaml":
        (_, fast), (_, old) = both(legacy, load_animation, path)
        same_animation(fast, old)
    # the same document as JSON, written three ways
    value = yaml.safe_load(path.read_text())
    for i, indent in enumerate((None, 2, "\t")):
        copy = tmp_path / f"copy{i}.json"
        copy.write_text(json.dumps(value, indent=indent))
        fast, old = both(legacy, document, copy)
        assert fast[0] == "ok" and fast == old


def test_mixed_keys_read_as_before(tmp_path, legacy):
    """Plain keys between keys with ease, interpolation and tangent (those go Field by Field)."""
    rec = Recording("yaml", 300)
    rec.rows[10] = "  - {t: 0.08, pose: {base: 1, elbow: 2}, ease: in_out}"
    rec.rows[20] = "  - {t: 0.165, pose: {base: 3, shoulder: 1}, interpolation: {base: linear}, tangent: {shoulder: 0}}"
    text = rec.text().replace("interpolation: cubic_spline", "interpolation: hermite")
    path = tmp_path / "mixed.yaml"
    path.write_text(text)
    (kind, fast), (_, old) = both(legacy, load_animation, path)
    assert kind == "ok"
    same_animation(fast, old)
    assert fast.keyframes[10].ease["base"].line == rec.line(10)


def test_without_libyaml_the_pure_parser_gives_the_same(tmp_path, monkeypatch):
    path = Recording("yaml").write(tmp_path)
    with_c = walk(load_document(path))
    monkeypatch.setattr(yaml, "__with_libyaml__", False)
    assert source._c_loader() is None
    used = []
    original = source._build_yaml
    monkeypatch.setattr(source, "_build_yaml", lambda cls, *a: used.append(cls) or original(cls, *a))
    assert walk(load_document(path)) == with_c and used == [source._Loader]
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: 1\nb: c: d\n")
    with pytest.raises(UserError, match=r":2:5: YAML syntax error: mapping values are not allowed here"):
        load_document(bad)


@pytest.mark.skipif(not HAS_LIBYAML, reason="PyYAML without LibYAML 0.2.6+")
def test_libyaml_is_used_and_its_syntax_errors_get_pyyaml_messages(tmp_path, monkeypatch):
    used = []
    original = source._build_yaml
    monkeypatch.setattr(source, "_build_yaml", lambda cls, *a: used.append(cls) or original(cls, *a))
    path = tmp_path / "a.yaml"
    path.write_text("a: [1, 2\nb: 3\n")
    with pytest.raises(UserError) as info:
        load_document(path)
    assert used == [source._c_loader(), source._Loader]   # LibYAML first, PyYAML for the message
    with pytest.raises(UserError) as pure:
        source._parse_yaml(path.read_text(), str(path), use_libyaml=False)
    assert str(info.value) == str(pure.value) and "YAML syntax error" in str(pure.value)
    used.clear()
    path.write_text("a: 1\n")
    assert load_document(path).value == {"a": 1} and used == [source._c_loader()]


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


# -- errors deep in a long file ---------------------------------------------------------------------------

ERRORS = {   # key 1500 rewritten (T: its time): JSON row, YAML rows, the message, where it points (JSON, YAML)
    "text value": ('{"t": T, "pose": {"base": 1, "elbow": "x"}}', "  - t: T\n    pose: {base: 1, elbow: x}",
                   "keyframes[1500].pose.elbow: expected a number, got 'x'", ('"x"', "x}")),
    "boolean": ('{"t": T, "pose": {"base": true}}', "  - t: T\n    pose: {base: true}",
                "keyframes[1500].pose.base: expected a number, got true", ("true", "true")),
    "infinite": ('{"t": T, "pose": {"base": 1e999}}', "  - t: T\n    pose: {base: 1e999}",
                 "keyframes[1500].pose.base: expected a finite number, got inf", ("1e999", "1e999")),
    "unknown field": ('{"t": T, "pos": {"base": 1}}', "  - t: T\n    pos: {base: 1}",
                      "keyframes[1500]: unknown field 'pos' (did you mean 'pose'?)", ('"pos"', "pos")),
    "time goes back": ('{"t": 1.0, "pose": {"base": 1}}', "  - t: 1.0\n    pose: {base: 1}",
                       "keyframes[1500].t: time 1 s is not after the previous key's", ("1.0", "1.0")),
    "unknown joint": ('{"t": T, "pose": {"sholder": 1}}', "  - t: T\n    pose: {sholder: 1}",
                      "joint 'sholder' is not in the file's joints list (line ",
                      ('"sholder"', "sholder")),
    "duplicate key": ('{"t": T, "pose": {"base": 1, "elbow": 2, "base": 3}}',
                      "  - t: T\n    pose: {base: 1, elbow: 2, base: 3}", "duplicate key 'base' (first at line",
                      ('"base": 3', "base: 3")),
    "missing pose": ('{"t": T}', "  - t: T", "keyframes[1500]: missing required field 'pose'", ('{"t"', "t: ")),
}


def position(text: str, start: int, what: str) -> tuple[int, int]:
    """1-based line and column of the first ``what`` at or after character ``start``."""
    i = text.index(what, start)
    return text.count("\n", 0, i) + 1, i - (text.rfind("\n", 0, i) + 1) + 1


@pytest.mark.parametrize("fmt", ["json", "yaml"])
@pytest.mark.parametrize("case", sorted(ERRORS))
def test_error_at_key_1500_names_its_line(tmp_path, legacy, fmt, case):
    json_row, yaml_rows, fragment, at = ERRORS[case]
    rec = Recording(fmt, 1510)
    rec.rows[1500] = ("    " + json_row if fmt == "json" else yaml_rows).replace("T", repr(rec.t[1500]))
    path = rec.write(tmp_path)
    fast, old = both(legacy, load_animation, path)
    assert fast[0] == "error" and fast == old
    text = rec.text()
    key_start = text.index(rec.rows[1500])
    line, column = position(text, key_start, at[fmt == "yaml"])
    assert line in (rec.line(1500), rec.line(1500) + 1)
    assert fast[1].startswith(f"{path}:{line}:{column}: ") and fragment in fast[1], fast[1]


@pytest.mark.parametrize("fmt", ["json", "yaml"])
def test_syntax_error_at_key_1500(tmp_path, legacy, fmt):
    rec = Recording(fmt, 1510)
    rec.rows[1500] = rec.rows[1500].replace(", ", " ", 1) if fmt == "json" else rec.rows[1500].replace("pose:", "pose", 1)
    path = rec.write(tmp_path)
    fast, old = both(legacy, load_document, path)
    assert fast[0] == "error" and fast == old
    assert ("JSON syntax error" if fmt == "json" else "YAML syntax error") in fast[1]
    assert f":{rec.line(1500) + (fmt == 'yaml')}:" in fast[1]


def test_json_duplicates_report_the_first_in_the_file(tmp_path, legacy):
    cases = ['{"a": {"b": 1, "b": 2}, "a": 3}',       # inside a mapping, before a duplicate of the outer key
             '{"k": [1, {"x": {"y": 1, "y": 2}, "x": 0}]}',   # inside an item of a list
             '{"k": [{"x": 1}, {"x": 1, "x": 2}], "k": 0}',
             '{"k": [{"a": "x:y"}, {"b": 1, "b": 2}]}',       # a colon in a string, and a duplicate after it
             '{"k": [{"x": 1, "x": 2}], \n "z": }']           # a syntax error later wins, as it always did
    for i, text in enumerate(cases):
        path = tmp_path / f"d{i}.json"
        path.write_text(text)
        fast, old = both(legacy, document, path)
        assert fast[0] == "error" and fast == old, (text, fast, old)
    path = tmp_path / "ok.json"
    path.write_text('{"k": [{"a:b": "c:d", "e": [{"f": ":"}]}, {"a:b": 1}]}')   # colons in strings only
    fast, old = both(legacy, document, path)
    assert fast[0] == "ok" and fast == old


def test_json_that_yaml_could_not_read_is_read_as_json(tmp_path):
    """Valid JSON the old YAML reading refused: a key and its colon on different lines, a long key."""
    path = tmp_path / "a.json"
    path.write_text('{"a"\n  : [1,\n2], "' + "k" * 1100 + '": {"b": "\\ud83d\\ude00"}}')
    root = load_document(path)
    assert root.value == json.loads(path.read_text())
    assert root.mapping()["a"].sequence()[1].mark.line == 3


def test_json_with_line_breaks_yaml_counts_reads_as_before(tmp_path, legacy):
    """U+2028 and a lone CR count as line breaks for YAML: such files keep the old reading."""
    path = tmp_path / "a.json"
    path.write_text('{"name": "a\u2028b",\r "keyframes": [{"t": 0, "pose": {"x": "no"}}]}', newline="")
    fast, old = both(legacy, load_animation, path)
    assert fast == old and fast[1].startswith(f"{path}:3:")


# -- differential fuzzing ----------------------------------------------------------------------------------

json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=False, allow_infinity=False),
              st.text(st.characters(blacklist_categories=("Cs",)), max_size=6)),
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.text(max_size=3), children, max_size=4)),
    max_leaves=20)


@DIFF
@given(value=json_values, indent=st.sampled_from([None, 0, 2, "\t"]), ascii_only=st.booleans(),
       cut=st.one_of(st.none(), st.floats(0, 1)), extra=st.sampled_from(["", " ", ",", "}", "\n]", '"a"']))
def test_json_reader_matches_json_and_the_old_reading(tmp_path_factory, legacy, value, indent, ascii_only,
                                                      cut, extra):
    text = json.dumps(value, indent=indent, ensure_ascii=ascii_only)
    if cut is not None:
        text = text[:int(len(text) * cut)] + extra
    path = tmp_path_factory.mktemp("j") / "doc.json"
    path.write_text(text, encoding="utf-8")
    fast, old = both(legacy, document, path)
    try:
        expected = json.loads(text)
    except (ValueError, RecursionError):
        assert fast[0] == "error" and fast == old
        return
    if fast[0] == "ok" or old[0] == "ok":
        assert load_document(path).value == expected
    assert fast == old or "\\ud" in text.lower()    # surrogate-pair escapes: json's one character now


yaml_trees = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=False),
              st.sampled_from(["1e3", "0x1F", "012", "1:30", "2001-12-14", "~", "yes", "-.inf", "<<", "a b"]),
              st.text(max_size=5)),
    lambda children: st.one_of(st.lists(children, max_size=3),
                               st.dictionaries(st.text(max_size=3), children, max_size=3)),
    max_leaves=15)


@DIFF
@given(value=yaml_trees, flow=st.sampled_from([None, True, False]), cut=st.one_of(st.none(), st.floats(0, 1)),
       extra=st.sampled_from(["", "\n- x", ": y", "\n  &a [*a]", " #c", "\n\t", "\n? k\n: v", "{", "!!set {}"]))
@pytest.mark.skipif(not HAS_LIBYAML, reason="PyYAML without LibYAML 0.2.6+")
def test_libyaml_matches_pyyaml(value, flow, cut, extra):
    text = yaml.safe_dump(value, default_flow_style=flow, allow_unicode=True)
    if cut is not None:
        text = text[:int(len(text) * cut)] + extra
    try:
        c = ("ok", walk(Field(source._parse_yaml(text, "d.yaml"), source.Mark("d.yaml", 1, 1))))
    except UserError as e:
        c = ("error", str(e))
    try:
        pure = ("ok", walk(Field(source._parse_yaml(text, "d.yaml", use_libyaml=False),
                                 source.Mark("d.yaml", 1, 1))))
    except UserError as e:
        pure = ("error", str(e))
    assert c == pure


def test_parse_text_of_a_json_scalar_and_empty_containers():
    assert parse_text('  "x"  ', "a.json") == "x"
    assert parse_text("[]", "a.json") == [] and parse_text("{}", "a.json").mark.line == 1
    assert parse_text('{"a": [], "b": {}}', "a.json") == {"a": [], "b": {}}
