"""`servotween play` and `servotween demo`: wire an animation, a robot and the control loop together.

Choices (documented in the README):

- the robot is ``--robot``, else the one the animation names (``robot:``), else the bundled simulated arm
  (``configs/robots/arm.yaml``); ``demo`` plays the bundled ``configs/animations/demo.yaml`` on it;
- ``--from``/``--to`` play a section of the animation as a whole one plays (:meth:`Motion.section
  <servotween.controller.document.motion.Motion.section>`): checked, retimed and tuned live as that section;
- a simulated robot runs in real time, or lock-step as fast as possible with ``--fast``;
- limits and backend: see :mod:`.robot` (the config's limits tightened by the backend's own range,
  defaults for missing velocity/acceleration limits);
- live tuning: the robot config (unless it is a bundled, read-only one: said once at start) and the animation
  file are watched while playing; a valid
  edit takes effect smoothly and is printed as one line per change, a bad one is rejected with its one-line
  error and playback goes on with the last good version (:mod:`~servotween.controller.engine.tuning`);
- when the animation ends the servos hold the last pose (torque policy ``hold``); ``relax`` turns the
  torque off instead (``--torque relax`` or ``playback.torque: relax`` in the robot config);
- Ctrl-C (or ``q``) stops smoothly and exits 130; a second Ctrl-C aborts at once, holding the pose;
- before anything moves, the animation gets the check ``check --robot`` runs (:func:`.check.assess`, at the
  playback speed and loop count). Beyond a limit it is refused (exit 1, check's lines and the flags that
  would play it) unless ``--retime`` (velocity, acceleration and torque: play it as ``check --fix`` writes
  it) or ``--clamp`` (anything: play it through the safety filter, which limits every command);
- limit warnings name the animation time (the key times' base), as check's lines do.
"""

from __future__ import annotations

import argparse
import sys

from servotween.controller.document.animation import load_animation
from servotween.controller.document.bundled import shown
from .bundled import DEMO_ANIMATION, bundled_path, bundled_robot_name, copy_hint, describe_robot, robot_arg, robot_of
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.controller.errors import EXIT_INTERRUPTED, EXIT_OK, EXIT_VIOLATIONS
from servotween.controller.errors import EXIT_HARDWARE, UserError
from servotween.controller.terms import to_si, unit_factors

from .backends import (Options, apply_gains, backend_name, config_errors, gains_of, make_backend,
                       offsets_of)
from .check import TIME_BASE, Feasibility, assess, section_of
from .robot import check_joints, joint_limits, lead_twin, make_lead, shifted_limits
from servotween.controller.engine.runner import LoopSettings, Pipeline, StopFlag
from servotween.controller.engine.runner import run as run_loop
from .terminal import collector_paused, frozen_heap, stop_on_signals
from servotween.controller.engine.stats import print_summary
from servotween.controller.output import claim_output, open_output
from servotween.controller.engine.telemetry import TelemetryWriter
from .terminal import Keys, handle_keys, make_display

def run(args: argparse.Namespace) -> int:
    """Play an animation (``play``) or the bundled demo (``demo``); returns the exit code."""
    anim_path = getattr(args, "animation", None) or str(bundled_path(DEMO_ANIMATION))
    with collector_paused():
        anim = load_animation(anim_path)
    config = load_robot_config(robot_of(getattr(args, "robot", None), anim))
    check_joints(anim, config)
    motion = compile_animation(anim)
    section = section_of(motion, args.start, args.end)
    torque = args.torque or config.playback.torque
    rate = args.rate or config.rate_hz
    speed = args.speed or config.playback.speed
    if args.telemetry:
        claim_output(args.telemetry, args.force, "telemetry")   # fail before anything moves
    if args.video:
        claim_output(args.video, args.force, "video")
    else:
        given = [f for f, on in (("--video-size", args.video_size), ("--camera", args.camera),
                                 ("--stamp", args.stamp)) if on]
        if given:
            raise UserError(f"{', '.join(given)}: only with --video FILE (what the video shows)")
    for w in motion.warnings:
        print(f"servotween: warning: {w}", file=sys.stderr)
    found = assess(anim, motion, config, loops=args.loop, speed=speed, section=section)
    playable = _feasible(args, shown(anim_path), found)
    if playable is None:
        return EXIT_VIOLATIONS
    anim, motion = playable

    options = Options(fast=args.fast, viewer=args.viewer, video=args.video, video_size=args.video_size,
                      camera=args.camera, port=getattr(args, "port", None), rate_hz=rate)
    used = backend_name(config, options)
    twin = None if args.no_lead else lead_twin(config, used)    # loaded before a bus is open
    backend = make_backend(config, options)
    try:
        with config_errors(config):
            backend.open()      # inside: a window opened before a failing video is closed again
        recorder = getattr(backend, "recorder", None)           # a simulated robot's video, once open
        code = _play(args, anim_path, anim, motion, config, backend, rate, speed, torque, used, twin, found.twin)
    finally:
        backend.close()                                         # the video is complete once closed
    if args.video and recorder is not None:
        print(f"video: {args.video} ({_count(recorder.frames, 'frame')})")
    return code


