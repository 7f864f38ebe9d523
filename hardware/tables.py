"""Dynamixel control tables as data: registers, units, features and defaults of each supported model.

Addresses, sizes, access and initial values are those of the ROBOTIS e-Manual's control tables (checked
against the addresses the dynamixel-sdk examples use). A model is a :class:`ModelTable`; look one up by name
with :func:`model` or by the number a PING returns with :func:`model_by_number`.

Position conversion (SI): ``ticks = centre + direction * (angle + offset) / resolution`` with ``resolution``
in radians per tick (Protocol 2.0 X/MX: 2π/4096 around 2048; AX-12A: 300°/1024 around 512), and back with
:func:`angle_from_ticks`. Registers marked ``signed`` hold two's-complement values; the SDK hands them back
unsigned, :func:`decode_signed` restores the sign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Iterable, Mapping

RPM = 2.0 * math.pi / 60.0
"""One revolution per minute in rad/s."""


@dataclass(frozen=True)
class Register:
    """One control-table item.

    Attributes:
        name: snake_case name (``goal_position``).
        address: first byte's address.
        size: 1, 2 or 4 bytes, little-endian.
        writable: False for read-only items.
        eeprom: True for the EEPROM area (writable only while torque is off, kept at power-off).
        torque_off_only: writable only while torque is off although in RAM (the Indirect Addresses).
        signed: the value is two's complement.
        default: the initial value after power-on / factory reset, or None where the e-Manual gives none.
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
class ModelTable:
    """Everything servotween knows about one Dynamixel model.

    Attributes:
        name: the model's name as robot configs write it (``XM430-W350``).
        number: the Model Number register's value (what PING returns).
        protocol: 1 or 2.
        registers: by name.
        span: the angle the position range covers, rad (2π over 4096 ticks for X/MX, 300° over 1024 for AX).
        centre: the tick value of angle 0.
        min_tick, max_tick: the tick range of position mode.
        velocity_unit: rad/s per unit of Present/Goal Velocity (0.229 rpm on X/MX, 0.111 rpm on AX).
        current_unit: A per unit of Present Current, or None if the model reports Present Load instead.
        load_unit: fraction of the stall torque per unit of Present Load (0.001 = 0.1 %), or None.
        stall_torque: N·m at the nominal voltage (what a load of 100 % means), from the model's e-Manual
            specifications (XL430-W250 1.5 N·m at 12 V, 1.4 A; MX-28(2.0) 2.5 N·m at 12 V, 1.4 A; MX-64(2.0)
            6.0 N·m at 12 V, 4.1 A).
        stall_current: A at stall (for converting torque to current).
        voltage: nominal input voltage (V).
        fast_sync_read_firmware: lowest firmware version that has Fast Sync/Bulk Read, None if none has.
        bus_watchdog: the model has the Bus Watchdog register.
        hardware_errors: Hardware Error Status bit → name (Protocol 2.0), or status-packet error bit → name
            (Protocol 1.0, where the alarms are in every status packet).
        firmware: the firmware version the emulator reports.
        baud_rates: Baud Rate register value → bits per second.
        bulk_read: the firmware has BULK READ (every Protocol 2.0 model; on Protocol 1.0 only the MX series, not
            the AX).
    """

    name: str
    number: int
    protocol: int
    registers: Mapping[str, Register]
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
    bus_watchdog: bool
    hardware_errors: Mapping[int, str]
    firmware: int
    baud_rates: Mapping[int, int] = field(default_factory=dict)
    bulk_read: bool = True

    @property
    def resolution(self) -> float:
        """Radians per tick."""
        return self.span / (self.max_tick - self.min_tick + 1)

    @property
    def ram_start(self) -> int:
        """First address of the RAM area (everything below is EEPROM)."""
        return min(r.address for r in self.registers.values() if not r.eeprom)

    @property
    def fast_sync_read(self) -> bool:
        """Whether the firmware the emulator reports supports Fast Sync Read."""
        return self.fast_sync_read_firmware is not None and self.firmware >= self.fast_sync_read_firmware

    def register(self, name: str) -> Register:
        """The register called ``name``; KeyError naming the model if it has none."""
        try:
            return self.registers[name]
        except KeyError:
            raise KeyError(f"{self.name} has no register {name!r}") from None

    def has(self, name: str) -> bool:
        """Whether the model has a register called ``name``."""
        return name in self.registers

    @property
    def indirect(self) -> tuple[tuple[Register, Register], ...]:
        """(Indirect Address n, Indirect Data n) for n = 1, 2, …: reading or writing Indirect Data n acts on the
        byte whose address Indirect Address n holds (empty for a model without them)."""
        pairs = []
        n = 1
        while f"indirect_address_{n}" in self.registers:
            pairs.append((self.registers[f"indirect_address_{n}"], self.registers[f"indirect_data_{n}"]))
            n += 1
        return tuple(pairs)

    def error_names(self, bits: int) -> tuple[str, ...]:
        """Names of the set bits of a Hardware Error Status value (Protocol 1.0: of a status error byte)."""
        return tuple(name for bit, name in sorted(self.hardware_errors.items()) if bits & (1 << bit))


