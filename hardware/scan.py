"""Finding the servos on a bus: every ID that answers a PING, at each baud rate and protocol asked for.

Protocol 2.0 uses one broadcast PING per baud rate (each servo answers with its model number and firmware
version); Protocol 1.0 has no broadcast PING, so IDs 0–253 are pinged one by one. Each servo found is then
asked for its Baud Rate item (up to :data:`READ_ATTEMPTS` times): a link that does not model baud rates (a
network port, a pseudo-terminal to an emulator) would otherwise show the same servo at every rate.

- The item names this rate: the servo is listed at it.
- The item names another rate: not listed here (the servo answered only because the link ignores the rate).
- The item cannot be read (no reply, a model without a control table here): the servo is listed once, at the
  first rate it answered at, marked unconfirmed (:attr:`FoundServo.baud_confirmed`), and only when no rate
  confirmed it by the end of the scan. A servo therefore appears once per ID and protocol whatever the reads
  do (two rows for one ID only when two servos' Baud Rate items each confirm their own rate).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Callable, Iterable, Sequence

import serial
from dynamixel_sdk import COMM_SUCCESS, PacketHandler

from servotween.controller.errors import BackendError

from . import tables
from .bus import read_register
from .port import PATIENT_SLACK_S, UrlPortHandler, adapter_latency, open_port

P1_IDS = range(0, 254)
"""IDs a Protocol 1.0 scan pings (253 is valid on Protocol 1.0)."""
P1_PING_SLACK_S = 0.005
"""Reply slack of a Protocol 1.0 scan's pings: most IDs are absent, and each absent one costs its timeout."""
READ_ATTEMPTS = 3
"""Tries of each READ of a servo that answered its PING (Baud Rate, firmware) before it counts as unread."""


@dataclass(frozen=True)
class FoundServo:
    """A servo that answered.

    Attributes:
        servo_id: its ID.
        model_number: what its PING (or Model Number item) says.
        model: the model's name, or None when servotween has no control table for it.
        firmware: its firmware version, or None if it could not be read.
        baudrate: the baud rate it answered at (bit/s).
        protocol: 1 or 2.
        baud_confirmed: its Baud Rate item names ``baudrate``; False when the item could not be read (then
            ``baudrate`` is the first rate it answered at).
    """

    servo_id: int
    model_number: int
    model: str | None
    firmware: int | None
    baudrate: int
    protocol: int
    baud_confirmed: bool = True


def scan(port: str, baudrates: Sequence[int], protocols: Sequence[int] = (2, 1), *,
         ids: Iterable[int] | None = None, latency_ms: float | None = None,
         ping_slack_s: float = P1_PING_SLACK_S,
         on_found: Callable[[FoundServo], None] | None = None,
         on_try: Callable[[int, int], None] | None = None) -> list[FoundServo]:
    """Every servo on ``port`` that answers at one of ``baudrates`` in one of ``protocols``, tried in the order
    given (baud rate by baud rate, each in every protocol).

    Args:
        ids: Protocol 1.0: the IDs to ping (default :data:`P1_IDS`); Protocol 2.0 always broadcasts.
        latency_ms: the adapter's latency when it cannot be read (see :func:`~.port.adapter_latency`).
        ping_slack_s: Protocol 1.0: the reply slack of each ID's PING (see :data:`P1_PING_SLACK_S`).
        on_found: called with each servo as it is found.
        on_try: called with (baud rate, protocol) before each is tried.

    Raises:
        BackendError: the port cannot be opened or fails.
    """
    found: list[FoundServo] = []
    unconfirmed: dict[tuple[int, int], FoundServo] = {}     # (protocol, ID) -> the first unconfirmed answer

    def report(servo: FoundServo) -> None:
        found.append(servo)
        if on_found is not None:
            on_found(servo)

    handler, _ = open_port(port, baudrates[0], adapter_latency(port, latency_ms), PATIENT_SLACK_S)
    try:
        for baud in baudrates:
            if handler.getBaudRate() != baud:
                handler.setBaudRate(baud)
            for protocol in protocols:
                if on_try is not None:
                    on_try(baud, protocol)
                ph = PacketHandler(float(protocol))
                step = _scan_p2(handler, ph, baud) if protocol == 2 else _scan_p1(handler, ph, baud, ids, ping_slack_s)
                for servo, verdict in step:
                    key = (servo.protocol, servo.servo_id)
                    if verdict:
                        unconfirmed.pop(key, None)
                        report(servo)
                    elif verdict is None and key not in unconfirmed and not any(
                            (f.protocol, f.servo_id) == key for f in found):
                        unconfirmed[key] = replace(servo, baud_confirmed=False)
    except (OSError, serial.SerialException) as e:
        raise BackendError(f"port {port!r}: {e}") from None
    finally:
        handler.close()
    for servo in unconfirmed.values():
        report(servo)
    return found


Verdict = tuple[FoundServo, bool | None]
"""A servo that answered, and whether its Baud Rate item names the rate it answered at (None: unknown)."""


def _scan_p2(handler: UrlPortHandler, ph, baud: int) -> list[Verdict]:
    handler.is_using = False
    answers, _ = ph.broadcastPing(handler)
    return [_confirm(handler, ph, sid, answers[sid][0], answers[sid][1], baud, 2) for sid in sorted(answers)]


def _scan_p1(handler: UrlPortHandler, ph, baud: int, ids: Iterable[int] | None, slack_s: float) -> list[Verdict]:
    out = []
    for sid in P1_IDS if ids is None else ids:
        handler.is_using = False
        handler.slack_s = slack_s
        try:
            number, result, _ = ph.ping(handler, sid)
        finally:
            handler.slack_s = PATIENT_SLACK_S
        if result != COMM_SUCCESS:
            continue
        table = tables.model_by_number(number, 1)
        firmware = None
        if table is not None:
            firmware = _read_item(handler, ph, sid, table.register("firmware_version"))
        out.append(_confirm(handler, ph, sid, number, firmware, baud, 1))
    return out


def _confirm(handler: UrlPortHandler, ph, sid: int, number: int, firmware: int | None, baud: int,
             protocol: int) -> Verdict:
    """The servo as found, and whether its Baud Rate item names ``baud`` (False: another rate, the link ignores
    baud rates; None: the item could not be read, or servotween has no control table for the model)."""
    table = tables.model_by_number(number, protocol)
    servo = FoundServo(sid, number, table.name if table is not None else None, firmware, baud, protocol)
    if table is None or not table.baud_rates:
        return servo, None
    value = _read_item(handler, ph, sid, table.register("baud_rate"))
    if value is None or value not in table.baud_rates:
        return servo, None
    return servo, table.baud_rates[value] == baud


def _read_item(handler: UrlPortHandler, ph, sid: int, reg: tables.Register) -> int | None:
    """One control-table item, tried :data:`READ_ATTEMPTS` times; None if no try got it. After a failed try a
    late reply is waited for and dropped, so it cannot pass for the answer to the next packet."""
    for _ in range(READ_ATTEMPTS):
        value = read_register(handler, ph, sid, reg.address, reg.size)[0]
        if value is not None:
            return value
        time.sleep(handler.slack_s)
        handler.clearPort()
    return None
