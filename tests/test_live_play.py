"""Live tuning end to end: a real-time `servotween play` subprocess whose robot config and animation the test
edits while it plays; the printed diff lines, rejections and restart notices, and the telemetry's limits."""

from __future__ import annotations

import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from servotween.controller.document.bundled import bundled_path

from _telemetry import read_telemetry

ARM = Path(bundled_path("robots/arm.yaml")).read_text()
ANIMATION = """\
name: wave
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: -20}
  - t: 1.5
    pose: {base: 40}
  - t: 3.0
    pose: {base: 0, elbow: 10}
"""


class Lines:
    """The lines a stream gives, with the wall time each arrived, read in a thread."""

    def __init__(self, stream):
        self.q: queue.Queue[tuple[float, str]] = queue.Queue()
        self.all: list[tuple[float, str]] = []
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream):
        for line in stream:
            self.q.put((time.monotonic(), line.rstrip("\n")))

    def wait_for(self, text: str, timeout: float = 5.0) -> float:
        """The arrival time of the first line (not yet taken) containing ``text``; fails after ``timeout``."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            assert left > 0, f"no line with {text!r} in {timeout} s; got {[x for _, x in self.all]}"
            try:
                at, line = self.q.get(timeout=left)
            except queue.Empty:
                continue
            self.all.append((at, line))
            if text in line:
                return at

    def drain(self) -> list[str]:
        while True:
            try:
                self.all.append(self.q.get_nowait())
            except queue.Empty:
                return [x for _, x in self.all]


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def test_live_edits_are_applied_smoothly_rejected_with_their_line_or_reported_as_needing_a_restart(tmp_path):
    robot, anim, out = tmp_path / "arm.yaml", tmp_path / "wave.yaml", tmp_path / "t.csv"
    robot.write_text(ARM)
    anim.write_text(ANIMATION)
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--robot",
                             str(robot), "--loop", "0", "--telemetry", str(out), "--no-lead"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = Lines(proc.stdout), Lines(proc.stderr)
    try:
        t_start = stdout.wait_for("playing wave", timeout=30)
        time.sleep(0.3)
        # A speed: ramps (no step), printed as a one-line diff in the config's terms.
        edit(robot, "speed: 1.0", "speed: 0.5")
        stdout.wait_for("playback.speed 1.0 -> 0.5")
        time.sleep(1.0)                                  # past the blend-in: the base is on its way to 40
        # The animation: continues from the same time, blended into the new curve.
        edit(anim, "pose: {base: 40}", "pose: {base: 35}")
        stdout.wait_for("animation: keyframes[1].pose.base 40 -> 35")
        # A velocity limit below the joint's speed now: it brakes within its acceleration limit.
        edit(robot, "limits: {min: -170, max: 170, velocity: 180, acceleration: 900}",
             "limits: {min: -170, max: 170, velocity: 8, acceleration: 900}")
        t_vel = stdout.wait_for("joints.base.limits.velocity 180 -> 8")
        # Gains, written to the simulated servos.
        edit(robot, "    model: XM430-W350\n    limits: {min: -130", "    model: XM430-W350\n    gains: {p: 1200}\n"
             "    limits: {min: -130")
        stdout.wait_for("joints.elbow.gains (none) -> {p: 1200}")
        # Broken YAML: one line naming the file and line, the last good version plays on.
        good = robot.read_text()
        robot.write_text(good + "  oops: [\n")
        stderr.wait_for(f"{robot}:")
        # Half written (truncated, then written in a second step): the second step applies, no error.
        robot.write_text("")
        time.sleep(0.05)
        robot.write_text(good.replace("speed: 0.5", "speed: 0.8"))
        stdout.wait_for("playback.speed 0.5 -> 0.8")
        # A value out of range and an unknown joint are rejected with their lines.
        edit(robot, "speed: 0.8", "speed: 500")
        stderr.wait_for("playback.speed: expected a number")
        edit(anim, "pose: {base: 35}", "pose: {base: 35, tail: 3}")
        stderr.wait_for("has no joint 'tail'")
        # An animation the robot's limits in force (base now at most 8 deg/s) refuse, as play would at start.
        edit(anim, "pose: {base: 35, tail: 3}", "pose: {base: 30}")
        stderr.wait_for("--retime or --clamp would play it")
        # Restart-only keys are reported, not applied.
        edit(robot, "speed: 500", "speed: 0.8")
        edit(robot, "rate_hz: 100", "rate_hz: 50")
        stderr.wait_for("needs a restart: rate_hz 100 -> 50")
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130
    errors = stderr.drain()
    applied = stdout.drain()
    # Each rejection is one line, said once; nothing else failed.
    yaml_errors = [e for e in errors if e.startswith(f"servotween: {robot}:") and "YAML" in e]
    assert len(yaml_errors) == 1 and "not applied" in yaml_errors[0]
    assert yaml_errors[0].startswith(f"servotween: {robot}:{good.count(chr(10)) + 2}:")
    assert any(e.startswith(f"servotween: {robot}:") and "playback.speed" in e and "500" in e for e in errors)
    tail = [e for e in errors if "'tail'" in e]
    assert len(tail) == 1 and tail[0].startswith(f"servotween: {anim}:6:22:")
    assert not any("expected a mapping" in e or "empty" in e for e in errors), errors     # the half-written file
    assert applied.count("playback.speed 1.0 -> 0.5") == 1
    refused = [e for e in errors if "--retime or --clamp" in e]
    assert len(refused) == 1 and refused[0].startswith(f"servotween: {anim}:") and "'base'" in refused[0]
    assert not any("base 35 -> 30" in line for line in applied)

    # --no-lead: the commands are the filter's output at the measured tick times (a led run plays on the control
    # grid, where a late tick's row is written late), so its guarantees can be checked in the telemetry's time.
    header, rows, _ = read_telemetry(out)
    t = rows[:, 0]
    dt = np.diff(t)
    base = rows[:, header.index("base.cmd")]
    v = np.diff(base) / dt
    dv = np.abs(np.diff(v))
    # No velocity step beyond the acceleration limit anywhere (a short tick after a late one may use what
    # one control period allows).
    slack = 1e-4 / dt                                        # the telemetry's 4 decimals, over a tick
    assert np.all(dv <= 900 * np.maximum(dt[1:], 0.01) * 1.001 + slack[1:] + slack[:-1]), dv.max()
    assert np.all(np.abs(v) <= 180 * 1.001 + slack)
    # Braking onto the new velocity limit within the acceleration limit, then within it: 8 deg/s a few
    # tenths of a second after the edit (applied within a second of the save).
    after = t[1:] > (t_vel - t_start) + 0.5
    assert np.all(np.abs(v[after]) <= 8 * 1.001 + slack[after])
    before = t[1:] < (t_vel - t_start) - 0.3
    assert np.abs(v[before]).max() > 8                       # it was moving faster than that before


HOLD_ELBOW = """\
name: wave
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: 10}
  - t: 1.5
    pose: {base: 40}
  - t: 3.0
    pose: {base: 0, elbow: 10}
