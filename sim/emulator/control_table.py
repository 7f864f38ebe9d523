"""The emulated servos' control tables, as their firmware keeps them, and what else it knows of each model.

This is the servo side's own copy of the ROBOTIS e-Manual's control tables (address, size, access, initial value,
range): a real servo and the host software are two implementations of one spec, and so are the emulator and
``hardware/`` (whose tables hold what the host needs to talk to a servo). ``tests/test_dxl_tables.py`` compares
the two, entry by entry, wherever both hold the same fact.

Each series' table is written as the e-Manual prints it, one row per item; a model takes its series' table
without the items it lacks, with its own initial values and ranges where they differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping

RPM = 2.0 * math.pi / 60.0
"""One revolution per minute in rad/s."""


@dataclass(frozen=True)
class Item:
    """One control-table item.

    Attributes:
        name: snake_case name (``goal_position``).
        address: first byte's address.
        size: 1, 2 or 4 bytes, little-endian.
        writable: the e-Manual's access RW (False: R).
        eeprom: in the EEPROM area (writable only while torque is off, kept at power-off).
        torque_off_only: writable only while torque is off although in RAM (the Indirect Addresses).
        signed: the value is two's complement.
        default: the initial value after power-on / factory reset (None: the e-Manual gives none, the firmware
            sets it).
        low, high: the range a write must lie in (None: any value of the size).
    """

    name: str
    address: int
    size: int
    writable: bool = True
    eeprom: bool = False
    torque_off_only: bool = False
    signed: bool = False
    default: int | None = None
    low: int | None = None
    high: int | None = None

    @property
    def end(self) -> int:
        """One past the last byte's address."""
        return self.address + self.size

    @property
    def locked_by_torque(self) -> bool:
        """Writes are refused while torque is on (the EEPROM area, the Indirect Addresses)."""
        return self.eeprom or self.torque_off_only


@dataclass(frozen=True)
class ServoModel:
    """What the emulated firmware of one Dynamixel model knows.

    Attributes:
        name: the model's name (``XM430-W350``).
        number: the Model Number item's value (what PING returns).
        protocol: 1 or 2.
        registers: the control table's items by name, in order of address.
        firmware: the Firmware Version the emulated servo reports.
        span: the angle the position range covers, rad (2π over 4096 ticks for X/MX, 300° over 1024 for AX).
        centre: the tick value of angle 0.
        min_tick, max_tick: the tick range of position mode.
        velocity_unit: rad/s per unit of Present/Goal Velocity (0.229 rpm on X/MX, 0.111 rpm on AX).
        current_unit: A per unit of Present Current, or None if the model reports Present Load instead.
        load_unit: fraction of the stall torque per unit of Present Load (0.001 = 0.1 %), or None.
        stall_torque: N·m at the nominal voltage (the e-Manual's specifications).
        stall_current: A at stall (what Present Current reads at the stall torque).
        voltage: nominal input voltage (V): what Present Input Voltage reads.
        fast_sync_read_firmware: lowest firmware version that has Fast Sync/Bulk Read, None if none has.
        baud_rates: Baud Rate item value → bits per second.
        bulk_read: the firmware has BULK READ (every Protocol 2.0 model; on Protocol 1.0 the MX series, not the AX).
    """

    name: str
    number: int
    protocol: int
    registers: Mapping[str, Item]
    firmware: int
    span: float
    centre: int
    min_tick: int
    max_tick: int
    velocity_unit: float
    current_unit: float | None
    load_unit: float | None
    stall_torque: float
    stall_current: float
    voltage: float
    fast_sync_read_firmware: int | None
    baud_rates: Mapping[int, int] = field(default_factory=dict)
    bulk_read: bool = True

    @property
    def resolution(self) -> float:
        """Radians per tick."""
        return self.span / (self.max_tick - self.min_tick + 1)

    @property
    def fast_sync_read(self) -> bool:
        """Whether the firmware the emulator reports has Fast Sync Read."""
        return self.fast_sync_read_firmware is not None and self.firmware >= self.fast_sync_read_firmware

    @property
    def bus_watchdog(self) -> bool:
        """The model has the Bus Watchdog item."""
        return "bus_watchdog" in self.registers

    def register(self, name: str) -> Item:
        """The item called ``name``; KeyError naming the model if it has none."""
        try:
            return self.registers[name]
        except KeyError:
            raise KeyError(f"{self.name} has no register {name!r}") from None

    def has(self, name: str) -> bool:
        """Whether the model has an item called ``name``."""
        return name in self.registers

    @property
    def indirect(self) -> tuple[tuple[Item, Item], ...]:
        """(Indirect Address n, Indirect Data n) for n = 1, 2, …: reading or writing Indirect Data n acts on the
        byte whose address Indirect Address n holds (empty for a model without them)."""
        pairs = []
        n = 1
        while f"indirect_address_{n}" in self.registers:
            pairs.append((self.registers[f"indirect_address_{n}"], self.registers[f"indirect_data_{n}"]))
            n += 1
        return tuple(pairs)


