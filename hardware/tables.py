"""Dynamixel control tables as the host needs them: each supported model's items (address, size, sign, initial
value), units, features and error bits.

Addresses, sizes and initial values are those of the ROBOTIS e-Manual's control tables (checked against the
addresses the dynamixel-sdk examples use). The emulator keeps its own copy, with what a servo's firmware adds
(access rules, ranges); ``tests/test_dxl_tables.py`` compares the two entry by entry. A model is a
:class:`ModelTable`; look one up by name with :func:`model` or by the number a PING returns with
:func:`model_by_number`.

Position conversion (SI): ``ticks = centre + direction * (angle + offset) / resolution`` with ``resolution``
in radians per tick (Protocol 2.0 X/MX: 2π/4096 around 2048; AX-12A: 300°/1024 around 512), and back with
:func:`angle_from_ticks`. Registers marked ``signed`` hold two's-complement values; the SDK hands them back
unsigned, :func:`decode_signed` restores the sign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Callable, Iterable, Iterator, Mapping

RPM = 2.0 * math.pi / 60.0
"""One revolution per minute in rad/s."""


@dataclass(frozen=True)
class Register:
    """One control-table item.

    Attributes:
        name: snake_case name (``goal_position``).
        address: first byte's address.
        size: 1, 2 or 4 bytes, little-endian.
        default: the initial value after power-on / factory reset, or None where the e-Manual gives none.
        signed: the value is two's complement.
    """

    name: str
    address: int
    size: int
    default: int | None = None
    signed: bool = False

    @property
    def end(self) -> int:
        """One past the last byte's address."""
        return self.address + self.size