"""


def test_live_offsets_and_gains_on_the_emulated_servos(tmp_path):
    """`play` on Dynamixel servos (the emulator, in this process) while the test edits the robot config: gains
    reach the emulator's physics (stiffness kp₀·P/P₀); `joints.elbow.offset 0 -> 5` moves the elbow's servo 5°
    further through a blend (the commands keep the velocity and acceleration limits: no step), and an offset
    that would take the animation outside the servo's range is refused at its line, playback going on."""
    import yaml

    from servotween.controller.terms import DEG
    from servotween.sim.emulator import Emulator

    from _dxl import arm_servos, dxl_config, line_of

    anim, out = tmp_path / "wave.yaml", tmp_path / "t.csv"
    anim.write_text(HOLD_ELBOW)

    def edit(doc):
        doc["joints"]["elbow"]["offset"] = 0

    def rewrite(**elbow):
        doc = yaml.safe_load(robot.read_text())
        doc["joints"]["elbow"].update(elbow)
        robot.write_text(yaml.safe_dump(doc, sort_keys=False))

    def until(condition, timeout=10.0):
        end = time.monotonic() + timeout
        while not condition() and time.monotonic() < end:
            time.sleep(0.05)
        return condition()

    with Emulator(arm_servos()) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=10, no_reply_ms=2000, edit=edit)
        kp0 = emu.physics.stiffness(2)[0]
        proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--robot",
                                 str(robot), "--loop", "0", "--no-lead", "--telemetry", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stdout, stderr = Lines(proc.stdout), Lines(proc.stderr)
        try:
            t_start = stdout.wait_for("playing wave", timeout=30)
            # Gains: written to the servo, taken by the physics.
            rewrite(gains={"p": 1600, "d": 1000})
            stdout.wait_for("joints.elbow.gains (none) -> {p: 1600, d: 1000}")
            assert until(lambda: emu.physics.stiffness(2)[0] == 2 * kp0)
            assert until(lambda: abs(emu.physics.position()[2] / DEG - 10) < 1.0)   # holding 10° (past the
            time.sleep(0.3)                                                         # blend-in), sagging a little
            elbow = emu.physics.position()[2] / DEG
            # An offset: the servo goes 5° further, the animation unchanged.
            rewrite(offset=5)
            t_edit = stdout.wait_for("joints.elbow.offset 0 -> 5")
            assert until(lambda: abs(emu.physics.position()[2] / DEG - (elbow + 5)) < 1.0)
            time.sleep(1.0)
            # One that would take the animation (elbow at 10°) past the servo's range (±180° as it started).
            rewrite(offset=175)
            stderr.wait_for("joints.elbow.offset: 175 would put the animation outside the joint's limits")
            time.sleep(0.5)
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
        finally:
            proc.kill()
        assert proc.returncode == 130, stderr.drain()
        kp, kv, _ = emu.physics.stiffness(2)
    assert kp == 2 * kp0                                          # P 800 -> 1600
    assert kv == pytest.approx(0.3 + kp0 * 8 * 1000 / 800 * 1e-3)
    refused = [e for e in stderr.drain() if "offset: 175" in e]
    assert len(refused) == 1 and refused[0].startswith(f"servotween: {robot}:{line_of(robot, 'offset:')}:")
    assert "(not applied: playing on with the last good version)" in refused[0]
    assert not any("offset 5 -> 175" in line for line in stdout.drain())
    # The commands: 10° before the edit, 15° after it (the run's frame is the offsets it started with), and no
    # velocity or acceleration step on the way (the telemetry's time: --no-lead writes the filter's output).
    header, rows, _ = read_telemetry(out)
    t = rows[:, 0]
    cmd = rows[:, header.index("elbow.cmd")]
    edit_at = t_edit - t_start
    assert abs(cmd[t < edit_at - 0.2][-1] - 10) < 0.05
    assert np.abs(cmd[t > edit_at + 1.0] - 15).max() < 0.05
    dt = np.diff(t)
    v = np.diff(cmd) / dt
    slack = 1e-4 / dt
    assert np.all(np.abs(v) <= 150 * 1.001 + slack)
    dv = np.abs(np.diff(v))
    assert np.all(dv <= 750 * np.maximum(dt[1:], 0.02) * 1.001 + slack[1:] + slack[:-1]), dv.max()


