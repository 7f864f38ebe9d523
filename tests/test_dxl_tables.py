"""Control tables: the e-Manual's addresses and model numbers in the host's tables and the emulator's, no
overlaps, the two agreeing entry by entry, tick and sign conversions."""

from __future__ import annotations

import math

import pytest

from servotween.hardware import tables as t
from servotween.sim.emulator import control_table as ct

SIDES = {"host": t.model, "emulator": ct.model}
"""The two implementations of the e-Manual's tables: the host's (hardware/) and the servos' (the emulator's)."""

# (model, number, items that must be there with (address, size)) — from the e-Manual control tables.
EXPECTED = {
    "XL330-M288": 1200, "XL330-M077": 1190, "XL430-W250": 1060, "XM430-W350": 1020, "XM540-W270": 1120,
    "XH430-W350": 1000, "MX-28": 30, "MX-64": 311, "AX-12A": 12,
}
P2_ITEMS = {"model_number": (0, 2), "firmware_version": (6, 1), "id": (7, 1), "baud_rate": (8, 1),
            "return_delay_time": (9, 1), "operating_mode": (11, 1), "homing_offset": (20, 4),
            "velocity_limit": (44, 4), "max_position_limit": (48, 4), "min_position_limit": (52, 4),
            "shutdown": (63, 1), "torque_enable": (64, 1), "status_return_level": (68, 1),
            "hardware_error_status": (70, 1), "position_p_gain": (84, 2), "bus_watchdog": (98, 1),
            "profile_velocity": (112, 4), "goal_position": (116, 4), "moving": (122, 1),
            "present_velocity": (128, 4), "present_position": (132, 4), "present_input_voltage": (144, 2),
            "present_temperature": (146, 1)}
AX_ITEMS = {"id": (3, 1), "return_delay_time": (5, 1), "cw_angle_limit": (6, 2), "ccw_angle_limit": (8, 2),
            "status_return_level": (16, 1), "torque_enable": (24, 1), "goal_position": (30, 2),
            "moving_speed": (32, 2), "present_position": (36, 2), "present_load": (40, 2)}


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("name, number", EXPECTED.items())
def test_models_have_the_manuals_numbers_and_addresses(side, name, number):
    table = SIDES[side](name)
    assert table.number == number and table.register("model_number").default == number
    items = P2_ITEMS if table.protocol == 2 else AX_ITEMS
    for item, (address, size) in items.items():
        reg = table.register(item)
        assert (reg.address, reg.size) == (address, size), item


@pytest.mark.parametrize("name, number", EXPECTED.items())
def test_the_host_finds_a_model_by_the_number_a_ping_returns(name, number):
    table = t.model(name)
    assert t.model_by_number(number, table.protocol) is table


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("name", EXPECTED)
def test_registers_do_not_overlap(side, name):
    regs = list(SIDES[side](name).registers.values())
    assert [r.address for r in regs] == sorted(r.address for r in regs)
    for a, b in zip(regs, regs[1:]):
        assert a.end <= b.address, (a.name, b.name)


@pytest.mark.parametrize("name", EXPECTED)
def test_the_emulators_eeprom_area_precedes_its_ram(name):
    table = ct.model(name)
    ram_start = 64 if table.protocol == 2 else 24
    assert all(r.eeprom == (r.address < ram_start) for r in table.registers.values())


HOST_FACTS = ("number", "protocol", "span", "centre", "min_tick", "max_tick", "velocity_unit", "current_unit",
              "load_unit", "stall_torque", "fast_sync_read_firmware", "baud_rates")
"""What both implementations know of a model."""


def test_the_emulators_tables_are_the_hosts_entry_by_entry():
    # Two implementations of one spec (as a servo's firmware and the host software are): wherever both hold a fact
    # it must be the same, so a slip in either shows here, not as a host and an emulator agreeing on a wrong address.
    assert list(ct.MODELS) == list(t.MODELS)
    for name, host in t.MODELS.items():
        servo = ct.MODELS[name]
        for fact in HOST_FACTS:
            assert getattr(servo, fact) == getattr(host, fact), (name, fact)
        assert list(servo.registers) == list(host.registers), name
        for item, reg in host.registers.items():
            mine = servo.registers[item]
            assert (mine.address, mine.size, mine.signed, mine.default) == (
                reg.address, reg.size, reg.signed, reg.default), (name, item)


