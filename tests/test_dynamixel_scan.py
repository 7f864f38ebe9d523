"""`servotween scan` when reads fail: every servo is listed once, whatever its reads do.

The emulator serves TCP (``socket://``), a link with no line speed, so every servo answers a PING at every
baud rate and only its Baud Rate item tells the rates apart.
"""

from __future__ import annotations

from collections import Counter

from servotween.controller.cli.main import main
from servotween.hardware.scan import scan
from servotween.sim.emulator import BusSetup, Emulator

from _dxl import arm_servos


def test_a_baud_rate_item_that_cannot_be_read_does_not_list_a_servo_twice(capsys):
    # ID 1 at Status Return Level 0 answers PING only: every READ of its Baud Rate item times out
    with Emulator(arm_servos()[:2], tcp_port=0, pty=False) as emu:
        emu.servo(1).regs.set("status_return_level", 0)
        assert main(["scan", "--port", emu.url, "--baud", "57600", "1000000", "--protocol", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split() for line in out] == [
        ["ID", "model", "firmware", "baud", "protocol"],
        ["2", "XM430-W350", "46", "1000000", "2"],            # confirmed by its item (and not at 57600)
        ["1", "XM430-W350", "46", "57600?", "2"]]             # once, at the first rate it answered, unconfirmed


def test_lost_replies_never_list_a_servo_twice_nor_at_a_rate_its_baud_rate_item_refutes():
    with Emulator(arm_servos()[:3], tcp_port=0, pty=False) as emu:
        emu.faults.__init__(drop=0.6, seed=1)                   # 60 % of status packets lost, a seeded draw
        found = scan(emu.url, [57600, 1_000_000], [2])
    counts = Counter(f.servo_id for f in found)
    assert set(counts) <= {1, 2, 3} and all(n == 1 for n in counts.values()), found
    for f in found:
        assert f.baudrate == 1_000_000 or not f.baud_confirmed, f


def test_scan_with_a_robot_config_tries_its_baud_rate_first_and_says_what_it_tries(tmp_path, capsys):
    from _dxl import dxl_config

    with Emulator(arm_servos()[:2], realtime=False, setup=BusSetup(baud=57600)) as emu:
        robot = dxl_config(tmp_path, emu.port, baudrate=57600)           # its port, too: no --port needed
        assert main(["scan", "--robot", str(robot), "--baud", "1000000", "57600", "--protocol", "2"]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [f"servotween: scanning {emu.port} at 57600 bit/s, protocol 2 (1 of 2)",
                                         f"servotween: scanning {emu.port} at 1000000 bit/s, protocol 2 (2 of 2)"]
    assert [line.split() for line in captured.out.splitlines()] == [
        ["ID", "model", "firmware", "baud", "protocol"],
        ["1", "XM430-W350", "46", "57600", "2"], ["2", "XM430-W350", "46", "57600", "2"]]


def test_scan_needs_a_port_from_the_command_line_or_the_config(tmp_path, capsys):
    robot = tmp_path / "r.yaml"
    robot.write_text("name: r\nbackend: sim\nsim: {model: builtin}\njoints:\n  base: {id: 1}\n")
    assert main(["scan", "--robot", str(robot)]) == 2
    assert capsys.readouterr().err == ("servotween: scan: give --port, or a --robot config whose dynamixel.port "
                                       "names one\n")
