"""Dynamixel servos on a serial bus: the engine's :class:`~servotween.controller.engine.backend.Backend` on
dynamixel-sdk.

Start-up (:meth:`DynamixelBackend.open`), in this order on the wire:

1. open the port (:mod:`.port`: any pyserial URL; reply timeouts from the adapter's real latency; a warning with
   the fix when a USB adapter's latency timer is above 1 ms);
2. PING every configured ID: a servo that does not answer is a :class:`BackendError` (a hardware or
   communication failure), one of another model than the config names a :class:`SetupError`, each naming the
   joint and the ID; read each servo's firmware (Fast Sync Read needs 45+ on X430/X540, 46+ on X330);
3. refuse a control rate above what the bus carries (:mod:`.budget`);
4. per servo (:func:`~.servo.configure`): Status Return Level 2; where the EEPROM needs a change (Return Delay
   Time, position mode = Operating Mode 3 on Protocol 2.0, the AX's angle limits out of wheel mode) and torque is
   on, Goal = Present then torque off (the EEPROM is locked while torque is on); read the EEPROM position limits
   (they become the joints' ``lower``/``upper``); read the present position and write Goal = Present.

Torque on (:meth:`~DynamixelBackend.set_torque`) writes each servo's last goal (confirmed) before Torque Enable,
then arms the Bus Watchdogs together where the firmware has one, at :data:`WATCHDOG_PERIODS` control periods (at least
:data:`WATCHDOG_MIN_S`): if the host stops sending, the servos stop. Goals sent after a gap of more than half
the watchdog's time (a host that stalled) are preceded by a Sync Write clearing it (an expired watchdog refuses
goals until cleared) and followed by one arming it again.

Each tick: :meth:`~DynamixelBackend.read_state` reads every present position in one Sync Read (Fast Sync Read
where every servo has it; Protocol 1.0: one READ per servo), retrying the servos that did not answer while the
tick's budget allows (:mod:`.bus`), the first of them moved to the end of the order for the ticks after; after a
tick in which a servo failed, by plain Sync Read (each servo's own status packet) where its cycle fits the period,
that servo asked once per tick, until every servo answers again;
:meth:`~DynamixelBackend.write_goals` sends every goal in one Sync Write and then, when the tick has time left,
one small health READ (temperature, Present Current, the watchdog), round-robin, at most every
:data:`~.health.HEALTH_INTERVAL_S` (:class:`~.health.HealthReads`).

Health: a joint whose reading failed this tick is ``stale`` (its last good position is reported); stale for
:data:`NO_REPLY_TICKS` ticks and ``no_reply_s`` seconds (0.1 s) in a row it is a ``no_reply`` fault (then it is only
asked every :data:`POLL_SILENT_S`). A status packet's Alert bit (Protocol 2.0) makes the backend read the servo's
Hardware Error Status and report each bit by name (``overload``, ``overheating``, ``input_voltage``,
``electrical_shock``, ``motor_encoder``); Protocol 1.0 servos report their alarms in every status packet
(:func:`~.health.hardware_faults`). With ``reboot_on_error`` such a servo is rebooted, its settings restored
(:class:`~.reboot.Reboots`: the RAM settings, the gains last written, Goal = Present before torque on, the
watchdog), and it holds where it is for the rest of the run: the engine's goals for it are no longer sent, so it
cannot jump.

Units: ``ticks = centre + direction × (angle + offset) / resolution`` (rad); signed registers decoded.
``current`` is in A where the model has Present Current (XL330, XM430, XM540, XH430, MX-64); ``effort`` is in
N·m where it has Present Load instead (XL430-W250, MX-28, AX-12A): the load (0.1 % units of the stall torque,
signed; sign and magnitude on Protocol 1.0) times the model's stall torque at its nominal voltage
(:attr:`~.tables.ModelTable.stall_torque`). The firmware infers the load from its output, it is not a torque
sensor: an estimate of direction and size. Each is NaN where the servo does not measure it, and until read.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Callable, Collection, Sequence

import numpy as np
import serial
from dynamixel_sdk import COMM_SUCCESS, PacketHandler

from servotween.controller.engine.backend import BackendError, Capabilities, Fault, JointSpec, RobotState
from servotween.controller.engine.scheduler import WallClock
from servotween.controller.errors import SetupError, UserError

from . import tables
from .budget import BusBudget
from .bus import PositionReader, SyncWriter, result_text, write_register
from .health import HealthReads, hardware_faults
from .port import Latency, UrlPortHandler, adapter_latency, measure_network_latency, open_port
from .reboot import Reboots
from .servo import STARTUP_ATTEMPTS, Servo, ServoLink, configure, sdk_words
from .settings import BusSettings, ServoJoint

NO_REPLY_TICKS = 3
"""A joint stale for this many ticks in a row, and for the bus's ``no_reply_s`` (0.1 s by default), is a
``no_reply`` fault."""
POLL_SILENT_S = 0.05
"""A joint with a ``no_reply`` fault is asked again at most this often (s), so it does not cost every tick its
timeout."""
WATCHDOG_PERIODS = 5
WATCHDOG_MIN_S = 0.06
"""The Bus Watchdog is armed at this many control periods, and at least this long (s), in its 20 ms units."""
WATCHDOG_UNIT_S = 0.02


class DynamixelBackend:
    """Dynamixel servos on one bus (see the module docstring for what happens when).

    Args:
        joints: the driven joints, in command order (IDs unique).
        bus: the port and the bus settings.
        rate_hz: the control rate the run will use (for the bus budget, the tick budget and the watchdog).
        rate_from_flag: the rate was given on the command line (``--rate``), not by the config's ``rate_hz``
            (for the wording of a refused rate).
        warn: called with each warning (one line, no prefix).
        info: called with each informative line (the bus budget).
        slack_s: the reply slack in ticks (s); None: the port kind's (:data:`~.port.SLACK_S` on a serial
            device, :data:`~.port.PROGRAM_SLACK_S` on a pseudo-terminal or a URL).

    Raises:
        SetupError: a model the config names that servotween has no control table for, or of the other protocol.
    """

    def __init__(self, joints: Sequence[ServoJoint], bus: BusSettings, rate_hz: float = 100.0, *,
                 rate_from_flag: bool = False, warn: Callable[[str], None] | None = None,
                 info: Callable[[str], None] | None = None, slack_s: float | None = None):
        self._joints = tuple(joints)
        if not self._joints:
            raise ValueError("a Dynamixel backend needs at least one joint")
        self._bus = bus
        self._rate = float(rate_hz)
        self._rate_from_flag = rate_from_flag
        self._warn = warn or (lambda message: None)
        self._info = info or (lambda message: None)
        self._slack = slack_s
        self._expected: list[tables.ModelTable | None] = []
        for j in self._joints:
            if j.model is None:
                self._expected.append(None)
                continue
            try:
                table = tables.model(j.model)
            except KeyError as e:
                raise SetupError(str(e.args[0]), joint=j.name) from None
            if table.protocol != bus.protocol:
                raise SetupError(f"model {table.name} speaks Protocol {table.protocol}.0, but the bus is set to "
                                 f"protocol {bus.protocol} (dynamixel.protocol)", joint=j.name)
            self._expected.append(table)
        self._specs = tuple(JointSpec(j.name, "hinge", servo_id=j.servo_id) for j in self._joints)
        self._clock = WallClock()
        self._port: UrlPortHandler | None = None
        self._ph = PacketHandler(float(bus.protocol))
        self._servos: list[Servo] = []
        self._goals = np.zeros(len(self._joints), dtype=np.int64)    # each servo's last goal (ticks), as sent
        self._held = np.zeros(len(self._joints), dtype=bool)         # rebooted servos, whose goals are not sent
        self._link: ServoLink | None = None
        self._health: HealthReads | None = None
        self._reboots: Reboots | None = None
        self._writer: SyncWriter | None = None
        self._reader: PositionReader | None = None
        self.budget: BusBudget | None = None
        """The bus budget, once open."""
        self.latency: Latency | None = None
        """The port's latency as the reply timeouts use it (where the figure comes from: ``source``), once open."""
        n = len(self._joints)
        self._position = np.zeros(n)
        self._current = np.full(n, np.nan)
        self._effort = np.full(n, np.nan)
        self.temperature = np.full(n, np.nan)
        """Present Temperature per joint (°C), from the health reads; NaN until read."""
        self._fails = np.zeros(n, dtype=int)
        self._last_good = np.zeros(n)
        self._polled = np.full(n, -math.inf)
        self._tick_start = 0.0
        self._plain_fits = False           # a cycle with plain Sync Read fits the period (after a failure)
        self._last_write = 0.0
        self._gap_s = math.inf              # half the watchdog's time (s), once open
        self._current_joints: tuple[int, ...] = ()
        self._effort_joints: tuple[int, ...] = ()
        self._steady: tuple[list[int], np.ndarray | None] | None = None
        """(IDs in read order, where they go in the joint order, None: the same) while every servo answered
        cleanly the last tick (none failing, rebooting or in error): :meth:`read_state` then takes its fast way."""

    # -- Backend -----------------------------------------------------------------------------------------

    @property
    def joints(self) -> Sequence[JointSpec]:
        """The driven joints; after :meth:`open`, ``lower``/``upper`` are the servos' EEPROM position limits."""
        return self._specs

    @property
    def capabilities(self) -> Capabilities:
        """Positions every tick; ``current`` (A) where a model has Present Current, ``effort`` (N·m) where it has
        Present Load (after :meth:`open`; ``current_joints`` / ``effort_joints`` name them on a mixed bus);
        wall-clock ticks."""
        n = len(self._joints)
        current, effort = self._current_joints, self._effort_joints
        return Capabilities(velocity=False, effort=bool(effort), current=bool(current), wall_clock=True,
                            effort_joints=effort if 0 < len(effort) < n else None,
                            current_joints=current if 0 < len(current) < n else None)

    @property
    def clock(self) -> WallClock:
        return self._clock

    def open(self) -> None:
        """Open the port and bring every servo to a known state (module docstring, steps 1–4).

        Raises:
            SetupError: a servo of another model (naming the joint and ID); a refused ``rate_hz``.
            UserError: a refused ``--rate``.
            BackendError: the port cannot be opened, or a servo does not answer during start-up (naming the joint
                and ID; every transaction is tried :data:`~.servo.STARTUP_ATTEMPTS` times).
        """
        bus = self._bus
        latency = adapter_latency(bus.port, bus.latency_ms)
        self._port, latency = open_port(bus.port, bus.baudrate, latency, self._slack)
        self._gap_s = 0.5 * WATCHDOG_UNIT_S * self._watchdog_units()
        warning = latency.warning()
        if warning is not None:
            self._warn(warning)
        link = self._link = ServoLink(self._port, self._ph, bus.protocol, self._last_good)
        self._reboots = Reboots(link, bus, arm_watchdog=self._arm_watchdog, warn=self._warn)
        try:
            with link.patient():                        # start-up is not timed: be patient
                self._servos = []
                self._goals = np.zeros(len(self._joints), dtype=np.int64)
                self._held = np.zeros(len(self._joints), dtype=bool)
                for j, expected in zip(self._joints, self._expected):
                    self._servos.append(self._identify(j, expected))
                self._check_layout()
                if latency.network and bus.latency_ms is None:
                    latency = self._measure_latency(latency)
                self.latency = latency
                fast = (bus.protocol == 2 and bus.fast_sync_read
                        and all(s.table.fast_sync_read_firmware is not None
                                and s.firmware >= s.table.fast_sync_read_firmware for s in self._servos))
                delay_s = self._return_delay_s()
                first = self._servos[0]
                self.budget = BusBudget(len(self._servos), bus.baudrate, bus.protocol, fast, delay_s,
                                        self._port.latency_s, first.reg("goal_position").size,
                                        first.reg("present_position").size)
                self._check_rate(self.budget)
                self._plain_fits = replace(self.budget, fast=False).cycle_s <= 0.9 / self._rate
                now = time.perf_counter()
                for i, s in enumerate(self._servos):
                    configure(link, s, bus)
                    self._position[i] = tables.angle_from_ticks(link.present_ticks(s), s.table, s.joint.offset,
                                                                s.joint.direction)
                    self._last_good[i] = now
                if bus.return_delay_us is not None:
                    self._port.return_delay_s = delay_s
                self._specs = tuple(self._spec(s) for s in self._servos)
                self._current_joints = tuple(i for i, s in enumerate(self._servos) if s.table.has("present_current"))
                self._effort_joints = tuple(i for i, s in enumerate(self._servos) if s.table.has("present_load"))
                self._health = HealthReads(link, self._servos, self._rate, temperature=self.temperature,
                                           current=self._current, effort=self._effort, rearm=self._rearm_watchdog)
                self._health.first()                         # the first readings of what the ticks refresh slowly
                self._build_arrays()
                ids = [s.sid for s in self._servos]
                self._writer = SyncWriter(self._port, self._ph, first.reg("goal_position").address,
                                          first.reg("goal_position").size, ids)
                self._reader = PositionReader(self._port, self._ph, first.reg("present_position").address,
                                              first.reg("present_position").size, fast=fast,
                                              return_delay_s=self._port.return_delay_s)
                self._info(self.budget.describe(self._rate))
        except (OSError, serial.SerialException) as e:
            raise BackendError(f"port {bus.port!r}: {e}") from None

    def close(self) -> None:
        """Disarm the watchdogs (the torque stays as the run left it) and close the port. Safe to call twice."""
        port, self._port = self._port, None
        self._link = None
        if port is None:
            return
        try:
            if port.is_open:
                for s in self._servos:
                    if s.watchdog:
                        write_register(port, self._ph, s.sid, s.reg("bus_watchdog").address, 1, 0)
                        s.watchdog = 0
        except (OSError, serial.SerialException):
            pass
        finally:
            port.close()

    def read_state(self) -> RobotState:
        """Every present position, with the joints that did not answer marked stale and each fault named; its time
        is when the read request went out (a servo answers with the position it has then, however late the
        reply is taken in)."""
        port, reader = self._require_open()
        now = time.perf_counter()
        self._tick_start = now
        deadline = now + max(0.0, (0.9 / self._rate) - self._write_s)
        steady = self._steady
        try:
            if steady is not None:              # the usual tick: every servo answered cleanly the last time
                order, where = steady
                stamp = self._clock.now()       # the servos sample what they report when the request arrives
                if reader.read_every(order, deadline, self._ticks if where is None else self._scratch,
                                     self._all_signed is True):
                    return self._steady_state(stamp, where)
                values, errors = reader.last
            else:
                order = self._read_order(now)
                fast: bool | None = None
                once: list[int] = []
                if self._fails.any():         # after a failure: each servo its own reply, no retry for the same
                    fast = False if self._plain_fits else None
                    once = [s.sid for s, f in zip(self._servos, self._fails) if f]
                stamp = self._clock.now()
                values, errors = reader.read(order, deadline, fast, once) if order else ({}, {})
        except (OSError, serial.SerialException) as e:
            raise BackendError(f"port {self._bus.port!r}: {e}") from None
        self._reorder(order, values)
        now = time.perf_counter()
        stale = None
        faults: list[Fault] = []
        raw = self._raw
        p2 = self._bus.protocol == 2
        for i, s in enumerate(self._servos):
            value = values.get(s.sid)
            error = errors.get(s.sid, 0)
            if value is not None and not (p2 and error & 0x7F):
                raw[i] = value
                self._fails[i] = 0
                self._last_good[i] = now
            else:
                if stale is None:
                    stale = np.zeros(len(self._servos), dtype=bool)
                stale[i] = True
                if s.sid in order:
                    self._fails[i] += 1
                if (self._fails[i] >= NO_REPLY_TICKS and now - self._last_good[i] >= self._bus.no_reply_s
                        and s.reboot_at is None):
                    faults.append(Fault(i, "no_reply", f"no status packet from ID {s.sid} for "
                                                       f"{now - self._last_good[i]:.2f} s: "
                                                       f"{sdk_words(reader.failure)}"))
            if error or s.error_bits:
                assert self._link is not None and self._reboots is not None
                found = hardware_faults(self._link, i, s, error, value is not None, now)
                if found and self._bus.reboot_on_error:
                    self._reboots.start(s, now)
                faults.extend(found)
        angles = self._angles()
        if stale is None:
            self._position[:] = angles
        else:
            self._position[~stale] = angles[~stale]
        self._steady = None
        if stale is None and not faults and not any(errors.values()) and \
                all(s.reboot_at is None and not s.error_bits for s in self._servos):
            self._steady = (order, None if self._order == self._identity else np.array(self._order))
        return self._state(stamp, stale, tuple(faults))

    def _state(self, stamp: float, stale: np.ndarray | None = None, faults: tuple[Fault, ...] = ()) -> RobotState:
        """The :class:`RobotState` of the reading requested at ``stamp``: ``_position`` and the slow-read items."""
        return RobotState(stamp, self._position.copy(),
                          current=self._current.copy() if self._current_joints else None,
                          effort=self._effort.copy() if self._effort_joints else None,
                          stale=stale, faults=faults)

    def _steady_state(self, stamp: float, where: np.ndarray | None) -> RobotState:
        """:meth:`read_state`'s result when every servo answered with status error 0 (their Present Position
        in ``_ticks``, or in ``_scratch`` in the order ``where`` gives, decoded as ``_all_signed`` says): what
        the general way gives then, without its loop."""
        ticks = self._ticks
        if where is not None:
            ticks[where] = self._scratch
        if self._all_signed is None:                # a mix of signed and unsigned registers
            self._decode_signed(ticks)
        self._last_good.fill(time.perf_counter())
        self._to_angles(ticks, self._position)
        return self._state(stamp)

    def _angles(self) -> np.ndarray:
        """The joints' angles (rad, shape (n,)) of the unsigned Present Position values in ``_raw``."""
        ticks = self._decode_signed(self._raw.copy())
        return self._to_angles(ticks, np.empty_like(ticks))

    def _decode_signed(self, ticks: np.ndarray) -> np.ndarray:
        """Two's complement of the signed registers' values in ``ticks`` (shape (n,)), in place."""
        ticks -= np.where(self._signed & (ticks >= self._sign_bit), 2.0 * self._sign_bit, 0.0)
        return ticks

    def _to_angles(self, ticks: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``direction × (ticks − centre) × resolution − offset`` into ``out`` (rad, shape (n,)); ``ticks`` is
        overwritten."""
        np.subtract(ticks, self._centre, out=ticks)
        np.multiply(self._direction, ticks, out=ticks)
        np.multiply(ticks, self._resolution, out=ticks)
        return np.subtract(ticks, self._offset, out=out)

    def write_goals(self, positions: np.ndarray) -> None:
        """Send every goal in one Sync Write (SI, shape (n,)); then one health READ if the tick has time."""
        self._require_open()
        goals = np.asarray(positions, dtype=float)
        if goals.shape != self._position.shape or not math.isfinite(goals.sum()):
            raise ValueError(f"goals must be {len(self._servos)} finite values, got {positions!r}")
        t = self._goal_buf          # rint(centre + direction × (goals + offset) / resolution), clipped to the limits
        np.add(goals, self._offset, out=t)
        np.multiply(self._direction, t, out=t)
        np.divide(t, self._resolution, out=t)
        np.add(self._centre, t, out=t)
        np.rint(t, out=t)
        np.maximum(t, self._tick_low, out=t)
        np.minimum(t, self._tick_high, out=t)
        np.copyto(self._goals, t, casting="unsafe", where=~self._held)     # a held servo keeps its goal
        assert self._writer is not None and self._health is not None
        try:
            rearm = self._watchdog_gap()
            if rearm is not None:               # away long enough for a watchdog to expire: clear it first,
                rearm.send(np.zeros(len(rearm.ids), dtype=np.int64))     # or the goals would be refused
            self._writer.send_in_range(self._goals)   # within the EEPROM limits, which are within the register's range
            if rearm is not None:
                rearm.send(np.array([s.watchdog for s in self._servos if s.watchdog], dtype=np.int64))
            self._last_write = time.perf_counter()
            self._health.poll(self._tick_start)
        except (OSError, serial.SerialException) as e:
            raise BackendError(f"port {self._bus.port!r}: {e}") from None

    def set_torque(self, enabled: bool, joints: Collection[int] | None = None) -> None:
        """Torque on or off for the joints at these indices (all when None).

        On: the Bus Watchdogs cleared in one Sync Write (an expired one refuses goals), each servo's last goal
        written (confirmed) before its Torque Enable, then every watchdog armed in one Sync Write, so that they
        all start counting together, and read back.

        Raises:
            BackendError: a servo did not confirm, naming the joint and ID.
        """
        self._require_open()
        link = self._io()
        servos = [self._servos[i] for i in (range(len(self._servos)) if joints is None else joints)]
        dogs = [s for s in servos if s.table.has("bus_watchdog")]
        try:
            with link.patient():                        # confirmed writes, not timed
                if not enabled:
                    for s in servos:
                        link.write(s, "torque_enable", 0)
                        s.torque = False
                    return
                if dogs:
                    self._sync_watchdogs(dogs, 0)
                for s in servos:
                    link.write(s, "goal_position", s.goal)
                    link.write(s, "torque_enable", 1)
                    s.torque = True
                if dogs:
                    units = self._watchdog_units()
                    self._sync_watchdogs(dogs, units)
                    for s in dogs:
                        if tables.decode_signed(link.read(s, "bus_watchdog"), 1) != units:
                            link.write(s, "bus_watchdog", units)
                        s.watchdog = units
                self._last_write = time.perf_counter()
        except (OSError, serial.SerialException) as e:
            raise BackendError(f"port {self._bus.port!r}: {e}") from None

    # -- extras --------------------------------------------------------------------------------------------

    def set_gains(self, joint: int, p: int, i: int, d: int) -> None:
        """Write the Position P, I and D Gain of joint ``joint``'s servo (control-table values; they live in RAM,
        so torque may stay on; :class:`~servotween.controller.engine.backend.GainControl`).

        Raises:
            BackendError: the servo did not confirm, naming the joint and ID, or its model has no position PID
                gains (Protocol 1.0 servos have compliance instead).
        """
        self._require_open()
        link = self._io()
        s = self._servos[joint]
        if not all(s.table.has(n) for n in tables.GAIN_ITEMS):
            raise BackendError(f"joint {s.joint.name!r} (ID {s.sid}): {s.table.name} has no Position P/I/D Gain")
        try:
            with link.patient():                        # confirmed writes, not timed
                link.write_gains(s, (int(p), int(i), int(d)))
        except (OSError, serial.SerialException) as e:
            raise BackendError(f"port {self._bus.port!r}: {e}") from None

    @property
    def servo_models(self) -> tuple[str, ...]:
        """The model of each joint's servo, as found by ping (after :meth:`open`)."""
        return tuple(s.table.name for s in self._servos)

    @property
    def fast_sync_read(self) -> bool:
        """Whether positions are read by Fast Sync Read (after :meth:`open`)."""
        return self._reader is not None and self._reader.fast

    # -- start-up ------------------------------------------------------------------------------------------

    def _identify(self, joint: ServoJoint, expected: tables.ModelTable | None) -> Servo:
        """PING the joint's ID and check its model; read its firmware version."""
        port, ph, bus = self._port, self._ph, self._bus
        assert port is not None
        number, result = 0, COMM_SUCCESS
        for attempt in range(STARTUP_ATTEMPTS):
            if attempt:
                self._io().settle()
            port.is_using = False
            number, result, _ = ph.ping(port, joint.servo_id)
            if result == COMM_SUCCESS:
                break
        if result != COMM_SUCCESS:
            raise BackendError(f"joint {joint.name!r}: no servo answers at ID {joint.servo_id} on {bus.port} "
                               f"({bus.baudrate} bps, protocol {bus.protocol}): {sdk_words(result_text(ph, result))}; "
                               f"check the power, the wiring, the ID and the baud rate (`servotween scan --port "
                               f"{bus.port}` lists the servos that answer)", joint=joint.name,
                               servo_id=joint.servo_id)
        found = tables.model_by_number(number, bus.protocol)
        if expected is not None and expected.number != number:
            what = found.name if found is not None else f"model number {number}"
            raise SetupError(f"ID {joint.servo_id} is a {what}, not the {expected.name} the config names",
                             joint=joint.name)
        if found is None:
            raise SetupError(f"ID {joint.servo_id} is model number {number}, which servotween has no control table "
                             f"for; supported: {', '.join(tables.MODELS)}", joint=joint.name)
        servo = Servo(joint, found, len(self._servos), goals=self._goals, holds=self._held)
        servo.firmware = self._io().read(servo, "firmware_version")
        return servo

    def _measure_latency(self, latency: Latency) -> Latency:
        """A network port's latency, measured by PINGs of the first servo (see
        :func:`~.port.measure_network_latency`); the port's reply timeouts use it from now on."""
        port, first = self._port, self._servos[0]
        assert port is not None
        return_delay = 2e-6 * self._io().read(first, "return_delay_time")
        request, reply = (10, 14) if self._bus.protocol == 2 else (6, 6)

        def ping() -> bool:
            port.is_using = False
            return self._ph.ping(port, first.sid)[1] == COMM_SUCCESS

        measured = measure_network_latency(ping, (request + reply) * port.byte_s, return_delay)
        if measured is None:
            return latency
        port.latency_s = measured.ms / 1000.0
        warning = measured.warning()
        if warning is not None:
            self._warn(warning)
        return measured

    def _check_layout(self) -> None:
        """Every servo must keep Goal and Present Position at the same addresses (one Sync Write / Read)."""
        first = self._servos[0]
        for s in self._servos[1:]:
            for name in ("goal_position", "present_position"):
                a, b = first.reg(name), s.reg(name)
                if (a.address, a.size) != (b.address, b.size):
                    raise SetupError(f"ID {s.sid} ({s.table.name}) keeps {name.replace('_', ' ')} at address "
                                     f"{b.address}, ID {first.sid} ({first.table.name}) at {a.address}; one bus "
                                     "needs models that share it", joint=s.joint.name)

    def _return_delay_s(self) -> float:
        """The Return Delay Time the servos will have (s): the configured one, else the first servo's."""
        if self._bus.return_delay_us is not None:
            return self._bus.return_delay_us * 1e-6
        return 2e-6 * self._io().read(self._servos[0], "return_delay_time")

    def _check_rate(self, budget: BusBudget) -> None:
        if self._rate <= budget.max_rate_hz:
            return
        message = (f"{self._rate:g} Hz is more than the bus carries: {budget.servos} servos at {budget.baudrate} "
                   f"bps with {budget.read_name} keep the wire busy {budget.cycle_s * 1e3:.2f} ms per cycle, so at "
                   f"most {math.floor(budget.max_rate_hz):d} Hz; lower the rate, or raise the baud rate")
        if self._rate_from_flag:
            raise UserError(f"--rate {message}")
        raise SetupError(f"rate_hz: {message}", section="rate_hz")

    def _spec(self, s: Servo) -> JointSpec:
        j = s.joint
        ends = [tables.angle_from_ticks(tick, s.table, j.offset, j.direction) for tick in (s.tick_low, s.tick_high)]
        return JointSpec(j.name, "hinge", min(ends), max(ends), j.servo_id)

    def _build_arrays(self) -> None:
        ss = self._servos
        self._centre = np.array([s.table.centre for s in ss], dtype=float)
        self._direction = np.array([s.joint.direction for s in ss], dtype=float)
        self._offset = np.array([s.joint.offset for s in ss], dtype=float)
        self._resolution = np.array([s.table.resolution for s in ss], dtype=float)
        self._tick_low = np.array([s.tick_low for s in ss], dtype=float)
        regs = [s.reg("present_position") for s in ss]
        self._signed = np.array([r.signed for r in regs])
        self._sign_bit = np.array([float(1 << (8 * r.size - 1)) for r in regs])
        self._raw = np.zeros(len(ss))                  # this tick's unsigned Present Position values
        self._ticks = np.zeros(len(ss))                # this tick's Present Position values on the fast way
        self._scratch = np.zeros(len(ss))              # the same in the read order, when that is not the joints'
        self._all_signed = True if self._signed.all() else False if not self._signed.any() else None
        self._goal_buf = np.zeros(len(ss))
        self._order = list(range(len(ss)))            # the read order, kept across ticks
        self._identity = list(range(len(ss)))
        self._steady = None
        self._index = {s.sid: i for i, s in enumerate(ss)}
        self._tick_high = np.array([s.tick_high for s in ss], dtype=float)
        assert self.budget is not None and self._port is not None
        n = len(ss)
        size = ss[0].reg("goal_position").size
        write_bytes = 8 + (1 + size) * n if self._bus.protocol == 1 else 14 + (1 + size) * n
        self._write_s = write_bytes * self._port.byte_s

    # -- the tick's helpers --------------------------------------------------------------------------------

    def _require_open(self) -> tuple[UrlPortHandler, PositionReader]:
        if self._port is None or self._reader is None:
            raise BackendError("the Dynamixel bus is not open")
        return self._port, self._reader

    def _io(self) -> ServoLink:
        """The confirmed one-register transactions (once the port is open)."""
        assert self._link is not None
        return self._link

    def _read_order(self, now: float) -> list[int]:
        """IDs to read this tick, in the order kept across ticks (see :meth:`_reorder`); a servo with a
        ``no_reply`` fault only every :data:`POLL_SILENT_S`; a rebooting one not at all until it is back."""
        ids = []
        for i in self._order:
            s = self._servos[i]
            if s.reboot_at is not None:
                assert self._reboots is not None
                if not self._reboots.back(s, now):
                    continue
                self._fails[i] = 0
            if self._fails[i] and now - self._last_good[i] >= self._bus.no_reply_s:
                if now - self._polled[i] < POLL_SILENT_S:
                    continue
                self._polled[i] = now
            ids.append(s.sid)
        return ids

    def _reorder(self, asked: list[int], values: dict[int, int]) -> None:
        """Move the first servo that did not answer to the end of the read order: on a bus where servos answer
        one after the other it may be the one keeping the rest silent."""
        for sid in asked:
            if sid not in values:
                i = self._index[sid]
                self._order.remove(i)
                self._order.append(i)
                return

    # -- the Bus Watchdog ------------------------------------------------------------------------------------

    def _watchdog_gap(self) -> SyncWriter | None:
        """A Sync Write of the armed servos' Bus Watchdog when the last goals went out more than half its time
        ago (a host that stalled: the watchdog may have expired), else None."""
        if time.perf_counter() - self._last_write < self._gap_s:
            return None
        armed = [s for s in self._servos if s.watchdog]     # each armed at _watchdog_units()
        if not armed:
            return None
        assert self._port is not None
        return SyncWriter(self._port, self._ph, armed[0].reg("bus_watchdog").address, 1, [s.sid for s in armed])

    def _watchdog_units(self) -> int:
        """The Bus Watchdog's value: :data:`WATCHDOG_PERIODS` control periods, at least :data:`WATCHDOG_MIN_S`,
        in 20 ms units."""
        return min(127, math.ceil(max(WATCHDOG_PERIODS / self._rate, WATCHDOG_MIN_S) / WATCHDOG_UNIT_S - 1e-9))

    def _sync_watchdogs(self, servos: list[Servo], value: int) -> None:
        assert self._port is not None
        SyncWriter(self._port, self._ph, servos[0].reg("bus_watchdog").address, 1,
                   [s.sid for s in servos]).send(np.full(len(servos), value, dtype=np.int64))

    def _arm_watchdog(self, s: Servo) -> None:
        """Clear (0) then arm one servo's Bus Watchdog (see :meth:`_watchdog_units`), where the model has one."""
        if not s.table.has("bus_watchdog"):
            return
        units = self._watchdog_units()
        link = self._io()
        link.write(s, "bus_watchdog", 0)
        link.write(s, "bus_watchdog", units)
        s.watchdog = units
        self._last_write = time.perf_counter()

    def _rearm_watchdog(self, s: Servo) -> None:
        """Arm again the Bus Watchdog of a servo whose watchdog a health read found expired, and say so."""
        try:
            self._arm_watchdog(s)
        except BackendError:                # not answering now: the next round tries again
            return
        self._warn(f"joint {s.joint.name!r} (ID {s.sid}): its Bus Watchdog expired (the host sent nothing for "
                   f"{s.watchdog * WATCHDOG_UNIT_S * 1e3:.0f} ms); re-armed")
