"""servotween.sim: the MuJoCo robot behind the controller's Backend interface.

`MujocoBackend` loads a bundled model (``builtin``/``builtin:arm``, ``builtin:head``) or an MJCF file,
drives each mapped joint through its position actuator, and advances physics only inside its clock:
`LockstepClock` (exactly one control period per tick, deterministic) or `RealtimeClock` (wall time).
"""

from .backend import MujocoBackend
from .clock import LockstepClock, RealtimeClock
from .mjcf import BUILTIN, load_model, resolve_model
from .stepper import Stepper
from .video import VideoRecorder, check_video_path
from .viewer import SyncThrottle, Viewer

__all__ = [
    "MujocoBackend",
    "LockstepClock",
    "RealtimeClock",
    "Stepper",
    "Viewer",
    "SyncThrottle",
    "VideoRecorder",
    "check_video_path",
    "load_model",
    "resolve_model",
    "BUILTIN",
]
