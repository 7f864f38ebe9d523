"""The backend registry: from a robot config's ``backend`` to a robot, and from its ``sim.model`` to a twin.

The only module that knows every backend. Adding one is a module implementing
:class:`~servotween.controller.engine.backend.Backend` and one entry in :data:`BACKENDS`. Backends name the
joint a problem is about (:class:`~servotween.controller.errors.SetupError`); :func:`config_errors` turns that
into the config file's line.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence

import numpy as np

from servotween.controller.document.config import RobotConfig
from servotween.controller.engine.backend import Backend, GainControl, JointSpec
from servotween.controller.errors import SetupError, UserError
from servotween.controller.terms import DEG

if TYPE_CHECKING:
    from servotween.hardware.scan import FoundServo
    from servotween.sim.twin import Twin


@dataclass(frozen=True)
class Options:
    """What the command line adds to a robot config.

    Attributes:
        fast: simulation only: lock-step clock (else real time).
        viewer: simulation only: open MuJoCo's window.
        video: simulation only: a .gif/.mp4 to record (its path already claimed by the caller).
        video_size: the video's (width, height) in pixels (None: per format).
        camera: the camera the video shows: one of the MJCF's, or ``free`` (None: ``overview``, else free).
        port: the Dynamixel bus's port (overrides ``dynamixel.port``); on a ``backend: sim`` config it selects
            the Dynamixel backend, so a simulated robot's config drives its real twin.
        rate_hz: the control rate the run will use.
    """

    fast: bool = True
    viewer: bool = False
    video: str | None = None
    video_size: tuple[int, int] | None = None
    camera: str | None = None
    port: str | None = None
    rate_hz: float | None = None


def _sim(config: RobotConfig, options: Options) -> Backend:
    if options.video:
        os.environ.setdefault("MUJOCO_GL", "egl")   # headless rendering, before mujoco is first imported
    from servotween.sim.backend import MujocoBackend
    from servotween.sim.video import VideoSettings

    assert config.sim.model is not None             # a sim config always has a model (builtin by default)
    video = (VideoSettings(options.video, size=options.video_size, camera=options.camera, force=True)
             if options.video else None)
    return MujocoBackend(config.sim.model, joints=[(j.name, j.mujoco) for j in config.joints],
                         initial=config.sim.initial, initial_units=config.units, realtime=not options.fast,
                         viewer=options.viewer, video=video,
                         relative_to=config.source.parent,
                         reference_gains=[factory_gains(j.model) for j in config.joints])


def _dynamixel(config: RobotConfig, options: Options) -> Backend:
    source = config.file
    sim_only = [flag for flag, on in (("--viewer", options.viewer), ("--video", options.video),
                                      ("--video-size", options.video_size), ("--camera", options.camera)) if on]
    if sim_only:
        raise UserError(f"{', '.join(sim_only)}: only for a simulated robot (not with --port or backend: dynamixel)",
                        source,
                        config.lines.get("backend"))
    port = options.port or config.dynamixel.port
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
    rate = options.rate_hz or config.rate_hz
    return DynamixelBackend(joints, bus, rate, rate_from_flag=rate != config.rate_hz,
                            warn=lambda m: print(f"servotween: warning: {m}", file=sys.stderr),
                            info=lambda m: print(f"servotween: {m}", file=sys.stderr))


BACKENDS: dict[str, Callable[[RobotConfig, Options], Backend]] = {"sim": _sim, "dynamixel": _dynamixel}
"""Backend name (a robot config's ``backend``) → factory of an unopened backend."""


def backend_name(config: RobotConfig, options: Options | None = None) -> str:
    """The backend a run uses: the config's, except that ``--port`` drives a simulated robot's real twin
    (the same joints and IDs on Dynamixel servos)."""
    if options is not None and options.port and config.backend == "sim":
        return "dynamixel"
    return config.backend


def make_backend(config: RobotConfig, options: Options | None = None) -> Backend:
    """The robot the config describes, not yet opened.

    Raises:
        UserError: the config asks for what the backend cannot do, with the config's file and line.
    """
    with config_errors(config):
        return BACKENDS[backend_name(config, options)](config, options or Options())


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


def apply_gains(config: RobotConfig, backend: Any,
                warn: Callable[[str], None]) -> list[tuple[int, int, int] | None] | None:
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
