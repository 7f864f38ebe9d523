"""``python -m servotween.sim.emulator``: run an emulator in this process until Ctrl-C or SIGTERM.

Prints ``pty PATH`` and, with ``--tcp``, ``tcp PORT`` (one line each, flushed) and then ``ready``. On SIGUSR1 it
prints one line ``timing KEY=VALUE ...`` (:meth:`Emulator.timing`, seconds) and starts counting afresh.
"""

from __future__ import annotations

import argparse
import signal
import sys

from .bus import BusSetup
from .emulator import Emulator
from .faults import Faults, faults_from_options
from .spec import ServoSpec


def parser() -> argparse.ArgumentParser:
    """The options (``servotween emulate`` declares the same bus and fault flags)."""
    p = argparse.ArgumentParser(prog="python -m servotween.sim.emulator", description=__doc__)
    p.add_argument("--servo", action="append", required=True, type=ServoSpec.parse,
                   metavar="ID:MODEL:JOINT[:OFFSET_RAD[:DIRECTION]]", help="one emulated servo (repeat)")
    p.add_argument("--model", default="builtin", help="MJCF robot (default: the bundled arm)")
    add_options(p)
    return p


def add_options(p: argparse.ArgumentParser) -> None:
    """Bus, timing and fault options."""
    p.add_argument("--tcp", type=int, metavar="PORT", help="also serve on 127.0.0.1:PORT (0: any free port)")
    p.add_argument("--baud", type=int, default=1_000_000, help="bus speed in bits/s (default 1000000)")
    p.add_argument("--wire-time", action="store_true", help="every byte takes 10 bits at the baud rate")
    p.add_argument("--drop", type=float, default=0.0, metavar="P", help="lose this fraction of replies")
    p.add_argument("--corrupt", type=float, default=0.0, metavar="P", help="corrupt this fraction of replies")
    p.add_argument("--delay-ms", type=float, default=0.0, metavar="MS", help="extra delay before every reply")
    p.add_argument("--silence", action="append", default=[], metavar="ID:START:SECONDS",
                   help="servo ID hears and answers nothing from START for SECONDS (repeat)")
    p.add_argument("--overload", action="append", default=[], metavar="ID:AT",
                   help="servo ID raises an overload (torque off, alert) at AT seconds (repeat)")
    p.add_argument("--overload-after", type=float, default=float("inf"), metavar="S",
                   help="overload shutdown after S seconds of saturated effort (default: never)")
    p.add_argument("--seed", type=int, default=0, help="random seed of drop/corrupt")


def faults_from(args: argparse.Namespace) -> Faults:
    """The :class:`Faults` the options describe; ValueError on a malformed one."""
    return faults_from_options(args.drop, args.corrupt, args.delay_ms, args.silence, args.overload, args.seed)


def run(emulator: Emulator, out=sys.stdout) -> None:
    """Print where the emulator listens, then serve until SIGINT/SIGTERM (KeyboardInterrupt propagates)."""

    def _term(signum, frame):
        raise KeyboardInterrupt

    def _timing(signum, frame):
        emulator.request_timing(lambda timing: print(timing_line(timing), file=out, flush=True))

    # SIGINT too: a program started in the background of a script inherits SIGINT ignored, and Python then
    # leaves it ignored, so Ctrl-C / kill -INT would not stop the emulator. Both before "ready" is printed, so
    # a signal sent on reading it is not lost.
    previous = {sig: signal.signal(sig, _term) for sig in (signal.SIGINT, signal.SIGTERM)}
    previous[signal.SIGUSR1] = signal.signal(signal.SIGUSR1, _timing)
    try:
        if emulator.port:
            print(f"pty {emulator.port}", file=out, flush=True)
        if emulator.tcp_port is not None:
            print(f"tcp {emulator.tcp_port}", file=out, flush=True)
        print("ready", file=out, flush=True)
        emulator.serve_forever()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        emulator.stop()


def timing_line(timing: dict[str, float]) -> str:
    """``timing replies=N late_p50=S ...``: what SIGUSR1 prints (:func:`parse_timing` reads it back)."""
    return "timing " + " ".join(f"{k}={v:.9g}" for k, v in timing.items())


def parse_timing(line: str) -> dict[str, float]:
    """The dictionary of a :func:`timing_line`."""
    words = line.split()
    if not words or words[0] != "timing":
        raise ValueError(f"not a timing line: {line!r}")
    return {k: float(v) for k, _, v in (w.partition("=") for w in words[1:])}


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        faults = faults_from(args)
        setup = BusSetup(baud=args.baud, wire_time=args.wire_time, overload_time=args.overload_after)
        emulator = Emulator(args.servo, args.model, setup=setup, tcp_port=args.tcp, faults=faults)
    except ValueError as exc:
        print(f"emulator: {exc}", file=sys.stderr)
        return 2
    try:
        run(emulator)
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
