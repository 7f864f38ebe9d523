"""One emulated servo's firmware: the control table's side effects, present values from physics, shutdowns.

Behaviour (Protocol 2.0 X/MX unless noted):

- At power-on and after REBOOT, Goal Position equals Present Position and torque is off. Turning torque on
  drives to whatever Goal Position holds (a stale goal makes the joint jump, as on hardware).
- Goal Position outside Min/Max Position Limit (Protocol 1.0: outside the CW/CCW Angle Limits) is refused
  with a limit error and the goal stays. A non-zero Profile Velocity (capped by Velocity Limit; Protocol 1.0:
  Moving Speed) limits how fast the commanded position moves toward the goal.
- EEPROM items are read-only while torque is on (Access Error).
- A hardware error (injected, or the overload detector: the actuator saturated for ``overload_time`` s)
  whose bit is set in Shutdown latches: torque goes off, the Alert bit is set in every status packet, and
  only REBOOT clears it; writing Torque Enable 1 meanwhile leaves torque off.
- Bus Watchdog: with torque on and a value n > 0, no instruction packet for n × 20 ms stops the servo where
  it is and sets the item to -1; Goal PWM/Current/Velocity/Position then refuse writes (Data Range Error)
  until 0 is written.
- Gains: Position P/I/D Gain set the physics' stiffness, damping and integral gain relative to the model's
  factory values (:attr:`Servo.gains`, mapped as :mod:`.physics` says); Protocol 1.0 (AX): the
  Compliance Slope sets the stiffness (twice the slope, half the stiffness; the factory 32 is the MJCF's), the
  Compliance Margin is not modelled.
"""

from __future__ import annotations

import math

from servotween.sim.gains import ServoGains

from . import registers as rf
from .control_table import ServoModel
from .physics import FACTORY
from .registers import RegisterFile
from .spec import ServoSpec

REBOOT_TIME = 0.05
"""Seconds a rebooting servo does not answer."""
AMBIENT_C = 32
"""Present Temperature reported (°C)."""
OVERLOAD_BIT = 5
"""The overload bit of Hardware Error Status (Protocol 2.0) and of the status packets' error byte (1.0)."""
GAIN_ITEMS = ("position_p_gain", "position_i_gain", "position_d_gain")
"""The position controller's P, I and D Gain items (Protocol 2.0; Protocol 1.0 servos have compliance)."""
GOAL_ITEMS = ("goal_pwm", "goal_current", "goal_velocity", "goal_position")
"""Items the Bus Watchdog error makes read-only."""
SLOPE_ITEMS = ("cw_compliance_slope", "ccw_compliance_slope")
"""The compliance slopes (Protocol 1.0 AX), the stiffness's counterpart."""


