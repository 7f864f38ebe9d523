"""`check --fix -o FILE`: the animation retimed to pass, written as an edit of the original text.

Only the offending segments (between keys, beyond a velocity, acceleration or torque limit) get longer,
until the motion passes check; only the files' `t:` values change, so comments, methods, eases and layout
survive, in YAML and in JSON; nothing is overwritten without --force; a position beyond a limit is not a
matter of timing (exit 1, no file).
"""

from __future__ import annotations
from _cli import run

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from servotween.controller.document.bundled import bundled_path
from servotween.controller.document.animation import load_animation
from servotween.controller.document.writer import format_time, key_time_marks, rewrite_times

ARM = str(bundled_path("robots/arm.yaml"))

FAST_MIDDLE = """# A slow reach, one fast swing, a slow return: only the swing is too fast for the elbow.
name: swing
interpolation: pchip          # monotone between keys
keyframes:
  - t: 0
    pose: {elbow: 0}
    ease: in_out
  - t: 2.0                    # slow: 40°/s at most
    pose: {elbow: 60}
    ease: in_out
  - t: 2.5                    # fast: 120° in half a second
    pose: {elbow: -60}
    ease: {type: in_out, curve: sine}
  - t: 4.5
    pose: {elbow: 0}
    ease: in_out
"""


def changed_lines(before: str, after: str) -> list[tuple[str, str]]:
    a, b = before.splitlines(), after.splitlines()
    assert len(a) == len(b)
    return [(x, y) for x, y in zip(a, b) if x != y]


def only_times_differ(before: str, after: str) -> None:
    """Every changed line differs only in the number after `t:` (or `"t":`)."""
    number = r"[-+]?\d[\d.eE+-]*"
    for x, y in changed_lines(before, after):
        assert re.sub(rf'("?t"?:\s*){number}', r"\1#", x) == re.sub(rf'("?t"?:\s*){number}', r"\1#", y), (x, y)


def test_only_the_offending_segment_is_stretched_and_the_text_survives(tmp_path, capsys):
    src = tmp_path / "swing.yaml"
    src.write_text(FAST_MIDDLE)
    out = tmp_path / "fixed.yaml"
    code, text, _ = run(capsys, "check", src, "--robot", ARM)
    assert code == 1 and "elbow" in text
    code, text, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 0, text + err
    m = re.search(r"written: \S+ retimed, 1 of 3 segments slowed: 4\.500 s -> (\d+\.\d{3}) s \(\+(\d+\.\d{3}) s", text)
    assert m, text
    assert float(m.group(2)) == pytest.approx(float(m.group(1)) - 4.5, abs=1e-3)
    assert text.strip().splitlines()[-1].startswith(f"{out}: ok on arm")
    new = out.read_text()
    only_times_differ(FAST_MIDDLE, new)
    before = [k.t for k in load_animation(src).keyframes]
    after = [k.t for k in load_animation(out).keyframes]
    assert np.diff(after)[0] == pytest.approx(np.diff(before)[0], abs=1e-9)      # untouched
    assert np.diff(after)[2] == pytest.approx(np.diff(before)[2], abs=1e-9)      # untouched
    assert np.diff(after)[1] > np.diff(before)[1]                              # the fast swing, slowed
    assert run(capsys, "check", out, "--robot", ARM)[0] == 0
    assert "# fast: 120° in half a second" in new and "ease: {type: in_out, curve: sine}" in new


def test_a_json_file_is_retimed_in_place_and_stays_json(tmp_path, capsys):
    doc = {"name": "swing", "interpolation": "pchip",
           "keyframes": [{"t": 0, "pose": {"elbow": 0}, "ease": "in_out"},
                         {"t": 0.4, "pose": {"elbow": 90}, "ease": "in_out"},
                         {"t": 3.0, "pose": {"elbow": 0}, "ease": "in_out"}]}
    src = tmp_path / "swing.json"
    text = json.dumps(doc, indent=2)
    src.write_text(text)
    out = tmp_path / "fixed.json"
    code, _, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 0, err
    written = out.read_text()
    only_times_differ(text, written)
    fixed = json.loads(written)
    assert fixed["keyframes"][0]["t"] == 0 and fixed["keyframes"][1]["t"] > 0.4
    assert fixed["keyframes"][2]["t"] - fixed["keyframes"][1]["t"] == pytest.approx(2.6, abs=1e-9)
    assert run(capsys, "check", out, "--robot", ARM)[0] == 0


def test_an_existing_output_needs_force(tmp_path, capsys):
    src = tmp_path / "swing.yaml"
    src.write_text(FAST_MIDDLE)
    out = tmp_path / "fixed.yaml"
    out.write_text("precious\n")
    code, _, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 2 and "--force" in err and out.read_text() == "precious\n"
    code, _, _ = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out, "--force")
    assert code == 0 and out.read_text() != "precious\n"