# -- register lists --------------------------------------------------------------------------------------

def _r(name: str, address: int, size: int, access: str, default: int | None, *, signed: bool = False,
       low: int | None = None, high: int | None = None, eeprom: bool = False) -> Register:
    return Register(name, address, size, writable=access == "RW", eeprom=eeprom, signed=signed,
                    default=default, low=low, high=high)


def _eeprom(*regs: Register) -> list[Register]:
    return [replace(r, eeprom=True) for r in regs]


IndirectLayout = tuple[tuple[int, int, int], ...]
"""Blocks of Indirect Addresses: (first Indirect Address's address, first Indirect Data's address, count)."""
X430_INDIRECT: IndirectLayout = ((168, 224, 28), (578, 634, 28))
"""X430/X540 and MX(2.0): Indirect Address 1–28 at 168–222 for Indirect Data 1–28 at 224–251, 29–56 at 578–632
for 634–661 (Protocol 2.0 only above 255)."""
X330_INDIRECT: IndirectLayout = ((168, 208, 20),)
"""X330: Indirect Address 1–20 at 168–206 for Indirect Data 1–20 at 208–227."""


def _indirect(layout: IndirectLayout) -> list[Register]:
    """The Indirect Address and Data items of ``layout``: each address item (2 bytes, written only while torque is
    off) starts at its own data item and may name any RAM address up to the last Indirect Data."""
    top = max(data + count - 1 for _, data, count in layout)
    regs, n = [], 1
    for address, data, count in layout:
        for k in range(count):
            regs.append(replace(_r(f"indirect_address_{n}", address + 2 * k, 2, "RW", data + k, low=64, high=top),
                                torque_off_only=True))
            regs.append(_r(f"indirect_data_{n}", data + k, 1, "RW", 0))
            n += 1
    return regs


def _table(regs: Iterable[Register]) -> Mapping[str, Register]:
    out = {r.name: r for r in regs}
    return MappingProxyType(dict(sorted(out.items(), key=lambda kv: kv[1].address)))


