"""What an emulated servo is: plain data the caller (the CLI, a test, a benchmark) hands to the emulator."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ServoSpec:
    """One emulated servo bound to one joint of the MuJoCo robot.

    Attributes:
        id: bus ID (0–252; Protocol 1.0: 0–253).
        model: Dynamixel model name (a key of :data:`.control_table.MODELS`).
        joint: the MJCF joint it moves (needs a position actuator).
        offset: rad, as in ``ticks = centre + direction * (angle + offset) / resolution``.
        direction: 1 or -1.
    """

    id: int
    model: str
    joint: str
    offset: float = 0.0
    direction: int = 1

    @classmethod
    def parse(cls, text: str) -> "ServoSpec":
        """``ID:MODEL:JOINT[:OFFSET_RAD[:DIRECTION]]`` (the form of the emulator's ``--servo`` option)."""
        parts = text.split(":")
        if not 3 <= len(parts) <= 5:
            raise ValueError(f"expected ID:MODEL:JOINT[:OFFSET[:DIRECTION]], got {text!r}")
        offset = float(parts[3]) if len(parts) > 3 else 0.0
        direction = int(parts[4]) if len(parts) > 4 else 1
        return cls(int(parts[0]), parts[1], parts[2], offset, direction)

    def format(self) -> str:
        """The inverse of :meth:`parse`."""
        return f"{self.id}:{self.model}:{self.joint}:{self.offset!r}:{self.direction}"