def test_a_position_beyond_a_limit_is_not_retimed(tmp_path, capsys):
    src = tmp_path / "far.yaml"
    src.write_text("keyframes:\n  - {t: 0, pose: {elbow: 0}}\n  - {t: 0.1, pose: {elbow: 140}}\n")
    out = tmp_path / "fixed.yaml"
    code, text, _ = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 1 and not out.exists()
    assert "not retimed: 1 position limit exceeded, which no retiming can fix" in text


def test_an_animation_within_the_limits_is_written_unchanged(tmp_path, capsys):
    src = tmp_path / "slow.yaml"
    src.write_text("keyframes:\n  - {t: 0, pose: {base: 0}, ease: in_out}\n  - {t: 1, pose: {base: 10}, ease: in_out}\n")
    out = tmp_path / "fixed.yaml"
    code, text, _ = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 0 and "written unchanged" in text and out.read_text() == src.read_text()


@pytest.mark.parametrize("flags, message", [(["--fix"], "--fix needs -o FILE"),
                                            (["-o", "x.yaml"], "-o is for --fix")])
def test_fix_and_output_go_together(tmp_path, capsys, flags, message):
    src = tmp_path / "a.yaml"
    src.write_text(FAST_MIDDLE)
    code, _, err = run(capsys, "check", src, "--robot", ARM, *flags)
    assert code == 2 and message in err


# -------------------------------------------------------------------------------------------- writer

def test_rewrite_keeps_everything_but_the_times():
    text = ("# header\nkeyframes:   # list\n  - t: 1.0  # one\n    pose: {a: 1}\n"
            "  - {t: 2, pose: {a: 2}}\n  - \"t\": 3.5e0\n    pose: {a: 3}\nrotations:\n  r:\n"
            "    joints: [x, y, z]\n    order: ZYX\n    keys:\n      - {t: 2, quat: [1, 0, 0, 0]}\n")
    new = rewrite_times(text, "a.yaml", {1.0: 1.0, 2.0: 2.25, 3.5: 4.0})
    assert new == text.replace("{t: 2, pose", "{t: 2.25, pose").replace('"t": 3.5e0', '"t": 4') \
        .replace("{t: 2, quat", "{t: 2.25, quat")


def test_rewrite_finds_json_times_where_json_counts_lines():
    """In JSON, NEL, U+2028 and U+2029 inside a string are not line breaks, and a lone CR is one."""
    text = '{"name": "a\x85b\u2028c\u2029d",\r"keyframes": [{"t": 1, "pose": {"a": 1}},\r\n {"t": 2, "pose": {"a": 2}}]}'
    new = rewrite_times(text, "a.json", {1.0: 1.5, 2.0: 2.5})
    assert new == text.replace('"t": 1,', '"t": 1.5,').replace('"t": 2,', '"t": 2.5,')


def test_rewrite_refuses_what_it_cannot_edit_in_place():
    from servotween.controller.errors import UserError

    text = "keyframes:\n  - t: &one 1\n    pose: {a: 1}\n  - t: !!float 2\n    pose: {a: 2}\n"
    with pytest.raises(UserError, match=r"a.yaml:4:\d+: cannot rewrite this key time"):
        rewrite_times(text, "a.yaml", {2.0: 3.0})


_times = st.lists(st.floats(0.0, 1000.0, allow_nan=False), min_size=1, max_size=8, unique=True).map(sorted)
_style = st.sampled_from(["block", "flow", "json"])


@settings(max_examples=100, deadline=None)
@given(times=_times, shift=st.floats(0.001, 50.0), style=_style, comment=st.booleans())
def test_written_times_read_back_exactly_and_nothing_else_changes(times, shift, style, comment):
    if style == "json":
        text = json.dumps({"keyframes": [{"t": t, "pose": {"a": i}} for i, t in enumerate(times)]}, indent=1)
        name = "a.json"
    else:
        note = "  # a comment" if comment else ""
        lines = ["keyframes:"]
        for i, t in enumerate(times):
            if style == "block":
                lines += [f"  - t: {t!r}{note}", f"    pose: {{a: {i}}}"]
            else:
                lines += [f"  - {{t: {t!r}, pose: {{a: {i}}}}}{note}"]
        text = "\n".join(lines) + "\n"
        name = "a.yaml"
    mapping = {t: t + shift * (i + 1) for i, t in enumerate(times)}
    new = rewrite_times(text, name, mapping)
    read = [t for t, _ in key_time_marks(new, name)]
    assert read == [float(format_time(mapping[t])) for t in times]
    only_times_differ(text, new)
