"""Opening the serial port for dynamixel-sdk: any pyserial URL, and reply timeouts from the real latency.

dynamixel-sdk's ``PortHandler`` opens ``serial.Serial(name)`` itself (no ``socket://``) and waits
``bytes × byte time + 2 × 16 ms + 2 ms`` for every reply, 16 ms being a USB adapter's default latency timer.
:class:`UrlPortHandler` opens with ``serial.serial_for_url`` instead (a device path, a pseudo-terminal,
``socket://`` and ``rfc2217://`` alike) and waits ``bytes × byte time + 2 × latency + slack``, the latency
being what :func:`adapter_latency` finds for the port; on a network URL (``socket://``, ``rfc2217://``), where a
serial server and perhaps its own USB adapter sit between, it is measured once the servos answer
(:func:`measure_network_latency`: half the median PING round trip beyond the bytes' wire time).
"""

from __future__ import annotations

import math
import os
import select
import socket
import sys
import time
from dataclasses import dataclass
from typing import Callable

import serial
from dynamixel_sdk import PortHandler
from serial.urlhandler.protocol_socket import Serial as SocketSerial

try:
    from serial.serialposix import Serial as PosixSerial
except ImportError:                         # not a POSIX system: every port is read as dynamixel-sdk reads it
    PosixSerial = type(None)

from servotween.controller.errors import BackendError

from .protocol import first_reply_bytes

SLACK_S = 1.5e-3
"""Time (s) a reply may take beyond its bytes on the wire and the adapter's latency (the servo's processing)
before it counts as missing, on a serial device. (A host that is late itself finds the reply waiting.)"""
PROGRAM_SLACK_S = 0.01
"""The same on a pseudo-terminal or a network URL: a program answers there (an emulator, a serial server),
and a busy machine may not run it for a few milliseconds. Only missing replies cost this wait."""
READ_SPIN_S = 2e-4
"""Waiting for a reply, the port polls (returns at once to the SDK's loop) from this long (s) before the reply's
first status packet could be in; before that it sleeps in ``select`` until bytes come (a wake-up takes tens of
µs)."""
PATIENT_SLACK_S = 0.1
"""The slack of transactions that are not timed (start-up, torque, scan): a slow reply is waited for rather
than retried."""
ASSUMED_LATENCY_MS = 16.0
"""Latency (ms) assumed for a USB-serial adapter whose latency timer cannot be read (FTDI's default)."""
DEFAULT_RETURN_DELAY_S = 500e-6
"""A servo's factory Return Delay Time (250 × 2 µs), assumed until the backend has set its own."""
RFC2217_POLL_S = 0.2e-3
"""On ``rfc2217://`` a read waits up to this long (s) for bytes instead of returning at once: pyserial's RFC 2217
client receives in a thread of its own, which the SDK's polling loop would otherwise keep from running for
Python's thread switch interval (5 ms) at a time."""
SYSFS_LATENCY = "/sys/bus/usb-serial/devices/{name}/latency_timer"
"""Where Linux shows a USB-serial adapter's latency timer (ms)."""