def _x_series(number: int, *, velocity_limit: int, p_gain: int, current_limit: int | None,
              current_register: bool, max_voltage: int, min_voltage: int, temperature_limit: int,
              acceleration_limit: bool, shutdown: int, i_gain: int = 0, d_gain: int = 0,
              velocity_i: int = 1920, velocity_p: int = 100, velocity_max: int = 1023,
              indirect: IndirectLayout = X430_INDIRECT, backup_ready: bool = True) -> Mapping[str, Register]:
    """The Protocol 2.0 X / MX(2.0) control table: items 0–146, Backup Ready (147, where the firmware has the
    Control Table Backup: X series from firmware 45, X330 from 46; it reads 0, no backup) and the Indirect
    Addresses and Data of ``indirect``."""
    eeprom = [
        _r("model_number", 0, 2, "R", number),
        _r("model_information", 2, 4, "R", 0),
        _r("firmware_version", 6, 1, "R", None),
        _r("id", 7, 1, "RW", 1, low=0, high=252),
        _r("baud_rate", 8, 1, "RW", 1, low=0, high=7),
        _r("return_delay_time", 9, 1, "RW", 250, low=0, high=254),
        _r("drive_mode", 10, 1, "RW", 0, low=0, high=13),
        _r("operating_mode", 11, 1, "RW", 3, low=0, high=16),
        _r("secondary_id", 12, 1, "RW", 255, low=0, high=255),
        _r("protocol_type", 13, 1, "RW", 2, low=1, high=2),
        _r("homing_offset", 20, 4, "RW", 0, signed=True, low=-1044479, high=1044479),
        _r("moving_threshold", 24, 4, "RW", 10, low=0, high=1023),
        _r("temperature_limit", 31, 1, "RW", temperature_limit, low=0, high=100),
        _r("max_voltage_limit", 32, 2, "RW", max_voltage),
        _r("min_voltage_limit", 34, 2, "RW", min_voltage),
        _r("pwm_limit", 36, 2, "RW", 885, low=0, high=885),
        _r("velocity_limit", 44, 4, "RW", velocity_limit, low=0, high=velocity_max),
        _r("max_position_limit", 48, 4, "RW", 4095, low=0, high=4095),
        _r("min_position_limit", 52, 4, "RW", 0, low=0, high=4095),
        _r("shutdown", 63, 1, "RW", shutdown),
    ]
    if current_limit is not None:
        eeprom.append(_r("current_limit", 38, 2, "RW", current_limit, low=0, high=current_limit))
    if acceleration_limit:
        eeprom.append(_r("acceleration_limit", 40, 4, "RW", 32767, low=0, high=32767))
    ram = [
        _r("torque_enable", 64, 1, "RW", 0, low=0, high=1),
        _r("led", 65, 1, "RW", 0, low=0, high=1),
        _r("status_return_level", 68, 1, "RW", 2, low=0, high=2),
        _r("registered_instruction", 69, 1, "R", 0),
        _r("hardware_error_status", 70, 1, "R", 0),
        _r("velocity_i_gain", 76, 2, "RW", velocity_i, low=0, high=16383),
        _r("velocity_p_gain", 78, 2, "RW", velocity_p, low=0, high=16383),
        _r("position_d_gain", 80, 2, "RW", d_gain, low=0, high=16383),
        _r("position_i_gain", 82, 2, "RW", i_gain, low=0, high=16383),
        _r("position_p_gain", 84, 2, "RW", p_gain, low=0, high=16383),
        _r("feedforward_2nd_gain", 88, 2, "RW", 0, low=0, high=16383),
        _r("feedforward_1st_gain", 90, 2, "RW", 0, low=0, high=16383),
        _r("bus_watchdog", 98, 1, "RW", 0, signed=True, low=0, high=127),
        _r("goal_pwm", 100, 2, "RW", 0, signed=True, low=-885, high=885),
        _r("goal_velocity", 104, 4, "RW", 0, signed=True, low=-velocity_max, high=velocity_max),
        _r("profile_acceleration", 108, 4, "RW", 0, low=0, high=32767),
        _r("profile_velocity", 112, 4, "RW", 0, low=0, high=32767),
        _r("goal_position", 116, 4, "RW", None, signed=True, low=-1048575, high=1048575),
        _r("realtime_tick", 120, 2, "R", 0),
        _r("moving", 122, 1, "R", 0),
        _r("moving_status", 123, 1, "R", 0),
        _r("present_pwm", 124, 2, "R", 0, signed=True),
        _r("present_velocity", 128, 4, "R", 0, signed=True),
        _r("present_position", 132, 4, "R", 0, signed=True),
        _r("velocity_trajectory", 136, 4, "R", 0, signed=True),
        _r("position_trajectory", 140, 4, "R", 0, signed=True),
        _r("present_input_voltage", 144, 2, "R", None),
        _r("present_temperature", 146, 1, "R", None),
        *_indirect(indirect),
    ]
    if backup_ready:
        ram.append(_r("backup_ready", 147, 1, "R", 0))
    if current_register:
        ram += [_r("goal_current", 102, 2, "RW", 0, signed=True, low=-(current_limit or 0), high=current_limit),
                _r("present_current", 126, 2, "R", 0, signed=True)]
    else:
        ram.append(_r("present_load", 126, 2, "R", 0, signed=True))
    return _table(_eeprom(*eeprom) + ram)


