"""The `servotween` command: parses arguments and wires a backend to the engine.

Every subcommand lives in its own module as ``run(args) -> int``; this module only parses and maps
errors to the documented exit codes (the README's command table; a traceback is a bug).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import math
import os
import sys
from typing import Callable

from servotween.controller.document.config import MAX_RATE_HZ, MAX_SPEED
from servotween.controller.terms import TORQUE_POLICIES
from servotween.controller.errors import EXIT_BAD_INPUT, EXIT_HARDWARE, EXIT_INTERRUPTED, EXIT_OK, UserError

from servotween.controller.document.config import NO_ROBOT, robot_config_path


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's usage errors are bad input: exit 2, one line
        command = self.prog.removeprefix("servotween").strip()      # main() prints "servotween: " first
        raise UserError(f"{command}: {message}" if command else message)


def _positive_float(text: str, maximum: float = math.inf) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (0 < value <= maximum and math.isfinite(value)):
        what = f"a number > 0 and <= {maximum:g}" if maximum < math.inf else "a finite number > 0"
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return value


def _rate(text: str) -> float:
    return _positive_float(text, MAX_RATE_HZ)


def _speed(text: str) -> float:
    return _positive_float(text, MAX_SPEED)


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


class _Version(argparse.Action):
    """``--version``: the installed version, read only when asked."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from servotween.controller.version import version

        print(f"servotween {version()}")
        parser.exit()


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line. ``command``: only that subcommand's arguments are defined (the one about to run: every
    subcommand is still known by name and help, and defining the others' arguments, some of them from modules
    of their own, is a hundredth of a second of each command's start); None: every subcommand's."""
    p = _Parser(prog="servotween", description="Play keyframed animations on servo robots.")
    p.add_argument("--version", action=_Version, help="show the installed version and exit")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (help_text, arguments) in _SUBCOMMANDS.items():
        s = sub.add_parser(name, help=help_text)
        if command is None or command == name:
            arguments(s)
    return p


def _demo(s: argparse.ArgumentParser) -> None:
    _playback_flags(s)


def _play(s: argparse.ArgumentParser) -> None:
    s.add_argument("animation")
    _scene_flags(s)
    s.add_argument("--robot", help="robot config file, or a bundled robot: arm (default), head")
    s.add_argument("--port", help="play on the Dynamixel servos at this serial port or pyserial URL (overrides "
                   "dynamixel.port; with a simulated robot's config, drives its real twin)")
    _playback_flags(s)


def _bake(s: argparse.ArgumentParser) -> None:
    s.add_argument("animation")
    _scene_flags(s)
    s.add_argument("--rate", type=_positive_float, default=100.0, help="samples per second (default 100)")
    s.add_argument("-o", "--output", help="CSV file (default: standard output)")
    s.add_argument("--force", action="store_true", help="overwrite an existing output file")


def _check(s: argparse.ArgumentParser) -> None:
    s.add_argument("animation")
    _scene_flags(s)
    s.add_argument("--robot", help="robot config file or bundled robot (arm, head) to check limits against "
                   "(default: the file's robot:, else arm; none: the file alone)")
    s.add_argument("--loop", type=_count, default=1, help="check it played N times, as play --loop (0: until "
                   "stopped): the loop join, and the ease-out of a finite run")
    s.add_argument("--speed", type=_speed, help="check it played at this speed, as play --speed (default 1)")
    _section_flags(s, "check the section")
    s.add_argument("--fix", action="store_true", help="with -o: write the animation retimed so it "
                   "passes (only the segments beyond a velocity, acceleration or torque limit are slowed)")
    s.add_argument("-o", "--output", metavar="FILE", help="where --fix writes the retimed animation")
    s.add_argument("--force", action="store_true", help="overwrite an existing output file")


def _config(s: argparse.ArgumentParser) -> None:
    from .config import add_arguments

    add_arguments(s)


def _import(s: argparse.ArgumentParser) -> None:
    s.add_argument("scene", metavar="SCENE.gltf|.glb")
    s.add_argument("--map", required=True, metavar="MAP.yaml", help="which node (and axis) drives each joint")
    s.add_argument("-o", "--output", metavar="ANIM.yaml", help="the animation file (default: standard output)")
    s.add_argument("--animation", dest="clip", metavar="NAME", help="the glTF animation (default: the first)")
    s.add_argument("--force", action="store_true", help="overwrite an existing output file")


def _record(s: argparse.ArgumentParser) -> None:
    from .record import add_arguments

    add_arguments(s, _positive_float)


def _scan(s: argparse.ArgumentParser) -> None:
    from .scan import add_arguments

    add_arguments(s)


def _emulate(s: argparse.ArgumentParser) -> None:
    from .emulate import add_arguments

    add_arguments(s)


def _preview(s: argparse.ArgumentParser) -> None:
    s.add_argument("animation")
    _scene_flags(s)
    s.add_argument("-o", "--output", required=True, metavar="FILE.png", help="the PNG to write")
    s.add_argument("--robot", help="robot config: its units, limits, violations and torque (default: the file's "
                   "robot:, else none; none: no robot)")
    s.add_argument("--telemetry", metavar="FILE.csv", help="overlay a recorded run (needs a robot)")
    s.add_argument("--loop", type=_count, default=1,
                   help="draw it played N times, as play --loop: the ease-out and the loop join (0: until stopped)")
    s.add_argument("--force", action="store_true", help="overwrite an existing output file")



def _studio(s: argparse.ArgumentParser) -> None:
    from .studio import add_arguments

    add_arguments(s)


def _identify(s: argparse.ArgumentParser) -> None:
    s.add_argument("--robot", help="robot config file or bundled robot (default: arm)")
    s.add_argument("--port", help="the Dynamixel servos' serial port or pyserial URL (over the config's)")
    s.add_argument("--amplitude", type=lambda x: _positive_float(x, 45.0), default=10.0, metavar="DEG",
                   help="largest excursion of a joint in degrees (slide joints: 1 mm per degree; default 10)")
    s.add_argument("--rate", type=_rate, help="control rate in Hz (default: config)")
    s.add_argument("--fast", action="store_true", help="simulation only: lock-step, as fast as possible")
    s.add_argument("--write", action="store_true",
                   help="store the result in the robot config (after printing the diff)")


_SUBCOMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None]]] = {
    "demo": ("play a bundled animation on the bundled simulated arm", _demo),
    "play": ("play an animation", _play),
    "bake": ("write the sampled setpoints as CSV", _bake),
    "check": ("validate an animation (and its feasibility on a robot)", _check),
    "config": ("list the bundled robots, or write an editable copy of one", _config),
    "import": ("convert a glTF animation (Blender's export) into an animation file", _import),
    "record": ("teach mode: poses given to a compliant robot become keyframes", _record),
    "scan": ("list the Dynamixel servos that answer on a port", _scan),
    "emulate": ("emulate a robot's Dynamixel bus on a pseudo-terminal", _emulate),
    "preview": ("draw position, velocity (and limits, torque) per joint as a PNG", _preview),
    "studio": ("edit an animation in the browser, the robot following the playhead", _studio),
    "identify": ("measure each joint's response for lag compensation (moves the robot)", _identify),
}
"""Every subcommand: its help line and what defines its arguments, in the order ``--help`` lists them."""


def _size(text: str) -> tuple[int, int]:
    width, x, height = text.strip().lower().partition("x")
    if not (x and width.strip().isdigit() and height.strip().isdigit()):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels (e.g. 640x480), got {text!r}")
    return int(width), int(height)


def _time(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a time in seconds, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite time in seconds, got {text!r}")
    return value


def _section_flags(s: argparse.ArgumentParser, what: str) -> None:
    s.add_argument("--from", dest="start", type=_time, metavar="T",
                   help=f"{what} from animation time T (default: the first key)")
    s.add_argument("--to", dest="end", type=_time, metavar="T",
                   help=f"{what} up to animation time T (default: the last key)")


def _scene_flags(s: argparse.ArgumentParser) -> None:
    s.add_argument("--map", metavar="MAP.yaml", help="for a glTF scene (.gltf, .glb): which node drives each joint")
    s.add_argument("--animation", dest="clip", metavar="NAME", help="with --map: the glTF animation (default: "
                   "the first)")


def _playback_flags(s: argparse.ArgumentParser) -> None:
    s.add_argument("--speed", type=_speed, help="playback speed factor (default: config, 1.0)")
    s.add_argument("--loop", type=_count, default=1, help="play N times; 0 loops until stopped")
    _section_flags(s, "play the section")
    s.add_argument("--rate", type=_rate, help="control rate in Hz (default: config)")
    s.add_argument("--telemetry", metavar="FILE.csv", help="write one CSV row per tick")
    s.add_argument("--fast", action="store_true", help="simulation only: lock-step, as fast as possible")
    s.add_argument("--viewer", action="store_true", help="simulation only: open MuJoCo's viewer")
    s.add_argument("--video", metavar="FILE", help="simulation only: render a .gif or .mp4")
    s.add_argument("--video-size", type=_size, metavar="WxH",
                   help="the video's width and height in pixels (default 320x240 for a .gif, 640x480 for an .mp4)")
    s.add_argument("--camera", metavar="NAME", help="the camera the video shows: one of the robot's MJCF "
                   "(default overview), or free (MuJoCo's free camera)")
    s.add_argument("--stamp", action="store_true", help="draw the animation time on each video frame")
    s.add_argument("--torque", choices=TORQUE_POLICIES,
                   help="after playing: hold the last pose (default) or relax the joints")
    s.add_argument("--force", action="store_true", help="overwrite existing telemetry/video files")
    s.add_argument("--no-lead", action="store_true",
                   help="send each target as it is (no lag compensation; see playback.lead)")
    s.add_argument("--retime", action="store_true", help="play an animation beyond a velocity, acceleration or "
                   "torque limit slowed where needed (as check --fix writes it)")
    s.add_argument("--clamp", action="store_true", help="play an animation beyond the limits through the safety "
                   "filter, which limits every command")


_COMMANDS = {"demo": "play", "play": "play", "bake": "bake", "check": "check", "config": "config",
             "emulate": "emulate", "preview": "preview", "scan": "scan", "identify": "identify", "record": "record",
             "studio": "studio",
             "import": "bake:run_import"}
"""Command -> the module (and its function, ``run`` unless named after a colon) that runs it."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv[0] if argv and argv[0] in _SUBCOMMANDS else None)
    if not argv:        # like a missing required argument in argparse: usage on stderr, exit 2
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    try:
        args = parser.parse_args(argv)
        robot = getattr(args, "robot", None)
        if robot == NO_ROBOT and args.command not in ("check", "preview"):
            raise UserError(f"--robot none: only for check and preview (the file alone); {args.command} needs a "
                            "robot: a config file or a bundled robot")
        if robot is not None and robot != NO_ROBOT:
            args.robot = robot_config_path(robot)           # every command's --robot: a file or a short name
        name, _, function = _COMMANDS[args.command].partition(":")
        module = importlib.import_module(f".{name}", __package__)
        return getattr(module, function or "run")(args)
    except UserError as e:
        print(f"servotween: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader of our standard output went away (`servotween bake x | head`): nothing more to say.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except KeyboardInterrupt:
        print("servotween: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as e:
        # A file we could not read or write is bad input; a port failure arrives as BackendError.
        print(f"servotween: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as e:
        from servotween.controller.engine.backend import BackendError
        if isinstance(e, BackendError):
            print(f"servotween: {e}", file=sys.stderr)
            return EXIT_HARDWARE
        raise


def console() -> int:
    """The ``servotween`` console script and ``python -m servotween.controller.cli``: :func:`main`, for a
    process that ends with the command.

    Before the interpreter exits, the objects the command made (the modules it imported above all) are moved out
    of the garbage collector's reach (:func:`gc.freeze`): the exit then leaves them to the operating system
    instead of collecting them one by one, about 40 ms of a ``play`` that takes one second. Every file the
    command wrote is closed by then, and ``atexit`` handlers still run. :func:`main` itself, as tests and
    scripts call it in their own process, leaves the collector alone.
    """
    code = main()
    gc.freeze()
    return code


if __name__ == "__main__":
    sys.exit(console())
