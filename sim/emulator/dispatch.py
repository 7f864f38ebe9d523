"""What both protocols' servo sides share: an instruction packet as the servos read it, the status packets
they put on the wire, and the bus as an instruction's handler sees it.

:mod:`.protocol2` and :mod:`.protocol1` each decode their packets into :class:`Instruction` and execute them
with a table of handlers, one per instruction, on a :class:`Hearing` (what :class:`~.bus.Bus` is to them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping, Protocol

if TYPE_CHECKING:
    from .servo import Servo


@dataclass(frozen=True)
class Instruction:
    """One instruction packet as received.

    Attributes:
        id: the packet's ID (a servo's, or the broadcast ID).
        instruction: the instruction byte.
        params: the parameters (Protocol 2.0: un-stuffed).
        ok: the CRC (Protocol 2.0) or checksum (1.0) matched.
        raw: the bytes as received.
    """

    id: int
    instruction: int
    params: bytes
    ok: bool
    raw: bytes


@dataclass(frozen=True)
class Reply:
    """One status packet (or one servo's part of a fast read's packet) a servo puts on the wire.

    Attributes:
        servo: who sends it.
        data: the bytes.
        delay: seconds of silence before it (the servo's Return Delay Time; 0 for a fast read's later parts).
    """

    servo: "Servo"
    data: bytes
    delay: float


class Hearing(Protocol):
    """The bus as an instruction's handler sees it: who hears the packet, and what acting on a servo takes."""

    now: float
    """The packet's time (s, emulator clock)."""

    def servo(self, dxl_id: int) -> "Servo | None":
        """The servo with ID ``dxl_id`` that heard the packet, or None."""

    def listening(self) -> list["Servo"]:
        """Every servo that heard the packet."""

    def apply(self, servo: "Servo") -> None:
        """Push a servo's torque, gains and target to its physics joint (after a write)."""

    def reboot(self, servo: "Servo") -> None:
        """REBOOT ``servo``."""

    def factory_reset(self, servo: "Servo", option: int) -> None:
        """FACTORY RESET ``servo`` (``option`` 0xFF all, 0x01 all but ID, 0x02 all but ID and baud rate)."""


Handler = Callable[[Hearing, Instruction, "list[Servo]"], "list[Reply]"]
"""Executes one instruction on the servos it reached; returns the status packets, in order."""


class StreamBuffer:
    """The bytes a decoder holds between feeds."""

    def __init__(self) -> None:
        self._buf = bytearray()

    @property
    def pending(self) -> int:
        """Bytes held waiting for the rest of a packet."""
        return len(self._buf)

    def clear(self) -> None:
        """Drop a partial packet (the inter-byte timeout of a real servo)."""
        self._buf.clear()


def execute(bus: Hearing, pkt: Instruction, broadcast_id: int, handlers: Mapping[int, Handler],
            refuse: Callable[[list["Servo"], bool], "list[Reply]"]) -> list[Reply]:
    """Execute ``pkt`` on the servos that hear it with its instruction's handler; the status packets to send.

    Every servo the packet reaches hears it (its Bus Watchdog is fed), whatever follows. ``refuse(servos, corrupt)``
    answers a packet no handler takes: a corrupt one (bad CRC/checksum), or an instruction the protocol does not
    have; ``servos`` is empty for a broadcast."""
    unicast = pkt.id != broadcast_id
    if unicast:
        servo = bus.servo(pkt.id)
        targets = [servo] if servo is not None else []
    else:
        targets = bus.listening()
    for servo in targets:
        servo.heard(bus.now)
    handler = handlers.get(pkt.instruction) if pkt.ok else None
    if handler is None:
        return refuse(targets if unicast else [], not pkt.ok)
    return handler(bus, pkt, targets)

