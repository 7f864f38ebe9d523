"""One playback on a session's open robot: the player, the safety filter, the lag compensation, live tuning and
telemetry, wired to the control loop; and what the run did (:class:`RunResult`).

:class:`Run` is made, and validated, in the caller's thread; :meth:`Run.execute` runs the control loop (in the
caller's thread for :meth:`Session.play <.session.Session.play>`, in a thread of its own for
:meth:`Session.start <.session.Session.start>`). Between two ticks (every :data:`UI_INTERVAL` s) the loop
applies the playback handle's controls, a viewer's stop request, live tuning's new versions and the limit
warnings, then calls the caller's ``on_tick``: nothing of that runs inside a tick.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO, Callable, Protocol

import numpy as np

from servotween.controller.document.animation import Animation
from servotween.controller.document.config import RobotConfig
from servotween.controller.document.motion import Motion
from servotween.controller.engine.backend import Backend
from servotween.controller.engine.faults import FaultReport
from servotween.controller.engine.lead import Lead
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import Phase, Player
from servotween.controller.engine.runner import LoopSettings, Pipeline, StopFlag
from servotween.controller.engine.runner import run as run_loop
from servotween.controller.engine.safety import LimitEvent, SafetyFilter
from servotween.controller.engine.stats import RunStats
from servotween.controller.engine.telemetry import TelemetryWriter
from servotween.controller.errors import EXIT_HARDWARE, EXIT_INTERRUPTED, EXIT_OK
from servotween.controller.terms import TorquePolicy, to_si, unit_factors

from .backends import Robot
from .check import TIME_BASE, CheckReport
from .messages import Messages
from .playback import Playback
from .telemetry import TelemetryLog, Tee

if TYPE_CHECKING:
    from .tuning import Check, LiveSession

UI_INTERVAL = 0.02
"""How often (s of the robot's clock: a lock-step simulation's time) the loop does its between-tick work: a handle's
control takes effect within this."""


@dataclass(frozen=True)
class RunResult:
    """What a playback did.

    Attributes:
        outcome: ``done`` (played to the end), ``stopped`` (a stop request ramped it to rest), ``aborted`` (stopped
            at once, holding the last goal) or ``fault`` (a fault policy ended it: see ``failure``).
        stats: the run's tick timing and tracking error (see :class:`~servotween.controller.engine.stats.RunStats`).
        telemetry: one entry per tick as columns: ``time`` (s since the run started), ``late_ms``, and per joint
            ``<joint>.target``, ``<joint>.cmd``, ``<joint>.meas`` (the config's units), ``faults`` (strings).
        failure: the fault report that ended the run, or None.
        video_frames: frames of the session's video so far (None without a video).
    """

    outcome: str
    stats: RunStats
    telemetry: dict[str, np.ndarray]
    failure: FaultReport | None = None
    video_frames: int | None = None

    @property
    def exit_code(self) -> int:
        """What the command line exits with: 0 done, 3 a fault, 130 stopped or aborted."""
        return {"done": EXIT_OK, "fault": EXIT_HARDWARE}.get(self.outcome, EXIT_INTERRUPTED)

    @property
    def faults(self) -> list[FaultReport]:
        """Every fault seen, in order."""
        return list(self.stats.faults)


@dataclass(frozen=True)
class Plan:
    """What a run plays and how, checked before anything moves (:func:`~.session.prepare`).

    Attributes:
        report: the check of what is played (its ``anim`` and ``motion``: retimed, or a section's), on the
            robot config it was made for (``report.config``).
        loops: passes to play (0: until stopped); ``speed`` the playback speed.
        section: the part of the animation played as asked ((from, to), animation time, s; None ends: the first /
            last key), None for all of it.
        feasibility: what a playback beyond the limits does (``refuse``, ``retime``, ``clamp``): its live edits
            are held to the same rule.
    """

    report: CheckReport
    loops: int = 1
    speed: float = 1.0
    section: tuple[float | None, float | None] | None = None
    feasibility: str = "refuse"

    @property
    def anim(self) -> Animation:
        """The animation played (retimed, with ``retime``)."""
        return self.report.anim

    @property
    def motion(self) -> Motion:
        """The motion played (a section's, with one)."""
        return self.report.motion


@dataclass(frozen=True)
class Extras:
    """What a run does beside playing.

    Attributes:
        telemetry: where the telemetry CSV is written (an open binary file, closed with the run), or None.
        live: tune the run live: watch the robot config (unless bundled) and ``watched``, the animation file
            (None: an animation that is not an animation file, a glTF scene read through its map).
        check: what a new version of the animation must pass (with live tuning).
        on_tick: called between ticks with the run's handle (the display, keys), in the loop's thread.
    """

    telemetry: BinaryIO | None = None
    live: bool = False
    watched: str | Path | None = None
    check: Check | None = None
    on_tick: Callable[[Playback], None] | None = None


class Connected(Protocol):
    """What a run needs of its session: an open robot and what was decided when it was connected."""

    config: RobotConfig
    robot: Robot
    rate_hz: float
    torque: TorquePolicy
    messages: Messages
    config_watched: bool

    @property
    def limits(self) -> JointLimits: ...

    @property
    def backend(self) -> Backend: ...

    def make_lead(self) -> Lead | None: ...
    def video_frames(self) -> int | None: ...


class Run:
    """One playback of ``plan`` on ``session``'s open robot (see the module docstring).

    Args:
        session: the connected session (its backend open, its limits and lead ready).
        plan: what to play.
        extras: telemetry, live tuning, the caller's between-tick callback.
    """

    def __init__(self, session: Connected, plan: Plan, extras: Extras):
        self.session, self.plan, self.extras = session, plan, extras
        backend = session.backend
        specs = list(backend.joints)
        self.specs = specs
        kinds = [s.kind for s in specs]
        names = [s.name for s in specs]
        config = session.config
        state = backend.read_state()
        self.hold = state.position
        bound = plan.motion.bind(names, to_si(kinds, plan.anim.units), state.position)
        limits = session.limits
        self.player = Player(bound, limits, loops=plan.loops, speed=plan.speed)
        self._pending: list[str] = []
        self._to_units = unit_factors(kinds, config.units)
        self.safety = SafetyFilter(limits, state.position, names=names, on_event=self._limit_event,
                                   min_dt=1.0 / session.rate_hz)
        self.lead: Lead | None = session.make_lead()
        self.stop = StopFlag()
        self.playback = Playback(self.player, self.stop, plan.loops)
        self.log = TelemetryLog(specs, config.units)
        self._csv = (TelemetryWriter(extras.telemetry, specs, config.units) if extras.telemetry is not None else None)
        self._live: LiveSession | None = None

    # ------------------------------------------------------------------------------ the loop's side
    def execute(self) -> RunResult:
        """Run the control loop until the playback is done or stopped; its result. The handle learns it too."""
        try:
            result = self._loop()
        except BaseException as e:
            self.playback.finish(None, e)
            raise
        self.playback.finish(result)
        return result

    def _loop(self) -> RunResult:
        session, plan, extras = self.session, self.plan, self.extras
        config = session.config
        if extras.live:
            from .tuning import Tuned, start_live     # the watcher and its edits: only when tuning live

            self._live = start_live(extras.watched, Tuned(self.player, self.safety, session.backend, tuple(self.specs),
                                                       self.hold, self.lead, session.robot.kind == "dynamixel"),
                                    config, extras.check or _as_is, session.messages,
                                    watch_config=session.config_watched)
        loops = plan.loops or 1
        expected = min(int(session.rate_hz * (plan.motion.duration / plan.speed + 2.0) * loops) + 16, 1 << 20)
        settings = LoopSettings(session.rate_hz, torque=session.torque, units=config.units, expected_ticks=expected,
                                faults=config.playback.faults, ui_interval=UI_INTERVAL)
        telemetry = Tee(self.log, self._csv) if self._csv is not None else self.log
        try:
            stats = run_loop(session.backend, Pipeline(self.player, self.safety, self.lead), settings,
                             stop=self.stop, telemetry=telemetry, on_tick=self._between_ticks,
                             on_fault=lambda r: self._pending.append(f"servotween: warning: {r.describe()}"))
            self._between_ticks(stats)
        finally:
            if self._live is not None:
                self._live.stop()
        outcome = ("fault" if stats.failure is not None else "aborted" if stats.aborted
                   else "stopped" if stats.interrupted else "done")
        return RunResult(outcome, stats, self.log.columns(), stats.failure, session.video_frames())

    def _between_ticks(self, stats: RunStats) -> None:
        self.playback.between_ticks(stats.ticks, stats.late_ticks, self.log.latest())
        if self.session.robot.stop_requested():          # a viewer window closed
            self.stop.request()
        if self._live is not None:
            self._live.poll()
        while self._pending:
            self.session.messages.warn(self._pending.pop(0))
        if self.extras.on_tick is not None:
            self.extras.on_tick(self.playback)

    def _limit_event(self, event: LimitEvent) -> None:
        """The safety filter limited a command: one warning line, at the animation time the player is at."""
        self._pending.append(limit_warning(event, self.player, self._to_units, float(self.plan.motion.span[0])))

    # ------------------------------------------------------------------------------ for the stamp
    def clock_text(self) -> str:
        """What a video's ``stamp`` draws: ``t = 1.25 s`` (animation time), or the phase where there is none."""
        at = self.player.animation_time
        return f"t = {at:.2f} s" if at is not None else str(self.player.phase.value)


def limit_warning(event: LimitEvent, player: Player, units: tuple[np.ndarray, tuple[str, ...]],
                  start: float) -> str:
    """One warning line for a safety filter's event, in the config's units, at the animation time the player is
    at (``start``: the animation time playing starts at, the first key or the section's start)."""
    at, phase = player.animation_time, player.phase
    j = event.joint
    if at is not None:
        when = f"at t = {at:.2f} s ({TIME_BASE})"
    elif phase is Phase.BLEND_IN:
        when = f"during the blend-in, before t = {start:g} s ({TIME_BASE})"
    elif phase is Phase.SEEKING:
        when = f"while seeking ({TIME_BASE})"
    else:
        when = f"in a loop join ({TIME_BASE}: between the last key and the first)"
    return "servotween: warning: " + event.describe(units[0][j], units[1][j], when)


def _as_is(anim: Animation, motion: Motion, config: object) -> tuple[Animation, Motion]:
    return anim, motion

