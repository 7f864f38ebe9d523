"""``servotween studio``: the flags mapped onto the studio (:mod:`servotween.controller.studio`), served until
Ctrl-C.

The robot is ``--robot``, else the one the animation names (``robot:``), else the bundled arm, as for ``play``;
``--port`` is the Dynamixel port live mode drives. The page is served on 127.0.0.1 unless ``--host`` names
another address (a warning says who can then reach it). This process renders the robot view headless, so it
chooses ``MUJOCO_GL=egl`` unless the caller set it, before MuJoCo is imported.
"""

from __future__ import annotations

import argparse
import os
import sys

from servotween.controller.document.animation import load_animation
from servotween.controller.document.config import load_robot_config, robot_of
from servotween.controller.document.gltf import GLTF_SUFFIXES
from servotween.controller.errors import EXIT_INTERRUPTED, UserError


def add_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument("animation", help="the animation file to edit (.yaml, .json)")
    s.add_argument("--robot", help="robot config file, or a bundled robot: arm (default), head")
    s.add_argument("--port", help="live mode drives the Dynamixel servos at this serial port or pyserial URL "
                   "(over dynamixel.port; with a simulated robot's config, its real twin)")
    s.add_argument("--http", type=_tcp_port, default=0, metavar="PORT",
                   help="serve the page on this TCP port (default: any free port)")
    s.add_argument("--host", default="127.0.0.1", help="the address to serve on (default 127.0.0.1: this machine "
                   "only; another lets anyone who can reach it and has the token edit the file and move the robot)")


def _tcp_port(text: str) -> int:
    if not text.isdigit() or not 0 <= int(text) <= 65535:
        raise argparse.ArgumentTypeError(f"expected a TCP port from 0 to 65535, got {text!r}")
    return int(text)


def run(args: argparse.Namespace) -> int:
    """Serve the studio until Ctrl-C (exit 130 after the robot, if live, has come to rest)."""
    if str(args.animation).lower().endswith(GLTF_SUFFIXES):
        raise UserError("the studio edits animation files (.yaml, .json): convert the scene first with "
                        "`servotween import SCENE --map MAP.yaml -o ANIM.yaml`", args.animation)
    anim = load_animation(args.animation)
    config = load_robot_config(robot_of(args.robot, anim))
    os.environ.setdefault("MUJOCO_GL", "egl")       # this process renders the robot view headless
    from servotween.controller.session.messages import Messages
    from servotween.controller.session.session import connect
    from servotween.controller.studio.server import Options, Studio, serve

    from .terminal import interrupted_by_signals

    def say(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    if args.host != "127.0.0.1":
        say(f"servotween: warning: serving on {args.host}: anyone who can reach it and has the URL's token can edit "
            f"{args.animation} and, with live on, move the robot")
    studio = Studio(args.animation, config,
                    lambda: connect(config, port=args.port, messages=Messages(say, say)),
                    Options(args.host, args.http, args.port))

    def ready(url: str) -> None:
        print(f"studio: {url}", flush=True)
        say("servotween: open that URL in a browser; Ctrl-C stops the studio")

    try:
        with interrupted_by_signals():              # Ctrl-C, kill -INT or -TERM: the robot comes to rest first
            serve(studio, ready)
    except KeyboardInterrupt:
        pass
    except OSError as e:
        raise UserError(f"cannot serve on {args.host}:{args.http}: {e.strerror or e}") from None
    if studio.editor.dirty:
        say(f"servotween: warning: unsaved edits of {studio.editor.name} were not saved")
    return EXIT_INTERRUPTED