def test_current_or_load_per_model():
    # XL430-W250 and MX-28(2.0) report Present Load; the others Present Current at 126.
    assert t.model("XL430-W250").has("present_load") and not t.model("XL430-W250").has("goal_current")
    assert t.model("MX-28").has("present_load") and t.model("MX-28").current_unit is None
    for name in ("XM430-W350", "XL330-M288", "XH430-W350", "XM540-W270", "MX-64"):
        assert t.model(name).register("present_current").address == 126
    assert t.model("XM430-W350").current_unit == pytest.approx(0.00269)
    assert t.model("XL330-M288").current_unit == pytest.approx(0.001)


def test_features_and_error_bits():
    assert ct.model("XM430-W350").fast_sync_read and ct.model("XL330-M288").fast_sync_read
    assert not ct.model("MX-28").fast_sync_read and not ct.model("AX-12A").fast_sync_read
    assert ct.model("XM430-W350").bus_watchdog and not ct.model("AX-12A").bus_watchdog
    assert ct.model("MX-28").bulk_read and not ct.model("AX-12A").bulk_read
    assert t.model("XM430-W350").error_names(0b100101) == ("input_voltage", "overheating", "overload")
    assert "motor_encoder" not in t.model("XL330-M288").hardware_errors.values()
    assert t.model("AX-12A").error_names(0x24) == ("overheating", "overload")


def test_lookup_accepts_common_spellings_and_names_the_known_models():
    assert t.model("xm430-w350-t") is t.model("XM430-W350")
    assert t.model("MX-28(2.0)") is t.model("MX-28")
    with pytest.raises(KeyError, match="known models: XL330-M288"):
        t.model("XM999")
    with pytest.raises(KeyError, match="the emulator has XL330-M288"):      # the emulator is told its models' names
        ct.model("xm430-w350")


def test_tick_conversion():
    x = t.model("XM430-W350")
    assert x.resolution == pytest.approx(2 * math.pi / 4096)
    assert t.ticks_from_angle(0.0, x) == 2048
    assert t.ticks_from_angle(math.pi / 2, x) == 3072
    assert t.ticks_from_angle(math.pi / 2, x, direction=-1) == 1024
    assert t.ticks_from_angle(0.0, x, offset=math.radians(90)) == 3072
    assert t.angle_from_ticks(3072, x, offset=math.radians(90)) == pytest.approx(0.0)
    ax = t.model("AX-12A")
    assert ax.resolution == pytest.approx(math.radians(300 / 1024))
    assert t.ticks_from_angle(0.0, ax) == 512
    assert t.ticks_from_angle(math.radians(150), ax) == 1024           # one past the top of 0..1023
    assert t.angle_from_ticks(0, ax) == pytest.approx(-math.radians(150))


def test_signed_registers():
    assert t.decode_signed(0xFFFFFFFF, 4) == -1
    assert t.decode_signed(0x7FFFFFFF, 4) == 2**31 - 1
    assert t.decode_signed(0xFF9C, 2) == -100
    assert t.encode_signed(-100, 2) == 0xFF9C
    x = t.model("XM430-W350")
    assert x.register("present_velocity").signed and x.register("goal_position").signed
    assert not x.register("present_input_voltage").signed
    assert t.velocity_from_units(-10, x) == pytest.approx(-10 * 0.229 * 2 * math.pi / 60)
    ax = t.model("AX-12A")
    assert t.velocity_from_units(0x400 | 100, ax) == pytest.approx(-100 * 0.111 * 2 * math.pi / 60)


def test_present_load_as_torque_the_manuals_examples():
    # Protocol 2.0 Present Load: 0.1 % units, -1000..1000, positive counter-clockwise ("512 means a CCW load of
    # about 50 % of the maximum torque"); the stall torques are the e-Manuals' at 12 V
    xl, mx = t.model("XL430-W250"), t.model("MX-28")
    assert (xl.stall_torque, mx.stall_torque) == (1.5, 2.5)
    assert t.torque_from_load(512, xl) == pytest.approx(0.512 * 1.5)
    assert t.torque_from_load(t.encode_signed(-1000, 2), mx) == pytest.approx(-2.5)
    # Protocol 1.0 (AX-12A): bits 0-9 the size, bit 10 set for a clockwise load
    ax = t.model("AX-12A")
    assert t.torque_from_load(512, ax) == pytest.approx(0.512 * 1.5)
    assert t.torque_from_load(1024 + 512, ax) == pytest.approx(-0.512 * 1.5)
    assert math.isnan(t.torque_from_load(100, t.model("XM430-W350")))      # Present Current instead
