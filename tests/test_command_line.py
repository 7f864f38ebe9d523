"""The command line itself: --version, bare usage, --robot short names, joint-name errors, MUJOCO_GL, where
outputs went, and a README command table that lists every flag."""

from __future__ import annotations
from _cli import one_line, run

import argparse
import ctypes.util
import gc
import importlib.metadata
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from servotween.controller.document.bundled import bundled_path
from servotween.controller.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
ANIMATIONS = ROOT / "configs" / "animations"
PCHIP = str(bundled_path("animations/pchip.yaml"))
PLAYABLE = str(bundled_path("animations/polynomial.yaml"))   # 3 s, within the arm's limits: play plays it


GL_VARIABLES = ("MUJOCO_GL", "PYOPENGL_PLATFORM")
"""Which OpenGL platform a process renders on. The caller may export them, and importing MuJoCo in this
process with ``MUJOCO_GL=egl`` sets ``PYOPENGL_PLATFORM=egl`` here: a child inherits neither."""


def cli(*argv, env: dict[str, str] | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """The console script in a fresh process (MuJoCo reads MUJOCO_GL once, at its first import), its GL
    platform only what ``env`` sets."""
    inherited = {k: v for k, v in os.environ.items() if k not in GL_VARIABLES}
    return subprocess.run([sys.executable, "-m", "servotween.controller.cli", *map(str, argv)],
                          capture_output=True, text=True, timeout=120, cwd=cwd, env={**inherited, **(env or {})})


# -- --version and bare usage ---------------------------------------------------------------------------

def test_version_is_the_installed_package_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"servotween {importlib.metadata.version('servotween')}\n"


def test_bare_command_prints_usage_with_the_commands_on_stderr_and_exits_2(capsys):
    code, out, err = run(capsys)
    assert code == 2 and out == ""
    assert err.startswith("usage: servotween")
    for command in ("demo", "play", "bake", "check"):
        assert re.search(rf"^\s+{command}\s+\w", err, re.MULTILINE), err      # listed with its help


def test_the_console_entry_exits_with_the_commands_code_and_its_files_complete(tmp_path):
    """``python -m servotween.controller.cli`` (the console script's entry, which freezes the collector's objects
    before the interpreter exits): the exit code is the command's, and what it wrote is whole."""
    out = tmp_path / "run.csv"
    done = cli("play", PLAYABLE, "--fast", "--telemetry", out)
    assert done.returncode == 0, done.stderr
    rows = out.read_text().splitlines()
    assert done.stdout.rstrip().endswith(f"telemetry: {out} ({len(rows) - 1} rows)")
    assert len(rows) > 300 and rows[-1].count(",") == rows[0].count(",")
    refused = cli("play", tmp_path / "missing.yaml", "--fast")
    assert refused.returncode == 2 and "no such file" in refused.stderr
    entry = re.search(r'^servotween = "(.+)"$', (ROOT / "pyproject.toml").read_text(), re.MULTILINE)
    assert entry is not None and entry.group(1) == "servotween.controller.cli.main:console"


def test_main_called_from_python_leaves_the_collector_alone(capsys):
    assert gc.get_freeze_count() == 0
    code, _, err = run(capsys, "play", PLAYABLE, "--fast")
    assert code == 0, err
    assert gc.get_freeze_count() == 0 and gc.isenabled()


# -- --robot NAME --------------------------------------------------------------------------------------

def test_check_and_play_take_a_bundled_robot_by_short_name(capsys, tmp_path):
    nod = tmp_path / "nod.yaml"
    nod.write_text("keyframes:\n  - {t: 0, pose: {neck_pitch: 0}}\n  - {t: 1, pose: {neck_pitch: 10}, ease: in_out}\n")
    code, out, _ = run(capsys, "check", nod, "--robot", "head")
    assert code == 0 and "ok on head" in out
    code, out, err = run(capsys, "play", nod, "--robot", "head", "--fast")
    assert code == 0 and err == "", err
    assert "playing nod" in out


def test_a_file_is_read_before_a_short_name(capsys, tmp_path, monkeypatch):
    config = bundled_path("robots/arm.yaml").read_text().replace("name: arm", "name: my_arm", 1)
    assert "name: my_arm" in config
    (tmp_path / "head").write_text(config)          # a file called like a bundled robot wins
    monkeypatch.chdir(tmp_path)
    code, out, _ = run(capsys, "check", PCHIP, "--robot", "head")
    assert "on my_arm" in out and code in (0, 1)


def _argv_with(command: str, sub: argparse.ArgumentParser, robot: str, tmp_path: Path) -> list[str]:
    """An argument list for ``command`` that parses: positionals filled with the demo, required options with a
    fresh output path, and ``--robot robot``."""
    argv = [command]
    for action in sub._actions:
        if not action.option_strings and action.dest != "help":
            argv.append(str(bundled_path("animations/demo.yaml")))
        elif action.required:
            argv += [action.option_strings[-1], str(tmp_path / f"out{len(argv)}.png")]
    return argv + ["--robot", robot]


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


@pytest.mark.parametrize("command", [c for c, s in _subcommands().items()
                                     if any("--robot" in a.option_strings for a in s._actions)])
def test_every_command_with_robot_refuses_an_unknown_name_in_one_line(capsys, tmp_path, command):
    code, _, err = run(capsys, *_argv_with(command, _subcommands()[command], "amr", tmp_path))
    assert code == 2
    assert one_line(err) == ("servotween: --robot 'amr': no such file, and not a bundled robot "
                             "(did you mean 'arm'?); bundled robots: arm, head")


# -- a joint the robot does not have ----------------------------------------------------------------------

def test_unknown_joint_points_at_the_pose_entry_and_suggests(capsys, tmp_path):
    anim = tmp_path / "m02_joint.yaml"
    anim.write_text("keyframes:\n  - t: 0\n    pose: {base: 0}\n  - t: 1\n    pose:\n      base: 1\n"
                    "      sholder: 10\n")
    for argv in (["check", anim, "--robot", "arm"], ["play", anim, "--fast"]):
        code, _, err = run(capsys, *argv)
        assert code == 2
        assert one_line(err) == (
            f"servotween: {anim}:7:7: keyframes[1].pose.sholder: robot 'arm' (bundled) has no joint 'sholder' "
            "(did you mean 'shoulder'?); its joints are: base, shoulder, elbow, wrist_pitch, wrist_roll, gripper")
        assert "site-packages" not in err and str(bundled_path("robots/arm.yaml")) not in err


def test_unknown_joint_in_a_flow_pose_and_a_users_config_by_its_path(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("anim.json").write_text('{"keyframes": [\n  {"t": 0, "pose": {"base": 0, "tail": 3}}]}\n')
    Path("robots").mkdir()
    Path("robots/mine.yaml").write_text("joints:\n  base: {}\n")
    code, _, err = run(capsys, "check", "anim.json", "--robot", "robots/mine.yaml")
    assert code == 2
    assert one_line(err) == ("servotween: anim.json:2:32: keyframes[0].pose.tail: robot 'mine' "
                             "(robots/mine.yaml) has no joint 'tail'; its joints are: base")


def test_unknown_rotation_joint_points_at_its_name_in_the_channel(capsys):
    head_look = bundled_path("animations/head_look.yaml")                 # named as bundled, wherever installed
    code, _, err = run(capsys, "check", head_look, "--robot", "arm")
    assert code == 2
    text = one_line(err)
    line = next(i for i, t in enumerate(head_look.read_text().splitlines(), 1)
                if "joints: [neck_yaw" in t)
    assert f"head_look.yaml (bundled):{line}:14: rotations.gaze.joints[0]: robot 'arm' (bundled) has no joint " \
           "'neck_yaw'" in text


# -- MUJOCO_GL --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [["play", PLAYABLE, "--fast"], ["check", PCHIP, "--robot", "arm"]],
                         ids=["play", "check"])
def test_a_mujoco_gl_mujoco_refuses_is_one_line_and_exit_2(argv):
    proc = cli(*argv, env={"MUJOCO_GL": "bogus"})
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr) == (
        "servotween: MUJOCO_GL=bogus: not an OpenGL platform MuJoCo knows on this system; set MUJOCO_GL=egl "
        "(GPU, headless), osmesa (software, headless) or glfw (needs a display), or unset it")


