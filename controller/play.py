"""`servotween play` and `servotween demo`: wire an animation, a robot and the control loop together.

Choices (documented in the README):

- without ``--robot`` the bundled simulated arm (``configs/robots/arm.yaml``) plays; ``demo`` plays the
  bundled ``configs/animations/demo.yaml`` on it;
- a simulated robot runs in real time, or lock-step as fast as possible with ``--fast``;
- limits: the config's, tightened by the backend's own range (MJCF joint range); a joint without a
  velocity or acceleration limit gets :data:`DEFAULT_VELOCITY` / :data:`DEFAULT_ACCELERATION`;
- live tuning: the robot config file is polled twice a second while playing; when it changes its
  ``playback`` section is re-read and the new speed applied; a bad edit keeps the old values and prints
  one warning line;
- when the animation ends the servos hold the last pose (torque policy ``hold``); ``relax`` turns the
  torque off instead (``--torque relax`` or ``playback.torque: relax``, where the CLI/config offer it);
- Ctrl-C (or ``q``) stops smoothly and exits 130; a second Ctrl-C aborts at once, holding the pose.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from .animation import Animation, load_animation
from .bundled import DEFAULT_ROBOT, DEMO_ANIMATION, bundled_path
from .compile import compile_animation
from .config import RobotConfig, load_robot_config, reload_playback
from .errors import EXIT_INTERRUPTED, EXIT_OK, UserError
from .runner import TORQUE_POLICIES, StopFlag
from .runner import run as run_loop
from .stats import print_summary
from .telemetry import TelemetryWriter, claim_output, unit_factors
from .terminal import Keys, handle_keys, make_display

DEG = math.pi / 180.0
DEFAULT_VELOCITY = {"hinge": 180 * DEG, "slide": 0.5}
"""Speed limit of a joint whose config gives none: 180 °/s (hinge, rad/s) or 0.5 m/s (slide)."""
DEFAULT_ACCELERATION = {"hinge": 900 * DEG, "slide": 2.5}
"""Acceleration limit of a joint whose config gives none: 900 °/s² (hinge, rad/s²) or 2.5 m/s² (slide)."""
RELOAD_INTERVAL = 0.5
"""Seconds between checks of the robot config file for live edits."""


def run(args: argparse.Namespace) -> int:
    """Play an animation (``play``) or the bundled demo (``demo``); returns the exit code."""
    anim_path = getattr(args, "animation", None) or str(bundled_path(DEMO_ANIMATION))
    robot_path = getattr(args, "robot", None) or str(bundled_path(DEFAULT_ROBOT))
    anim = load_animation(anim_path)
    config = load_robot_config(robot_path)
    _check_joints(anim, config)
    motion = compile_animation(anim)
    torque = getattr(args, "torque", None) or getattr(config.playback, "torque", None) or "hold"
    if torque not in TORQUE_POLICIES:
        raise UserError(f"torque policy must be one of {', '.join(TORQUE_POLICIES)}, got {torque!r}")
    rate = args.rate or config.rate_hz
    speed = args.speed or config.playback.speed
    if args.telemetry:
        claim_output(args.telemetry, args.force, "telemetry")   # fail before anything moves
    for w in getattr(motion, "warnings", ()):
        print(f"servotween: warning: {w}", file=sys.stderr)

    backend = _make_backend(args, config)
    backend.open()
    try:
        return _play(args, anim, motion, config, backend, rate, speed, torque)
    finally:
        backend.close()


def _check_joints(anim: Animation, config: RobotConfig) -> None:
    """Every joint the animation drives must be one of the robot's (UserError at its first key)."""
    robot = set(config.joint_names)
    for joint in anim.joints:
        if joint in robot:
            continue
        line = next((k.line for k in anim.keyframes if joint in k.pose), None)
        if line is None:
            line = next((r.line for r in anim.rotations if joint in r.joints), None)
        raise UserError(f"joint {joint!r} is not a joint of robot {config.name!r} ({config.source}); "
                        f"its joints are: {', '.join(config.joint_names)}", str(anim.source), line)


def _make_backend(args: argparse.Namespace, config: RobotConfig):
    sim_only = [flag for flag, on in (("--fast", args.fast), ("--viewer", args.viewer),
                                      ("--video", args.video)) if on]
    if config.backend == "dynamixel":
        if sim_only:
            raise UserError(f"{', '.join(sim_only)}: only for a simulated robot (backend: sim)",
                            str(config.source))
        raise UserError("backend 'dynamixel': the Dynamixel backend is not built yet; "
                        "use backend: sim to play on the simulated robot", str(config.source))
    if getattr(args, "port", None):
        raise UserError("--port is for Dynamixel robots; this config is simulated (backend: sim)",
                        str(config.source))
    if args.video:
        os.environ.setdefault("MUJOCO_GL", "egl")   # headless rendering, before mujoco is first imported
    from servotween.sim.backend import MujocoBackend

    return MujocoBackend(config.sim.model, joints=[(j.name, j.mujoco) for j in config.joints],
                         initial=_initial_si(config), realtime=not args.fast, viewer=args.viewer,
                         video=args.video, force=args.force, relative_to=config.source.parent,
                         config_file=str(config.source))


def _initial_si(config: RobotConfig) -> dict[str, float]:
    """``sim.initial`` in SI: degrees → radians for hinge joints of a degree config (slides stay metres)."""
    if not config.sim.initial or config.units == "rad":
        return dict(config.sim.initial)
    import mujoco

    from servotween.sim.mjcf import load_model

    model, _ = load_model(config.sim.model, config.source.parent)
    mj_name = {j.name: j.mujoco for j in config.joints}
    out = {}
    for name, value in config.sim.initial.items():
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, mj_name.get(name, name))
        slide = j >= 0 and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE
        out[name] = value if slide else value * DEG
    return out


