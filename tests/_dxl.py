"""Helpers of the Dynamixel tests: the real dynamixel-sdk against the emulator, a log of what it heard."""

from __future__ import annotations

import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from servotween.controller.document.bundled import DEFAULT_ROBOT, bundled_path
from servotween.hardware import protocol as p
from servotween.sim.emulator import Emulator, ServoSpec

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]
TEST_SLACK_S = 0.03
"""Reply slack of backends opened directly in a test: the emulator shares this process (and the machine)."""


def arm_servos(model: str = "XM430-W350", ids=None) -> list[ServoSpec]:
    return [ServoSpec(i + 1 if ids is None else ids[i], model, joint) for i, joint in enumerate(ARM)]


@dataclass(frozen=True)
class Heard:
    """One instruction packet the emulator received: when (emulator seconds), and what."""

    time: float
    id: int
    instruction: int
    params: bytes

    def register_write(self) -> tuple[int, bytes] | None:
        """(address, data) of a Protocol 2.0 WRITE."""
        if self.instruction != p.WRITE:
            return None
        return struct.unpack("<H", self.params[:2])[0], self.params[2:]

    def sync_write(self) -> tuple[int, dict[int, bytes]] | None:
        """(address, ID → data) of a Protocol 2.0 SYNC WRITE."""
        if self.instruction != p.SYNC_WRITE:
            return None
        address, length = struct.unpack("<HH", self.params[:4])
        body = self.params[4:]
        return address, {body[k]: body[k + 1:k + 1 + length] for k in range(0, len(body), 1 + length)}


def listen(emu: Emulator) -> list[Heard]:
    """Record every instruction packet ``emu`` handles from now on (the list grows as it hears them)."""
    heard: list[Heard] = []
    lock = threading.Lock()
    handle = emu.bus.handle

    def recording(packet, *args, **kwargs):
        if packet.ok:
            with lock:
                heard.append(Heard(emu.now(), packet.id, packet.instruction, bytes(packet.params)))
        return handle(packet, *args, **kwargs)

    emu.bus.handle = recording
    return heard


def favour(pid: int) -> None:
    """Run process ``pid`` (an emulator standing in for hardware, which is never descheduled) at nice -10 where
    permitted, so that a busy machine delays its replies less."""
    import os

    try:
        os.setpriority(os.PRIO_PROCESS, pid, -10)
    except OSError:
        pass


def warm_up(port: str, servo_id: int = 1, protocol: float = 2.0, timeout: float = 5.0) -> None:
    """Ping ``servo_id`` until it answers promptly three times in a row: an emulator process that has just
    started first brings its physics up to the wall clock."""
    import time

    import dynamixel_sdk

    from servotween.hardware.port import UrlPortHandler

    handler = UrlPortHandler(port, slack_s=0.1)
    handler.setBaudRate(1_000_000)
    ph = dynamixel_sdk.PacketHandler(protocol)
    try:
        quick, end = 0, time.monotonic() + timeout
        while quick < 3 and time.monotonic() < end:
            t = time.perf_counter()
            _, result, _ = ph.ping(handler, servo_id)
            quick = quick + 1 if result == dynamixel_sdk.COMM_SUCCESS and time.perf_counter() - t < 0.005 else 0
    finally:
        handler.close()


def dxl_config(tmp_path: Path, port: str, *, rate_hz: float = 50, name: str = "dxl.yaml", edit=None,
               **dynamixel) -> Path:
    """The bundled arm's config with ``backend: dynamixel`` on ``port`` (plus ``dynamixel`` settings)."""
    doc = yaml.safe_load(bundled_path(DEFAULT_ROBOT).read_text())
    doc["backend"] = "dynamixel"
    doc["rate_hz"] = rate_hz
    doc["dynamixel"].update(port=port, **dynamixel)
    if edit is not None:
        edit(doc)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def line_of(path: Path, text: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if text in line)


def start_play(*argv) -> subprocess.Popen:
    """``servotween play ARGV...`` in its own process (text pipes for its output, no standard input)."""
    cmd = [sys.executable, "-m", "servotween.controller.cli", "play", *map(str, argv)]
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def wait_until_powered(proc: subprocess.Popen, emu: Emulator, timeout: float = 60.0) -> None:
    """Wait until every emulated servo has torque on (the play has started), failing with the process's
    output if it ends first or ``timeout`` s pass."""
    end = time.monotonic() + timeout
    while not all(s.torque_on for s in emu.bus.servos):
        assert proc.poll() is None and time.monotonic() < end, proc.communicate()
        time.sleep(0.005)
