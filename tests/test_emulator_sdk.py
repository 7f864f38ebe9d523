"""The emulator driven by the real dynamixel-sdk over a pseudo-terminal (and TCP): no mocks of the SDK.

Most tests run the emulator in lock-step (physics moves only by ``emu.advance``), so they are deterministic
and fast; one runs it in real time.
"""

from __future__ import annotations

import functools
import math
import time

import pytest
import serial

dxl = pytest.importorskip("dynamixel_sdk")

from servotween.hardware import tables  # noqa: E402
from servotween.sim.emulator import BusSetup, Emulator, Faults, ServoSpec, control_table  # noqa: E402

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]
X = tables.model("XM430-W350")
EMULATED = control_table.model("XM430-W350")
"""What the emulated servos' firmware knows (their firmware version, stall current)."""
A = {name: X.register(name).address for name in X.registers}


@pytest.fixture(autouse=True)
def patient_sdk(monkeypatch):
    """The SDK waits 2 × LATENCY_TIMER + 2 ms for a reply (34 ms): on a busy test machine the in-process
    emulator thread can miss that; 50 gives every reply 102 ms (and makes each expected timeout that long)."""
    monkeypatch.setattr(dxl.port_handler, "LATENCY_TIMER", 50)


def arm_servos(model: str = "XM430-W350") -> list[ServoSpec]:
    return [ServoSpec(i + 1, model, joint) for i, joint in enumerate(ARM)]


@pytest.fixture
def emu():
    with Emulator(arm_servos(), realtime=False) as e:
        yield e


@pytest.fixture
def sdk(emu):
    port = dxl.PortHandler(emu.port)
    assert port.openPort() and port.setBaudRate(1_000_000)
    yield port, dxl.PacketHandler(2.0)
    port.closePort()


def read(sdk, dxl_id, name, model=X):
    port, ph = sdk
    reg = model.register(name)
    fn = {1: ph.read1ByteTxRx, 2: ph.read2ByteTxRx, 4: ph.read4ByteTxRx}[reg.size]
    value, result, error = fn(port, dxl_id, reg.address)
    assert result == dxl.COMM_SUCCESS, ph.getTxRxResult(result)
    return (tables.decode_signed(value, reg.size) if reg.signed else value), error


def write(sdk, dxl_id, name, value, model=X):
    port, ph = sdk
    reg = model.register(name)
    fn = {1: ph.write1ByteTxRx, 2: ph.write2ByteTxRx, 4: ph.write4ByteTxRx}[reg.size]
    return fn(port, dxl_id, reg.address, tables.encode_signed(value, reg.size))


def test_ping_reports_model_and_firmware(sdk):
    port, ph = sdk
    for dxl_id in range(1, 7):
        number, result, error = ph.ping(port, dxl_id)
        assert (number, result, error) == (1020, dxl.COMM_SUCCESS, 0)
    assert read(sdk, 3, "firmware_version")[0] == EMULATED.firmware
    number, result, _ = ph.ping(port, 9)
    assert result == dxl.COMM_RX_TIMEOUT


def test_broadcast_ping_finds_every_servo(sdk):
    port, ph = sdk
    found, result = ph.broadcastPing(port)
    assert result == dxl.COMM_SUCCESS
    assert sorted(found) == [1, 2, 3, 4, 5, 6] and all(v[0] == 1020 for v in found.values())


