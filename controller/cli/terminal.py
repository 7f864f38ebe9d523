"""What the user sees and presses while an animation plays.

- :class:`RichDisplay` (stdout is a terminal): a progress bar with time / duration, loop, late ticks,
  speed and phase, redrawn by the runner's UI callback (never from a thread of its own, so it cannot
  disturb the control loop's timing).
- :class:`PlainDisplay` (stdout is a pipe or file): quiet lines — one when playback starts, one per
  completed loop.
- :class:`Keys` (stdin is a terminal): media-player keys read without blocking — space pauses/resumes,
  ``+``/``-`` multiply/divide the speed by 1.25, ``q`` stops smoothly as Ctrl-C does.
- :func:`stop_on_signals`: Ctrl-C and SIGTERM; the first asks for a smooth stop, the next one aborts.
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
from contextlib import contextmanager
from typing import IO, Iterator, Protocol

from servotween.controller.engine.runner import StopFlag
from servotween.controller.engine.stats import RunStats

SPEED_STEP = 1.25
SPEED_RANGE = (0.1, 10.0)
"""The keys never set a speed outside this range."""
KEY_HELP = "space: pause/resume   + / -: speed   q: stop"


class _Player(Protocol):
    phase: object          # an Enum whose value is the phase's name
    loop: int              # 1-based
    time_in_animation: float
    duration: float
    speed: float           # the speed now (0 while paused)
    target_speed: float    # the requested speed
    loop_end_times: tuple[float, ...]   # run time (s) at which each completed loop ended

    def toggle_pause(self) -> None: ...
    def set_speed(self, speed: float) -> None: ...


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


def handle_keys(keys: str, player: _Player, flag: StopFlag) -> None:
    """Apply pressed keys: space toggles pause, +/= and - change the speed, q (or Q) requests a stop."""
    lo, hi = SPEED_RANGE
    for key in keys:
        if key == " ":
            player.toggle_pause()
        elif key in "+=":
            player.set_speed(min(hi, player.target_speed * SPEED_STEP))
        elif key in "-_":
            player.set_speed(max(lo, player.target_speed / SPEED_STEP))
        elif key in "qQ":
            flag.request()


class Display(Protocol):
    def start(self) -> None: ...
    def update(self, stats: RunStats) -> None: ...
    def warn(self, message: str) -> None: ...
    def info(self, message: str) -> None: ...
    def finish(self) -> None: ...


def make_display(player: _Player, title: str, loops: int, file: IO[str] | None = None,
                 keys: bool = False) -> Display:
    """A :class:`RichDisplay` if ``file`` (default stdout) is a terminal, else a :class:`PlainDisplay`."""
    file = sys.stdout if file is None else file
    if file.isatty():
        return RichDisplay(player, title, loops, file, keys)
    return PlainDisplay(player, title, loops, file)


def _loops_text(player: _Player, loops: int) -> str:
    return f"loop {player.loop}/{loops}" if loops else f"loop {player.loop}/∞"


def _phase(player: _Player) -> str:
    return str(getattr(player.phase, "value", player.phase))


class RichDisplay:
    """A rich progress bar, redrawn only by :meth:`update` (no refresh thread)."""

    def __init__(self, player: _Player, title: str, loops: int, file: IO[str], keys: bool):
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn

        self._player = player
        self._loops = loops
        self._keys = keys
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
        self._task = self._progress.add_task(title, total=max(player.duration, 1e-9), **self._fields(None))

    def _fields(self, stats: RunStats | None) -> dict:
        p = self._player
        return {"clock": f"{p.time_in_animation:6.2f} / {p.duration:.2f} s",
                "loop": _loops_text(p, self._loops),
                "late": 0 if stats is None else stats.late_ticks,
                "speed": p.target_speed, "phase": _phase(p)}

    def start(self) -> None:
        self._progress.start()
        if self._keys:
            self._progress.console.print(f"[dim]{KEY_HELP}")
        self._progress.refresh()

    def update(self, stats: RunStats) -> None:
        self._progress.update(self._task, completed=self._player.time_in_animation, **self._fields(stats))
        self._progress.refresh()

    def warn(self, message: str) -> None:
        from rich.text import Text

        self._progress.console.print(Text(message, style="yellow"))

    def info(self, message: str) -> None:
        """A line for the user above the bar (a live edit applied)."""
        from rich.text import Text

        self._progress.console.print(Text(message))

    def finish(self) -> None:
        self._progress.refresh()
        self._progress.stop()


class PlainDisplay:
    """Plain lines for pipes and logs: a start line, then one line per completed loop."""

    def __init__(self, player: _Player, title: str, loops: int, file: IO[str]):
        self._player = player
        self._title = title
        self._loops = loops
        self._file = file
        self._loop = 1

    def start(self) -> None:
        p = self._player
        loops = f"{self._loops} loop(s)" if self._loops else "looping until stopped"
        print(f"playing {self._title}: {p.duration:.2f} s, {loops}, speed {p.target_speed:g}", file=self._file,
              flush=True)

    def update(self, stats: RunStats) -> None:
        ends = self._player.loop_end_times
        while len(ends) >= self._loop:                # several may pass between updates (--fast)
            print(f"loop {self._loop} done at {ends[self._loop - 1]:.2f} s", file=self._file, flush=True)
            self._loop += 1

    def warn(self, message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    def info(self, message: str) -> None:
        print(message, file=self._file, flush=True)

    def finish(self) -> None:
        self._file.flush()


@contextmanager
def stop_on_signals(flag: StopFlag, signals: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)
                    ) -> Iterator[None]:
    """While active, the first of ``signals`` requests a smooth stop and the next one aborts.

    The previous handlers are restored on exit. Outside the main thread (where Python cannot install
    handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        flag.escalate()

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
