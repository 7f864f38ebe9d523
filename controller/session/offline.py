"""What a script does without a robot connected: load, compile and check animations.

``check`` loads the robot's MJCF twin for the torque check each time; a :class:`~.session.Session` keeps its
own, for many checks of one robot.
"""

from __future__ import annotations

from pathlib import Path

from servotween.controller.document.animation import Animation, load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import RobotConfig
from servotween.controller.document.motion import Motion

from .check import CheckReport
from .session import load_robot, report


def compile(animation: Animation | str | Path) -> Motion:  # noqa: A001 - the API's name for it
    """The animation's motion: every joint's setpoint as a function of time, in the animation's units
    (``.joints``, ``.duration``, ``.sample(times) -> (n, joints)``).

    Raises:
        UserError: a bad file, or curves that cannot be built (a polynomial through too many keys).
    """
    anim = animation if isinstance(animation, Animation) else load_animation(animation)
    return compile_animation(anim)


def check(animation: Animation | str | Path, robot: RobotConfig | str | Path = "arm", *,
          speed: float | None = None, loops: int = 1,
          section: tuple[float | None, float | None] | None = None) -> CheckReport:
    """Every limit playing ``animation`` on ``robot`` would exceed, as a session would play it (the robot's
    position, velocity and acceleration limits, and its actuators' torque from its MJCF twin); nothing is
    connected to.

    Raises:
        UserError: a bad file, a joint the robot does not have, a section outside the animation.
    """
    config = robot if isinstance(robot, RobotConfig) else load_robot(robot)
    return report(animation if isinstance(animation, Animation) else load_animation(animation), config, speed,
                  loops, section)
