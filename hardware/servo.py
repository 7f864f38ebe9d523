"""One Dynamixel servo once the bus is open: what the backend knows about it (:class:`Servo`), its confirmed
one-register transactions (:class:`ServoLink`), and bringing it to a known state (:func:`configure`, at start-up
and after a reboot)."""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np
from dynamixel_sdk import PacketHandler

from servotween.controller.engine.backend import BackendError
from servotween.controller.errors import SetupError

from . import tables
from .bus import read_register, write_register
from .port import PATIENT_SLACK_S, UrlPortHandler
from .settings import BusSettings, ServoJoint

STARTUP_ATTEMPTS = 3
"""Tries of each start-up transaction before it counts as failed."""
POSITION_MODE = 3
HEALTH_ITEMS = ("present_temperature", "present_current", "present_load", "bus_watchdog")
"""The items the low-rate health reads go round, those a model has (:mod:`.health`)."""


def sdk_words(text: str) -> str:
    """dynamixel-sdk's text for a failed transaction, as part of a sentence."""
    return text.rstrip("!") if text else "no status packet"


@dataclass
class Servo:
    """What the backend knows about one servo once open (ticks in the servo's own units)."""

    joint: ServoJoint
    table: tables.ModelTable
    index: int = 0                     # the joint's index
    firmware: int = 0
    tick_low: int = 0
    tick_high: int = 0
    torque: bool = False
    watchdog: int = 0                  # armed value (20 ms units), 0 when off
    error_bits: int = 0                # latched hardware error bits, as last read
    error_read_at: float = -math.inf   # when they were read (time.perf_counter, s)
    reboot_at: float | None = None     # when a REBOOT was sent, until the servo is back
    torque_at_reboot: bool = False     # whether torque was on when the REBOOT went out (to restore it)
    gains: tuple[int, int, int] | None = None     # Position P, I, D Gain last written (RAM: lost on reboot)
    health_items: list[str] = field(default_factory=list)
    goals: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)
    """Last goal written (ticks) of every joint (int64, shape (n,)), shared with the backend's Sync Write: this
    servo's ``goal`` is at ``index``."""
    holds: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool), repr=False)
    """Per joint (bool, shape (n,)), shared like ``goals``: this servo's ``held`` is at ``index``."""

    def __post_init__(self) -> None:
        if len(self.goals) <= self.index:
            self.goals = np.zeros(self.index + 1, dtype=np.int64)
        if len(self.holds) <= self.index:
            self.holds = np.zeros(self.index + 1, dtype=bool)

    @property
    def goal(self) -> int:
        """Last goal written (ticks)."""
        return int(self.goals[self.index])

    @goal.setter
    def goal(self, ticks: int) -> None:
        self.goals[self.index] = ticks

    @property
    def held(self) -> bool:
        """Rebooted: holds its goal, the engine's goals are not sent."""
        return bool(self.holds[self.index])

    @held.setter
    def held(self, value: bool) -> None:
        self.holds[self.index] = value

    @property
    def sid(self) -> int:
        return self.joint.servo_id

    def reg(self, name: str) -> tables.Register:
        return self.table.register(name)


