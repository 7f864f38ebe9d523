"""What the user sees and presses while an animation plays.

- :class:`RichDisplay` (stdout is a terminal): a progress bar with time / duration, loop, late ticks,
  speed and phase, redrawn by the runner's UI callback (never from a thread of its own, so it cannot
  disturb the control loop's timing).
- :class:`PlainDisplay` (stdout is a pipe or file): quiet lines — one when playback starts, one per
  completed loop.
- :class:`Keys` (stdin is a terminal): media-player keys read without blocking — space pauses/resumes,
  ``+``/``-`` multiply/divide the speed by 1.25, ``q`` stops smoothly as Ctrl-C does (``record``'s capture
  keys are :mod:`.capture`'s).
- :func:`stop_on_signals`: Ctrl-C and SIGTERM; the first asks for a smooth stop, the next one aborts.
  :func:`interrupted_by_signals` (the studio): SIGINT (also inherited ignored) and SIGTERM raise
  KeyboardInterrupt, so the server's own cleanup runs.
- :func:`frozen_heap`: ``play`` and ``identify`` run their loop with what was allocated before it
  (the motion, the models, the modules) moved out of the garbage collector's generations, so a collection
  during the loop only walks what the loop itself allocates (``gc.freeze``; undone when the loop ends).
- :func:`collector_paused`: the commands read their animation with the garbage collector paused (a long
  file's many new objects, none in a cycle, are not walked over and over while it is read).

These are the process-wide settings the command line makes while a robot moves; library code makes none.
"""

from __future__ import annotations

import gc
import os
import select
import signal
import sys
import threading
import time
from contextlib import contextmanager
from typing import IO, Any, Callable, Iterator, Protocol

from servotween.controller.engine.runner import StopFlag
from servotween.controller.session.playback import PlaybackStatus

SPEED_STEP = 1.25
SPEED_RANGE = (0.1, 10.0)
"""The keys never set a speed outside this range."""
KEY_HELP = "space: pause/resume   + / -: speed   q: stop"


class _Controls(Protocol):
    """What the keys control: a playback under way (:class:`~servotween.controller.session.playback.Playback`)."""

    @property
    def target_speed(self) -> float: ...

    def toggle_pause(self) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    def stop(self) -> None: ...


class Keys:
    """Non-blocking single-key input from a terminal in cbreak mode (a context manager).

    While active, stdin is in cbreak mode (keys arrive unbuffered and unechoed; Ctrl-C still raises
    SIGINT). The terminal's settings are restored on exit, also after an exception. When stdin is not a
    terminal, :meth:`poll` always returns ``""``.
    """

    def __init__(self, stream: IO[str] | None = None):
        self._stream = sys.stdin if stream is None else stream
        self._fd: int | None = None
        self._saved: list | None = None

    @property
    def active(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> "Keys":
        try:
            fd = self._stream.fileno()
        except (AttributeError, OSError, ValueError):
            return self
        if not os.isatty(fd):
            return self
        import termios
        import tty

        self._saved = termios.tcgetattr(fd)
        tty.setcbreak(fd, termios.TCSANOW)
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None and self._saved is not None:
            import termios

            termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
            self._fd = None

    def poll(self) -> str:
        """Every key pressed since the last call ("" if none); never blocks."""
        if self._fd is None:
            return ""
        chars = []
        while select.select([self._fd], [], [], 0)[0]:
            data = os.read(self._fd, 64)
            if not data:
                break
            chars.append(data.decode(errors="ignore"))
        return "".join(chars)


def handle_keys(keys: str, playback: _Controls) -> None:
    """Apply pressed keys: space toggles pause, +/= and - change the speed, q (or Q) stops smoothly."""
    lo, hi = SPEED_RANGE
    for key in keys:
        if key == " ":
            playback.toggle_pause()
        elif key in "+=":
            playback.set_speed(min(hi, playback.target_speed * SPEED_STEP))
        elif key in "-_":
            playback.set_speed(max(lo, playback.target_speed / SPEED_STEP))
        elif key in "qQ":
            playback.stop()


class Display(Protocol):
    def start(self, status: PlaybackStatus) -> None: ...
    def update(self, status: PlaybackStatus) -> None: ...
    def warn(self, message: str) -> None: ...
    def info(self, message: str) -> None: ...
    def finish(self) -> None: ...


REDRAW_S = 0.1
"""The progress bar is redrawn at most this often (s): updates come every few ticks."""


class DisplayLines:
    """A session's lines for people (its :class:`~servotween.controller.session.messages.Messages`): above the
    display while one runs (``display`` set), else on standard error."""

    def __init__(self) -> None:
        self.display: Display | None = None

    def info(self, line: str) -> None:
        if self.display is not None:
            self.display.info(line)
        else:
            print(line, file=sys.stderr)

    def warn(self, line: str) -> None:
        if self.display is not None:
            self.display.warn(line)
        else:
            print(line, file=sys.stderr)


def make_display(title: str, loops: int, file: IO[str] | None = None, keys: bool = False) -> Display:
    """A :class:`RichDisplay` if ``file`` (default stdout) is a terminal, else a :class:`PlainDisplay`."""
    file = sys.stdout if file is None else file
    if file.isatty():
        return RichDisplay(title, loops, file, keys)
    return PlainDisplay(title, loops, file)


def _loops_text(status: PlaybackStatus, loops: int) -> str:
    return f"loop {status.loop}/{loops}" if loops else f"loop {status.loop}/∞"


class RichDisplay:
    """A rich progress bar, redrawn only by :meth:`update` (no refresh thread), at most every :data:`REDRAW_S`."""

    def __init__(self, title: str, loops: int, file: IO[str], keys: bool):
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn

        self._title = title
        self._loops = loops
        self._keys = keys
        self._next = 0.0
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.fields[clock]}"),
            TextColumn("{task.fields[loop]}"),
            TextColumn("late {task.fields[late]}"),
            TextColumn("×{task.fields[speed]:.2f}"),
            TextColumn("[cyan]{task.fields[phase]}"),
            console=Console(file=file), auto_refresh=False, transient=False,
            redirect_stdout=True, redirect_stderr=True,
        )
        self._task: Any = None

    def _fields(self, status: PlaybackStatus) -> dict:
        return {"clock": f"{status.time_in_animation:6.2f} / {status.duration:.2f} s",
                "loop": _loops_text(status, self._loops), "late": status.late_ticks,
                "speed": status.target_speed, "phase": status.phase}

    def start(self, status: PlaybackStatus) -> None:
        self._task = self._progress.add_task(self._title, total=max(status.duration, 1e-9), **self._fields(status))
        self._progress.start()
        if self._keys:
            self._progress.console.print(f"[dim]{KEY_HELP}")
        self._progress.refresh()

    def update(self, status: PlaybackStatus) -> None:
        now = time.monotonic()
        if now < self._next and not status.done:
            return
        self._next = now + REDRAW_S
        self._progress.update(self._task, completed=status.time_in_animation, **self._fields(status))
        self._progress.refresh()

    def warn(self, message: str) -> None:
        from rich.text import Text

        self._progress.console.print(Text(message, style="yellow"))

    def info(self, message: str) -> None:
        """A line for the user above the bar (a live edit applied)."""
        from rich.text import Text

        self._progress.console.print(Text(message))

    def finish(self) -> None:
        if self._task is not None:
            self._progress.refresh()
        self._progress.stop()


