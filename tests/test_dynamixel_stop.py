"""Ctrl-C on Dynamixel servos: `servotween play` in its own process, SIGINT mid-motion, against the emulator.

The emulator runs in a thread of the test's process and records every goal it receives; `play` is a child
process, as a user runs it, so the signal arrives exactly as a Ctrl-C does.
"""

from __future__ import annotations

import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from servotween.sim.emulator import Emulator

from _dxl import arm_servos, dxl_config, listen, start_play, wait_until_powered
from _telemetry import read_telemetry

TICK_DEG = 360.0 / 4096
POS_ROUND, TIME_ROUND = 0.5e-4, 0.5e-6
"""The telemetry file's rounding: positions to 1e-4 °, times to 1 µs."""
SWEEP = """\
name: sweep
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: 0}
  - t: 2.0
    pose: {base: 90, elbow: -70}
  - t: 4.5
    pose: {base: -90, elbow: 50}
    ease: in_out
"""
"""Long enough that a Ctrl-C after about a second lands while the base and the elbow move fast."""


def goals(heard, sid: int) -> tuple[np.ndarray, np.ndarray]:
    """(emulator times, Goal Position ticks) of ``sid`` in every Sync Write of Goal Position heard."""
    times, ticks = [], []
    for h in heard:
        sync = h.sync_write()
        if sync is not None and sync[0] == 116 and sid in sync[1]:
            times.append(h.time)
            ticks.append(int.from_bytes(sync[1][sid], "little", signed=True))
    return np.array(times), np.array(ticks)


def play_and_interrupt(tmp_path, emu, *args: str, torque: str | None = None
                       ) -> tuple[subprocess.CompletedProcess, float]:
    """Run `play` in a child process (the config's ``playback.torque`` set to ``torque``), SIGINT it about 1 s
    after every servo has torque on; (the finished process, the emulator time of the signal)."""
    anim = tmp_path / "sweep.yaml"
    anim.write_text(SWEEP)

    def policy(doc):
        if torque is not None:
            doc.setdefault("playback", {})["torque"] = torque

    robot = dxl_config(tmp_path, emu.port, latency_ms=10, no_reply_ms=2000, edit=policy)
    proc = start_play(anim, "--robot", robot, *args)
    try:
        wait_until_powered(proc, emu)
        time.sleep(1.0)
        sent_at = emu.now()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), sent_at


@pytest.mark.parametrize("torque", ["hold", "relax"])
def test_ctrl_c_ramps_the_stop_on_the_wire_then_applies_the_torque_policy_and_disarms(tmp_path, torque):
    with Emulator(arm_servos()) as emu:
        heard = listen(emu)
        telemetry = tmp_path / "t.csv"
        done, sent_at = play_and_interrupt(tmp_path, emu, "--telemetry", str(telemetry), torque=torque)
        emu.sync()
        assert done.returncode == 130, done.stderr
        limits = yaml.safe_load((tmp_path / "dxl.yaml").read_text())["joints"]
        header, rows, _ = read_telemetry(telemetry)
        t = rows[:, 0]
        assert t[-1] < 3.5                                   # stopped, not played to the end (4.5 s)
        for sid, joint in ((1, "base"), (3, "elbow")):
            cmd = rows[:, header.index(f"{joint}.cmd")]
            wire_t, wire = goals(heard, sid)
            wire = wire[1:]                                  # the first one latches the pose at torque-on
            assert len(wire) == len(cmd)                     # every command went out, in order, nothing after
            assert np.abs((wire - 2048) * TICK_DEG - cmd).max() <= TICK_DEG * 0.51
            # the commands' finite differences over the ticks' own times (the filter's own terms) stay within the
            # joint's limits, up to what the file's rounding (1e-4 °, 1 µs) does to them over a short tick
            dt = np.diff(t)
            velocity = np.diff(cmd) / dt
            accel = np.diff(velocity) / dt[1:]
            v_max, a_max = limits[joint]["limits"]["velocity"], limits[joint]["limits"]["acceleration"]
            v_err = (2 * POS_ROUND + 2 * TIME_ROUND * v_max) / dt
            assert np.all(np.abs(velocity) <= v_max + v_err), (joint, np.abs(velocity).max())
            a_err = (v_err[1:] + v_err[:-1]) / dt[1:] + a_max * 2 * TIME_ROUND / dt[1:]
            worst = int(np.argmax(np.abs(accel) - a_max - a_err))
            assert abs(accel[worst]) <= a_max + a_err[worst], (joint, accel[worst], dt[worst:worst + 2])
            # it was moving fast when the signal came and ramped down over many ticks, no jump on the wire
            after = wire_t[1:] > sent_at
            moving = np.abs(velocity[after[1:]])
            assert moving[0] > 20.0, joint
            assert abs(velocity[-1]) < 1e-6 and np.count_nonzero(moving > 1.0) >= 10, joint
            assert np.abs(np.diff(wire)).max() * TICK_DEG <= v_max * np.diff(t).max() + TICK_DEG
        for servo in emu.bus.servos:                         # the torque policy, and no armed watchdog left
            assert servo.torque_on is (torque == "hold"), servo.id
            assert servo.regs.get("bus_watchdog") == 0, servo.id
        if torque == "hold":                                 # holding where the stop ended
            last = {1: rows[-1, header.index("base.cmd")], 3: rows[-1, header.index("elbow.cmd")]}
            for sid, degrees in last.items():
                assert abs((emu.servo(sid).regs.get("goal_position") - 2048) * TICK_DEG - degrees) <= TICK_DEG
