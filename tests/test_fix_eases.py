"""A jump in velocity at a key: `check` names the ease that removes it, `check --fix` writes it.

Each of check's violation lines starts `FILE:LINE:` with the line of the key where the violating segment
starts. A jump in velocity at a key (a linear corner, two methods meeting, a slerp corner) names the one-line
edit on that key (`ease: in_out`, or per joint `ease: {elbow: in}`), and `--fix` adds it to the file's text
(comments and layout kept, YAML and JSON), extending an ease the key already has; the written file passes.
"""

from __future__ import annotations
from _cli import run

import json
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from servotween.controller.document.bundled import bundled_path
from servotween.controller.document.animation import Ease, load_animation, parse_animation_text
from servotween.controller.document.writer import rewrite_eases

ARM = str(bundled_path("robots/arm.yaml"))
HEAD = str(bundled_path("robots/head.yaml"))

CORNERS = """# A linear wave: corners at every inner key.
name: corners
interpolation: linear
keyframes:
  - t: 0
    pose: {base: 0, elbow: 0, gripper: 0}
  - t: 1.5                     # the first corner
    pose: {base: 30, elbow: 20, gripper: 30}
    interpolation: {gripper: step}
  - {t: 3, pose: {base: 0, elbow: 40}}
  - t: 4.5
    pose: {base: 0, elbow: 0, gripper: 30}
"""


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_violation_lines_name_the_key_and_the_ease_that_removes_the_jump(tmp_path, capsys):
    src = write(tmp_path, "corners.yaml", CORNERS)
    code, out, _ = run(capsys, "check", src, "--robot", ARM)
    assert code == 1
    lines = out.strip().splitlines()
    # At 1.5 s base turns (both sides move: in_out) and the gripper stops (a step follows: in); elbow goes
    # straight on. At 3 s elbow turns and base stops (it holds 0 to the end: in).
    assert lines[0] == (f"{src}:7: joint 'base': velocity jumps by -40 deg/s at t = 1.500 s (animation time) "
                        "(infinite acceleration; `ease: {base: in_out, gripper: in}` on this key removes it "
                        "(check --fix writes it), or only the safety filter can play it: --clamp)")
    assert lines[1].startswith(f"{src}:10: joint 'elbow': velocity jumps by -40 deg/s at t = 3.000 s")
    assert "`ease: {base: in, elbow: in_out}` on this key" in lines[1]
    assert lines[2].startswith(f"{src}:7: joint 'gripper': velocity jumps by -20 deg/s")


def test_fix_writes_the_eases_keeping_the_text_and_the_result_passes(tmp_path, capsys):
    src = write(tmp_path, "corners.yaml", CORNERS)
    out = tmp_path / "fixed.yaml"
    code, text, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 0, text + err
    assert text.splitlines()[-2].endswith(" eased at 2 keys (line 7: ease: {base: in_out, gripper: in}; line 10: "
                                          "ease: {base: in, elbow: in_out})"), text
    assert text.splitlines()[-1].startswith(f"{out}: ok on arm")
    written = out.read_text()
    assert written.splitlines() == CORNERS.splitlines()[:6] + [
        "  - t: 1.5                     # the first corner", "    ease: {base: in_out, gripper: in}",
        "    pose: {base: 30, elbow: 20, gripper: 30}", "    interpolation: {gripper: step}",
        "  - {t: 3, ease: {base: in, elbow: in_out}, pose: {base: 0, elbow: 40}}"] + CORNERS.splitlines()[10:]
    assert run(capsys, "check", out, "--robot", ARM)[0] == 0
    eased = load_animation(out)
    assert eased.keyframes[1].ease == {"base": Ease("in_out"), "gripper": Ease("in")}


def test_an_existing_ease_is_extended_per_joint(tmp_path, capsys):
    src = write(tmp_path, "a.yaml", """interpolation: linear
keyframes:
  - {t: 0, pose: {base: 0, elbow: 0}}
  - t: 2
    pose: {base: 30, elbow: 40}
    ease: {type: in, curve: sine}
  - {t: 4, pose: {base: 0, elbow: 0}}
""")
    out = tmp_path / "fixed.yaml"
    code, text, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 0, text + err
    assert "    ease: {type: in_out, curve: sine}\n" in out.read_text()


