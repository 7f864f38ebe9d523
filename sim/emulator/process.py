"""Run an emulator in its own process (benchmarks: its cost is then not the host's)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from typing import Sequence

from .spec import ServoSpec


class EmulatorProcess:
    """A running ``python -m servotween.sim.emulator``; :attr:`port` and :attr:`tcp_port` once ready."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.port: str | None = None
        self.tcp_port: int | None = None
        assert proc.stdout is not None
        for line in proc.stdout:
            word, _, value = line.strip().partition(" ")
            if word == "pty":
                self.port = value
            elif word == "tcp":
                self.tcp_port = int(value)
            elif word == "ready":
                return
        err = proc.stderr.read() if proc.stderr else ""
        raise RuntimeError(f"the emulator process exited before it was ready: {err.strip()}")

    @property
    def url(self) -> str | None:
        """``socket://127.0.0.1:PORT`` when serving TCP."""
        return f"socket://127.0.0.1:{self.tcp_port}" if self.tcp_port is not None else None

    def timing(self, timeout: float = 5.0) -> dict[str, float]:
        """The emulator's reply timing since the last call (or its start): :meth:`Emulator.timing` of the
        process, asked for by SIGUSR1.

        Raises:
            RuntimeError: the process did not answer within ``timeout`` seconds.
        """
        import select

        from .__main__ import parse_timing

        assert self.proc.stdout is not None
        self.proc.send_signal(signal.SIGUSR1)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ready, _, _ = select.select([self.proc.stdout], [], [], max(0.0, end - time.monotonic()))
            if not ready:
                break
            line = self.proc.stdout.readline()
            if not line:
                break
            if line.startswith("timing "):
                return parse_timing(line)
        raise RuntimeError("the emulator process did not report its timing")

    def stop(self, timeout: float = 5.0) -> int:
        """SIGTERM and wait; returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def __enter__(self) -> "EmulatorProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def spawn(servos: Sequence[ServoSpec], *args: str, model: str = "builtin") -> EmulatorProcess:
    """Start an emulator process for ``servos``; extra ``args`` are its options (``"--wire-time"``,
    ``"--tcp", "0"``, ``"--drop", "0.1"``, …). Returns once it prints ``ready``."""
    cmd = [sys.executable, "-m", "servotween.sim.emulator", "--model", model]
    for s in servos:
        cmd += ["--servo", s.format()]
    cmd += list(args)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    return EmulatorProcess(proc)
