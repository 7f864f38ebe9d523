"""Protocol 1.0 as a servo (AX-12A) speaks it: instruction packets in, status packets out, and what each
instruction does.

Packets are ``FF FF | ID | LEN | INST | params | CHK`` with LEN = len(params) + 2 and CHK = ~(ID + LEN + INST +
Σ params) & 0xFF; a status packet carries its error byte in INST's place. Instructions: PING, READ, WRITE,
REG_WRITE, ACTION, RESET, SYNC WRITE; BULK READ for the models that have it (the MX series; not the AX, which
ignores it like any instruction it does not know).

Status packets carry the servo's alarm bits (voltage, overheating, overload) and the instruction's own error
bits: 0x02 angle limit (a goal outside the CW/CCW limits), 0x08 range, 0x10 checksum, 0x40 instruction.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterator, Mapping

from . import registers as rf
from .dispatch import Handler, Hearing, Instruction, Reply, StreamBuffer, execute

if TYPE_CHECKING:
    from .servo import Servo

BROADCAST_ID = 0xFE
"""The ID every servo obeys (it answers nothing sent to it)."""

PING = 0x01
READ = 0x02
WRITE = 0x03
REG_WRITE = 0x04
ACTION = 0x05
RESET = 0x06
SYNC_WRITE = 0x83
BULK_READ = 0x92

# Status error bits of an instruction (the alarm bits 0x01 voltage, 0x04 overheating, 0x20 overload are the
# servo's, see Servo.status_error).
ERR_ANGLE_LIMIT = 0x02
ERR_RANGE = 0x08
ERR_CHECKSUM = 0x10
ERR_INSTRUCTION = 0x40

HEADER = b"\xff\xff"


# -- the codec -------------------------------------------------------------------------------------------

def checksum(body: bytes) -> int:
    """The checksum of ID, LEN, INST/ERR and params: ``~sum & 0xFF``."""
    return (~sum(body)) & 0xFF


def status(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet: the error byte and ``params``, with its checksum."""
    body = bytes((dxl_id, len(params) + 2, error)) + params
    return HEADER + body + bytes((checksum(body),))


class Decoder(StreamBuffer):
    """Splits the byte stream the servos hear into instruction packets; ``ok`` is False on a checksum mismatch."""

    def feed(self, data: bytes) -> Iterator[Instruction]:
        """Add ``data``; yield the packets it completes."""
        buf = self._buf
        buf += data
        while True:
            start = buf.find(HEADER)
            if start < 0:
                keep = 1 if buf.endswith(b"\xff") else 0
                del buf[: len(buf) - keep]
                return
            while start + 2 < len(buf) and buf[start + 2] == 0xFF:     # FF FF FF ...: the header is the run's
                start += 1                                              # last two FFs
            if start:
                del buf[:start]
            if len(buf) < 4:
                return
            length = buf[3]
            if length < 2:
                del buf[:2]
                continue
            total = 4 + length
            if len(buf) < total:
                return
            raw = bytes(buf[:total])
            del buf[:total]
            yield Instruction(raw[2], raw[4], raw[5:-1], checksum(raw[2:-1]) == raw[-1], raw)


# -- the instructions ------------------------------------------------------------------------------------

_WRITE_ERRORS = {rf.ACCESS: ERR_RANGE, rf.LENGTH: ERR_RANGE, rf.RANGE: ERR_RANGE, rf.LIMIT: ERR_ANGLE_LIMIT}


def handle(bus: Hearing, pkt: Instruction) -> list[Reply]:
    """Execute ``pkt`` on the servos that hear it; the status packets to send, in order."""
    return execute(bus, pkt, BROADCAST_ID, _HANDLERS, _refuse)


def _refuse(servos: list["Servo"], corrupt: bool) -> list[Reply]:
    """A bad checksum: Checksum Error from the servo named; an instruction it does not have: Instruction Error."""
    return [_status(servos[0], ERR_CHECKSUM if corrupt else ERR_INSTRUCTION)] if servos else []


def _status(servo: "Servo", error: int = 0, params: bytes = b"") -> Reply:
    return Reply(servo, status(servo.id, error | servo.status_error(), params), servo.return_delay)


def _ack(servo: "Servo", error: int, unicast: bool, level: int | None = None) -> list[Reply]:
    """The status of an instruction other than PING/READ: sent when unicast and Status Return Level is 2
    (``level``: the level when the packet arrived, for a write that changes it)."""
    level = servo.status_return_level if level is None else level
    return [_status(servo, error)] if unicast and level == 2 else []


def _ping(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    return [_status(s) for s in targets] if pkt.id != BROADCAST_ID else []


def _read(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    if pkt.id == BROADCAST_ID or not targets or targets[0].status_return_level < 1:
        return []
    servo, params = targets[0], pkt.params
    if len(params) != 2:
        return [_status(servo, ERR_INSTRUCTION)]
    data = servo.read(params[0], params[1])
    return [_status(servo, ERR_RANGE)] if data is None else [_status(servo, 0, data)]


def _write(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    unicast, params = pkt.id != BROADCAST_ID, pkt.params
    out = []
    for servo in targets:
        if len(params) < 2:
            out += _ack(servo, ERR_INSTRUCTION, unicast)
            continue
        level = servo.status_return_level
        result = servo.write(params[0], params[1:])
        bus.apply(servo)
        out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast, level)
    return out


def _reg_write(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    unicast, params = pkt.id != BROADCAST_ID, pkt.params
    out = []
    for servo in targets:
        if len(params) < 2:
            out += _ack(servo, ERR_INSTRUCTION, unicast)
            continue
        servo.registered = (params[0], params[1:])
        servo.regs.set("registered", 1)
        out += _ack(servo, 0, unicast)
    return out


def _action(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    unicast = pkt.id != BROADCAST_ID
    out = []
    for servo in targets:
        if servo.registered is None:
            out += _ack(servo, ERR_INSTRUCTION, unicast)
            continue
        address, data = servo.registered
        servo.registered = None
        servo.regs.set("registered", 0)
        result = servo.write(address, data)
        bus.apply(servo)
        out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast)
    return out


def _reset(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    out = []
    for servo in targets:
        out += _ack(servo, 0, pkt.id != BROADCAST_ID)
        bus.factory_reset(servo, 0xFF)
    return out


def _sync_write(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    params = pkt.params
    if len(params) < 2:
        return []
    address, step = params[0], 1 + params[1]
    for k in range(2, len(params) - step + 1, step):
        servo = bus.servo(params[k])
        if servo is not None:
            servo.write(address, params[k + 1:k + step])
            bus.apply(servo)
    return []


def _bulk_read(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    """BULK READ: ``00`` then ``LEN ID ADDR`` per servo; answered in order, up to the first servo that cannot
    (absent, Status Return Level 0, or a model without BULK READ: the AX-12A)."""
    out = []
    params = pkt.params
    for k in range(1, len(params) - 2, 3):
        length, dxl_id, address = params[k], params[k + 1], params[k + 2]
        servo = bus.servo(dxl_id)
        if servo is None or servo.status_return_level < 1 or not servo.table.bulk_read:
            break
        data = servo.read(address, length)
        out.append(_status(servo, 0, data) if data is not None else _status(servo, ERR_RANGE))
    return out


_HANDLERS: Mapping[int, Handler] = {
    PING: _ping, READ: _read, WRITE: _write, REG_WRITE: _reg_write, ACTION: _action, RESET: _reset,
    SYNC_WRITE: _sync_write, BULK_READ: _bulk_read}
"""What the servos do with each instruction."""