def test_read_write_and_defaults(sdk):
    assert read(sdk, 1, "present_position")[0] == 2048        # the arm's home pose is 0 rad on every joint
    assert read(sdk, 1, "goal_position")[0] == 2048           # goal = present at power-on
    assert read(sdk, 1, "return_delay_time")[0] == 250
    assert read(sdk, 1, "position_p_gain")[0] == 800
    assert write(sdk, 1, "profile_velocity", 123) == (dxl.COMM_SUCCESS, 0)
    assert read(sdk, 1, "profile_velocity")[0] == 123
    assert write(sdk, 1, "goal_position", -5)[1] == dxl.ERRNUM_DATA_LIMIT     # outside Min/Max Position Limit
    assert read(sdk, 1, "goal_position")[0] == 2048
    assert write(sdk, 1, "present_position", 7)[1] == dxl.ERRNUM_ACCESS       # read-only
    assert write(sdk, 1, "status_return_level", 3)[1] == dxl.ERRNUM_DATA_RANGE
    port, ph = sdk
    assert ph.write2ByteTxRx(port, 1, A["goal_position"], 100)[1] == dxl.ERRNUM_DATA_LENGTH  # half an item


def test_eeprom_is_locked_while_torque_is_on(sdk):
    assert write(sdk, 2, "return_delay_time", 0) == (dxl.COMM_SUCCESS, 0)
    assert write(sdk, 2, "torque_enable", 1) == (dxl.COMM_SUCCESS, 0)
    assert write(sdk, 2, "operating_mode", 4)[1] == dxl.ERRNUM_ACCESS
    assert write(sdk, 2, "max_position_limit", 3000)[1] == dxl.ERRNUM_ACCESS
    assert write(sdk, 2, "torque_enable", 0) == (dxl.COMM_SUCCESS, 0)
    assert write(sdk, 2, "max_position_limit", 3000) == (dxl.COMM_SUCCESS, 0)
    assert read(sdk, 2, "max_position_limit")[0] == 3000


def test_status_return_level(sdk):
    port, ph = sdk
    assert write(sdk, 4, "status_return_level", 1) == (dxl.COMM_SUCCESS, 0)
    assert write(sdk, 4, "led", 1)[0] == dxl.COMM_RX_TIMEOUT             # writes are no longer answered...
    assert read(sdk, 4, "led")[0] == 1                                 # ...but were done, and reads are
    assert ph.write1ByteTxOnly(port, 4, A["status_return_level"], 0) == dxl.COMM_SUCCESS
    assert ph.read1ByteTxRx(port, 4, A["led"])[1] == dxl.COMM_RX_TIMEOUT
    assert ph.ping(port, 4)[:2] == (1020, dxl.COMM_SUCCESS)            # PING always is


def test_sync_write_moves_the_joints_and_sync_reads_follow(emu, sdk):
    port, ph = sdk
    goals = {1: 2048 + 400, 2: 2048 - 300, 3: 2048 + 200}
    sw = dxl.GroupSyncWrite(port, ph, A["torque_enable"], 1)
    for i in goals:
        sw.addParam(i, [1])
    assert sw.txPacket() == dxl.COMM_SUCCESS
    sw = dxl.GroupSyncWrite(port, ph, A["goal_position"], 4)
    for i, g in goals.items():
        sw.addParam(i, list(g.to_bytes(4, "little")))
    assert sw.txPacket() == dxl.COMM_SUCCESS
    emu.advance(1.5)
    for fast in (False, True):
        sr = dxl.GroupSyncRead(port, ph, A["present_position"], 4)
        for i in goals:
            sr.addParam(i)
        assert (sr.fastSyncRead() if fast else sr.txRxPacket()) == dxl.COMM_SUCCESS
        for i, g in goals.items():
            assert sr.isAvailable(i, A["present_position"], 4)
            present = tables.decode_signed(sr.getData(i, A["present_position"], 4), 4)
            assert abs(present - g) < 60, (i, present, g)        # within ~5°: gravity sag of a P-only servo
    angle = emu.physics.position()[0]
    assert angle == pytest.approx(400 * X.resolution, abs=0.02)


