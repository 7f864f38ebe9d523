"""A connected robot and the playbacks on it: :func:`connect` opens a robot config's backend and returns a
:class:`Session`, which checks, plays and moves, one run at a time.

What connecting does, in order: the robot is made from its config (a simulated robot, or Dynamixel servos
on a port), the MJCF twin the lag compensation needs is loaded (before a bus is open, so the bus never waits on
it), the backend is opened (a servo's own limits are known from then on and tighten the config's), and the
config's servo ``gains`` are written. Each run then starts from where the robot is: the measured pose is
latched as the goal before torque comes on, so nothing jumps.

Before anything moves a playback is checked exactly as ``check`` checks it (:mod:`.check`), at its speed, loop
count and section: beyond a limit it is refused (:class:`Infeasible`, which carries the report) unless
``feasibility`` is ``retime`` (velocity, acceleration and torque excesses: played slowed where needed, as
``check --fix`` writes it) or ``clamp`` (anything: played through the safety filter, which limits every
command). A run in progress is controlled through its :class:`~.playback.Playback`.

The session changes no process-wide setting (signal handlers, the garbage collector, the interpreter's switch
interval, environment variables): the command line makes those it wants, and says so.
"""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO, Callable, Literal, Mapping, cast

from servotween.controller.document.animation import Animation, load_animation, parse_animation_text
from servotween.controller.document.bundled import bundled_robot_name
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import RobotConfig, copy_hint, describe_robot, load_robot_config, robot_arg
from servotween.controller.document.gltf import GLTF_SUFFIXES
from servotween.controller.document.motion import Motion
from servotween.controller.engine.backend import Backend, JointSpec, RobotState
from servotween.controller.engine.lead import Lead
from servotween.controller.engine.limits import JointLimits
from servotween.controller.errors import UserError
from servotween.controller.terms import TorquePolicy, unit_factors

from .backends import Connection, Robot, Video, apply_gains, config_errors, make_robot, make_twin
from .check import CheckReport, assess, section_of
from .messages import Messages
from .playback import Playback
from .robot import check_joints, joint_limits, lead_twin, make_lead

if TYPE_CHECKING:
    from servotween.sim.twin import Twin

    from .fix import Retimed
from .run import Extras, Plan, Run, RunResult

Feasibility = Literal["refuse", "retime", "clamp", "retime-clamp"]
"""What a playback beyond the robot's limits does: is refused, is played retimed, is played clamped, or is
retimed where retiming can fix it and clamped for the rest."""
FEASIBILITY = ("refuse", "retime", "clamp", "retime-clamp")


class Infeasible(Exception):
    """A playback was refused: it exceeds the robot's limits (``str``: the report's summary line).

    Attributes:
        report: the check that refused it.
        retimed: the attempt to retime it (with ``feasibility="retime"``), or None.
    """

    def __init__(self, report: CheckReport, retimed: Retimed | None = None):
        super().__init__(report.summary())
        self.report, self.retimed = report, retimed


