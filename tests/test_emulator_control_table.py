"""The emulator's whole X-series control table (Backup Ready, Indirect Address and Data), CLEAR, the AX-12A's
instructions and a Fast Sync Read cut short, as ROBOTIS's SDK and its examples see them: the real dynamixel-sdk
over a pseudo-terminal, the e-Manual's addresses. The emulator runs in lock-step (physics moves by ``advance``)."""

from __future__ import annotations

import math

import pytest
import serial

dxl = pytest.importorskip("dynamixel_sdk")

from servotween.hardware import protocol as proto  # noqa: E402
from servotween.sim.emulator import BusSetup, Emulator, ServoSpec, control_table  # noqa: E402


@pytest.fixture(autouse=True)
def patient_sdk(monkeypatch):
    """The SDK waits 2 × LATENCY_TIMER + 2 ms for a reply: 102 ms on a busy test machine (see test_emulator_sdk)."""
    monkeypatch.setattr(dxl.port_handler, "LATENCY_TIMER", 50)


def open_sdk(emu: Emulator, baud: int = 1_000_000, protocol: float = 2.0):
    port = dxl.PortHandler(emu.port)
    assert port.openPort() and port.setBaudRate(baud)
    return port, dxl.PacketHandler(protocol)


def test_robotis_indirect_address_example_runs_as_written():
    # ROBOTIS's indirect_address.py for MY_DXL = 'X_SERIES': its addresses, lengths, order and checks; the goals
    # are ±90° (the example's 0 and 4095 are the bundled arm's base joint's end stops)
    ADDR_TORQUE_ENABLE, ADDR_LED_RED, ADDR_GOAL_POSITION = 64, 65, 116
    ADDR_MOVING, ADDR_PRESENT_POSITION = 122, 132
    ADDR_INDIRECTADDRESS_FOR_WRITE, ADDR_INDIRECTADDRESS_FOR_READ = 168, 178
    ADDR_INDIRECTDATA_FOR_WRITE, ADDR_INDIRECTDATA_FOR_READ = 224, 229
    LEN_INDIRECTDATA_FOR_WRITE, LEN_INDIRECTDATA_FOR_READ, LEN_PRESENT_POSITION, LEN_MOVING = 5, 5, 4, 1
    DXL_ID, BAUDRATE, DXL_MOVING_STATUS_THRESHOLD = 1, 57600, 20
    goals, leds = [1024, 3072], [0, 1]
    with Emulator([ServoSpec(DXL_ID, "XM430-W350", "base")], realtime=False, setup=BusSetup(baud=BAUDRATE)) as emu:
        port, ph = open_sdk(emu, BAUDRATE)
        try:
            sync_write = dxl.GroupSyncWrite(port, ph, ADDR_INDIRECTDATA_FOR_WRITE, LEN_INDIRECTDATA_FOR_WRITE)
            sync_read = dxl.GroupSyncRead(port, ph, ADDR_INDIRECTDATA_FOR_READ, LEN_INDIRECTDATA_FOR_READ)
            assert ph.write1ByteTxRx(port, DXL_ID, ADDR_TORQUE_ENABLE, 0) == (dxl.COMM_SUCCESS, 0)
            pointers = [(ADDR_INDIRECTADDRESS_FOR_WRITE + 2 * k, ADDR_GOAL_POSITION + k) for k in range(4)]
            pointers.append((ADDR_INDIRECTADDRESS_FOR_WRITE + 8, ADDR_LED_RED))
            pointers += [(ADDR_INDIRECTADDRESS_FOR_READ + 2 * k, ADDR_PRESENT_POSITION + k) for k in range(4)]
            pointers.append((ADDR_INDIRECTADDRESS_FOR_READ + 8, ADDR_MOVING))
            for address, target in pointers:
                assert ph.write2ByteTxRx(port, DXL_ID, address, target) == (dxl.COMM_SUCCESS, 0)
            assert ph.write1ByteTxRx(port, DXL_ID, ADDR_TORQUE_ENABLE, 1) == (dxl.COMM_SUCCESS, 0)
            assert sync_read.addParam(DXL_ID)
            for index in (0, 1):
                param = list(goals[index].to_bytes(4, "little")) + [leds[index]]
                assert sync_write.addParam(DXL_ID, param)
                assert sync_write.txPacket() == dxl.COMM_SUCCESS
                sync_write.clearParam()
                for _ in range(300):                              # the example's loop, 20 ms of physics a turn
                    assert sync_read.txRxPacket() == dxl.COMM_SUCCESS
                    assert sync_read.isAvailable(DXL_ID, ADDR_INDIRECTDATA_FOR_READ, LEN_PRESENT_POSITION)
                    assert sync_read.isAvailable(DXL_ID, ADDR_INDIRECTDATA_FOR_READ + LEN_PRESENT_POSITION,
                                                 LEN_MOVING)
                    present = sync_read.getData(DXL_ID, ADDR_INDIRECTDATA_FOR_READ, LEN_PRESENT_POSITION)
                    moving = sync_read.getData(DXL_ID, ADDR_INDIRECTDATA_FOR_READ + LEN_PRESENT_POSITION,
                                               LEN_MOVING)
                    direct = ph.read4ByteTxRx(port, DXL_ID, ADDR_PRESENT_POSITION)
                    assert direct[1:] == (dxl.COMM_SUCCESS, 0) and present == direct[0]   # the alias is exact
                    assert moving == ph.read1ByteTxRx(port, DXL_ID, ADDR_MOVING)[0]
                    if not abs(goals[index] - present) > DXL_MOVING_STATUS_THRESHOLD:
                        break
                    emu.advance(0.02)
                else:
                    pytest.fail(f"present position {present} never reached goal {goals[index]}")
                servo = emu.servo(DXL_ID)
                assert servo.regs.get("goal_position") == goals[index] and servo.regs.get("led") == leds[index]
            sync_read.clearParam()
            assert ph.write1ByteTxRx(port, DXL_ID, ADDR_TORQUE_ENABLE, 0) == (dxl.COMM_SUCCESS, 0)
        finally:
            port.closePort()
    assert emu.physics.position()[0] == pytest.approx(math.radians(90), abs=math.radians(2))