def test_bulk_read_and_bulk_write(emu, sdk):
    port, ph = sdk
    bw = dxl.GroupBulkWrite(port, ph)
    assert bw.addParam(1, A["led"], 1, [1])
    assert bw.addParam(2, A["profile_velocity"], 4, list((77).to_bytes(4, "little")))
    assert bw.txPacket() == dxl.COMM_SUCCESS
    br = dxl.GroupBulkRead(port, ph)
    assert br.addParam(1, A["led"], 1)
    assert br.addParam(2, A["profile_velocity"], 4)
    assert br.addParam(3, A["present_input_voltage"], 2)
    assert br.txRxPacket() == dxl.COMM_SUCCESS
    assert br.getData(1, A["led"], 1) == 1
    assert br.getData(2, A["profile_velocity"], 4) == 77
    assert br.getData(3, A["present_input_voltage"], 2) == 120


def test_profile_velocity_limits_the_speed(emu, sdk):
    # 20 units × 0.229 rpm = 0.48 rad/s: after 0.5 s the joint is about a quarter radian along.
    assert write(sdk, 1, "profile_velocity", 20) == (dxl.COMM_SUCCESS, 0)
    write(sdk, 1, "torque_enable", 1)
    write(sdk, 1, "goal_position", 2048 + 1024)
    emu.advance(0.5)
    trajectory = read(sdk, 1, "position_trajectory")[0] - 2048
    assert trajectory * X.resolution == pytest.approx(0.5 * 20 * X.velocity_unit, rel=0.05)
    assert read(sdk, 1, "present_position")[0] - 2048 < 250


def test_torque_off_goes_limp_and_torque_on_jumps_to_a_stale_goal(emu, sdk):
    write(sdk, 2, "torque_enable", 1)
    write(sdk, 2, "goal_position", 2048 + 300)
    emu.advance(1.0)
    write(sdk, 2, "torque_enable", 0)
    emu.advance(1.5)                                      # limp: the shoulder falls under gravity
    fallen = read(sdk, 2, "present_position")[0]
    assert abs(fallen - (2048 + 300)) > 200
    write(sdk, 2, "torque_enable", 1)                     # the goal register still says +300
    emu.advance(1.0)
    assert abs(read(sdk, 2, "present_position")[0] - (2048 + 300)) < 60


def test_bus_watchdog_stops_the_servo_and_refuses_goals_until_cleared(emu, sdk):
    write(sdk, 1, "torque_enable", 1)
    assert write(sdk, 1, "bus_watchdog", 5) == (dxl.COMM_SUCCESS, 0)     # 100 ms
    write(sdk, 1, "goal_position", 2048 + 1000)
    emu.advance(0.05)                                      # moving, then the host falls silent
    emu.advance(0.2)
    assert emu.servo(1).regs.get("bus_watchdog") == -1
    stopped = emu.physics.position()[0]
    emu.advance(0.5)
    assert emu.physics.position()[0] == pytest.approx(stopped, abs=0.03)
    assert read(sdk, 1, "bus_watchdog")[0] == -1
    assert write(sdk, 1, "goal_position", 2048)[1] == dxl.ERRNUM_DATA_RANGE
    assert write(sdk, 1, "bus_watchdog", 0) == (dxl.COMM_SUCCESS, 0)
    assert write(sdk, 1, "goal_position", 2048) == (dxl.COMM_SUCCESS, 0)


def test_overload_latches_until_reboot(emu, sdk):
    port, ph = sdk
    write(sdk, 3, "torque_enable", 1)
    emu.faults.overload(3, at=emu.now())
    emu.advance(0.01)
    status, error = read(sdk, 3, "hardware_error_status")
    assert status == 1 << 5 and error & dxl.ERRBIT_ALERT
    assert X.error_names(status) == ("overload",)
    assert read(sdk, 3, "torque_enable")[0] == 0
    write(sdk, 3, "torque_enable", 1)
    assert read(sdk, 3, "torque_enable")[0] == 0           # stays off until a reboot
    assert ph.reboot(port, 3)[0] == dxl.COMM_SUCCESS
    assert ph.ping(port, 3)[1] == dxl.COMM_RX_TIMEOUT      # rebooting
    emu.advance(0.1)
    assert read(sdk, 3, "hardware_error_status") == (0, 0)
    assert write(sdk, 3, "torque_enable", 1) == (dxl.COMM_SUCCESS, 0)
    assert read(sdk, 3, "torque_enable")[0] == 1


