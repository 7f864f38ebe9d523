"""The emulator: a :class:`~.bus.Bus` served on a pseudo-terminal and a TCP port, with realistic timing.

Each status packet is due after its servo's Return Delay Time (and an injected delay); with ``wire_time``
every byte also takes 10 bits at the bus's baud rate in both directions, so a host sees the timing of a real
half-duplex bus; on TCP a packet's bytes count from the kernel's receive time, not from when the emulator got
round to reading them. Physics runs in real time in the emulator's thread, or in lock-step
(``realtime=False``): then simulated time moves only by :meth:`Emulator.advance`.

In real time a packet is answered at once from the servos' latest state, as a real servo answers from the
present values it last sampled: physics is not stepped between a packet's arrival and its reply. It is stepped
while no packet is waiting, one piece at a time (up to the next firmware pass), so it trails the wall clock by
about one physics step (1 ms) when the host leaves the bus idle that long between packets, and a packet that
comes in meanwhile waits for one piece at most. When physics trails by more than :data:`MAX_LAG_S` (a host that
leaves the bus no idle time), it also steps while a computed reply waits for its due time, as long as more than
:data:`WAIT_MARGIN_S` of that wait is left; a reply is never held back for it. :meth:`Emulator.timing` reports
how late the replies went out and how far the servos' state trailed the wall clock.
"""

from __future__ import annotations

import atexit
import math
import os
import select
import threading
import time
from typing import Callable, Sequence

from .bus import Bus, BusSetup
from .faults import Faults
from .spec import ServoSpec
from .transport import PtyEndpoint, TcpEndpoint

IDLE_S = 0.0005
"""Longest wait for input in one pass of the serving loop (s)."""
MAX_LAG_S = 0.002
"""Physics trailing the wall clock by more than this (s) also steps while a reply waits for its due time."""
WAIT_MARGIN_S = 0.0003
"""... but only while more than this (s) of the wait is left (a piece of physics takes tens of µs)."""
CATCH_UP_S = 0.02
"""Physics trailing by more than this (s) when a packet arrives is brought up to date before that packet is
handled (a host flooding the bus with writes, or an emulator that was not scheduled for a while)."""
TIMING_SAMPLES = 1 << 20
"""At most this many replies (and packets) are kept for :meth:`Emulator.timing` between two reports."""
SWITCH_INTERVAL_S = 0.0002
"""A thread switch interval (s) for a process that runs an emulator thread beside its host: a host thread that
busy-polls its port (the SDK does) holds the interpreter for up to Python's default 5 ms at a time, which delays
every reply by as much. The emulator does not set it (it is the process's setting, not the emulator's): a
caller that wants prompt replies calls ``sys.setswitchinterval(SWITCH_INTERVAL_S)`` itself (the test suite
does)."""
STALE_S = 0.02
"""A partial packet left unfinished this long is dropped (a servo's inter-byte timeout, generously)."""
SPIN_S = 0.0003
"""A reply's wait sleeps until this long (s) before it is due, then spins: sleeping gives the core to the host
(which may share it), and a sleep overshoots by tens of µs, more on a busy machine."""


def _wait_until(t: float) -> None:
    """Sleep, then yield-spin (the last :data:`SPIN_S`), until ``time.perf_counter()`` reaches ``t``."""
    while True:
        remaining = t - time.perf_counter()
        if remaining <= 0:
            return
        time.sleep(remaining - SPIN_S if remaining > SPIN_S + 1e-4 else 0)


