"""Editing an animation file in place (controller/document/edits/animation.py): each edit changes only what it edits —
the text around it (comments, quoting, flow or block style, blank lines) stays byte for byte — and the result
loads with the project's loader and holds the edited value, in YAML block style, YAML flow style and JSON."""

from __future__ import annotations

import difflib

import pytest

from servotween.controller.document.animation import Ease, parse_animation_text
from servotween.controller.document.edits.animation import (add_key, delete_key, insert_item, remove, set_anticipate, set_ease,
                                                 set_interpolation, set_key_time, set_pose_value, set_tangent)
from servotween.controller.errors import UserError

BLOCK = """\
# A wave, written by hand.
name: wave
units: deg
keyframes:
  - t: 0.0          # start
    pose: {base: 0, shoulder: 10, elbow: -20}

  - t: 1.5
    pose:
      base: 45      # the turn
      shoulder: 20
    ease: in_out
  # the return
  - t: 3.0
    pose: {base: 0, shoulder: 30, elbow: 10}
    interpolation: {elbow: linear}
    tangent: {shoulder: 0}
"""

FLOW = """\
name: flow   # one line per key
keyframes:
  - {t: 0, pose: {base: 0, elbow: 5}}     # rest
  - {t: 1, pose: {base: 30, elbow: 15}, ease: in}
  - {t: 2, pose: {base: 0, elbow: 5}}
"""

JSON = """\
{
  "name": "pick",
  "units": "rad",
  "keyframes": [
    {"t": 0.0, "pose": {"base": 0.0, "elbow": 0.0}},
    {"t": 1.0, "pose": {"base": 0.5, "elbow": -0.9}, "ease": "in_out"},
    {"t": 2.0, "pose": {"base": 0.0, "elbow": 0.0}}
  ]
}
"""


def changed_lines(old: str, new: str) -> list[str]:
    """The lines of ``new`` that are not in ``old`` (``+``) and of ``old`` that are gone (``-``)."""
    return [d for d in difflib.ndiff(old.splitlines(), new.splitlines()) if d[:1] in "+-"]


def load(text: str, name: str = "wave.yaml"):
    return parse_animation_text(text, name)


# -- pose values and times -----------------------------------------------------------------------------------

@pytest.mark.parametrize("text, name, index, joint, before, after", [
    (BLOCK, "a.yaml", 0, "shoulder", "    pose: {base: 0, shoulder: 10, elbow: -20}",
     "    pose: {base: 0, shoulder: 12.5, elbow: -20}"),
    (BLOCK, "a.yaml", 1, "base", "      base: 45      # the turn", "      base: 12.5      # the turn"),
    (FLOW, "a.yaml", 1, "elbow", "  - {t: 1, pose: {base: 30, elbow: 15}, ease: in}",
     "  - {t: 1, pose: {base: 30, elbow: 12.5}, ease: in}"),
    (JSON, "a.json", 1, "elbow", '    {"t": 1.0, "pose": {"base": 0.5, "elbow": -0.9}, "ease": "in_out"},',
     '    {"t": 1.0, "pose": {"base": 0.5, "elbow": 12.5}, "ease": "in_out"},'),
])
def test_a_pose_value_changes_that_number_only(text, name, index, joint, before, after):
    new = set_pose_value(text, name, index, joint, 12.5)
    assert changed_lines(text, new) == [f"- {before}", f"+ {after}"]
    assert load(new, name).keyframes[index].pose[joint] == 12.5


def test_a_key_time_changes_that_number_and_keeps_its_comment():
    new = set_key_time(BLOCK, "a.yaml", 0, 0.25)
    assert changed_lines(BLOCK, new) == ["-   - t: 0.0          # start", "+   - t: 0.25          # start"]
    assert load(new).keyframes[0].t == 0.25


# -- eases, methods, tangents, anticipation -----------------------------------------------------------------

def test_an_ease_for_one_joint_of_a_key_keeps_the_others_eases():
    new = set_ease(BLOCK, "a.yaml", 1, "base", "out")
    assert changed_lines(BLOCK, new) == ["-     ease: in_out", "+     ease: {base: out, shoulder: in_out}"]
    anim = load(new)
    assert anim.keyframes[1].ease == {"base": Ease("out"), "shoulder": Ease("in_out")}
    back = set_ease(new, "a.yaml", 1, "base", "in_out")       # the same for every joint: one ease again
    assert changed_lines(BLOCK, back) == []