def test_an_unreachable_goal_shows_as_saturated_current(emu, sdk):
    # The gripper's jaw stops at 60° (the model's range) while the servo may be told 90°: it stays at the
    # stop, short of its goal, drawing the stall current, as a servo pushing against an obstacle does.
    write(sdk, 6, "torque_enable", 1)
    write(sdk, 6, "goal_position", 2048 + 1024)
    emu.advance(1.5)
    present = read(sdk, 6, "present_position")[0]
    current = read(sdk, 6, "present_current")[0]
    assert (present - 2048) * X.resolution == pytest.approx(math.radians(60), abs=math.radians(1.5))
    assert current * X.current_unit == pytest.approx(EMULATED.stall_current, rel=0.05)
    assert read(sdk, 6, "moving")[0] == 0


def test_overload_detector_shuts_a_stalled_servo_down():
    with Emulator(arm_servos(), realtime=False, setup=BusSetup(overload_time=0.5)) as e:
        e.servo(6).write(A["torque_enable"], b"\x01")
        e.servo(6).write(A["goal_position"], (2048 + 1024).to_bytes(4, "little"))
        e.advance(0.3)
        assert e.servo(6).hardware_error == 0
        e.advance(1.0)
        assert e.servo(6).hardware_error == 1 << 5 and not e.servo(6).torque_on
        assert e.servo(1).hardware_error == 0


def test_fault_drop_corrupt_delay_silence(emu, sdk):
    port, ph = sdk
    emu.faults.drop = 1.0
    assert ph.read4ByteTxRx(port, 1, A["present_position"])[1] == dxl.COMM_RX_TIMEOUT
    emu.faults.drop = 0.0
    emu.faults.corrupt = 1.0
    assert ph.read4ByteTxRx(port, 1, A["present_position"])[1] == dxl.COMM_RX_CORRUPT
    emu.faults.corrupt = 0.0
    emu.faults.delay = 0.01
    start = time.perf_counter()
    assert ph.read4ByteTxRx(port, 1, A["present_position"])[1] == dxl.COMM_SUCCESS
    assert time.perf_counter() - start >= 0.01
    emu.faults.delay = 0.0
    emu.faults.silence(2, start=emu.now(), duration=0.5)
    assert ph.ping(port, 2)[1] == dxl.COMM_RX_TIMEOUT
    sr = dxl.GroupSyncRead(port, ph, A["present_position"], 4)
    for i in (1, 2, 3):
        sr.addParam(i)
    assert sr.txRxPacket() != dxl.COMM_SUCCESS
    emu.advance(0.6)
    assert ph.ping(port, 2)[1] == dxl.COMM_SUCCESS
    assert sr.txRxPacket() == dxl.COMM_SUCCESS


def test_fault_rates_are_fractions():
    faults = Faults(drop=0.3, seed=1)
    kept = sum(faults.mangle(b"\xff\xff\xfd\x00\x01\x04\x00\x55\x00\xa1\x0c") is not None for _ in range(2000))
    assert 0.65 < kept / 2000 < 0.75
    with pytest.raises(ValueError):
        Faults(drop=1.5)