@dataclass(frozen=True)
class ModelTable:
    """Everything the host knows about one Dynamixel model.

    Attributes:
        name: the model's name as robot configs write it (``XM430-W350``).
        number: the Model Number register's value (what PING returns).
        protocol: 1 or 2.
        registers: by name, in order of address.
        span: the angle the position range covers, rad (2π over 4096 ticks for X/MX, 300° over 1024 for AX).
        centre: the tick value of angle 0.
        min_tick, max_tick: the tick range of position mode.
        velocity_unit: rad/s per unit of Present/Goal Velocity (0.229 rpm on X/MX, 0.111 rpm on AX).
        current_unit: A per unit of Present Current, or None if the model reports Present Load instead.
        load_unit: fraction of the stall torque per unit of Present Load (0.001 = 0.1 %), or None.
        stall_torque: N·m at the nominal voltage (what a load of 100 % means), from the model's e-Manual
            specifications (XL430-W250 1.5 N·m at 12 V, 1.4 A; MX-28(2.0) 2.5 N·m at 12 V, 1.4 A; MX-64(2.0)
            6.0 N·m at 12 V, 4.1 A).
        fast_sync_read_firmware: lowest firmware version that has Fast Sync/Bulk Read, None if none has.
        hardware_errors: Hardware Error Status bit → name (Protocol 2.0), or status-packet error bit → name
            (Protocol 1.0, where the alarms are in every status packet).
        baud_rates: Baud Rate register value → bits per second.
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
    fast_sync_read_firmware: int | None
    hardware_errors: Mapping[int, str]
    baud_rates: Mapping[int, int] = field(default_factory=dict)

    @property
    def resolution(self) -> float:
        """Radians per tick."""
        return self.span / (self.max_tick - self.min_tick + 1)

    def register(self, name: str) -> Register:
        """The register called ``name``; KeyError naming the model if it has none."""
        try:
            return self.registers[name]
        except KeyError:
            raise KeyError(f"{self.name} has no register {name!r}") from None

    def has(self, name: str) -> bool:
        """Whether the model has a register called ``name``."""
        return name in self.registers

    def error_names(self, bits: int) -> tuple[str, ...]:
        """Names of the set bits of a Hardware Error Status value (Protocol 1.0: of a status error byte)."""
        return tuple(name for bit, name in sorted(self.hardware_errors.items()) if bits & (1 << bit))


# -- register lists --------------------------------------------------------------------------------------

IndirectLayout = tuple[tuple[int, int, int], ...]
"""Blocks of Indirect Addresses: (first Indirect Address's address, first Indirect Data's address, count)."""
X430_INDIRECT: IndirectLayout = ((168, 224, 28), (578, 634, 28))
"""X430/X540 and MX(2.0): Indirect Address 1–28 at 168–222 for Indirect Data 1–28 at 224–251, 29–56 at 578–632
for 634–661 (Protocol 2.0 only above 255)."""
X330_INDIRECT: IndirectLayout = ((168, 208, 20),)
"""X330: Indirect Address 1–20 at 168–206 for Indirect Data 1–20 at 208–227."""


def _indirect(layout: IndirectLayout) -> list[Register]:
    """The Indirect Address and Data items of ``layout`` (each address item starts at its own data item)."""
    regs, n = [], 1
    for address, data, count in layout:
        for k in range(count):
            regs.append(Register(f"indirect_address_{n}", address + 2 * k, 2, data + k))
            regs.append(Register(f"indirect_data_{n}", data + k, 1, 0))
            n += 1
    return regs


def _table(regs: Iterable[Register]) -> Mapping[str, Register]:
    out = {r.name: r for r in regs}
    return MappingProxyType(dict(sorted(out.items(), key=lambda kv: kv[1].address)))


@dataclass(frozen=True)
class XSeries:
    """How one Protocol 2.0 X / MX(2.0) model's control table differs from the series'.

    Attributes:
        number: the Model Number.
        velocity_limit, temperature_limit, max_voltage, min_voltage, shutdown: initial values of those items.
        current_limit: Current Limit's initial value; None for a model with Present Load instead of Present
            Current (and no Current Limit or Goal Current).
        p_gain, i_gain, d_gain: the Position P, I, D Gains' initial values.
        velocity_i, velocity_p: the Velocity I, P Gains' initial values.
        acceleration_limit: the model has Acceleration Limit (40).
        backup_ready: the model has Backup Ready (147: firmware with the Control Table Backup).
        indirect: its Indirect Address and Data blocks.
    """

    number: int
    velocity_limit: int
    p_gain: int
    current_limit: int | None
    temperature_limit: int = 80
    max_voltage: int = 160
    min_voltage: int = 95
    shutdown: int = 52
    i_gain: int = 0
    d_gain: int = 0
    velocity_i: int = 1920
    velocity_p: int = 100
    acceleration_limit: bool = False
    backup_ready: bool = True
    indirect: IndirectLayout = X430_INDIRECT


def _x_series(x: XSeries) -> Mapping[str, Register]:
    """The Protocol 2.0 X / MX(2.0) control table of model ``x``."""
    regs = [
        Register("model_number", 0, 2, x.number),
        Register("model_information", 2, 4, 0),
        Register("firmware_version", 6, 1, None),
        Register("id", 7, 1, 1),
        Register("baud_rate", 8, 1, 1),
        Register("return_delay_time", 9, 1, 250),
        Register("drive_mode", 10, 1, 0),
        Register("operating_mode", 11, 1, 3),
        Register("secondary_id", 12, 1, 255),
        Register("protocol_type", 13, 1, 2),
        Register("homing_offset", 20, 4, 0, signed=True),
        Register("moving_threshold", 24, 4, 10),
        Register("temperature_limit", 31, 1, x.temperature_limit),
        Register("max_voltage_limit", 32, 2, x.max_voltage),
        Register("min_voltage_limit", 34, 2, x.min_voltage),
        Register("pwm_limit", 36, 2, 885),
        Register("velocity_limit", 44, 4, x.velocity_limit),
        Register("max_position_limit", 48, 4, 4095),
        Register("min_position_limit", 52, 4, 0),
        Register("shutdown", 63, 1, x.shutdown),
        Register("torque_enable", 64, 1, 0),
        Register("led", 65, 1, 0),
        Register("status_return_level", 68, 1, 2),
        Register("registered_instruction", 69, 1, 0),
        Register("hardware_error_status", 70, 1, 0),
        Register("velocity_i_gain", 76, 2, x.velocity_i),
        Register("velocity_p_gain", 78, 2, x.velocity_p),
        Register("position_d_gain", 80, 2, x.d_gain),
        Register("position_i_gain", 82, 2, x.i_gain),
        Register("position_p_gain", 84, 2, x.p_gain),
        Register("feedforward_2nd_gain", 88, 2, 0),
        Register("feedforward_1st_gain", 90, 2, 0),
        Register("bus_watchdog", 98, 1, 0, signed=True),
        Register("goal_pwm", 100, 2, 0, signed=True),
        Register("goal_velocity", 104, 4, 0, signed=True),
        Register("profile_acceleration", 108, 4, 0),
        Register("profile_velocity", 112, 4, 0),
        Register("goal_position", 116, 4, None, signed=True),
        Register("realtime_tick", 120, 2, 0),
        Register("moving", 122, 1, 0),
        Register("moving_status", 123, 1, 0),
        Register("present_pwm", 124, 2, 0, signed=True),
        Register("present_velocity", 128, 4, 0, signed=True),
        Register("present_position", 132, 4, 0, signed=True),
        Register("velocity_trajectory", 136, 4, 0, signed=True),
        Register("position_trajectory", 140, 4, 0, signed=True),
        Register("present_input_voltage", 144, 2, None),
        Register("present_temperature", 146, 1, None),
        *_indirect(x.indirect),
    ]
    if x.current_limit is not None:
        regs += [Register("current_limit", 38, 2, x.current_limit), Register("goal_current", 102, 2, 0, signed=True),
                 Register("present_current", 126, 2, 0, signed=True)]
    else:
        regs.append(Register("present_load", 126, 2, 0, signed=True))
    if x.acceleration_limit:
        regs.append(Register("acceleration_limit", 40, 4, 32767))
    if x.backup_ready:
        regs.append(Register("backup_ready", 147, 1, 0))
    return _table(regs)


def _ax_series(number: int) -> Mapping[str, Register]:
    """The Protocol 1.0 AX control table."""
    return _table([
        Register("model_number", 0, 2, number),
        Register("firmware_version", 2, 1, None),
        Register("id", 3, 1, 1),
        Register("baud_rate", 4, 1, 1),
        Register("return_delay_time", 5, 1, 250),
        Register("cw_angle_limit", 6, 2, 0),
        Register("ccw_angle_limit", 8, 2, 1023),
        Register("temperature_limit", 11, 1, 70),
        Register("min_voltage_limit", 12, 1, 60),
        Register("max_voltage_limit", 13, 1, 140),
        Register("max_torque", 14, 2, 1023),
        Register("status_return_level", 16, 1, 2),
        Register("alarm_led", 17, 1, 36),
        Register("shutdown", 18, 1, 36),
        Register("torque_enable", 24, 1, 0),
        Register("led", 25, 1, 0),
        Register("cw_compliance_margin", 26, 1, 1),
        Register("ccw_compliance_margin", 27, 1, 1),
        Register("cw_compliance_slope", 28, 1, 32),
        Register("ccw_compliance_slope", 29, 1, 32),
        Register("goal_position", 30, 2, None),
        Register("moving_speed", 32, 2, 0),
        Register("torque_limit", 34, 2, 1023),
        Register("present_position", 36, 2, 0),
        Register("present_speed", 38, 2, 0),
        Register("present_load", 40, 2, 0),
        Register("present_voltage", 42, 1, None),
        Register("present_temperature", 43, 1, None),
        Register("registered", 44, 1, 0),
        Register("moving", 46, 1, 0),
        Register("lock", 47, 1, 0),
        Register("punch", 48, 2, 32),
    ])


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
GAIN_ITEMS = ("position_p_gain", "position_i_gain", "position_d_gain")
"""The position controller's P, I and D Gain items (Protocol 2.0; Protocol 1.0 servos have compliance)."""

