"""The fixed-rate control loop: Player → SafetyFilter → Lead → Backend, on absolute deadlines.

One tick is a short function of explicit values (in the manner of Ruckig's per-cycle input and output):
:class:`TickInput` (the tick's time, the time the pipeline advances, its lateness) goes in, the
:class:`Pipeline` computes the command, the backend is read and written (the only I/O), and a
:class:`TickOutput` (target, command, the reading, the fault policy's action) comes out.

Timing: tick k is due at ``t0 + k / rate`` on the backend's clock (absolute deadlines, so sleep errors
never accumulate into drift). A tick that wakes more than one period after its deadline runs once, the
deadlines it overslept are counted as late and skipped, and the loop continues at the next deadline
still ahead — late ticks are never bunched to catch up (:class:`Deadlines`).

Stopping: a :class:`StopFlag` set by the caller (keys, a signal handler the command line installs, a
playback handle) asks the player for a smooth stop and the loop runs until the robot is at rest; an abort
ends at once: no further commands, torque stays on, the servos hold the last goal. When the player is done
the torque policy applies: ``hold`` (the default: torque stays on, holding the last command) or ``relax``
(torque off). The loop installs no signal handlers and changes no process-wide setting.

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

import math
from dataclasses import dataclass
from typing import Callable, Mapping, NamedTuple, Protocol

import numpy as np

from servotween.controller.terms import TORQUE_POLICIES, FaultPolicy, TorquePolicy, Units, unit_factors

from .backend import Backend, Clock, RobotState
from .faults import FaultMonitor, FaultReport
from .stats import RunStats


class StopFlag:
    """A stop request, set by signal handlers, keys or a playback handle, and read by the loop once per tick.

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

    def escalate(self) -> None:
        """The first call asks for a smooth stop, the next one aborts (what Ctrl-C does)."""
        if self.requested:
            self.abort()
        else:
            self.request()


class PlayerLike(Protocol):
    """What the loop needs of a :class:`~.player.Player`."""

    @property
    def done(self) -> bool: ...

    def start(self, measured: np.ndarray) -> None: ...
    def step(self, dt: float) -> np.ndarray: ...
    def stop(self) -> None: ...


class FilterLike(Protocol):
    """What the loop needs of a :class:`~.safety.SafetyFilter`."""

    def reset(self, position: np.ndarray) -> None: ...
    def apply(self, desired: np.ndarray, dt: float) -> np.ndarray: ...
    def stopping_point(self) -> np.ndarray: ...

    @property
    def settled(self) -> bool: ...


class LeadLike(Protocol):
    """What the loop needs of a :class:`~.lead.Lead`."""

    horizon: int

    @property
    def window(self) -> int: ...

    def reset(self, position: np.ndarray) -> None: ...
    def skip(self, target: np.ndarray) -> None: ...
    def step(self, target: np.ndarray, dt: float) -> np.ndarray: ...

    @property
    def target(self) -> np.ndarray: ...

    @property
    def settled(self) -> bool: ...


class TelemetrySink(Protocol):
    """Receives one row per tick (SI); closed when the run ends, a crash included."""

    def write(self, time: float, lateness: float, target: np.ndarray, cmd: np.ndarray, meas: np.ndarray,
              faults: str = "") -> None: ...
    def close(self) -> None: ...


@dataclass(frozen=True)
class LoopSettings:
    """How the loop runs.

    Attributes:
        rate_hz: control rate (ticks per second of the backend's clock).
        torque: ``hold`` or ``relax`` once the player is done (an abort always holds).
        units: the config's units, for the statistics' tracking errors.
        late_tolerance: a tick later than this (s) is late; None: a fifth of a period.
        ui_interval: how often ``on_tick`` is called, in s of the backend's clock (a lock-step simulation's time:
            as often in the robot's time whether it runs in real time or faster).
        expected_ticks: a hint for the size of the statistics' lateness buffer.
        faults: fault name -> policy (see :mod:`.faults`); the defaults for names not given.
    """

    rate_hz: float
    torque: TorquePolicy = "hold"
    units: Units = "deg"
    late_tolerance: float | None = None
    ui_interval: float = 0.1
    expected_ticks: int = 4096
    faults: Mapping[str, FaultPolicy] | None = None

    def __post_init__(self) -> None:
        if self.torque not in TORQUE_POLICIES:
            raise ValueError(f"torque policy must be one of {TORQUE_POLICIES}, got {self.torque!r}")
        if not self.rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz!r}")

    @property
    def period(self) -> float:
        return 1.0 / float(self.rate_hz)


class TickInput(NamedTuple):
    """What a tick starts from.

    Attributes:
        time: the backend clock's time since the run started (s).
        dt: how far the pipeline advances this tick (s): the measured time since the last tick, or with a
            lead the deadlines passed since then (the control grid).
        lateness: how long after its deadline the tick started (s).
    """

    time: float
    dt: float
    lateness: float


