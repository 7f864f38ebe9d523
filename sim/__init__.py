"""servotween.sim: the MuJoCo robot behind the controller's Backend interface.

`MujocoBackend` loads a bundled model (``builtin``/``builtin:arm``, ``builtin:head``) or an MJCF file,
drives each mapped joint through its position actuator, and advances physics only inside its clock:
`LockstepClock` (exactly one control period per tick, deterministic) or `RealtimeClock` (wall time).
"""

from .gl import import_mujoco

import_mujoco()  # first, so that a MUJOCO_GL MuJoCo refuses is one line, not a traceback

from .backend import MujocoBackend  # noqa: E402
from .clock import LockstepClock, RealtimeClock  # noqa: E402
from .mjcf import BUILTIN, load_model, resolve_model  # noqa: E402
from .stepper import Stepper  # noqa: E402
from .video import VideoRecorder, VideoSettings, check_video_path  # noqa: E402
from .viewer import SyncThrottle, Viewer  # noqa: E402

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