class Emulator:
    """A Dynamixel bus of physics-driven servos a real host can talk to.

    Args:
        servos: the servos (ID, model, MJCF joint, offset, direction).
        model: the MJCF robot the joints belong to (``builtin`` = the bundled arm).
        setup: the bus's speed (for the wire time and the servos' Baud Rate items), whether every byte takes its
            wire time, the start pose, the servos' overload time (:class:`~.bus.BusSetup`; None: its defaults).
        realtime: physics follows the wall clock; False = lock-step, moved by :meth:`advance`.
        pty: serve on a pseudo-terminal (:attr:`port`).
        tcp_port: also serve on this TCP port on 127.0.0.1 (0: any free port; None: no TCP).
        faults: what to inject (:attr:`faults` can be changed while running).

    Use as a context manager, or :meth:`start` / :meth:`stop`; :meth:`serve_forever` runs in the caller's
    thread instead.
    """

    def __init__(self, servos: Sequence[ServoSpec], model: str | os.PathLike = "builtin", *,
                 setup: BusSetup | None = None, realtime: bool = True, pty: bool = True,
                 tcp_port: int | None = None, faults: Faults | None = None):
        self.bus = Bus(servos, model, setup, faults)
        self.realtime = realtime
        self.wire_time = self.bus.setup.wire_time
        self.byte_time = 10.0 / self.bus.setup.baud
        self._endpoints: list[PtyEndpoint | TcpEndpoint] = []
        self._pty = PtyEndpoint() if pty else None
        self._tcp = TcpEndpoint(tcp_port) if tcp_port is not None else None
        self._endpoints = [e for e in (self._pty, self._tcp) if e is not None]
        if not self._endpoints:
            raise ValueError("the emulator needs a pseudo-terminal or a TCP port")
        self._decoders = {id(e): self.bus.decoder() for e in self._endpoints}
        self._first_byte = {id(e): 0.0 for e in self._endpoints}
        self._last_byte = {id(e): 0.0 for e in self._endpoints}
        self._wire_free = {id(e): 0.0 for e in self._endpoints}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = time.perf_counter()
        self._sim_time = 0.0
        self._loops = 0
        self._loop_cv = threading.Condition()
        self.packets = 0
        """Instruction packets handled so far."""
        self._late: list[float] = []           # per reply: when it was written minus when it was due (s)
        self._lag: list[float] = []            # per packet (real time): wall clock minus the servos' state (s)
        self._pieces: list[float] = []         # per piece of physics stepped while serving (s of host time)
        self._catch_ups = 0
        self._timing_requests: list[Callable[[dict[str, float]], None]] = []

    # -- public ------------------------------------------------------------------------------------------

    @property
    def port(self) -> str | None:
        """The pseudo-terminal's path (what a host opens as its serial port)."""
        return self._pty.path if self._pty is not None else None

    @property
    def tcp_port(self) -> int | None:
        """The TCP port (open ``socket://127.0.0.1:PORT``)."""
        return self._tcp.port if self._tcp is not None else None

    @property
    def url(self) -> str | None:
        """``socket://127.0.0.1:PORT`` when serving TCP."""
        return self._tcp.url if self._tcp is not None else None

    @property
    def faults(self) -> Faults:
        """The live fault plan."""
        return self.bus.faults

    @property
    def physics(self):
        """The :class:`~.physics.Physics` behind the servos."""
        return self.bus.physics

    def servo(self, dxl_id: int):
        """The emulated :class:`~.servo.Servo` configured with ID ``dxl_id``."""
        return self.bus.by_id(dxl_id)

    def now(self) -> float:
        """Emulator time (s): wall seconds since start, or simulated seconds in lock-step."""
        return time.perf_counter() - self._t0 if self.realtime else self._sim_time

    def sync(self, timeout: float = 1.0) -> None:
        """Wait until the bytes the host has sent so far are handled (its writes without replies, too)."""
        if self._thread is None or not self._thread.is_alive():
            return
        with self._loop_cv:
            target = self._loops + 2                 # a whole iteration that started after this call
            self._loop_cv.wait_for(lambda: self._loops >= target or self._stop.is_set(), timeout)

    def advance(self, seconds: float) -> None:
        """Lock-step only: handle what the host sent so far, then move simulated time (physics, present
        values, watchdogs) on by ``seconds``."""
        if self.realtime:
            raise RuntimeError("advance() is for a lock-step emulator (realtime=False)")
        self.sync()
        self._sim_time += seconds
        self.bus.advance(self._sim_time)

    def timing(self, reset: bool = True) -> dict[str, float]:
        """How the replies kept their time since the last reset (seconds; NaN where there was nothing).

        Keys: ``replies`` (how many), ``late_p50``, ``late_p99``, ``late_max`` (when a reply was written minus
        when it was due: the request's and the reply's bytes on the wire, the Return Delay Time and any injected
        delay after the request's first byte); in real time ``lag_p50``, ``lag_p99``, ``lag_max`` (how far the
        servos' state trailed the wall clock when a packet was handled), ``piece_p99``, ``piece_max`` (host time
        of one piece of physics: how long a packet arriving during one may wait unseen), ``catch_ups``
        (packets handled only after physics caught up, see :data:`CATCH_UP_S`).
        """
        late, lag, pieces, catch_ups = self._late, self._lag, self._pieces, self._catch_ups
        if reset:
            self._late, self._lag, self._pieces, self._catch_ups = [], [], [], 0
        out: dict[str, float] = {"replies": float(len(late))}
        for name, values, qs in (("late", late, (50, 99, 100)), ("lag", lag, (50, 99, 100)),
                                 ("piece", pieces, (99, 100))):
            ordered = sorted(values)
            for q in qs:
                key = f"{name}_{'max' if q == 100 else f'p{q}'}"
                out[key] = ordered[min(len(ordered) - 1, (q * len(ordered)) // 100)] if ordered else math.nan
        out["catch_ups"] = float(catch_ups)
        return out

    def request_timing(self, callback: Callable[[dict[str, float]], None]) -> None:
        """Have the serving loop call ``callback`` with :meth:`timing` between two packets (safe from a signal
        handler: a report never splits a packet from its reply)."""
        self._timing_requests.append(callback)

    def start(self) -> "Emulator":
        """Serve in a background thread; returns self."""
        if self._thread is None:
            self._t0 = time.perf_counter()
            self._thread = threading.Thread(target=self.serve_forever, name="dynamixel-emulator", daemon=True)
            self._thread.start()
            atexit.register(self.stop)      # never left stepping MuJoCo while the interpreter shuts down
        return self

    def stop(self) -> None:
        """Stop serving and close the pseudo-terminal and socket. Safe to call twice."""
        self._stop.set()
        atexit.unregister(self.stop)
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5)
        self._thread = None
        for e in self._endpoints:
            e.close()
        self._endpoints = []

    def __enter__(self) -> "Emulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- the loop ----------------------------------------------------------------------------------------

    def serve_forever(self) -> None:
        """Serve until :meth:`stop` (or until the endpoints are closed)."""
        while not self._stop.is_set():
            endpoints = list(self._endpoints)
            if not endpoints:
                return
            try:
                ready, _, _ = select.select(endpoints, [], [], self._idle_wait())
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                raise
            if ready:
                if self.realtime and self._trails() > CATCH_UP_S:
                    self._catch_ups += 1
                    self.bus.advance(self.now())
                for endpoint in ready:
                    self._serve(endpoint)
            elif self.realtime:
                self._piece()
            self._drop_stale(endpoints)
            while self._timing_requests:
                self._timing_requests.pop(0)(self.timing())
            with self._loop_cv:
                self._loops += 1
                self._loop_cv.notify_all()

    def _trails(self) -> float:
        """How far (s) the servos' state trails the wall clock (real time)."""
        return self.now() - self.bus.sampled

    def _idle_wait(self) -> float:
        """How long to wait for input: in real time until the next physics step is due, at most :data:`IDLE_S`."""
        if not self.realtime:
            return IDLE_S
        return min(max(self.bus.physics.timestep - self._trails(), 0.0), IDLE_S)

    def _piece(self) -> None:
        """Step physics towards the wall clock, up to the next firmware pass at most (and run that pass)."""
        bus = self.bus
        now = self.now()
        if now - bus.sampled < 0.5 * bus.physics.timestep:
            return
        start = time.perf_counter()
        bus.advance(min(now, bus.next_pass))
        if len(self._pieces) < TIMING_SAMPLES:
            self._pieces.append(time.perf_counter() - start)

    def _wait(self, t: float) -> None:
        """Wait until ``time.perf_counter()`` reaches ``t``; physics that trails by more than :data:`MAX_LAG_S`
        takes pieces of the wait while more than :data:`WAIT_MARGIN_S` of it is left."""
        if self.realtime and self._trails() > MAX_LAG_S:
            timestep = self.bus.physics.timestep
            while self._trails() >= timestep and t - time.perf_counter() > WAIT_MARGIN_S:
                self._piece()
        _wait_until(t)

    def _drop_stale(self, endpoints) -> None:
        now = time.perf_counter()
        for e in endpoints:
            decoder = self._decoders[id(e)]
            if decoder.pending and now - self._last_byte[id(e)] > STALE_S:
                decoder.clear()

    def _serve(self, endpoint) -> None:
        key = id(endpoint)
        data = endpoint.read()
        if not data:
            return
        arrived = time.perf_counter()
        if endpoint.arrived is not None:            # when the bytes came, not when the loop got to them
            arrived = min(arrived, endpoint.arrived)
        decoder = self._decoders[key]
        if not decoder.pending:
            self._first_byte[key] = arrived
        self._last_byte[key] = arrived
        baud = endpoint.baud()                      # the line's speed, read once for what arrived together
        for packet in decoder.feed(data):
            end = arrived
            if self.wire_time:                      # its bytes follow its first byte, or the packet before it
                start = max(self._first_byte[key], self._wire_free[key])
                end = max(arrived, start + len(packet.raw) * self.byte_time)
            if self.realtime and len(self._lag) < TIMING_SAMPLES:   # answered from the latest state as it
                self._lag.append(self._trails())                     # is, physics not stepped first
            replies = self.bus.handle(packet, baud, self.now() if self.realtime else None)
            self.packets += 1
            t = end
            delay = self.faults.delay
            out = []
            for reply in replies:                   # back to back, each after its return delay
                t += reply.delay + delay
                if self.wire_time:
                    t += len(reply.data) * self.byte_time
                mangled = self.faults.mangle(reply.data)
                if mangled is not None:
                    out.append(mangled)
            if out:                                 # the host gets them when the last would be complete:
                self._wait(t)                       # the same moment for a host reading them in turn
                endpoint.write(b"".join(out))
                if len(self._late) < TIMING_SAMPLES:
                    self._late.append(time.perf_counter() - t)
            self._wire_free[key] = t                # the bus is busy until the last status packet is out
            self._first_byte[key] = arrived         # the rest of the chunk came with this one