def test_protocol1_ax12_bus():
    servos = [ServoSpec(1, "AX-12A", "base"), ServoSpec(2, "AX-12A", "wrist_roll")]
    ax = tables.model("AX-12A")
    with Emulator(servos, realtime=False) as e:
        port = dxl.PortHandler(e.port)
        assert port.openPort()
        ph = dxl.PacketHandler(1.0)
        sdk = (port, ph)
        assert ph.ping(port, 1) == (12, dxl.COMM_SUCCESS, 0)
        assert read(sdk, 2, "present_position", ax)[0] == 512
        assert write(sdk, 1, "torque_enable", 1, ax) == (dxl.COMM_SUCCESS, 0)
        sw = dxl.GroupSyncWrite(port, ph, ax.register("goal_position").address, 2)
        sw.addParam(1, [0x00, 0x03])                       # 768: +75°
        sw.addParam(2, [0x00, 0x01])                       # 256, but servo 2's torque is off
        assert sw.txPacket() == dxl.COMM_SUCCESS
        e.advance(1.5)
        assert abs(read(sdk, 1, "present_position", ax)[0] - 768) < 12
        assert read(sdk, 2, "present_position", ax)[0] == 512
        assert e.physics.position()[0] == pytest.approx(math.radians(75), abs=0.05)
        assert write(sdk, 1, "cw_angle_limit", 300, ax) == (dxl.COMM_SUCCESS, 0)
        assert write(sdk, 1, "goal_position", 100, ax)[1] == 0x02            # angle limit error bit
        assert write(sdk, 1, "status_return_level", 9, ax)[1] == 0x08        # range error bit
        port.closePort()


def test_tcp_socket_url_and_realtime_physics():
    class UrlPort(dxl.PortHandler):                        # PortHandler opens only device paths
        def setupPort(self, cflag_baud):
            self.ser = serial.serial_for_url(self.port_name, baudrate=self.baudrate, timeout=0)
            self.is_open = True
            self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
            return True

    with Emulator(arm_servos(), setup=BusSetup(wire_time=True), pty=False, tcp_port=0) as e:
        port = UrlPort(e.url)
        assert port.openPort()
        ph = dxl.PacketHandler(2.0)
        assert ph.ping(port, 5)[:2] == (1020, dxl.COMM_SUCCESS)
        assert ph.write1ByteTxRx(port, 5, A["torque_enable"], 1)[1] == 0
        assert ph.write4ByteTxRx(port, 5, A["goal_position"], 2048 + 512)[1] == 0
        deadline = time.perf_counter() + 3.0
        while time.perf_counter() < deadline:
            value, result, _ = ph.read4ByteTxRx(port, 5, A["present_position"])
            if result == dxl.COMM_SUCCESS and abs(value - (2048 + 512)) < 20:
                break
            time.sleep(0.05)
        assert abs(value - (2048 + 512)) < 20
        port.closePort()


def test_servos_hear_only_their_baud_rate(emu, sdk):
    port, ph = sdk
    assert port.setBaudRate(57600)
    assert ph.ping(port, 1)[1] == dxl.COMM_RX_TIMEOUT       # the bus runs at 1 Mbit/s
    assert port.setBaudRate(1_000_000)
    assert write(sdk, 1, "baud_rate", 4) == (dxl.COMM_SUCCESS, 0)   # servo 1 moves to 2 Mbit/s
    assert ph.ping(port, 1)[1] == dxl.COMM_RX_TIMEOUT
    assert ph.ping(port, 2)[1] == dxl.COMM_SUCCESS
    assert port.setBaudRate(2_000_000)
    assert ph.ping(port, 1)[:2] == (1020, dxl.COMM_SUCCESS)
    assert ph.ping(port, 2)[1] == dxl.COMM_RX_TIMEOUT


def test_reg_write_waits_for_action(emu, sdk):
    port, ph = sdk
    reg = X.register("profile_velocity")
    assert ph.regWriteTxRx(port, 5, reg.address, 4, list((55).to_bytes(4, "little")))[1] == 0
    assert read(sdk, 5, "registered_instruction")[0] == 1
    assert read(sdk, 5, "profile_velocity")[0] == 0
    assert ph.action(port, dxl.BROADCAST_ID) == dxl.COMM_SUCCESS     # (the SDK never waits for ACTION's status)
    emu.sync()
    assert read(sdk, 5, "profile_velocity")[0] == 55
    assert read(sdk, 5, "registered_instruction")[0] == 0


