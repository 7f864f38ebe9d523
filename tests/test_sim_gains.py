"""The servo gains on the simulated arm (MujocoBackend.set_gains): I takes the sag out as it does on the
Dynamixel emulator, I = 0 changes nothing, and a live-tuned I reaches the physics of a `play --fast`."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from servotween.controller.document.bundled import bundled_path
from servotween.hardware import tables
from servotween.sim.backend import MujocoBackend

from _telemetry import read_telemetry
from test_live_play import Lines

X = tables.model("XM430-W350")
SHOULDER = 1
LIFT = round(math.radians(50) / X.resolution)      # the shoulder's goal: 50° (in whole ticks) from upright
RATE = 100


def _hold_on_the_simulated_arm(p, i, seconds=3.0, realtime=False):
    """Lock-step (or real-time) MujocoBackend at 100 Hz: torque on, the shoulder's gains (P, I, D 0), its goal
    LIFT ticks from where it starts, the others held; (goal - position) of the shoulder in degrees after each
    tick."""
    b = MujocoBackend("builtin", realtime=realtime)
    b.open()
    start = b.read_state().position
    goal = start.copy()
    goal[SHOULDER] += LIFT * X.resolution
    b.write_goals(start)
    b.set_torque(True)
    b.set_gains(SHOULDER, p, i, 0)
    b.write_goals(goal)
    error = []
    for k in range(1, round(seconds * RATE) + 1):
        b.clock.sleep_until(k / RATE)
        b.write_goals(goal)
        error.append(math.degrees(goal[SHOULDER] - b.read_state().position[SHOULDER]))
    b.close()
    return np.array(error)


def _hold_on_the_emulator(p, i, seconds=3.0):
    """The same on the emulated XM430 bus, written through dynamixel-sdk (lock-step, 10 ms per tick); the
    error from the emulator's physics (not Present Position's whole ticks)."""
    dxl = pytest.importorskip("dynamixel_sdk")
    from _dxl import arm_servos
    from test_emulator_sdk import read, write

    from servotween.sim.emulator import Emulator

    with Emulator(arm_servos(), realtime=False) as emu:
        port = dxl.PortHandler(emu.port)
        assert port.openPort() and port.setBaudRate(1_000_000)
        sdk = (port, dxl.PacketHandler(2.0))
        start = read(sdk, 2, "present_position")[0]
        for name, value in (("position_p_gain", p), ("position_i_gain", i)):
            assert write(sdk, 2, name, value) == (dxl.COMM_SUCCESS, 0)
        for sid in range(1, 7):
            assert write(sdk, sid, "torque_enable", 1) == (dxl.COMM_SUCCESS, 0)
        assert write(sdk, 2, "goal_position", start + LIFT) == (dxl.COMM_SUCCESS, 0)
        goal = (start + LIFT - X.centre) * X.resolution
        error = []
        for _ in range(round(seconds * RATE)):
            emu.advance(1 / RATE)
            error.append(math.degrees(goal - emu.physics.position()[SHOULDER]))
        port.closePort()
    return np.array(error)


def settled(error):
    """|mean error| over the last half second (deg)."""
    return abs(float(error[-RATE // 2:].mean()))


def test_the_i_gain_takes_the_sag_out_of_a_joint_held_against_gravity():
    """The leaning shoulder sags 3.1° at the factory P 800 (the emulator: 3.16° in whole ticks), half that at
    P 1600; an I gain shrinks the steady error, and I 1000 takes it out (below 0.05°, from 3.1°)."""
    p_only, stiffer = settled(_hold_on_the_simulated_arm(800, 0)), settled(_hold_on_the_simulated_arm(1600, 0))
    some_i, more_i = settled(_hold_on_the_simulated_arm(800, 300)), settled(_hold_on_the_simulated_arm(800, 1000))
    assert 3.0 < p_only < 3.3
    assert 0.45 < stiffer / p_only < 0.5
    assert more_i < some_i < 0.5 * p_only
    assert more_i < 0.05


@pytest.mark.parametrize("p, i", [(800, 0), (1600, 0), (800, 300), (800, 1000)])
def test_the_simulated_arm_follows_the_emulators_servo_for_the_same_gains(p, i):
    """Same model, goal and gains: the shoulder's error on the simulated arm is the emulator's within 0.05°
    all along (measured: identical without I, at most 0.022° with I 300; the emulator samples its integral every
    2 ms firmware pass, the simulated arm every 1 ms physics step), and once settled within 0.005°."""
    sim, emu = _hold_on_the_simulated_arm(p, i), _hold_on_the_emulator(p, i)
    assert np.abs(sim - emu).max() < 0.05
    assert abs(settled(sim) - settled(emu)) < 0.005


def _sine_run(gains, ticks=300, torque_off_at=None):
    """Every joint on a sine at 100 Hz in lock-step, after ``gains`` (P, I, D) on every joint (None: none
    set); the positions, velocities and efforts read after each tick, the backend and the last goals."""
    b = MujocoBackend("builtin")
    b.open()
    start = b.read_state().position
    b.write_goals(start)
    b.set_torque(True)
    for j in range(len(b.joints)) if gains is not None else ():
        b.set_gains(j, *gains)
    out = []
    for k in range(1, ticks + 1):
        goal = start + 0.6 * np.sin(2 * np.pi * 0.7 * k / RATE + np.arange(6))
        b.write_goals(goal)
        b.clock.sleep_until(k / RATE)
        if k == torque_off_at:
            b.set_torque(False, [2])
        s = b.read_state()
        out.append(np.concatenate([s.position, s.velocity, s.effort]))
    return np.array(out), b, goal


def test_i_zero_leaves_the_motion_bit_for_bit():
    """The factory gains with I 0 (and any P, D with I 0) step the physics exactly as before: the
    targets are the goals, and no per-step hook runs."""
    plain, *_ = _sine_run(None, torque_off_at=150)
    factory, b, _ = _sine_run((800, 0, 0), torque_off_at=150)
    assert np.array_equal(plain, factory)
    assert b.stepper.before_step is None
    tuned, b, goal = _sine_run((1234, 0, 77))
    assert b.stepper.before_step is None
    assert np.array_equal(b.data.ctrl[:6], goal)
    assert not np.array_equal(tuned, plain)                     # (P and D do change it)
    # An I gain and back to 0: the targets are the goals again, the hook gone.
    b.set_gains(SHOULDER, 800, 500, 0)
    b.clock.sleep_until(b.clock.now() + 0.5)
    assert b.data.ctrl[SHOULDER] != goal[SHOULDER]
    b.set_gains(SHOULDER, 800, 0, 0)
    assert b.stepper.before_step is None and np.array_equal(b.data.ctrl[:6], goal)


def test_the_integral_restarts_at_torque_off_and_on_and_when_i_changes_and_is_bounded():
    b = MujocoBackend("builtin")
    b.open()
    start = b.read_state().position
    goal = start.copy()
    goal[SHOULDER] += LIFT * X.resolution
    b.write_goals(start)
    b.set_torque(True)
    b.set_gains(SHOULDER, 800, 1000, 0)
    b.write_goals(goal)

    def hold(seconds):
        end = b.clock.now() + seconds
        while b.clock.now() < end - 1e-9:
            b.clock.sleep_until(b.clock.now() + 1 / RATE)
            b.write_goals(goal)

    hold(3.0)
    held = b.integral_effort(SHOULDER)
    assert 1.0 < abs(held) < 2.0                              # it holds the arm's weight (1.4 N·m or so)
    b.set_gains(SHOULDER, 1600, 1000, 0)                      # P alone: the integral's torque goes on
    assert b.integral_effort(SHOULDER) == held
    b.set_gains(SHOULDER, 1600, 2000, 0)                      # another I: it restarts
    assert b.integral_effort(SHOULDER) == 0.0
    hold(0.5)
    assert b.integral_effort(SHOULDER) != 0.0
    b.set_torque(False, [SHOULDER])
    assert b.integral_effort(SHOULDER) == 0.0
    hold(0.5)                                                 # limp: nothing integrates
    assert b.integral_effort(SHOULDER) == 0.0
    b.set_torque(True, [SHOULDER])
    hold(0.5)
    assert b.integral_effort(SHOULDER) != 0.0
    # Held off its goal by an outside torque beyond the servo's 4.1 N·m: the integral stops at the force range.
    dof = b.model.jnt_dofadr[b.model.joint("shoulder").id]
    b.data.qfrc_applied[dof] = 12.0 * np.sign(held)
    torques = []
    for _ in range(300):
        hold(0.01)
        torques.append(b.integral_effort(SHOULDER))
    limit = b.effort_limits()[SHOULDER]
    assert limit == pytest.approx(4.1)
    assert max(abs(t) for t in torques) <= limit * (1 + 1e-12)
    assert abs(torques[-1]) == pytest.approx(limit)
    # Let go: no wind-up past the force range to unwind, the joint is back within 0.5° of its goal in 2 s.
    b.data.qfrc_applied[dof] = 0.0
    hold(2.0)
    assert abs(math.degrees(goal[SHOULDER] - b.read_state().position[SHOULDER])) < 0.5


def test_the_integral_advances_with_the_physics_steps_in_real_time_too():
    """The real-time clock steps the same 1 ms physics: held at a constant goal, the run is the lock-step
    run, however the host's ticks fall."""
    lockstep = _hold_on_the_simulated_arm(800, 1000, seconds=0.6)
    realtime = _hold_on_the_simulated_arm(800, 1000, seconds=0.6, realtime=True)
    assert np.array_equal(lockstep, realtime)
    p_only = _hold_on_the_simulated_arm(800, 0, seconds=0.6)
    assert np.abs(realtime - p_only).max() > 5.0              # (and the integral is at work: it overshoots)


