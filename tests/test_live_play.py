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

from servotween.controller.cli.bundled import bundled_path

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


def test_live_gains_reach_the_emulated_servos_physics(tmp_path):
    """`play` on Dynamixel servos (the emulator, in this process): an edited `joints.<j>.gains` is written to
    the servo's Position P/I/D Gain while playing, and the emulator's physics takes it (stiffness kp₀·P/P₀)."""
    import yaml

    from servotween.sim.emulator import Emulator

    from _dxl import arm_servos, dxl_config

    anim = tmp_path / "wave.yaml"
    anim.write_text(ANIMATION)
    with Emulator(arm_servos()) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=10, no_reply_ms=2000)
        kp0 = emu.physics.stiffness(2)[0]
        proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--robot",
                                 str(robot), "--loop", "0", "--no-lead"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stdout, stderr = Lines(proc.stdout), Lines(proc.stderr)
        try:
            stdout.wait_for("playing wave", timeout=30)
            doc = yaml.safe_load(robot.read_text())
            doc["joints"]["elbow"]["gains"] = {"p": 1600, "d": 1000}
            robot.write_text(yaml.safe_dump(doc, sort_keys=False))
            stdout.wait_for("joints.elbow.gains (none) -> {p: 1600, d: 1000}")
            end = time.monotonic() + 10
            while emu.physics.stiffness(2)[0] != 2 * kp0 and time.monotonic() < end:
                time.sleep(0.05)
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
        finally:
            proc.kill()
        assert proc.returncode == 130, stderr.drain()
        kp, kv, _ = emu.physics.stiffness(2)
        assert kp == 2 * kp0                                      # P 800 -> 1600
        assert kv == pytest.approx(0.3 + kp0 * 8 * 1000 / 800 * 1e-3)
        assert emu.physics.stiffness(1)[0] == kp0                 # the shoulder keeps its factory gains
