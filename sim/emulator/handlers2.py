"""Protocol 2.0 instructions: what the servos on the bus do with a packet and which status packets they send.

Choices where the e-Manual is silent: in a (Fast) Sync or Bulk Read the servos answer in the order of the
request, each after the one before it; a listed servo that does not answer (absent, silent, rebooting, or
Status Return Level 0, or a model without Fast Sync Read asked for one) ends the chain, so the servos after it
stay quiet too. A fast read's one status packet then stops short: its header (sent by the first servo) gives
the length of every part asked for, as on hardware, so a host waits for the rest until its timeout. A packet
with a bad CRC is answered with a CRC Error status by the servo it names (never for broadcast).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING

from servotween.hardware import protocol as p

from . import registers as rf

if TYPE_CHECKING:
    from .bus import Bus
    from .servo import Servo

_WRITE_ERRORS = {rf.ACCESS: p.ERR_ACCESS, rf.LENGTH: p.ERR_DATA_LENGTH, rf.RANGE: p.ERR_DATA_RANGE,
                 rf.LIMIT: p.ERR_DATA_LIMIT}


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


def _status(servo: "Servo", error: int = 0, params: bytes = b"") -> Reply:
    return Reply(servo, p.status(servo.id, error | servo.status_error(), params), servo.return_delay)


def handle(bus: "Bus", pkt: p.Packet) -> list[Reply]:
    """Execute ``pkt`` on the servos that hear it; the status packets to send, in order."""
    if pkt.id == p.BROADCAST_ID:
        targets = bus.listening()
    else:
        servo = bus.servo(pkt.id)
        targets = [servo] if servo is not None else []
    for servo in targets:
        servo.heard(bus.now)
    if not pkt.ok:
        if pkt.id != p.BROADCAST_ID and targets and targets[0].status_return_level == 2:
            return [_status(targets[0], p.ERR_CRC)]
        return []
    handler = _HANDLERS.get(pkt.instruction)
    if handler is None:
        return [_status(targets[0], p.ERR_INSTRUCTION)] if pkt.id != p.BROADCAST_ID and targets else []
    return handler(bus, pkt, targets)


def _ack(servo: "Servo", error: int, unicast: bool, level: int | None = None) -> list[Reply]:
    """The status of an instruction other than PING/READ: sent when unicast and Status Return Level is 2
    (``level``: the level when the packet arrived, for a write that changes it)."""
    level = servo.status_return_level if level is None else level
    return [_status(servo, error)] if unicast and level == 2 else []


def _ping(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    order = sorted(targets, key=lambda s: s.id)
    return [_status(s, 0, struct.pack("<HB", s.table.number, s.regs.get("firmware_version"))) for s in order]


def _read(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    if pkt.id == p.BROADCAST_ID or not targets:
        return []
    servo = targets[0]
    if servo.status_return_level < 1:
        return []
    if len(pkt.params) != 4:
        return [_status(servo, p.ERR_DATA_LENGTH)]
    address, length = struct.unpack("<HH", pkt.params)
    data = servo.read(address, length)
    return [_status(servo, p.ERR_ACCESS)] if data is None else [_status(servo, 0, data)]


def _write(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    unicast = pkt.id != p.BROADCAST_ID
    out = []
    for servo in targets:
        if len(pkt.params) < 3:
            out += _ack(servo, p.ERR_DATA_LENGTH, unicast)
            continue
        level = servo.status_return_level
        result = servo.write(pkt.params[0] | (pkt.params[1] << 8), pkt.params[2:])
        bus.apply(servo)
        out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast, level)
    return out


def _reg_write(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    unicast = pkt.id != p.BROADCAST_ID
    out = []
    for servo in targets:
        if len(pkt.params) < 3:
            out += _ack(servo, p.ERR_DATA_LENGTH, unicast)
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


def _action(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    unicast = pkt.id != p.BROADCAST_ID
    out = []
    for servo in targets:
        if servo.registered is None:
            out += _ack(servo, p.ERR_INSTRUCTION, unicast)
            continue
        address, data = servo.registered
        servo.registered = None
        servo.regs.set("registered_instruction", 0)
        result = servo.write(address, data)
        bus.apply(servo)
        out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast)
    return out


def _reboot(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    out = []
    for servo in targets:
        out += _ack(servo, 0, pkt.id != p.BROADCAST_ID)
        bus.reboot(servo)
    return out


def _factory_reset(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    option = pkt.params[0] if pkt.params else 0xFF
    if pkt.id == p.BROADCAST_ID and option == 0xFF:
        return []                                      # refused by the firmware (it would reset every ID)
    out = []
    for servo in targets:
        out += _ack(servo, 0, pkt.id != p.BROADCAST_ID)
        bus.factory_reset(servo, option)
    return out


def _clear(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    """CLEAR: with P1 = 0x01 and the fixed key 0x44 0x58 0x4C 0x22, the multi-turn position is cleared (Result
    Fail while the servo moves); other parameters are refused (Data Length Error for a count other than 5, Data
    Range Error otherwise: the emulator's choice, the e-Manual names none)."""
    out = []
    for servo in targets:
        if len(pkt.params) != len(p.CLEAR_MULTI_TURN):
            error = p.ERR_DATA_LENGTH
        elif pkt.params != p.CLEAR_MULTI_TURN:
            error = p.ERR_DATA_RANGE
        elif servo.regs.table.has("moving") and servo.regs.get("moving"):
            error = p.ERR_RESULT_FAIL
        else:
            servo.clear_turns()
            bus.apply(servo)
            error = 0
        out += _ack(servo, error, pkt.id != p.BROADCAST_ID)
    return out


def _sync_read(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != p.BROADCAST_ID or len(pkt.params) < 5:
        return []
    address, length = struct.unpack("<HH", pkt.params[:4])
    return _chain(bus, [(i, address, length) for i in pkt.params[4:]], fast=pkt.instruction == p.FAST_SYNC_READ)


def _bulk_read(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != p.BROADCAST_ID or len(pkt.params) % 5 or not pkt.params:
        return []
    items = [struct.unpack("<BHH", pkt.params[k:k + 5]) for k in range(0, len(pkt.params), 5)]
    return _chain(bus, items, fast=pkt.instruction == p.FAST_BULK_READ)


def _chain(bus: "Bus", items: list[tuple[int, int, int]], fast: bool) -> list[Reply]:
    """The replies of a (fast) sync/bulk read of ``(id, address, length)`` items, ending at a silent servo."""
    answers: list[tuple["Servo", int, bytes]] = []
    for dxl_id, address, length in items:
        servo = bus.servo(dxl_id)
        if servo is None or servo.status_return_level < 1 or (fast and not servo.table.fast_sync_read):
            break
        data = servo.read(address, length)
        error = servo.status_error()
        if data is None:
            data, error = bytes(length), error | p.ERR_ACCESS
        answers.append((servo, error, data))
    if not answers:
        return []
    if not fast:
        return [Reply(s, p.status(s.id, e, d), s.return_delay) for s, e, d in answers]
    length = 1 + sum(4 + n for _, _, n in items)    # the first servo states every part's length
    whole = p.fast_status([(e, s.id, d) for s, e, d in answers], length)
    out, start = [], 0
    for k, (servo, _, data) in enumerate(answers):
        end = start + (8 if k == 0 else 0) + 4 + len(data)
        out.append(Reply(servo, whole[start:end], servo.return_delay if k == 0 else 0.0))
        start = end
    return out


def _sync_write(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != p.BROADCAST_ID or len(pkt.params) < 4:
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


def _bulk_write(bus: "Bus", pkt: p.Packet, targets: list["Servo"]) -> list[Reply]:
    if pkt.id != p.BROADCAST_ID:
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


_HANDLERS = {p.PING: _ping, p.READ: _read, p.WRITE: _write, p.REG_WRITE: _reg_write, p.ACTION: _action,
             p.REBOOT: _reboot, p.FACTORY_RESET: _factory_reset, p.CLEAR: _clear, p.SYNC_READ: _sync_read,
             p.FAST_SYNC_READ: _sync_read, p.BULK_READ: _bulk_read, p.FAST_BULK_READ: _bulk_read,
             p.SYNC_WRITE: _sync_write, p.BULK_WRITE: _bulk_write}