X_BAUD_RATES = MappingProxyType({0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
                                 6: 4_000_000, 7: 4_500_000})
"""Baud Rate (8) values of Protocol 2.0 X/MX(2.0)."""
AX_BAUD_RATES = MappingProxyType({1: 1_000_000, 3: 500_000, 4: 400_000, 7: 250_000, 9: 200_000, 16: 115200,
                                  34: 57600, 103: 19200, 207: 9600})
"""Baud Rate (4) values of the AX-12A (2 000 000 / (value + 1) bps)."""


# -- the models ------------------------------------------------------------------------------------------

_X = ModelTable(name="", number=0, protocol=2, registers=MappingProxyType({}), span=2.0 * math.pi, centre=2048,
                min_tick=0, max_tick=4095, velocity_unit=0.229 * RPM, current_unit=0.00269, load_unit=None,
                stall_torque=0.0, fast_sync_read_firmware=45, hardware_errors=X_HARDWARE_ERRORS,
                baud_rates=X_BAUD_RATES)
"""What the X series and MX(2.0) share; each model replaces the rest."""
_XL330 = XSeries(0, velocity_limit=0, p_gain=400, current_limit=1750, temperature_limit=70, max_voltage=70,
                 min_voltage=35, shutdown=53, indirect=X330_INDIRECT)