PRINCIPLED = """\
name: wave
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: 0}
    ease: in_out
  - t: 1.0
    pose: {base: 40, elbow: 20}
    ease: in_out
  - t: 2.0
    pose: {base: 0, elbow: 0}
    ease: in_out
modifiers:
  - exaggerate: {factor: 1.25}
"""


def test_a_modifiers_factor_edited_while_playing_is_one_diff_line_and_a_smooth_change(tmp_path):
    """`exaggerate`'s factor 1.25 -> 1.5 while the wave plays in a loop: the animation's one-line diff, the new
    motion blended in (no velocity or acceleration step in the commands), and the base swinging to 60° after it
    (40° × 1.5) where it swung to 50° before."""
    anim, out = tmp_path / "wave.yaml", tmp_path / "t.csv"
    anim.write_text(PRINCIPLED)
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--loop", "0",
                             "--telemetry", str(out), "--no-lead"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = Lines(proc.stdout), Lines(proc.stderr)
    try:
        t_start = stdout.wait_for("playing wave", timeout=30)
        time.sleep(2.5)                                  # one whole swing at factor 1.25
        edit(anim, "factor: 1.25", "factor: 1.5")
        t_edit = stdout.wait_for("animation: modifiers[0].exaggerate.factor 1.25 -> 1.5")
        time.sleep(2.8)                                  # a whole swing at factor 1.5
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr.drain()
    lines = [x for x in stdout.drain() if x.startswith("animation:")]
    assert lines == ["animation: modifiers[0].exaggerate.factor 1.25 -> 1.5"]
    assert not [e for e in stderr.drain() if "warning" in e or "error" in e.lower()]
    header, rows, _ = read_telemetry(out)
    t = rows[:, 0]
    base = rows[:, header.index("base.cmd")]
    edit_at = t_edit - t_start
    assert base[t < edit_at - 0.2].max() == pytest.approx(50.0, abs=0.05)
    assert base[t > edit_at + 0.5].max() == pytest.approx(60.0, abs=0.05)
    dt = np.diff(t)
    v = np.diff(base) / dt
    slack = 1e-4 / dt
    assert np.all(np.abs(v) <= 180 * 1.001 + slack)
    dv = np.abs(np.diff(v))
    assert np.all(dv <= 900 * np.maximum(dt[1:], 0.01) * 1.001 + slack[1:] + slack[:-1]), dv.max()