def _play(args, anim_path, anim, motion, config, backend, rate, speed, torque, used, twin, check_twin) -> int:
    from servotween.controller.engine.player import Player
    from servotween.controller.engine.safety import SafetyFilter

    specs = list(backend.joints)                                # final once the backend is open
    kinds = [s.kind for s in specs]
    state = backend.read_state()
    bound = motion.bind([s.name for s in specs], to_si(kinds, anim.units), state.position)
    limits = joint_limits(config, specs)
    player = Player(bound, limits, loops=args.loop, speed=speed)
    recorder = getattr(backend, "recorder", None)
    if getattr(args, "stamp", False) and recorder is not None:
        recorder.stamp = lambda _sim_time: _clock_text(player)     # the frame's tick, in animation time
    pending: list = []                                          # limit events, printed from on_tick
    safety = SafetyFilter(limits, state.position, names=[s.name for s in specs],
                          on_event=lambda e: pending.append((e, player.animation_time, player.phase)),
                          min_dt=1.0 / rate)
    apply_gains(config, backend, lambda line: print(line, file=sys.stderr))   # before the lead, which models them
    lead, unled = (None, []) if args.no_lead else make_lead(config, specs, limits, rate, used, twin, backend)
    if unled:       # the command to run: the robot and port as given (not a bundled config's installed path)
        port = getattr(args, "port", None)
        identify = f"servotween identify --robot {robot_arg(config.source)}" + (f" --port {port}" if port else "")
        print(f"servotween: note: no lag compensation for {', '.join(unled)}: measure it with `{identify}`",
              file=sys.stderr)
    flag = StopFlag()
    telemetry = (TelemetryWriter(open_output(args.telemetry, args.force, "telemetry", binary=True), specs,
                                 config.units) if args.telemetry else None)
    to_units, unit_names = unit_factors(kinds, config.units)

    def on_tick(stats) -> None:
        handle_keys(keys.poll(), player, flag)
        if getattr(backend, "stop_requested", False):          # the viewer window was closed
            flag.request()
        live.poll()
        while pending:
            event = pending.pop(0)
            display.warn(event if isinstance(event, str) else _event_text(event, to_units, unit_names,
                                                                           motion.span[0]))
        display.update(stats)

    loops = args.loop or 1
    expected = min(int(rate * (motion.duration / speed + 2.0) * loops) + 16, 1 << 20)  # grows if need be
    # The handlers span the whole time the terminal is in cbreak mode: a SIGTERM then never ends the
    # process without restoring it (one before the loop starts is a stop request at its first tick).
    with stop_on_signals(flag), Keys() as keys, frozen_heap():
        t0, t1 = motion.span
        title = anim.name if (args.start, args.end) == (None, None) else f"{anim.name} [{t0:g} to {t1:g} s]"
        display = make_display(player, title, args.loop, keys=keys.active)
        live = _start_live(args, anim_path, config, backend, player, safety, lead, specs, state.position,
                           display, offsets=used == "dynamixel", twin=check_twin)
        display.start()
        if bundled_robot_name(config.source) is not None:      # a read-only template: not watched
            display.info(f"live tuning: watching {shown(anim_path)}; {describe_robot(config.name, config.source)} "
                         f"is a read-only template, not watched: to tune it live, {copy_hint(config.source)}")
        try:
            settings = LoopSettings(rate, torque=torque, units=config.units, expected_ticks=expected,
                                    faults=config.playback.faults)
            stats = run_loop(backend, Pipeline(player, safety, lead), settings, stop=flag, telemetry=telemetry,
                             on_tick=on_tick,
                             on_fault=lambda r: pending.append(f"servotween: warning: {r.describe()}"))
            on_tick(stats)
        finally:
            live.stop()
            display.finish()
    print_summary(stats)
    if telemetry is not None:
        print(f"telemetry: {args.telemetry} ({_count(telemetry.rows, 'row')})")
    if stats.failure is not None:
        print(f"servotween: {stats.failure.describe()}", file=sys.stderr)
        return EXIT_HARDWARE
    return EXIT_INTERRUPTED if stats.interrupted else EXIT_OK


def _clock_text(player) -> str:
    """What ``--stamp`` draws on a frame: ``t = 1.25 s`` (animation time), or the phase where there is none
    (``blend-in``, ``joining``)."""
    at = player.animation_time
    return f"t = {at:.2f} s" if at is not None else str(player.phase.value)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' * (n != 1)}"


