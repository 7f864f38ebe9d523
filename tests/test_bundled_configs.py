"""Bundled robot configs are read-only templates: `servotween config` lists them and writes an editable copy;
an animation may name its robot (`robot:`); play, check and preview choose the robot the same way (--robot,
else the file's robot:, else the arm for play and check); identify --write and live tuning leave a bundled
config alone and say how to take a copy; no message shows the installed path of a bundled file."""

from __future__ import annotations
from _cli import one_line, run

import json
import re

import pytest
import yaml

from servotween.controller.document.bundled import bundled_path, bundled_robots
from servotween.controller.document.animation import load_animation
from servotween.controller.document.bundled import roots
from servotween.controller.document.config import load_robot_config

NOD = "keyframes:\n  - {t: 0, pose: {neck_pitch: 0}}\n  - {t: 1, pose: {neck_pitch: 10}, ease: in_out}\n"
TYPO = "keyframes:\n  - {t: 0, pose: {base: 0}, ease: in_out}\n  - {t: 2, pose: {base: 1000}, ease: in_out}\n"
"""A 1000° typo for 100°: beyond the arm's base limit (±170°)."""


def no_installed_path(text: str) -> None:
    for root in roots():
        assert str(root) not in text and str(root.resolve()) not in text, text
    assert "site-packages" not in text, text


# -- servotween config ------------------------------------------------------------------------------------

def test_config_without_a_name_lists_the_bundled_robots(capsys):
    code, out, err = run(capsys, "config")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == "bundled robots (read-only templates):"
    assert lines[1].split()[0] == "arm" and "6 joints: base, shoulder" in lines[1] and "(the default)" in lines[1]
    assert lines[2].split()[0] == "head" and "neck_yaw" in lines[2]
    assert "servotween config NAME -o FILE" in lines[-1]


def test_config_of_an_unknown_name_is_one_line_with_the_list(capsys, tmp_path):
    code, out, err = run(capsys, "config", "amr", "-o", tmp_path / "x.yaml")
    assert code == 2 and out == "" and not (tmp_path / "x.yaml").exists()
    assert one_line(err) == ("servotween: config: no bundled robot 'amr' (did you mean 'arm'?); bundled robots: "
                             "arm, head")
    code, _, err = run(capsys, "config", "-o", tmp_path / "x.yaml")
    assert code == 2 and "needs the bundled robot to copy" in one_line(err)


def test_config_writes_an_editable_copy_with_the_templates_text(capsys, tmp_path):
    copy = tmp_path / "my_arm.yaml"
    code, out, err = run(capsys, "config", "arm", "-o", copy)
    assert code == 0 and err == ""
    assert one_line(out) == (f"wrote {copy}: an editable copy of robot 'arm' (bundled); use it with --robot {copy} "
                             "(live tuning watches it while playing)")
    first, rest = copy.read_text().split("\n", 1)
    assert first.startswith("# An editable copy of servotween's bundled robot 'arm' (servotween ")
    assert first.endswith("written by `servotween config arm`.")
    assert rest == bundled_path("robots/arm.yaml").read_text()         # comments and layout kept
    mine, template = load_robot_config(copy), load_robot_config(bundled_path("robots/arm.yaml"))
    assert mine.joints == template.joints and mine.sim == template.sim
    # never overwritten without --force; standard output without -o
    copy.write_text(copy.read_text() + "# my edit\n")
    code, _, err = run(capsys, "config", "arm", "-o", copy)
    assert code == 2 and "pass --force" in one_line(err) and copy.read_text().endswith("# my edit\n")
    code, out, _ = run(capsys, "config", "arm")
    assert code == 0 and out == first + "\n" + rest
    assert run(capsys, "config", "arm", "-o", copy, "--force")[0] == 0 and "# my edit" not in copy.read_text()


@pytest.mark.parametrize("name", bundled_robots())
def test_a_copy_works_from_anywhere(capsys, tmp_path, name):
    folder = tmp_path / "elsewhere" / "deeper"
    folder.mkdir(parents=True)
    copy = folder / f"my_{name}.yaml"
    assert run(capsys, "config", name, "-o", copy)[0] == 0
    anim = tmp_path / "a.yaml"
    joint = load_robot_config(copy).joint_names[0]
    anim.write_text(f"keyframes:\n  - {{t: 0, pose: {{{joint}: 0}}}}\n  - {{t: 1, pose: {{{joint}: 5}}, "
                    "ease: in_out}\n")
    code, out, _ = run(capsys, "check", anim, "--robot", copy)
    assert code == 0 and f"ok on {name} (" in out and "torque checked" in out      # the same MJCF twin


# -- the robot a command uses ---------------------------------------------------------------------------