HOLD = """\
name: hold
keyframes:
  - t: 0.0
    pose: {shoulder: 50}
  - t: 2.0
    pose: {shoulder: 50}
"""


def test_a_live_tuned_i_gain_reaches_the_physics_of_a_fast_play(tmp_path):
    """`play --fast --loop 0 --no-lead` holding the shoulder at 50°: it sags about 3°; once `gains: {i: 2000}`
    is saved on the shoulder, the error goes to about zero."""
    robot, anim, out = tmp_path / "arm.yaml", tmp_path / "hold.yaml", tmp_path / "t.csv"
    text = Path(bundled_path("robots/arm.yaml")).read_text()
    robot.write_text(text)
    anim.write_text(HOLD)
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--robot",
                             str(robot), "--fast", "--loop", "0", "--no-lead", "--telemetry", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def last_time():
        lines = out.read_text().splitlines() if out.exists() else []
        return float(lines[-1].split(",")[0]) if len(lines) > 1 else -1.0

    def until(condition, timeout=30.0):
        end = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < end and proc.poll() is None, proc.stderr.read() if proc.poll() else ""
            time.sleep(0.02)

    try:
        until(lambda: last_time() >= 4.0)                     # settled, sagging, in the file
        before = last_time()
        old = "  shoulder:\n    id: 2\n    model: XM430-W350\n"
        assert old in text
        robot.write_text(text.replace(old, old + "    gains: {i: 2000}\n"))
        Lines(proc.stdout).wait_for("joints.shoulder.gains (none) -> {i: 2000}", timeout=30)
        applied_by = last_time() + 1.0                        # rows are in the file at most 1 s after
        until(lambda: last_time() >= applied_by + 5.0)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, proc.stderr.read()
    header, rows, _ = read_telemetry(out)
    t = rows[:, 0]
    error = rows[:, header.index("shoulder.target")] - rows[:, header.index("shoulder.meas")]
    sagging = np.abs(error[(t > 3.0) & (t <= before)])
    assert sagging.size and sagging.min() > 2.5
    taken_out = np.abs(error[(t > applied_by + 4.0) & (t <= applied_by + 5.0)])
    assert taken_out.size and taken_out.max() < 0.05