def _event_text(pending: tuple, to_units, unit_names, start: float) -> str:
    """One warning line for a safety filter's LimitEvent, in the config's units, at the animation time the
    player was at: ``(event, animation time or None during the blend-in and the loop joins, phase)``; ``start``:
    the animation time playing starts at (the first key, or ``--from``)."""
    from servotween.controller.engine.player import Phase

    event, at, phase = pending
    j = event.joint
    if at is not None:
        when = f"at t = {at:.2f} s ({TIME_BASE})"
    elif phase is Phase.BLEND_IN:
        when = f"during the blend-in, before t = {start:g} s ({TIME_BASE})"
    else:
        when = f"in a loop join ({TIME_BASE}: between the last key and the first)"
    return "servotween: warning: " + event.describe(to_units[j], unit_names[j], when)


def _feasible(args, path: str, found: Feasibility):
    """What to play after the check: (animation, motion), or None when it is refused (lines printed)."""
    retime = getattr(args, "retime", False)
    clamp = getattr(args, "clamp", False)
    if found.ok:
        return found.anim, found.motion
    current = found
    from .check import retime as retimed

    if retime and any(v.retimable for v in found.violations):
        result = retimed(found)
        if result.failure is None:
            current = result.feasibility
            print(f"servotween: {path}: playing it retimed, {result.describe()}", file=sys.stderr)
        else:
            print(f"servotween: {path}: cannot retime: {result.failure}", file=sys.stderr)
    if current.ok:
        return current.anim, current.motion
    if clamp:
        for line in current.lines():
            print(f"servotween: warning: {line}", file=sys.stderr)
        print(f"servotween: warning: {path}: {current.summary()}; playing it through the safety filter (--clamp)",
              file=sys.stderr)
        return current.anim, current.motion
    for line in current.lines():
        print(line, file=sys.stderr)
    print(f"{path}: {current.summary()}", file=sys.stderr)
    print(f"servotween: {path}: not played: {_flags(current, retime, retimed)}", file=sys.stderr)
    return None


def _flags(found: Feasibility, tried_retime: bool, retimed) -> str:
    """Which flags would play it."""
    clamp = "--clamp plays it through the safety filter, which keeps every command within the limits"
    if all(v.retimable for v in found.violations) and not tried_retime:
        result = retimed(found)
        if result.failure is None:
            return f"--retime plays it slowed where needed ({result.describe()}); {clamp}"
        return f"{clamp} (retiming cannot: {result.failure})"
    kinds = sorted({"a position beyond a limit" if v.quantity == "position" else
                    "a jump at a key (check --fix -o FILE eases a jump in velocity)" if v.jump is not None else
                    "the loop join" if v.phase == "loop join" else "what is left after retiming"
                    for v in found.violations if not v.retimable or tried_retime})
    return f"{clamp} (retiming cannot fix {' or '.join(kinds)})"


def _start_live(args, anim_path, config, backend, player, safety, lead, specs, hold, display, offsets=False,
                twin=None):
    """Live tuning of this playback (see :mod:`~servotween.controller.engine.tuning`), the config's gains
    already written. ``offsets``: the backend maps the config's offsets (Dynamixel). ``twin``: the start
    check's MJCF twin (None when the config names none), which the check of each new animation version reuses
    in the watching thread (nothing else uses it while playing): loading a model there would hold the
    interpreter, and the control loop with it, for as long as MuJoCo compiles."""
    from servotween.controller.engine.tuning import start_live

    kinds = [s.kind for s in specs]
    names = [s.name for s in specs]

    def check(anim, motion, cfg):
        """A new version of the animation plays under the same rules as the first: checked against the limits,
        retimed with --retime, through the filter with --clamp, else refused."""
        check_joints(anim, cfg)
        section = section_of(motion, args.start, args.end, anim.file)      # the same section of the new version
        found = assess(anim, motion, cfg, loops=args.loop, speed=player.target_speed, twin=twin, section=section)
        if found.ok or getattr(args, "clamp", False):
            return found.anim, found.motion
        if getattr(args, "retime", False) and any(v.retimable for v in found.violations):
            from .check import retime

            result = retime(found)
            if result.failure is None and result.feasibility.ok:
                return result.feasibility.anim, result.feasibility.motion
        line, text = found.located()[0] if found.violations else (None, found.summary())
        raise UserError(f"{text} ({found.summary()}; --retime or --clamp would play it)", anim.file, line)

    return start_live(anim_path, config, player=player, safety=safety, backend=backend, check=check,
                      limits_of=lambda c, shift: shifted_limits(c, specs, shift),
                      gains_of=lambda c: gains_of(c, specs),
                      bind=lambda anim, motion: motion.bind(names, to_si(kinds, anim.units), hold),
                      say=display.info, warn=display.warn, lead=lead,
                      offsets_of=(lambda c: offsets_of(c, specs)) if offsets else (lambda c: None),
                      units=unit_factors(kinds, config.units),
                      watch_config=bundled_robot_name(config.source) is None)