def test_an_ease_is_added_after_the_keys_last_entry_and_removed_with_its_line():
    new = set_ease(BLOCK, "a.yaml", 0, "elbow", {"type": "in", "curve": "sine"})
    assert changed_lines(BLOCK, new) == ["+     ease: {elbow: {type: in, curve: sine}}"]
    assert load(new).keyframes[0].ease == {"elbow": Ease("in", "sine")}
    assert set_ease(new, "a.yaml", 0, "elbow", None) == BLOCK
    gone = set_ease(BLOCK, "a.yaml", 1, "base", None)
    gone = set_ease(gone, "a.yaml", 1, "shoulder", None)
    assert changed_lines(BLOCK, gone) == ["-     ease: in_out"]


def test_flow_and_json_keys_take_an_ease_as_one_more_entry():
    new = set_ease(FLOW, "a.yaml", 0, "base", "in_out")
    assert changed_lines(FLOW, new) == ["-   - {t: 0, pose: {base: 0, elbow: 5}}     # rest",
                                        "+   - {t: 0, pose: {base: 0, elbow: 5}, ease: {base: in_out}}     # rest"]
    new = set_ease(JSON, "a.json", 0, "base", "in")
    assert '{"t": 0.0, "pose": {"base": 0.0, "elbow": 0.0}, "ease": {"base": "in"}},' in new
    assert load(new, "a.json").keyframes[0].ease == {"base": Ease("in")}


def test_a_method_for_one_joint_and_for_every_joint():
    new = set_interpolation(BLOCK, "a.yaml", 2, "elbow", {"method": "cardinal", "tension": 0.5})
    assert changed_lines(BLOCK, new) == ["-     interpolation: {elbow: linear}",
                                         "+     interpolation: {elbow: {method: cardinal, tension: 0.5}}"]
    assert load(new).keyframes[2].interpolation["elbow"].options["tension"] == 0.5
    every = BLOCK
    for joint in ("base", "shoulder", "elbow"):
        every = set_interpolation(every, "a.yaml", 2, joint, "linear")
    assert changed_lines(BLOCK, every) == ["-     interpolation: {elbow: linear}", "+     interpolation: linear"]
    cleared = set_interpolation(BLOCK, "a.yaml", 2, "elbow", None)
    assert changed_lines(BLOCK, cleared) == ["-     interpolation: {elbow: linear}"]


def test_tangents_single_broken_and_removed():
    new = set_tangent(BLOCK, "a.yaml", 2, "shoulder", [10, -5])
    assert changed_lines(BLOCK, new) == ["-     tangent: {shoulder: 0}", "+     tangent: {shoulder: [10, -5]}"]
    assert load(new).keyframes[2].tangent == {"shoulder": (10.0, -5.0)}
    new = set_tangent(new, "a.yaml", 2, "base", 3)
    assert "    tangent: {shoulder: [10, -5], base: 3}" in new
    new = set_tangent(new, "a.yaml", 2, "shoulder", None)
    assert "    tangent: {base: 3}" in new
    assert set_tangent(set_tangent(new, "a.yaml", 2, "base", None), "a.yaml", 2, "base", None) == \
        BLOCK.replace("    tangent: {shoulder: 0}\n", "")


def test_anticipation_is_one_entry():
    new = set_anticipate(BLOCK, "a.yaml", 0, {"amount": 0.2, "time": 0.3})
    assert changed_lines(BLOCK, new) == ["+     anticipate: {amount: 0.2, time: 0.3}"]
    anim = load(new)
    assert (anim.keyframes[0].anticipate.amount, anim.keyframes[0].anticipate.time) == (0.2, 0.3)
    again = set_anticipate(new, "a.yaml", 0, {"amount": 0.5, "time": 0.3})
    assert changed_lines(new, again) == ["-     anticipate: {amount: 0.2, time: 0.3}",
                                         "+     anticipate: {amount: 0.5, time: 0.3}"]
    assert set_anticipate(again, "a.yaml", 0, None) == BLOCK


# -- adding and deleting keys ---------------------------------------------------------------------------------