def _ax_series(number: int) -> Mapping[str, Register]:
    """The Protocol 1.0 AX control table."""
    eeprom = [
        _r("model_number", 0, 2, "R", number),
        _r("firmware_version", 2, 1, "R", None),
        _r("id", 3, 1, "RW", 1, low=0, high=253),
        _r("baud_rate", 4, 1, "RW", 1, low=0, high=254),
        _r("return_delay_time", 5, 1, "RW", 250, low=0, high=254),
        _r("cw_angle_limit", 6, 2, "RW", 0, low=0, high=1023),
        _r("ccw_angle_limit", 8, 2, "RW", 1023, low=0, high=1023),
        _r("temperature_limit", 11, 1, "RW", 70, low=0, high=150),
        _r("min_voltage_limit", 12, 1, "RW", 60, low=50, high=160),
        _r("max_voltage_limit", 13, 1, "RW", 140, low=50, high=160),
        _r("max_torque", 14, 2, "RW", 1023, low=0, high=1023),
        _r("status_return_level", 16, 1, "RW", 2, low=0, high=2),
        _r("alarm_led", 17, 1, "RW", 36, low=0, high=127),
        _r("shutdown", 18, 1, "RW", 36, low=0, high=127),
    ]
    ram = [
        _r("torque_enable", 24, 1, "RW", 0, low=0, high=1),
        _r("led", 25, 1, "RW", 0, low=0, high=1),
        _r("cw_compliance_margin", 26, 1, "RW", 1),
        _r("ccw_compliance_margin", 27, 1, "RW", 1),
        _r("cw_compliance_slope", 28, 1, "RW", 32),
        _r("ccw_compliance_slope", 29, 1, "RW", 32),
        _r("goal_position", 30, 2, "RW", None, low=0, high=1023),
        _r("moving_speed", 32, 2, "RW", 0, low=0, high=2047),
        _r("torque_limit", 34, 2, "RW", 1023, low=0, high=1023),
        _r("present_position", 36, 2, "R", 0),
        _r("present_speed", 38, 2, "R", 0),
        _r("present_load", 40, 2, "R", 0),
        _r("present_voltage", 42, 1, "R", None),
        _r("present_temperature", 43, 1, "R", None),
        _r("registered", 44, 1, "R", 0),
        _r("moving", 46, 1, "R", 0),
        _r("lock", 47, 1, "RW", 0, low=0, high=1),
        _r("punch", 48, 2, "RW", 32, low=0, high=1023),
    ]
    return _table(_eeprom(*eeprom) + ram)


# -- hardware error bits -----------------------------------------------------------------------------------

X_HARDWARE_ERRORS = MappingProxyType({0: "input_voltage", 2: "overheating", 3: "motor_encoder",
                                      4: "electrical_shock", 5: "overload"})
"""Hardware Error Status (70) bits of X430/X540/MX(2.0)."""
XL330_HARDWARE_ERRORS = MappingProxyType({0: "input_voltage", 2: "overheating", 4: "electrical_shock",
                                          5: "overload"})
"""Hardware Error Status (70) bits of the XL330 (no encoder bit)."""
AX_ERRORS = MappingProxyType({0: "input_voltage", 1: "angle_limit", 2: "overheating", 3: "range",
                              4: "checksum", 5: "overload", 6: "instruction"})
"""Protocol 1.0 status-packet error bits."""
OVERLOAD_BIT = 5
"""The overload bit, the same in both protocols."""
GAIN_ITEMS = ("position_p_gain", "position_i_gain", "position_d_gain")
"""The position controller's P, I and D Gain items (Protocol 2.0; Protocol 1.0 servos have compliance)."""

P2_ERRORS = MappingProxyType({1: "result_fail", 2: "instruction_error", 3: "crc_error", 4: "data_range_error",
                              5: "data_length_error", 6: "data_limit_error", 7: "access_error"})
"""Protocol 2.0 status-packet error numbers (the low 7 bits of ERR); bit 7 is the Alert flag."""
ALERT = 0x80
"""Protocol 2.0 status error bit: a Hardware Error Status bit is set."""

X_BAUD_RATES = MappingProxyType({0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
                                 6: 4_000_000, 7: 4_500_000})
"""Baud Rate (8) values of Protocol 2.0 X/MX(2.0)."""
AX_BAUD_RATES = MappingProxyType({1: 1_000_000, 3: 500_000, 4: 400_000, 7: 250_000, 9: 200_000, 16: 115200,
                                  34: 57600, 103: 19200, 207: 9600})
"""Baud Rate (4) values of the AX-12A (2 000 000 / (value + 1) bps)."""


# -- the models ------------------------------------------------------------------------------------------

