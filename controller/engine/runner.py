"""The fixed-rate control loop: Player → SafetyFilter → Backend, on absolute deadlines.

Timing: tick k is due at ``t0 + k / rate`` on the backend's clock (absolute deadlines, so sleep errors
never accumulate into drift). A tick that wakes more than one period after its deadline runs once, the
deadlines it overslept are counted as late and skipped, and the loop continues at the next deadline
still ahead — late ticks are never bunched to catch up.

Stopping (see :func:`stop_on_signals`): the first SIGINT/SIGTERM (or the ``q`` key) asks the player for
a smooth stop and the loop runs until the robot is at rest; a second signal aborts at once: no further
commands, torque stays on, the servos hold the last goal. When the player is done the torque policy
applies: ``hold`` (the default: torque stays on, holding the last command) or ``relax`` (torque off).

Faults (see :mod:`.faults`): each tick's reading goes through the fault policies. ``stop`` asks for the
smooth stop above, ``hold`` brakes every joint where it is as fast as its limits allow, ``abort`` ends at once;
any of the three makes :attr:`RunStats.failure` the report that ended the run.

Lag compensation (see :mod:`.lead`): with a ``lead``, the player and the safety filter run ``lead.horizon``
ticks ahead of the *target*, the filtered position due at a tick (so the animation starts that many ticks
after torque-on, the robot holding its pose meanwhile), and the command sent leads the target by each
joint's response. The pipeline then advances by the spacing of the ticks' deadlines rather than by the
measured time between ticks, so the commands are the animation sampled on the control grid (a tick that
runs late writes its goal late; overslept deadlines are stepped over in one longer step). The run ends once
the player is done and both the filter and the lead are at rest.
"""

from __future__ import annotations

import gc
import signal
import threading
import time
from contextlib import contextmanager, nullcontext
from typing import Callable, Iterator, Mapping, Protocol

import numpy as np

from servotween.controller.terms import TORQUE_POLICIES, FaultPolicy, TorquePolicy, Units, unit_factors

from .backend import Backend
from .faults import FaultMonitor, FaultReport
from .stats import RunStats


class StopFlag:
    """A stop request, set by signal handlers or keys and read by the loop once per tick.

    Attributes:
        requested: a smooth stop was asked for.
        aborted: stop at once, without further motion.
    """

    def __init__(self) -> None:
        self.requested = False
        self.aborted = False

    def request(self) -> None:
        """Ask for a smooth stop."""
        self.requested = True

    def abort(self) -> None:
        """Stop at once (hold the last command)."""
        self.requested = True
        self.aborted = True