class Servo:
    """The firmware state of one emulated servo bound to physics joint ``index``.

    Args:
        spec: ID, model, joint, offset and direction.
        table: the model's control table.
        index: the joint's index in the :class:`~.physics.Physics`.
        baud_value: the Baud Rate item's value matching the bus (so the servo hears it).
        overload_time: seconds of saturated actuator effort before an overload shutdown (inf: never).
    """

    def __init__(self, spec: ServoSpec, table: ServoModel, index: int, baud_value: int | None = None,
                 overload_time: float = math.inf):
        self.spec = spec
        self.table = table
        self.index = index
        self.p2 = table.protocol == 2
        self._hw_error = 0
        self.regs = RegisterFile(table)
        self.regs.set("id", spec.id)
        self._baud_value = baud_value
        if baud_value is not None:
            self.regs.set("baud_rate", baud_value)
        self.overload_time = overload_time
        self.last_heard = 0.0
        self.rebooting_until = -math.inf
        self._saturated_since: float | None = None
        self._cmd = math.nan                     # commanded (profiled) position, joint units
        self._last_update = 0.0
        self.registered: tuple[int, bytes] | None = None
        self._position = 0.0
        self._fast()

    def _fast(self) -> None:
        """Bind the items the firmware loop touches every pass."""
        regs = self.regs
        has = self.table.has
        self._set_position = regs.setter("present_position")
        self._get_goal = regs.getter("goal_position")
        self._get_torque = regs.getter("torque_enable")
        self._get_id = regs.getter("id")
        self._get_level = regs.getter("status_return_level")
        self._get_delay = regs.getter("return_delay_time")
        self._set_moving = regs.setter("moving")
        if self.p2:
            self._set_velocity = regs.setter("present_velocity")
            self._set_effort = regs.setter("present_current" if has("present_current") else "present_load")
            self._set_tick = regs.setter("realtime_tick")
            self._get_threshold = regs.getter("moving_threshold")
            self._set_trajectory = regs.setter("position_trajectory")
            self._get_watchdog = regs.getter("bus_watchdog")
            self._get_profile = regs.getter("profile_velocity")
            self._get_velocity_limit = regs.getter("velocity_limit")
        else:
            self._set_velocity = regs.setter("present_speed")
            self._set_effort = regs.setter("present_load")
            self._get_profile = regs.getter("moving_speed")
        # rad → ticks: centre + direction * (angle + offset) / resolution
        self._k = self.spec.direction / self.table.resolution
        self._c = self.table.centre + self._k * self.spec.offset
        t = self.table
        if t.current_unit is not None:
            self._effort_k = self.spec.direction * t.stall_current / (t.stall_torque * t.current_unit)
        else:
            self._effort_k = self.spec.direction * 1000.0 / t.stall_torque
        self._velocity_k = self.spec.direction / t.velocity_unit
        items = next((i for i in (GAIN_ITEMS, SLOPE_ITEMS) if all(t.has(n) for n in i)), ())
        self._gain_items = items
        self._factory: tuple[int, ...] = tuple(t.register(n).default or 0 for n in items)
        self.gains = FACTORY
        """The position controller's gains and the factory values, as :meth:`.Physics.set_gains` takes them."""

    # -- identity ------------------------------------------------------------------------------------------

    @property
    def id(self) -> int:
        """Current ID (the ID item; it can be rewritten)."""
        return self._get_id()

    @property
    def baud(self) -> int | None:
        """The bus speed the servo listens at (bit/s), from its Baud Rate item."""
        return self.table.baud_rates.get(self.regs.get("baud_rate"))

    def answers(self, now: float) -> bool:
        """Not in the middle of a reboot."""
        return now >= self.rebooting_until

    @property
    def status_return_level(self) -> int:
        """0: PING only, 1: PING and reads, 2: everything."""
        return self._get_level()

    @property
    def return_delay(self) -> float:
        """Return Delay Time in seconds (2 µs units)."""
        return 2e-6 * self._get_delay()

    @property
    def torque_on(self) -> bool:
        return self._get_torque() == 1

    @property
    def hardware_error(self) -> int:
        """Latched hardware error bits (Protocol 2.0: Hardware Error Status; 1.0: the status error bits)."""
        return self._hw_error

    def status_error(self) -> int:
        """The hardware part of a status packet's error byte: Alert (0x80) on 2.0, the alarm bits on 1.0."""
        if self.p2:
            return 0x80 if self._hw_error else 0
        return self._hw_error & 0x25                # voltage, overheating, overload

    # -- conversions -----------------------------------------------------------------------------------

    def _ticks(self, angle: float) -> int:
        """The position value of a joint angle (rad), in the servo's present turn count (see :meth:`clear_turns`)."""
        return int(round(self._c + self._k * angle))

    # -- life cycle ------------------------------------------------------------------------------------

    def power_on(self, position: float, now: float) -> None:
        """Fresh RAM: defaults, torque off, goal = present position (rad)."""
        self.regs.reset(eeprom=False)
        self._hw_error = 0
        if self.p2:
            self.regs.set("hardware_error_status", 0)
        self._position = position
        ticks = self._ticks(position)
        self.regs.set("goal_position", ticks)
        self.regs.set("present_position", ticks)
        if self.p2:
            self.regs.set("position_trajectory", ticks)
            self.regs.set("present_input_voltage", int(round(self.table.voltage * 10)))
        else:
            self.regs.set("present_voltage", int(round(self.table.voltage * 10)))
        self.regs.set("present_temperature", AMBIENT_C)
        self._read_gains()
        self._cmd = position
        self._saturated_since = None
        self.registered = None
        self.last_heard = now
        self._last_update = now

    def reboot(self, position: float, now: float) -> None:
        """REBOOT: silent for :data:`REBOOT_TIME`, then as at power-on (EEPROM kept)."""
        self.power_on(position, now)
        self.rebooting_until = now + REBOOT_TIME

    def factory_reset(self, option: int, position: float, now: float) -> None:
        """FACTORY RESET: 0xFF everything, 0x01 all but ID, 0x02 all but ID and baud rate (then a reboot)."""
        keep: tuple[str, ...] = ()
        if option == 0x01:
            keep = ("id",)
        elif option == 0x02:
            keep = ("id", "baud_rate")
        self.regs.reset(eeprom=True, keep=keep)
        self.reboot(position, now)

    def heard(self, now: float) -> None:
        """An instruction packet reached this servo (feeds the Bus Watchdog)."""
        self.last_heard = now

    def clear_turns(self) -> None:
        """CLEAR of the multi-turn information: Present Position becomes the absolute position within one turn
        (0 … one turn's ticks − 1); Goal Position and Position Trajectory move with it by whole turns (the
        emulator's choice where the e-Manual is silent: the servo holds where it is)."""
        turn = self.table.max_tick - self.table.min_tick + 1
        shift = turn * (self.regs.get("present_position") // turn)
        if not shift:
            return
        self._c -= shift
        for name in ("present_position", "goal_position", "position_trajectory"):
            if self.table.has(name):
                self.regs.set(name, self.regs.get(name) - shift)

    def raise_error(self, bit: int) -> None:
        """Set a hardware error bit; if the Shutdown item selects it, latch: torque off."""
        self._hw_error |= 1 << bit
        if self.p2:
            self.regs.set("hardware_error_status", self._hw_error)
        if self.regs.get("shutdown") & (1 << bit):
            self.regs.set("torque_enable", 0)

    # -- the host's accesses ---------------------------------------------------------------------------

    def read(self, address: int, length: int) -> bytes | None:
        """Bytes of the control table, or None if the range leaves it."""
        return self.regs.read(address, length)

    def write(self, address: int, data: bytes) -> str:
        """A WRITE from the host; returns :data:`~.registers.OK` or why it was refused (nothing stored)."""
        regs = self.regs
        checked = regs.check(address, data, self.torque_on and self.p2 or self._locked())
        if isinstance(checked, str):
            return checked
        names = {reg.name: value for reg, value in checked}
        if self.p2 and regs.get("bus_watchdog") == -1 and any(n in names for n in GOAL_ITEMS):
            return rf.RANGE
        if "goal_position" in names:
            goal = names["goal_position"]
            low, high = self._goal_limits()
            if not low <= goal <= high:
                return rf.LIMIT
        regs.store(address, data)
        if "torque_enable" in names:
            if self._hw_error & regs.get("shutdown"):
                regs.set("torque_enable", 0)        # a latched shutdown: torque stays off until REBOOT
            elif names["torque_enable"] == 1:
                self._cmd = self._position if math.isnan(self._cmd) else self._cmd
        if "bus_watchdog" in names:
            self.last_heard = self._last_update
        if any(n in names for n in self._gain_items):
            self._read_gains()
        return rf.OK

    def _read_gains(self) -> None:
        """:attr:`gains` from the gain items, against the factory values (mapped as :mod:`servotween.sim.gains`
        says); on an AX a P gain of the factory slope against the Compliance Slope step (2, 4, …, 128) of the CW
        and CCW items' mean (stiffness goes as 1/slope), no I or D."""
        items = self._gain_items
        if not items:
            return
        values = [self.regs.get(n) for n in items]
        if items == GAIN_ITEMS:
            if self._factory[0] <= 0:
                return
            p, i, d = values
            p0, i0, d0 = self._factory
            gains = ServoGains(p, i, d, (p0, i0, d0))
        else:
            slope = sum(_slope_step(v) for v in values) / 2.0
            reference = sum(_slope_step(v) for v in self._factory) / 2.0
            gains = ServoGains(reference, 0.0, 0.0, (slope, 0.0, 0.0))
        if gains != self.gains:
            self.gains = gains

    def _locked(self) -> bool:
        """Protocol 1.0: the Lock item forbids EEPROM writes."""
        return not self.p2 and self.regs.get("lock") == 1

    def _goal_limits(self) -> tuple[int, int]:
        regs = self.regs
        if not self.p2:
            return regs.get("cw_angle_limit"), regs.get("ccw_angle_limit")
        if regs.get("operating_mode") == 3:
            return regs.get("min_position_limit"), regs.get("max_position_limit")
        return -1048575, 1048575

    # -- physics -----------------------------------------------------------------------------------------

    def update(self, now: float, position: float, velocity: float, effort: float, effort_limit: float) -> None:
        """Refresh the present values from the joint (SI), run the watchdog and the overload detector."""
        dt = now - self._last_update
        self._last_update = now
        self._position = position
        self._set_position(int(round(self._c + self._k * position)))
        if self.p2:
            v = velocity * self._velocity_k
            self._set_velocity(int(round(v)))
            e = effort * self._effort_k
            self._set_effort(int(round(e if self.table.current_unit is not None else max(-1000.0, min(1000.0, e)))))
            self._set_tick(int(now * 1000) % 32768)
            self._set_moving(int(abs(v) > self._get_threshold()))
        else:
            speed = min(int(round(abs(velocity) * abs(self._velocity_k))), 1023)
            self._set_velocity(speed | (0x400 if velocity * self._velocity_k < 0 else 0))
            unit = self.table.load_unit or 0.001                 # the e-Manual: about 0.1 % per unit
            load = min(1023, int(round(abs(effort) / (self.table.stall_torque * unit))))
            self._set_effort(load | (0x400 if effort * self.spec.direction < 0 else 0))
            self._set_moving(int(abs(velocity) > 0.02))
        if self._get_torque() != 1:
            self._saturated_since = None
            self._cmd = position
            return
        if self.p2 and self._get_watchdog() > 0:
            self._watchdog(now, position)
        if self.overload_time != math.inf:
            self._overload(now, effort, effort_limit)
        self._profile(max(0.0, dt))

    def _watchdog(self, now: float, position: float) -> None:
        if not self.p2 or not self.table.bus_watchdog:
            return
        period = self.regs.get("bus_watchdog")
        if period > 0 and now - self.last_heard > 0.02 * period:
            self.regs.set("bus_watchdog", -1)
            self.regs.set("goal_position", self._ticks(position))
            self._cmd = position

    def _overload(self, now: float, effort: float, effort_limit: float) -> None:
        if math.isinf(self.overload_time) or not math.isfinite(effort_limit):
            return
        if abs(effort) >= 0.98 * effort_limit:
            if self._saturated_since is None:
                self._saturated_since = now
            elif now - self._saturated_since >= self.overload_time:
                self.raise_error(OVERLOAD_BIT)
        else:
            self._saturated_since = None

    def _profile_speed(self) -> float:
        """rad/s the commanded position may move at (inf: a step, the position loop alone)."""
        unit = self.table.velocity_unit
        if self.p2:
            profile = self._get_profile()
            if profile == 0:
                return math.inf
            return min(profile, self._get_velocity_limit() or profile) * unit
        speed = self._get_profile() & 0x3FF
        return math.inf if speed == 0 else speed * unit

    def _profile(self, dt: float) -> None:
        goal = (self._get_goal() - self._c) / self._k
        speed = self._profile_speed()
        if math.isnan(self._cmd) or math.isinf(speed):
            self._cmd = goal
        else:
            step = speed * dt
            self._cmd += max(-step, min(step, goal - self._cmd))
        if self.p2:
            self._set_trajectory(int(round(self._c + self._k * self._cmd)))

    def actuator_target(self) -> float | None:
        """Where the position actuator should pull (joint units), or None when torque is off."""
        return self._cmd if self.torque_on else None


def _slope_step(value: int) -> int:
    """The AX-12A's Compliance Slope step of an item value: 0–3 → 2, 4–7 → 4, …, 128–254 → 128 (e-Manual)."""
    step = 2
    while step < 128 and value >= 2 * step:
        step *= 2
    return step