# -- the tables as the e-Manual prints them --------------------------------------------------------------

Row = tuple[int, int, str, str, "int | None", "tuple[int, int] | None"]
"""(address, size, name, access ``R``/``RW``, initial value or None, range (low, high) or None)."""

X_EEPROM: tuple[Row, ...] = (
    (0, 2, "model_number", "R", None, None),                 # the model's number
    (2, 4, "model_information", "R", 0, None),
    (6, 1, "firmware_version", "R", None, None),             # the model's firmware
    (7, 1, "id", "RW", 1, (0, 252)),
    (8, 1, "baud_rate", "RW", 1, (0, 7)),
    (9, 1, "return_delay_time", "RW", 250, (0, 254)),
    (10, 1, "drive_mode", "RW", 0, (0, 13)),
    (11, 1, "operating_mode", "RW", 3, (0, 16)),
    (12, 1, "secondary_id", "RW", 255, (0, 255)),
    (13, 1, "protocol_type", "RW", 2, (1, 2)),
    (20, 4, "homing_offset", "RW", 0, (-1044479, 1044479)),
    (24, 4, "moving_threshold", "RW", 10, (0, 1023)),
    (31, 1, "temperature_limit", "RW", 80, (0, 100)),
    (32, 2, "max_voltage_limit", "RW", 160, None),
    (34, 2, "min_voltage_limit", "RW", 95, None),
    (36, 2, "pwm_limit", "RW", 885, (0, 885)),
    (38, 2, "current_limit", "RW", None, None),              # the model's limit, and its range 0 to it
    (40, 4, "acceleration_limit", "RW", 32767, (0, 32767)),
    (44, 4, "velocity_limit", "RW", None, (0, 1023)),
    (48, 4, "max_position_limit", "RW", 4095, (0, 4095)),
    (52, 4, "min_position_limit", "RW", 0, (0, 4095)),
    (63, 1, "shutdown", "RW", 52, None),
)
"""The EEPROM area of the Protocol 2.0 X series and MX(2.0)."""

X_RAM: tuple[Row, ...] = (
    (64, 1, "torque_enable", "RW", 0, (0, 1)),
    (65, 1, "led", "RW", 0, (0, 1)),
    (68, 1, "status_return_level", "RW", 2, (0, 2)),
    (69, 1, "registered_instruction", "R", 0, None),
    (70, 1, "hardware_error_status", "R", 0, None),
    (76, 2, "velocity_i_gain", "RW", 1920, (0, 16383)),
    (78, 2, "velocity_p_gain", "RW", 100, (0, 16383)),
    (80, 2, "position_d_gain", "RW", 0, (0, 16383)),
    (82, 2, "position_i_gain", "RW", 0, (0, 16383)),
    (84, 2, "position_p_gain", "RW", None, (0, 16383)),
    (88, 2, "feedforward_2nd_gain", "RW", 0, (0, 16383)),
    (90, 2, "feedforward_1st_gain", "RW", 0, (0, 16383)),
    (98, 1, "bus_watchdog", "RW", 0, (0, 127)),
    (100, 2, "goal_pwm", "RW", 0, (-885, 885)),
    (102, 2, "goal_current", "RW", 0, None),                 # ± the model's Current Limit
    (104, 4, "goal_velocity", "RW", 0, None),                # ± the top of its Velocity Limit's range
    (108, 4, "profile_acceleration", "RW", 0, (0, 32767)),
    (112, 4, "profile_velocity", "RW", 0, (0, 32767)),
    (116, 4, "goal_position", "RW", None, (-1048575, 1048575)),
    (120, 2, "realtime_tick", "R", 0, None),
    (122, 1, "moving", "R", 0, None),
    (123, 1, "moving_status", "R", 0, None),
    (124, 2, "present_pwm", "R", 0, None),
    (126, 2, "present_current", "R", 0, None),               # or Present Load, by model
    (126, 2, "present_load", "R", 0, None),
    (128, 4, "present_velocity", "R", 0, None),
    (132, 4, "present_position", "R", 0, None),
    (136, 4, "velocity_trajectory", "R", 0, None),
    (140, 4, "position_trajectory", "R", 0, None),
    (144, 2, "present_input_voltage", "R", None, None),
    (146, 1, "present_temperature", "R", None, None),
    (147, 1, "backup_ready", "R", 0, None),                  # firmware with the Control Table Backup: reads 0
)
"""The RAM area of the Protocol 2.0 X series and MX(2.0), the Indirect Addresses and Data aside."""