OSMESA_INSTALLED = ctypes.util.find_library("OSMesa") is not None


@pytest.mark.skipif(OSMESA_INSTALLED, reason="OSMesa is installed here")
def test_video_with_osmesa_missing_says_what_to_install(tmp_path):
    proc = cli("play", PLAYABLE, "--fast", "--video", tmp_path / "x.gif", env={"MUJOCO_GL": "osmesa"})
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr) == ("servotween: MUJOCO_GL=osmesa: OSMesa is not installed "
                                     "(apt-get install libosmesa6) — or use MUJOCO_GL=egl")
    assert not (tmp_path / "x.gif").exists()
    plain = cli("play", PLAYABLE, "--fast", env={"MUJOCO_GL": "osmesa"})    # playing alone renders nothing
    assert plain.returncode == 0 and "MUJOCO_GL" not in plain.stderr and "Traceback" not in plain.stderr


def test_video_on_a_platform_that_cannot_render_offscreen(tmp_path):
    proc = cli("play", PLAYABLE, "--fast", "--video", tmp_path / "x.gif", env={"MUJOCO_GL": "disable"})
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr).startswith("servotween: MUJOCO_GL=disable: offscreen rendering needs one of egl, "
                                            "osmesa, glfw, cgl; set MUJOCO_GL=egl")


# -- where outputs went ------------------------------------------------------------------------------------

