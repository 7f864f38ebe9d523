"""Byte pipes a host can open: a pseudo-terminal (a serial port to pyserial) and a TCP port (``socket://``)."""

from __future__ import annotations

import errno
import os
import socket
import struct
import sys
import termios
import time
import tty

_SPEEDS = {getattr(termios, name): int(name[1:]) for name in dir(termios)
           if name.startswith("B") and name[1:].isdigit()}
"""termios speed constants → bits per second."""
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform.startswith("linux") else None)
"""The socket option for the kernel's receive time of each read (Linux: 35, not named by every Python)."""
_TIMESPEC = struct.Struct("@qq")


class PtyEndpoint:
    """A pseudo-terminal pair: the host opens :attr:`path`, the emulator reads and writes the master side.

    The slave side is put in raw mode and kept open here, so the host may open and close it at will.
    """

    arrived: float | None = None
    """A pseudo-terminal does not say when its bytes came: None (the reader's clock is all there is)."""

    def __init__(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)

    def fileno(self) -> int:
        return self._master

    def baud(self) -> int | None:
        """The speed the host set on its side of the pseudo-terminal (bit/s), or None if unknown."""
        try:
            return _SPEEDS.get(termios.tcgetattr(self._master)[5])
        except termios.error:
            return None

    def read(self) -> bytes:
        """Whatever arrived (b"" if nothing)."""
        try:
            return os.read(self._master, 65536)
        except BlockingIOError:
            return b""
        except OSError as exc:             # EIO: no reader on the slave side right now
            if exc.errno == errno.EIO:
                return b""
            raise

    def write(self, data: bytes) -> None:
        """Send ``data`` to the host (blocks only if the host stopped reading and the buffer is full)."""
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._master, view)
            except BlockingIOError:
                os.set_blocking(self._master, True)
                n = os.write(self._master, view)
                os.set_blocking(self._master, False)
            view = view[n:]

    def close(self) -> None:
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass


class TcpEndpoint:
    """A TCP server on ``host:port`` (port 0: any free port) taking one client at a time.

    pyserial opens it as ``socket://127.0.0.1:PORT``.
    """

    def __init__(self, port: int = 0, host: str = "127.0.0.1") -> None:
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._server.bind((host, port))
        self._server.listen(1)
        self._server.setblocking(False)
        self.host = host
        self.port = int(self._server.getsockname()[1])
        self.client: socket.socket | None = None
        self.arrived: float | None = None
        """When the bytes of the last :meth:`read` reached the socket (``time.perf_counter`` s, from the
        kernel's receive time), or None if unknown: the emulator's wire model counts from there, not from when
        it got round to reading them."""
        self._stamped = False

    @property
    def url(self) -> str:
        """The pyserial URL of this endpoint."""
        return f"socket://{self.host}:{self.port}"

    def fileno(self) -> int:
        return self.client.fileno() if self.client is not None else self._server.fileno()

    def baud(self) -> int | None:
        """A socket has no line speed: None (every servo hears it)."""
        return None

    def read(self) -> bytes:
        """Accept a waiting client, or what the client sent (b"" if nothing; a closed client is dropped)."""
        if self.client is None:
            try:
                client, _ = self._server.accept()
            except BlockingIOError:
                return b""
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._stamped = False
            if _SO_TIMESTAMPNS is not None:
                try:
                    client.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                    self._stamped = True
                except OSError:
                    pass
            self.client = client
            return b""
        self.arrived = None
        try:
            if self._stamped:
                data, ancillary, _, _ = self.client.recvmsg(65536, socket.CMSG_SPACE(_TIMESPEC.size))
                self.arrived = _arrival(ancillary)
            else:
                data = self.client.recv(65536)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self.client.close()
            self.client = None
        return data

    def write(self, data: bytes) -> None:
        if self.client is None:
            return
        try:
            self.client.setblocking(True)
            self.client.sendall(data)
            self.client.setblocking(False)
        except OSError:
            self.client.close()
            self.client = None

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        self._server.close()


def _arrival(ancillary) -> float | None:
    """The kernel's receive time in ``ancillary`` (SCM_TIMESTAMPNS, wall clock) on ``time.perf_counter``."""
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= _TIMESPEC.size:
            seconds, nanoseconds = _TIMESPEC.unpack_from(data)
            now_ns, perf = time.time_ns(), time.perf_counter()
            return perf - (now_ns - (seconds * 1_000_000_000 + nanoseconds)) * 1e-9
    return None
