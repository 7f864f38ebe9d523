"""A Dynamixel bus emulator whose servos are moved by MuJoCo physics (Protocol 2.0 and 1.0).

In a process::

    from servotween.sim.emulator import Emulator, ServoSpec
    with Emulator([ServoSpec(1, "XM430-W350", "base")], tcp_port=0) as emu:
        ...  # open emu.port (a pseudo-terminal) or emu.url (socket://127.0.0.1:PORT) with dynamixel-sdk

In its own process: ``python -m servotween.sim.emulator --servo 1:XM430-W350:base ...`` (see
:mod:`.__main__`), or :func:`spawn`. Faults: :class:`Faults` (``emu.faults``).

The emulator is the servo side of the bus: its own control tables (:mod:`.control_table`) and packet codec
(:mod:`.protocol2`, :mod:`.protocol1`); it imports nothing of ``servotween.hardware``, the host side.
"""

from .bus import Bus, BusSetup
from .emulator import Emulator
from .faults import Faults
from .physics import Physics
from .process import EmulatorProcess, spawn
from .servo import Servo
from .spec import ServoSpec

__all__ = ["Emulator", "Bus", "BusSetup", "Faults", "Physics", "Servo", "ServoSpec", "EmulatorProcess", "spawn"]
