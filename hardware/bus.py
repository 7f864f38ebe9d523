"""The transactions of a control tick on dynamixel-sdk: one Sync Write of every goal, one read of every position.

:class:`SyncWriter` sends one register of every servo in one Sync Write (no replies). :class:`PositionReader`
reads one register of every servo: Protocol 2.0 by one Sync Read (or Fast Sync Read), Protocol 1.0 by one READ
per servo. It uses the SDK's packet handler for every byte on the wire (packets, CRC, stuffing, parsing) and
keeps per servo what came back, so one servo that stays silent costs only its own reading:

- the replies of a Sync Read are collected by ID until all are in or the reply timeout runs out; as they
  follow each other on the wire, once one is in the next is waited for only its own bytes, return delay,
  latency and :data:`GAP_SLACK_S`, so a silent servo costs that much, not the whole timeout;
- a Fast Sync Read reply whose final CRC fails is salvaged servo by servo (each servo's part carries a CRC
  over everything before it);
- the servos still missing are asked again (:data:`MAX_ATTEMPTS` at most) by plain Sync Read, whose replies
  are each servo's own, when the time a retry takes if they answer fits before the caller's deadline; the
  retry's reply timeout ends at that deadline, and the first attempt's early enough for a retry to fit, halfway
  through the time the two leave (on a pseudo-terminal or a network port, whose slack is 10 ms, a 100 Hz tick
  would otherwise spend itself waiting for a servo that fell silent, and every servo after it in the chain
  would be stale with it). A servo that did not answer the tick before either is not asked again in the tick.
  The first missing one is moved to the end: on a bus where servos answer one after the other, a silent one
  would otherwise keep those after it silent too. So a servo that falls silent costs only its own reading, in
  the tick it happens as in the ticks after.
"""

from __future__ import annotations

import time
from typing import Collection, Sequence

import numpy as np
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS

from servotween.controller.errors import BackendError

from .port import UrlPortHandler

MAX_ATTEMPTS = 3
"""Sync Reads per tick at most: the first and two retries of the servos that did not answer."""
GAP_SLACK_S = 3e-3
"""Plain Sync Read: once a status packet is in, the next is waited for its bytes, its return delay, the
latency and this long (s) at most (the port's own slack where that is shorter: a serial device's)."""
ANSWER_MARGIN_S = 1e-3
"""A retry is made when its request and replies, the return delays, the latency and this margin (s) fit before
the deadline: what it takes when the servos answer (the timeout is what it takes when they do not)."""
STATUS = 0x55
_P2_STATUS_OVERHEAD = 11           # FF FF FD 00 ID LEN_L LEN_H 55 ERR ... CRC_L CRC_H
_P2_FAST_HEADER = 8                # FF FF FD 00 FE LEN_L LEN_H 55
_P1_STATUS_OVERHEAD = 6            # FF FF ID LEN ERR ... CHK
_NOT_SENT = -1                     # a request that did not go out (not an SDK result)


def result_text(ph, result: int) -> str:
    """The SDK's words for a communication result, without its ``[TxRxResult]`` tag."""
    return ph.getTxRxResult(result).replace("[TxRxResult] ", "")


def le_unsigned(data: Sequence[int], start: int, size: int) -> int:
    """Unsigned little-endian value of ``data[start:start + size]``."""
    value = 0
    for k in range(size - 1, -1, -1):
        value = (value << 8) | data[start + k]
    return value