class TickOutput(NamedTuple):
    """What a tick did.

    Attributes:
        target: where the animation (after the safety filter) says the joints are due this tick, (n,) SI.
        command: the goals written, (n,) SI (the target led by the lag compensation), or None when the fault
            policy aborted before writing.
        state: the reading taken this tick.
        action: the fault policy's verdict on the reading (``warn`` when all is well).
        faults: the telemetry's ``faults`` cell (``joint:fault`` entries; empty when all is well).
    """

    target: np.ndarray
    command: np.ndarray | None
    state: RobotState
    action: FaultPolicy
    faults: str = ""


class Pipeline:
    """From the time a tick advances to the command it sends: player → safety filter → lead.

    Args:
        player: produces the desired positions (n,) SI per tick.
        safety: clamps each desired position to the limits.
        lead: lag compensation (see :mod:`.lead`); None sends each tick's target as its command.
    """

    def __init__(self, player: PlayerLike, safety: FilterLike, lead: LeadLike | None = None):
        self.player, self.safety, self.lead = player, safety, lead
        self.hold: np.ndarray | None = None
        """Where every joint brakes to once a fault says ``hold`` (None: playing)."""

    def start(self, measured: np.ndarray) -> None:
        """Begin from the pose latched at torque-on, (n,) SI."""
        self.player.start(measured)
        self.safety.reset(measured)
        if self.lead is not None:
            self.lead.reset(measured)
        self.hold = None

    def brake(self) -> None:
        """Hold: brake every joint where it is as hard as its acceleration limit allows."""
        if self.hold is None:
            self.hold = self.safety.stopping_point()

    @property
    def settled(self) -> bool:
        """Nothing will move any more: the player is done (or holding) and the filter and lead are at rest."""
        return ((self.player.done or self.hold is not None) and self.safety.settled
                and (self.lead is None or self.lead.settled))

    def command(self, dt: float, period: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance by ``dt`` s; returns (target, command), (n,) SI each (views: copy to keep them)."""
        lead, hold = self.lead, self.hold
        if lead is None:
            target = self.safety.apply(self.player.step(dt) if hold is None else hold, dt)
            return target, target
        if dt == period:                            # the usual tick (dt is a whole number of periods)
            cmd = lead.step(self.safety.apply(self.player.step(period) if hold is None else hold, period), dt)
            return lead.target, cmd
        player, safety = self.player, self.safety
        steps = max(1, round(dt / period))
        # Overslept deadlines: each one's target enters the lead's window; those beyond it are covered by one
        # longer first step.
        n = min(steps, lead.window)
        first = (steps - n + 1) * period
        for i in range(n):
            h = first if i == 0 else period
            target = safety.apply(player.step(h) if hold is None else hold, h)
            if i < n - 1:
                lead.skip(target)
        cmd = lead.step(target, dt)
        return lead.target, cmd


def tick(backend: Backend, pipeline: Pipeline, monitor: FaultMonitor, names: tuple[str, ...],
         inp: TickInput, period: float) -> TickOutput:
    """One control tick: compute the command, read, judge the reading, write.

    The command is computed before the reading: it does not depend on it (the servos close the position loop;
    a fault's action takes effect from the next tick on), and on a bus the computing then happens while the
    last tick's goals are still on the wire, so only the reading's decoding stands between a reply coming in
    and the goals going out. An ``abort`` writes nothing."""
    target, cmd = pipeline.command(inp.dt, period)
    state = backend.read_state()
    if not state.faults and state.stale is None:        # the usual tick
        backend.write_goals(cmd)
        return TickOutput(target, cmd, state, "warn")
    action = monitor.observe(state, inp.time)
    faults = _fault_text(state, names)
    if action == "abort":                               # nothing more is sent
        return TickOutput(target, None, state, action, faults)
    backend.write_goals(cmd)
    return TickOutput(target, cmd, state, action, faults)


class Deadlines:
    """Absolute deadlines ``t0 + k·period`` on a clock; overslept ones are counted and skipped, never bunched.

    Args:
        clock: the backend's clock.
        period: s between deadlines.
        on_grid: the pipeline advances by the deadlines passed (with a lead) rather than the time measured.
    """

    def __init__(self, clock: Clock, period: float, on_grid: bool):
        self.clock, self.period, self.on_grid = clock, period, on_grid
        self.t0 = self.previous = clock.now()
        self.k = 1                      # the next deadline's index
        self.k_last = 0                 # the deadline index of the previous tick
        self.skipped = 0                # deadlines overslept and skipped (the last call's)

    def wait(self) -> TickInput:
        """Sleep until the next deadline; the tick's input."""
        period, k, clock = self.period, self.k, self.clock
        deadline = self.t0 + k * period
        clock.sleep_until(deadline)
        now = clock.now()
        lateness = now - deadline
        dt = (k - self.k_last) * period if self.on_grid else now - self.previous
        self.k_last = k
        self.skipped = 0
        if lateness >= period:                      # overslept whole periods: skip them, never bunch
            k_next = int((now - self.t0) / period) + 1
            self.skipped = max(0, k_next - k - 1)
            self.k = max(k + 1, k_next)
        else:
            self.k = k + 1
        self.previous = now
        return TickInput(now - self.t0, dt, lateness)


SETTLE_TICKS = 10_000
"""After the player is done, ticks the loop goes on for while the safety filter still brakes onto the last
pose (a motion that ends moving); it lands exactly, long before this bound."""


def run(backend: Backend, pipeline: Pipeline, settings: LoopSettings, *, stop: StopFlag | None = None,
        telemetry: TelemetrySink | None = None, on_tick: Callable[[RunStats], None] | None = None,
        on_fault: Callable[[FaultReport], None] | None = None) -> RunStats:
    """Play ``pipeline`` on an opened ``backend`` until it is done or stopped.

    Args:
        backend: the robot; its clock schedules the ticks.
        pipeline: the player, safety filter and lead; started from the pose latched at torque-on.
        settings: the rate, the torque policy and the rest of :class:`LoopSettings`.
        stop: a flag the caller (keys, signals, a handle) can set; a fresh one if None.
        telemetry: receives one row per tick; closed (flushed) when the run ends, crash included.
        on_tick: called between ticks with the stats, every ``settings.ui_interval`` s of the backend's clock
            (after a tick's backend writes: outside the timed part). The caller's between-tick work (keys, a
            display, live tuning, a handle's commands) goes here.
        on_fault: called with each new fault report (after the tick's backend writes).

    Returns:
        the run's statistics; ``interrupted`` is set if a stop was requested, ``aborted`` if aborted,
        ``failure`` if a fault ended the run, ``faults`` lists every fault seen.

    Raises:
        BackendError: from the backend, after closing the telemetry.
    """
    flag = StopFlag() if stop is None else stop
    joints = backend.joints
    to_units, unit_names = unit_factors([j.kind for j in joints], settings.units)
    period = settings.period
    stats = RunStats([j.name for j in joints], settings.rate_hz, to_units, unit_names,
                     period / 5 if settings.late_tolerance is None else settings.late_tolerance,
                     settings.expected_ticks)
    monitor = FaultMonitor([j.label() for j in joints], settings.faults, on_fault)
    try:
        state = backend.read_state()
        backend.write_goals(state.position)     # latch the current pose: enabling torque won't move
        backend.set_torque(True)
        pipeline.start(state.position)
        try:
            _loop(backend, pipeline, settings, flag, _Sinks(stats, monitor, telemetry, on_tick))
        finally:
            stats.faults = list(monitor.reports)
            stats.failure = monitor.ending
            stats.stale_readings = monitor.stale_readings
        stats.interrupted = flag.requested and monitor.ending is None
        stats.aborted = flag.aborted
        if settings.torque == "relax" and not flag.aborted:
            backend.set_torque(False)
    finally:
        if telemetry is not None:
            telemetry.close()
    return stats


@dataclass
class _Sinks:
    """Where a tick's results go: the statistics, the fault monitor, the telemetry and the UI callback."""

    stats: RunStats
    monitor: FaultMonitor
    telemetry: TelemetrySink | None
    on_tick: Callable[[RunStats], None] | None


def _loop(backend: Backend, pipeline: Pipeline, settings: LoopSettings, flag: StopFlag, sinks: _Sinks) -> None:
    """Ticks on absolute deadlines until the pipeline has settled or the flag aborts."""
    period = settings.period
    deadlines = Deadlines(backend.clock, period, on_grid=pipeline.lead is not None)
    stats, telemetry, on_tick, monitor = sinks.stats, sinks.telemetry, sinks.on_tick, sinks.monitor
    names = stats.joints
    wait, record, player = deadlines.wait, stats.record, pipeline.player
    write = telemetry.write if telemetry is not None else None
    stopping = False
    next_ui = -math.inf                             # on the backend's clock: the first tick calls on_tick
    settle: int | None = None                       # ticks left for the command to come to rest
    while True:
        if player.done or pipeline.hold is not None:    # the filter still brakes onto the last pose
            if pipeline.settled:
                break
            settle = SETTLE_TICKS if settle is None else settle - 1
            if settle < 0:
                break
        inp = wait()
        if deadlines.skipped:
            stats.skip(deadlines.skipped)
        if flag.requested:
            if flag.aborted:
                break
            if not stopping:
                player.stop()
                stopping = True
        out = tick(backend, pipeline, monitor, names, inp, period)
        if out.command is not None:
            record(inp.time, inp.lateness, out.target, out.state.position)
            if write is not None:
                write(inp.time, inp.lateness, out.target, out.command, out.state.position, out.faults)
        if out.action != "warn":
            if out.action == "abort":
                flag.abort()
                break
            if out.action == "hold":
                pipeline.brake()
            flag.request()
        if on_tick is not None and inp.time >= next_ui:
            on_tick(stats)
            next_ui = inp.time + settings.ui_interval


def _fault_text(state: RobotState, names: tuple[str, ...]) -> str:
    """The telemetry's ``faults`` cell: ``joint:fault`` entries joined by spaces (empty when all is well)."""
    parts = [f"{names[j]}:stale" for j in (state.stale.nonzero()[0] if state.stale is not None else ())]
    parts += [f"{names[f.joint]}:{f.name}" for f in state.faults]
    return " ".join(parts)