X_SIGNED = frozenset({"homing_offset", "bus_watchdog", "goal_pwm", "goal_current", "goal_velocity", "goal_position",
                      "present_pwm", "present_current", "present_load", "present_velocity", "present_position",
                      "velocity_trajectory", "position_trajectory"})
"""The X-series items that hold two's-complement values (Bus Watchdog reads -1 once it expired)."""

AX_EEPROM: tuple[Row, ...] = (
    (0, 2, "model_number", "R", 12, None),
    (2, 1, "firmware_version", "R", None, None),
    (3, 1, "id", "RW", 1, (0, 253)),
    (4, 1, "baud_rate", "RW", 1, (0, 254)),
    (5, 1, "return_delay_time", "RW", 250, (0, 254)),
    (6, 2, "cw_angle_limit", "RW", 0, (0, 1023)),
    (8, 2, "ccw_angle_limit", "RW", 1023, (0, 1023)),
    (11, 1, "temperature_limit", "RW", 70, (0, 150)),
    (12, 1, "min_voltage_limit", "RW", 60, (50, 160)),
    (13, 1, "max_voltage_limit", "RW", 140, (50, 160)),
    (14, 2, "max_torque", "RW", 1023, (0, 1023)),
    (16, 1, "status_return_level", "RW", 2, (0, 2)),
    (17, 1, "alarm_led", "RW", 36, (0, 127)),
    (18, 1, "shutdown", "RW", 36, (0, 127)),
)
"""The EEPROM area of the AX-12A (Protocol 1.0)."""

AX_RAM: tuple[Row, ...] = (
    (24, 1, "torque_enable", "RW", 0, (0, 1)),
    (25, 1, "led", "RW", 0, (0, 1)),
    (26, 1, "cw_compliance_margin", "RW", 1, None),
    (27, 1, "ccw_compliance_margin", "RW", 1, None),
    (28, 1, "cw_compliance_slope", "RW", 32, None),
    (29, 1, "ccw_compliance_slope", "RW", 32, None),
    (30, 2, "goal_position", "RW", None, (0, 1023)),
    (32, 2, "moving_speed", "RW", 0, (0, 2047)),
    (34, 2, "torque_limit", "RW", 1023, (0, 1023)),
    (36, 2, "present_position", "R", 0, None),
    (38, 2, "present_speed", "R", 0, None),
    (40, 2, "present_load", "R", 0, None),
    (42, 1, "present_voltage", "R", None, None),
    (43, 1, "present_temperature", "R", None, None),
    (44, 1, "registered", "R", 0, None),
    (46, 1, "moving", "R", 0, None),
    (47, 1, "lock", "RW", 0, (0, 1)),
    (48, 2, "punch", "RW", 32, (0, 1023)),
)
"""The RAM area of the AX-12A (Protocol 1.0; speeds and loads are sign and magnitude, not signed)."""

IndirectLayout = tuple[tuple[int, int, int], ...]
"""Blocks of Indirect Addresses: (first Indirect Address's address, first Indirect Data's address, count)."""
X430_INDIRECT: IndirectLayout = ((168, 224, 28), (578, 634, 28))
"""X430/X540 and MX(2.0): Indirect Address 1–28 at 168–222 for Indirect Data 1–28 at 224–251, 29–56 at 578–632
for 634–661 (Protocol 2.0 only above 255)."""
X330_INDIRECT: IndirectLayout = ((168, 208, 20),)
"""X330: Indirect Address 1–20 at 168–206 for Indirect Data 1–20 at 208–227."""