def test_only_the_joints_that_jump_are_eased(tmp_path, capsys):
    # elbow arrives at the key at 2 s on a line and leaves on pchip's slope there; base is smooth (pchip)
    src = write(tmp_path, "a.yaml", """keyframes:
  - {t: 0, pose: {base: 0, elbow: 0}, interpolation: {elbow: linear}}
  - {t: 2, pose: {base: 30, elbow: 20}}
  - {t: 4, pose: {base: 0, elbow: 60}}
""")
    out = tmp_path / "fixed.yaml"
    code, text, err = run(capsys, "check", src, "--robot", ARM)
    assert code == 1 and f"{src}:3: joint 'elbow': velocity jumps" in text and "`ease: {elbow: in_out}`" in text
    code, text, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", out)
    assert code == 0, text + err
    assert "  - {t: 2, ease: {elbow: in_out}, pose: {base: 30, elbow: 20}}\n" in out.read_text()


def test_a_json_file_gets_json_eases(tmp_path, capsys):
    doc = {"interpolation": "linear", "keyframes": [{"t": 0, "pose": {"base": 0}},
                                                   {"t": 2, "pose": {"base": 30}},
                                                   {"t": 4, "pose": {"base": 0}}]}
    text = json.dumps(doc, indent=2)
    src = write(tmp_path, "a.json", text)
    code, out, _ = run(capsys, "check", src, "--robot", ARM)
    assert code == 1 and f"{src}:10: " in out and '`"ease": "in_out"` on this key' in out
    fixed = tmp_path / "fixed.json"
    code, out, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", fixed)
    assert code == 0, out + err
    written = json.loads(fixed.read_text())
    assert written["keyframes"][1] == {"t": 2, "ease": "in_out", "pose": {"base": 30}}
    assert fixed.read_text().replace(', "ease": "in_out"', "") == text


def test_a_slerp_corner_is_eased_on_its_rotation_key(tmp_path, capsys):
    src = write(tmp_path, "look.yaml", """# robot: head
rotations:
  head:
    joints: [neck_yaw, neck_pitch, neck_roll]
    order: ZYX
    keys:
      - {t: 0, euler: [0, 0, 0]}
      - {t: 1.5, euler: [40, 10, 0]}
      - {t: 3, euler: [-30, 0, 0]}
""")
    code, out, _ = run(capsys, "check", src, "--robot", HEAD)
    assert code == 1 and f"{src}:8: joint 'neck_yaw': velocity jumps" in out and "`ease: in_out`" in out
    fixed = tmp_path / "fixed.yaml"
    code, out, err = run(capsys, "check", src, "--robot", HEAD, "--fix", "-o", fixed)
    assert code == 0, out + err
    assert "      - {t: 1.5, ease: in_out, euler: [40, 10, 0]}\n" in fixed.read_text()


def test_what_an_ease_cannot_fix_is_still_reported(tmp_path, capsys):
    src = bundled_path("animations/violation_demo.yaml")
    fixed = tmp_path / "fixed.yaml"
    code, out, err = run(capsys, "check", src, "--robot", ARM, "--fix", "-o", fixed)
    assert code == 1
    rest = [line for line in out.splitlines() if re.match(rf"{re.escape(str(fixed))}:\d+: ", line)]
    assert len(rest) == 1 and rest[0].startswith(f"{fixed}:16: joint 'gripper': position jumps by 45 deg")
    assert "only --clamp plays it" in err


# ------------------------------------------------------------------------------------ FILE:LINE

def test_every_violation_line_names_the_key_where_its_segment_starts(tmp_path, capsys):
    src = write(tmp_path, "fast.yaml", """interpolation: pchip
keyframes:
  - {t: 0, pose: {elbow: 0}}
  - {t: 1, pose: {elbow: 120}}
  - {t: 1.3, pose: {elbow: -120}}
  - {t: 3, pose: {elbow: 0}}
""")
    code, out, _ = run(capsys, "check", src, "--robot", ARM, "--loop", "2")
    assert code == 1
    lines = out.strip().splitlines()[:-1]
    assert lines and all(re.match(rf"{re.escape(str(src))}:\d+: joint 'elbow': ", line) for line in lines), lines
    velocity = next(line for line in lines if "velocity reaches" in line and "loop join" not in line)
    assert velocity.startswith(f"{src}:4: ")                # the fast swing, from the key at 1 s
    code, _, err = run(capsys, "play", src, "--fast")
    assert code == 1 and f"{src}:4: joint 'elbow': " in err