@contextmanager
def stop_on_signals(flag: StopFlag, signals=(signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """While active, the first of ``signals`` requests a smooth stop and the next one aborts.

    The previous handlers are restored on exit. Outside the main thread (where Python cannot install
    handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if flag.requested:
            flag.abort()
        else:
            flag.request()

    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


class _Player(Protocol):
    @property
    def done(self) -> bool: ...

    def start(self, measured: np.ndarray) -> None: ...
    def step(self, dt: float) -> np.ndarray: ...
    def stop(self) -> None: ...


class _Safety(Protocol):
    def reset(self, position: np.ndarray) -> None: ...
    def apply(self, desired: np.ndarray, dt: float) -> np.ndarray: ...
    def stopping_point(self) -> np.ndarray: ...

    @property
    def settled(self) -> bool: ...


class _Lead(Protocol):
    horizon: int
    window: int

    def reset(self, position: np.ndarray) -> None: ...
    def skip(self, target: np.ndarray) -> None: ...
    def step(self, target: np.ndarray, dt: float) -> np.ndarray: ...

    @property
    def target(self) -> np.ndarray: ...

    @property
    def settled(self) -> bool: ...


class _Telemetry(Protocol):
    def write(self, time: float, lateness: float, target: np.ndarray, cmd: np.ndarray, meas: np.ndarray,
              faults: str = "") -> None: ...
    def close(self) -> None: ...


def run(backend: Backend, player: _Player, safety: _Safety, rate_hz: float, *,
        telemetry: _Telemetry | None = None, on_tick: Callable[[RunStats], None] | None = None,
        stop_requested: StopFlag | None = None, torque: TorquePolicy = "hold",
        units: Units = "deg", handle_signals: bool = True, late_tolerance: float | None = None,
        ui_interval: float = 0.1, expected_ticks: int = 4096,
        faults: Mapping[str, FaultPolicy] | None = None,
        on_fault: Callable[[FaultReport], None] | None = None, lead: _Lead | None = None) -> RunStats:
    """Play ``player`` on an opened ``backend`` until it is done or stopped.

    Args:
        backend: the robot; its clock schedules the ticks.
        player: produces the desired positions (n,) SI per tick; ``start(measured)`` is called first.
        safety: clamps each desired position to the limits; ``apply(desired, dt) -> cmd``; restarted with
            ``reset(measured)`` from the pose latched at torque-on, as the player is.
        rate_hz: control rate (ticks per second of the backend's clock).
        telemetry: receives one row per tick; closed (flushed) when the run ends, crash included.
        on_tick: UI callback, given the stats at most every ``ui_interval`` seconds of wall time,
            after a tick's backend writes (outside the timed part).
        stop_requested: a flag the caller (keys, UI) can set; a fresh one if None.
        torque: ``hold`` or ``relax`` once the player is done (an abort always holds).
        units: the config's units, for the statistics' tracking errors.
        handle_signals: install the SIGINT/SIGTERM handlers of :func:`stop_on_signals`.
        late_tolerance: a tick later than this (s) is late; default a fifth of a period.
        expected_ticks: a hint for the size of the statistics' lateness buffer.
        faults: fault name -> policy (see :mod:`.faults`); the defaults for names not given.
        on_fault: called with each new fault report (after the tick's backend writes).
        lead: lag compensation (see :mod:`.lead`); None sends each tick's target as its command.

    Returns:
        the run's statistics; ``interrupted`` is set if a stop was requested, ``aborted`` if aborted,
        ``failure`` if a fault ended the run, ``faults`` lists every fault seen.

    Raises:
        BackendError: from the backend, after closing the telemetry.
    """
    if torque not in TORQUE_POLICIES:
        raise ValueError(f"torque policy must be one of {TORQUE_POLICIES}, got {torque!r}")
    flag = StopFlag() if stop_requested is None else stop_requested
    period = 1.0 / float(rate_hz)
    joints = backend.joints
    to_units, unit_names = unit_factors([j.kind for j in joints], units)
    stats = RunStats([j.name for j in joints], rate_hz, to_units, unit_names,
                     period / 5 if late_tolerance is None else late_tolerance, expected_ticks)
    monitor = FaultMonitor([j.label() for j in joints], faults, on_fault)
    with stop_on_signals(flag) if handle_signals else nullcontext():   # also while telemetry is flushed
        try:
            state = backend.read_state()
            backend.write_goals(state.position)     # latch the current pose: enabling torque won't move
            backend.set_torque(True)
            player.start(state.position)
            safety.reset(state.position)
            if lead is not None:
                lead.reset(state.position)
            gc.freeze()     # garbage collections during the loop skip everything allocated before it
            try:
                _loop(backend, player, safety, period, stats, telemetry, on_tick, flag, ui_interval, monitor,
                      lead)
            finally:
                gc.unfreeze()
                stats.faults = list(monitor.reports)
                stats.failure = monitor.ending
                stats.stale_readings = monitor.stale_readings
            stats.interrupted = flag.requested and monitor.ending is None
            stats.aborted = flag.aborted
            if torque == "relax" and not flag.aborted:
                backend.set_torque(False)
        finally:
            if telemetry is not None:
                telemetry.close()
    return stats


SETTLE_TICKS = 10_000
"""After the player is done, ticks the loop goes on for while the safety filter still brakes onto the last
pose (a motion that ends moving); it lands exactly, long before this bound."""


def _loop(backend, player, safety, period, stats, telemetry, on_tick, flag, ui_interval, monitor,
                      lead) -> None:
    """Ticks on absolute deadlines until the player is done or the flag aborts."""
    clock = backend.clock
    t0 = previous = clock.now()
    k = 1
    k_last = 0                                      # the deadline index of the previous tick
    stopping = False
    next_ui = time.perf_counter() + ui_interval
    settle = None                                   # ticks left for the command to come to rest
    hold: np.ndarray | None = None                  # the braking point, once a fault says hold
    while True:
        if player.done or hold is not None:         # the filter still brakes onto the last pose
            if safety.settled and (lead is None or lead.settled):
                break
            settle = SETTLE_TICKS if settle is None else settle - 1
            if settle < 0:
                break
        deadline = t0 + k * period
        clock.sleep_until(deadline)
        now = clock.now()
        lateness = now - deadline
        # The time the pipeline advances: as measured, or with a lead the deadlines passed since the last tick
        # (the lead's kernels are built on that grid).
        dt = now - previous if lead is None else (k - k_last) * period
        k_last = k
        if lateness >= period:                      # overslept whole periods: skip them, never bunch
            k_next = int((now - t0) / period) + 1
            stats.skip(max(0, k_next - k - 1))
            k = max(k + 1, k_next)
        else:
            k += 1
        if flag.requested:
            if flag.aborted:
                break
            if not stopping:
                player.stop()
                stopping = True
        action = _tick(backend, player, safety, telemetry, stats, monitor, now - t0, dt, lateness, hold, lead)
        previous = now
        if action != "warn":
            if action == "abort":
                flag.abort()
                break
            if action == "hold" and hold is None:
                hold = safety.stopping_point()
            flag.request()
        if on_tick is not None and time.perf_counter() >= next_ui:
            on_tick(stats)
            next_ui = time.perf_counter() + ui_interval


def _tick(backend, player, safety, telemetry, stats, monitor, t, dt, lateness, hold, lead) -> FaultPolicy:
    """One control tick: step, filter, lead, measure, command, record; returns the fault policy's action.

    The command is computed before the reading: it does not depend on it (the servos close the position loop;
    a fault's action takes effect from the next tick on, as ``hold`` and a stop always did), and on a bus the
    computing then happens while the last tick's goals are still on the wire, so only the reading's decoding
    stands between a reply coming in and the goals going out."""
    if lead is None:
        desired = player.step(dt) if hold is None else hold
        target = cmd = safety.apply(desired, dt)
    else:
        cmd = _led(player, safety, lead, hold, dt, 1.0 / stats.rate_hz)
        target = lead.target
    state = backend.read_state()
    measured = state.position
    action: FaultPolicy = "warn"
    faults = ""
    if state.faults or state.stale is not None:     # the rare path: something is wrong
        action = monitor.observe(state, t)
        faults = _fault_text(state, stats.joints)
        if action == "abort":                       # nothing more is sent
            return action
    backend.write_goals(cmd)
    stats.record(t, lateness, target, measured)
    if telemetry is not None:
        telemetry.write(t, lateness, target, cmd, measured, faults)
    return action


def _led(player, safety, lead, hold, dt: float, period: float) -> np.ndarray:
    """Advance player and filter by the ``dt / period`` deadlines since the last tick (one normally; more after
    overslept ones), each target into the lead's window, and return the led command. Deadlines beyond the
    window are covered by one longer first step."""
    steps = max(1, round(dt / period))
    if steps == 1:                                  # the usual tick
        return lead.step(safety.apply(player.step(period) if hold is None else hold, period), dt)
    n = min(steps, lead.window)
    first = (steps - n + 1) * period
    for i in range(n):
        h = first if i == 0 else period
        target = safety.apply(player.step(h) if hold is None else hold, h)
        if i < n - 1:
            lead.skip(target)
    return lead.step(target, dt)


def _fault_text(state, names) -> str:
    """The telemetry's ``faults`` cell: ``joint:fault`` entries joined by spaces (empty when all is well)."""
    parts = [f"{names[j]}:stale" for j in (state.stale.nonzero()[0] if state.stale is not None else ())]
    parts += [f"{names[f.joint]}:{f.name}" for f in state.faults]
    return " ".join(parts)