@dataclass(frozen=True)
class Variant:
    """How one model's control table differs from its series'.

    Attributes:
        initial: initial values where the model's differ from the series' rows (or the rows give none).
        ranges: ranges (low, high) where the model's differ from the series' rows.
        without: the series' items this model does not have.
        indirect: its Indirect Address and Data blocks (none for Protocol 1.0).
    """

    initial: Mapping[str, int] = field(default_factory=dict)
    ranges: Mapping[str, tuple[int, int]] = field(default_factory=dict)
    without: frozenset[str] = frozenset()
    indirect: IndirectLayout = ()


def _items(rows: tuple[Row, ...], eeprom: bool, signed: frozenset[str], variant: Variant) -> list[Item]:
    """The items of ``rows`` (one area of a series' table) as ``variant`` has them."""
    out = []
    for address, size, name, access, initial, limits in rows:
        if name in variant.without:
            continue
        low, high = variant.ranges.get(name, limits or (None, None))
        out.append(Item(name, address, size, writable=access == "RW", eeprom=eeprom, signed=name in signed,
                        default=variant.initial.get(name, initial), low=low, high=high))
    return out


def _indirect(layout: IndirectLayout) -> list[Item]:
    """The Indirect Address and Data items of ``layout``: each address item (2 bytes, written only while torque is
    off) starts at its own data item and may name any RAM address up to the last Indirect Data."""
    top = max((data + count - 1 for _, data, count in layout), default=0)
    items, n = [], 1
    for address, data, count in layout:
        for k in range(count):
            items.append(Item(f"indirect_address_{n}", address + 2 * k, 2, torque_off_only=True, default=data + k,
                              low=64, high=top))
            items.append(Item(f"indirect_data_{n}", data + k, 1, default=0))
            n += 1
    return items


def _table(eeprom: tuple[Row, ...], ram: tuple[Row, ...], signed: frozenset[str],
          variant: Variant) -> Mapping[str, Item]:
    """A model's control table: its series' EEPROM and RAM rows as ``variant`` has them, then its Indirect
    Addresses and Data; by name, in order of address."""
    items = _items(eeprom, True, signed, variant) + _items(ram, False, signed, variant) + _indirect(variant.indirect)
    return MappingProxyType({i.name: i for i in sorted(items, key=lambda i: i.address)})


def _x_table(number: int, initial: Mapping[str, int], *, current_limit: int | None = None,
             velocity_max: int = 1023, without: frozenset[str] = frozenset(),
             indirect: IndirectLayout = X430_INDIRECT) -> Mapping[str, Item]:
    """An X / MX(2.0) model's table: ``current_limit`` None for a model with Present Load (no Current Limit,
    Goal Current or Present Current), else its Current Limit (and the range of Goal Current); Goal Velocity within
    ± ``velocity_max``, the top of Velocity Limit's range."""
    if current_limit is None:
        without |= {"current_limit", "goal_current", "present_current"}
        ranges: dict[str, tuple[int, int]] = {}
    else:
        without |= {"present_load"}
        ranges = {"current_limit": (0, current_limit), "goal_current": (-current_limit, current_limit)}
        initial = {**initial, "current_limit": current_limit}
    ranges.update(velocity_limit=(0, velocity_max), goal_velocity=(-velocity_max, velocity_max))
    variant = Variant({"model_number": number, **initial}, ranges, without, indirect)
    return _table(X_EEPROM, X_RAM, X_SIGNED, variant)


X_BAUD_RATES = MappingProxyType({0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
                                 6: 4_000_000, 7: 4_500_000})
"""Baud Rate (8) values of Protocol 2.0 X/MX(2.0)."""
AX_BAUD_RATES = MappingProxyType({1: 1_000_000, 3: 500_000, 4: 400_000, 7: 250_000, 9: 200_000, 16: 115200,
                                  34: 57600, 103: 19200, 207: 9600})
"""Baud Rate (4) values of the AX-12A (2 000 000 / (value + 1) bps)."""

_X = ServoModel(name="", number=0, protocol=2, registers=MappingProxyType({}), firmware=46, span=2.0 * math.pi,
                centre=2048, min_tick=0, max_tick=4095, velocity_unit=0.229 * RPM, current_unit=0.00269,
                load_unit=None, stall_torque=0.0, stall_current=0.0, voltage=12.0, fast_sync_read_firmware=45,
                baud_rates=X_BAUD_RATES)
