"""Clocks that drive the simulation: lock-step (simulated time) and real-time (wall time).

Both advance physics only through their :class:`~servotween.sim.stepper.Stepper`, in ``sleep_until``.
"""

from __future__ import annotations

import time
from typing import Callable

from .stepper import Stepper

SPIN_S = 1e-3
"""RealtimeClock sleeps until this long (s) before a deadline, then busy-waits the rest."""


class LockstepClock:
    """Simulated time: ``now()`` is ``data.time``; ``sleep_until(t)`` steps physics to ``t`` and returns.

    Deterministic and as fast as the CPU allows. With deadlines ``k / rate`` every tick takes exactly
    ``round(1 / (rate · timestep))`` steps (5 steps at 200 Hz on a 1 ms model).
    """

    def __init__(self, stepper: Stepper):
        self._stepper = stepper

    def now(self) -> float:
        """Simulated time (s)."""
        return float(self._stepper.data.time)

    def sleep_until(self, deadline: float) -> None:
        """Step physics to the step nearest ``deadline`` (s); no steps if it is not ahead."""
        self._stepper.advance_to(deadline)


class RealtimeClock:
    """Wall time since :meth:`restart` (``time.perf_counter``); physics is kept in step with it.

    ``sleep_until(t)`` first steps physics to ``t``, so the state read after it is the state at ``t``, then
    sleeps on the wall clock until ``SPIN_S`` before ``t`` and spins the rest (sub-millisecond lateness on an
    idle machine). A deadline already past returns at once, after the physics has caught up.
    """

    def __init__(self, stepper: Stepper, *, perf_counter: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, spin: float = SPIN_S):
        self._stepper = stepper
        self._perf_counter = perf_counter
        self._sleep = sleep
        self._spin = spin
        self.restart()

    def restart(self) -> None:
        """Make ``now()`` equal the simulated time, so the two clocks run together from here."""
        self._origin = self._perf_counter() - self._stepper.data.time

    def now(self) -> float:
        """Wall seconds since the origin."""
        return self._perf_counter() - self._origin

    def sleep_until(self, deadline: float) -> None:
        """Step physics to ``deadline`` (s), then wait for the wall clock to reach it."""
        self._stepper.advance_to(deadline)
        remaining = deadline - self.now()
        if remaining > self._spin:
            self._sleep(remaining - self._spin)
        while self.now() < deadline:
            pass