@dataclass(frozen=True)
class Latency:
    """How long the adapter holds received bytes before handing them to the host.

    Attributes:
        ms: the latency (ms).
        source: where the figure comes from, for messages (``the adapter's latency timer``, ``assumed``, …).
        timer_path: the Linux sysfs file of a USB adapter's latency timer, or None.
        program: a program answers at the other end (a pseudo-terminal or a network URL), not a serial line.
        network: a network URL (``socket://``, ``rfc2217://``): the latency is measured once open.
    """

    ms: float
    source: str
    timer_path: str | None = None
    program: bool = False
    network: bool = False

    @property
    def slack_s(self) -> float:
        """The reply slack for this kind of port: :data:`SLACK_S` or :data:`PROGRAM_SLACK_S`."""
        return PROGRAM_SLACK_S if self.program else SLACK_S

    def warning(self) -> str | None:
        """A one-line fix when the latency is above 1 ms (and not the config's own figure), else None."""
        if self.ms <= 1.0 or self.source == "configured":
            return None
        if self.network:
            return (f"replies over the network take {2 * self.ms:g} ms beyond their bytes on the wire ({self.source}), "
                    f"so every transaction waits that long; where the serial server has a USB adapter, set its "
                    f"latency timer to 1 ms there, or give `dynamixel.latency_ms` in the robot config")
        if self.timer_path is not None:
            name = os.path.basename(os.path.dirname(self.timer_path))
            return (f"the USB adapter's latency timer ({self.timer_path}) is {self.ms:g} ms, so every reply waits "
                    f"up to {self.ms:g} ms; set it to 1 ms: `echo 1 | sudo tee {self.timer_path}` (to keep it, a "
                    f"udev rule: ACTION==\"add\", SUBSYSTEM==\"usb-serial\", KERNEL==\"{name}\", "
                    f"ATTR{{latency_timer}}=\"1\")")
        return (f"the adapter's latency is {self.source} to be {self.ms:g} ms, so every reply may wait that long; "
                f"set the adapter's latency timer to 1 ms (FTDI driver settings) and `dynamixel.latency_ms: 1` in "
                f"the robot config")


def is_url(port: str) -> bool:
    """``socket://``, ``rfc2217://``, ``loop://`` and other pyserial URLs."""
    return "://" in port


def adapter_latency(port: str, configured_ms: float | None = None) -> Latency:
    """The latency of ``port``'s adapter: the config's figure, else the USB latency timer (Linux), else a
    pseudo-terminal's or a URL's 0, else a CDC-ACM device's 1 ms USB frame, else :data:`ASSUMED_LATENCY_MS`."""
    timer = None
    real = "" if is_url(port) else os.path.realpath(port)
    program = is_url(port) or real.startswith("/dev/pts/") or os.path.basename(real).startswith("pty")
    if not is_url(port) and sys.platform.startswith("linux"):
        path = SYSFS_LATENCY.format(name=os.path.basename(real))
        if os.path.exists(path):
            timer = path
    if configured_ms is not None:
        return Latency(float(configured_ms), "configured", timer, program)
    if timer is not None:
        ms = read_latency_timer(timer)
        if ms is not None:
            return Latency(ms, "the adapter's latency timer", timer)
    if is_url(port):
        return Latency(0.0, "a network port", program=True, network=True)
    if program:
        return Latency(0.0, "a pseudo-terminal", program=True)
    if os.path.basename(real).startswith("ttyACM"):
        return Latency(1.0, "a USB CDC-ACM device (1 ms frames)")
    return Latency(ASSUMED_LATENCY_MS, "assumed")


def read_latency_timer(path: str) -> float | None:
    """The latency timer (ms) in a sysfs file, or None if it cannot be read."""
    try:
        with open(path) as f:
            return float(f.read().strip())
    except (OSError, ValueError):
        return None


NETWORK_PINGS = 7
"""PINGs timed to measure a network port's latency (their median counts: a stall of the machine is not it)."""


