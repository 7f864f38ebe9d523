"""``servotween emulate``: a Dynamixel bus emulator for a robot config, on a pseudo-terminal (and TCP).

The config's joints become emulated servos (ID, model, MJCF joint, offset, direction) moved by the config's
MuJoCo model (``sim.model``; the bundled arm by default). The emulator (in ``sim``) only gets plain data,
and is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import math
import sys

from servotween.controller.terms import DEG
from servotween.controller.document.config import RobotConfig, load_robot_config
from servotween.controller.errors import EXIT_INTERRUPTED, EXIT_OK, UserError

from servotween.controller.document.config import robot_of

DEFAULT_MODEL = "XM430-W350"
"""The model of a joint whose config names none (the bundled arm's servos)."""


def add_arguments(s: argparse.ArgumentParser) -> None:
    """The ``emulate`` subcommand's options (the same as ``python -m servotween.sim.emulator``'s)."""
    s.add_argument("--robot", help="robot config (default: the bundled arm)")
    s.add_argument("--tcp", type=int, metavar="PORT", help="also serve on 127.0.0.1:PORT (0: any free port)")
    s.add_argument("--baud", type=int, help="bus speed in bit/s (default: the config's dynamixel.baudrate)")
    s.add_argument("--wire-time", action="store_true", help="every byte takes 10 bits at the baud rate")
    s.add_argument("--drop", type=float, default=0.0, metavar="P", help="lose this fraction of replies")
    s.add_argument("--corrupt", type=float, default=0.0, metavar="P", help="corrupt this fraction of replies")
    s.add_argument("--delay-ms", type=float, default=0.0, metavar="MS", help="extra delay before every reply")
    s.add_argument("--silence", action="append", default=[], metavar="ID:START:SECONDS",
                   help="servo ID hears and answers nothing from START for SECONDS (repeat)")
    s.add_argument("--overload", action="append", default=[], metavar="ID:AT",
                   help="servo ID raises an overload (torque off, alert) at AT seconds (repeat)")
    s.add_argument("--overload-after", type=float, default=math.inf, metavar="S",
                   help="overload shutdown after S seconds of saturated effort (default: never)")
    s.add_argument("--seed", type=int, default=0, help="random seed of --drop/--corrupt")


def servo_specs(config: RobotConfig) -> list[tuple[int, str, str, float, int]]:
    """``(id, model, MJCF joint, offset in rad, direction)`` per joint of ``config``.

    Raises:
        UserError: a joint without an ID, an unknown model, or one that does not speak the config's protocol.
    """
    from servotween.hardware.tables import model

    to_rad = DEG if config.units == "deg" else 1.0
    out = []
    for j in config.joints:
        if j.id is None:
            raise UserError(f"joint {j.name!r}: an emulated servo needs an `id`", config.file, j.line)
        try:
            table = model(j.model or DEFAULT_MODEL)
        except KeyError as exc:
            raise UserError(f"joint {j.name!r}: {exc.args[0]}", config.file, j.line) from None
        if table.protocol != config.dynamixel.protocol:
            raise UserError(f"joint {j.name!r}: {table.name} speaks Protocol {table.protocol}.0 but the config's "
                            f"dynamixel.protocol is {config.dynamixel.protocol}", config.file, j.line)
        out.append((j.id, table.name, j.mujoco, j.offset * to_rad, int(j.direction)))
    return out


def run(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C / SIGTERM (exit 130); prints the pseudo-terminal's path (and the TCP port) first."""
    config = load_robot_config(robot_of(args.robot))
    specs = servo_specs(config)
    to_rad = DEG if config.units == "deg" else 1.0
    mujoco = {j.name: j.mujoco for j in config.joints}
    initial = {mujoco.get(name, name): value * to_rad for name, value in config.sim.initial.items()}
    baud = args.baud or config.dynamixel.baudrate
    from servotween.sim.emulator import BusSetup, Emulator, ServoSpec
    from servotween.sim.emulator.__main__ import run as serve
    from servotween.sim.emulator.faults import faults_from_options

    try:
        faults = faults_from_options(args.drop, args.corrupt, args.delay_ms, args.silence, args.overload,
                                     args.seed)
        setup = BusSetup(baud=baud, wire_time=args.wire_time, initial=initial, overload_time=args.overload_after)
        emulator = Emulator([ServoSpec(*s) for s in specs], config.sim.model or "builtin:arm", setup=setup,
                            tcp_port=args.tcp, faults=faults)
    except ValueError as exc:
        raise UserError(f"emulate: {exc}") from None
    print(f"servotween: emulating {len(specs)} servo(s) of {config.name!r} at {baud} bit/s "
          f"(Protocol {config.dynamixel.protocol}.0); Ctrl-C stops", file=sys.stderr)
    try:
        serve(emulator)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    return EXIT_OK