def test_indirect_addresses_take_only_ram_and_only_while_torque_is_off():
    with Emulator([ServoSpec(1, "XM430-W350", "base")], realtime=False) as emu:
        port, ph = open_sdk(emu)
        try:
            assert ph.read2ByteTxRx(port, 1, 168) == (224, dxl.COMM_SUCCESS, 0)     # each starts at its own data
            assert ph.read2ByteTxRx(port, 1, 632) == (661, dxl.COMM_SUCCESS, 0)     # Indirect Address 56
            assert ph.write1ByteTxRx(port, 1, 224, 77) == (dxl.COMM_SUCCESS, 0)     # then Indirect Data is a byte
            assert ph.read1ByteTxRx(port, 1, 224)[0] == 77
            assert ph.write2ByteTxRx(port, 1, 168, 11)[1] == dxl.ERRNUM_DATA_RANGE  # EEPROM (Operating Mode)
            assert ph.write2ByteTxRx(port, 1, 168, 662)[1] == dxl.ERRNUM_DATA_RANGE
            assert ph.write2ByteTxRx(port, 1, 578, 146) == (dxl.COMM_SUCCESS, 0)    # Indirect 29: temperature
            assert ph.read1ByteTxRx(port, 1, 634)[0] == emu.servo(1).regs.get("present_temperature")
            assert ph.write1ByteTxRx(port, 1, 634, 5)[1] == dxl.ERRNUM_ACCESS        # as read-only as its item
            assert ph.write2ByteTxRx(port, 1, 170, 116) == (dxl.COMM_SUCCESS, 0)    # one byte of Goal Position
            assert ph.write1ByteTxRx(port, 1, 225, 0)[1] == dxl.ERRNUM_DATA_LENGTH   # a part of an item
            assert ph.write1ByteTxRx(port, 1, 64, 1) == (dxl.COMM_SUCCESS, 0)
            assert ph.write2ByteTxRx(port, 1, 168, 65)[1] == dxl.ERRNUM_ACCESS       # torque on: refused
            assert ph.read2ByteTxRx(port, 1, 168)[0] == 224
        finally:
            port.closePort()


def test_backup_ready_ends_the_table_and_a_read_across_it_answers():
    with Emulator([ServoSpec(1, "XM430-W350", "base")], realtime=False) as emu:
        port, ph = open_sdk(emu)
        try:
            assert ph.read1ByteTxRx(port, 1, 147) == (0, dxl.COMM_SUCCESS, 0)       # no backup stored
            data, result, error = ph.readTxRx(port, 1, 146, 4)                    # the read that crashed the SDK
            assert (result, error, len(data)) == (dxl.COMM_SUCCESS, 0, 4) and data[:2] == [32, 0]
            assert ph.write1ByteTxRx(port, 1, 147, 1)[1] == dxl.ERRNUM_ACCESS
        finally:
            port.closePort()


