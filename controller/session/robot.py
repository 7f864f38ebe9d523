"""From a robot config and an animation to what the engine needs: the joint check, units, limits, lead.

Choices (docs/robot-config.md): limits are the config's, tightened by the backend's own range (the MJCF joint range, a
servo's EEPROM limits, known once the backend is open); a joint without a velocity or acceleration limit gets
:data:`DEFAULT_VELOCITY` / :data:`DEFAULT_ACCELERATION`.

Lag compensation, per joint in order: its own ``lead`` (``off`` or a response), else ``playback.lead`` (``off``,
or one response for every joint), else (``auto``) on a simulated robot the response of its MJCF position servo
at the gains in force (the backend's actuators once the config's gains are written), linearised at the start
pose (lag = damping / kp, acceleration = inertia / kp, compliance = 1 / kp, integral = ki / kp), following gains
changed while playing; on hardware none: a hardware robot's responses are measured by ``servotween identify``
and stored in its config.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from servotween.controller.document.animation import Animation
from servotween.controller.document.config import LeadSettings, RobotConfig
from servotween.controller.document.source import suggest
from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.lead import Lead, Response
from servotween.controller.engine.limits import JointLimits
from servotween.controller.errors import UserError
from servotween.controller.terms import DEG, MAX_LEAD_ACCELERATION, MAX_LEAD_TIME, unit_factors

from .backends import ServoModel, make_twin
from servotween.controller.document.config import describe_robot

if TYPE_CHECKING:
    from servotween.sim.twin import Twin

DEFAULT_VELOCITY = {"hinge": 180 * DEG, "slide": 0.5}
"""Speed limit of a joint whose config gives none: 180 °/s (hinge, rad/s) or 0.5 m/s (slide)."""
DEFAULT_ACCELERATION = {"hinge": 900 * DEG, "slide": 2.5}
"""Acceleration limit of a joint whose config gives none: 900 °/s² (hinge, rad/s²) or 2.5 m/s² (slide)."""


def check_joints(anim: Animation, config: RobotConfig) -> None:
    """Every joint the animation drives (its clip layers' too) must be one of the robot's.

    Raises:
        UserError: at the first pose entry (or rotation joint, or the clip file's pose entry) naming a joint
            the robot does not have, with the closest of the robot's joints suggested.
    """
    robot = config.joint_names
    for joint in anim.driven_joints:
        if joint in robot:
            continue
        file, path, line, column = anim.first_use(joint)
        raise UserError(f"{path}: {describe_robot(config.name, config.source)} has no joint {joint!r}"
                        f"{suggest(joint, robot)}; its joints are: {', '.join(robot)}", file, line, column)


def config_specs(config: RobotConfig) -> list[JointSpec]:
    """The joints as the config alone knows them (no model, no hardware): hinges without a range of their own."""
    return [JointSpec(j.name, "hinge", servo_id=j.id) for j in config.joints]


def joint_limits(config: RobotConfig, specs: Sequence[JointSpec]) -> JointLimits:
    """The limits the safety filter enforces, SI, in the backend's joint order.

    Position: the tighter of the config's ``min``/``max`` and the backend's own range. Velocity and
    acceleration: the config's, else :data:`DEFAULT_VELOCITY` / :data:`DEFAULT_ACCELERATION`.
    """
    to_units, _ = unit_factors([s.kind for s in specs], config.units)
    n = len(specs)
    lower, upper = np.empty(n), np.empty(n)
    velocity, acceleration = np.empty(n), np.empty(n)
    for i, spec in enumerate(specs):
        lim = config.joint(spec.name).limits
        s = 1.0 / to_units[i]                                    # config units → SI
        lower[i] = max(spec.lower, -np.inf if lim.min is None else lim.min * s)
        upper[i] = min(spec.upper, np.inf if lim.max is None else lim.max * s)
        velocity[i] = DEFAULT_VELOCITY[spec.kind] if lim.velocity is None else lim.velocity * s
        acceleration[i] = (DEFAULT_ACCELERATION[spec.kind] if lim.acceleration is None
                           else lim.acceleration * s)
        if not lower[i] < upper[i]:
            raise UserError(f"joint {spec.name!r}: limits min/max do not overlap the robot's own range "
                            f"[{spec.lower * to_units[i]:.6g}, {spec.upper * to_units[i]:.6g}] "
                            f"({config.units if spec.kind == 'hinge' else 'm'})",
                            config.file, lim.line or config.joint(spec.name).line)
    return JointLimits(lower, upper, velocity, acceleration)


def shifted_limits(config: RobotConfig, specs: Sequence[JointSpec], shift: np.ndarray) -> JointLimits:
    """:func:`joint_limits` for a run whose backend kept offsets that lag the config's by ``shift`` (SI, per
    backend joint): the config's position limits hold for positions ``shift`` larger, the backend's own range
    stays where it is."""
    if not np.any(shift):
        return joint_limits(config, specs)
    moved = [dataclasses.replace(s, lower=s.lower - d, upper=s.upper - d) for s, d in zip(specs, shift)]
    to_units, _ = unit_factors([s.kind for s in specs], config.units)
    for spec, d, k in zip(moved, shift, to_units):
        j = config.joint(spec.name)
        lo = spec.lower if j.limits.min is None else max(spec.lower, j.limits.min / k)
        hi = spec.upper if j.limits.max is None else min(spec.upper, j.limits.max / k)
        if d and not lo < hi:                   # the offset, not the limits, is what moved the range away
            unit = config.units if spec.kind == "hinge" else "m"
            raise UserError(f"joints.{j.name}.offset: {j.offset:g} moves the servo's range to "
                            f"[{spec.lower * k:.6g}, {spec.upper * k:.6g}] ({unit}), outside the joint's limits",
                            config.file, j.offset_line or j.line,
                            j.offset_column if j.offset_line else j.column)
    return joint_limits(config, moved).shifted(shift)


def servo_gains(servos: ServoModel | None, n: int) -> tuple[list[tuple[float, float]], list[float]] | None:
    """A simulated robot's actuators as their gains are now: per joint (kp, kv) in actuator units and the
    integral gain at the joint (0 without an I gain); None without a simulated robot's servos."""
    if servos is None:
        return None
    return [servos.actuator_gains(i) for i in range(n)], [servos.integral_gain(i) for i in range(n)]


def model_responses(twin: Twin, servos: ServoModel | None = None) -> list[Response]:
    """The responses of a model's position servos, in the twin's joint order (SI): at the gains the simulated
    robot ``servos`` (an open backend, same joints) has now, else at the MJCF's own. A servo with an integral
    term (an I gain) keeps its compliance and gets ``integral`` = ki / kp: the lead then keeps the integral off
    its own share of the goal (see :mod:`~servotween.controller.engine.lead`; docs/playing.md measures the choice)."""
    gains = servo_gains(servos, len(twin.joints))
    stiffness, damping, inertia = twin.servo_dynamics(gains[0] if gains is not None else None)
    integral = gains[1] if gains is not None else [0.0] * len(stiffness)
    return [Response(min(float(c / k), MAX_LEAD_TIME), min(float(m / k), MAX_LEAD_ACCELERATION),
                     float(1.0 / k), float(ki / k))
            for k, c, m, ki in zip(stiffness, damping, inertia, integral)]


def to_response(lead: LeadSettings, to_units: float) -> Response:
    """A config's response (compliance in config units per N·m) in SI."""
    return Response(lead.time, lead.acceleration, lead.compliance / to_units)


def joint_responses(config: RobotConfig, specs: Sequence[JointSpec], twin: Twin | None, simulated: bool,
                    servos: ServoModel | None = None) -> list[Response | None]:
    """Each joint's response (SI) in the backend's order, None where it is not led (module docstring);
    ``simulated``: the run is on the simulated robot (not its real twin through ``--port``), ``servos`` that
    robot's open backend (its gains in force)."""
    to_units, _ = unit_factors([s.kind for s in specs], config.units)
    modelled: dict[str, Response] = {}
    if config.playback.lead == "auto" and simulated and twin is not None:
        modelled = dict(zip((j.name for j in twin.joints), model_responses(twin, servos)))
    out: list[Response | None] = []
    for spec, scale in zip(specs, to_units):
        own = config.joint(spec.name).lead
        shared = config.playback.lead
        if config.playback.lead == "off" or own == "off":
            out.append(None)
        elif isinstance(own, LeadSettings):
            out.append(to_response(own, scale))
        elif isinstance(shared, LeadSettings):
            out.append(to_response(shared, scale))
        else:
            out.append(modelled.get(spec.name))
    return out


def lead_twin(config: RobotConfig, backend: str = "sim") -> Twin | None:
    """The MJCF twin the run's lag compensation needs, or None: for a simulated robot's own responses (``auto``)
    or for a compliance's gravity term. Load it before opening a hardware backend, so the bus never waits on
    it."""
    if config.playback.lead == "off":
        return None
    leads = [j.lead for j in config.joints] + [config.playback.lead]
    gravity = any(isinstance(x, LeadSettings) and x.compliance > 0 for x in leads)
    return make_twin(config) if gravity or (backend == "sim" and config.playback.lead == "auto") else None


def make_lead(config: RobotConfig, specs: Sequence[JointSpec], limits: JointLimits, rate_hz: float,
              backend: str = "sim", twin: Twin | None = None, servos: ServoModel | None = None
              ) -> tuple[Lead | None, list[str]]:
    """The run's lag compensation (None when no joint is led) and the joints left without one on hardware
    whose ``lead`` is ``auto`` (the caller suggests ``servotween identify``).

    Args:
        backend: the backend the run uses (``sim``, or ``dynamixel`` also for a simulated robot's config
            played through ``--port``).
        twin: the robot's MJCF twin (see :func:`lead_twin`), or None.
        servos: a simulated robot's open servos, their gains already written (:func:`~.backends.apply_gains`):
            the ``auto`` responses are its servos' at those gains, and follow them when they change
            (:meth:`Lead.remodel <servotween.controller.engine.lead.Lead.remodel>`).
    """
    if config.playback.lead == "off":
        return None, []
    simulated = backend == "sim"
    responses = joint_responses(config, specs, twin, simulated, servos)
    unled = ([s.name for s, r in zip(specs, responses) if r is None and config.joint(s.name).lead is None]
             if not simulated and config.playback.lead == "auto" else [])
    if all(r is None for r in responses):
        return None, unled
    follows = simulated and twin is not None and config.playback.lead == "auto" and servos is not None
    holding = None
    if twin is not None and (follows or any(r is not None and r.compliance > 0 for r in responses)):
        if [j.name for j in twin.joints] != [s.name for s in specs]:
            raise ValueError("the twin's joints are not the backend's, in the same order")
        holding = twin.holding_effort
    remodel = _remodel(config, specs, twin, servos) if follows and servos is not None else None
    return Lead(responses, 1.0 / rate_hz, limits, holding, remodel), unled


def _remodel(config: RobotConfig, specs: Sequence[JointSpec], twin: Twin | None, servos: ServoModel
             ) -> Callable[[], tuple[list[Response | None], list[int]]]:
    """The responses of a simulated robot's servos at their gains now, and the joints whose integral gain
    changed since the last call (the servo restarts its integral then)."""
    integral = [float(servos.integral_gain(i)) for i in range(len(specs))]

    def remodel() -> tuple[list[Response | None], list[int]]:
        now = [float(servos.integral_gain(i)) for i in range(len(specs))]
        restarted = [i for i, (a, b) in enumerate(zip(integral, now)) if a != b]
        integral[:] = now
        return joint_responses(config, specs, twin, True, servos), restarted

    return remodel