class ServoLink:
    """Confirmed reads and writes of one register at a time, retried :data:`STARTUP_ATTEMPTS` times (start-up,
    torque, gains, a reboot's restoring: not the tick's timed transactions).

    Args:
        port: the open port.
        ph: its packet handler.
        protocol: 1 or 2.
        last_good: when each joint last answered (time.perf_counter, s; shape (n,)), updated in place on every
            answer.
    """

    def __init__(self, port: UrlPortHandler, ph: PacketHandler, protocol: int, last_good: np.ndarray):
        self.port = port
        self.ph = ph
        self.protocol = protocol
        self.last_good = last_good

    @contextmanager
    def patient(self) -> Iterator[None]:
        """For confirmed transactions, which are not timed: the port's reply slack at least
        :data:`~.port.PATIENT_SLACK_S` meanwhile, then as it was."""
        port = self.port
        slack = port.slack_s
        port.slack_s = max(slack, PATIENT_SLACK_S)
        try:
            yield
        finally:
            port.slack_s = slack

    def settle(self) -> None:
        """After a failed transaction (or one whose reply is not read): let a late reply arrive, then drop it, so
        the next request's reply is its own (the SDK drops what had arrived before it sends a packet)."""
        time.sleep(self.port.slack_s)
        self.port.clearPort()

    def read(self, s: Servo, name: str) -> int:
        """Read a register (unsigned), retrying; BackendError naming the joint if the servo does not answer (a
        failed read is never a value)."""
        reg = s.reg(name)
        failure = ""
        for attempt in range(STARTUP_ATTEMPTS):
            if attempt:
                self.settle()
            value, error, failure = read_register(self.port, self.ph, s.sid, reg.address, reg.size)
            if self.protocol == 2 and error & 0x7F:
                failure = f"status error 0x{error:02X}"
            elif value is not None:
                self.last_good[s.index] = time.perf_counter()      # it answers
                return value
        raise BackendError(f"joint {s.joint.name!r} (ID {s.sid}): reading {name.replace('_', ' ')} failed: "
                           f"{sdk_words(failure)}", joint=s.joint.name, servo_id=s.sid)

    def write(self, s: Servo, name: str, value: int) -> None:
        """Write a register and wait for its status, retrying; BackendError naming the joint on failure."""
        reg = s.reg(name)
        failure = ""
        for attempt in range(STARTUP_ATTEMPTS):
            if attempt:
                self.settle()
            ok, error, failure = write_register(self.port, self.ph, s.sid, reg.address, reg.size, value)
            if self.protocol == 2 and error & 0x7F:
                failure = f"status error 0x{error:02X}"
            elif ok:
                self.last_good[s.index] = time.perf_counter()
                return
        raise BackendError(f"joint {s.joint.name!r} (ID {s.sid}): writing {name.replace('_', ' ')} = {value} failed: "
                           f"{sdk_words(failure)}", joint=s.joint.name, servo_id=s.sid)

    def write_unanswered(self, s: Servo, name: str, value: int) -> None:
        """Write a register of a servo whose Status Return Level was read below 2 (a WRITE then gets no status
        packet), then let any reply come and drop it: the next request's reply is its own."""
        reg = s.reg(name)
        self.port.is_using = False
        data = list((int(value) & ((1 << (8 * reg.size)) - 1)).to_bytes(reg.size, "little"))
        self.ph.writeTxOnly(self.port, s.sid, reg.address, reg.size, data)
        self.settle()

    def write_gains(self, s: Servo, gains: tuple[int, int, int]) -> None:
        """Write the Position P, I and D Gain (:data:`~.tables.GAIN_ITEMS`, confirmed) and keep them in
        ``s.gains`` (they live in RAM: a reboot's restoring writes them again)."""
        for name, value in zip(tables.GAIN_ITEMS, gains):
            self.write(s, name, value)
        s.gains = gains

    def present_ticks(self, s: Servo) -> int:
        """The servo's Present Position (ticks, signed where the register is)."""
        reg = s.reg("present_position")
        value = self.read(s, "present_position")
        return tables.decode_signed(value, reg.size) if reg.signed else value


def configure(link: ServoLink, s: Servo, bus: BusSettings) -> None:
    """Bring servo ``s`` to a known state: Status Return Level 2, the Bus Watchdog off, the Hardware Error Status
    read, the EEPROM settings (Goal = Present then torque off first where one must change: the EEPROM is locked
    while torque is on), the position limits read (``tick_low``/``tick_high``), Goal = Present.

    Raises:
        BackendError: the servo stops answering, or keeps a Status Return Level below 2.
        SetupError: its EEPROM position limits leave no range.
    """
    if link.read(s, "status_return_level") < 2:       # below 2 a WRITE gets no status packet
        link.write_unanswered(s, "status_return_level", 2)
        level = link.read(s, "status_return_level")
        if level != 2:
            raise BackendError(f"joint {s.joint.name!r} (ID {s.sid}): Status Return Level stays {level}, not 2",
                               joint=s.joint.name, servo_id=s.sid)
    s.torque = link.read(s, "torque_enable") == 1
    if s.table.has("bus_watchdog"):
        link.write(s, "bus_watchdog", 0)            # one a run left armed (or expired) refuses goals
        s.watchdog = 0
    if bus.protocol == 2 and s.table.has("hardware_error_status"):
        s.error_bits = link.read(s, "hardware_error_status")
        s.error_read_at = time.perf_counter()
    changes: list[tuple[str, int]] = []
    if bus.return_delay_us is not None and link.read(s, "return_delay_time") != bus.return_delay_us // 2:
        changes.append(("return_delay_time", bus.return_delay_us // 2))
    if s.table.has("operating_mode"):
        if link.read(s, "operating_mode") != POSITION_MODE:
            changes.append(("operating_mode", POSITION_MODE))
    elif s.table.has("ccw_angle_limit"):
        if link.read(s, "cw_angle_limit") == 0 and link.read(s, "ccw_angle_limit") == 0:
            changes.append(("ccw_angle_limit", s.table.max_tick))       # out of wheel mode
    present = link.present_ticks(s)
    if changes and s.torque:
        link.write(s, "goal_position", present)
        link.write(s, "torque_enable", 0)
        s.torque = False
    for name, value in changes:
        link.write(s, name, value)
    if s.table.has("min_position_limit"):
        low, high = link.read(s, "min_position_limit"), link.read(s, "max_position_limit")
    else:
        low, high = link.read(s, "cw_angle_limit"), link.read(s, "ccw_angle_limit")
    s.tick_low, s.tick_high = max(s.table.min_tick, low), min(s.table.max_tick, high)
    if s.tick_low >= s.tick_high:
        raise SetupError(f"ID {s.sid}: the EEPROM position limits [{low}, {high}] leave no range",
                         joint=s.joint.name)
    present = link.present_ticks(s)
    link.write(s, "goal_position", present)
    s.goal = present
    s.health_items = [name for name in HEALTH_ITEMS if s.table.has(name)]
