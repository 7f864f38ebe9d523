"""The emulated bus without its I/O: servos, the physics they move, the faults, and packet dispatch.

Time here is the emulator's clock (wall seconds since start, or simulated seconds in lock-step); the
transport (:mod:`.emulator`) decides when status packets leave. What the servos do with a packet is their
protocol's (:mod:`.protocol2`, :mod:`.protocol1`).
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass, field
from typing import Mapping, Sequence

from . import protocol1, protocol2
from .control_table import ServoModel, model
from .dispatch import Instruction, Reply
from .faults import Faults
from .physics import Physics
from .servo import Servo
from .spec import ServoSpec

FIRMWARE_S = 0.002
"""Period of the servos' firmware loop in the emulator (s): goals, profiles and watchdogs act at this rate."""


@dataclass(frozen=True)
class BusSetup:
    """What the emulated bus is, beyond its servos and robot: what its host finds and cannot change.

    Attributes:
        baud: bits per second of the bus; each servo's Baud Rate item starts at the matching value.
        wire_time: every byte takes 10 bits at ``baud``, in both directions (the emulator paces them).
        initial: start angles (rad) by MJCF joint name (the others start at the MJCF's reference pose).
        overload_time: seconds of saturated effort before a servo's overload shutdown (inf: never).
    """

    baud: int = 1_000_000
    wire_time: bool = False
    initial: Mapping[str, float] = field(default_factory=dict)
    overload_time: float = math.inf