def test_a_key_at_a_new_time_is_a_new_keyframe_written_like_its_neighbour():
    new, index = add_key(BLOCK, "a.yaml", "elbow", 2.25, -5)
    assert index == 2
    assert changed_lines(BLOCK, new) == ["+   - t: 2.25", "+     pose: {elbow: -5}"]
    anim = load(new)
    assert [k.t for k in anim.keyframes] == [0.0, 1.5, 2.25, 3.0]
    assert "  # the return\n  - t: 3.0" in new                    # the comment stays with its key
    last, index = add_key(BLOCK, "a.yaml", "base", 4, 1)
    assert index == 3 and last.endswith("    tangent: {shoulder: 0}\n  - t: 4\n    pose: {base: 1}\n")
    flow, _ = add_key(FLOW, "a.yaml", "base", 0.5, 12)
    assert changed_lines(FLOW, flow) == ["+   - {t: 0.5, pose: {base: 12}}"]
    js, _ = add_key(JSON, "a.json", "elbow", 3, 0.25)
    assert js.endswith('{"t": 2.0, "pose": {"base": 0.0, "elbow": 0.0}},\n    {"t": 3, "pose": {"elbow": 0.25}}\n'
                       '  ]\n}\n')
    assert [k.t for k in load(js, "a.json").keyframes] == [0.0, 1.0, 2.0, 3.0]


def test_a_key_at_an_existing_time_joins_that_keyframes_pose():
    new, index = add_key(BLOCK, "a.yaml", "elbow", 1.5, 7)
    assert index == 1
    assert changed_lines(BLOCK, new) == ["+       elbow: 7"]
    assert load(new).keyframes[1].pose == {"base": 45, "shoulder": 20, "elbow": 7}


def test_deleting_a_joints_key_removes_it_and_what_the_key_says_of_it():
    new = delete_key(BLOCK, "a.yaml", 2, "elbow")
    assert changed_lines(BLOCK, new) == ["-     pose: {base: 0, shoulder: 30, elbow: 10}", "+     pose: {base: 0, shoulder: 30}",
                                         "-     interpolation: {elbow: linear}"]
    load(new)
    new = delete_key(BLOCK, "a.yaml", 1, "base")
    assert changed_lines(BLOCK, new) == ["-       base: 45      # the turn"]
    assert load(new).keyframes[1].pose == {"shoulder": 20}


def test_deleting_a_keyframes_last_joint_deletes_the_keyframe():
    one, _ = add_key(BLOCK, "a.yaml", "elbow", 2.25, -5)
    assert delete_key(one, "a.yaml", 2, "elbow") == BLOCK
    flow, _ = add_key(FLOW, "a.yaml", "base", 0.5, 12)
    assert delete_key(flow, "a.yaml", 1, "base") == FLOW
    js, _ = add_key(JSON, "a.json", "elbow", 3, 0.25)
    assert delete_key(js, "a.json", 3, "elbow") == JSON
    first = remove(JSON, "a.json", ("keyframes", 0))
    assert [k.t for k in load(first, "a.json").keyframes] == [1.0, 2.0]
    assert '"keyframes": [\n    {"t": 1.0,' in first


def test_the_first_entry_of_a_block_item_can_go_the_next_moves_up():
    text = "keyframes:\n  - t: 0\n    pose: {a: 1}\n  - t: 1\n    pose: {a: 2}\n"
    assert remove(text, "a.yaml", ("keyframes", 0, "t")) == "keyframes:\n  - pose: {a: 1}\n  - t: 1\n    pose: {a: 2}\n"
    assert insert_item(text, "a.yaml", ("keyframes",), 1, {"t": 0.5, "pose": {"a": 3}}) == \
        "keyframes:\n  - t: 0\n    pose: {a: 1}\n  - t: 0.5\n    pose: {a: 3}\n  - t: 1\n    pose: {a: 2}\n"


# -- what cannot be edited in place ---------------------------------------------------------------------------

def test_a_value_through_an_alias_is_refused_at_its_line_and_nothing_changes():
    text = "base: &b {base: 1}\nkeyframes:\n  - t: 0\n    pose: *b\n  - t: 1\n    pose: {base: 2}\n"
    with pytest.raises(UserError, match=r"a\.yaml:1:.*cannot edit keyframes\.0\.pose\.base in place"):
        set_pose_value(text, "a.yaml", 0, "base", 5)


def test_a_block_value_with_a_comment_inside_is_refused():
    text = "keyframes:\n  - t: 0\n    pose: {a: 1}\n    ease:\n      a: in   # soft\n  - t: 1\n    pose: {a: 2}\n"
    with pytest.raises(UserError, match=r"a\.yaml:5:.*a comment is written inside it"):
        set_ease(text, "a.yaml", 0, "a", "out")


def test_crlf_files_stay_crlf():
    text = BLOCK.replace("\n", "\r\n")
    new, _ = add_key(text, "a.yaml", "elbow", 2.25, -5)
    assert "\r\n  - t: 2.25\r\n    pose: {elbow: -5}\r\n" in new and "\n" not in new.replace("\r\n", "")
