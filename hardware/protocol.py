"""Dynamixel packets as the host sees them: instruction packets out, status packets in; Protocol 2.0 (CRC-16,
byte stuffing) and Protocol 1.0 (checksum).

Pure functions and small streaming decoders, no I/O: dynamixel-sdk does the backend's talking; these build and
read the packets a test or a tool puts on the wire, and tell the port how long a reply is. The servo side of
the protocol (status packets out) is the emulator's own.

Protocol 2.0 packets are ``FF FF FD 00 | ID | LEN_L LEN_H | INST | params | CRC_L CRC_H`` with LEN =
len(params) + 3 (status packets carry ``0x55`` and an error byte first); in INST..params every ``FF FF FD`` is
sent as ``FF FF FD FD`` and LEN and the CRC count the stuffed bytes. Protocol 1.0 packets are ``FF FF | ID |
LEN | INST/ERR | params | CHK`` with LEN = len(params) + 2 and CHK = ~(ID + LEN + INST + Σ params) & 0xFF.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Iterator, Sequence

BROADCAST_ID = 0xFE
"""The ID every servo obeys (replies only to PING and the sync/bulk reads)."""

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

HEADER2 = b"\xff\xff\xfd\x00"
HEADER1 = b"\xff\xff"

# Protocol 2.0 status error numbers (low 7 bits of the error byte).
ERR_RESULT_FAIL = 1
ERR_INSTRUCTION = 2
ERR_CRC = 3
ERR_DATA_RANGE = 4
ERR_DATA_LENGTH = 5
ERR_DATA_LIMIT = 6
ERR_ACCESS = 7
ALERT = 0x80
"""The error byte's Alert bit: a Hardware Error Status bit is set."""


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16 of Protocol 2.0: polynomial 0x8005, initial value 0 (or ``crc`` to continue), no reflection."""
    table = _CRC_TABLE
    for b in data:
        crc = ((crc << 8) ^ table[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Byte stuffing of the INST..params field: every ``FF FF FD`` becomes ``FF FF FD FD``."""
    return body.replace(b"\xff\xff\xfd", b"\xff\xff\xfd\xfd") if b"\xff\xff\xfd" in body else body


def unstuff(body: bytes) -> bytes:
    """Undo :func:`stuff`."""
    return body.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd") if b"\xff\xff\xfd\xfd" in body else body


def instruction(dxl_id: int, inst: int, params: bytes = b"") -> bytes:
    """A Protocol 2.0 instruction packet (stuffed, with its CRC)."""
    body = stuff(bytes((inst,)) + bytes(params))
    packet = HEADER2 + bytes((dxl_id,)) + struct.pack("<H", len(body) + 2) + body
    return packet + struct.pack("<H", crc16(packet))


@dataclass(frozen=True)
class Packet:
    """One decoded packet.

    Attributes:
        id: the packet ID.
        instruction: the instruction byte (``STATUS`` for a Protocol 2.0 status packet; for a Protocol 1.0
            status packet, the error byte).
        params: parameters after un-stuffing (Protocol 2.0 status: error byte first).
        ok: the CRC / checksum matched.
        raw: the bytes as received.
    """

    id: int
    instruction: int
    params: bytes
    ok: bool
    raw: bytes


class _StreamBuffer:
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


class Decoder2(_StreamBuffer):
    """Splits a Protocol 2.0 byte stream into packets (bytes before a header are skipped).

    Feed it whatever arrived; it yields every complete packet, with ``ok`` False on a CRC mismatch.
    """

    MAX_LENGTH = 1024

    def feed(self, data: bytes) -> Iterator[Packet]:
        """Add ``data``; yield the packets it completes."""
        buf = self._buf
        buf += data
        while True:
            start = buf.find(HEADER2)
            if start < 0:
                keep = _partial_header_len(buf, HEADER2)
                del buf[: len(buf) - keep]
                return
            if start:
                del buf[:start]
            if len(buf) < 7:
                return
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > self.MAX_LENGTH:
                del buf[:1]
                continue
            total = 7 + length
            if len(buf) < total:
                return
            raw = bytes(buf[:total])
            del buf[:total]
            crc = raw[-2] | (raw[-1] << 8)
            ok = crc16(raw[:-2]) == crc
            body = unstuff(raw[7:-2])
            yield Packet(raw[4], body[0], body[1:], ok, raw)


def _partial_header_len(buf: bytearray, header: bytes) -> int:
    """How many trailing bytes of ``buf`` could be the start of ``header``."""
    for k in range(min(len(header) - 1, len(buf)), 0, -1):
        if buf.endswith(header[:k]):
            return k
    return 0


def checksum1(body: bytes) -> int:
    """Protocol 1.0 checksum of ID, LEN, INST/ERR and params: ``~sum & 0xFF``."""
    return (~sum(body)) & 0xFF


def instruction1(dxl_id: int, inst: int, params: bytes = b"") -> bytes:
    """A Protocol 1.0 instruction packet."""
    body = bytes((dxl_id, len(params) + 2, inst)) + bytes(params)
    return HEADER1 + body + bytes((checksum1(body),))


class Decoder1(_StreamBuffer):
    """Splits a Protocol 1.0 byte stream into packets; ``ok`` is False on a checksum mismatch."""

    def feed(self, data: bytes) -> Iterator[Packet]:
        """Add ``data``; yield the packets it completes."""
        buf = self._buf
        buf += data
        while True:
            start = buf.find(HEADER1)
            if start < 0:
                keep = 1 if buf.endswith(b"\xff") else 0
                del buf[: len(buf) - keep]
                return
            # FF FF FF ...: the header is the last two FFs of the run.
            while start + 2 < len(buf) and buf[start + 2] == 0xFF:
                start += 1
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
            ok = checksum1(raw[2:-1]) == raw[-1]
            yield Packet(raw[2], raw[4], raw[5:-1], ok, raw)


def decode_all(data: bytes, protocol: int = 2) -> list[Packet]:
    """Every packet in ``data`` (a convenience for tests and tools)."""
    decoder: Decoder1 | Decoder2 = Decoder2() if protocol == 2 else Decoder1()
    return list(decoder.feed(data))


def first_reply_bytes(packet: bytes | Sequence[int]) -> int:
    """Bytes of the first status packet an instruction ``packet`` (Protocol 2.0 or 1.0, as sent) can bring:
    a READ's or a Sync Read's with its data, a Fast Sync Read's whole reply, a PING's; for any other
    instruction the shortest status packet (a reply can be in no sooner)."""
    if len(packet) >= 10 and packet[0] == 0xFF and packet[1] == 0xFF and packet[2] == 0xFD:
        inst = packet[7]
        if inst in (READ, SYNC_READ, FAST_SYNC_READ) and len(packet) >= 14:
            length = packet[10] | (packet[11] << 8)
            if inst == FAST_SYNC_READ:
                return 8 + (4 + length) * ((packet[5] | (packet[6] << 8)) - 7)
            return 11 + length
        return 14 if inst == PING else 11
    if len(packet) >= 7 and packet[0] == 0xFF and packet[1] == 0xFF and packet[4] == READ:
        return 6 + packet[6]
    return 6