def _x_model(name: str, number: int, regs: Mapping[str, Register], *, current_unit: float | None,
             load_unit: float | None, stall_torque: float, stall_current: float, voltage: float,
             fast_fw: int | None, errors: Mapping[int, str], firmware: int) -> ModelTable:
    return ModelTable(name=name, number=number, protocol=2, registers=regs,
                      span=2.0 * math.pi, centre=2048, min_tick=0, max_tick=4095, velocity_unit=0.229 * RPM,
                      current_unit=current_unit, load_unit=load_unit, stall_torque=stall_torque,
                      stall_current=stall_current, voltage=voltage, fast_sync_read_firmware=fast_fw,
                      bus_watchdog="bus_watchdog" in regs, hardware_errors=errors, firmware=firmware,
                      baud_rates=X_BAUD_RATES)


_MODELS = [
    _x_model("XL330-M288", 1200,
             _x_series(1200, velocity_limit=445, p_gain=400, current_limit=1750, current_register=True,
                       max_voltage=70, min_voltage=35, temperature_limit=70, acceleration_limit=False,
                       shutdown=53, velocity_i=1600, velocity_p=180, velocity_max=2047, indirect=X330_INDIRECT),
             current_unit=0.001, load_unit=None, stall_torque=0.52, stall_current=1.47, voltage=5.0,
             fast_fw=46, errors=XL330_HARDWARE_ERRORS, firmware=46),
    _x_model("XL330-M077", 1190,
             _x_series(1190, velocity_limit=1620, p_gain=400, i_gain=400, current_limit=1750,
                       current_register=True, max_voltage=70, min_voltage=35, temperature_limit=70,
                       acceleration_limit=False, shutdown=53, velocity_i=400, velocity_p=40, velocity_max=2047,
                       indirect=X330_INDIRECT),
             current_unit=0.001, load_unit=None, stall_torque=0.215, stall_current=1.47, voltage=5.0,
             fast_fw=46, errors=XL330_HARDWARE_ERRORS, firmware=46),
    _x_model("XL430-W250", 1060,
             _x_series(1060, velocity_limit=265, p_gain=640, d_gain=4000, current_limit=None,
                       current_register=False, max_voltage=140, min_voltage=60, temperature_limit=72,
                       acceleration_limit=False, shutdown=52, velocity_i=1000),
             current_unit=None, load_unit=0.001, stall_torque=1.5, stall_current=1.4, voltage=12.0,
             fast_fw=45, errors=X_HARDWARE_ERRORS, firmware=46),
    _x_model("XM430-W350", 1020,
             _x_series(1020, velocity_limit=350, p_gain=800, current_limit=1193, current_register=True,
                       max_voltage=160, min_voltage=95, temperature_limit=80, acceleration_limit=True,
                       shutdown=52),
             current_unit=0.00269, load_unit=None, stall_torque=4.1, stall_current=2.3, voltage=12.0,
             fast_fw=45, errors=X_HARDWARE_ERRORS, firmware=46),
    _x_model("XM540-W270", 1120,
             _x_series(1120, velocity_limit=128, p_gain=800, current_limit=2047, current_register=True,
                       max_voltage=160, min_voltage=95, temperature_limit=80, acceleration_limit=False,
                       shutdown=52),
             current_unit=0.00269, load_unit=None, stall_torque=10.6, stall_current=4.4, voltage=12.0,
             fast_fw=45, errors=X_HARDWARE_ERRORS, firmware=46),
    _x_model("XH430-W350", 1000,
             _x_series(1000, velocity_limit=130, p_gain=900, current_limit=648, current_register=True,
                       max_voltage=160, min_voltage=95, temperature_limit=80, acceleration_limit=False,
                       shutdown=52),
             current_unit=0.00269, load_unit=None, stall_torque=3.4, stall_current=1.3, voltage=12.0,
             fast_fw=45, errors=X_HARDWARE_ERRORS, firmware=46),
    _x_model("MX-28", 30,
             _x_series(30, velocity_limit=380, p_gain=850, current_limit=None, current_register=False,
                       max_voltage=160, min_voltage=95, temperature_limit=80, acceleration_limit=True,
                       shutdown=52, backup_ready=False),
             current_unit=None, load_unit=0.001, stall_torque=2.5, stall_current=1.4, voltage=12.0,
             fast_fw=None, errors=X_HARDWARE_ERRORS, firmware=43),
    _x_model("MX-64", 311,
             _x_series(311, velocity_limit=435, p_gain=850, current_limit=1941, current_register=True,
                       max_voltage=160, min_voltage=95, temperature_limit=80, acceleration_limit=True,
                       shutdown=52, backup_ready=False),
             current_unit=0.00336, load_unit=None, stall_torque=6.0, stall_current=4.1, voltage=12.0,
             fast_fw=None, errors=X_HARDWARE_ERRORS, firmware=43),
    ModelTable(name="AX-12A", number=12, protocol=1, registers=_ax_series(12),
               span=math.radians(300.0), centre=512, min_tick=0, max_tick=1023, velocity_unit=0.111 * RPM,
               current_unit=None, load_unit=0.001, stall_torque=1.5, stall_current=1.5, voltage=12.0,
               fast_sync_read_firmware=None, bus_watchdog=False, hardware_errors=AX_ERRORS, firmware=24,
               baud_rates=AX_BAUD_RATES, bulk_read=False),
]