def test_check_defaults_to_the_robot_play_uses(capsys, tmp_path):
    typo = tmp_path / "typo.yaml"
    typo.write_text(TYPO)
    code, out, _ = run(capsys, "check", typo)
    assert code == 1 and "joint 'base': position reaches 1000 deg" in out and "on arm (" in out
    code, _, err = run(capsys, "play", typo, "--fast")
    assert code == 1 and "position reaches 1000 deg" in err
    code, out, _ = run(capsys, "check", typo, "--robot", "none")                 # the file alone
    assert code == 0 and out.startswith(f"{typo}: ok: 1 joint, 2.000 s")
    fast = tmp_path / "fast.yaml"
    fast.write_text("keyframes:\n  - {t: 0, pose: {base: 0}, ease: in_out}\n  - {t: 0.4, pose: {base: 120}, "
                    "ease: in_out}\n")
    code, out, _ = run(capsys, "check", fast, "--fix", "-o", tmp_path / "fixed.yaml")   # no --robot needed
    assert code == 0 and (tmp_path / "fixed.yaml").exists() and "retimed" in out
    code, _, err = run(capsys, "check", fast, "--robot", "none", "--fix", "-o", tmp_path / "f2.yaml")
    assert code == 2 and "not --robot none" in one_line(err)
    code, _, err = run(capsys, "play", fast, "--robot", "none", "--fast")
    assert code == 2 and one_line(err) == ("servotween: --robot none: only for check and preview (the file alone); "
                                           "play needs a robot: a config file or a bundled robot")


def test_an_animation_names_its_robot_by_name_or_relative_path(capsys, tmp_path):
    nod = tmp_path / "nod.yaml"
    nod.write_text("robot: head\n" + NOD)
    assert load_animation(nod).robot.text == "head"
    code, out, _ = run(capsys, "check", nod)
    assert code == 0 and "ok on head (" in out
    code, out, err = run(capsys, "play", nod, "--fast")
    assert code == 0 and "playing nod" in out and err == ""
    code, _, err = run(capsys, "check", nod, "--robot", "arm")                  # the flag wins
    assert code == 2 and "robot 'arm' (bundled) has no joint 'neck_pitch'" in one_line(err)
    # a path relative to the animation file (not to the working directory), in JSON too
    (tmp_path / "robots").mkdir()
    assert run(capsys, "config", "head", "-o", tmp_path / "robots" / "neck.yaml")[0] == 0
    config = tmp_path / "robots" / "neck.yaml"
    config.write_text(config.read_text().replace("name: head", "name: my_head", 1))
    doc = yaml.safe_load(NOD)
    (tmp_path / "nod.json").write_text(json.dumps({"robot": "robots/neck.yaml", **doc}))
    code, out, _ = run(capsys, "check", tmp_path / "nod.json")
    assert code == 0 and "ok on my_head (" in out
    code, out, _ = run(capsys, "preview", tmp_path / "nod.json", "-o", tmp_path / "nod.png")
    assert code == 0 and "on my_head (deg): within limits" in out              # preview draws it on that robot
    code, out, _ = run(capsys, "preview", tmp_path / "nod.json", "-o", tmp_path / "n2.png", "--robot", "none")
    assert code == 0 and "no robot: no limits" in out


def test_preview_draws_no_robot_unless_asked_or_named(capsys, tmp_path):
    plain = tmp_path / "plain.yaml"
    plain.write_text(TYPO)
    code, out, _ = run(capsys, "preview", plain, "-o", tmp_path / "p.png")
    assert code == 0 and "no robot: no limits" in out
    code, out, _ = run(capsys, "preview", plain, "-o", tmp_path / "q.png", "--robot", "arm")
    assert code == 0 and "on arm (deg): 4 limit violations" in out       # position, velocity, …


@pytest.mark.parametrize("text, message", [
    ("robot: 5", "1:8: robot: expected a bundled robot's name or a robot config file's path (relative to this "
                 "file), got 5"),
    ("robot: [arm]", "1:8: robot: expected a bundled robot's name"),
    ("robot: haed", "1:8: robot: 'haed': no such file next to this animation, and not a bundled robot (did you "
                    "mean 'head'?); bundled robots: arm, head"),
    ("robot: robots/nowhere.yaml", "1:8: robot: no such file: robots/nowhere.yaml (a path is relative to this "
                                   "file's folder); expected a robot config file or a bundled robot: arm, head"),
])
def test_a_bad_robot_field_is_a_located_one_line_error(capsys, tmp_path, text, message):
    anim = tmp_path / "bad.yaml"
    anim.write_text(text + "\n" + NOD)
    for argv in (["check", anim], ["play", anim, "--fast"], ["bake", anim]):
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == ""
        assert one_line(err) == f"servotween: {anim}:{message}" or one_line(err).startswith(
            f"servotween: {anim}:{message}")


