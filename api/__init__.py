"""servotween: keyframed animation for servo robots, from Python.

    import servotween as st

    anim = st.load_animation("wave.yaml")          # st.Animation; a bad file raises st.UserError
    robot = st.load_robot("arm")                   # st.RobotConfig: a file or a bundled robot's name
    report = st.check(anim, robot)                 # st.CheckReport: .ok, .violations, .lines()
    motion = st.compile(anim)                      # st.Motion: .joints, .duration, .sample(times)
    with st.connect(robot, fast=True) as session:  # st.Session: a simulated robot, or Dynamixel servos
        run = session.play(anim)                   # st.RunResult: .outcome, .telemetry (column -> array)
        handle = session.start(anim)               # st.Playback: .pause() .resume() .seek(t) .set_speed(x)
        handle.wait()                              #   .stop() .wait() .status
        session.move_to({"base": 30})              # a limited, smooth move to a pose

Units are the animation's or the robot config's (degrees by default, metres for slide joints); times are
seconds. ``docs/api.md`` is the guide.

The names below are loaded on first use, so that ``import servotween.interp`` (or the command line) pays only
for what it uses.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_NAMES = {
    "Animation": "controller.document.animation",
    "load_animation": "controller.document.animation",
    "RobotConfig": "controller.document.config",
    "Motion": "controller.document.motion",
    "BackendError": "controller.engine.backend",
    "RobotState": "controller.engine.backend",
    "Violation": "controller.engine.feasibility",
    "UserError": "controller.errors",
    "Video": "controller.session.backends",
    "CheckReport": "controller.session.check",
    "Messages": "controller.session.messages",
    "check": "controller.session.offline",
    "compile": "controller.session.offline",
    "Playback": "controller.session.playback",
    "PlaybackStatus": "controller.session.playback",
    "Plan": "controller.session.run",
    "RunResult": "controller.session.run",
    "Infeasible": "controller.session.session",
    "Session": "controller.session.session",
    "connect": "controller.session.session",
    "load_robot": "controller.session.session",
    "prepare": "controller.session.session",
}
"""Public name -> the module (under ``servotween``) that defines it."""

__all__ = [
    "Animation", "BackendError", "CheckReport", "Infeasible", "Messages", "Motion", "Plan", "Playback",
    "PlaybackStatus", "RobotConfig", "RobotState", "RunResult", "Session", "UserError", "Video", "Violation", "check",
    "compile", "connect", "load_animation", "load_robot", "prepare",
]


def __getattr__(name: str) -> Any:
    module = _NAMES.get(name)
    if module is None:
        raise AttributeError(f"module 'servotween' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"servotween.{module}"), name)
    globals()[name] = value                     # looked up once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from servotween.controller.document.animation import Animation, load_animation
    from servotween.controller.document.config import RobotConfig
    from servotween.controller.document.motion import Motion
    from servotween.controller.engine.backend import BackendError, RobotState
    from servotween.controller.engine.feasibility import Violation
    from servotween.controller.errors import UserError
    from servotween.controller.session.backends import Video
    from servotween.controller.session.check import CheckReport
    from servotween.controller.session.messages import Messages
    from servotween.controller.session.offline import check, compile
    from servotween.controller.session.playback import Playback, PlaybackStatus
    from servotween.controller.session.run import Plan, RunResult
    from servotween.controller.session.session import Infeasible, Session, connect, load_robot, prepare
