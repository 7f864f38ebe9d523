"""``rfc2217://`` ports: the real dynamixel-sdk through pyserial's RFC 2217 client, a test RFC 2217 server
(pyserial's PortManager, :mod:`_rfc2217`) and the emulator's pseudo-terminal behind it, the emulator in its own
process as a serial server's bus would be."""

from __future__ import annotations

import pytest

from servotween.controller.cli.main import main
from servotween.hardware.backend import DynamixelBackend
from servotween.hardware.port import PROGRAM_SLACK_S
from servotween.hardware.scan import scan
from servotween.hardware.settings import BusSettings, ServoJoint
from servotween.sim.emulator import spawn

from _dxl import ARM, arm_servos, dxl_config, favour, warm_up
from _rfc2217 import Rfc2217Server
from _telemetry import read_telemetry
from test_dynamixel_cli import WAVE

pytestmark = pytest.mark.filterwarnings("ignore:set(Daemon|Name)\\(\\) is deprecated:DeprecationWarning")  # pyserial's


@pytest.fixture(scope="module")
def served():
    with spawn(arm_servos()) as emu:
        favour(emu.proc.pid)
        warm_up(emu.port)
        with Rfc2217Server(emu.port) as server:
            yield server


def test_play_through_an_rfc2217_server(tmp_path, served, capsys):
    anim = tmp_path / "wave.yaml"
    anim.write_text(WAVE)
    robot = dxl_config(tmp_path, served.url, rate_hz=50, no_reply_ms=2000)
    telemetry = tmp_path / "t.csv"
    code = main(["play", str(anim), "--robot", str(robot), "--telemetry", str(telemetry)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert served.baudrates[-1] == 1_000_000             # the config's baud rate, set on the far end's line
    header, rows, faults = read_telemetry(telemetry)
    assert sum(bool(f) for f in faults) <= 0.05 * len(faults), faults      # the readings arrive in their ticks
    for joint, last in (("base", -10), ("elbow", 10), ("gripper", 5)):
        assert rows[-1, header.index(f"{joint}.cmd")] == pytest.approx(last)
        assert abs(rows[-1, header.index(f"{joint}.meas")] - last) < 2.0      # measured on the servo


def test_the_reply_timeout_on_an_rfc2217_port_comes_from_its_measured_round_trip(served):
    lines: list[str] = []
    b = DynamixelBackend([ServoJoint(name, i + 1, "XM430-W350") for i, name in enumerate(ARM)],
                         BusSettings(served.url), 50, info=lines.append, warn=lines.append)
    b.open()
    try:
        port = b._port
        assert port is not None
        # measured, not assumed: the far end answers within a few ms, and a missing reply costs the bytes'
        # time, twice that latency and the slack of a port a program answers (not the SDK's 34 ms)
        assert b.latency is not None and b.latency.source.startswith("measured") and b.latency.network
        assert port.latency_s == b.latency.ms / 1000 < 0.005
        timeout = port.reply_time(15)
        assert timeout == pytest.approx(15 * port.byte_s + 2 * port.latency_s + PROGRAM_SLACK_S)
        assert f"latency {port.latency_s * 1e3:g} ms" in lines[-1], lines
        state = b.read_state()
        b.write_goals(state.position)
        b.set_torque(True)
        fresh = 0
        for _ in range(20):
            state = b.read_state()
            fresh += state.stale is None
            b.write_goals(state.position)
        assert fresh >= 18
    finally:
        b.close()


def test_scan_through_rfc2217_sets_each_baud_rate_on_the_far_end(served):
    # the emulator's servos listen at 1 Mbps: at 57600 bps over RFC 2217 they hear garbage, as on a real line
    found = scan(served.url, [57600, 1_000_000], [2])
    assert [(f.servo_id, f.baudrate, f.baud_confirmed) for f in found] == [(i, 1_000_000, True) for i in range(1, 7)]
    assert served.baudrates[-2:] == [57600, 1_000_000]