class Session:
    """A connected robot (made by :func:`connect`; a context manager that closes it).

    Attributes:
        config: the robot config (the caller's choices of torque policy, speed and lead already in it).
        joints: the driven joints' names, in command order.
        rate_hz: the control rate.
        messages: where the session's lines for people go.
        gains: the servo gains the config's ``gains`` wrote when connecting: per joint (P, I, D), None where it
            sets none; None when it sets some and the backend cannot change them (nothing written).
    """

    def __init__(self, config: RobotConfig, connection: Connection, messages: Messages):
        self.config, self.connection, self.messages = config, connection, messages
        self.rate_hz = float(connection.rate_hz or config.rate_hz)
        self.torque: TorquePolicy = config.playback.torque
        self.config_watched = bundled_robot_name(config.source) is None
        """Live tuning watches the robot config (a bundled one is a read-only template: not watched)."""
        self._run: Run | None = None
        self._busy = threading.Lock()
        self.robot: Robot = make_robot(config, connection, messages.warn, stamp=self._stamp)
        self._lead_twin = lead_twin(config, self.robot.kind)        # loaded before a bus is open
        self._check_twin: Twin | None = None
        self._checked_twin = False
        backend = self.robot.backend
        try:
            with config_errors(config):
                backend.open()
            self.specs: list[JointSpec] = list(backend.joints)       # final once the backend is open
            self.joints = [s.name for s in self.specs]
            self.gains = apply_gains(config, backend, messages.warn)  # before the lead, which models them
        except BaseException:
            backend.close()
            raise
        self._limits: JointLimits | None = None

    @property
    def limits(self) -> JointLimits:
        """The limits every command keeps (SI, command order): the config's, tightened by the robot's own.

        Raises:
            UserError: the config's position limits miss the robot's own range (at their line).
        """
        if self._limits is None:
            self._limits = joint_limits(self.config, self.specs)
            self._say_unled()
        return self._limits

    @property
    def backend(self) -> Backend:
        """The open robot (driven by one run at a time)."""
        return self.robot.backend

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop a playback still under way (smoothly), then release the robot (a video is complete once closed).
        Safe to call twice."""
        run = self._run
        if run is not None and not run.playback.done:
            run.playback.stop()
            try:
                run.playback.wait()
            except Exception:    # noqa: BLE001 - closing anyway; the run's own caller sees its error
                pass
        self.backend.close()

    # ------------------------------------------------------------------------------------- checking
    def check(self, animation: Animation | str | Path, *, speed: float | None = None, loops: int = 1,
              section: tuple[float | None, float | None] | None = None) -> CheckReport:
        """Every limit playing ``animation`` on this robot would exceed, as :meth:`play` would play it (the
        robot's MJCF twin, loaded once per session, gives the torque).

        Raises:
            UserError: a bad file, a joint the robot does not have, a section outside the animation.
        """
        return report(_animation(animation), self.config, speed, loops, section, self._twin())

    # ------------------------------------------------------------------------------------- playing
    def play(self, animation: Animation | str | Path | Plan, *, speed: float | None = None, loops: int = 1,
             section: tuple[float | None, float | None] | None = None, feasibility: Feasibility = "refuse",
             telemetry: str | Path | BinaryIO | None = None, live: bool = False,
             on_tick: Callable[[Playback], None] | None = None) -> RunResult:
        """Play ``animation`` (an :class:`Animation`, its file, or a :class:`~.run.Plan` that :func:`prepare` made
        for this robot: then ``speed``, ``loops``, ``section`` and ``feasibility`` are the plan's) and return what
        the run did; blocks.

        Args:
            speed: the playback speed (default: the config's ``playback.speed``).
            loops: how many times (0: until stopped).
            section: (from, to) in animation time (s; None for the first / last key): play that part only.
            feasibility: what happens beyond the robot's limits: ``refuse`` (raise :class:`Infeasible`),
                ``retime`` (play it slowed where velocity, acceleration or torque need it), ``clamp`` (play it
                through the safety filter), ``retime-clamp`` (retime what retiming can fix, clamp the rest).
            telemetry: also write the telemetry CSV there (a new file; an open binary file is closed after).
            live: watch the animation file (and the robot config, unless it is bundled) and tune the playback
                with each valid edit, smoothly (a bad edit is reported and ignored).
            on_tick: called between ticks (about every 20 ms) with the run's handle, in this thread.

        Raises:
            Infeasible: beyond the limits with ``feasibility="refuse"`` (nothing moved).
            UserError: a bad file, joint, section or argument (nothing moved).
            BackendError: the robot failed (after stopping what could be stopped).
        """
        plan = animation if isinstance(animation, Plan) else self.prepare(animation, speed, loops, section,
                                                                         feasibility)
        run = self._start(plan, telemetry, live, on_tick)
        try:
            return run.execute()
        finally:
            self._busy.release()

    def start(self, animation: Animation | str | Path | Plan, *, speed: float | None = None, loops: int = 1,
              section: tuple[float | None, float | None] | None = None, feasibility: Feasibility = "refuse",
              telemetry: str | Path | BinaryIO | None = None, live: bool = False,
              on_tick: Callable[[Playback], None] | None = None) -> Playback:
        """:meth:`play` without blocking: the control loop runs in a thread of its own, and the handle controls
        it (``pause``, ``resume``, ``seek``, ``set_speed``, ``stop``, ``wait``). Checked before it returns:
        the same errors as :meth:`play` are raised here."""
        plan = animation if isinstance(animation, Plan) else self.prepare(animation, speed, loops, section,
                                                                         feasibility)
        run = self._start(plan, telemetry, live, on_tick)

        def body() -> None:
            try:
                run.execute()
            except BaseException:     # noqa: BLE001 - the handle holds it; wait() raises it again
                pass
            finally:
                self._busy.release()

        thread = threading.Thread(target=body, name="servotween playback", daemon=True)
        run.playback._thread = thread
        thread.start()
        return run.playback

    def move_to(self, pose: Mapping[str, float], *, speed: float = 1.0) -> RunResult:
        """Move to ``pose`` (joint -> position in the config's units; joints left out stay where they are) and
        stop there at rest: a rest-to-rest move within 90 % of the limits (slower with ``speed`` < 1); blocks.

        Raises:
            UserError: a joint the robot does not drive, or a position that is not a number within its limits.
        """
        if not pose:
            raise UserError("move_to: an empty pose: name at least one joint and where it should go")
        names = self.joints
        to_units, unit = unit_factors([s.kind for s in self.specs], self.config.units)
        for joint, value in pose.items():
            if joint not in names:
                raise UserError(f"move_to: the robot has no joint {joint!r}; its joints are: {', '.join(names)}")
            i = names.index(joint)
            lo, hi = self.limits.lower[i] * to_units[i], self.limits.upper[i] * to_units[i]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and lo <= value <= hi):
                raise UserError(f"move_to: {joint} {value!r}: expected a number within its limits "
                                f"[{lo:.6g}, {hi:.6g}] {unit[i]}")
        text = json.dumps({"name": "move_to", "units": self.config.units,
                           "keyframes": [{"t": 0.0, "pose": {j: float(v) for j, v in pose.items()}}]})
        return self.play(parse_animation_text(text, "move_to.json"), speed=speed)

    def state(self) -> RobotState:
        """The robot's measured state now (SI); not while a playback runs."""
        if not self._busy.acquire(blocking=False):
            raise RuntimeError("state(): a playback is running (read its telemetry instead)")
        try:
            return self.backend.read_state()
        finally:
            self._busy.release()

    # ------------------------------------------------------------------------------------- the run
    def prepare(self, animation: Animation | str | Path, speed: float | None = None, loops: int = 1,
                section: tuple[float | None, float | None] | None = None,
                feasibility: Feasibility = "refuse") -> Plan:
        """:func:`prepare` on this session's robot (its twin loaded once)."""
        return prepare(animation, self.config, speed=speed, loops=loops, section=section, feasibility=feasibility,
                       messages=self.messages, twin=self._twin())

    def _twin(self) -> Twin | None:
        """The robot's MJCF twin for checks (loaded on first use, once per session; None without a model)."""
        if not self._checked_twin:
            self._check_twin, self._checked_twin = make_twin(self.config), True
        return self._check_twin

    def _start(self, plan: Plan, telemetry: str | Path | BinaryIO | None, live: bool,
               on_tick: Callable[[Playback], None] | None) -> Run:
        if plan.report.config is not self.config and plan.report.config != self.config:
            raise UserError("play: the plan was prepared for another robot config")
        watched = plan.report.anim.source if live else None
        if live and watched is not None and str(watched).lower().endswith(GLTF_SUFFIXES):
            self.messages.info("live tuning watches the robot config only: a glTF scene is not read again while "
                               "playing")
            watched = None
        config = self.config
        if live and watched is not None and not self.config_watched:
            robot = describe_robot(config.name, config.source)
            self.messages.info(f"live tuning: watching {plan.report.anim.file}; {robot} is a read-only template, not "
                               f"watched: to tune it live, {copy_hint(config.source)}")
        if not self._busy.acquire(blocking=False):
            raise RuntimeError("a playback is already running on this session")
        try:
            check = self._live_check(plan) if live else None
            extras = Extras(_telemetry_file(telemetry) if telemetry is not None else None, live, watched, check,
                            on_tick)
            run = Run(self, plan, extras)
        except BaseException:
            self._busy.release()
            raise
        self._run = run
        return run

    def _live_check(self, plan: Plan) -> Callable[[Animation, Motion, RobotConfig], tuple[Animation, Motion]]:
        """A new version of the animation plays under the same rules as the first: checked against the limits
        in force at the speed playing now, retimed or clamped as the plan says, else refused (UserError at the
        line). In the watching thread, with the start check's twin (nothing else uses it while playing)."""
        twin = plan.report.twin

        def check(anim: Animation, motion: Motion, config: RobotConfig) -> tuple[Animation, Motion]:
            check_joints(anim, config)
            span = _section(motion, plan.section, anim.file)     # a new version's own keys: its file
            run = self._run
            speed = run.player.target_speed if run is not None else plan.speed
            found = assess(anim, motion, config, loops=plan.loops, speed=speed, twin=twin, section=span)
            if found.ok or plan.feasibility == "clamp":
                return found.anim, found.motion
            if plan.feasibility in ("retime", "retime-clamp") and any(v.retimable for v in found.violations):
                from .fix import retime     # only when an edit needs retiming

                result = retime(found)
                if result.failure is None and (result.report.ok or plan.feasibility == "retime-clamp"):
                    return result.anim, result.motion
            if plan.feasibility == "retime-clamp":
                return found.anim, found.motion
            line, text = found.located()[0] if found.violations else (None, found.summary())
            raise UserError(f"{text} ({found.summary()}; --retime or --clamp would play it)", anim.file, line)

        return check

    def make_lead(self) -> Lead | None:
        """A run's lag compensation (fresh state), or None when no joint is led."""
        return make_lead(self.config, self.specs, self.limits, self.rate_hz, self.robot.kind, self._lead_twin,
                         self.robot.servos)[0]

    def _say_unled(self) -> None:
        """On hardware, the joints without a measured lag compensation: say once how to measure them."""
        _, unled = make_lead(self.config, self.specs, self.limits, self.rate_hz, self.robot.kind, self._lead_twin,
                             self.robot.servos)
        if unled:
            port = self.connection.port
            identify = f"servotween identify --robot {robot_arg(self.config.source)}" + (
                f" --port {port}" if port else "")
            self.messages.warn(f"servotween: note: no lag compensation for {', '.join(unled)}: measure it with "
                               f"`{identify}`")

    def video_frames(self) -> int | None:
        """Frames of the video recorded so far (None without one)."""
        return self.robot.video_frames() if self.robot.video_frames is not None else None

    def _stamp(self, sim_time: float) -> str:
        """A video frame's stamp: where the playback is, in animation time."""
        run = self._run
        return run.clock_text() if run is not None else ""


def connect(robot: RobotConfig | str | Path = "arm", *, fast: bool = False, port: str | None = None,
            rate_hz: float | None = None, viewer: bool = False, video: Video | str | Path | None = None,
            messages: Messages | None = None) -> Session:
    """Open a robot and return its :class:`Session` (a context manager: ``with connect("arm") as s: ...``).

    Args:
        robot: a robot config, its file, or a bundled robot's name (``arm``, ``head``).
        fast: a simulated robot runs in lock-step, as fast as it can (else in real time).
        port: play on the Dynamixel servos at this serial port or pyserial URL (over ``dynamixel.port``; with a
            simulated robot's config: its real twin).
        rate_hz: the control rate (default: the config's ``rate_hz``).
        viewer: a simulated robot opens MuJoCo's window (closing it stops a playback smoothly).
        video: a simulated robot records a video (``.gif`` or ``.mp4``; a :class:`Video` for size, camera,
            stamp). The file must not exist. Rendering needs an offscreen OpenGL: on a machine without a display
            export ``MUJOCO_GL=egl`` (or ``osmesa``) before MuJoCo is imported.
        messages: where the session's lines for people go (default: standard error).

    Raises:
        UserError: a bad config, a robot that is not as the config says, bad arguments.
        BackendError: the robot does not answer (a servo silent at start-up, a port that fails).
    """
    config = robot if isinstance(robot, RobotConfig) else load_robot(robot)
    if isinstance(video, (str, Path)):
        video = Video(str(video))
    if video is not None:
        from servotween.controller.output import claim_output

        claim_output(video.path, video.overwrite, "video")
    return Session(config, Connection(fast=fast, viewer=viewer, video=video, port=port, rate_hz=rate_hz),
                   messages or Messages())


def report(anim: Animation, config: RobotConfig, speed: float | None = None, loops: int = 1,
           section: tuple[float | None, float | None] | None = None, twin: Twin | None = None) -> CheckReport:
    """``anim`` compiled and checked on ``config`` as it will play (a joint the robot lacks is a UserError); the
    compiler's warnings are the report motion's ``warnings``. ``twin``: the robot's MJCF twin (default: the
    config's, loaded)."""
    check_joints(anim, config)
    _check_loops(loops)
    motion = compile_animation(anim)
    return assess(anim, motion, config, loops=loops, speed=config.playback.speed if speed is None else speed,
                  twin=twin if twin is not None else make_twin(config), section=_section(motion, section))


def prepare(animation: Animation | str | Path, robot: RobotConfig | str | Path, *, speed: float | None = None,
            loops: int = 1, section: tuple[float | None, float | None] | None = None,
            feasibility: Feasibility = "refuse", messages: Messages | None = None, twin: Twin | None = None) -> Plan:
    """Check ``animation`` as it will play on ``robot`` and decide what plays, before anything is connected: a
    :class:`~.run.Plan` for :meth:`Session.play`. The arguments are :meth:`Session.play`'s (``twin``: the robot's
    MJCF twin, default the config's, loaded).

    Raises:
        Infeasible: beyond the limits, with ``feasibility="refuse"`` (or what retiming cannot fix).
        UserError: a bad file, a joint the robot does not have, a section outside the animation, a bad argument.
    """
    if feasibility not in FEASIBILITY:
        raise UserError(f"feasibility: expected one of {', '.join(FEASIBILITY)}, got {feasibility!r}")
    config = robot if isinstance(robot, RobotConfig) else load_robot(robot)
    messages = messages or Messages()
    found = report(_animation(animation), config, speed, loops, section, twin)
    for w in found.motion.warnings:
        messages.warn(f"servotween: warning: {w}")
    return Plan(_feasible(found, feasibility, messages), loops, found.speed, section, feasibility)


def _feasible(found: CheckReport, feasibility: Feasibility, messages: Messages) -> CheckReport:
    """What to play after the check, or :class:`Infeasible` (the lines it says on the way)."""
    if found.ok:
        return found
    current, attempt = found, None
    path = found.anim.file
    if feasibility in ("retime", "retime-clamp") and any(v.retimable for v in found.violations):
        from .fix import retime         # only for a playback beyond the limits

        attempt = retime(found)
        if attempt.failure is None:
            current = attempt.report
            messages.warn(f"servotween: {path}: playing it retimed, {attempt.describe()}")
        else:
            messages.warn(f"servotween: {path}: cannot retime: {attempt.failure}")
    if current.ok:
        return current
    if feasibility in ("clamp", "retime-clamp"):
        for line in current.lines():
            messages.warn(f"servotween: warning: {line}")
        messages.warn(f"servotween: warning: {path}: {current.summary()}; playing it through the safety filter "
                      "(--clamp)")
        return current
    raise Infeasible(current, attempt)


def load_robot(robot: str | Path) -> RobotConfig:
    """A robot config from its file or a bundled robot's name (``arm``, ``head``).

    Raises:
        UserError: neither a file nor a bundled robot, or a bad config (one line, at its file and line).
    """
    from servotween.controller.document.config import robot_config_path

    return load_robot_config(robot_config_path(str(robot)))


def _animation(animation: Animation | str | Path) -> Animation:
    return animation if isinstance(animation, Animation) else load_animation(animation)


def _section(motion: Motion, section: tuple[float | None, float | None] | None,
             file: str | None = None) -> tuple[float, float] | None:
    """The section of ``motion`` to play (see :func:`~.check.section_of`; ``file``: to name in an error)."""
    if section is None:
        return None
    start, end = section
    return section_of(motion, start, end, file)


def _check_loops(loops: int) -> None:
    if isinstance(loops, bool) or not isinstance(loops, int) or loops < 0:
        raise UserError(f"loops: expected a whole number >= 0 (0: until stopped), got {loops!r}")


def _telemetry_file(telemetry: str | Path | BinaryIO) -> BinaryIO:
    from servotween.controller.output import open_output

    if isinstance(telemetry, (str, Path)):
        return cast(BinaryIO, open_output(telemetry, False, "telemetry", binary=True))
    return telemetry
