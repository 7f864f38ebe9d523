"""Protocol 2.0 as a servo speaks it: instruction packets in, status packets out, and what each instruction does.

Packets are ``FF FF FD 00 | ID | LEN_L LEN_H | INST | params | CRC_L CRC_H`` with LEN = len(params) + 3 (a
status packet's INST is ``0x55``, followed by its error byte); in INST..params every ``FF FF FD`` is sent as
``FF FF FD FD``, and LEN and the CRC-16 (polynomial 0x8005, initial value 0, no reflection) count the stuffed
bytes.

Choices where the e-Manual is silent: in a (Fast) Sync or Bulk Read the servos answer in the order of the
request, each after the one before it; a listed servo that does not answer (absent, silent, rebooting, or
Status Return Level 0, or a model without Fast Sync Read asked for one) ends the chain, so the servos after it
stay quiet too. A fast read's one status packet then stops short: its header (sent by the first servo) gives
the length of every part asked for, as on hardware, so a host waits for the rest until its timeout. A packet
with a bad CRC is answered with a CRC Error status by the servo it names (never for broadcast).
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING, Iterator, Mapping, Sequence

from . import registers as rf
from .dispatch import Handler, Hearing, Instruction, Reply, StreamBuffer, execute

if TYPE_CHECKING:
    from .servo import Servo

BROADCAST_ID = 0xFE
"""The ID every servo obeys (it answers only PING and the sync/bulk reads)."""

PING = 0x01
READ = 0x02
WRITE = 0x03
REG_WRITE = 0x04
ACTION = 0x05
FACTORY_RESET = 0x06
REBOOT = 0x08
CLEAR = 0x10
STATUS = 0x55
SYNC_READ = 0x82
SYNC_WRITE = 0x83
FAST_SYNC_READ = 0x8A
BULK_READ = 0x92
BULK_WRITE = 0x93
FAST_BULK_READ = 0x9A
CLEAR_MULTI_TURN = bytes((0x01, 0x44, 0x58, 0x4C, 0x22))
"""CLEAR's parameters that reset the multi-turn position: P1 = 0x01, then the fixed key (e-Manual)."""

# Status error numbers (the low 7 bits of the error byte); bit 7 is the Alert flag.
ERR_RESULT_FAIL = 1
ERR_INSTRUCTION = 2
ERR_CRC = 3
ERR_DATA_RANGE = 4
ERR_DATA_LENGTH = 5
ERR_DATA_LIMIT = 6
ERR_ACCESS = 7

HEADER = b"\xff\xff\xfd\x00"
MAX_LENGTH = 1024
"""The longest LEN a servo takes (a longer one is not a header)."""


# -- the codec -------------------------------------------------------------------------------------------

