"""Both sides' packet codecs against the example packets the ROBOTIS e-Manual publishes (Protocol 2.0 and 1.0):
the host's (hardware/protocol.py: instruction packets out, status packets in) and the servos' (the emulator's
protocol2.py and protocol1.py: instruction packets in, status packets out). The manual's packets are the oracle of
both; where one side's packets are the other's input, each also reads what the other writes."""

from __future__ import annotations

import pytest

from servotween.hardware import protocol as p
from servotween.sim.emulator import protocol1 as servo1
from servotween.sim.emulator import protocol2 as servo2


def h(text: str) -> bytes:
    return bytes.fromhex(text)


@pytest.mark.parametrize("crc16", [p.crc16, servo2.crc16], ids=["host", "servo"])
def test_crc16_check_value(crc16):
    # CRC-16/BUYPASS (poly 0x8005, init 0, no reflection): the catalogue's check value of "123456789".
    assert crc16(b"123456789") == 0xFEE8


# (id, instruction, params, the e-Manual's packet)
INSTRUCTIONS = [
    (0x01, p.PING, "", "FF FF FD 00 01 03 00 01 19 4E"),
    (0xFE, p.PING, "", "FF FF FD 00 FE 03 00 01 31 42"),
    (0x01, p.READ, "84 00 04 00", "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
    (0x01, p.WRITE, "74 00 00 02 00 00", "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
    (0x01, p.REG_WRITE, "68 00 C8 00 00 00", "FF FF FD 00 01 09 00 04 68 00 C8 00 00 00 AE 8E"),
    (0x01, p.ACTION, "", "FF FF FD 00 01 03 00 05 02 CE"),
    (0x01, p.FACTORY_RESET, "01", "FF FF FD 00 01 04 00 06 01 A1 E6"),
    (0x01, p.REBOOT, "", "FF FF FD 00 01 03 00 08 2F 4E"),
    (0x01, p.CLEAR, "01 44 58 4C 22", "FF FF FD 00 01 08 00 10 01 44 58 4C 22 B1 DC"),
    (0xFE, p.SYNC_READ, "84 00 04 00 01 02", "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"),
    (0xFE, p.SYNC_WRITE, "74 00 04 00 01 96 00 00 00 02 AA 00 00 00",
     "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87"),
    (0xFE, p.FAST_SYNC_READ, "84 00 04 00 03 07 04", "FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2"),
    (0xFE, p.BULK_READ, "01 90 00 02 00 02 92 00 01 00",
     "FF FF FD 00 FE 0D 00 92 01 90 00 02 00 02 92 00 01 00 1A 05"),
    (0xFE, p.BULK_WRITE, "01 20 00 02 00 A0 00 02 1F 00 01 00 50",
     "FF FF FD 00 FE 10 00 93 01 20 00 02 00 A0 00 02 1F 00 01 00 50 B7 68"),
]

# (id, error, params, the e-Manual's packet)
STATUSES = [
    (0x01, 0, "06 04 26", "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),
    (0x02, 0, "06 04 26", "FF FF FD 00 02 07 00 55 00 06 04 26 6F 6D"),
    (0x01, 0, "A6 00 00 00", "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),
    (0x02, 0, "1F 08 00 00", "FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"),
    (0x01, 0, "", "FF FF FD 00 01 04 00 55 00 A1 0C"),
    (0x01, 0, "77 00", "FF FF FD 00 01 06 00 55 00 77 00 C3 69"),
    (0x02, 0, "24", "FF FF FD 00 02 05 00 55 00 24 8B A9"),
]


@pytest.mark.parametrize("dxl_id, inst, params, expected", INSTRUCTIONS)
def test_the_host_writes_the_manuals_instruction_packets(dxl_id, inst, params, expected):
    packet = p.instruction(dxl_id, inst, h(params))
    assert packet == h(expected)
    (decoded,) = p.decode_all(packet)
    assert (decoded.id, decoded.instruction, decoded.params, decoded.ok) == (dxl_id, inst, h(params), True)


@pytest.mark.parametrize("dxl_id, inst, params, expected", INSTRUCTIONS)
def test_the_servos_read_the_manuals_instruction_packets(dxl_id, inst, params, expected):
    (decoded,) = servo2.Decoder().feed(h(expected))
    assert (decoded.id, decoded.instruction, decoded.params, decoded.ok) == (dxl_id, inst, h(params), True)
    assert decoded.raw == h(expected)


@pytest.mark.parametrize("dxl_id, error, params, expected", STATUSES)
def test_the_servos_write_the_manuals_status_packets_and_the_host_reads_them(dxl_id, error, params, expected):
    assert servo2.status(dxl_id, error, h(params)) == h(expected)
    (decoded,) = p.decode_all(h(expected))
    assert decoded.instruction == p.STATUS and decoded.params == bytes((error,)) + h(params) and decoded.ok


def test_fast_sync_read_reply_matches_the_manual():
    # Three servos answer one packet; each part's CRC runs on from the packet's start (e-Manual example).
    replies = [(0, 3, h("A6 00 00 00")), (0, 7, h("1F 08 00 00")), (0, 4, h("FF 03 00 00"))]
    expected = h("FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08"
                 "00 07 1F 08 00 00 16 CA"
                 "00 04 FF 03 00 00 D1 9E")
    parts = servo2.fast_status(replies)
    assert [len(x) for x in parts] == [16, 8, 8] and b"".join(parts) == expected
    (decoded,) = p.decode_all(expected)
    assert decoded.ok and decoded.id == p.BROADCAST_ID


def test_a_fast_reply_cut_short_keeps_the_length_of_every_part_asked_for():
    replies = [(0, 3, h("A6 00 00 00")), (0, 7, h("1F 08 00 00"))]
    (first, second) = servo2.fast_status(replies, length=0x19)
    assert first[5:7] == h("19 00") and first[:5] == h("FF FF FD 00 FE")
    assert first + second == h("FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA")


def test_fast_bulk_read_reply_matches_the_manual():
    # Different lengths per servo (4, 2 and 1 bytes). (The manual's instruction packet for this example
    # repeats the Fast Sync Read example's CRC, 20 F2, which does not belong to its bytes; the reply is right.)
    replies = [(0, 3, h("A6 00 00 00")), (0, 7, h("A5 01")), (0, 4, h("1F"))]
    expected = h("FF FF FD 00 FE 14 00 55 00 03 A6 00 00 00 67 A4"
                 "00 07 A5 01 24 74"
                 "00 04 1F D9 C1")
    assert b"".join(servo2.fast_status(replies)) == expected


def test_byte_stuffing_both_ways():
    params = h("FF FF FD 01 FF FF FD")
    packet = p.instruction(1, p.WRITE, params)
    body = packet[7:-2]
    assert body == bytes((p.WRITE,)) + h("FF FF FD FD 01 FF FF FD FD")
    assert packet[5] | (packet[6] << 8) == len(body) + 2
    assert p.crc16(packet[:-2]) == packet[-2] | (packet[-1] << 8)
    for decoded in (*p.decode_all(packet), *servo2.Decoder().feed(packet)):
        assert decoded.params == params and decoded.ok
    reply = servo2.status(1, 0, params)                     # a READ's data that looks like a header
    assert reply[9:-2] == h("FF FF FD FD 01 FF FF FD FD") and reply[5] | (reply[6] << 8) == len(reply) - 7
    (decoded,) = p.decode_all(reply)
    assert decoded.params == b"\x00" + params and decoded.ok


def test_host_decoder_splits_a_stream_skips_noise_and_flags_bad_crc():
    good = servo2.status(1, 0, h("A6 00 00 00"))
    bad = bytearray(servo2.status(2, 0, h("1F 08 00 00")))
    bad[9] ^= 0x01
    stream = b"\x00\x13\xff" + good + bytes(bad) + good[:5]
    decoder = p.Decoder2()
    packets = []
    for k in range(0, len(stream), 3):                      # arrives in pieces
        packets += list(decoder.feed(stream[k:k + 3]))
    assert [(x.id, x.ok) for x in packets] == [(1, True), (2, False)]
    assert decoder.pending == 5


def test_servo_decoder_splits_a_stream_skips_noise_and_flags_bad_crc():
    good = p.instruction(1, p.READ, h("84 00 04 00"))
    bad = bytearray(p.instruction(2, p.READ, h("84 00 04 00")))
    bad[9] ^= 0x01
    stream = b"\xff\xff\xfd" + good + bytes(bad) + good[:6]
    decoder = servo2.Decoder()
    packets = []
    for k in range(0, len(stream), 2):
        packets += list(decoder.feed(stream[k:k + 2]))
    assert [(x.id, x.ok) for x in packets] == [(1, True), (2, False)]
    assert decoder.pending == 6
    decoder.clear()                                         # a servo's inter-byte timeout drops the partial packet
    assert decoder.pending == 0 and [x.id for x in decoder.feed(good)] == [1]


# Protocol 1.0 (e-Manual protocol1 page).
P1 = [
    (0x01, p.PING, "", "FF FF 01 02 01 FB"),
    (0x01, p.READ, "2B 01", "FF FF 01 04 02 2B 01 CC"),
    (0xFE, p.WRITE, "03 01", "FF FF FE 04 03 03 01 F6"),
    (0x01, p.REG_WRITE, "1E F4 01", "FF FF 01 05 04 1E F4 01 E2"),
    (0xFE, p.ACTION, "", "FF FF FE 02 05 FA"),
    (0x00, p.FACTORY_RESET, "", "FF FF 00 02 06 F7"),
    (0xFE, p.SYNC_WRITE, "1E 04 00 10 00 50 01 01 20 02 60 03",
     "FF FF FE 0E 83 1E 04 00 10 00 50 01 01 20 02 60 03 67"),
    (0xFE, p.BULK_READ, "00 02 01 1E 02 02 24", "FF FF FE 09 92 00 02 01 1E 02 02 24 1D"),
    (0x01, p.WRITE, "0C 64 AA", "FF FF 01 05 03 0C 64 AA DC"),
]


@pytest.mark.parametrize("dxl_id, inst, params, expected", P1)
def test_protocol1_instructions_match_the_manual(dxl_id, inst, params, expected):
    packet = p.instruction1(dxl_id, inst, h(params))
    assert packet == h(expected)
    for decoded in (*p.decode_all(packet, protocol=1), *servo1.Decoder().feed(h(expected))):
        assert (decoded.id, decoded.instruction, decoded.params, decoded.ok) == (dxl_id, inst, h(params), True)


@pytest.mark.parametrize("dxl_id, error, params, expected", [
    (0x01, 0, "", "FF FF 01 02 00 FC"),
    (0x01, 0, "20", "FF FF 01 03 00 20 DB"),
    (0x00, 0, "", "FF FF 00 02 00 FD"),
    (0x01, 0, "00 80", "FF FF 01 04 00 00 80 7A"),
    (0x02, 0, "00 80", "FF FF 02 04 00 00 80 79"),
    (0x01, 0x24, "", "FF FF 01 02 24 D8"),
])
def test_protocol1_statuses_match_the_manual(dxl_id, error, params, expected):
    assert servo1.status(dxl_id, error, h(params)) == h(expected)
    (decoded,) = p.decode_all(h(expected), protocol=1)
    assert (decoded.id, decoded.instruction, decoded.params, decoded.ok) == (dxl_id, error, h(params), True)


def test_protocol1_decoders_flag_a_bad_checksum():
    packet = bytearray(servo1.status(1, 0, h("20")))
    packet[-1] ^= 0xFF
    (decoded,) = p.decode_all(b"\xff" + bytes(packet), protocol=1)
    assert decoded.id == 1 and not decoded.ok
    packet = bytearray(p.instruction1(1, p.READ, h("2B 01")))
    packet[-1] ^= 0xFF
    (decoded,) = servo1.Decoder().feed(b"\xff" + bytes(packet))     # FF FF FF: the header is the last two
    assert (decoded.id, decoded.instruction, decoded.ok) == (1, p.READ, False)


@pytest.mark.parametrize("instruction, reply", [
    # the e-Manual's instruction packets and the status packets its examples answer them with
    ("FF FF FD 00 01 03 00 01 19 4E", "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),                   # PING
    ("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15", "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),     # READ
    ("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89", "FF FF FD 00 01 04 00 55 00 A1 0C"),           # WRITE
    ("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA",                                                # SYNC READ:
     "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),                                                  # ID 1 first
    ("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2",                                             # FAST SYNC
     "FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E"),
    ("FF FF 01 04 02 2B 01 CC", "FF FF 01 03 00 20 DB"),                                               # 1.0 READ
    ("FF FF 01 05 03 0C 64 AA DC", "FF FF 01 02 00 FC"),                                               # 1.0 WRITE
])
def test_first_reply_bytes_is_the_length_of_the_first_status_packet(instruction, reply):
    assert p.first_reply_bytes(h(instruction)) == len(h(reply))
    assert p.first_reply_bytes(list(h(instruction))) == len(h(reply))      # as dynamixel-sdk hands it over
