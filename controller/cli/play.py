"""`servotween play` and `servotween demo`: the flags mapped onto a session, and what the terminal shows.

The robot is ``--robot``, else the one the animation names (``robot:``), else the bundled arm; ``demo`` plays
the bundled ``configs/animations/demo.yaml`` on it. ``--torque``, ``--no-lead`` and ``--speed`` override the
config's ``playback.torque``, ``playback.lead`` and ``playback.speed``. What playing does (the check before
anything moves, ``--retime``/``--clamp``, live tuning, the smooth stop) is the session's
(:mod:`servotween.controller.session.session`); this module adds the keys, the display, Ctrl-C and the summary.
Live tuning is off for a finite ``--fast`` run: a lock-step run ends long before any edit could be saved
(``--fast --loop 0`` runs until stopped, and is tuned live).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from typing import BinaryIO, cast

from servotween.controller.document.animation import Animation
from servotween.controller.document.gltf import read_animation
from servotween.controller.document.bundled import DEMO_ANIMATION, bundled_path
from servotween.controller.document.config import load_robot_config, robot_of
from servotween.controller.engine.runner import StopFlag
from servotween.controller.engine.stats import print_summary
from servotween.controller.errors import EXIT_VIOLATIONS, UserError
from servotween.controller.output import claim_output, open_output
from servotween.controller.session.backends import Video
from servotween.controller.session.messages import Messages
from servotween.controller.session.playback import Playback
from servotween.controller.session.run import Plan
from servotween.controller.session.session import Feasibility, Infeasible, Session, connect, prepare

from .terminal import DisplayLines, Keys, collector_paused, frozen_heap, handle_keys, make_display, stop_on_signals


def run(args: argparse.Namespace) -> int:
    """Play an animation (``play``) or the bundled demo (``demo``); returns the exit code."""
    with collector_paused():
        anim = read_animation(getattr(args, "animation", None) or str(bundled_path(DEMO_ANIMATION)),
                              getattr(args, "map", None), getattr(args, "clip", None))
    config = load_robot_config(robot_of(getattr(args, "robot", None), anim))
    playback = config.playback
    config = dataclasses.replace(config, playback=dataclasses.replace(
        playback, torque=args.torque or playback.torque, speed=args.speed or playback.speed,
        lead="off" if args.no_lead else playback.lead))
    if args.telemetry:
        claim_output(args.telemetry, args.force, "telemetry")   # fail before anything moves
    video = _video(args)
    lines = DisplayLines()
    messages = Messages(lines.info, lines.warn)
    chosen: dict[tuple[bool, bool], Feasibility] = {(True, True): "retime-clamp", (True, False): "retime",
                                                    (False, True): "clamp"}
    feasibility = chosen.get((args.retime, args.clamp), "refuse")
    section = (args.start, args.end) if (args.start, args.end) != (None, None) else None
    try:                                        # checked before anything is opened or written
        plan = prepare(anim, config, loops=args.loop, section=section, feasibility=feasibility, messages=messages)
    except Infeasible as refused:
        _refused(refused, args.retime)
        return EXIT_VIOLATIONS
    with connect(config, fast=args.fast, port=getattr(args, "port", None), rate_hz=args.rate, viewer=args.viewer,
                 video=video, messages=messages) as session:
        code = _play(args, plan, session, lines)
    frames = session.video_frames()
    if video is not None and frames is not None:
        print(f"video: {video.path} ({_count(frames, 'frame')})")
    return code


def _video(args: argparse.Namespace) -> Video | None:
    """``--video`` and its options (the file claimed before anything moves)."""
    if not args.video:
        given = [f for f, on in (("--video-size", args.video_size), ("--camera", args.camera),
                                 ("--stamp", args.stamp)) if on]
        if given:
            raise UserError(f"{', '.join(given)}: only with --video FILE (what the video shows)")
        return None
    claim_output(args.video, args.force, "video")
    os.environ.setdefault("MUJOCO_GL", "egl")   # this process renders headless unless told otherwise
    return Video(args.video, args.video_size, args.camera, args.stamp, overwrite=args.force)


def _play(args: argparse.Namespace, plan: Plan, session: Session, lines: DisplayLines) -> int:
    """The run under the terminal: keys, the display, Ctrl-C; then the summary and the exit code."""
    anim = plan.anim
    live = not args.fast or args.loop == 0      # a finite lock-step run ends before any edit is saved
    flag = StopFlag()           # Ctrl-C and SIGTERM: the first a smooth stop, the next an abort
    started: list[bool] = []
    # The handlers span the whole time the terminal is in cbreak mode: a SIGTERM then never ends the process
    # without restoring it (one before the run starts is a stop request at its first tick).
    with stop_on_signals(flag), Keys() as keys, frozen_heap():
        display = make_display(_title(anim, plan.section), args.loop, keys=keys.active)

        def on_tick(playback: Playback) -> None:
            if not started:
                started.append(True)
                lines.display = display
                display.start(playback.status)
            if flag.aborted:
                playback.abort()
            elif flag.requested:
                playback.stop()
            handle_keys(keys.poll(), playback)
            display.update(playback.status)

        telemetry = cast(BinaryIO, open_output(args.telemetry, args.force, "telemetry", binary=True)) \
            if args.telemetry else None
        try:
            result = session.play(plan, telemetry=telemetry, live=live, on_tick=on_tick)
        finally:
            lines.display = None
            if started:
                display.finish()
    print_summary(result.stats)
    if args.telemetry:
        print(f"telemetry: {args.telemetry} ({_count(len(result.telemetry['time']), 'row')})")
    if result.failure is not None:
        print(f"servotween: {result.failure.describe()}", file=sys.stderr)
    return result.exit_code


def _title(anim: Animation, section: tuple[float | None, float | None] | None) -> str:
    if section is None:
        return anim.name
    t0, t1 = (anim.span[0] if section[0] is None else section[0]), (anim.span[1] if section[1] is None
                                                                     else section[1])
    return f"{anim.name} [{t0:g} to {t1:g} s]"


def _refused(refused: Infeasible, tried_retime: bool) -> None:
    """Check's lines, the summary, and the flags that would play it (standard error)."""
    found = refused.report
    path = found.anim.file
    for line in found.lines():
        print(line, file=sys.stderr)
    print(f"{path}: {found.summary()}", file=sys.stderr)
    from servotween.controller.session.fix import what_plays_it     # only for a refused playback

    print(f"servotween: {path}: not played: {what_plays_it(found, tried_retime)}", file=sys.stderr)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' * (n != 1)}"
