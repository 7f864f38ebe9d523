"""Clocks that drive the simulation: lock-step (simulated time) and real-time (wall time).

Both advance physics only through their :class:`~servotween.sim.stepper.Stepper`, in ``sleep_until``.
"""

from __future__ import annotations

import time
from typing import Callable

from servotween.controller.engine.scheduler import SPIN_S, WallClock

from .stepper import Stepper

__all__ = ["SPIN_S", "LockstepClock", "RealtimeClock"]


class LockstepClock:
    """Simulated time: ``now()`` is ``data.time``; ``sleep_until(t)`` steps physics to ``t`` and returns.

    Deterministic and as fast as the CPU allows. With deadlines ``k / rate`` every tick takes exactly
    ``round(1 / (rate · timestep))`` steps (5 steps at 200 Hz on a 1 ms model).
    """

    def __init__(self, stepper: Stepper):
        self._stepper = stepper
        self._data = stepper.data

    def now(self) -> float:
        """Simulated time (s)."""
        return float(self._data.time)

    def sleep_until(self, deadline: float) -> None:
        """Step physics to the step nearest ``deadline`` (s); no steps if it is not ahead."""
        self._stepper.advance_to(deadline)


class RealtimeClock(WallClock):
    """Wall time, with physics kept in step: the engine's :class:`WallClock` stepping the simulation first.

    ``sleep_until(t)`` steps physics to ``t``, so the state read after it is the state at ``t``, then waits
    for the wall clock to reach ``t``. :meth:`restart` makes the wall clock read the simulated time.
    """

    def __init__(self, stepper: Stepper, *, perf_counter: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, spin: float = SPIN_S):
        self._stepper = stepper
        super().__init__(before_wait=stepper.advance_to, perf_counter=perf_counter, sleep=sleep, spin=spin)
        self.restart()

    def restart(self, at: float | None = None) -> None:
        """Make ``now()`` equal the simulated time (or ``at``), so the two clocks run together from here."""
        super().restart(float(self._stepper.data.time) if at is None else at)
