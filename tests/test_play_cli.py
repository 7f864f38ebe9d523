"""`servotween play` / `demo` end to end on the simulated arm: exit codes, telemetry, Ctrl-C, tracking."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from servotween.controller.document.animation import load_animation
from servotween.controller.document.bundled import bundled_path
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.controller.cli.main import main

from _telemetry import read_telemetry as read_numeric

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
ARM = str(bundled_path("robots/arm.yaml"))
HEAD = str(bundled_path("robots/head.yaml"))
DEMO = str(bundled_path("animations/demo.yaml"))

TRACKING_DEG = 2.0
"""docs/playing.md's terms: playing the examples in lock-step on the bundled robots with lag compensation (the
default), every joint's measured position stays within 2° of its target in the same telemetry row (measured: at
most 1.17°, violation_demo's; the demo at most 0.44°). Without it (``--no-lead``) the simulated
XM430 trails by its lag (about 60 ms of motion) plus gravity sag: 7.16° on the demo."""

ARM_LIMITS = {j.name: j.limits for j in load_robot_config(ARM).joints}


def assert_commands_within_limits(header, rows, limits, rate=100.0):
    """What was sent (the ``.cmd`` column) stays inside each joint's position limits, and its velocity and
    acceleration by finite differences at the control rate within the velocity and acceleration limits (the
    telemetry's 4 decimals add up to 2e-4·rate² to a second difference)."""
    for joint, lim in limits.items():
        cmd = rows[:, header.index(f"{joint}.cmd")]
        assert lim.min - 1e-4 <= cmd.min() and cmd.max() <= lim.max + 1e-4, joint
        v = np.diff(cmd) * rate
        assert np.abs(v).max() <= lim.velocity * (1 + 1e-6) + 1e-4 * rate, joint
        a = np.diff(v) * rate
        assert np.abs(a).max() <= lim.acceleration * (1 + 1e-6) + 2e-4 * rate ** 2, joint


def read_telemetry(path):
    header, rows, _ = read_numeric(path)
    return header, rows


def test_demo_in_lock_step_writes_spec_telemetry(tmp_path, capsys):
    out = tmp_path / "demo.csv"
    assert main(["demo", "--fast", "--telemetry", str(out)]) == 0
    header, rows = read_telemetry(out)
    joints = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]
    assert header == ["time", "late_ms"] + [f"{j}.{c}" for j in joints for c in ("target", "cmd", "meas")]
    assert rows.shape[0] >= 700                                  # 7 s at 100 Hz
    np.testing.assert_allclose(np.diff(rows[:, 0]), 0.01, atol=1e-6)
    motion = compile_animation(load_animation(DEMO))
    authored = motion.sample(np.linspace(*motion.span, 2001))      # degrees, as the file says
    # Interior extremes are targeted exactly as authored, in the config's degrees.
    base, elbow = motion.joints.index("base"), motion.joints.index("elbow")
    assert rows[:, header.index("base.target")].max() == pytest.approx(authored[:, base].max(), abs=0.1)
    assert rows[:, header.index("elbow.target")].min() == pytest.approx(authored[:, elbow].min(), abs=0.1)
    text = capsys.readouterr().out
    assert "playing demo" in text and "ticks" in text


@pytest.mark.parametrize("name", sorted(p.name for p in (CONFIGS / "animations").iterdir()
                                        if p.suffix in (".yaml", ".json")))
def test_examples_track_commands_in_lock_step(name, tmp_path):
    robot = HEAD if name.startswith("head") else ARM
    out = tmp_path / "t.csv"
    # --clamp: some examples exceed a limit (play refuses them without it); a feasible one plays unchanged
    assert main(["play", str(CONFIGS / "animations" / name), "--robot", robot, "--fast", "--clamp",
                 "--telemetry", str(out)]) == 0
    header, rows = read_telemetry(out)
    target, meas = rows[:, 2::3], rows[:, 4::3]
    error = np.abs(target - meas).max(axis=0)
    assert np.all(error <= TRACKING_DEG), error


def test_demo_goal_on_time_within_2_degrees_and_no_limit_exceeded(tmp_path, capsys):
    out = tmp_path / "demo.csv"
    assert main(["play", DEMO, "--fast", "--telemetry", str(out)]) == 0
    header, rows = read_telemetry(out)
    for joint in ARM_LIMITS:
        target, meas = rows[:, header.index(f"{joint}.target")], rows[:, header.index(f"{joint}.meas")]
        assert np.abs(target - meas).max() <= TRACKING_DEG, joint
    assert_commands_within_limits(header, rows, ARM_LIMITS)
    summary = capsys.readouterr().out
    assert "|target − meas| wrist_pitch: max " in summary and "RMS" in summary
    # Without lag compensation the same run trails by up to 7°, and what is sent is then the target itself.
    plain = tmp_path / "plain.csv"
    assert main(["play", DEMO, "--fast", "--no-lead", "--telemetry", str(plain)]) == 0
    header, rows = read_telemetry(plain)
    np.testing.assert_array_equal(rows[:, 2::3], rows[:, 3::3])
    assert np.abs(rows[:, 2::3] - rows[:, 4::3]).max() > 7.0


