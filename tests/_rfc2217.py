"""An RFC 2217 serial server for tests: pyserial's ``PortManager`` bridging TCP clients to a serial port (the
emulator's pseudo-terminal), as pyserial's examples/rfc2217_server.py does, in threads of the test.

A client opens ``rfc2217://127.0.0.1:PORT``; the line settings it asks for (the baud rate above all) are applied
to the pseudo-terminal, where the emulator reads them, so a servo listening at another rate does not hear.
"""

from __future__ import annotations

import socket
import threading

import serial
import serial.rfc2217


class _PtySerial(serial.Serial):
    """A pseudo-terminal as a serial port without modem lines (a pty has none: the ioctls fail), as an RS-485
    serial server reports them: CTS and DSR on, RI and CD off; DTR, RTS and break requests are ignored."""

    def _update_dtr_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_break_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return False


class Rfc2217Server:
    """Serve ``device`` (a serial port path) over RFC 2217 on 127.0.0.1, one client at a time.

    Attributes:
        url: ``rfc2217://127.0.0.1:PORT``.
        connections: how many clients have connected so far.
        baudrates: every baud rate a client has set, in order.
    """

    def __init__(self, device: str):
        self.device = device
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._server.bind(("127.0.0.1", 0))
        self._server.listen(1)
        self._server.settimeout(0.2)
        self.url = f"rfc2217://127.0.0.1:{self._server.getsockname()[1]}"
        self.connections = 0
        self.baudrates: list[int] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, name="rfc2217-server", daemon=True)

    def __enter__(self) -> "Rfc2217Server":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self._server.close()

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self._server.accept()
            except socket.timeout:
                continue
            self.connections += 1
            try:
                self._serve(client)
            finally:
                client.close()

    def _serve(self, client: socket.socket) -> None:
        client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        client.settimeout(0.2)
        port = _PtySerial(self.device, timeout=0.05)
        lock = threading.Lock()
        server = self

        class Connection:
            def write(self, data: bytes) -> None:
                with lock:
                    client.sendall(data)

        connection = Connection()
        manager = serial.rfc2217.PortManager(port, connection)
        alive = threading.Event()
        alive.set()

        def to_client() -> None:
            while alive.is_set() and not self._stop.is_set():
                try:
                    data = port.read(port.in_waiting or 1)
                except (OSError, serial.SerialException):
                    break
                if data:
                    try:
                        connection.write(b"".join(manager.escape(data)))
                    except OSError:
                        break

        reader = threading.Thread(target=to_client, name="rfc2217-reader", daemon=True)
        reader.start()
        try:
            while not self._stop.is_set():
                try:
                    data = client.recv(4096)
                except socket.timeout:
                    continue
                except OSError:
                    break
                if not data:
                    break
                before = port.baudrate
                port.write(b"".join(manager.filter(data)))
                if port.baudrate != before:
                    server.baudrates.append(port.baudrate)
        finally:
            alive.clear()
            reader.join(timeout=2)
            port.close()