@pytest.mark.parametrize("name, first_address, first_data, count", [
    ("XM430-W350", 168, 224, 56), ("XL430-W250", 168, 224, 56), ("MX-28", 168, 224, 56),
    ("XL330-M288", 168, 208, 20)])
def test_each_models_indirect_layout_is_the_e_manuals(name, first_address, first_data, count):
    table = control_table.model(name)
    pairs = table.indirect
    assert len(pairs) == count
    assert (pairs[0][0].address, pairs[0][1].address) == (first_address, first_data)
    assert all(a.size == 2 and a.default == d.address and d.size == 1 for a, d in pairs)
    if count == 56:
        assert (pairs[28][0].address, pairs[28][1].address, pairs[55][1].address) == (578, 634, 661)
    assert table.has("backup_ready") == (name != "MX-28")


def test_clear_resets_the_multi_turn_position_with_its_key_and_at_rest():
    # the base's servo mounted a turn and a half round: Present Position 2048 + 1.5 × 4096 at 0 rad
    with Emulator([ServoSpec(1, "XM430-W350", "base", offset=3 * math.pi)], realtime=False) as emu:
        port, ph = open_sdk(emu)
        try:
            before = ph.read4ByteTxRx(port, 1, 132)[0]
            assert before == 2048 + 6144
            wrong = proto.instruction(1, proto.CLEAR, bytes((0x01, 0x44, 0x58, 0x4C, 0x23)))
            with serial.Serial(emu.port, 1_000_000, timeout=0.5) as s:
                s.write(wrong)
                (status,) = proto.decode_all(s.read(11))
            assert status.params[0] == proto.ERR_DATA_RANGE
            assert ph.read4ByteTxRx(port, 1, 132)[0] == before                   # a wrong key clears nothing
            assert ph.clearMultiTurn(port, 1) == (dxl.COMM_SUCCESS, 0)           # the SDK's CLEAR, P1 0x01 + key
            after = ph.read4ByteTxRx(port, 1, 132)[0]
            assert after == before - 2 * 4096 and 0 <= after < 4096
            assert ph.read4ByteTxRx(port, 1, 116)[0] == after                     # the goal moved with it
            assert ph.write1ByteTxRx(port, 1, 64, 1) == (dxl.COMM_SUCCESS, 0)
            emu.advance(0.3)
            assert abs(ph.read4ByteTxRx(port, 1, 132)[0] - after) <= 2            # nothing moved
            assert ph.write4ByteTxRx(port, 1, 116, after + 600) == (dxl.COMM_SUCCESS, 0)
            emu.advance(0.05)
            assert ph.clearMultiTurn(port, 1) == (dxl.COMM_SUCCESS, dxl.ERRNUM_RESULT_FAIL)   # while moving
        finally:
            port.closePort()


def test_the_ax12a_has_no_bulk_read():
    with Emulator([ServoSpec(1, "AX-12A", "base")], realtime=False) as emu:
        port, ph = open_sdk(emu, protocol=1.0)
        try:
            # the SDK's own BULK READ packet (its GroupBulkRead fails on Protocol 1.0 before sending): 2 bytes of
            # Present Position (36) of ID 1
            assert ph.bulkReadTx(port, [2, 1, 36], 3) == dxl.COMM_SUCCESS
            assert ph.rxPacket(port)[1] == dxl.COMM_RX_TIMEOUT                    # only MX servos answer it
            assert ph.read2ByteTxRx(port, 1, 36) == (512, dxl.COMM_SUCCESS, 0)
        finally:
            port.closePort()


def test_a_fast_sync_read_stops_short_at_a_silent_servo_its_header_stating_every_part():
    servos = [ServoSpec(i + 1, "XM430-W350", joint) for i, joint in enumerate(("base", "shoulder", "elbow"))]
    with Emulator(servos, realtime=False) as emu:
        emu.faults.silence(2, 0.0, 1e9)
        request = proto.instruction(proto.BROADCAST_ID, proto.FAST_SYNC_READ, bytes((132, 0, 4, 0, 1, 2, 3)))
        with serial.Serial(emu.port, 1_000_000, timeout=0.3) as s:
            s.write(request)
            reply = s.read(100)
    assert reply[:5] == proto.HEADER2 + bytes((proto.BROADCAST_ID,))
    assert reply[5] | (reply[6] << 8) == 1 + 3 * 8                       # the length of all three parts
    assert len(reply) == 8 + 8 and reply[9] == 1                           # ... and only ID 1's came
    assert proto.crc16(reply[:14]) == reply[14] | (reply[15] << 8)         # its own CRC holds
