"""The real-time emulator answers from the servos' latest state (physics is stepped while the bus is idle, not
between a packet and its reply), keeps its rules on the wall clock, and reports its reply timing; lock-step
emulators are unchanged. No assertion here is about how fast anything is (the benchmark measures that)."""

from __future__ import annotations

import math
import time

import pytest

dxl = pytest.importorskip("dynamixel_sdk")

from servotween.hardware import tables  # noqa: E402
from servotween.sim.emulator import BusSetup, Emulator, ServoSpec, spawn  # noqa: E402
from servotween.sim.emulator import emulator as emulator_module  # noqa: E402

from _dxl import warm_up  # noqa: E402

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]
X = tables.model("XM430-W350")
GOAL, PRESENT = X.register("goal_position").address, X.register("present_position").address


@pytest.fixture(autouse=True)
def patient_sdk(monkeypatch):
    """The emulator shares this process: give the SDK's replies 102 ms (see test_emulator_sdk)."""
    monkeypatch.setattr(dxl.port_handler, "LATENCY_TIMER", 50)


def servos(n: int = 6) -> list[ServoSpec]:
    return [ServoSpec(i + 1, "XM430-W350", joint) for i, joint in enumerate(ARM[:n])]


def open_sdk(port_name: str):
    port = dxl.PortHandler(port_name)
    assert port.openPort() and port.setBaudRate(1_000_000)
    return port, dxl.PacketHandler(2.0)


def retried(call, attempts: int = 5):
    """``call()``'s result (SDK style, the COMM result first or alone) once it succeeds: the emulator shares
    this process, and a loaded machine can keep it from answering within the SDK's timeout."""
    for _ in range(attempts):
        out = call()                                    # (value, result, error) or (result, error)
        if out[1 if len(out) == 3 else 0] == dxl.COMM_SUCCESS:
            return out
    raise AssertionError(f"no success in {attempts} attempts: {out!r}")


def record(emu: Emulator) -> list[tuple[str, float]]:
    """Log, in order, the bytes read, each packet handled (with the servos' sample time then), each physics
    advance and each reply written."""
    events: list[tuple[str, float]] = []
    bus, handle, advance = emu.bus, emu.bus.handle, emu.bus.advance

    def handling(packet, *args, **kwargs):
        events.append(("handle", bus.sampled))
        return handle(packet, *args, **kwargs)

    def advancing(now):
        advance(now)
        events.append(("advance", bus.sampled))

    bus.handle, bus.advance = handling, advancing
    for endpoint in emu._endpoints:
        read, write = endpoint.read, endpoint.write

        def reading(read=read):
            data = read()
            if data:
                events.append(("read", bus.sampled))
            return data

        def writing(data, write=write):
            events.append(("write", bus.sampled))
            write(data)

        endpoint.read, endpoint.write = reading, writing
    return events


def test_realtime_replies_come_from_the_latest_sample_and_physics_steps_between(monkeypatch):
    # With the catch-up rules out of play, nothing may step physics between a packet and its reply.
    monkeypatch.setattr(emulator_module, "MAX_LAG_S", math.inf)
    monkeypatch.setattr(emulator_module, "CATCH_UP_S", math.inf)
    with Emulator(servos(), setup=BusSetup(wire_time=True)) as emu:
        events = record(emu)
        port, ph = open_sdk(emu.port)
        try:
            retried(lambda: ph.write1ByteTxRx(port, 3, X.register("torque_enable").address, 1))
            retried(lambda: ph.write4ByteTxRx(port, 3, GOAL, 2048 + 300))
            values = []
            for _ in range(40):
                value, result, _ = ph.read4ByteTxRx(port, 3, PRESENT)
                if result == dxl.COMM_SUCCESS:
                    values.append(value)
                else:                                             # a reply that came too late for the SDK
                    time.sleep(0.1)
                    port.clearPort()
                time.sleep(0.01)                                  # idle bus: physics catches up meanwhile
        finally:
            port.closePort()
    log = list(events)
    replies = [k for k, (kind, _) in enumerate(log) if kind == "write"]
    assert len(replies) >= 40 and len(values) >= 20
    for k in replies:                                 # back to the bytes of the packet this reply answers
        j = max(i for i in range(k) if log[i][0] == "read")
        assert [kind for kind, _ in log[j:k + 1]] == ["read", "handle", "write"], log[j:k + 1]
        assert log[j][1] == log[k][1]                             # the sample it was computed from
    assert any(kind == "advance" for kind, _ in log[replies[0]:replies[-1]])
    samples = [t for kind, t in log if kind == "handle"]
    assert samples == sorted(samples) and samples[-1] > samples[0] + 0.2     # physics followed the wall clock
    assert values[-1] > values[0] + 100                           # and the joint moved towards its goal


