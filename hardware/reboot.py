"""Reboot on error (``dynamixel.reboot_on_error``): a servo that latched a hardware error is sent REBOOT, and once
it answers again it is restored (its settings, the gains last written, Goal = Present before torque on, the
watchdog) and holds where it is for the rest of the run, so it cannot jump."""

from __future__ import annotations

from typing import Callable

from dynamixel_sdk import COMM_SUCCESS

from servotween.controller.engine.backend import BackendError

from .servo import Servo, ServoLink, configure
from .settings import BusSettings

REBOOT_WAIT_S = 0.1
REBOOT_GIVE_UP_S = 3.0
"""After a REBOOT the servo is pinged from this long on (s), and given up on (``no_reply``) after this long."""


class Reboots:
    """The REBOOT of servos in error and their restoring once back (state in each :class:`Servo`: ``reboot_at``,
    ``torque_at_reboot``, ``held``).

    Args:
        link: the servos' one-register transactions.
        bus: the bus settings (what :func:`~.servo.configure` writes again).
        arm_watchdog: clears then arms one servo's Bus Watchdog (where its model has one).
        warn: called with each warning (one line, no prefix).
    """

    def __init__(self, link: ServoLink, bus: BusSettings, *,
                 arm_watchdog: Callable[[Servo], None], warn: Callable[[str], None]):
        self._link = link
        self._bus = bus
        self._arm_watchdog = arm_watchdog
        self._warn = warn

    def start(self, s: Servo, now: float) -> None:
        """Send REBOOT to servo ``s`` (in error) unless it is rebooting or was rebooted already; :meth:`back` then
        restores it. ``now``: time.perf_counter (s)."""
        if s.reboot_at is not None or s.held:
            return
        port = self._link.port
        port.is_using = False
        self._link.ph.reboot(port, s.sid)
        s.reboot_at = now
        s.torque_at_reboot = s.torque
        self._warn(f"joint {s.joint.name!r} (ID {s.sid}): hardware error 0x{s.error_bits:02X}; rebooting it "
                   f"(it then holds where it is for the rest of the run)")

    def back(self, s: Servo, now: float) -> bool:
        """Whether the rebooting servo ``s`` is back (then restored: Status Return Level, Return Delay Time,
        position mode, the position limits read again, the gains last written, Goal = Present, then torque and
        the watchdog as before). Pinged from :data:`REBOOT_WAIT_S` after the REBOOT on; silent beyond
        :data:`REBOOT_GIVE_UP_S`, it is an ordinary silent servo from then on. ``now``: time.perf_counter (s)."""
        assert s.reboot_at is not None
        if now - s.reboot_at < REBOOT_WAIT_S:
            return False
        link, port = self._link, self._link.port
        port.is_using = False
        _, result, _ = link.ph.ping(port, s.sid)
        if result != COMM_SUCCESS:
            if now - s.reboot_at > REBOOT_GIVE_UP_S:
                s.reboot_at = None               # from now on an ordinary silent servo: stale, then no_reply
            return False
        try:
            with link.patient():                 # confirmed writes: a rare event, be patient
                configure(link, s, self._bus)
                if s.gains is not None:
                    link.write_gains(s, s.gains)
                if s.torque_at_reboot:
                    s.held = True
                    link.write(s, "torque_enable", 1)
                    s.torque = True
                    self._arm_watchdog(s)
        except BackendError:
            return False                         # tried again from the start next tick
        s.error_bits = 0
        s.reboot_at = None
        return True