def test_play_ends_with_where_telemetry_and_video_were_written(capsys, tmp_path):
    csv, gif = tmp_path / "t.csv", tmp_path / "p.gif"
    code, out, err = run(capsys, "play", PLAYABLE, "--fast", "--telemetry", csv, "--video", gif)
    assert code == 0, err
    rows = len(csv.read_text().splitlines()) - 1
    lines = out.splitlines()[-2:]
    assert lines[0] == f"telemetry: {csv} ({rows} rows)"
    assert lines[1].startswith(f"video: {gif} (") and lines[1].endswith(" frames)")
    frames = int(lines[1].rsplit("(", 1)[1].split()[0])
    # the GIF encoder merges identical consecutive frames (the arm at rest at the end) into one
    assert frames - 3 <= Image.open(gif).n_frames <= frames
    assert frames >= 25 * 3 and rows >= 300                     # a 3 s animation at 25 fps and 100 Hz


def test_video_size_camera_and_stamp(capsys, tmp_path):
    plain, stamped = tmp_path / "plain.gif", tmp_path / "stamped.gif"
    code, out, err = run(capsys, "play", PLAYABLE, "--fast", "--to", 1, "--video", plain, "--video-size", "200x150",
                         "--camera", "side")
    assert code == 0, err
    code, out, err = run(capsys, "play", PLAYABLE, "--fast", "--to", 1, "--video", stamped, "--video-size",
                         "200x150", "--camera", "side", "--stamp")
    assert code == 0, err
    with Image.open(plain) as a, Image.open(stamped) as b:
        assert a.size == b.size == (200, 150) and a.n_frames == b.n_frames
        a.seek(a.n_frames - 1)
        b.seek(b.n_frames - 1)
        first, second = (np.asarray(x.convert("RGB")).astype(int) for x in (a, b))
    corner = np.abs(first[:20, :60] - second[:20, :60]).mean()
    assert corner > 20 and np.abs(first[40:] - second[40:]).mean() < 2     # the time drawn in the corner only


@pytest.mark.parametrize("flags, message", [
    (["--video-size", "640"], "play: argument --video-size: expected WIDTHxHEIGHT in pixels (e.g. 640x480), "
                              "got '640'"),
    (["--video-size", "0x0"], "video size 0x0: expected a width and height from 16 to 4096 pixels"),
    (["--video-size", "8000x8000"], "video size 8000x8000: expected a width and height from 16 to 4096 pixels"),
    (["--camera", "front"], "camera 'front': the model has no such camera; its cameras: overview, side, top, free "
                            "(free: MuJoCo's free camera, looking at the whole model)"),
])
def test_bad_video_settings_are_one_line_before_anything_moves(capsys, tmp_path, flags, message):
    code, out, err = run(capsys, "play", PLAYABLE, "--fast", "--video", tmp_path / "x.gif", *flags)
    assert code == 2 and out == "" and one_line(err) == f"servotween: {message}"
    assert not (tmp_path / "x.gif").exists()


def test_video_flags_need_a_video(capsys):
    code, _, err = run(capsys, "play", PLAYABLE, "--fast", "--stamp", "--camera", "side")
    assert code == 2 and one_line(err) == "servotween: --camera, --stamp: only with --video FILE (what the video shows)"


# -- the README's command table -----------------------------------------------------------------------------

def _readme_table() -> str:
    """The README's "Commands" section."""
    text = (ROOT / "README.md").read_text()
    table = text[text.index("## Commands"):]
    return table[:table.index("\n## ", 1)]


def _readme_commands() -> dict[str, str]:
    """Command -> the usage cell of its row in the README's command table."""
    rows = re.findall(r"^\| `servotween ([\w-]+)([^`]*)` \|", _readme_table(), re.MULTILINE)
    return {command: usage for command, usage in rows}


def test_readme_command_table_is_short_and_links_the_details():
    # Each row: the usage, one short sentence, and a link to the page with the details.
    rows = re.findall(r"^\| `servotween ([\w-]+)[^`]*` \| (.+) \|$", _readme_table(), re.MULTILINE)
    assert len(rows) >= len(_subcommands())
    for command, does in rows:
        assert len(does) <= 150, f"`servotween {command}`: {len(does)} characters"
        assert "](docs/" in does or command == "--version", f"`servotween {command}` links no page"


def test_readme_command_table_lists_every_command_and_flag():
    rows = _readme_commands()
    for command, sub in _subcommands().items():
        assert command in rows, f"no README row for `servotween {command}`"
        flags = [o for a in sub._actions for o in a.option_strings if o not in ("-h", "--help")]
        missing = [f for f in flags if not re.search(rf"(?<![\w-]){re.escape(f)}(?![\w-])", rows[command])]
        assert not missing, f"README row of `servotween {command}` lacks {missing}"
    assert "--version" in (ROOT / "README.md").read_text()


@pytest.mark.parametrize("command", list(_subcommands()))
def test_the_parser_for_one_command_defines_that_command_as_the_whole_parser_does(command):
    # main() builds only the arguments of the command it runs: the same arguments, the same help.
    whole = _subcommands()[command]
    parser = build_parser(command)
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert list(action.choices) == list(_subcommands())
    alone = action.choices[command]
    assert alone.format_help() == whole.format_help()
    others = [s for name, s in action.choices.items() if name != command]
    assert all([a.dest for a in s._actions] == ["help"] for s in others)