def test_factory_reset_options(emu, sdk):
    port, ph = sdk
    for dxl_id in (3, 4):
        write(sdk, dxl_id, "return_delay_time", 3)
        write(sdk, dxl_id, "max_position_limit", 3500)
    assert ph.factoryReset(port, 4, 0x02)[0] == dxl.COMM_SUCCESS       # all but ID and baud rate
    assert ph.factoryReset(port, 3, 0x01)[0] == dxl.COMM_SUCCESS       # all but ID: back to 57600 bit/s
    emu.advance(0.1)                                                   # they reboot
    assert read(sdk, 4, "return_delay_time")[0] == 250
    assert read(sdk, 4, "max_position_limit")[0] == 4095
    assert ph.ping(port, 3)[1] == dxl.COMM_RX_TIMEOUT
    assert port.setBaudRate(57600)
    assert ph.ping(port, 3)[:2] == (1020, dxl.COMM_SUCCESS)
    assert read(sdk, 3, "max_position_limit")[0] == 4095


def test_a_bad_crc_is_answered_with_a_crc_error(emu):
    from servotween.hardware import protocol as proto
    packet = bytearray(proto.instruction(2, proto.READ, bytes([132, 0, 4, 0])))
    packet[-1] ^= 0xFF
    with serial.Serial(emu.port, 1_000_000, timeout=0.5) as s:
        s.write(bytes(packet))
        reply = s.read(11)
    (status,) = proto.decode_all(reply)
    assert status.id == 2 and status.ok and status.params[0] == proto.ERR_CRC


def test_fast_sync_read_needs_a_model_that_has_it():
    servos = [ServoSpec(1, "MX-28", "base"), ServoSpec(2, "MX-28", "shoulder")]
    mx = tables.model("MX-28")
    with Emulator(servos, realtime=False) as e:
        port = dxl.PortHandler(e.port)
        assert port.openPort()
        ph = dxl.PacketHandler(2.0)
        sr = dxl.GroupSyncRead(port, ph, mx.register("present_position").address, 4)
        sr.addParam(1)
        sr.addParam(2)
        assert sr.txRxPacket() == dxl.COMM_SUCCESS
        assert sr.fastSyncRead() == dxl.COMM_RX_TIMEOUT
        assert ph.read2ByteTxRx(port, 1, mx.register("present_load").address)[1] == dxl.COMM_SUCCESS
        port.closePort()


def test_wire_time_at_9600_baud_makes_a_read_take_its_bytes():
    # 14 bytes out + 15 back at 9600 bit/s, 10 bits a byte: 30 ms on the wire, plus 0.5 ms return delay.
    with Emulator(arm_servos()[:1], realtime=False, setup=BusSetup(baud=9600, wire_time=True)) as e:
        port = dxl.PortHandler(e.port)
        assert port.openPort() and port.setBaudRate(9600)
        ph = dxl.PacketHandler(2.0)
        start = time.perf_counter()
        value, result, _ = ph.read4ByteTxRx(port, 1, A["present_position"])
        elapsed = time.perf_counter() - start
        assert result == dxl.COMM_SUCCESS and value == 2048
        assert elapsed >= (14 + 15) * 10 / 9600 + 0.0005
        port.closePort()