def test_realtime_rules_use_the_wall_clock_not_the_sample():
    # A servo silenced from now on is silent at once, although the physics sample may trail the clock.
    with Emulator(servos(2)) as emu:
        port, ph = open_sdk(emu.port)
        try:
            retried(lambda: ph.ping(port, 2))
            emu.faults.silence(2, emu.now(), 30.0)
            assert ph.ping(port, 2)[1] == dxl.COMM_RX_TIMEOUT
            retried(lambda: ph.ping(port, 1))
            assert emu.bus.now >= emu.bus.sampled
        finally:
            port.closePort()


def test_timing_report_counts_replies_and_resets():
    with Emulator(servos(2), setup=BusSetup(wire_time=True)) as emu:
        emu.timing()
        port, ph = open_sdk(emu.port)
        try:
            for _ in range(5):
                retried(lambda: ph.ping(port, 1))
            assert ph.syncWriteTxOnly(port, GOAL, 4, [1, 0, 8, 0, 0], 5) == dxl.COMM_SUCCESS  # no reply
            emu.sync()
            sent = emu.packets
        finally:
            port.closePort()
        timing = emu.timing()
        assert timing["replies"] == sent - 1 >= 5                # every packet but the sync write
        assert 0.0 <= timing["late_p50"] <= timing["late_p99"] <= timing["late_max"]
        assert timing["lag_p50"] <= timing["lag_max"]
        again = emu.timing()
        assert again["replies"] == 0 and math.isnan(again["late_p99"])


@pytest.mark.parametrize("catch_up_s", [math.inf, -1.0], ids=["never", "always"])
def test_a_packet_is_handled_after_physics_catches_up_only_when_it_trails_by_more_than_catch_up_s(
        monkeypatch, catch_up_s):
    # CATCH_UP_S = inf: no packet ever waits for physics; -1: every packet does (its servos' state is then the
    # wall clock's, not the last idle piece's), and the report counts each.
    monkeypatch.setattr(emulator_module, "CATCH_UP_S", catch_up_s)
    with Emulator(servos(2)) as emu:
        events = record(emu)
        port, ph = open_sdk(emu.port)
        try:
            emu.timing()
            for _ in range(5):
                retried(lambda: ph.ping(port, 1))
            sent = emu.packets
        finally:
            port.closePort()
        timing = emu.timing()
    kinds = [kind for kind, _ in events]
    if catch_up_s == math.inf:
        assert timing["catch_ups"] == 0
    else:
        assert timing["catch_ups"] >= kinds.count("read") >= 1
        for k, kind in enumerate(kinds):                  # before each packet: physics brought up to date
            if kind == "handle":
                j = max(i for i in range(k) if kinds[i] == "read")
                assert "advance" in kinds[max(0, j - 1):k], kinds[max(0, j - 1):k + 1]
    assert sent >= 5


def test_lockstep_time_moves_only_by_advance():
    with Emulator(servos(2), realtime=False) as emu:
        port, ph = open_sdk(emu.port)
        try:
            for _ in range(3):
                retried(lambda: ph.read4ByteTxRx(port, 1, PRESENT))
            assert emu.bus.now == emu.bus.sampled == 0.0
            emu.advance(0.25)
            assert emu.bus.now == emu.bus.sampled == 0.25 and emu.physics.time == pytest.approx(0.25)
            retried(lambda: ph.ping(port, 2))
            assert emu.bus.now == 0.25
            emu.sync()
        finally:
            port.closePort()
        timing = emu.timing()
        assert timing["replies"] == emu.packets >= 4 and math.isnan(timing["lag_p50"])


def test_an_emulator_process_reports_its_timing_on_request():
    with spawn(servos(2), "--wire-time") as emu:
        warm_up(emu.port)
        port, ph = open_sdk(emu.port)
        sent = 0

        def ping():
            nonlocal sent
            sent += 1
            return ph.ping(port, 2)

        try:
            emu.timing()                                          # what start-up took
            for _ in range(3):
                retried(ping)
        finally:
            port.closePort()
        timing = emu.timing()
        assert timing["replies"] == sent >= 3                    # every PING answered, late or not, counted once
        assert 0.0 <= timing["late_p50"] <= timing["late_p99"] <= timing["late_max"] < math.inf
        assert set(timing) >= {"late_p50", "late_p99", "late_max", "lag_p50", "lag_p99", "lag_max", "catch_ups"}
