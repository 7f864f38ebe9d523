"""The Dynamixel backend on the real dynamixel-sdk against the emulator (a pseudo-terminal or TCP): start-up on
the wire, units, limits, per-joint torque, health and close. No mocks of the SDK: every byte goes through it."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from servotween.controller.errors import BackendError, SetupError, UserError
from servotween.hardware import protocol as p
from servotween.hardware import tables
from servotween.hardware.backend import DynamixelBackend
from servotween.hardware.settings import BusSettings, ServoJoint
from servotween.sim.emulator import Emulator, ServoSpec

from _dxl import ARM, TEST_SLACK_S, arm_servos, listen

X = tables.model("XM430-W350")
A = {name: X.register(name).address for name in X.registers}
TICK = 2 * math.pi / 4096


def backend(port: str, joints=None, rate_hz: float = 100.0, **bus) -> DynamixelBackend:
    joints = joints or [ServoJoint(name, i + 1, "XM430-W350") for i, name in enumerate(ARM)]
    return DynamixelBackend(joints, BusSettings(port, **bus), rate_hz, slack_s=TEST_SLACK_S)


@pytest.fixture
def lockstep():
    with Emulator(arm_servos(), realtime=False, tcp_port=0) as emu:
        yield emu


def writes(heard, sid: int) -> list[tuple[int, int]]:
    """(address, value) of every WRITE to ``sid``, in order."""
    out = []
    for h in heard:
        w = h.register_write()
        if w is not None and h.id == sid:
            out.append((w[0], int.from_bytes(w[1], "little", signed=len(w[1]) == 4)))
    return out


def test_start_up_writes_goal_equal_present_before_torque_on(lockstep):
    emu = lockstep
    for servo in emu.bus.servos:                       # a stale goal, factory RDT, another mode, torque on for ID 2
        servo.regs.set("goal_position", 3000)
    emu.servo(1).regs.set("operating_mode", 4)
    emu.servo(2).regs.set("torque_enable", 1)
    emu.bus.apply(emu.servo(2))
    present = {s.id: s.regs.get("present_position") for s in emu.bus.servos}
    heard = listen(emu)
    b = backend(emu.port)
    b.open()
    state = b.read_state()
    b.write_goals(state.position)
    b.set_torque(True)
    try:
        for sid in range(1, 7):
            w = writes(heard, sid)
            torque_on = w.index((A["torque_enable"], 1))
            goals = [i for i, (a, v) in enumerate(w) if a == A["goal_position"]]
            assert goals and goals[0] < torque_on and w[goals[-1]] == (A["goal_position"], present[sid])
            assert all(v == present[sid] for a, v in w[:torque_on] if a == A["goal_position"])
            assert (A["return_delay_time"], 0) in w[:torque_on]
            assert w.index((A["bus_watchdog"], 0)) < goals[0]          # a watchdog left armed is cleared first
            assert emu.servo(sid).regs.get("return_delay_time") == 0
        # the watchdogs are armed together, in one Sync Write after the last Torque Enable
        dogs = [k for k, h in enumerate(heard) if h.sync_write() and h.sync_write()[0] == A["bus_watchdog"]]
        last_torque = max(k for k, h in enumerate(heard) if h.register_write() == (A["torque_enable"], b"\x01"))
        arm = heard[dogs[-1]].sync_write()[1]
        assert dogs[-1] > last_torque and arm == {sid: b"\x03" for sid in range(1, 7)}
        assert all(s.regs.get("bus_watchdog") == 3 for s in emu.bus.servos)
        w1, w2 = writes(heard, 1), writes(heard, 2)
        assert (A["operating_mode"], 3) in w1 and emu.servo(1).regs.get("operating_mode") == 3
        # ID 2 had torque on: its goal is set to where it is, then torque goes off, before the EEPROM write
        assert w2.index((A["goal_position"], present[2])) < w2.index((A["torque_enable"], 0)) < w2.index(
            (A["return_delay_time"], 0))
        # torque on moved nothing: every servo holds its present position
        emu.advance(0.3)
        for s in emu.bus.servos:
            assert s.torque_on and abs(s.regs.get("present_position") - present[s.id]) <= 2
        # one Sync Write of all six goals per write_goals, and a (fast) sync read per read_state
        assert any(h.instruction == p.FAST_SYNC_READ for h in heard)
        assert sum(h.sync_write() is not None and h.sync_write()[0] == A["goal_position"] for h in heard) == 1
    finally:
        b.close()


def test_eeprom_limits_offset_direction_and_ticks(lockstep):
    emu = lockstep
    emu.servo(2).regs.set("min_position_limit", 1024)
    emu.servo(2).regs.set("max_position_limit", 3072)
    joints = [ServoJoint(name, i + 1, None, 0.1 if i == 2 else 0.0, -1 if i == 2 else 1) for i, name in enumerate(ARM)]
    b = backend(emu.url, joints)
    assert b.joints[0].lower == -np.inf                    # limits are known after open
    b.open()
    try:
        spec = b.joints[1]
        assert spec.servo_id == 2 and spec.lower == pytest.approx(-math.pi / 2) and spec.upper == pytest.approx(
            math.pi / 2)
        # direction -1, offset 0.1 rad: ticks = 2048 - (angle + 0.1) / resolution
        lo, hi = b.joints[2].lower, b.joints[2].upper
        assert lo == pytest.approx(-(4095 - 2048) * TICK - 0.1) and hi == pytest.approx(2048 * TICK - 0.1)
        assert b.servo_models == ("XM430-W350",) * 6           # no model in the config: the one ping found
        goals = np.array([0.5, 3.0, 0.3, -0.25, 0.0, 0.0])      # 3.0 rad is beyond ID 2's EEPROM limit
        b.write_goals(goals)
        emu.advance(0.01)
        assert emu.servo(1).regs.get("goal_position") == 2048 + round(0.5 / TICK)
        assert emu.servo(2).regs.get("goal_position") == 3072  # clamped to the limit
        assert emu.servo(3).regs.get("goal_position") == 2048 - round(0.4 / TICK)
        # a signed Present Position below zero (multi-turn) reads back negative
        emu.servo(4).regs.set("present_position", -100)
        emu.servo(3).regs.set("present_position", 2048 - 1000)
        state = b.read_state()
        assert state.position[3] == pytest.approx((-100 - 2048) * TICK)
        assert state.position[2] == pytest.approx(1000 * TICK - 0.1)
        assert state.stale is None and state.faults == ()
    finally:
        b.close()


def test_per_joint_torque_and_close_disarms_the_watchdog(lockstep):
    emu = lockstep
    b = backend(emu.port, rate_hz=100)
    b.open()
    b.write_goals(b.read_state().position)
    b.set_torque(True)
    assert all(s.torque_on for s in emu.bus.servos)
    assert emu.servo(1).regs.get("bus_watchdog") == 3            # 5 periods of 10 ms, at least 60 ms: 3 × 20 ms
    b.set_torque(False, [1, 4])
    assert [s.torque_on for s in emu.bus.servos] == [True, False, True, True, False, True]
    b.close()
    b.close()                                                    # safe twice
    assert all(s.regs.get("bus_watchdog") == 0 for s in emu.bus.servos)
    assert [s.torque_on for s in emu.bus.servos] == [True, False, True, True, False, True]   # torque as left
    with pytest.raises(BackendError):
        b.read_state()


def test_a_missing_servo_is_a_communication_failure_naming_the_joint_and_id(lockstep):
    joints = [ServoJoint(name, i + 1, "XM430-W350") for i, name in enumerate(ARM)]
    joints[4] = ServoJoint("wrist_roll", 9, "XM430-W350")
    b = backend(lockstep.port, joints)
    with pytest.raises(BackendError) as e:
        b.open()
    b.close()
    assert (e.value.joint, e.value.servo_id) == ("wrist_roll", 9)
    assert str(e.value).startswith("joint 'wrist_roll': no servo answers at ID 9 on ") and "scan" in str(e.value)


def test_a_wrong_model_names_the_joint_found_and_expected(lockstep):
    joints = [ServoJoint(name, i + 1, "XM430-W350") for i, name in enumerate(ARM)]
    joints[1] = ServoJoint("shoulder", 2, "XL430-W250")
    b = backend(lockstep.port, joints)
    with pytest.raises(SetupError) as e:
        b.open()
    b.close()
    assert e.value.joint == "shoulder"
    assert "ID 2 is a XM430-W350, not the XL430-W250" in e.value.message


def test_an_unknown_model_or_protocol_is_refused_before_opening():
    with pytest.raises(SetupError, match="unknown Dynamixel model 'XM431'") as e:
        DynamixelBackend([ServoJoint("a", 1, "XM431")], BusSettings("/dev/null"))
    assert e.value.joint == "a"
    with pytest.raises(SetupError, match="AX-12A speaks Protocol 1.0"):
        DynamixelBackend([ServoJoint("a", 1, "AX-12A")], BusSettings("/dev/null", protocol=2))


def test_a_rate_the_bus_cannot_carry_is_refused_naming_the_achievable_rate(lockstep):
    b = backend(lockstep.port, rate_hz=1000)
    with pytest.raises(SetupError) as e:
        b.open()
    b.close()
    assert e.value.section == "rate_hz" and "at most 833 Hz" in e.value.message and "Fast Sync Read" in e.value.message
    b = DynamixelBackend([ServoJoint(name, i + 1) for i, name in enumerate(ARM)],
                         BusSettings(lockstep.port, fast_sync_read=False), 700, rate_from_flag=True,
                         slack_s=TEST_SLACK_S)
    with pytest.raises(UserError, match=r"^--rate 700 Hz is more than the bus carries.*at most 649 Hz"):
        b.open()
    b.close()


def test_the_bus_budget_is_printed_at_open(lockstep):
    lines = []
    b = DynamixelBackend([ServoJoint(name, i + 1) for i, name in enumerate(ARM)], BusSettings(lockstep.port),
                         500, info=lines.append, slack_s=TEST_SLACK_S)
    b.open()
    b.close()
    assert lines == ["bus budget: 1.20 ms on the wire per cycle of 2.00 ms (60 %): 6 servos at 1 Mbps, Sync Write "
                     "+ Fast Sync Read, return delay 0 µs, latency 0 ms; at most 833 Hz"]


def test_protocol_1_ax12a_bus():
    servos = [ServoSpec(i + 1, "AX-12A", joint) for i, joint in enumerate(ARM[:3])]
    with Emulator(servos, realtime=False) as emu:
        heard = listen(emu)
        joints = [ServoJoint(name, i + 1, "AX-12A") for i, name in enumerate(ARM[:3])]
        b = backend(emu.port, joints, protocol=1)
        b.open()
        try:
            res = math.radians(300) / 1024
            assert b.joints[0].lower == pytest.approx(-512 * res) and b.joints[0].upper == pytest.approx(511 * res)
            state = b.read_state()
            b.write_goals(state.position)
            b.set_torque(True)
            b.write_goals(np.array([0.2, -0.1, 0.0]))
            emu.advance(0.01)
            assert emu.servo(1).regs.get("goal_position") == 512 + round(0.2 / res)
            assert emu.servo(2).regs.get("goal_position") == 512 - round(0.1 / res)
            sync = [h for h in heard if h.instruction == p.SYNC_WRITE]
            assert sync and sync[-1].params[:2] == bytes([30, 2])          # Protocol 1.0: address, length
            emu.advance(1.0)
            state = b.read_state()
            assert state.position[0] == pytest.approx(0.2, abs=2 * res) and state.stale is None
            assert b.capabilities.current is False and state.current is None
        finally:
            b.close()


def test_dropped_and_corrupt_replies_are_stale_then_recover():
    with Emulator(arm_servos(), tcp_port=0) as emu:
        b = backend(emu.url, rate_hz=50, no_reply_s=10.0)
        b.open()
        try:
            state = b.read_state()
            b.write_goals(state.position)
            b.set_torque(True)
            for fault in ("drop", "corrupt"):
                setattr(emu.faults, fault, 0.6)
                stale_seen = 0
                for _ in range(15):
                    state = b.read_state()
                    b.write_goals(state.position)
                    if state.stale is not None:
                        stale_seen += 1
                        assert np.all(np.isfinite(state.position))
                    assert all(f.name != "no_reply" for f in state.faults)
                assert stale_seen > 0, fault
                setattr(emu.faults, fault, 0.0)
                time.sleep(0.05)
                fresh = [b.read_state().stale is None for _ in range(5)]
                assert fresh[-1] and sum(fresh) >= 4, fault
        finally:
            b.close()


def test_a_silent_servo_is_stale_then_no_reply_and_does_not_silence_the_others():
    with Emulator(arm_servos(), tcp_port=0) as emu:
        b = DynamixelBackend([ServoJoint(name, i + 1) for i, name in enumerate(ARM)], BusSettings(emu.url), 20,
                             slack_s=0.01)
        b.open()
        try:
            b.write_goals(b.read_state().position)
            b.set_torque(True)
            emu.faults.silence(2, emu.now(), 30.0)              # ID 2: the chain of a sync read breaks there
            t0 = time.perf_counter()
            faults, stale = [], []
            while time.perf_counter() - t0 < 0.5:
                state = b.read_state()
                assert state.stale is not None
                stale.append(state.stale)
                faults += [f for f in state.faults]
                b.write_goals(state.position)
            stale = np.array(stale)
            assert stale[:, 1].all()
            # retried within the tick and asked last from then on, ID 2 does not keep the others silent (a
            # reply may still be late now and then: the emulator shares this process and the machine)
            assert stale[:, [0, 2, 3, 4, 5]].mean() < 0.2
            assert {f.joint for f in faults} == {1} and faults[-1].name == "no_reply"
            assert "no status packet from ID 2" in faults[-1].detail
            emu.faults.silent.clear()
            time.sleep(0.05)
            for _ in range(3):                                  # it is polled again within 50 ms
                state = b.read_state()
                time.sleep(0.03)
            assert state.stale is None and state.faults == ()
        finally:
            b.close()


def test_an_overload_is_reported_by_name_and_reboot_restores_the_servo():
    with Emulator(arm_servos(), tcp_port=0) as emu:
        warnings = []
        joints = [ServoJoint(name, i + 1, "XM430-W350") for i, name in enumerate(ARM)]
        b = DynamixelBackend(joints, BusSettings(emu.url, reboot_on_error=True), 50, warn=warnings.append,
                             slack_s=TEST_SLACK_S)
        b.open()
        try:
            b.write_goals(b.read_state().position)
            b.set_torque(True)
            emu.faults.overload(3, emu.now() + 0.05)
            named = []
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < 1.5:
                state = b.read_state()
                named += [(f.joint, f.name, f.detail) for f in state.faults]
                b.write_goals(state.position)
            assert (2, "overload", "Hardware Error Status 0x20 on ID 3") in named
            assert any("'elbow' (ID 3): hardware error 0x20; rebooting" in w for w in warnings)
            servo = emu.servo(3)
            assert servo.hardware_error == 0 and servo.torque_on           # rebooted, torque back on
            assert servo.regs.get("return_delay_time") == 0 and servo.regs.get("bus_watchdog") > 0
            assert state.faults == () and state.stale is None
        finally:
            b.close()


def test_scan_finds_every_servo_with_model_firmware_baud_and_protocol():
    from servotween.hardware.scan import scan

    with Emulator(arm_servos()[:3] + [ServoSpec(12, "XL330-M288", "wrist_roll")], realtime=False) as emu:
        found = scan(emu.port, [57600, 1_000_000], [2])
    assert [(f.servo_id, f.model, f.firmware, f.baudrate, f.protocol) for f in found] == [
        (1, "XM430-W350", 46, 1_000_000, 2), (2, "XM430-W350", 46, 1_000_000, 2),
        (3, "XM430-W350", 46, 1_000_000, 2), (12, "XL330-M288", 46, 1_000_000, 2)]
    with Emulator([ServoSpec(7, "AX-12A", "base")], realtime=False) as emu:
        found = scan(emu.port, [1_000_000], [1], ids=range(0, 10), ping_slack_s=0.1)
    assert [(f.servo_id, f.model, f.model_number, f.baudrate, f.protocol) for f in found] == [
        (7, "AX-12A", 12, 1_000_000, 1)]
