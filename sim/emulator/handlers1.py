"""Protocol 1.0 instructions (AX-12A): PING, READ, WRITE, REG_WRITE, ACTION, RESET, SYNC WRITE; BULK READ for the
models that have it (the MX series; not the AX, which ignores it like any instruction it does not know).

Status packets carry the servo's alarm bits (voltage, overheating, overload) and the instruction's own
error bits: 0x02 angle limit (a goal outside the CW/CCW limits), 0x08 range, 0x10 checksum, 0x40 instruction.
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING

from servotween.hardware import protocol as p

from . import registers as rf
from .handlers2 import Reply

if TYPE_CHECKING:
    from .bus import Bus
    from .servo import Servo

_WRITE_ERRORS = {rf.ACCESS: p.ERR1_RANGE, rf.LENGTH: p.ERR1_RANGE, rf.RANGE: p.ERR1_RANGE,
                 rf.LIMIT: p.ERR1_ANGLE_LIMIT}


def _status(servo: "Servo", error: int = 0, params: bytes = b"") -> Reply:
    return Reply(servo, p.status1(servo.id, error | servo.status_error(), params), servo.return_delay)


def _ack(servo: "Servo", error: int, unicast: bool, level: int | None = None) -> list[Reply]:
    level = servo.status_return_level if level is None else level
    return [_status(servo, error)] if unicast and level == 2 else []


def handle(bus: "Bus", pkt: p.Packet) -> list[Reply]:
    """Execute ``pkt`` on the servos that hear it; the status packets to send, in order."""
    unicast = pkt.id != p.BROADCAST_ID
    if unicast:
        servo = bus.servo(pkt.id)
        targets = [servo] if servo is not None else []
    else:
        targets = bus.listening()
    for servo in targets:
        servo.heard(bus.now)
    if not pkt.ok:
        return [_status(targets[0], p.ERR1_CHECKSUM)] if unicast and targets else []
    inst, params = pkt.instruction, pkt.params
    if inst == p.PING:
        return [_status(s) for s in sorted(targets, key=lambda s: s.id)] if unicast else []
    if inst == p.READ:
        if not unicast or not targets or targets[0].status_return_level < 1:
            return []
        servo = targets[0]
        if len(params) != 2:
            return [_status(servo, p.ERR1_INSTRUCTION)]
        data = servo.read(params[0], params[1])
        return [_status(servo, p.ERR1_RANGE)] if data is None else [_status(servo, 0, data)]
    if inst in (p.WRITE, p.REG_WRITE):
        out = []
        for servo in targets:
            if len(params) < 2:
                out += _ack(servo, p.ERR1_INSTRUCTION, unicast)
                continue
            if inst == p.REG_WRITE:
                servo.registered = (params[0], params[1:])
                servo.regs.set("registered", 1)
                out += _ack(servo, 0, unicast)
                continue
            level = servo.status_return_level
            result = servo.write(params[0], params[1:])
            bus.apply(servo)
            out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast, level)
        return out
    if inst == p.ACTION:
        out = []
        for servo in targets:
            if servo.registered is None:
                out += _ack(servo, p.ERR1_INSTRUCTION, unicast)
                continue
            address, data = servo.registered
            servo.registered = None
            servo.regs.set("registered", 0)
            result = servo.write(address, data)
            bus.apply(servo)
            out += _ack(servo, _WRITE_ERRORS.get(result, 0), unicast)
        return out
    if inst == p.FACTORY_RESET:
        out = []
        for servo in targets:
            out += _ack(servo, 0, unicast)
            bus.factory_reset(servo, 0xFF)
        return out
    if inst == p.SYNC_WRITE:
        if len(params) < 2:
            return []
        address, length = params[0], params[1]
        step = 1 + length
        for k in range(2, len(params) - step + 1, step):
            servo = bus.servo(params[k])
            if servo is not None:
                servo.write(address, params[k + 1:k + step])
                bus.apply(servo)
        return []
    if inst == p.BULK_READ:
        out = []
        for k in range(1, len(params) - 2, 3):
            length, dxl_id, address = struct.unpack("BBB", params[k:k + 3])
            servo = bus.servo(dxl_id)
            if servo is None or servo.status_return_level < 1 or not servo.table.bulk_read:
                break
            data = servo.read(address, length)
            out.append(_status(servo, 0, data) if data is not None else _status(servo, p.ERR1_RANGE))
        return out
    return [_status(targets[0], p.ERR1_INSTRUCTION)] if unicast and targets else []
