"""The one place simulated time advances: whole physics steps, with hooks for frame grabbers and the viewer."""

from __future__ import annotations

from typing import Callable, Protocol

import mujoco

from servotween.controller.engine.backend import BackendError

_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


class FrameSink(Protocol):
    """Wants the state at fixed simulated times (a video recorder)."""

    @property
    def next_time(self) -> float:
        """Simulated time (s) of the next wanted frame."""

    def capture(self, data: mujoco.MjData) -> None:
        """Take the frame for :attr:`next_time` and move :attr:`next_time` on."""


class Stepper:
    """Advances ``data`` on ``model`` in whole timesteps.

    Frame sinks get the state at the physics step nearest each time they ask for (the chunk up to it is
    stepped with ``mj_step(nstep=k)``); after-advance hooks (the viewer) run once per :meth:`advance_to`; a
    before-step hook (a controller that acts every physics step: the servos' integral terms) runs before each
    single step, and then steps are taken one at a time.
    A simulation that blows up (MuJoCo resets it on a NaN/Inf acceleration) raises BackendError rather than
    silently jumping back to the reference pose.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        self.model = model
        self.data = data
        self.frame_sinks: list[FrameSink] = []
        self.after_advance: list[Callable[[], None]] = []
        self.before_step: Callable[[], None] | None = None
        self._warnings = data.warning.number        # live views: no wrapper built per tick
        self._unstable = int(self._warnings[_BADQACC])
        self._opt = model.opt

    @property
    def timestep(self) -> float:
        """Physics timestep (s)."""
        return float(self._opt.timestep)

    def steps_until(self, t: float) -> int:
        """Whole steps from ``data.time`` to the step nearest ``t`` (s); 0 if ``t`` is not ahead."""
        n = round((t - self.data.time) / self._opt.timestep)
        return n if n > 0 else 0

    def advance_to(self, t: float) -> None:
        """Step to the physics step nearest ``t`` (s): ``round((t - time) / timestep)`` steps, none if behind."""
        self.step(self.steps_until(t))

    def _check_stable(self) -> None:
        """Raise BackendError if MuJoCo met a non-finite acceleration (it would silently reset the state)."""
        if self._warnings[_BADQACC] != self._unstable:
            warning = self.data.warning[_BADQACC]
            self._unstable = warning.number
            raise BackendError(f"the simulation became unstable (non-finite acceleration at DOF {warning.lastinfo}) "
                               f"before t = {self.data.time:.3f} s: check the model's gains, masses and timestep")

    def _steps(self, n: int) -> None:
        """``n`` > 0 physics steps, in one call unless a before-step hook wants each."""
        hook = self.before_step
        if hook is None:
            mujoco.mj_step(self.model, self.data, nstep=n)
            return
        for _ in range(n):
            hook()
            mujoco.mj_step(self.model, self.data)

    def step(self, n: int) -> None:
        """Take ``n`` physics steps, feeding frame sinks on the way, then run the after-advance hooks."""
        if self.frame_sinks:
            self._step_with_sinks(n)
        elif n > 0:                              # the control loop's case: one call for the whole tick
            self._steps(n)
            if self._warnings[_BADQACC] != self._unstable:
                self._check_stable()
        for hook in self.after_advance:
            hook()

    def _step_with_sinks(self, n: int) -> None:
        """``n`` steps in chunks that end on the frame sinks' times, each sink fed the state at its time."""
        data = self.data
        while n > 0:
            due = [s for s in self.frame_sinks if self.steps_until(s.next_time) == 0]
            for sink in due:
                sink.capture(data)
            if due:
                continue
            chunk = min([n] + [self.steps_until(s.next_time) for s in self.frame_sinks])
            self._steps(chunk)
            n -= chunk
            self._check_stable()
        for sink in self.frame_sinks:
            if self.steps_until(sink.next_time) == 0:
                sink.capture(data)