class SyncWriter:
    """One Sync Write of a ``size``-byte register at ``address`` for ``ids``, values two's complement.

    The parameter block is preallocated; :meth:`send` only fills in the values.
    """

    def __init__(self, port: UrlPortHandler, ph, address: int, size: int, ids: Sequence[int]):
        self._port, self._ph = port, ph
        self.address, self.size = address, size
        self.ids = tuple(ids)
        kind = {1: "<i1", 2: "<i2", 4: "<i4"}[size]
        self._block = np.zeros(len(self.ids), dtype=[("id", "u1"), ("value", kind)])
        self._block["id"] = self.ids
        self._low, self._high = -(1 << (8 * size - 1)), (1 << (8 * size - 1)) - 1

    def send(self, values: np.ndarray) -> None:
        """Write ``values`` (integers, one per ID, within the register's signed range).

        Raises:
            BackendError: the packet could not be sent.
        """
        v = np.asarray(values, dtype=np.int64)
        if v.shape != (len(self.ids),) or v.min() < self._low or v.max() > self._high:
            raise ValueError(f"Sync Write: {len(self.ids)} values of {self.size} bytes expected, got {values!r}")
        self.send_in_range(v)

    def send_in_range(self, values: np.ndarray) -> None:
        """:meth:`send` for ``values`` the caller keeps within the register's range (integers, one per ID)."""
        self._block["value"] = values
        param = self._block.tobytes()
        self._port.is_using = False
        result = self._ph.syncWriteTxOnly(self._port, self.address, self.size, param, len(param))
        if result != COMM_SUCCESS:
            raise BackendError(f"port {self._port.port_name!r}: Sync Write failed: {result_text(self._ph, result)}")


