"""``servotween scan --port P``: list the Dynamixel servos that answer on a port.

Without ``--baud`` every baud rate a robot config may name is tried, without ``--protocol`` both protocols
(Protocol 2.0 by one broadcast PING per rate, Protocol 1.0 by pinging each ID). One row per servo found:
ID, model, firmware, baud rate, protocol; a baud rate the servo's own Baud Rate item could not confirm ends
in ``?`` (see :mod:`servotween.hardware.scan`). Exit 3 when no servo answers.
"""

from __future__ import annotations

import argparse
import sys

from servotween.controller.document.config import BAUDRATES, PROTOCOLS
from servotween.controller.errors import EXIT_HARDWARE, EXIT_OK

from .backends import scan_bus

HEADER = ("ID", "model", "firmware", "baud", "protocol")
_WIDTHS = (4, 12, 9, 9, 8)


def add_arguments(s: argparse.ArgumentParser) -> None:
    """The ``scan`` subcommand's options."""
    s.add_argument("--port", required=True, help="serial port or pyserial URL (socket://HOST:PORT, rfc2217://…)")
    s.add_argument("--baud", type=int, nargs="+", action="extend", choices=BAUDRATES, metavar="B",
                   help="baud rate(s) to try (default: all of " + ", ".join(map(str, BAUDRATES)) + ")")
    s.add_argument("--protocol", type=int, nargs="+", action="extend", choices=PROTOCOLS, metavar="1|2",
                   help="protocol(s) to try (default: 2, then 1)")


def _row(cells) -> str:
    return "  ".join(str(c).ljust(w) for c, w in zip(cells, _WIDTHS)).rstrip()


def run(args: argparse.Namespace) -> int:
    """Scan and print one row per servo as it is found; exit 3 if none answers."""
    bauds = list(dict.fromkeys(args.baud or BAUDRATES))
    protocols = list(dict.fromkeys(args.protocol or (2, 1)))
    printed: list[object] = []

    def show(servo) -> None:
        if not printed:
            print(_row(HEADER), flush=True)
        printed.append(servo)
        firmware = "?" if servo.firmware is None else servo.firmware
        model = servo.model or f"#{servo.model_number}"
        baud = f"{servo.baudrate}" if servo.baud_confirmed else f"{servo.baudrate}?"
        print(_row((servo.servo_id, model, firmware, baud, servo.protocol)), flush=True)

    found = scan_bus(args.port, bauds, protocols, on_found=show)
    if not found:
        print(f"servotween: no servo answered on {args.port} at {', '.join(map(str, bauds))} bit/s "
              f"(protocol {' and '.join(map(str, protocols))}); check the power, the wiring and the port",
              file=sys.stderr)
        return EXIT_HARDWARE
    return EXIT_OK
