"""`servotween play` and `servotween scan` on Dynamixel servos: the real dynamixel-sdk against the emulator.

The emulator runs in a thread of the test's process (so the test can read what it heard and inject faults at
a moment of its choosing); the configs give the adapter a latency of 10 ms so that reply timeouts allow for
the shared interpreter and a busy machine.
"""

from __future__ import annotations

import struct
import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest

from servotween.controller.document.bundled import DEFAULT_ROBOT, bundled_path
from servotween.controller.cli.main import main
from servotween.sim.emulator import Emulator, ServoSpec, spawn

from _dxl import ARM, arm_servos, dxl_config, favour, line_of, listen, warm_up
from _telemetry import read_telemetry

ARM_YAML = bundled_path(DEFAULT_ROBOT)
TICK_DEG = 360.0 / 4096
LATENCY_MS = 10
WAVE = """\
name: wave
keyframes:
  - t: 0.0
    pose: {base: 0, elbow: 0, gripper: 0}
  - t: 1.0
    pose: {base: 25, elbow: -20, gripper: 20}
    ease: in_out
  - t: 2.0
    pose: {base: -10, elbow: 10, gripper: 5}
    ease: in_out
"""


@pytest.fixture
def emu():
    with Emulator(arm_servos()) as e:
        yield e


@pytest.fixture
def wave(tmp_path):
    path = tmp_path / "wave.yaml"
    path.write_text(WAVE)
    return path


def config(tmp_path, emu, **kw):
    kw.setdefault("latency_ms", LATENCY_MS)
    return dxl_config(tmp_path, emu.port, **kw)


@contextmanager
def after_torque_on(emu, delay: float, action):
    """Run ``action`` ``delay`` seconds after every emulated servo has torque on (the run has started), in a
    thread, while the body runs."""
    done = threading.Event()

    def watch():
        while not done.is_set() and not all(s.torque_on for s in emu.bus.servos):
            time.sleep(0.005)
        if not done.wait(delay):
            action()

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def goal_ticks(heard, sid: int) -> list[int]:
    """The Goal Position of ``sid`` in every Sync Write the emulator heard, in order."""
    out = []
    for h in heard:
        sync = h.sync_write()
        if sync is not None and sync[0] == 116:
            out.append(struct.unpack("<i", sync[1][sid])[0])
    return out