MODELS: Mapping[str, ModelTable] = MappingProxyType({m.name: m for m in _MODELS})
"""Every supported model by name."""
_ALIASES = {"MX-28(2.0)": "MX-28", "MX-64(2.0)": "MX-64", "AX-12": "AX-12A", "AX-12+": "AX-12A"}
_BY_NUMBER = {(m.protocol, m.number): m for m in _MODELS}


def model(name: str) -> ModelTable:
    """The table of the model called ``name`` (case-insensitive; ``-T``/``-R`` suffixes and ``(2.0)`` accepted).

    Raises:
        KeyError: unknown model; the message lists the known ones.
    """
    key = name.strip().upper()
    key = _ALIASES.get(key, key)
    for suffix in ("-T", "-R"):
        if key.endswith(suffix) and key[: -len(suffix)] in MODELS:
            key = key[: -len(suffix)]
    if key not in MODELS:
        raise KeyError(f"unknown Dynamixel model {name!r}; known models: {', '.join(MODELS)}")
    return MODELS[key]


def model_by_number(number: int, protocol: int = 2) -> ModelTable | None:
    """The model whose Model Number is ``number`` on ``protocol``, or None."""
    return _BY_NUMBER.get((protocol, number))


# -- conversions -----------------------------------------------------------------------------------------

def decode_signed(value: int, size: int) -> int:
    """Two's complement of an unsigned ``size``-byte value (what the SDK returns for signed registers)."""
    bits = 8 * size
    value &= (1 << bits) - 1
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


def encode_signed(value: int, size: int) -> int:
    """A signed value as the unsigned ``size``-byte integer written on the wire."""
    return int(value) & ((1 << (8 * size)) - 1)


def ticks_from_angle(angle: float, table: ModelTable, offset: float = 0.0, direction: int = 1) -> int:
    """Goal ticks for a joint angle (rad): ``round(centre + direction * (angle + offset) / resolution)``."""
    return int(round(table.centre + direction * (angle + offset) / table.resolution))


def angle_from_ticks(ticks: int, table: ModelTable, offset: float = 0.0, direction: int = 1) -> float:
    """Joint angle (rad) of a Present/Goal Position value: ``direction * (ticks - centre) * resolution - offset``."""
    return direction * (ticks - table.centre) * table.resolution - offset


def velocity_from_units(value: int, table: ModelTable, direction: int = 1) -> float:
    """Joint velocity (rad/s) of a signed Present Velocity value (Protocol 1.0: the sign-magnitude speed)."""
    if table.protocol == 1:
        value = -(value & 0x3FF) if value & 0x400 else value & 0x3FF
    return direction * value * table.velocity_unit


def torque_from_load(value: int, table: ModelTable) -> float:
    """The torque (N·m, the servo's own sense: positive counter-clockwise) of an unsigned Present Load value:
    ``load × load_unit × stall_torque``. Protocol 2.0: signed, -1000..1000 in 0.1 %; Protocol 1.0: bit 10 the
    direction (set: clockwise), bits 0-9 the size. NaN for a model without Present Load."""
    if table.load_unit is None or not table.has("present_load"):
        return math.nan
    if table.protocol == 1:
        load = -(value & 0x3FF) if value & 0x400 else value & 0x3FF
    else:
        load = decode_signed(value, table.register("present_load").size)
    return load * table.load_unit * table.stall_torque


def units_from_velocity(velocity: float, table: ModelTable) -> int:
    """A velocity (rad/s, ≥ 0 for limits and profiles) in the model's velocity units, rounded."""
    return int(round(velocity / table.velocity_unit))