"""What the X series and MX(2.0) share; each model replaces the rest."""
_XL330 = {"temperature_limit": 70, "max_voltage_limit": 70, "min_voltage_limit": 35, "shutdown": 53}
"""The XL330s' EEPROM initial values that differ from the X series'."""
_X330 = frozenset({"acceleration_limit"})
_MX = frozenset({"backup_ready"})

_MODELS = [
    replace(_X, name="XL330-M288", number=1200,
            registers=_x_table(1200, {**_XL330, "velocity_limit": 445, "position_p_gain": 400, "velocity_i_gain": 1600,
                                      "velocity_p_gain": 180}, current_limit=1750, velocity_max=2047, without=_X330,
                               indirect=X330_INDIRECT),
            current_unit=0.001, stall_torque=0.52, stall_current=1.47, voltage=5.0, fast_sync_read_firmware=46),
    replace(_X, name="XL330-M077", number=1190,
            registers=_x_table(1190, {**_XL330, "velocity_limit": 1620, "position_p_gain": 400, "position_i_gain": 400,
                                      "velocity_i_gain": 400, "velocity_p_gain": 40}, current_limit=1750,
                               velocity_max=2047, without=_X330, indirect=X330_INDIRECT),
            current_unit=0.001, stall_torque=0.215, stall_current=1.47, voltage=5.0, fast_sync_read_firmware=46),
    replace(_X, name="XL430-W250", number=1060,
            registers=_x_table(1060, {"temperature_limit": 72, "max_voltage_limit": 140, "min_voltage_limit": 60,
                                      "velocity_limit": 265, "position_p_gain": 640, "position_d_gain": 4000,
                                      "velocity_i_gain": 1000}, without=frozenset({"acceleration_limit"})),
            current_unit=None, load_unit=0.001, stall_torque=1.5, stall_current=1.4),
    replace(_X, name="XM430-W350", number=1020,
            registers=_x_table(1020, {"velocity_limit": 350, "position_p_gain": 800}, current_limit=1193),
            stall_torque=4.1, stall_current=2.3),
    replace(_X, name="XM540-W270", number=1120,
            registers=_x_table(1120, {"velocity_limit": 128, "position_p_gain": 800}, current_limit=2047,
                               without=frozenset({"acceleration_limit"})),
            stall_torque=10.6, stall_current=4.4),
    replace(_X, name="XH430-W350", number=1000,
            registers=_x_table(1000, {"velocity_limit": 130, "position_p_gain": 900}, current_limit=648,
                               without=frozenset({"acceleration_limit"})),
            stall_torque=3.4, stall_current=1.3),
    replace(_X, name="MX-28", number=30, firmware=43,
            registers=_x_table(30, {"velocity_limit": 380, "position_p_gain": 850}, without=_MX),
            current_unit=None, load_unit=0.001, stall_torque=2.5, stall_current=1.4, fast_sync_read_firmware=None),
    replace(_X, name="MX-64", number=311, firmware=43,
            registers=_x_table(311, {"velocity_limit": 435, "position_p_gain": 850}, current_limit=1941, without=_MX),
            current_unit=0.00336, stall_torque=6.0, stall_current=4.1, fast_sync_read_firmware=None),
    ServoModel(name="AX-12A", number=12, protocol=1, registers=_table(AX_EEPROM, AX_RAM, frozenset(), Variant()),
               firmware=24, span=math.radians(300.0), centre=512, min_tick=0, max_tick=1023,
               velocity_unit=0.111 * RPM, current_unit=None, load_unit=0.001, stall_torque=1.5, stall_current=1.5,
               voltage=12.0, fast_sync_read_firmware=None, baud_rates=AX_BAUD_RATES, bulk_read=False),
]

MODELS: Mapping[str, ServoModel] = MappingProxyType({m.name: m for m in _MODELS})
"""Every model the emulator has, by name."""


def model(name: str) -> ServoModel:
    """The model called ``name`` (one of :data:`MODELS`).

    Raises:
        KeyError: an unknown model; the message lists the known ones.
    """
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown Dynamixel model {name!r}; the emulator has {', '.join(MODELS)}") from None
