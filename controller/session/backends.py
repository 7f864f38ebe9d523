"""The backend registry: from a robot config's ``backend`` to a robot, and from its ``sim.model`` to a twin.

The only module that knows every backend. Adding one is a module implementing
:class:`~servotween.controller.engine.backend.Backend` and one entry in :data:`BACKENDS`. Backends name the
joint a problem is about (:class:`~servotween.controller.errors.SetupError`); :func:`config_errors` turns that
into the config file's line.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterator, Protocol, Sequence

import numpy as np

from servotween.controller.document.config import RobotConfig
from servotween.controller.engine.backend import Backend, GainControl, JointSpec
from servotween.controller.errors import SetupError, UserError
from servotween.controller.terms import DEG

if TYPE_CHECKING:
    from servotween.hardware.scan import FoundServo
    from servotween.sim.twin import Twin


@dataclass(frozen=True)
class Video:
    """A video of a simulated robot to record.

    Attributes:
        path: the ``.gif`` or ``.mp4`` file (the caller has made sure it may be written).
        size: (width, height) in pixels (None: per format).
        camera: the camera it shows: one of the MJCF's, or ``free`` (None: ``overview``, else free).
        stamp: draw the animation time on each frame.
        overwrite: replace an existing file (else one is an error).
    """

    path: str
    size: tuple[int, int] | None = None
    camera: str | None = None
    stamp: bool = False
    overwrite: bool = False


@dataclass(frozen=True)
class Connection:
    """How to reach the robot a config describes.

    Attributes:
        fast: simulation only: lock-step clock (else real time).
        viewer: simulation only: open MuJoCo's window.
        video: simulation only: a video to record.
        port: the Dynamixel bus's port (overrides ``dynamixel.port``); on a ``backend: sim`` config it selects
            the Dynamixel backend, so a simulated robot's config drives its real twin.
        rate_hz: the control rate the run will use (None: the config's).
    """

    fast: bool = False
    viewer: bool = False
    video: Video | None = None
    port: str | None = None
    rate_hz: float | None = None


class ServoModel(Protocol):
    """A simulated robot's position servos as they are now (what the ``auto`` lag compensation models)."""

    def actuator_gains(self, joint: int) -> tuple[float, float]:
        """(kp, kv) of joint ``joint``'s actuator, in actuator units."""
        ...

    def integral_gain(self, joint: int) -> float:
        """The integral gain at joint ``joint`` (0 without an I gain)."""
        ...


@dataclass
class Robot:
    """An unopened robot and what the session may ask of it beyond the Backend contract.

    Attributes:
        backend: the robot (open it before use; close it after).
        kind: the backend it is: ``sim`` or ``dynamixel``.
        servos: a simulated robot's servos (their gains in force), None on hardware.
        stop_requested: whether the robot's own interface asked for a stop (a viewer window closed).
        video_frames: frames of the video recorded so far (None without a video).
    """

    backend: Backend
    kind: str
    servos: ServoModel | None = None
    stop_requested: Callable[[], bool] = lambda: False
    video_frames: Callable[[], int] | None = None


Say = Callable[[str], None]
"""Where a backend's lines for people go: one line each (``servotween: warning: ...``)."""


def _sim(config: RobotConfig, connection: Connection, say: Say, stamp: Callable[[float], str] | None) -> Robot:
    from servotween.sim.backend import MujocoBackend
    from servotween.sim.mjcf import resolve_model

    assert config.sim.model is not None             # a sim config always has a model (builtin by default)
    video = connection.video
    settings = None
    if video is not None:
        from servotween.sim.video import VideoSettings

        settings = VideoSettings(video.path, size=video.size, camera=video.camera, force=True,
                                 stamp=stamp if video.stamp else None)
    backend = MujocoBackend(resolve_model(config.sim.model, config.source.parent),
                            joints=[(j.name, j.mujoco) for j in config.joints], initial=config.sim.initial,
                            initial_units=config.units, realtime=not connection.fast, viewer=connection.viewer,
                            video=settings, reference_gains=[factory_gains(j.model) for j in config.joints])
    return Robot(backend, "sim", backend, lambda: backend.stop_requested,
                 (lambda: backend.video_frames) if video is not None else None)


def _dynamixel(config: RobotConfig, connection: Connection, say: Say, stamp: Callable[[float], str] | None
               ) -> Robot:
    source = config.file
    video = connection.video
    sim_only = [flag for flag, on in (("--viewer", connection.viewer), ("--video", video is not None)) if on]
    if sim_only:
        raise UserError(f"{', '.join(sim_only)}: only for a simulated robot (not with --port or backend: dynamixel)",
                        source, config.lines.get("backend"))
    port = connection.port or config.dynamixel.port
    if not port:
        raise UserError("no serial port for the Dynamixel bus: give --port PORT, or dynamixel.port in the config",
                        source, config.line_of(section="dynamixel.port") or config.lines.get("backend"))
    for j in config.joints:
        if j.id is None:
            raise UserError(f"joint {j.name!r} has no `id`: a Dynamixel robot needs each joint's servo ID",
                            source, j.line)
    from servotween.hardware.backend import DynamixelBackend
    from servotween.hardware.settings import BusSettings, ServoJoint

    joints = [ServoJoint(j.name, j.id, j.model, _offset(config, j.offset), j.direction)
              for j in config.joints if j.id is not None]
    d = config.dynamixel
    bus = BusSettings(port, d.baudrate, d.protocol, d.return_delay_us, d.latency_ms, d.reboot_on_error,
                      no_reply_s=d.no_reply_ms / 1000.0)
    rate = connection.rate_hz or config.rate_hz
    backend = DynamixelBackend(joints, bus, rate, rate_from_flag=rate != config.rate_hz,
                               warn=lambda m: say(f"servotween: warning: {m}"), info=lambda m: say(f"servotween: {m}"))
    return Robot(backend, "dynamixel")


BACKENDS: dict[str, Callable[[RobotConfig, Connection, Say, Callable[[float], str] | None], Robot]] = {
    "sim": _sim, "dynamixel": _dynamixel}
"""Backend name (a robot config's ``backend``) → factory of an unopened robot."""


def backend_name(config: RobotConfig, connection: Connection | None = None) -> str:
    """The backend a run uses: the config's, except that a port drives a simulated robot's real twin (the same
    joints and IDs on Dynamixel servos)."""
    if connection is not None and connection.port and config.backend == "sim":
        return "dynamixel"
    return config.backend


def make_robot(config: RobotConfig, connection: Connection | None = None, say: Say | None = None,
               stamp: Callable[[float], str] | None = None) -> Robot:
    """The robot the config describes, not yet opened.

    Args:
        config: the robot config.
        connection: how to reach it (default: a simulated robot in real time, or the config's Dynamixel bus).
        say: where the backend's lines for people go (default: standard error).
        stamp: the text a recorded video's frames show, given the simulated time (with ``video.stamp``).

    Raises:
        UserError: the config asks for what the backend cannot do, with the config's file and line.
    """
    connection = connection or Connection()
    with config_errors(config):
        return BACKENDS[backend_name(config, connection)](config, connection, say or _stderr, stamp)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


def scan_bus(port: str, baudrates: Sequence[int], protocols: Sequence[int], *, latency_ms: float | None = None,
             on_found: Callable[[FoundServo], None] | None = None,
             on_try: Callable[[int, int], None] | None = None) -> list[FoundServo]:
    """Every Dynamixel servo answering on ``port`` (see :func:`servotween.hardware.scan.scan`)."""
    from servotween.hardware.scan import scan

    return scan(port, baudrates, protocols, latency_ms=latency_ms, on_found=on_found, on_try=on_try)


def make_twin(config: RobotConfig) -> Twin | None:
    """The MJCF model of the robot's dynamics (``sim.model``), or None when the config names none."""
    if config.sim.model is None:
        return None
    from servotween.sim.twin import Twin

    with config_errors(config):
        return Twin(config.sim.model, [(j.name, j.mujoco) for j in config.joints], initial=config.sim.initial,
                    units=config.units, relative_to=config.source.parent)


FACTORY_MODEL = "XM430-W350"
"""The servo whose factory gains stand in for a joint whose config names no (known) model."""


def factory_gains(model: str | None) -> tuple[int, int, int]:
    """The Position (P, I, D) Gain values a Dynamixel model leaves the factory with (the control table's
    defaults); those of :data:`FACTORY_MODEL` for no model, a model servotween does not know, or one without
    position PID gains (AX)."""
    from servotween.hardware import tables

    names = tables.GAIN_ITEMS
    for name in (model, FACTORY_MODEL):
        try:
            table = tables.model(name) if name else None
        except KeyError:
            table = None
        if table is not None and all(table.has(n) and table.register(n).default is not None for n in names):
            p, i, d = (int(table.register(n).default or 0) for n in names)
            return p, i, d
    raise AssertionError(f"no factory gains for {FACTORY_MODEL}")


def gains_of(config: RobotConfig, specs: Sequence[JointSpec]) -> list[tuple[int, int, int] | None]:
    """Per backend joint, the (P, I, D) gains the config asks for (a gain it leaves out: the model's factory
    value), or None for a joint whose config has no ``gains``."""
    out: list[tuple[int, int, int] | None] = []
    for spec in specs:
        joint = config.joint(spec.name)
        g = joint.gains
        if g is None:
            out.append(None)
            continue
        p, i, d = factory_gains(joint.model)
        out.append((p if g.p is None else g.p, i if g.i is None else g.i, d if g.d is None else g.d))
    return out


def apply_gains(config: RobotConfig, backend: Backend, warn: Say) -> list[tuple[int, int, int] | None] | None:
    """Write the config's ``gains`` to the open backend's servos (what ``play`` and ``identify`` run with).
    ``warn`` is given a one-line warning when the backend cannot change them.

    Returns:
        per backend joint the (P, I, D) written, None where the config sets none; None when the config sets
        gains and the backend cannot change them (nothing written).
    """
    gains = gains_of(config, list(backend.joints))
    if any(g is not None for g in gains):
        if not isinstance(backend, GainControl):
            warn(_NO_GAINS)
            return None
        for i, g in enumerate(gains):
            if g is not None:
                backend.set_gains(i, *g)
    return gains


_NO_GAINS = "servotween: warning: this robot's backend cannot set servo gains; gains not applied"
"""What :func:`apply_gains` says when it cannot write the config's gains."""


def offsets_of(config: RobotConfig, specs: Sequence[JointSpec]) -> np.ndarray:
    """Per backend joint, the config's ``offset`` as the Dynamixel backend takes it (SI), shape (n,)."""
    return np.array([_offset(config, config.joint(s.name).offset) for s in specs], dtype=float)


def _offset(config: RobotConfig, offset: float) -> float:
    return offset * (DEG if config.units == "deg" else 1.0)


@contextmanager
def config_errors(config: RobotConfig) -> Iterator[None]:
    """Turn a backend's :class:`SetupError` into a UserError at the line of the joint or section it names."""
    try:
        yield
    except SetupError as e:
        raise UserError(e.message, config.file, config.line_of(joint=e.joint, section=e.section)) from None
