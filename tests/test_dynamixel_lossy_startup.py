"""Start-up on a bus that loses replies from its first packet on: every start-up read and confirmed write is
retried, a failed read is never a value, and a servo that does not answer is a communication failure (exit 3)
naming the joint and its ID. The real dynamixel-sdk against the emulator, its faults set before the first packet.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from servotween.controller.cli.main import main
from servotween.hardware import protocol as p
from servotween.hardware import servo as servo_module
from servotween.hardware import tables
from servotween.hardware.backend import DynamixelBackend
from servotween.hardware.bus import read_register
from servotween.hardware.port import UrlPortHandler
from servotween.hardware.settings import BusSettings, ServoJoint
from servotween.sim.emulator import Emulator, Faults

from _dxl import ARM, TEST_SLACK_S, arm_servos, dxl_config, listen

X = tables.model("XM430-W350")
SRL = X.register("status_return_level").address
SHORT = """\
name: short
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: 0}
  - t: 0.4
    pose: {base: 10, elbow: -8}
    ease: in_out
"""


@pytest.fixture
def quick_patience(monkeypatch):
    """Start-up waits :data:`TEST_SLACK_S` for a reply instead of 100 ms (the emulator answers in this process at
    once; a reply later than that is one more loss, retried like the others): 20 start-ups in seconds."""
    monkeypatch.setattr(servo_module, "PATIENT_SLACK_S", TEST_SLACK_S)


def backend(port: str) -> DynamixelBackend:
    joints = [ServoJoint(name, i + 1, "XM430-W350") for i, name in enumerate(ARM)]
    return DynamixelBackend(joints, BusSettings(port), 50.0, slack_s=TEST_SLACK_S)


def count_drops(emu: Emulator) -> list[int]:
    """Count the status packets the emulator's faults drop from now on (the list's one item)."""
    dropped = [0]
    mangle = emu.faults.mangle

    def counting(packet: bytes) -> bytes | None:
        out = mangle(packet)
        dropped[0] += out is None
        return out

    emu.faults.mangle = counting            # type: ignore[method-assign]
    return dropped


def test_the_emulators_faults_apply_from_the_first_packet():
    with Emulator(arm_servos(), realtime=False, faults=Faults(drop=1.0)) as emu:
        port = UrlPortHandler(emu.port, slack_s=TEST_SLACK_S)
        port.setBaudRate(1_000_000)
        from dynamixel_sdk import COMM_RX_TIMEOUT, PacketHandler

        try:
            assert PacketHandler(2.0).ping(port, 1)[1] == COMM_RX_TIMEOUT        # the very first reply is lost
            emu.faults.drop = 0.0
            assert read_register(port, PacketHandler(2.0), 1, SRL, 1)[0] == 2
        finally:
            port.close()


def test_a_lost_first_status_return_level_reply_is_retried_and_nothing_is_written_without_status():
    # the mechanism of "Status Return Level stays 161": the first read of the level lost, taken for "not 2",
    # a WRITE without status sent to a servo at level 2, its status packet read back as the level
    with Emulator(arm_servos(), realtime=False) as emu:
        heard = listen(emu)
        handle = emu.bus.handle
        lost = []

        def lose_the_first_level_reply(packet, *args, **kwargs):
            replies = handle(packet, *args, **kwargs)
            if packet.instruction == p.READ and packet.params[:2] == bytes((SRL, 0)) and not lost:
                lost.append(packet.id)
                return []
            return replies

        emu.bus.handle = lose_the_first_level_reply
        b = backend(emu.port)
        try:
            b.open()
        finally:
            b.close()
        assert lost == [1]
        assert not [h for h in heard if h.register_write() is not None and h.register_write()[0] == SRL]
        reads = [h.id for h in heard if h.instruction == p.READ and h.params[:2] == bytes((SRL, 0))]
        assert reads.count(1) == 2 and all(reads.count(i) == 1 for i in range(2, 7))


def test_a_servo_below_level_2_is_set_to_2_by_a_write_without_status():
    with Emulator(arm_servos(), realtime=False) as emu:
        emu.servo(3).regs.set("status_return_level", 1)        # reads answered, writes not
        heard = listen(emu)
        b = backend(emu.port)
        try:
            b.open()
        finally:
            b.close()
        assert emu.servo(3).status_return_level == 2
        assert [(h.id, h.register_write()) for h in heard
                if h.register_write() is not None and h.register_write()[0] == SRL] == [(3, (SRL, b"\x02"))]


def test_a_status_packet_that_is_not_the_reads_reply_is_no_value():
    # a WRITE's status packet still on its way when a READ goes out: the SDK's READ would take its CRC for data
    from dynamixel_sdk import PacketHandler

    with Emulator(arm_servos(), realtime=False, faults=Faults(delay=0.005)) as emu:
        port = UrlPortHandler(emu.port, slack_s=0.05)
        port.setBaudRate(1_000_000)
        ph = PacketHandler(2.0)
        try:
            port.is_using = False
            ph.write1ByteTxOnly(port, 1, X.register("led").address, 1)      # at level 2: a status comes
            value, _, failure = read_register(port, ph, 1, SRL, 1)
            assert value is None and failure == "a status packet with 0 data bytes, not 1"
        finally:
            port.close()


@pytest.mark.parametrize("seed", range(20))
def test_with_5_percent_of_replies_lost_from_the_first_packet_every_start_up_succeeds_and_plays(
        seed, quick_patience):
    with Emulator(arm_servos(), realtime=False, faults=Faults(drop=0.05, seed=seed)) as emu:
        dropped = count_drops(emu)
        b = backend(emu.port)
        try:
            b.open()
            lost_at_start_up = dropped[0]
            state = b.read_state()
            b.write_goals(state.position)
            b.set_torque(True)
            start = state.position.copy()
            fresh = 0
            for k in range(1, 26):                               # half a second of a 3° move of every joint
                goals = start + math.radians(3.0) * min(1.0, k / 20)
                b.write_goals(goals)
                emu.advance(0.02)
                state = b.read_state()
                fresh += state.stale is None
                assert not [f for f in state.faults if f.name != "stale"], state.faults
            emu.advance(0.5)
            state = b.read_state()
        finally:
            b.close()
        assert lost_at_start_up > 0 and dropped[0] > lost_at_start_up     # losses in start-up and in play
        assert fresh >= 15
        assert all(s.torque_on and s.status_return_level == 2 and s.regs.get("return_delay_time") == 0
                   for s in emu.bus.servos)
        if state.stale is None:
            assert np.abs(state.position - (start + math.radians(3.0))).max() < math.radians(1.0)


def test_play_with_5_percent_of_replies_lost_starts_and_plays_to_the_end(tmp_path, capsys):
    anim = tmp_path / "short.yaml"
    anim.write_text(SHORT)
    with Emulator(arm_servos(), faults=Faults(drop=0.05, seed=1)) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=5, no_reply_ms=500)
        code = main(["play", str(anim), "--robot", str(robot)])
    err = capsys.readouterr().err
    assert code == 0, err


@pytest.mark.parametrize("seed", [1, 2])
def test_with_half_the_replies_lost_start_up_ends_with_exit_3_naming_the_servo_and_its_id(tmp_path, capsys,
                                                                                          seed, quick_patience):
    anim = tmp_path / "short.yaml"
    anim.write_text(SHORT)
    with Emulator(arm_servos(), faults=Faults(drop=0.5, seed=seed)) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=5)
        code = main(["play", str(anim), "--robot", str(robot)])
        assert not any(s.torque_on for s in emu.bus.servos)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3, err
    last = err[-1]
    joint = next(j for j in ARM if last.startswith(f"servotween: joint '{j}'"))
    sid = ARM.index(joint) + 1
    assert f"joint '{joint}' (ID {sid}): " in last or f"joint '{joint}': no servo answers at ID {sid} " in last, last

