"""`dynamixel.reboot_on_error` through `servotween play`: the real dynamixel-sdk against the emulator, which
raises an overload shutdown on the base servo (ID 1) mid-play.

What the run must show: the error named, the servo rebooted and its settings restored (Status Return Level,
Return Delay Time, position mode, its gains, the Bus Watchdog), Goal = Present written before torque comes on
again (no jump), the servo then holding where it is; with the default policy (``overload: stop``) the others
stop smoothly and the run exits 3, with ``overload: warn`` it plays to the end.
"""

from __future__ import annotations

import struct
import threading

import numpy as np
import pytest

from servotween.controller.cli.main import main
from servotween.hardware import protocol as p
from servotween.sim.emulator import Emulator

from _dxl import Heard, arm_servos, dxl_config
from _telemetry import read_telemetry
from test_dynamixel_cli import after_torque_on

GAINS = {"p": 1000, "i": 30, "d": 120}
SWEEP = """\
name: sweep
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: 0}
  - t: 1.5
    pose: {base: 60, elbow: -40}
    ease: in_out
  - t: 3.0
    pose: {base: 0, elbow: 0}
    ease: in_out
"""


def listen_with_present(emu: Emulator, sid: int) -> list[tuple[Heard, int]]:
    """Every instruction packet the emulator handles from now on, with servo ``sid``'s Present Position (ticks)
    at that moment."""
    heard: list[tuple[Heard, int]] = []
    lock = threading.Lock()
    handle = emu.bus.handle
    servo = emu.servo(sid)

    def recording(packet, *args, **kwargs):
        if packet.ok:
            with lock:
                present = servo.regs.get("present_position")
                heard.append((Heard(emu.now(), packet.id, packet.instruction, bytes(packet.params)), present))
        return handle(packet, *args, **kwargs)

    emu.bus.handle = recording
    return heard


def writes_after_reboot(heard, sid: int) -> list[tuple[int, int, int]]:
    """(address, value, Present Position then) of each WRITE to ``sid`` after its REBOOT."""
    k = next(k for k, (h, _) in enumerate(heard) if h.id == sid and h.instruction == p.REBOOT)
    out = []
    for h, present in heard[k + 1:]:
        w = h.register_write()
        if w is not None and h.id == sid:
            out.append((w[0], int.from_bytes(w[1], "little", signed=len(w[1]) == 4), present))
    return out


@pytest.mark.parametrize("policy", ["stop", "warn"])
def test_reboot_on_error_through_play_restores_the_servo_without_a_jump(tmp_path, capsys, policy):
    anim = tmp_path / "sweep.yaml"
    anim.write_text(SWEEP)

    def edit(doc):
        doc["joints"]["base"]["gains"] = dict(GAINS)
        if policy == "warn":
            doc.setdefault("playback", {})["faults"] = {"overload": "warn"}

    with Emulator(arm_servos()) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=10, no_reply_ms=2000, reboot_on_error=True, edit=edit)
        heard = listen_with_present(emu, 1)
        telemetry = tmp_path / "t.csv"
        with after_torque_on(emu, 0.6, lambda: emu.faults.overload(1, emu.now())):
            code = main(["play", str(anim), "--robot", str(robot), "--telemetry", str(telemetry)])
        emu.sync()
        err = capsys.readouterr().err.strip().splitlines()
        base = emu.servo(1)
        # rebooted and restored: no error latched, torque on, the RAM settings written again
        assert base.hardware_error == 0 and base.torque_on, err
        assert base.regs.get("status_return_level") == 2 and base.regs.get("return_delay_time") == 0, err
        assert base.regs.get("operating_mode") == 3, err
        assert [base.regs.get(f"position_{k}_gain") for k in "pid"] == [GAINS[k] for k in "pid"]
        assert base.regs.get("bus_watchdog") == 0                 # disarmed on exit, as every servo's
        after = writes_after_reboot(heard, 1)
        addresses = [a for a, _, _ in after]
        torque_on = addresses.index(64)                          # Torque Enable 1 ...
        assert after[torque_on][1] == 1, after
        goal = max(k for k in range(torque_on) if addresses[k] == 116)
        assert abs(after[goal][1] - after[goal][2]) <= 2, after   # ... after Goal = Present (ticks)
        assert {84, 82, 80} <= set(addresses[:torque_on]), after  # gains before torque on
        assert any(a == 98 and v > 0 for a, v, _ in after[torque_on:]), (after, err)   # the watchdog armed again
    assert any("'base' (ID 1): hardware error 0x20; rebooting it" in line for line in err), err
    held = after[goal][1]
    # no jump: from torque on the servo stays where it was put (it holds; its goals are not sent any more)
    rebooted = next(k for k, (h, _) in enumerate(heard) if h.id == 1 and h.instruction == p.REBOOT)
    k = next(k for k, (h, _) in enumerate(heard) if k > rebooted and h.id == 1 and h.instruction == p.WRITE
             and h.register_write() == (64, b"\x01"))
    present = np.array([pr for _, pr in heard[k:]])
    assert np.abs(present - held).max() <= 10                    # ticks (0.9°): the position loop's settling
    for h, _ in heard[k:]:
        sync = h.sync_write()
        if sync is not None and sync[0] == 116:
            assert struct.unpack("<i", sync[1][1])[0] == held     # Sync Writes carry its held goal
    header, rows, faults = read_telemetry(telemetry)
    elbow = rows[:, header.index("elbow.cmd")]
    if policy == "stop":                                         # the others stop smoothly, exit 3 naming it
        assert code == 3
        assert err[-1].startswith("servotween: joint 'base' (ID 1): overload (Hardware Error Status 0x20 on ID 1)")
        assert err[-1].endswith("stopping smoothly")
        assert rows[-1, 0] < 2.9                                 # stopped before the animation's end
        assert abs(elbow[-1] - elbow[-2]) < 1e-9                 # at rest
    else:                                                        # played to the end, the error a warning line
        assert code == 0, err
        assert any(line.startswith("servotween: warning: joint 'base' (ID 1): overload (Hardware Error Status "
                                   "0x20 on ID 1)") and line.endswith("playing on") for line in err), err
        assert elbow[-1] == pytest.approx(0.0) and rows[-1, 0] >= 3.0
    assert any("base:overload" in f for f in faults), (faults, err)
