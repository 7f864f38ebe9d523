"""``servotween scan --port P``: list the Dynamixel servos that answer on a port.

Without ``--baud`` every baud rate a robot config may name is tried, without ``--protocol`` both protocols
(Protocol 2.0 by one broadcast PING per rate, Protocol 1.0 by pinging each ID); with ``--robot`` its
``dynamixel`` section's baud rate and protocol are tried first (and its port when ``--port`` is not given).
Each rate and protocol tried is one progress line on stderr. One row per servo found, on stdout: ID, model,
firmware, baud rate, protocol; a baud rate the servo's own Baud Rate item could not confirm ends in ``?`` (see
:mod:`servotween.hardware.scan`). Exit 3 when no servo answers.
"""

from __future__ import annotations

import argparse
import itertools
import sys

from servotween.controller.document.config import BAUDRATES, PROTOCOLS, load_robot_config
from servotween.controller.errors import EXIT_HARDWARE, EXIT_OK, UserError

from servotween.controller.session.backends import scan_bus

HEADER = ("ID", "model", "firmware", "baud", "protocol")
_WIDTHS = (4, 12, 9, 9, 8)


def add_arguments(s: argparse.ArgumentParser) -> None:
    """The ``scan`` subcommand's options."""
    s.add_argument("--port", help="serial port or pyserial URL (socket://HOST:PORT, rfc2217://…); default: the "
                                  "--robot config's dynamixel.port")
    s.add_argument("--robot", help="robot config (a file or a bundled name): its dynamixel baud rate and protocol "
                                   "are tried first")
    s.add_argument("--baud", type=int, nargs="+", action="extend", choices=BAUDRATES, metavar="B",
                   help="baud rate(s) to try (default: all of " + ", ".join(map(str, BAUDRATES)) + ")")
    s.add_argument("--protocol", type=int, nargs="+", action="extend", choices=PROTOCOLS, metavar="1|2",
                   help="protocol(s) to try (default: 2, then 1)")


def _row(cells) -> str:
    return "  ".join(str(c).ljust(w) for c, w in zip(cells, _WIDTHS)).rstrip()


def _first(preferred: int | None, values: list[int]) -> list[int]:
    """``values`` with ``preferred`` moved to the front (when it is among them)."""
    return [preferred] + [v for v in values if v != preferred] if preferred in values else values


def run(args: argparse.Namespace) -> int:
    """Scan, saying on stderr what is tried, and print one row per servo as it is found; exit 3 if none answers."""
    bauds = list(dict.fromkeys(args.baud or BAUDRATES))
    protocols = list(dict.fromkeys(args.protocol or (2, 1)))
    port, latency_ms = args.port, None
    if args.robot is not None:
        dynamixel = load_robot_config(args.robot).dynamixel
        bauds, protocols = _first(dynamixel.baudrate, bauds), _first(dynamixel.protocol, protocols)
        port = port or dynamixel.port
        latency_ms = dynamixel.latency_ms
    if port is None:
        raise UserError("scan: give --port, or a --robot config whose dynamixel.port names one")
    printed: list[object] = []
    steps, step = len(bauds) * len(protocols), itertools.count(1)

    def trying(baud: int, protocol: int) -> None:
        print(f"servotween: scanning {port} at {baud} bit/s, protocol {protocol} ({next(step)} of {steps})",
              file=sys.stderr, flush=True)

    def show(servo) -> None:
        if not printed:
            print(_row(HEADER), flush=True)
        printed.append(servo)
        firmware = "?" if servo.firmware is None else servo.firmware
        model = servo.model or f"#{servo.model_number}"
        baud = f"{servo.baudrate}" if servo.baud_confirmed else f"{servo.baudrate}?"
        print(_row((servo.servo_id, model, firmware, baud, servo.protocol)), flush=True)

    found = scan_bus(port, bauds, protocols, latency_ms=latency_ms, on_found=show, on_try=trying)
    if not found:
        print(f"servotween: no servo answered on {port} at {', '.join(map(str, bauds))} bit/s "
              f"(protocol {' and '.join(map(str, protocols))}); check the power, the wiring and the port",
              file=sys.stderr)
        return EXIT_HARDWARE
    return EXIT_OK