"""What the XL330s' tables share."""

_BUILD: dict[str, Callable[[], ModelTable]] = {
    "XL330-M288": lambda: replace(_X, name="XL330-M288", number=1200,
        registers=_x_series(replace(_XL330, number=1200, velocity_limit=445, velocity_i=1600, velocity_p=180)),
        current_unit=0.001, stall_torque=0.52, fast_sync_read_firmware=46, hardware_errors=XL330_HARDWARE_ERRORS),
    "XL330-M077": lambda: replace(_X, name="XL330-M077", number=1190,
        registers=_x_series(replace(_XL330, number=1190, velocity_limit=1620, i_gain=400, velocity_i=400,
                                    velocity_p=40)),
        current_unit=0.001, stall_torque=0.215, fast_sync_read_firmware=46, hardware_errors=XL330_HARDWARE_ERRORS),
    "XL430-W250": lambda: replace(_X, name="XL430-W250", number=1060,
        registers=_x_series(XSeries(1060, velocity_limit=265, p_gain=640, d_gain=4000, current_limit=None,
                                    temperature_limit=72, max_voltage=140, min_voltage=60, velocity_i=1000)),
        current_unit=None, load_unit=0.001, stall_torque=1.5),
    "XM430-W350": lambda: replace(_X, name="XM430-W350", number=1020,
        registers=_x_series(XSeries(1020, velocity_limit=350, p_gain=800, current_limit=1193,
                                    acceleration_limit=True)),
        stall_torque=4.1),
    "XM540-W270": lambda: replace(_X, name="XM540-W270", number=1120,
        registers=_x_series(XSeries(1120, velocity_limit=128, p_gain=800, current_limit=2047)),
        stall_torque=10.6),
    "XH430-W350": lambda: replace(_X, name="XH430-W350", number=1000,
        registers=_x_series(XSeries(1000, velocity_limit=130, p_gain=900, current_limit=648)),
        stall_torque=3.4),
    "MX-28": lambda: replace(_X, name="MX-28", number=30,
        registers=_x_series(XSeries(30, velocity_limit=380, p_gain=850, current_limit=None,
                                    acceleration_limit=True, backup_ready=False)),
        current_unit=None, load_unit=0.001, stall_torque=2.5, fast_sync_read_firmware=None),
    "MX-64": lambda: replace(_X, name="MX-64", number=311,
        registers=_x_series(XSeries(311, velocity_limit=435, p_gain=850, current_limit=1941,
                                    acceleration_limit=True, backup_ready=False)),
        current_unit=0.00336, stall_torque=6.0, fast_sync_read_firmware=None),
    "AX-12A": lambda: ModelTable(name="AX-12A", number=12, protocol=1, registers=_ax_series(12),
        span=math.radians(300.0), centre=512, min_tick=0, max_tick=1023, velocity_unit=0.111 * RPM,
        current_unit=None, load_unit=0.001, stall_torque=1.5, fast_sync_read_firmware=None,
        hardware_errors=AX_ERRORS, baud_rates=AX_BAUD_RATES),
}
"""Every supported model's table, by name, as a function that builds it."""


class _Models(Mapping[str, ModelTable]):
    """The supported models by name, each model's table built when it is first asked for: building all of them,
    some two thousand registers, is a hundredth of a second of every command's start (a simulated robot needs
    one model's factory gains)."""

    def __init__(self, build: Mapping[str, Callable[[], ModelTable]]):
        self._build = build
        self._built: dict[str, ModelTable] = {}

    def __getitem__(self, name: str) -> ModelTable:
        table = self._built.get(name)
        if table is None:
            table = self._built[name] = self._build[name]()
        return table

    def __contains__(self, name: object) -> bool:
        return name in self._build

    def __iter__(self) -> Iterator[str]:
        return iter(self._build)

    def __len__(self) -> int:
        return len(self._build)


MODELS: Mapping[str, ModelTable] = _Models(_BUILD)
"""Every supported model by name."""
_ALIASES = {"MX-28(2.0)": "MX-28", "MX-64(2.0)": "MX-64", "AX-12": "AX-12A", "AX-12+": "AX-12A"}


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
    return next((m for m in MODELS.values() if (m.protocol, m.number) == (protocol, number)), None)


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