def measure_network_latency(ping: Callable[[], bool], wire_s: float, return_delay_s: float,
                            pings: int = NETWORK_PINGS) -> Latency | None:
    """A network port's latency from timed PINGs: half of the median round trip beyond the bytes' wire time
    (``wire_s``, request and reply) and the servo's Return Delay Time, rounded up to 0.1 ms; None when fewer than
    half the PINGs were answered.

    Args:
        ping: sends one PING and returns whether it was answered.
    """
    trips = []
    for _ in range(pings):
        start = time.perf_counter()
        if ping():
            trips.append(time.perf_counter() - start)
    if 2 * len(trips) < pings:
        return None
    trips.sort()
    excess = max(0.0, trips[len(trips) // 2] - wire_s - return_delay_s)
    ms = math.ceil(excess / 2 * 1e4) / 10
    return Latency(ms, f"measured: the median of {len(trips)} PINGs", program=True, network=True)


class UrlPortHandler(PortHandler):
    """dynamixel-sdk's port, opened with ``serial.serial_for_url``, timing replies on the real latency.

    Args:
        url: device path, pseudo-terminal or pyserial URL.
        latency_s: the adapter's latency (s) (see :func:`adapter_latency`).
        slack_s: see :data:`SLACK_S`.

    Attributes:
        return_delay_s: the servos' Return Delay Time (s), added to every reply timeout the SDK sets; the
            factory default until the backend has written its own.

    Times are read from ``time.perf_counter`` (the SDK uses the wall clock, which may jump).
    """

    is_open: bool
    is_using: bool
    packet_start_time: float
    packet_timeout: float

    def __init__(self, url: str, latency_s: float = 0.0, slack_s: float = SLACK_S):
        super().__init__(url)
        self.latency_s = float(latency_s)
        self.slack_s = float(slack_s)
        self.byte_s = 10.0 / self.baudrate
        self.return_delay_s = DEFAULT_RETURN_DELAY_S
        self._network_purge = False
        self._grace_used = False
        self._fd: int | None = None
        self._wire_free = 0.0               # when the bytes written so far are all on the wire (perf_counter s)
        self._reply_at = 0.0                # the earliest the awaited reply can be in

    # -- the SDK's hooks -------------------------------------------------------------------------------

    def setBaudRate(self, baudrate: int) -> bool:  # noqa: N802 (the SDK's name)
        """Open (or reopen) at ``baudrate``; any rate the adapter takes (the SDK's list stops at 4 Mbps)."""
        if baudrate <= 0:
            return False
        self.baudrate = int(baudrate)
        return self.setupPort(self.baudrate)

    def setupPort(self, cflag_baud: int) -> bool:  # noqa: N802
        if self.is_open:
            self.closePort()
        rfc2217 = self.port_name.lower().startswith("rfc2217://")
        self.ser = serial.serial_for_url(self.port_name, baudrate=self.baudrate, bytesize=serial.EIGHTBITS,
                                         timeout=RFC2217_POLL_S if rfc2217 else 0)
        self._network_purge = rfc2217
        sock = getattr(self.ser, "_socket", None)        # socket:// and rfc2217://: no Nagle delay, or
        if sock is not None:                              # each short packet waits for the last one's ACK
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.is_open = True
        self.ser.reset_input_buffer()
        # A file descriptor that select() can wait on for the bytes pyserial reads: a device or pseudo-terminal
        # (serialposix) and socket://; not rfc2217://, whose bytes a reader thread takes off its socket.
        self._fd = self.ser.fileno() if isinstance(self.ser, (PosixSerial, SocketSerial)) else None
        self.byte_s = 10.0 / self.baudrate
        self.tx_time_per_byte = 1000.0 * self.byte_s           # ms, as the SDK keeps it
        return True

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802
        """Wait for a reply of ``packet_length`` bytes: its wire time, the return delay, twice the latency and
        the slack."""
        self.expect(packet_length, self.return_delay_s)

    def getCurrentTime(self) -> float:  # noqa: N802
        return time.perf_counter() * 1000.0

    def isPacketTimeout(self) -> bool:  # noqa: N802
        """Whether the awaited reply's time is up; not while bytes are waiting to be read, once per reply. The SDK
        asks after a read that found nothing: had this thread been descheduled in between (a busy machine,
        another thread holding the interpreter), the reply may have arrived meanwhile, and it counts."""
        if self.getCurrentTime() - self.packet_start_time <= self.packet_timeout:
            return False
        if not self._grace_used and self.ser.in_waiting:
            self._grace_used = True
            return False
        self.packet_timeout = 0.0
        return True

    def setPacketTimeoutMillis(self, msec: float) -> None:  # noqa: N802
        self._grace_used = False
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = msec

    def clearPort(self) -> None:  # noqa: N802
        """Drop the bytes received and not read (the SDK does before every packet it sends). On ``rfc2217://``
        they are read out here: pyserial's purge is a request to the server that waits for its answer in 50 ms
        sleeps, which would cost every packet 50 ms."""
        if self._network_purge:
            waiting = self.ser.in_waiting
            if waiting:
                self.ser.read(waiting)
        else:
            self.ser.reset_input_buffer()

    def readPort(self, length: int) -> bytes:  # noqa: N802
        """Up to ``length`` bytes of what has arrived. The SDK calls this in a loop until the reply is in or
        its timeout runs out; the reply cannot be in before our bytes and its first status packet have crossed
        the wire (:meth:`writePort`), so until :data:`READ_SPIN_S` before that moment this waits in ``select``
        for bytes instead of returning at once, leaving the core to other work (the servos' emulator, say);
        from then on it returns at once, as dynamixel-sdk's port does, so the reply is taken as soon as it is
        in."""
        data = self.ser.read(length)
        if data or self._fd is None:
            return data
        now = time.perf_counter()
        wait = min(self._reply_at - READ_SPIN_S, self.packet_start_time / 1000.0 + self.packet_timeout / 1000.0) - now
        if wait > 0:
            select.select((self._fd,), (), (), wait)
            return self.ser.read(length)
        return data

    def writePort(self, packet) -> int:  # noqa: N802
        """Send ``packet``; its bytes are on the wire after those sent before it, and its reply cannot be in
        before its first status packet has crossed the wire after them (for :meth:`readPort`)."""
        now = time.perf_counter()
        self._wire_free = max(now, self._wire_free) + len(packet) * self.byte_s
        self._reply_at = (self._wire_free + first_reply_bytes(packet) * self.byte_s + self.return_delay_s
                          + self.latency_s)
        return self.ser.write(packet)

    # -- ours --------------------------------------------------------------------------------------------

    @property
    def wire_free(self) -> float:
        """When (``time.perf_counter`` s) the bytes written so far will all have crossed the wire."""
        return self._wire_free

    def reply_time(self, nbytes: int, extra_s: float = 0.0) -> float:
        """Seconds to wait for ``nbytes`` of replies (plus ``extra_s``: return delays) before giving up."""
        return nbytes * self.byte_s + extra_s + 2.0 * self.latency_s + self.slack_s

    def expect(self, nbytes: int, extra_s: float = 0.0) -> None:
        """Start the reply timeout for ``nbytes`` (see :meth:`reply_time`) from now."""
        self._grace_used = False
        self.packet_start_time = time.perf_counter() * 1000.0
        self.packet_timeout = 1000.0 * self.reply_time(nbytes, extra_s)

    def close(self) -> None:
        """Close the port if open; safe to call twice."""
        if self.is_open and self.ser is not None:
            try:
                self.ser.close()
            finally:
                self.is_open = False
                self._fd = None
        self.is_using = False


def open_port(url: str, baudrate: int, latency: Latency, slack_s: float | None = None
              ) -> tuple[UrlPortHandler, Latency]:
    """Open ``url`` at ``baudrate``. A USB adapter whose latency timer is above 1 ms is first asked for
    low-latency mode (Linux's FTDI driver then sets the timer to 1 ms); the latency is read again after.

    Args:
        slack_s: the reply slack; None: the port kind's (:attr:`Latency.slack_s`).

    Returns:
        the open port and the latency its timeouts use.

    Raises:
        BackendError: the port cannot be opened.
    """
    port = UrlPortHandler(url, latency.ms / 1000.0, latency.slack_s if slack_s is None else slack_s)
    try:
        port.setBaudRate(baudrate)
    except (serial.SerialException, OSError, ValueError) as e:
        raise BackendError(f"cannot open port {url!r}: {e}") from None
    if latency.timer_path is not None and latency.ms > 1.0 and latency.source != "configured":
        try:
            port.ser.set_low_latency_mode(True)
        except (AttributeError, OSError, ValueError, NotImplementedError, serial.SerialException):
            pass
        ms = read_latency_timer(latency.timer_path)
        if ms is not None and ms != latency.ms:
            latency = Latency(ms, latency.source, latency.timer_path, latency.program)
            port.latency_s = ms / 1000.0
    return port, latency