def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: bytes | bytearray, crc: int = 0) -> int:
    """The packet's CRC-16 of ``data`` (continuing from ``crc``)."""
    table = _CRC_TABLE
    for b in data:
        crc = ((crc << 8) ^ table[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def status(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet: ``0x55``, the error byte, ``params``; stuffed, with its CRC."""
    body = bytes((STATUS, error)) + params
    if b"\xff\xff\xfd" in body:
        body = body.replace(b"\xff\xff\xfd", b"\xff\xff\xfd\xfd")
    packet = HEADER + struct.pack("<BH", dxl_id, len(body) + 2) + body
    return packet + struct.pack("<H", crc16(packet))


def fast_status(parts: Sequence[tuple[int, int, bytes]], length: int | None = None) -> list[bytes]:
    """The one status packet of a Fast Sync/Bulk Read, cut where each servo's part ends: ``(error, id, data)`` per
    servo in order.

    ``FF FF FD 00 FE LEN 55`` (sent by the first servo, with its part), then per servo ``ERR ID data CRC``; not
    stuffed. Each servo's CRC covers every byte from the header through its own data, earlier CRCs included, so
    the last one is the packet's CRC. ``length``: the LEN field when the packet stops short of it (the first
    servo states the length of every part asked for); None: the parts given.
    """
    if length is None:
        length = 1 + sum(4 + len(data) for _, _, data in parts)
    head = HEADER + struct.pack("<BH", BROADCAST_ID, length) + bytes((STATUS,))
    crc = crc16(head)
    out: list[bytes] = []
    for error, dxl_id, data in parts:
        chunk = bytes((error, dxl_id)) + data
        crc = crc16(chunk, crc)
        tail = struct.pack("<H", crc)
        crc = crc16(tail, crc)
        out.append((head if not out else b"") + chunk + tail)
    return out


class Decoder(StreamBuffer):
    """Splits the byte stream the servos hear into instruction packets (bytes before a header are skipped).

    Feed it whatever arrived; it yields every complete packet, with ``ok`` False on a CRC mismatch.
    """

    def feed(self, data: bytes) -> Iterator[Instruction]:
        """Add ``data``; yield the packets it completes."""
        buf = self._buf
        buf += data
        while True:
            start = buf.find(HEADER)
            if start < 0:
                keep = next((k for k in range(min(3, len(buf)), 0, -1) if buf.endswith(HEADER[:k])), 0)
                del buf[: len(buf) - keep]
                return
            if start:
                del buf[:start]
            if len(buf) < 7:
                return
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > MAX_LENGTH:
                del buf[:1]
                continue
            total = 7 + length
            if len(buf) < total:
                return
            raw = bytes(buf[:total])
            del buf[:total]
            ok = crc16(raw[:-2]) == raw[-2] | (raw[-1] << 8)
            body = raw[7:-2]
            if b"\xff\xff\xfd\xfd" in body:
                body = body.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd")
            yield Instruction(raw[4], body[0], body[1:], ok, raw)


# -- the instructions ------------------------------------------------------------------------------------

_WRITE_ERRORS = {rf.ACCESS: ERR_ACCESS, rf.LENGTH: ERR_DATA_LENGTH, rf.RANGE: ERR_DATA_RANGE,
                 rf.LIMIT: ERR_DATA_LIMIT}


def handle(bus: Hearing, pkt: Instruction) -> list[Reply]:
    """Execute ``pkt`` on the servos that hear it; the status packets to send, in order."""
    return execute(bus, pkt, BROADCAST_ID, _HANDLERS, _refuse)


def _refuse(servos: list["Servo"], corrupt: bool) -> list[Reply]:
    """A bad CRC: CRC Error from the servo named (at Status Return Level 2); an unknown instruction: Instruction
    Error."""
    if not servos or (corrupt and servos[0].status_return_level != 2):
        return []
    return [_status(servos[0], ERR_CRC if corrupt else ERR_INSTRUCTION)]


def _status(servo: "Servo", error: int = 0, params: bytes = b"") -> Reply:
    return Reply(servo, status(servo.id, error | servo.status_error(), params), servo.return_delay)


def _ack(servo: "Servo", error: int, unicast: bool, level: int | None = None) -> list[Reply]:
    """The status of an instruction other than PING/READ: sent when unicast and Status Return Level is 2
    (``level``: the level when the packet arrived, for a write that changes it)."""
    level = servo.status_return_level if level is None else level
    return [_status(servo, error)] if unicast and level == 2 else []


def _ping(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    order = sorted(targets, key=lambda s: s.id)
    return [_status(s, 0, struct.pack("<HB", s.table.number, s.regs.get("firmware_version"))) for s in order]


def _read(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    if pkt.id == BROADCAST_ID or not targets:
        return []
    servo = targets[0]
    if servo.status_return_level < 1:
        return []
    if len(pkt.params) != 4:
        return [_status(servo, ERR_DATA_LENGTH)]
    address, length = struct.unpack("<HH", pkt.params)
    data = servo.read(address, length)
    return [_status(servo, ERR_ACCESS)] if data is None else [_status(servo, 0, data)]


def _write(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    unicast = pkt.id != BROADCAST_ID
    out = []
    for servo in targets:
        if len(pkt.params) < 3:
            out += _ack(servo, ERR_DATA_LENGTH, unicast)
            continue
        level = servo.status_return_level
        result = servo.write(pkt.params[0] | (pkt.params[1] << 8), pkt.params[2:])
        bus.apply(servo)
        out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast, level)
    return out


def _reg_write(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    unicast = pkt.id != BROADCAST_ID
    out = []
    for servo in targets:
        if len(pkt.params) < 3:
            out += _ack(servo, ERR_DATA_LENGTH, unicast)
            continue
        address, data = pkt.params[0] | (pkt.params[1] << 8), pkt.params[2:]
        checked = servo.regs.check(address, data, servo.torque_on)
        if isinstance(checked, str):
            out += _ack(servo, _WRITE_ERRORS[checked], unicast)
            continue
        servo.registered = (address, data)
        servo.regs.set("registered_instruction", 1)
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
        servo.regs.set("registered_instruction", 0)
        result = servo.write(address, data)
        bus.apply(servo)
        out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast)
    return out


def _reboot(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    out = []
    for servo in targets:
        out += _ack(servo, 0, pkt.id != BROADCAST_ID)
        bus.reboot(servo)
    return out


def _factory_reset(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    option = pkt.params[0] if pkt.params else 0xFF
    if pkt.id == BROADCAST_ID and option == 0xFF:
        return []                                      # refused by the firmware (it would reset every ID)
    out = []
    for servo in targets:
        out += _ack(servo, 0, pkt.id != BROADCAST_ID)
        bus.factory_reset(servo, option)
    return out


def _clear(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    """CLEAR: with P1 = 0x01 and the fixed key 0x44 0x58 0x4C 0x22, the multi-turn position is cleared (Result
    Fail while the servo moves); other parameters are refused (Data Length Error for a count other than 5, Data
    Range Error otherwise: the emulator's choice, the e-Manual names none)."""
    out = []
    for servo in targets:
        if len(pkt.params) != len(CLEAR_MULTI_TURN):
            error = ERR_DATA_LENGTH
        elif pkt.params != CLEAR_MULTI_TURN:
            error = ERR_DATA_RANGE
        elif servo.regs.table.has("moving") and servo.regs.get("moving"):
            error = ERR_RESULT_FAIL
        else:
            servo.clear_turns()
            bus.apply(servo)
            error = 0
        out += _ack(servo, error, pkt.id != BROADCAST_ID)
    return out


def _sync_read(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != BROADCAST_ID or len(pkt.params) < 5:
        return []
    address, length = struct.unpack("<HH", pkt.params[:4])
    return _chain(bus, [(i, address, length) for i in pkt.params[4:]], fast=pkt.instruction == FAST_SYNC_READ)


def _bulk_read(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != BROADCAST_ID or len(pkt.params) % 5 or not pkt.params:
        return []
    items = [struct.unpack("<BHH", pkt.params[k:k + 5]) for k in range(0, len(pkt.params), 5)]
    return _chain(bus, items, fast=pkt.instruction == FAST_BULK_READ)


def _chain(bus: Hearing, items: list[tuple[int, int, int]], fast: bool) -> list[Reply]:
    """The replies of a (fast) sync/bulk read of ``(id, address, length)`` items, ending at a silent servo."""
    answers: list[tuple["Servo", int, bytes]] = []
    for dxl_id, address, length in items:
        servo = bus.servo(dxl_id)
        if servo is None or servo.status_return_level < 1 or (fast and not servo.table.fast_sync_read):
            break
        data = servo.read(address, length)
        error = servo.status_error()
        if data is None:
            data, error = bytes(length), error | ERR_ACCESS
        answers.append((servo, error, data))
    if not fast:
        return [Reply(s, status(s.id, e, d), s.return_delay) for s, e, d in answers]
    if not answers:
        return []
    length = 1 + sum(4 + n for _, _, n in items)    # the first servo states every part's length
    parts = fast_status([(e, s.id, d) for s, e, d in answers], length)
    return [Reply(servo, part, servo.return_delay if k == 0 else 0.0)
            for k, ((servo, _, _), part) in enumerate(zip(answers, parts))]


def _sync_write(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != BROADCAST_ID or len(pkt.params) < 4:
        return []
    address, length = struct.unpack("<HH", pkt.params[:4])
    body = pkt.params[4:]
    step = 1 + length
    for k in range(0, len(body) - step + 1, step):
        servo = bus.servo(body[k])
        if servo is not None:
            servo.write(address, body[k + 1:k + step])
            bus.apply(servo)
    return []


def _bulk_write(bus: Hearing, pkt: Instruction, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != BROADCAST_ID:
        return []
    body, k = pkt.params, 0
    while k + 5 <= len(body):
        dxl_id, address, length = struct.unpack("<BHH", body[k:k + 5])
        data = body[k + 5:k + 5 + length]
        k += 5 + length
        servo = bus.servo(dxl_id)
        if servo is not None and len(data) == length:
            servo.write(address, data)
            bus.apply(servo)
    return []


_HANDLERS: Mapping[int, Handler] = {
    PING: _ping, READ: _read, WRITE: _write, REG_WRITE: _reg_write, ACTION: _action, REBOOT: _reboot,
    FACTORY_RESET: _factory_reset, CLEAR: _clear, SYNC_READ: _sync_read, FAST_SYNC_READ: _sync_read,
    BULK_READ: _bulk_read, FAST_BULK_READ: _bulk_read, SYNC_WRITE: _sync_write, BULK_WRITE: _bulk_write}
"""What the servos do with each instruction."""