# -- read-only templates ----------------------------------------------------------------------------------

def test_identify_write_refuses_a_bundled_config_before_anything_moves(capsys):
    code, out, err = run(capsys, "identify", "--fast", "--write")
    assert code == 2 and out == ""
    assert one_line(err) == ("servotween: identify --write: robot 'arm' (bundled) is a read-only template; to store "
                             "the result, `servotween config arm -o my_arm.yaml`, then --robot my_arm.yaml")
    code, _, err = run(capsys, "identify", "--robot", "head", "--fast", "--write")
    assert code == 2 and "`servotween config head -o my_head.yaml`, then --robot my_head.yaml" in one_line(err)


def test_play_on_a_bundled_config_says_it_is_not_watched(capsys, tmp_path, monkeypatch):
    from servotween.controller.document import watch

    watched: list[list[str]] = []
    original = watch.DocumentWatch.__init__

    def spy(self, loaders, *a, **k):
        watched.append(sorted(loaders))
        original(self, loaders, *a, **k)

    monkeypatch.setattr(watch.DocumentWatch, "__init__", spy)
    nod = tmp_path / "nod.yaml"
    nod.write_text(NOD)
    code, out, _ = run(capsys, "play", nod, "--robot", "head", "--fast")    # lock-step: nothing to watch for
    assert code == 0 and watched == [] and "live tuning" not in out
    code, out, err = run(capsys, "play", nod, "--robot", "head")            # real time: the animation only
    assert code == 0 and watched == [["animation"]]
    assert (f"live tuning: watching {nod}; robot 'head' (bundled) is a read-only template, not watched: to tune it "
            "live, `servotween config head -o my_head.yaml`, then --robot my_head.yaml") in err.splitlines()
    no_installed_path(out + err)
    copy = tmp_path / "my_head.yaml"
    assert run(capsys, "config", "head", "-o", copy)[0] == 0
    code, out, _ = run(capsys, "play", nod, "--robot", copy)
    assert code == 0 and watched[-1] == ["animation", "config"] and "read-only" not in out


def test_messages_name_a_bundled_file_never_by_its_installed_path(capsys, tmp_path):
    nod = tmp_path / "nod.yaml"
    nod.write_text(NOD)
    # an error at a bundled config's line: named `head.yaml (bundled)`
    code, _, err = run(capsys, "play", nod, "--robot", "head", "--port", "loop://", "--video", tmp_path / "v.gif")
    assert code == 2
    assert one_line(err).startswith("servotween: head.yaml (bundled):") and "only for a simulated robot" in err
    # the demo beyond the limits at speed 3: check's lines name the bundled demo
    code, _, err = run(capsys, "demo", "--fast", "--speed", "3")
    assert code == 1 and re.search(r"demo\.yaml \(bundled\):\d+: joint '", err)
    no_installed_path(err)
    # identify without --write on a bundled config: where to add the result
    code, out, _ = run(capsys, "identify", "--robot", "head", "--fast")
    assert code == 0 and "robot 'head' (bundled) is a read-only template: add each joint's `lead` to a copy" in out
    no_installed_path(out)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_check_fix_elsewhere_keeps_naming_the_same_robot(capsys, tmp_path, suffix):
    (tmp_path / "a" / "robots").mkdir(parents=True)
    (tmp_path / "b").mkdir()
    config = tmp_path / "a" / "robots" / "neck.yaml"
    assert run(capsys, "config", "head", "-o", config)[0] == 0
    keys = [{"t": 0, "pose": {"neck_pitch": 0}, "ease": "in_out"}, {"t": 0.2, "pose": {"neck_pitch": 30},
                                                                      "ease": "in_out"}]
    anim = tmp_path / "a" / f"nod{suffix}"
    if suffix == ".json":
        anim.write_text(json.dumps({"robot": "robots/neck.yaml", "keyframes": keys}, indent=1))
    else:
        anim.write_text("robot: robots/neck.yaml   # my neck\n" + yaml.safe_dump({"keyframes": keys}))
    for out in (tmp_path / "a" / f"fixed{suffix}", tmp_path / "b" / f"fixed{suffix}"):
        code, text, err = run(capsys, "check", anim, "--fix", "-o", out)
        assert code == 0 and "retimed" in text, text + err
        fixed = load_animation(out)
        assert fixed.robot.path.resolve() == config.resolve()
        expected = "robots/neck.yaml" if out.parent == anim.parent else "../a/robots/neck.yaml"
        assert fixed.robot.text == expected
        if suffix == ".yaml":
            assert "# my neck" in out.read_text()                   # the rest of the text as written