def test_play_on_the_wire_follows_the_animation(tmp_path, emu, wave, capsys):
    robot = config(tmp_path, emu, no_reply_ms=2000)
    heard = listen(emu)
    telemetry = tmp_path / "t.csv"
    code = main(["play", str(wave), "--robot", str(robot), "--telemetry", str(telemetry)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "servotween: bus budget: 11.20 ms on the wire per cycle of 20.00 ms (56 %): 6 servos at 1 Mbps, " \
           "Sync Write + Fast Sync Read, return delay 0 µs, latency 10 ms; at most 89 Hz" in err
    header, rows, _ = read_telemetry(telemetry)
    for sid, joint in ((1, "base"), (3, "elbow"), (6, "gripper")):
        wire = np.array(goal_ticks(heard, sid)[1:])             # the first one latches the pose at torque-on
        cmd = rows[:, header.index(f"{joint}.cmd")]
        target = rows[:, header.index(f"{joint}.target")]
        assert len(wire) == len(cmd)
        assert np.abs((wire - 2048) * TICK_DEG - cmd).max() <= TICK_DEG      # every command went out, in order
        assert np.abs(cmd - target).max() < 1e-6                             # a feasible animation: unchanged
    last = {"base": -10, "elbow": 10, "gripper": 5}
    for sid, joint in ((1, "base"), (3, "elbow"), (6, "gripper")):
        assert goal_ticks(heard, sid)[-1] == 2048 + round(last[joint] / TICK_DEG)
    end = time.monotonic() + 2.0                     # the servos get there (the last command is at rest)
    while time.monotonic() < end and not all(arrived(emu, sid, last[j]) for sid, j in ((1, "base"), (3, "elbow"),
                                                                                    (6, "gripper"))):
        time.sleep(0.01)
    for sid, joint in ((1, "base"), (3, "elbow"), (6, "gripper")):
        assert arrived(emu, sid, last[joint]), joint


def arrived(emu, sid: int, degrees: float) -> bool:
    return abs((emu.servo(sid).regs.get("present_position") - 2048) * TICK_DEG - degrees) < 2.0


def test_port_on_the_bundled_simulated_arm_makes_it_a_dynamixel_robot():
    from servotween.controller.session.backends import Connection, make_robot
    from servotween.controller.document.config import load_robot_config
    from servotween.hardware.backend import DynamixelBackend

    config = load_robot_config(ARM_YAML)                       # backend: sim, unchanged
    assert config.backend == "sim"
    backend = make_robot(config, Connection(port="socket://127.0.0.1:9", rate_hz=100)).backend
    assert isinstance(backend, DynamixelBackend)
    assert [(j.name, j.servo_id) for j in backend.joints] == [(name, i + 1) for i, name in enumerate(ARM)]
    assert backend._bus.port == "socket://127.0.0.1:9" and backend._bus.baudrate == 1_000_000
    assert [e.name for e in backend._expected] == ["XM430-W350"] * 6


def test_play_port_on_the_simulated_arm_config_drives_its_twin(tmp_path, wave, capsys):
    # the bundled arm.yaml (backend: sim) with --port plays on the servos with the same IDs; the emulator runs
    # in its own process here, as a real bus would (the copy only waits longer for a reply: the machine is busy)
    robot = tmp_path / "arm.yaml"
    robot.write_text(ARM_YAML.read_text().replace("  protocol: 2\n", "  protocol: 2\n  no_reply_ms: 2000\n"))
    assert "backend: sim" in robot.read_text() and "no_reply_ms: 2000" in robot.read_text()
    telemetry = tmp_path / "t.csv"
    with spawn(arm_servos()) as emu:
        favour(emu.proc.pid)
        warm_up(emu.port)
        code = main(["play", str(wave), "--robot", str(robot), "--port", emu.port, "--telemetry", str(telemetry)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "servotween: bus budget: 1.20 ms on the wire per cycle of 10.00 ms (12 %): 6 servos" in err
    # the command that measures the lead, as the user can run it: the robot and the port as given
    assert f"measure it with `servotween identify --robot {robot} --port {emu.port}`" in err
    header, rows, _ = read_telemetry(telemetry)
    for joint, last in (("base", -10), ("elbow", 10), ("gripper", 5)):
        assert rows[-1, header.index(f"{joint}.cmd")] == pytest.approx(last)
        assert abs(rows[-1, header.index(f"{joint}.meas")] - last) < 2.0      # measured on the servo


def test_a_silenced_servo_stops_the_others_smoothly_and_exits_3_naming_it(tmp_path, emu, wave, capsys):
    robot = config(tmp_path, emu, no_reply_ms=300)    # silent for 60 s; a busy machine's stall is shorter
    telemetry = tmp_path / "t.csv"
    with after_torque_on(emu, 0.6, lambda: emu.faults.silence(3, emu.now(), 60.0)):
        code = main(["play", str(wave), "--robot", str(robot), "--telemetry", str(telemetry), "--speed", "0.5"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert err[-1].startswith("servotween: joint 'elbow' (ID 3): no reply (no status packet from ID 3 for"), err
    assert err[-1].endswith("stopping smoothly")
    header, rows, _ = read_telemetry(telemetry)
    faults = [i for i, f in enumerate(rows_faults(telemetry)) if "elbow:no_reply" in f]
    assert faults
    base = rows[:, header.index("base.cmd")]
    dt = np.diff(rows[:, 0])
    velocity = np.diff(base) / dt
    assert abs(velocity[faults[0] - 1]) > 5.0                  # base was moving when the fault came
    assert abs(velocity[-1]) < 1e-6                            # ... and came to rest
    accel = np.abs(np.diff(velocity) / dt[1:])
    assert accel.max() <= 900 * 1.001                          # without a velocity step (its limit: 900 °/s²)
    assert rows[-1, 0] - rows[faults[0], 0] < 1.5              # a stop, not the rest of the animation


def rows_faults(path) -> list[str]:
    import csv

    with open(path, newline="") as f:
        return [row["faults"] for row in csv.DictReader(f)]


def test_an_overload_is_named_and_ends_the_run_with_exit_3(tmp_path, emu, wave, capsys):
    robot = config(tmp_path, emu, no_reply_ms=2000)          # a busy machine's late reply is not the subject
    with after_torque_on(emu, 0.6, lambda: emu.faults.overload(2, emu.now())):
        code = main(["play", str(wave), "--robot", str(robot)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert err[-1].startswith("servotween: joint 'shoulder' (ID 2): overload (Hardware Error Status 0x20 on ID 2)")


def test_a_servo_that_does_not_answer_is_exit_3_naming_the_joint_and_id(tmp_path, emu, wave, capsys):
    robot = config(tmp_path, emu, edit=lambda d: d["joints"]["elbow"].update(id=9))
    assert main(["play", str(wave), "--robot", str(robot)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len([e for e in err if not e.startswith("servotween: warning")]) == 1
    assert err[-1].startswith(f"servotween: joint 'elbow': no servo answers at ID 9 on {emu.port} (1000000 bps, "
                              "protocol 2): There is no status packet; check the power, the wiring, the ID and the "
                              "baud rate (`servotween scan --port"), err
    assert not any(s.torque_on for s in emu.bus.servos)


@pytest.mark.parametrize("edit, where, message", [
    (lambda d: d["joints"]["gripper"].update(model="XL430-W250"), "  gripper:",
     "ID 6 is a XM430-W350, not the XL430-W250 the config names"),
    (lambda d: d.update(rate_hz=120), "rate_hz:", "rate_hz: 120 Hz is more than the bus carries: 6 servos at "
                                                  "1000000 bps with Fast Sync Read keep the wire busy 11.20 ms per "
                                                  "cycle, so at most 89 Hz"),
])
def test_setup_problems_are_one_line_at_the_config_line_exit_2(tmp_path, emu, wave, capsys, edit, where, message):
    robot = config(tmp_path, emu, edit=edit)
    assert main(["play", str(wave), "--robot", str(robot)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len([e for e in err if not e.startswith("servotween: warning")]) == 1
    assert err[-1].startswith(f"servotween: {robot}:{line_of(robot, where)}:") and message in err[-1]
    assert not any(s.torque_on for s in emu.bus.servos)


def test_a_rate_flag_above_the_bus_limit_is_refused(tmp_path, emu, wave, capsys):
    robot = config(tmp_path, emu)
    assert main(["play", str(wave), "--robot", str(robot), "--rate", "100"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("servotween: --rate 100 Hz is more than the bus carries: 6 servos at 1000000 bps with Fast "
                   "Sync Read keep the wire busy 11.20 ms per cycle, so at most 89 Hz; lower the rate, or raise "
                   "the baud rate")


def test_play_on_a_protocol_1_ax12a_bus(tmp_path, wave, capsys):
    servos = [ServoSpec(i + 1, "AX-12A", joint) for i, joint in enumerate(ARM)]

    def ax(doc):
        doc["dynamixel"]["protocol"] = 1
        for joint in doc["joints"].values():
            joint["model"] = "AX-12A"
            joint["limits"].update(min=max(joint["limits"]["min"], -145), max=min(joint["limits"]["max"], 145))

    with Emulator(servos) as emu:
        heard = listen(emu)
        robot = config(tmp_path, emu, edit=ax, rate_hz=10, latency_ms=5, no_reply_ms=2000)
        assert main(["play", str(wave), "--robot", str(robot), "--speed", "2"]) == 0
        err = capsys.readouterr().err
        assert "Sync Write + one READ per servo (Protocol 1.0)" in err
        sync = [h for h in heard if h.instruction == 0x83]
        assert sync and sync[-1].params[:2] == bytes([30, 2])
        body = sync[-1].params[2:]
        goals = {body[k]: body[k + 1] | body[k + 2] << 8 for k in range(0, len(body), 3)}
        res = 300 / 1024
        assert goals[1] == 512 + round(-10 / res) and goals[3] == 512 + round(10 / res)


def test_scan_lists_the_servos(capsys):
    with Emulator(arm_servos()[:2] + [ServoSpec(11, "XL430-W250", "elbow")], realtime=False) as emu:
        assert main(["scan", "--port", emu.port, "--baud", "1000000", "--protocol", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split() for line in out] == [
        ["ID", "model", "firmware", "baud", "protocol"],
        ["1", "XM430-W350", "46", "1000000", "2"],
        ["2", "XM430-W350", "46", "1000000", "2"],
        ["11", "XL430-W250", "46", "1000000", "2"]]


def test_scan_finding_nothing_is_exit_3(capsys):
    with Emulator([ServoSpec(1, "AX-12A", "base")], realtime=False) as emu:
        assert main(["scan", "--port", emu.port, "--baud", "1000000", "--protocol", "2"]) == 3
    assert "no servo answered on" in capsys.readouterr().err