class PositionReader:
    """Reads a ``size``-byte register at ``address`` from many servos; see the module docstring.

    Args:
        port, ph: the open port and the SDK's packet handler (Protocol 1.0 or 2.0).
        address, size: the register.
        fast: Fast Sync Read (Protocol 2.0, every servo's firmware supporting it).
        return_delay_s: the servos' Return Delay Time (s), added to the reply timeouts.

    Attributes:
        failure: the SDK's words for the last reading that failed (for messages).
        last: what :meth:`read_every` read when it returned False (as :meth:`read` returns it).
    """

    def __init__(self, port: UrlPortHandler, ph, address: int, size: int, *, fast: bool = False,
                 return_delay_s: float = 0.0):
        self._port, self._ph = port, ph
        self.address, self.size = address, size
        self.protocol = int(ph.getProtocolVersion())
        self.fast = bool(fast) and self.protocol == 2
        self.return_delay_s = return_delay_s
        self.failure = ""
        self.last: tuple[dict[int, int], dict[int, int]] = ({}, {})
        self._part_dtype = [np.dtype([("error", "u1"), ("id", "u1"), ("value", f"<{kind}{size}"), ("crc", "<u2")])
                            for kind in "ui"]  # a Fast Sync Read's part per servo: unsigned, signed value
        self._sign_bit = 1 << (8 * size - 1)

    def answer_s(self, n: int, fast: bool = False) -> float:
        """Seconds one attempt (a plain Sync Read, or ``fast`` a Fast Sync Read; Protocol 1.0: a READ each) on
        ``n`` servos takes when they answer: request, replies, return delays, the latency both ways and
        :data:`ANSWER_MARGIN_S`."""
        byte, latency = self._port.byte_s, 2.0 * self._port.latency_s + ANSWER_MARGIN_S
        if self.protocol == 1:
            return n * ((8 + _P1_STATUS_OVERHEAD + self.size) * byte + self.return_delay_s + latency)
        return (14 + n + self._reply_bytes(n, fast)) * byte + self._reply_delay(n, fast) + latency

    def _first_until(self, n: int, fast: bool, deadline: float) -> float | None:
        """When the first attempt's reply timeout ends at the latest (perf_counter s): once its replies could be
        in (:meth:`answer_s`) and half the time a retry of all ``n`` servos leaves before ``deadline`` has passed,
        so that the retry still fits, as patient as the first attempt was (a silent servo then costs only its own
        reading, also on a port whose slack is long). None (their own timeouts) on Protocol 1.0, whose READs each
        wait for one servo only."""
        if self.protocol == 1:
            return None
        now = time.perf_counter()
        own = self.answer_s(n, fast)
        return now + own + max(0.0, deadline - now - own - self.answer_s(n)) / 2

    def read(self, ids: Sequence[int], deadline: float, fast: bool | None = None, once: Collection[int] = ()
             ) -> tuple[dict[int, int], dict[int, int]]:
        """Read every servo in ``ids`` (in that order), retrying the missing ones by plain Sync Read while
        :meth:`answer_s` fits before ``deadline`` (``time.perf_counter()`` seconds; the first attempt is always
        made, its reply timeout ending early enough for a retry (:meth:`_first_until`); a retry's ends at
        ``deadline``).

        Args:
            fast: the first attempt by Fast Sync Read (where the reader has it); None: :attr:`fast`.
            once: IDs not retried (they did not answer the tick before either: a retry would most likely wait
                until ``deadline`` for nothing).

        Returns:
            (ID → unsigned register value, ID → the status packet's error byte), for the servos that answered.
        """
        values: dict[int, int] = {}
        errors: dict[int, int] = {}
        fast = self.fast if fast is None else fast and self.fast
        self._attempts(list(ids), deadline, fast, once, values, errors, 0)
        return values, errors

    def read_every(self, ids: Sequence[int], deadline: float, out: np.ndarray, signed: bool = False) -> bool:
        """The usual tick of Protocol 2.0: every servo of ``ids`` answers the first attempt with status error 0.
        Then their values (unsigned, or two's complement when ``signed``) are in ``out`` (shape (len(ids),), in
        the order of ``ids``) and the result is True. Otherwise False, and :attr:`last` holds what
        ``read(ids, deadline)`` would have returned (retries made). Protocol 1.0 always takes :meth:`read`'s way."""
        if self.protocol == 1:
            self.last = self.read(ids, deadline)
            return False
        ids = ids if isinstance(ids, list) else list(ids)
        n = len(ids)
        until = self._first_until(n, self.fast, deadline)
        if self.fast:
            packet, result = self._request_p2(ids, True, until)
            if result == COMM_SUCCESS and len(packet) == _P2_FAST_HEADER + (4 + self.size) * n and \
                    packet[4] == 0xFE:
                part = 4 + self.size                    # ERR ID data CRC per servo, after the 8-byte header
                if not any(packet[_P2_FAST_HEADER::part]) and packet[_P2_FAST_HEADER + 1::part] == ids:
                    out[:] = np.frombuffer(bytes(packet), self._part_dtype[signed], n, _P2_FAST_HEADER)["value"]
                    return True
            got = self._parse_fast(packet, result, set(ids)) if result != _NOT_SENT else {}
            if len(got) < n and not self.failure:
                self.failure = result_text(self._ph, COMM_RX_TIMEOUT)
        else:
            got = self._read_p2(ids, False, until)
            if len(got) == n and not any(got[sid][1] for sid in ids):
                out[:] = [got[sid][0] for sid in ids]
                if signed:
                    out[out >= self._sign_bit] -= 2 * self._sign_bit
                return True
        values = {sid: v for sid, (v, _) in got.items()}
        errors = {sid: e for sid, (_, e) in got.items()}
        missing = [sid for sid in ids if sid not in got]
        self._attempts(missing[1:] + missing[:1], deadline, False, (), values, errors, 1)
        self.last = values, errors
        return False

    def _attempts(self, pending: list[int], deadline: float, fast: bool, once: Collection[int],
                  values: dict[int, int], errors: dict[int, int], first: int) -> None:
        """Attempts ``first`` … :data:`MAX_ATTEMPTS` - 1 of :meth:`read` on the ``pending`` servos."""
        for attempt in range(first, MAX_ATTEMPTS):
            if not pending:
                break
            if attempt:
                fast = False
                if time.perf_counter() + self.answer_s(len(pending)) > deadline:
                    break
                until: float | None = deadline
            else:
                until = self._first_until(len(pending), fast, deadline)
            got = self._read_p1(pending, until) if self.protocol == 1 else self._read_p2(pending, fast, until)
            for sid, (value, error) in got.items():
                values[sid] = value
                errors[sid] = error
            missing = [sid for sid in pending if sid not in got]
            pending = [sid for sid in missing[1:] + missing[:1] if sid not in once]

    # -- Protocol 2.0 ------------------------------------------------------------------------------------

    def _reply_bytes(self, n: int, fast: bool) -> int:
        return _P2_FAST_HEADER + (4 + self.size) * n if fast else (_P2_STATUS_OVERHEAD + self.size) * n

    def _reply_delay(self, n: int, fast: bool) -> float:
        return self.return_delay_s * (1 if fast else n)

    def _request_p2(self, ids: list[int], fast: bool, until: float | None = None) -> tuple[list[int], int]:
        """Send the (Fast) Sync Read of ``ids``, its reply timeout ending at ``until`` (perf_counter s) at the
        latest; with Fast Sync Read also receive its one status packet. Returns (the packet, the SDK's result);
        (``[]``, ``_NOT_SENT``) when the request could not be sent."""
        port, ph, n = self._port, self._ph, len(ids)
        port.is_using = False
        result = ph.syncReadTx(port, self.address, self.size, ids, n, fast)
        if result != COMM_SUCCESS:
            self.failure = result_text(ph, result)
            return [], _NOT_SENT
        port.expect(self._reply_bytes(n, fast), self._reply_delay(n, fast))
        if until is not None:
            port.packet_timeout = max(0.0, min(port.packet_timeout, 1000.0 * until - port.packet_start_time))
        if fast:
            return ph.rxPacket(port, True)
        return [], COMM_SUCCESS

    def _read_p2(self, ids: list[int], fast: bool, until: float | None = None
                 ) -> dict[int, tuple[int, int]]:
        """One (Fast) Sync Read of ``ids``; its reply timeout ends at ``until`` (perf_counter s) at the latest."""
        port, ph, n = self._port, self._ph, len(ids)
        packet, result = self._request_p2(ids, fast, until)
        if result == _NOT_SENT:
            return {}
        end = port.packet_start_time + port.packet_timeout           # ms, the SDK's clock
        if fast:
            got = self._parse_fast(packet, result, set(ids))
        else:
            got = {}
            wanted = set(ids)
            length = self.size + 4
            gap = 1000.0 * ((_P2_STATUS_OVERHEAD + self.size) * port.byte_s + self.return_delay_s
                            + port.latency_s + min(port.slack_s, GAP_SLACK_S))
            for _ in range(n + 2):                      # every reply, plus corrupt ones skipped
                packet, result = ph.rxPacket(port, False)
                if result == COMM_SUCCESS:
                    sid = packet[4]
                    if sid in wanted and packet[5] | (packet[6] << 8) == length:
                        got[sid] = (le_unsigned(packet, 9, self.size), packet[8])
                        if len(got) == n:
                            break
                    now = port.getCurrentTime()         # the next reply follows this one on the wire
                    port.packet_start_time = now
                    port.packet_timeout = max(0.0, min(end, now + gap) - now)
                    continue
                self.failure = result_text(ph, result)
                if result == COMM_RX_TIMEOUT or port.packet_timeout == 0:
                    break
        if len(got) < n and not self.failure:
            self.failure = result_text(ph, COMM_RX_TIMEOUT)
        return got

    def _parse_fast(self, packet, result: int, wanted: set[int]) -> dict[int, tuple[int, int]]:
        """The servos' parts of a Fast Sync Read reply ``ERR ID data CRC`` …; each part's CRC is checked when
        the packet's final CRC failed (a corrupt byte then costs only the parts from it on)."""
        got: dict[int, tuple[int, int]] = {}
        if result != COMM_SUCCESS:
            self.failure = result_text(self._ph, result)
        if not packet or len(packet) < _P2_FAST_HEADER or packet[4] != 0xFE or packet[7] != STATUS:
            return got
        size, part = self.size, self.size + 4
        verify = result != COMM_SUCCESS
        crc, checked = 0, 0
        at = _P2_FAST_HEADER
        while at + part <= len(packet):
            end = at + 2 + size                         # one past this servo's data
            if verify:
                crc = self._ph.updateCRC(crc, packet[checked:end], end - checked)
                checked = end
                if crc != packet[end] | (packet[end + 1] << 8):
                    break
            sid = packet[at + 1]
            if sid in wanted:
                got[sid] = (le_unsigned(packet, at + 2, size), packet[at])
            at += part
        return got

    # -- Protocol 1.0 ------------------------------------------------------------------------------------

    def _read_p1(self, ids: list[int], until: float | None = None) -> dict[int, tuple[int, int]]:
        """One READ per servo; each reply timeout ends at ``until`` (perf_counter s) at the latest."""
        port, ph = self._port, self._ph
        got: dict[int, tuple[int, int]] = {}
        for sid in ids:
            port.is_using = False
            result = ph.readTx(port, sid, self.address, self.size)
            if result == COMM_SUCCESS:
                port.expect(_P1_STATUS_OVERHEAD + self.size, self.return_delay_s)
                if until is not None:
                    port.packet_timeout = max(0.0, min(port.packet_timeout,
                                                       1000.0 * until - port.packet_start_time))
                data, result, error = ph.readRx(port, sid, self.size)
                if result == COMM_SUCCESS and len(data) == self.size:
                    got[sid] = (le_unsigned(data, 0, self.size), error)
                    continue
            self.failure = result_text(ph, result)
        return got


