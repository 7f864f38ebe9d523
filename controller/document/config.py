"""The robot config (docs/robot-config.md): parsed and validated into frozen dataclasses.

Every angle, velocity and acceleration is in the config's ``units`` (``deg`` or ``rad``; slide joints in
metres), per second and per second². Paths inside the config (``sim.model``) are relative to the config
file's directory and are returned resolved. Choices (docs/robot-config.md):

- ``name`` defaults to the file's stem, ``backend`` to ``sim``, ``rate_hz`` to 100, ``units`` to ``deg``;
- ``sim`` and ``dynamixel`` sections are optional and always present in the result with their defaults
  (``model: builtin``; baudrate 1000000, protocol 2, no port — the command line's ``--port`` supplies it);
- a joint's ``id`` is required only when ``backend: dynamixel``; ids are unique when given;
- any of ``limits``' four values may be left out (None): the backend or the MJCF supplies it;
- ``playback`` is the live-tunable part: :func:`reload_playback` re-reads only that section and never
  loses the values in use (see there); its ``lead`` is read when playing starts;
- lag compensation: ``playback.lead`` is ``auto`` (default), ``off`` (YAML's ``false`` too), a lead time in
  seconds, or a response mapping ``{time, acceleration, compliance}`` for every joint; a joint's own ``lead``
  (``off``, a time or a mapping) overrides it; ``compliance`` needs ``sim.model`` (gravity comes from it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Mapping, TypeAlias, Union, cast

from servotween.controller.errors import UserError
from servotween.controller.terms import (DEFAULT_FAULT_POLICY, FAULT_POLICIES, FAULTS, LEAD_MODES,
                                         MAX_LEAD_ACCELERATION, MAX_LEAD_TIME, TORQUE_POLICIES, UNITS, FaultPolicy,
                                         LeadMode, TorquePolicy, Units)

from .bundled import DEFAULT_ROBOT, bundled_path, bundled_robot_name, bundled_robots, find_robot, shown
from .source import Field, load_document, suggest

if TYPE_CHECKING:
    from .animation import Animation

BackendName = Literal["sim", "dynamixel"]
BACKENDS: tuple[BackendName, ...] = ("sim", "dynamixel")
BAUDRATES = (9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000)
PROTOCOLS = (1, 2)
MAX_ID = 252
"""Largest Dynamixel ID a joint may use (253 is reserved, 254 is the broadcast ID)."""

BUILTIN_MODELS = ("arm", "head")
"""Names of the bundled MJCF models: ``model: builtin`` is ``builtin:arm``."""

DEFAULT_RATE_HZ = 100.0
DEFAULT_BAUDRATE = 1000000
DEFAULT_PROTOCOL: Literal[1, 2] = 2
MAX_RETURN_DELAY_US = 508
"""Largest Return Delay Time (µs): the register holds 0..254 in 2 µs units."""
MAX_LATENCY_MS = 1000.0
DEFAULT_NO_REPLY_MS = 100.0
MAX_NO_REPLY_MS = 60_000.0


@dataclass(frozen=True)
class Limits:
    """Joint limits in config units; None where the config leaves one out.

    Attributes:
        min, max: position range (min < max when both are given).
        velocity: maximum speed, > 0 (units/s).
        acceleration: maximum acceleration, > 0 (units/s²).
    """

    min: float | None = None
    max: float | None = None
    velocity: float | None = None
    acceleration: float | None = None
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


MAX_GAIN = 16383
"""Largest Position P/I/D Gain value of the X-series control table."""


@dataclass(frozen=True)
class Gains:
    """A joint's ``gains:``: Dynamixel Position P, I and D Gain as the control table holds them (integers in
    0..:data:`MAX_GAIN`, as Dynamixel Wizard shows them; K_P = P/128, K_I = I/65536, K_D = D/16). A gain left
    out is the servo model's factory value.
    """

    p: int | None = None
    i: int | None = None
    d: int | None = None
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class LeadSettings:
    """A joint's response to its goal, for lag compensation: the goal that makes it be at ``q`` is about
    ``q + time·q̇ + acceleration·q̈ + compliance·(torque holding the pose against gravity)``.

    Attributes:
        time: seconds, in [0, MAX_LEAD_TIME] (damping over stiffness: the lag of a first-order servo).
        acceleration: s², in [0, MAX_LEAD_ACCELERATION] (inertia over stiffness).
        compliance: config units per N·m (metres per N for a slide joint), >= 0: 1 / stiffness.
    """

    time: float = 0.0
    acceleration: float = 0.0
    compliance: float = 0.0
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


LeadValue: TypeAlias = Union[LeadSettings, LeadMode]
"""A ``lead`` value: a response, or ``auto`` / ``off``."""


@dataclass(frozen=True)
class JointConfig:
    """One driven joint.

    Attributes:
        name: servotween's name for it (the key under ``joints``; animations key this name).
        id: Dynamixel ID in 0..252, unique; None on a sim config that gives none.
        model: Dynamixel model name such as ``XM430-W350``, or None (detected by ping).
        mujoco: the joint's name in the MJCF (default: ``name``).
        offset: config units, added to the angle before conversion to ticks.
        direction: 1 or -1.
        limits: see :class:`Limits`.
        lead: its own response for lag compensation, ``off``, or None (``playback.lead`` decides).
        gains: see :class:`Gains`; None when the config sets none (the servos keep theirs).
        offset_line, offset_column: where ``offset`` is written (None when it is not).
    """

    name: str
    id: int | None
    model: str | None
    mujoco: str
    offset: float
    direction: Literal[1, -1]
    limits: Limits
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)
    lead: LeadSettings | Literal["off"] | None = None
    gains: Gains | None = None
    offset_line: int | None = field(default=None, compare=False)
    offset_column: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class SimSettings:
    """``sim:`` section.

    Attributes:
        model: ``builtin:arm`` / ``builtin:head`` (``builtin`` is ``builtin:arm``), or an absolute path to an
            MJCF file (the config's relative path resolved against its directory; the file exists). On a
            ``backend: sim`` config it defaults to ``builtin:arm``; on a hardware config it is the robot's
            dynamics twin (for ``check``) and None when the config names none.
        initial: joint -> start position (config units); empty: the MJCF's ``home`` keyframe, else its
            reference pose. Names are not checked against the model here.
    """

    model: str | None = "builtin:arm"
    initial: Mapping[str, float] = field(default_factory=dict)
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class DynamixelSettings:
    """``dynamixel:`` section.

    Attributes:
        port: device path or pyserial URL, or None (then the command line must give ``--port``).
        baudrate: one of :data:`BAUDRATES` (bit/s).
        protocol: 1 or 2.
        return_delay_us: Return Delay Time written to every servo at start-up (µs, even, 0..508).
        latency_ms: the serial adapter's latency (ms) when servotween cannot read it; None: read the USB
            adapter's latency timer (Linux), 0 for a pseudo-terminal or a network URL.
        reboot_on_error: reboot a servo that latches a hardware error and restore its settings (it then holds
            where it is for the rest of the run).
        no_reply_ms: a servo silent this long (ms, and at least three ticks in a row) is a ``no_reply`` fault.
    """

    port: str | None = None
    baudrate: int = DEFAULT_BAUDRATE
    protocol: Literal[1, 2] = DEFAULT_PROTOCOL
    return_delay_us: int = 0
    latency_ms: float | None = None
    reboot_on_error: bool = False
    no_reply_ms: float = DEFAULT_NO_REPLY_MS
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class PlaybackSettings:
    """``playback:`` section, the values that may be changed while playing.

    Attributes:
        speed: playback speed factor, > 0 (1 = as authored).
        torque: after playing, ``hold`` the last pose (default) or ``relax`` the joints (read at start).
        faults: fault name -> what the control loop does about it (every name of
            :data:`~servotween.controller.terms.FAULTS`; the defaults where the config says nothing).
        lead: lag compensation for joints without a ``lead`` of their own (read at start): ``auto``, ``off``
            or one response for all.
    """

    speed: float = 1.0
    torque: TorquePolicy = "hold"
    faults: Mapping[str, FaultPolicy] = field(default_factory=lambda: dict(DEFAULT_FAULT_POLICY))
    line: int | None = field(default=None, compare=False)
    column: int | None = field(default=None, compare=False)
    lead: LeadValue = "auto"


@dataclass(frozen=True)
class RobotConfig:
    """A validated robot config.

    Attributes:
        name: ``name:``, else the file's stem.
        backend: ``sim`` or ``dynamixel``.
        rate_hz: control rate (Hz), in (0, :data:`MAX_RATE_HZ`].
        units: ``deg`` or ``rad``: the unit of limits, offsets, initial pose, telemetry and live-tuned values.
        sim, dynamixel: their sections (defaults when absent).
        joints: the driven joints, in file order (= command order), at least one.
        playback: live-tunable values as the file says at load time.
        source: the file it was read from.
        lines: field -> the line it is written on, top-level (``"backend"``) and one level down
            (``"sim.initial"``), for errors found after loading.
    """

    name: str
    backend: BackendName
    rate_hz: float
    units: Units
    sim: SimSettings
    dynamixel: DynamixelSettings
    joints: tuple[JointConfig, ...]
    playback: PlaybackSettings
    source: Path
    lines: Mapping[str, int] = field(default_factory=dict, compare=False)

    @property
    def file(self) -> str:
        """The file as messages name it: the path as given, or ``arm.yaml (bundled)`` for a bundled config."""
        return shown(self.source)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def joint(self, name: str) -> JointConfig:
        """The joint called ``name`` (KeyError if the config has none)."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    def line_of(self, joint: str | None = None, section: str | None = None) -> int | None:
        """The line a joint (by name) or a field (``"sim.initial"``, ``"backend"``) is written on, else the
        line of the field's section, else None."""
        if joint is not None and joint in self.joint_names:
            return self.joint(joint).line
        if section is None:
            return None
        return self.lines.get(section, self.lines.get(section.partition(".")[0]))


MAX_RATE_HZ = 10_000.0
"""Highest control rate: far above what a serial bus or a Python loop sustains."""
MAX_SPEED = 100.0
"""Highest playback speed factor."""

_TOP = ("name", "backend", "rate_hz", "units", "sim", "dynamixel", "joints", "playback")
_JOINT = ("id", "model", "mujoco", "offset", "direction", "limits", "lead", "gains")
_LIMITS = ("min", "max", "velocity", "acceleration")


def load_robot_config(path: str | Path) -> RobotConfig:
    """Read and validate a robot config file (YAML, or JSON by the .json extension).

    Raises:
        UserError: at the first problem, with file, line, column, the field's path and what was expected.
    """
    return parse_robot_config(load_document(path), Path(path))


def parse_robot_config(root: Field, source: Path) -> RobotConfig:
    """Validate a loaded document (see :func:`controller.source.load_document`) as a robot config."""
    top = root.mapping(_TOP, required=("joints",))
    name = top["name"].string() if "name" in top else source.stem
    backend = top["backend"].choice(BACKENDS, "backend") if "backend" in top else "sim"
    rate_hz = (top["rate_hz"].number(0, MAX_RATE_HZ, exclusive_minimum=True) if "rate_hz" in top
               else DEFAULT_RATE_HZ)
    units = top["units"].choice(UNITS, "units") if "units" in top else "deg"
    sim = (_parse_sim(top["sim"], source, backend) if "sim" in top
           else SimSettings(model="builtin:arm" if backend == "sim" else None))
    dynamixel = _parse_dynamixel(top["dynamixel"]) if "dynamixel" in top else DynamixelSettings()
    has_model = sim.model is not None
    joints = _parse_joints(top["joints"], id_required=backend == "dynamixel", has_model=has_model)
    if backend == "dynamixel" and dynamixel.protocol == 1:
        for jf in top["joints"].mapping().values():
            if isinstance(jf.value, dict) and "gains" in jf.value:
                raise jf.mapping()["gains"].error("Protocol 1.0 servos (AX-12A) have compliance margins and "
                                                  "slopes, not Position P/I/D gains", at_key=True)
    playback = parse_playback(top["playback"], has_model) if "playback" in top else PlaybackSettings()
    lines = {key: f.line for key, f in top.items() if f.line is not None}
    for key in ("sim", "dynamixel", "playback"):
        if key in top and isinstance(top[key].value, dict):
            lines.update({f"{key}.{sub}": f.key_mark.line for sub, f in top[key].mapping().items()
                          if f.key_mark is not None and f.key_mark.line is not None})
    return RobotConfig(name, cast(BackendName, backend), rate_hz, cast(Units, units), sim, dynamixel, joints,
                       playback, source, lines)


def _parse_sim(f: Field, source: Path, backend: str) -> SimSettings:
    entries = f.mapping(("model", "initial"))
    model: str | None = "builtin:arm" if backend == "sim" else None
    if "model" in entries:
        mf = entries["model"]
        text = mf.string()
        if text == "builtin" or text.startswith("builtin:"):
            which = text.partition(":")[2] or "arm"
            if which not in BUILTIN_MODELS:
                raise mf.error(f"unknown builtin model {which!r}; expected builtin, "
                               + ", ".join(f"builtin:{m}" for m in BUILTIN_MODELS) + " or a path to an MJCF file")
            model = f"builtin:{which}"
        else:
            resolved = (source.parent / Path(text).expanduser()).resolve()
            if not resolved.is_file():
                raise mf.error(f"no MJCF file at {str(resolved)!r} (paths are relative to the config file)")
            model = str(resolved)
    initial = {j: v.number() for j, v in entries["initial"].mapping().items()} if "initial" in entries else {}
    return SimSettings(model, initial, f.line, f.column)


def _parse_dynamixel(f: Field) -> DynamixelSettings:
    entries = f.mapping(("port", "baudrate", "protocol", "return_delay_us", "latency_ms", "reboot_on_error",
                                "no_reply_ms"))
    port = entries["port"].string() if "port" in entries else None
    baudrate = DEFAULT_BAUDRATE
    if "baudrate" in entries:
        bf = entries["baudrate"]
        baudrate = bf.integer()
        if baudrate not in BAUDRATES:
            raise bf.expected(f"a Dynamixel baud rate, one of {', '.join(map(str, BAUDRATES))}")
    protocol: int = DEFAULT_PROTOCOL
    if "protocol" in entries:
        pf = entries["protocol"]
        protocol = pf.integer()
        if protocol not in PROTOCOLS:
            raise pf.expected("protocol 1 (AX, MX 1.0) or 2 (X-series, MX 2.0)")
    return_delay = 0
    if "return_delay_us" in entries:
        rf = entries["return_delay_us"]
        return_delay = rf.integer(0, MAX_RETURN_DELAY_US)
        if return_delay % 2:
            raise rf.expected(f"an even number of microseconds in 0..{MAX_RETURN_DELAY_US} (the servos count "
                              "2 µs)")
    latency = entries["latency_ms"].number(0, MAX_LATENCY_MS) if "latency_ms" in entries else None
    reboot = False
    if "reboot_on_error" in entries:
        bf = entries["reboot_on_error"]
        if not isinstance(bf.value, bool):
            raise bf.expected("true or false")
        reboot = bf.value
    no_reply = DEFAULT_NO_REPLY_MS
    if "no_reply_ms" in entries:
        no_reply = entries["no_reply_ms"].number(0, MAX_NO_REPLY_MS, exclusive_minimum=True)
    return DynamixelSettings(port, baudrate, cast(Literal[1, 2], protocol), return_delay, latency, reboot, no_reply,
                             f.line, f.column)


def _parse_joints(f: Field, id_required: bool, has_model: bool = True) -> tuple[JointConfig, ...]:
    entries = f.mapping()
    if not entries:
        raise f.expected("a mapping joint -> settings with at least one joint")
    joints: list[JointConfig] = []
    owner_of_id: dict[int, JointConfig] = {}
    for name, jf in entries.items():
        settings = jf.mapping(_JOINT) if jf.value is not None else {}
        if "id" in settings:
            joint_id = settings["id"].integer(0, MAX_ID)
            if joint_id in owner_of_id:
                other = owner_of_id[joint_id]
                raise settings["id"].error(f"id {joint_id} is already used by joint {other.name!r} "
                                           f"(line {other.line}); Dynamixel IDs must be unique")
        elif id_required:
            raise jf.error("missing required field 'id' (the Dynamixel ID, 0..252) for backend dynamixel",
                           at_key=True)
        else:
            joint_id = None
        model = settings["model"].string() if "model" in settings else None
        mujoco = settings["mujoco"].name() if "mujoco" in settings else name
        offset = settings["offset"].number() if "offset" in settings else 0.0
        direction = 1
        if "direction" in settings:
            df = settings["direction"]
            direction = df.integer()
            if direction not in (1, -1):
                raise df.expected("1 or -1")
        limits = _parse_limits(settings["limits"]) if "limits" in settings else Limits()
        lead = _parse_lead(settings["lead"], has_model) if "lead" in settings else "auto"
        own = None if lead == "auto" else cast("LeadSettings | Literal['off']", lead)
        gains = _parse_gains(settings["gains"]) if "gains" in settings else None
        at = settings["offset"].mark if "offset" in settings else None
        joint = JointConfig(name, joint_id, model, mujoco, offset, cast(Literal[1, -1], direction), limits,
                            jf.key_mark.line, jf.key_mark.column, own, gains,
                            at.line if at is not None else None, at.column if at is not None else None)
        if joint_id is not None:
            owner_of_id[joint_id] = joint
        joints.append(joint)
    mujoco_names: dict[str, JointConfig] = {}
    for joint, jf in zip(joints, entries.values()):
        if joint.mujoco in mujoco_names:
            other = mujoco_names[joint.mujoco]
            raise jf.error(f"joint {joint.name!r} maps to MJCF joint {joint.mujoco!r}, as does "
                           f"{other.name!r} (line {other.line}); each MJCF joint is driven once", at_key=True)
        mujoco_names[joint.mujoco] = joint
    return tuple(joints)


def _parse_limits(f: Field) -> Limits:
    entries = f.mapping(_LIMITS)
    lo = entries["min"].number() if "min" in entries else None
    hi = entries["max"].number() if "max" in entries else None
    if lo is not None and hi is not None and not lo < hi:
        raise entries["max"].expected(f"a number > min ({lo:g})")
    velocity = entries["velocity"].number(0, exclusive_minimum=True) if "velocity" in entries else None
    acceleration = (entries["acceleration"].number(0, exclusive_minimum=True)
                    if "acceleration" in entries else None)
    return Limits(lo, hi, velocity, acceleration, f.line, f.column)


def _parse_gains(f: Field) -> Gains:
    entries = f.mapping(("p", "i", "d"))
    if not entries:
        raise f.expected("a mapping with p, i and/or d (Dynamixel Position P/I/D Gain, 0.."
                         f"{MAX_GAIN})")
    values = {k: entries[k].integer(0, MAX_GAIN) if k in entries else None for k in ("p", "i", "d")}
    return Gains(values["p"], values["i"], values["d"], f.line, f.column)


def parse_playback(f: Field, has_model: bool = True) -> PlaybackSettings:
    """Validate a ``playback:`` section (``has_model``: the config names ``sim.model``, see :func:`_parse_lead`)."""
    if f.value is None:
        return PlaybackSettings(line=f.line, column=f.column)
    entries = f.mapping(("speed", "torque", "faults", "lead"))
    speed = entries["speed"].number(0, MAX_SPEED, exclusive_minimum=True) if "speed" in entries else 1.0
    torque = entries["torque"].choice(TORQUE_POLICIES, "torque policy") if "torque" in entries else "hold"
    faults = dict(DEFAULT_FAULT_POLICY)
    if "faults" in entries:
        for name, pf in entries["faults"].mapping(FAULTS).items():
            faults[name] = cast(FaultPolicy, pf.choice(FAULT_POLICIES, "fault policy"))
    lead = _parse_lead(entries["lead"], has_model) if "lead" in entries else "auto"
    return PlaybackSettings(speed, cast(TorquePolicy, torque), faults, f.line, f.column, lead)


_LEAD = ("time", "acceleration", "compliance")


def _parse_lead(f: Field, has_model: bool = True) -> LeadValue:
    """A ``lead`` value: ``auto`` or ``off`` (YAML's true/false too), a lead time (s), or a response mapping.

    A compliance needs the robot's model (``has_model``: the config names ``sim.model``) for the gravity torque
    it multiplies.
    """
    v = f.value
    if isinstance(v, bool):
        return "auto" if v else "off"
    if isinstance(v, str):
        return cast(LeadMode, f.choice(LEAD_MODES, "lead"))
    if isinstance(v, (int, float)):
        return LeadSettings(time=f.number(0, MAX_LEAD_TIME), line=f.line, column=f.column)
    if isinstance(v, dict):
        entries = f.mapping(_LEAD)
        time = entries["time"].number(0, MAX_LEAD_TIME) if "time" in entries else 0.0
        acceleration = (entries["acceleration"].number(0, MAX_LEAD_ACCELERATION) if "acceleration" in entries
                        else 0.0)
        compliance = 0.0
        if "compliance" in entries:
            cf = entries["compliance"]
            compliance = cf.number(0)
            if compliance > 0 and not has_model:
                raise cf.error("a compliance needs sim.model (the robot's MJCF model gives the torque gravity puts "
                               "on each joint); add sim.model or leave compliance out")
        return LeadSettings(time, acceleration, compliance, f.line, f.column)
    raise f.expected("auto, off, a lead time in seconds, or a mapping {time: s, acceleration: s², "
                     "compliance: units per N·m}")



def reload_playback(path: str | Path, previous: PlaybackSettings
                    ) -> tuple[PlaybackSettings, UserError | None]:
    """Re-read only the ``playback:`` section of a config file, for live tuning while playing.

    The whole file must still parse as YAML, but only ``playback`` is validated (the rest cannot change
    while playing). A file without a ``playback`` section gives the defaults.

    Returns:
        ``(new, None)`` when the section is valid, else ``(previous, error)``: never raises a UserError,
        so the caller keeps playing with the old values and reports ``error`` (one line) as it likes.
    """
    try:
        root = load_document(path)
        if isinstance(root.value, dict):
            top = root.mapping()
            return (parse_playback(top["playback"]) if "playback" in top else PlaybackSettings()), None
        raise root.expected("a mapping")
    except UserError as e:
        return previous, e


# ------------------------------------------------------------------ which robot, and how messages name it
NO_ROBOT = "none"
"""``--robot none`` (check, preview): the animation file alone, no robot."""


def robot_config_path(value: str) -> str:
    """What ``--robot VALUE`` names: a file as given, else the bundled config of that short name.

    A file wins over a bundled name (``--robot arm`` reads ``./arm`` when there is such a file).

    Raises:
        UserError: neither a file nor a bundled robot (one line listing the bundled names).
    """
    found = find_robot(value)
    if found is not None:
        return value if Path(value).is_file() else str(found)
    names = bundled_robots()
    raise UserError(f"--robot {value!r}: no such file, and not a bundled robot{suggest(value, names)}; "
                    f"bundled robots: {', '.join(names)}")


def describe_robot(name: str, path: str | Path) -> str:
    """How messages name a robot: ``robot 'arm' (bundled)``, or ``robot 'myarm' (robots/myarm.yaml)`` with the
    config's path as the user gave it."""
    return f"robot {name!r} ({'bundled' if bundled_robot_name(path) is not None else path})"


def copy_hint(path: str | Path) -> str:
    """For a bundled robot config: the command that writes an editable copy of it and how to use the copy,
    ``servotween config arm -o my_arm.yaml, then --robot my_arm.yaml``."""
    name = bundled_robot_name(path) or "arm"
    return f"`servotween config {name} -o my_{name}.yaml`, then --robot my_{name}.yaml"


def robot_of(flag: str | None, anim: Animation | None = None) -> str:
    """The robot config a command uses: ``--robot`` (``flag``, as :func:`robot_config_path` resolved it), else
    the one the animation names (``robot:``), else the bundled arm."""
    if flag:
        return flag
    if anim is not None and anim.robot is not None:
        return str(anim.robot.path)
    return str(bundled_path(DEFAULT_ROBOT))


def robot_arg(path: str | Path) -> str:
    """``--robot`` as a command to run would name the robot config at ``path``: a bundled robot's short name,
    else the path."""
    return bundled_robot_name(path) or str(path)