class PlainDisplay:
    """Plain lines for pipes and logs: a start line, then one line per completed loop."""

    def __init__(self, title: str, loops: int, file: IO[str]):
        self._title = title
        self._loops = loops
        self._file = file
        self._loop = 1

    def start(self, status: PlaybackStatus) -> None:
        loops = f"{self._loops} loop(s)" if self._loops else "looping until stopped"
        print(f"playing {self._title}: {status.duration:.2f} s, {loops}, speed {status.target_speed:g}",
              file=self._file, flush=True)

    def update(self, status: PlaybackStatus) -> None:
        ends = status.loop_end_times
        while len(ends) >= self._loop:                # several may pass between updates (--fast)
            print(f"loop {self._loop} done at {ends[self._loop - 1]:.2f} s", file=self._file, flush=True)
            self._loop += 1

    def warn(self, message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    def info(self, message: str) -> None:
        print(message, file=self._file, flush=True)

    def finish(self) -> None:
        self._file.flush()


_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def stop_on_signals(flag: StopFlag, signals: tuple[signal.Signals, ...] = _SIGNALS) -> Iterator[None]:
    """While active, the first of ``signals`` requests a smooth stop and the next one aborts.

    The previous handlers are restored on exit. Outside the main thread (where Python cannot install
    handlers) this does nothing.
    """
    with _handling(signals, lambda signum, frame: flag.escalate()):
        yield


@contextmanager
def interrupted_by_signals(signals: tuple[signal.Signals, ...] = _SIGNALS) -> Iterator[None]:
    """While active, each of ``signals`` raises KeyboardInterrupt in the main thread, as Ctrl-C does: also a
    SIGINT the process inherited ignored (a program started in a script's background does, and Python leaves it
    so) and a SIGTERM, which would otherwise end the process without its cleanup. Restored on exit."""
    with _handling(signals, signal.default_int_handler):
        yield


@contextmanager
def _handling(signals: tuple[signal.Signals, ...], handler: Callable[[int, Any], Any]) -> Iterator[None]:
    """``handler`` for each of ``signals`` while active, the previous ones restored after; nothing outside the
    main thread (where Python cannot install handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextmanager
def frozen_heap() -> Iterator[None]:
    """Freeze the objects alive now out of the garbage collector's reach until the block ends."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


@contextmanager
def collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while the block runs (a command reading its files).

    Reading a 100,000-key recorded file makes millions of objects, none in a cycle; with the collector on,
    its passes over them as they pile up took longer than the reading itself (``bake`` of the file of
    ``bench/bench_load.py``: YAML 16.3 s instead of 6.3 s, JSON 1.44 s instead of 1.05 s). At the end what
    the block made is moved to the oldest generation (``gc.freeze()`` then ``gc.unfreeze()``: no walk), so
    the next young collections do not walk it either; not while objects are frozen (:func:`frozen_heap`),
    whose freeze that would undo.
    """
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        if gc.get_freeze_count() == 0:
            gc.freeze()
            gc.unfreeze()
        gc.enable()
