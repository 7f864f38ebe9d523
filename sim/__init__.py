"""servotween.sim: the MuJoCo robot behind the controller's Backend interface.

`MujocoBackend` loads a bundled model (``builtin``/``builtin:arm``, ``builtin:head``) or an MJCF file,
drives each mapped joint through its position actuator, and advances physics only inside its clock:
`LockstepClock` (exactly one control period per tick, deterministic) or `RealtimeClock` (wall time).
"""

import importlib
from typing import TYPE_CHECKING, Any

from .gl import import_mujoco

import_mujoco()  # first, so that a MUJOCO_GL MuJoCo refuses is one line, not a traceback

from .backend import MujocoBackend  # noqa: E402
from .clock import LockstepClock, RealtimeClock  # noqa: E402
from .mjcf import BUILTIN, load_model, resolve_model  # noqa: E402
from .stepper import Stepper  # noqa: E402

_LAZY = {"VideoRecorder": ".video", "VideoSettings": ".video", "check_video_path": ".video", "Viewer": ".viewer",
         "SyncThrottle": ".viewer"}
"""Names imported on first use: a run without a video or a viewer never needs their modules."""


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value                     # looked up once
    return value


if TYPE_CHECKING:
    from .video import VideoRecorder, VideoSettings, check_video_path
    from .viewer import SyncThrottle, Viewer


__all__ = [
    "MujocoBackend",
    "LockstepClock",
    "RealtimeClock",
    "Stepper",
    "Viewer",
    "SyncThrottle",
    "VideoRecorder",
    "VideoSettings",
    "check_video_path",
    "load_model",
    "resolve_model",
    "BUILTIN",
]
