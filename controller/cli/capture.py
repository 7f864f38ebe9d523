"""``record``'s input: :class:`CaptureKeys` from a terminal's keys (Enter captures, q ends) and, when standard
input is not a terminal, :class:`CaptureLines` from its lines."""

from __future__ import annotations

import queue
import sys
import threading

from servotween.controller.session.teach import CAPTURE, QUIT

from .terminal import Keys


class CaptureKeys:
    """``record``'s input from a terminal in cbreak mode: Enter captures, q ends."""

    def __init__(self, keys: Keys):
        self._keys = keys

    def poll(self, t: float) -> list[str]:
        out = []
        for key in self._keys.poll():
            if key in "\r\n":
                out.append(CAPTURE)
            elif key in "qQ":
                out.append(QUIT)
        return out


class CaptureLines:
    """``record``'s input from lines (standard input that is not a terminal): an empty line (or any other)
    captures, ``q`` or the end of input ends; read in a thread."""

    def __init__(self, stream=None):
        self._q: queue.Queue[str] = queue.Queue()
        stream = sys.stdin if stream is None else stream
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream) -> None:
        for line in stream:
            self._q.put(QUIT if line.strip().lower() == "q" else CAPTURE)
        self._q.put(QUIT)

    def poll(self, t: float) -> list[str]:
        out = []
        while True:
            try:
                out.append(self._q.get_nowait())
            except queue.Empty:
                return out