class Bus:
    """Servos bound to physics joints, answering packets of one protocol.

    Args:
        servos: the servos (IDs unique; all of one protocol).
        model_path: the MJCF robot (``builtin`` = the bundled arm).
        setup: the bus's speed, the start pose and the servos' overload time (None: :class:`BusSetup`'s defaults).
        faults: what to inject (a fresh, fault-free :class:`Faults` by default).

    Raises:
        ValueError: duplicate IDs, an unknown model, mixed protocols, a model that cannot run at the baud rate,
            or a joint the MJCF cannot drive.
    """

    def __init__(self, servos: Sequence[ServoSpec], model_path: str | os.PathLike = "builtin",
                 setup: BusSetup | None = None, faults: Faults | None = None):
        if not servos:
            raise ValueError("an emulated bus needs at least one servo")
        ids = [s.id for s in servos]
        if len(set(ids)) != len(ids):
            raise ValueError(f"servo IDs must be unique, got {ids}")
        setup = BusSetup() if setup is None else setup
        baud = setup.baud
        tables: list[ServoModel] = []
        for s in servos:
            try:
                tables.append(model(s.model))
            except KeyError as exc:
                raise ValueError(str(exc.args[0])) from None
        protocols = {t.protocol for t in tables}
        if len(protocols) != 1:
            raise ValueError("all servos of one emulated bus must speak the same protocol")
        self.protocol = protocols.pop()
        self.setup = setup
        self.physics = Physics(model_path, [s.joint for s in servos], setup.initial)
        self.faults = faults if faults is not None else Faults()
        self.lock = threading.RLock()
        self.now = 0.0
        """The bus's time (s): what the servos' rules (silence, watchdog, reboot) see; never goes back."""
        self.sampled = 0.0
        """Up to when (s) physics and the firmware passes have run: the time of the servos' present values."""
        self.host_baud: int | None = None
        """The speed of the packet being handled (None: unknown, every servo hears it)."""
        self._hearing: tuple[list[Servo], dict[int, Servo]] | None = None     # while a packet is handled
        self._next_pass = 0.0
        self.servos: list[Servo] = []
        positions = self.physics.position()
        for i, (spec, table) in enumerate(zip(servos, tables)):
            baud_value = next((v for v, bps in table.baud_rates.items() if bps == baud), None)
            if baud_value is None:
                raise ValueError(f"servo {spec.id}: {table.name} cannot run at {baud} bit/s; its rates are "
                                 + ", ".join(str(b) for b in sorted(table.baud_rates.values())))
            servo = Servo(spec, table, i, baud_value, setup.overload_time)
            servo.power_on(float(positions[i]), 0.0)
            self.servos.append(servo)
        p2 = self.protocol == 2
        self._handle = protocol2.handle if p2 else protocol1.handle
        self._decoder: type[protocol1.Decoder | protocol2.Decoder] = protocol2.Decoder if p2 else protocol1.Decoder
        for servo in self.servos:
            self.apply(servo)

    # -- what the handlers use -------------------------------------------------------------------------

    def servo(self, dxl_id: int) -> Servo | None:
        """The servo with ID ``dxl_id`` that hears the bus now (not silent, not rebooting), or None. While a
        packet is handled: as things stood when it arrived (each servo takes its part of a packet by the ID it
        had then)."""
        if self._hearing is not None:
            return self._hearing[1].get(dxl_id)
        for servo in self.servos:
            if servo.id == dxl_id:
                return servo if self._hears(servo) else None
        return None

    def listening(self) -> list[Servo]:
        """Every servo that hears the bus now (while a packet is handled: when it arrived)."""
        if self._hearing is not None:
            return list(self._hearing[0])
        return [s for s in self.servos if self._hears(s)]

    def _snapshot(self) -> tuple[list[Servo], dict[int, Servo]]:
        """(the servos that hear the bus, ID → the first servo with that ID if it hears), as :meth:`servo` and
        :meth:`listening` would find them one by one."""
        hearing, by_id, first = [], {}, set()
        for servo in self.servos:
            hears, sid = self._hears(servo), servo.id
            if hears:
                hearing.append(servo)
            if sid not in first:
                first.add(sid)
                if hears:
                    by_id[sid] = servo
        return hearing, by_id

    def _hears(self, servo: Servo) -> bool:
        if self.host_baud is not None and servo.baud != self.host_baud:
            return False                           # garbage to a servo listening at another speed
        return servo.answers(self.now) and not self.faults.is_silent(servo.spec.id, self.now)

    def apply(self, servo: Servo) -> None:
        """Push a servo's torque, gains and target to its physics joint."""
        target = servo.actuator_target()
        i = servo.index
        on = target is not None
        physics = self.physics
        if physics.torque[i] != on:
            physics.set_torque(i, on)
        if servo.gains is not physics.gains[i]:
            physics.set_gains(i, servo.gains)
        if target is not None:
            physics.set_goal(i, target)

    def reboot(self, servo: Servo) -> None:
        """REBOOT ``servo`` (after its status packet)."""
        servo.reboot(float(self.physics.position()[servo.index]), self.now)
        self.apply(servo)

    def factory_reset(self, servo: Servo, option: int) -> None:
        """FACTORY RESET ``servo`` with ``option`` (0xFF all, 0x01 all but ID, 0x02 all but ID and baud)."""
        servo.factory_reset(option, float(self.physics.position()[servo.index]), self.now)
        self.apply(servo)

    # -- what the transport uses -----------------------------------------------------------------------

    @property
    def next_pass(self) -> float:
        """Emulator time (s) of the next firmware pass (a multiple of :data:`FIRMWARE_S`)."""
        return self._next_pass

    def advance(self, now: float) -> None:
        """Move physics to emulator time ``now`` (s), running every servo's firmware pass (profile, watchdog,
        overload, present values, due faults) at each multiple of :data:`FIRMWARE_S` on the way."""
        with self.lock:
            target = max(self.sampled, now)
            ph = self.physics
            while self._next_pass <= target:
                ph.advance_to(self._next_pass)
                self.sampled = self._next_pass
                self._update(self._next_pass)
                self._next_pass += FIRMWARE_S
            ph.advance_to(target)
            self.sampled = target
            self.now = max(self.now, target)

    def _update(self, t: float) -> None:
        """One firmware pass of every servo at time ``t``: faults due, present values, targets to physics."""
        for dxl_id, bit in self.faults.due_errors(t):
            for servo in self.servos:
                if servo.spec.id == dxl_id:
                    servo.raise_error(bit)
        ph = self.physics
        pos, vel, eff = ph.position(), ph.velocity(), ph.effort()
        for servo in self.servos:
            i = servo.index
            servo.update(t, float(pos[i]), float(vel[i]), float(eff[i]), float(ph.effort_limit[i]))
            self.apply(servo)

    def handle(self, packet: Instruction, host_baud: int | None = None, now: float | None = None) -> list[Reply]:
        """Execute one instruction packet sent at ``host_baud`` bit/s (None: unknown, heard by every servo;
        else only by servos whose Baud Rate item is that speed); the status packets to send, in order.

        ``now`` (s): the packet's time, when the bus's time is ahead of the servos' last sample (a real-time
        emulator answers from that sample, physics trailing the wall clock a little)."""
        with self.lock:
            self.host_baud = host_baud
            if now is not None and now > self.now:
                self.now = now
            self._hearing = self._snapshot()
            try:
                return self._handle(self, packet)
            finally:
                self.host_baud = None
                self._hearing = None

    def decoder(self) -> protocol1.Decoder | protocol2.Decoder:
        """A fresh decoder of the instruction packets of this bus's protocol."""
        return self._decoder()

    def by_id(self, dxl_id: int) -> Servo:
        """The servo configured with ID ``dxl_id`` (whatever its state); KeyError if none."""
        for servo in self.servos:
            if servo.spec.id == dxl_id:
                return servo
        raise KeyError(f"no emulated servo with ID {dxl_id}")