def test_wire_time_counts_packets_sent_back_to_back():
    # A sync write (no reply) and a read sent in one go at 9600 bit/s: the read's reply cannot start before
    # both packets are on the wire: (19 + 14) bytes out, 15 back, 10 bits each.
    from servotween.hardware import protocol as proto
    with Emulator(arm_servos()[:1], realtime=False, setup=BusSetup(baud=9600, wire_time=True)) as e:
        with serial.Serial(e.port, 9600, timeout=1.0) as s:
            write_goal = proto.instruction(proto.BROADCAST_ID, proto.SYNC_WRITE,
                                           bytes([116, 0, 4, 0, 1, 0, 8, 0, 0]))
            read_pos = proto.instruction(1, proto.READ, bytes([132, 0, 4, 0]))
            start = time.perf_counter()
            s.write(write_goal + read_pos)
            reply = s.read(15)
            elapsed = time.perf_counter() - start
    assert len(write_goal) == 19 and len(reply) == 15
    assert elapsed >= (19 + 14 + 15) * 10 / 9600 + 0.0005


# ------------------------------------------------------------------------------------------------- gains
def _hold_shoulder_against_gravity(emu, sdk, gains=None, seconds=3.0):
    """Torque on everywhere, the shoulder's goal 50° from where it starts (the arm leaning out, gravity pulling
    it down); with ``gains`` (name -> value) written to the shoulder first. Returns (goal - present in degrees
    every 10 ms, over ``seconds``)."""
    start = {sid: read(sdk, sid, "present_position")[0] for sid in range(1, 7)}
    for name, value in (gains or {}).items():
        assert write(sdk, 2, name, value) == (dxl.COMM_SUCCESS, 0)
    for sid in range(1, 7):
        assert write(sdk, sid, "torque_enable", 1) == (dxl.COMM_SUCCESS, 0)
    goal = start[2] + round(math.radians(50) / X.resolution)
    assert write(sdk, 2, "goal_position", goal) == (dxl.COMM_SUCCESS, 0)
    error = []
    for _ in range(round(seconds / 0.01)):
        emu.advance(0.01)
        error.append(math.degrees((goal - read(sdk, 2, "present_position")[0]) * X.resolution))
    return error


def test_factory_gains_are_the_mjcf_actuator_and_written_gains_map_as_the_e_manual_relates_them(emu, sdk):
    """K_P = P/128, K_I = I/65536, K_D = D/16 (X-series e-Manual), the I and D terms per 1 ms: against the
    XM430's factory P = 800, I = D = 0, which the MJCF actuator (kp 21 N·m/rad, kv 0.3 N·m·s/rad) stands for."""
    kp0, kv0 = 21.0, 0.3
    assert emu.physics.stiffness(1) == pytest.approx((kp0, kv0, 0.0))
    assert read(sdk, 2, "position_p_gain")[0] == 800
    for name, value in (("position_p_gain", 1600), ("position_i_gain", 400), ("position_d_gain", 2000)):
        assert write(sdk, 2, name, value) == (dxl.COMM_SUCCESS, 0)
    emu.advance(0.004)
    per_kp = kp0 / (800 / 128)                                 # N·m/rad per unit of K_P
    kp, kv, ki = emu.physics.stiffness(1)
    assert kp == pytest.approx(per_kp * 1600 / 128)
    assert kv == pytest.approx(kv0 + per_kp * (2000 / 16) * 1e-3)
    assert ki == pytest.approx(per_kp * (400 / 65536) / 1e-3)
    assert emu.physics.stiffness(2) == pytest.approx((kp0, kv0, 0.0))      # the other servos keep theirs
    port, ph = sdk
    assert ph.reboot(port, 2)[0] == dxl.COMM_SUCCESS            # RAM back to the factory values
    emu.advance(0.1)
    assert read(sdk, 2, "position_p_gain")[0] == 800
    assert emu.physics.stiffness(1) == pytest.approx((kp0, kv0, 0.0))