def test_existing_telemetry_without_force_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "t.csv"
    out.write_text("precious\n")
    assert main(["demo", "--fast", "--telemetry", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(out) in err and "--force" in err
    assert out.read_text() == "precious\n"
    assert main(["demo", "--fast", "--telemetry", str(out), "--force"]) == 0
    assert out.read_text().startswith("time,late_ms,")


def test_a_joint_the_robot_lacks_is_exit_2_naming_the_file(tmp_path, capsys):
    anim = tmp_path / "tail.yaml"
    anim.write_text("keyframes:\n  - t: 0\n    pose: {base: 0}\n  - t: 1\n    pose: {base: 10, tail: 5}\n")
    assert main(["play", str(anim), "--fast"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"servotween: {anim}:5:22:") and "'tail'" in err and "\n" not in err   # its pose entry


def test_a_dynamixel_port_that_does_not_open_is_exit_3_naming_it(tmp_path, capsys):
    robot = tmp_path / "real.yaml"
    robot.write_text(Path(ARM).read_text().replace("backend: sim", "backend: dynamixel")
                     .replace("/dev/ttyUSB0", str(tmp_path / "no-such-port")))
    assert main(["play", DEMO, "--robot", str(robot)]) == 3
    err = capsys.readouterr().err.strip()
    assert err.startswith("servotween: cannot open port") and "no-such-port" in err and "\n" not in err


def test_sigint_stops_smoothly_exit_130_with_complete_telemetry(tmp_path):
    out = tmp_path / "t.csv"
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", DEMO, "--loop", "0",
                             "--telemetry", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().startswith("playing demo")    # printed when playback starts
        time.sleep(1.5)                                             # mid-motion: the demo moves from 0 to 1.5 s
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "stopped" in stdout
    lines = out.read_text().splitlines()
    n_fields = len(lines[0].split(","))
    assert all(len(line.split(",")) == n_fields for line in lines)
    header, rows = read_telemetry(out)
    t, cmd = rows[:, 0], rows[:, 3::3]
    # fastest joint, deg/s, over the ticks' deadlines (time − lateness): the led commands are the animation
    # sampled on them, so a tick that runs late on a busy machine writes the same step, a little late, and one
    # after overslept deadlines the steps of all of them
    deadline = t - rows[:, 1] / 1e3
    speed = np.abs(np.diff(cmd, axis=0)).max(axis=1) / np.diff(deadline)
    assert speed.max() > 20                                         # it was moving
    assert speed[-1] < 1.0                                          # and came to rest
    peak = int(np.argmax(speed[t[1:] > 1.0]) + np.argmax(t[1:] > 1.0))
    assert np.all(np.diff(speed[peak:]) <= 1e-6 + 0.02 * speed.max())   # decelerating after the stop began


def test_keys_read_a_terminal_in_cbreak_mode_and_restore_it():
    import pty
    import termios

    from servotween.controller.cli.terminal import Keys

    master, slave = pty.openpty()
    try:
        with os.fdopen(slave, "r", closefd=False) as stream:
            before = termios.tcgetattr(slave)
            with Keys(stream) as keys:
                assert keys.active
                assert not termios.tcgetattr(slave)[3] & termios.ICANON   # cbreak: no line buffering
                assert keys.poll() == ""                                   # nothing pressed: no blocking
                os.write(master, b" +q")
                time.sleep(0.05)
                assert keys.poll() == " +q"
            assert termios.tcgetattr(slave) == before
    finally:
        os.close(master)
        os.close(slave)


def _playback(duration: float = 7.0):
    """A real Playback on a real Player of a still pose held for ``duration`` s (started, one tick in)."""
    from servotween.controller.document.motion import Motion
    from servotween.controller.engine.limits import JointLimits
    from servotween.controller.engine.player import Player
    from servotween.controller.engine.runner import StopFlag
    from servotween.controller.session.playback import Playback
    from servotween.interp import quintic_hermite

    y = np.zeros((2, 1))
    motion = Motion(["base"], "rad", quintic_hermite([0.0, duration], y, y, y), [0]).bind(["base"], [1.0], np.zeros(1))
    player = Player(motion, JointLimits.build([-1.0], [1.0], [2.0], [10.0]), loops=2)
    player.start(np.zeros(1))
    player.step(0.01)
    flag = StopFlag()
    return Playback(player, flag, 2), player, flag


def test_keys_drive_the_playback_like_a_media_player():
    from servotween.controller.cli.terminal import handle_keys

    playback, player, flag = _playback()
    handle_keys(" ++", playback)
    playback.between_ticks(1, 0)                      # the controls apply between two ticks
    assert player.state.paused and player.target_speed == pytest.approx(1.5625) and not flag.requested
    handle_keys("- q", playback)
    playback.between_ticks(2, 0)
    assert not player.state.paused and player.target_speed == pytest.approx(1.25)
    assert flag.requested and not flag.aborted


def test_a_terminal_gets_a_progress_bar_and_a_summary_table(monkeypatch):
    import io

    # rich takes the width from COLUMNS, else from the terminal this process runs in: a 100-column one here
    monkeypatch.setenv("COLUMNS", "100")
    monkeypatch.setenv("LINES", "30")

    from servotween.controller.engine.stats import RunStats, print_summary
    from servotween.controller.cli.terminal import RichDisplay, make_display

    class Tty(io.StringIO):
        def isatty(self):
            return True

    playback, player, _ = _playback()
    for _ in range(150):
        player.step(0.01)
    playback.between_ticks(151, 0)
    out = Tty()
    display = make_display("demo", 2, file=out, keys=True)
    assert isinstance(display, RichDisplay)
    display.start(playback.status)
    display.update(playback.status)
    display.warn("servotween: warning: joint 'base': [limit]")
    display.finish()
    text = out.getvalue()
    assert "1.51 / 7.00 s" in text and "loop 1/2" in text and "×1.00" in text and "playing" in text
    assert "space: pause/resume" in text and "[limit]" in text
    table = Tty()
    print_summary(RunStats(["base"], 100, np.ones(1), ["deg"], 0.002), table)
    assert "lateness p50 / p99 / max" in table.getvalue() and "outcome" in table.getvalue()


def test_viewer_without_a_display_is_a_one_line_error(monkeypatch, capsys):
    # MuJoCo's viewer would end the process from native code; servotween checks for a display first.
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["play", DEMO, "--viewer"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--viewer needs a display" in err[0]


def test_sigterm_before_the_loop_starts_stops_and_restores_the_terminal():
    # The terminal is in cbreak mode from before the first tick to after the last; a SIGTERM in that
    # time (here: while the display is being built) is a smooth stop, never the end of the process.
    import pty
    import termios

    child = ("import os, signal, sys\n"
             "from servotween.controller.cli import play\n"
             "make = play.make_display\n"
             "def make_and_terminate(*a, **k):\n"
             "    os.kill(os.getpid(), signal.SIGTERM)\n"
             "    return make(*a, **k)\n"
             "play.make_display = make_and_terminate\n"
             "from servotween.controller.cli.main import main\n"
             f"sys.exit(main(['play', {DEMO!r}, '--fast']))\n")
    master, slave = pty.openpty()
    try:
        before = termios.tcgetattr(slave)
        proc = subprocess.run([sys.executable, "-c", child], stdin=slave, capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 130, proc.stderr
        assert "outcome: stopped" in proc.stdout
        assert termios.tcgetattr(slave) == before
    finally:
        os.close(master)
        os.close(slave)


def _arm_config(tmp_path, edit) -> Path:
    import yaml

    doc = yaml.safe_load(Path(ARM).read_text())
    edit(doc)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _line_of(path: Path, text: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if text in line)


@pytest.mark.parametrize("edit, where, message", [
    (lambda d: d["joints"]["elbow"].update(mujoco="elbo"), "  elbow:", "has no joint 'elbo'"),
    (lambda d: d["sim"].update(initial={"base": 400}), "  initial:", "'base' at 400 deg is outside the model's range"),
    (lambda d: d["sim"].update(initial={"basex": 1}), "  initial:", "initial pose names unknown joint 'basex'"),
    (lambda d: (d.update(backend="dynamixel"), d["joints"]["elbow"].update(model="XM431")), "  elbow:",
     "unknown Dynamixel model 'XM431'"),
])
def test_robot_config_errors_name_their_line(tmp_path, capsys, edit, where, message):
    robot = _arm_config(tmp_path, edit)
    assert main(["play", DEMO, "--robot", str(robot), "--fast"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert f"{robot}:{_line_of(robot, where)}:" in err[0]
