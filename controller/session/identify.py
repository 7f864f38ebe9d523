"""Measuring each joint's response on a connected robot, for its lag compensation (``lead``).

:func:`identifying` connects the robot the way ``play`` does (:func:`~.session.connect`: the backend opened,
the config's servo ``gains`` written, since a lead is for the gains the servos run at), with the robot's MJCF
twin (its gravity and inertia, which the fit uses) loaded before the bus is open.
:meth:`Identification.measure` then plays the move and fits it
(:func:`servotween.controller.engine.identify.identify`): every joint at once by at most the amplitude around
where it stands (slide joints: :data:`SLIDE_PER_DEGREE` metres per degree), for about
:data:`~servotween.controller.engine.identify.DURATION` s, within half its velocity and acceleration limits.
The result (:class:`Identified`) gives each joint's ``lead`` in the config's units.

Like the session, this changes no process-wide setting: a caller that wants Ctrl-C to stop the move smoothly
hands in a :class:`~servotween.controller.engine.runner.StopFlag` and sets it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from servotween.controller.document.config import LeadSettings, RobotConfig
from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.identify import Fit, identify
from servotween.controller.engine.runner import StopFlag
from servotween.controller.engine.stats import RunStats
from servotween.controller.terms import DEG, unit_factors

from .backends import make_twin
from .messages import Messages
from .robot import joint_limits
from .session import Session, connect, load_robot

if TYPE_CHECKING:
    from servotween.sim.twin import Twin

SLIDE_PER_DEGREE = 0.001
"""Metres of slide-joint amplitude per degree of amplitude (10° → 1 cm)."""

Gains = Sequence[tuple[int, int, int] | None] | None
"""The gains written before the move: per joint (P, I, D), None where the config sets none; None when the config
sets gains and the backend cannot change them (see :func:`~.backends.apply_gains`)."""


@dataclass(frozen=True)
class Identified:
    """What a measurement found.

    Attributes:
        specs: the robot's joints, in command order.
        gains: the gains the move ran at (:data:`Gains`).
        fits: per joint its response and how well it explains the move (SI), or None: the move was stopped or
            failed before anything was measured (``stats`` says which).
        stats: the move's run statistics (``failure``: what ended it on a fault).
        to_units: per joint the factor from SI to the config's units, shape (n,); unit_names: their names.
    """

    specs: Sequence[JointSpec]
    gains: Gains
    fits: Sequence[Fit] | None
    stats: RunStats
    to_units: np.ndarray
    unit_names: Sequence[str]

    def leads(self) -> dict[str, LeadSettings]:
        """Each joint's ``lead`` as a robot config writes it (compliance in the config's units per N·m, or per N for
        a slide joint); empty when nothing was measured."""
        if self.fits is None:
            return {}
        return {s.name: LeadSettings(f.response.time, f.response.acceleration, f.response.compliance * k)
                for s, f, k in zip(self.specs, self.fits, self.to_units)}


class Identification:
    """A robot connected for measuring (made by :func:`identifying`; a context manager that closes it).

    Attributes:
        session: the connected robot.
        config: its config; specs: its joints (command order); gains: the gains written (:data:`Gains`).

    Raises:
        UserError: the config's position limits miss the robot's own range (at their line).
    """

    def __init__(self, session: Session, twin: Twin | None):
        self.session, self.twin = session, twin
        self.config = session.config
        self.specs = session.specs
        self.gains: Gains = session.gains
        if twin is not None and [j.name for j in twin.joints] != session.joints:
            raise ValueError("the twin's joints are not the backend's, in the same order")
        # Not the session's limits, which also say how to measure the joints that have no lead yet.
        self.limits = joint_limits(self.config, self.specs)

    def __enter__(self) -> Identification:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the robot (safe twice)."""
        self.session.close()

    def measure(self, amplitude_deg: float, stop: StopFlag | None = None) -> Identified:
        """Play the move (every joint by at most ``amplitude_deg`` degrees, slide joints by
        :data:`SLIDE_PER_DEGREE` m per degree) and fit each joint's response; blocks for about 6 s.

        ``stop``: set it to end the move early (smoothly); then nothing is measured.
        """
        twin, specs = self.twin, self.specs
        amplitude = np.array([amplitude_deg * (DEG if s.kind == "hinge" else SLIDE_PER_DEGREE) for s in specs])
        holding = twin.holding_effort if twin is not None else None
        inertia = twin.servo_dynamics()[2] if twin is not None else None
        fits, stats = identify(self.session.backend, self.limits, self.session.rate_hz, amplitude, holding=holding,
                               inertia=inertia, stop=stop)
        to_units, unit_names = unit_factors([s.kind for s in specs], self.config.units)
        return Identified(specs, self.gains, fits, stats, np.asarray(to_units, dtype=float), unit_names)


def identifying(robot: RobotConfig | str | Path = "arm", *, fast: bool = False, port: str | None = None,
                rate_hz: float | None = None, messages: Messages | None = None) -> Identification:
    """Connect ``robot`` (a config, its file or a bundled robot's name) for measuring: ``with identifying("arm",
    fast=True) as probe: found = probe.measure(10)``. The arguments are :func:`~.session.connect`'s.

    Raises:
        UserError: a bad config, a robot that is not as the config says.
        BackendError: the robot does not answer.
    """
    config = robot if isinstance(robot, RobotConfig) else load_robot(robot)
    twin = make_twin(config)                            # the model's gravity and inertia, before a bus is open
    session = connect(config, fast=fast, port=port, rate_hz=rate_hz, messages=messages)
    try:
        return Identification(session, twin)
    except BaseException:
        session.close()
        raise