@pytest.mark.parametrize("gains, check", [
    ({"position_p_gain": 1600}, lambda e, e0: 0.4 < e / e0 < 0.6),          # twice as stiff: half the sag
    ({"position_p_gain": 3200}, lambda e, e0: 0.2 < e / e0 < 0.3),
    ({"position_i_gain": 1000}, lambda e, e0: e < 0.2 * e0),                # the integral takes the sag out
])
def test_higher_gains_give_a_smaller_tracking_error_under_the_same_load(gains, check):
    """Gravity on the leaning arm is the same load in each run; the shoulder's error once settled (the last
    half second) is what its gains make of it."""
    factory = _settled_error(None)
    assert factory > 2.0                                       # the factory gains sag by about 3°
    assert check(_settled_error(tuple(gains.items())), factory)


@functools.lru_cache(maxsize=None)
def _settled_error(gains):
    """The shoulder's mean |goal - present| (deg) over the last half second of 3 s holding against gravity."""
    with Emulator(arm_servos(), realtime=False) as e:
        port = dxl.PortHandler(e.port)
        assert port.openPort() and port.setBaudRate(1_000_000)
        error = _hold_shoulder_against_gravity(e, (port, dxl.PacketHandler(2.0)), dict(gains or ()))
        port.closePort()
    return abs(sum(error[-50:]) / 50)


def test_d_gain_damps_the_move(emu, sdk):
    error = _hold_shoulder_against_gravity(emu, sdk, {"position_d_gain": 2000}, seconds=1.0)
    with Emulator(arm_servos(), realtime=False) as e:
        port = dxl.PortHandler(e.port)
        assert port.openPort() and port.setBaudRate(1_000_000)
        factory = _hold_shoulder_against_gravity(e, (port, dxl.PacketHandler(2.0)), seconds=1.0)
        port.closePort()
    assert -min(error) < 0.8 * -min(factory)                   # less overshoot past the goal


def test_protocol1_compliance_slope_sets_the_stiffness():
    """AX-12A: the Compliance Slope steps (2, 4, …, 128); twice the slope is half the stiffness, the factory
    32 being the MJCF's."""
    ax = tables.model("AX-12A")
    with Emulator([ServoSpec(1, "AX-12A", "shoulder")], realtime=False) as e:
        port = dxl.PortHandler(e.port)
        assert port.openPort()
        sdk = (port, dxl.PacketHandler(1.0))
        kp0 = e.physics.stiffness(0)[0]
        for cw, ccw, factor in ((64, 64, 0.5), (16, 16, 2.0), (16, 64, 32 / 40), (32, 32, 1.0)):
            assert write(sdk, 1, "cw_compliance_slope", cw, ax) == (dxl.COMM_SUCCESS, 0)
            assert write(sdk, 1, "ccw_compliance_slope", ccw, ax) == (dxl.COMM_SUCCESS, 0)
            e.advance(0.004)
            assert e.physics.stiffness(0)[0] == pytest.approx(kp0 * factor)
        port.closePort()


def test_protocol1_present_load_is_in_units_of_a_tenth_of_a_percent():
    """AX-12A's Present Load (e-Manual): bits 0-9 the load in about 0.1 % of the stall torque, bit 10 the
    direction; the shoulder held against gravity reads its actuator's effort in those units."""
    ax = tables.model("AX-12A")
    with Emulator([ServoSpec(1, "AX-12A", "shoulder")], realtime=False, setup=BusSetup(initial={"shoulder": 0.6})) as e:
        port = dxl.PortHandler(e.port)
        assert port.openPort()
        sdk = (port, dxl.PacketHandler(1.0))
        goal = read(sdk, 1, "present_position", ax)[0]
        assert write(sdk, 1, "goal_position", goal, ax) == (dxl.COMM_SUCCESS, 0)
        assert write(sdk, 1, "torque_enable", 1, ax) == (dxl.COMM_SUCCESS, 0)
        e.advance(2.0)
        raw = read(sdk, 1, "present_load", ax)[0]
        effort = float(e.physics.effort()[0])
        assert abs(effort) > 0.05                                 # it holds a real load
        assert (raw & 0x3FF) == pytest.approx(abs(effort) / (0.001 * ax.stall_torque), abs=1.0)
        port.closePort()