# ------------------------------------------------------------------------------------ the writer

def test_rewrite_eases_adds_or_replaces_one_value_and_nothing_else():
    text = """keyframes:
  - t: 0   # start
    pose: {a: 0}
  - t: 1
    ease: in
    pose: {a: 1}
  - pose:
      a: 2
    t: 2
    ease:
      type: out
      curve: sine
"""
    new = rewrite_eases(text, "a.yaml", {("keyframes", 0): "out", ("keyframes", 1): "{a: in_out}",
                                         ("keyframes", 2): "{type: in_out, curve: sine}"})
    assert new == """keyframes:
  - t: 0   # start
    ease: out
    pose: {a: 0}
  - t: 1
    ease: {a: in_out}
    pose: {a: 1}
  - pose:
      a: 2
    t: 2
    ease: {type: in_out, curve: sine}
"""


def test_rewrite_eases_refuses_to_drop_a_comment():
    text = "keyframes:\n  - t: 0\n    pose: {a: 0}\n    ease:\n      type: in   # slow\n"
    with pytest.raises(Exception, match=r":5:7: cannot rewrite this ease in place \(a comment"):
        rewrite_eases(text, "a.yaml", {("keyframes", 0): "in_out"})


@settings(max_examples=60, deadline=None)
@given(style=st.sampled_from(["block", "flow", "json"]), crlf=st.booleans(),
       eases=st.lists(st.sampled_from([None, "in", "out", "in_out", "{a: in}", "{type: out, curve: quad}"]),
                      min_size=1, max_size=5))
def test_written_eases_read_back_and_nothing_else_changes(style, crlf, eases):
    keys = []
    for i in range(len(eases)):
        if style == "block":
            keys.append(f"  - t: {i}    # key {i}\n    pose: {{a: {i}, b: {-i}}}\n")
        elif style == "flow":
            keys.append(f"  - {{t: {i}, pose: {{a: {i}, b: {-i}}}}}\n")
        else:
            keys.append(f'    {{"t": {i}, "pose": {{"a": {i}, "b": {-i}}}}}' + ("," if i < len(eases) - 1 else "") + "\n")
    name = "a.json" if style == "json" else "a.yaml"
    text = ('{"keyframes": [\n' + "".join(keys) + "]}\n") if style == "json" else "keyframes:\n" + "".join(keys)
    if crlf:
        text = text.replace("\n", "\r\n")
    as_json = {"in": '"in"', "out": '"out"', "in_out": '"in_out"', "{a: in}": '{"a": "in"}',
               "{type: out, curve: quad}": '{"type": "out", "curve": "quad"}'}
    edits = {("keyframes", i): (as_json[e] if style == "json" else e) for i, e in enumerate(eases) if e}
    new = rewrite_eases(text, name, edits)
    anim = parse_animation_text(new, name)
    expected = {None: {}, "in": {"a": Ease("in"), "b": Ease("in")}, "out": {"a": Ease("out"), "b": Ease("out")},
                "in_out": {"a": Ease("in_out"), "b": Ease("in_out")}, "{a: in}": {"a": Ease("in")},
                "{type: out, curve: quad}": {"a": Ease("out", "quad"), "b": Ease("out", "quad")}}
    assert [k.ease for k in anim.keyframes] == [expected[e] for e in eases]
    assert [(k.t, k.pose) for k in anim.keyframes] == [(float(i), {"a": i, "b": -i}) for i in range(len(eases))]
    # only whole entries were added: removing them gives the text back
    stripped = re.sub(r'(\r?\n *"?ease"?: [^\r\n]*|, "?ease"?: (\{[^}]*\}|"?\w+"?))', "", new)
    assert stripped == text
