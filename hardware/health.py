"""A Dynamixel bus's health beside the positions: the low-rate health reads (:class:`HealthReads`: Present
Temperature, Present Current or Load, the Bus Watchdog, one small READ per tick where the period leaves time)
and the hardware errors (:func:`hardware_faults`: the Alert bit, Hardware Error Status and Protocol 1.0 alarms,
each bit a named :class:`~servotween.controller.engine.backend.Fault`)."""

from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np

from servotween.controller.engine.backend import Fault
from servotween.controller.terms import FAULTS

from . import tables
from .bus import read_register
from .protocol import ALERT
from .servo import Servo, ServoLink

HEALTH_INTERVAL_S = 0.02
"""At most one health READ per this many seconds."""
HEALTH_FORCE_S = 1.0
"""A health READ is made even in a tick with no time left when none has fitted for this long (s)."""
HARDWARE_ERROR_REFRESH_S = 0.5
"""While a servo's Alert bit stays set, its Hardware Error Status is read again this often (s)."""
P1_ALARMS = 0x25
"""Protocol 1.0 status error bits for input voltage, overheating and overload."""


class HealthReads:
    """The low-rate health reads, round-robin over every servo's ``health_items``, and what they found.

    Args:
        link: the servos' one-register transactions.
        servos: the servos, in joint order.
        rate_hz: the control rate (a READ goes out only where it ends within 95 % of the period).
        temperature: Present Temperature per joint (°C, shape (n,)), written in place.
        current: Present Current per joint (A, shape (n,)), written in place.
        effort: Present Load per joint as a torque (N·m, shape (n,)), written in place.
        rearm: called with a servo whose armed Bus Watchdog reads expired (-1).
    """

    def __init__(self, link: ServoLink, servos: Sequence[Servo], rate_hz: float, *, temperature: np.ndarray,
                 current: np.ndarray, effort: np.ndarray, rearm: Callable[[Servo], None]):
        self._link = link
        self._servos = servos
        self._period_s = 0.95 / rate_hz
        self.temperature = temperature
        self.current = current
        self.effort = effort
        self._rearm = rearm
        self._at = 0.0                # when the last health READ went out (time.perf_counter, s)
        self._next = 0                # the round-robin's count

    def first(self) -> None:
        """The first reading of every item but the watchdog, servo after servo (at start-up)."""
        for k, s in enumerate(self._servos):
            for item in s.health_items:
                if item != "bus_watchdog":
                    self.read(k, s, item)

    def poll(self, tick_start: float) -> None:
        """One health READ, round-robin over the servos' items, when the tick begun at ``tick_start``
        (time.perf_counter, s) has time left for it after the goals still on the wire."""
        now = time.perf_counter()
        if now - self._at < HEALTH_INTERVAL_S:
            return
        k = self._next % len(self._servos)
        s = self._servos[k]
        if not s.health_items or s.reboot_at is not None:
            self._next += 1
            return
        item = s.health_items[(self._next // len(self._servos)) % len(s.health_items)]
        reg = s.reg(item)
        port = self._link.port
        cost = (14 + 11 + reg.size) * port.byte_s + port.return_delay_s + port.latency_s + 2e-4
        start = max(now, port.wire_free)            # the READ goes out behind the Sync Write still on the wire
        if (start + cost > tick_start + self._period_s) and now - self._at < HEALTH_FORCE_S:
            return
        self._at = now
        self._next += 1
        self.read(k, s, item)

    def read(self, k: int, s: Servo, item: str) -> None:
        """Read one health item of servo ``s`` (joint ``k``) and keep it; a failed read keeps the old value."""
        reg = s.reg(item)
        value, _, _ = read_register(self._link.port, self._link.ph, s.sid, reg.address, reg.size)
        if value is None:
            return
        if item == "present_temperature":
            self.temperature[k] = value
        elif item == "present_current":
            unit = s.table.current_unit or 0.0
            self.current[k] = s.joint.direction * tables.decode_signed(value, reg.size) * unit
        elif item == "present_load":
            self.effort[k] = s.joint.direction * tables.torque_from_load(value, s.table)
        elif item == "bus_watchdog" and s.watchdog and tables.decode_signed(value, 1) == -1:
            self._rearm(s)


def hardware_faults(link: ServoLink, i: int, s: Servo, error: int, answered: bool, now: float) -> list[Fault]:
    """The named hardware errors of servo ``s`` (joint ``i``) after a status packet with error byte ``error``
    (``answered``: one came): on Protocol 2.0 the Alert bit makes it read Hardware Error Status (again every
    :data:`HARDWARE_ERROR_REFRESH_S` while the bit stays set; ``now`` in time.perf_counter s), on Protocol 1.0
    the alarms are the status error bits. ``s.error_bits`` keeps them; one :class:`Fault` per bit that
    ``terms.FAULTS`` names."""
    if link.protocol == 1:
        if answered:
            s.error_bits = error & P1_ALARMS
    elif answered:
        if not error & ALERT:
            s.error_bits = 0
        elif not s.error_bits or now - s.error_read_at >= HARDWARE_ERROR_REFRESH_S:
            value, _, _ = read_register(link.port, link.ph, s.sid, s.reg("hardware_error_status").address, 1)
            if value is not None:
                s.error_bits, s.error_read_at = value, now
    if not s.error_bits:
        return []
    bits = s.error_bits
    names = [n for n in s.table.error_names(bits) if n in FAULTS]
    where = "status error" if link.protocol == 1 else "Hardware Error Status"
    return [Fault(i, name, f"{where} 0x{bits:02X} on ID {s.sid}") for name in names]