def joint_limits(config: RobotConfig, specs):
    """The limits the safety filter enforces, SI, in the backend's joint order.

    Position: the tighter of the config's ``min``/``max`` and the backend's own range. Velocity and
    acceleration: the config's, else :data:`DEFAULT_VELOCITY` / :data:`DEFAULT_ACCELERATION`.
    """
    from .limits import JointLimits

    to_units, _ = unit_factors(specs, config.units)
    n = len(specs)
    lower, upper = np.empty(n), np.empty(n)
    velocity, acceleration = np.empty(n), np.empty(n)
    for i, spec in enumerate(specs):
        lim = config.joint(spec.name).limits
        s = 1.0 / to_units[i]                                    # config units → SI
        lower[i] = max(spec.lower, -np.inf if lim.min is None else lim.min * s)
        upper[i] = min(spec.upper, np.inf if lim.max is None else lim.max * s)
        velocity[i] = DEFAULT_VELOCITY[spec.kind] if lim.velocity is None else lim.velocity * s
        acceleration[i] = (DEFAULT_ACCELERATION[spec.kind] if lim.acceleration is None
                           else lim.acceleration * s)
        if not lower[i] < upper[i]:
            raise UserError(f"joint {spec.name!r}: limits min/max do not overlap the robot's own range "
                            f"[{spec.lower * to_units[i]:.6g}, {spec.upper * to_units[i]:.6g}] "
                            f"({config.units if spec.kind == 'hinge' else 'm'})",
                            str(config.source), lim.line or config.joint(spec.name).line)
    return JointLimits(lower, upper, velocity, acceleration)


def _play(args, anim, motion, config, backend, rate, speed, torque) -> int:
    from .player import Player
    from .safety import SafetyFilter

    specs = list(backend.joints)
    state = backend.read_state()
    scale = [DEG if anim.units == "deg" and s.kind == "hinge" else 1.0 for s in specs]
    bound = motion.bind([s.name for s in specs], scale, state.position)
    limits = joint_limits(config, specs)
    player = Player(bound, limits, loops=args.loop, speed=speed)
    pending: list = []                                          # limit events, printed from on_tick
    safety = SafetyFilter(limits, state.position, names=[s.name for s in specs], on_event=pending.append)
    flag = StopFlag()
    telemetry = TelemetryWriter(args.telemetry, specs, config.units, force=args.force) if args.telemetry else None
    watch = _ConfigWatch(config, lambda message: display.warn(message))
    to_units, unit_names = unit_factors(specs, config.units)

    def on_tick(stats) -> None:
        handle_keys(keys.poll(), player, flag)
        if getattr(backend, "stop_requested", False):          # the viewer window was closed
            flag.request()
        new_speed = watch.poll()
        if new_speed is not None:
            player.set_speed(new_speed)
        while pending:
            display.warn(_event_text(pending.pop(0), rate, to_units, unit_names))
        display.update(stats)

    loops = args.loop or 1
    expected = int(rate * (motion.duration / speed + 2.0) * loops) + 16
    with Keys() as keys:
        display = make_display(player, anim.name, args.loop, keys=keys.active)
        display.start()
        try:
            stats = run_loop(backend, player, safety, rate, telemetry=telemetry, on_tick=on_tick,
                             stop_requested=flag, torque=torque, units=config.units, expected_ticks=expected)
            on_tick(stats)
        finally:
            display.finish()
    print_summary(stats)
    return EXIT_INTERRUPTED if stats.interrupted else EXIT_OK


def _event_text(event, rate, to_units, unit_names) -> str:
    """One warning line for a safety filter's LimitEvent, in the config's units."""
    j = event.joint
    at = f"at {(event.tick + 1) / rate:.2f} s"
    if event.kind == "nan":
        return f"servotween: warning: joint {event.name!r}: desired position is not a number {at}; holding"
    unit = unit_names[j] + {"velocity": "/s", "acceleration": "/s²"}.get(event.kind, "")
    side = "above" if event.value > event.limit else "below"
    return (f"servotween: warning: joint {event.name!r}: desired {event.kind} {event.value * to_units[j]:.4g} "
            f"{unit} {side} the limit {event.limit * to_units[j]:.4g} {unit} {at}; commands limited")


class _ConfigWatch:
    """Polls the robot config's mtime (at most every :data:`RELOAD_INTERVAL` s of wall time).

    :meth:`poll` returns the new playback speed after a valid edit, else None; a bad edit is reported
    once through ``warn`` and the old values stay in use.
    """

    def __init__(self, config: RobotConfig, warn):
        self._path = Path(config.source)
        self._playback = config.playback
        self._warn = warn
        self._mtime = self._stat()
        self._next = time.monotonic() + RELOAD_INTERVAL

    def _stat(self) -> float | None:
        try:
            return self._path.stat().st_mtime_ns
        except OSError:
            return None

    def poll(self) -> float | None:
        now = time.monotonic()
        if now < self._next:
            return None
        self._next = now + RELOAD_INTERVAL
        mtime = self._stat()
        if mtime is None or mtime == self._mtime:
            return None
        self._mtime = mtime
        new, error = reload_playback(self._path, self._playback)
        if error is not None:
            self._warn(f"servotween: warning: {error} (keeping speed {self._playback.speed:g})")
            return None
        changed = new.speed != self._playback.speed
        self._playback = new
        return new.speed if changed else None
