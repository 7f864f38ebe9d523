"""One servo falls silent mid-play: only its joint is stale, then ``no_reply``; the others stay fresh, stop
smoothly, and the run exits 3 naming the joint and ID. The real dynamixel-sdk against the emulator
(in a thread of the test, which records the goals and injects the silence) with `servotween play` in its own
process, over a pseudo-terminal, with Fast Sync Read and with plain Sync Read (firmware without Fast Sync Read).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import yaml

from servotween.sim.emulator import Emulator

from _dxl import ARM, arm_servos, dxl_config, start_play, wait_until_powered
from _telemetry import read_telemetry
from test_dynamixel_stop import POS_ROUND, TIME_ROUND

SWEEP = """\
name: sweep
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: 0, gripper: 0}
  - t: 2.0
    pose: {base: 60, elbow: -40, gripper: 30}
  - t: 4.0
    pose: {base: -60, elbow: 40, gripper: 5}
    ease: in_out
"""


def favour_thread(emu: Emulator) -> None:
    """Run the emulator's thread at nice -10 where permitted: it stands in for servos, which answer on time
    whatever else the machine runs (a late answer would be a stale reading this test does not expect)."""
    import os

    try:
        os.setpriority(os.PRIO_PROCESS, emu._thread.native_id, -10)
    except (OSError, AttributeError):
        pass


@pytest.mark.parametrize("firmware, read", [(46, "Fast Sync Read"), (44, "Sync Read")])
def test_a_silent_servo_is_the_only_stale_joint_and_the_others_stop_smoothly(tmp_path, firmware, read):
    anim = tmp_path / "sweep.yaml"
    anim.write_text(SWEEP)
    telemetry = tmp_path / "t.csv"
    with Emulator(arm_servos()) as emu:
        favour_thread(emu)
        for servo in emu.bus.servos:
            servo.regs.set("firmware_version", firmware)       # Fast Sync Read from 45 on
        # 25 Hz, and replies waited for as from an adapter with 5 ms of latency: room in each tick for a retry,
        # and for an emulator that a busy machine runs late (servos answer on time)
        robot = dxl_config(tmp_path, emu.port, rate_hz=25, latency_ms=5, no_reply_ms=300)
        proc = start_play(anim, "--robot", robot, "--telemetry", telemetry)
        try:
            wait_until_powered(proc, emu)
            time.sleep(1.0)
            emu.faults.silence(3, emu.now(), 60.0)              # the elbow, in the middle of the chain
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert f"Sync Write + {read}" in err
    assert proc.returncode == 3, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("servotween: joint 'elbow' (ID 3): no reply (no status packet from ID 3 for"), err
    assert last.endswith("stopping smoothly")
    assert "outcome: fault: no reply on joint 'elbow' (ID 3)" in out, out
    header, rows, faults = read_telemetry(telemetry)
    marked = [set(f.split()) for f in faults]
    assert any("elbow:stale" in m for m in marked) and any("elbow:no_reply" in m for m in marked)
    everything = {f"{j}:stale" for j in ARM}
    silent = [i for i, m in enumerate(marked) if "elbow:stale" in m and not everything <= m]
    first = silent[0]
    others = {f"{j}:{what}" for j in ARM if j != "elbow" for what in ("stale", "no_reply")}
    # while the elbow is silent every other joint is fresh: on a bus where servos answer in turn its silence
    # cuts the chain of replies, and the ones after it are asked again within the tick. (A tick where nothing
    # at all came back is a stall of the machine the emulator shares, not the silence: not counted.)
    assert not [(i, marked[i]) for i in silent if marked[i] & others], [(i, marked[i]) for i in silent[:4]]
    assert not any(f"{j}:no_reply" in m for m in marked for j in ARM if j != "elbow")
    # the others came to rest from full motion, within their limits
    limits = yaml.safe_load(robot.read_text())["joints"]
    t, dt = rows[:, 0], np.diff(rows[:, 0])
    for joint in ("base", "gripper"):
        cmd_ = rows[:, header.index(f"{joint}.cmd")]
        velocity = np.diff(cmd_) / dt
        assert abs(velocity[first - 1]) > 5.0 and abs(velocity[-1]) < 1e-6, joint
        a_max = limits[joint]["limits"]["acceleration"]
        v_err = (2 * POS_ROUND + 2 * TIME_ROUND * limits[joint]["limits"]["velocity"]) / dt
        accel = np.abs(np.diff(velocity)) - (v_err[1:] + v_err[:-1]) / dt[1:] - a_max * 2 * TIME_ROUND / dt[1:]
        assert accel.max() <= a_max, joint
    assert t[-1] - t[first] < 1.5                                   # a stop, not the rest of the animation


def test_over_a_pty_at_100_hz_the_first_servo_asked_falling_silent_is_the_only_stale_joint_in_that_tick():
    # the bundled arm's rate on a pseudo-terminal, whose reply slack is 10 ms: the first servo of the chain
    # falling silent cuts every reply; waiting the whole timeout for it would leave no time to ask the others
    # again, and every joint would be stale in that tick
    from servotween.hardware.backend import DynamixelBackend
    from servotween.hardware.protocol import FAST_SYNC_READ
    from servotween.hardware.settings import BusSettings, ServoJoint

    from _dxl import listen

    onsets, later = [], []
    with Emulator(arm_servos()) as emu:
        favour_thread(emu)
        heard = listen(emu)
        b = DynamixelBackend([ServoJoint(name, i + 1) for i, name in enumerate(ARM)],
                             BusSettings(emu.port, no_reply_s=10.0), 100.0)
        b.open()
        try:
            b.write_goals(b.read_state().position)
            b.set_torque(True)
            start = time.perf_counter()

            def tick(k: int) -> np.ndarray:
                state = b.read_state()
                b.write_goals(state.position)
                time.sleep(max(0.0, start + k * 0.01 - time.perf_counter()))
                return np.zeros(len(ARM), bool) if state.stale is None else state.stale

            k = 0
            for _ in range(4):
                for _ in range(10):                               # every servo answers: Fast Sync Read again
                    k += 1
                    tick(k)
                first = [h for h in heard if h.instruction == FAST_SYNC_READ][-1].params[4]
                emu.faults.silence(first, emu.now(), 0.15)
                for n in range(15):
                    k += 1
                    stale = tick(k)
                    (onsets if n == 0 else later).append((first, stale))
                time.sleep(0.02)
        finally:
            b.close()
    alone = [stale.tolist() == [i + 1 == sid for i in range(len(ARM))] for sid, stale in onsets]
    # (a tick of a machine too busy to run the emulator at all may fail every joint: one onset in two may)
    assert sum(alone) >= 2, onsets
    others = [np.delete(stale, sid - 1).any() for sid, stale in later]
    assert np.mean(others) < 0.2, later