def read_register(port: UrlPortHandler, ph, sid: int, address: int, size: int) -> tuple[int | None, int, str]:
    """One READ: (unsigned value or None, the status error byte, the SDK's words for a failure). Only this READ's
    reply is a value: a status packet from ``sid`` of another length (the status of an earlier WRITE, say, whose
    bytes the SDK's READ would take for data) is a failure."""
    port.is_using = False
    result = ph.readTx(port, sid, address, size)
    if result != COMM_SUCCESS:
        return None, 0, result_text(ph, result)
    return _reply(port, ph, sid, size)


def write_register(port: UrlPortHandler, ph, sid: int, address: int, size: int, value: int) -> tuple[bool, int, str]:
    """One WRITE with its status packet: (it arrived, the status error byte, the SDK's words for a failure). Only
    a status packet from ``sid`` without data counts (not a late reply to an earlier READ)."""
    port.is_using = False
    data = list((int(value) & ((1 << (8 * size)) - 1)).to_bytes(size, "little"))
    result = ph.writeTxOnly(port, sid, address, size, data)
    if result != COMM_SUCCESS:
        return False, 0, result_text(ph, result)
    port.setPacketTimeout(_P2_STATUS_OVERHEAD if int(ph.getProtocolVersion()) == 2 else _P1_STATUS_OVERHEAD)
    _, error, failure = _reply(port, ph, sid, 0)
    return not failure, error, failure


def _reply(port: UrlPortHandler, ph, sid: int, size: int) -> tuple[int | None, int, str]:
    """The status packet from ``sid`` carrying ``size`` data bytes, received within the timeout the request set
    (packets from other IDs are skipped, as the SDK does): (its data as an unsigned value, or None; its error
    byte; the SDK's words for a failure, "" when it arrived)."""
    p2 = int(ph.getProtocolVersion()) == 2
    while True:
        packet, result = ph.rxPacket(port, False) if p2 else ph.rxPacket(port)
        if result != COMM_SUCCESS:
            return None, 0, result_text(ph, result)
        if packet[4 if p2 else 2] == sid:
            break
    length, error = (packet[5] | (packet[6] << 8), packet[8]) if p2 else (packet[3], packet[4])
    if length != size + (4 if p2 else 2):
        return None, error, f"a status packet with {length - (4 if p2 else 2)} data bytes, not {size}"
    return le_unsigned(packet, 9 if p2 else 5, size), error, ""
