"""Watching documents for edits while playing: each new version is loaded and validated off the control loop.

:class:`DocumentWatch` runs watchfiles in a thread of its own, watching the directories of the files (an editor
that saves by writing a new file and renaming it over the old one is seen as well). When a file's content has
changed it is read, parsed and validated by the loader given for it (in that thread), and the result, a
:class:`Version` or a :class:`Rejected`, is put on a queue that :meth:`DocumentWatch.poll` drains, never
blocking (the playback's UI callback calls it).

The loaders' work is Python that holds the interpreter lock; another thread that wants it back (the control
loop, after each sleep and each read from the bus) waits until the interpreter switches threads (every 5 ms
by default; this module changes no process-wide setting).

Half-written files: an editor may save in two steps (truncate, then write). Events are grouped for
:data:`DEBOUNCE_MS`; a version that fails to load is read again after :data:`SETTLE_S`, and only reported when
the file has not changed in between. Each content is loaded once: the same bytes never give a second report,
so an error is printed once however many events the file gets, and the next save that loads is applied.
"""

from __future__ import annotations

import hashlib
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from servotween.controller.errors import UserError

DEBOUNCE_MS = 150
"""Events closer than this (ms) are one change."""
SETTLE_S = 0.25
"""A version that does not load is read again after this long (s) before it is reported."""
STOP_POLL_MS = 100
"""How often (ms) the watching thread looks whether it should stop."""


@dataclass(frozen=True)
class Version:
    """A new version of a watched file that loaded and passed validation.

    Attributes:
        key: the name the file was registered under (e.g. ``"config"``, ``"animation"``).
        path: the file, as the caller named it.
        value: what its loader returned.
    """

    key: str
    path: Path
    value: Any


@dataclass(frozen=True)
class Rejected:
    """A new version of a watched file that did not load: ``error`` says where and why (one line)."""

    key: str
    path: Path
    error: UserError


Loader = Callable[[Path], Any]
"""Reads a file and validates it; raises :class:`UserError` when it is not a valid version."""


def _digest(path: Path) -> bytes | None:
    try:
        return hashlib.sha256(path.read_bytes()).digest()
    except OSError:
        return None


class DocumentWatch:
    """Watches files and loads their new versions in a background thread (a context manager).

    Args:
        loaders: key -> (file, loader). The current content of each file counts as seen (it is the version
            the caller already has).
        force_polling: passed to watchfiles (None: its default, from ``WATCHFILES_FORCE_POLLING``).
    """

    def __init__(self, loaders: Mapping[str, tuple[str | Path, Loader]], force_polling: bool | None = None):
        self._files = {key: (Path(path), loader) for key, (path, loader) in loaders.items()}
        self._seen = {key: _digest(path) for key, (path, _) in self._files.items()}
        self._queue: queue.Queue[Version | Rejected] = queue.Queue()
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self._force_polling = force_polling
        self.failure: BaseException | None = None
        """What ended the watching thread early, if anything did (an unwatchable directory)."""

    def __enter__(self) -> "DocumentWatch":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self) -> None:
        """Start the watching thread (returns once watchfiles is set up or has failed)."""
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="servotween-watch", daemon=True)
        self._thread.start()
        self._ready.wait(2.0)

    def stop(self) -> None:
        """Stop watching; waits for the thread (at most about :data:`STOP_POLL_MS`)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None

    def poll(self) -> list[Version | Rejected]:
        """Every result since the last call, oldest first; never blocks."""
        out: list[Version | Rejected] = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def check(self, key: str) -> None:
        """Look at file ``key`` now, as an event would (for a caller that knows it changed)."""
        self._consider(key)

    # -- the thread ------------------------------------------------------------------------------------
    def _run(self) -> None:
        import watchfiles

        wanted = {str(path.resolve()): key for key, (path, _) in self._files.items()}
        dirs = sorted({str(path.resolve().parent) for path, _ in self._files.values()})
        try:
            changes = watchfiles.watch(*dirs, watch_filter=lambda change, p: p in wanted, debounce=DEBOUNCE_MS,
                                       step=50, stop_event=self._stop, rust_timeout=STOP_POLL_MS,
                                       yield_on_timeout=True, raise_interrupt=False, recursive=False,
                                       force_polling=self._force_polling)
            first = True
            for batch in changes:
                if first:
                    first = False
                    self._ready.set()
                for key in sorted({wanted[p] for _, p in batch if p in wanted}):
                    self._consider(key)
        except Exception as e:     # noqa: BLE001 - reported to the caller, never raised in a thread
            self.failure = e
        finally:
            self._ready.set()

    def _consider(self, key: str) -> None:
        """Load file ``key`` if its content is new; on failure read it again once it has settled."""
        path, loader = self._files[key]
        while not self._stop.is_set():
            digest = _digest(path)
            if digest is None or digest == self._seen[key]:
                return                         # gone for a moment (a rename under way), or nothing new
            try:
                try:
                    value = loader(path)
                except OSError as e:
                    raise UserError(f"cannot read: {e.strerror or e}", str(path)) from None
            except UserError as e:
                time.sleep(SETTLE_S)           # perhaps half written: look again once it has settled
                if _digest(path) != digest:
                    continue
                self._seen[key] = digest
                self._queue.put(Rejected(key, path, e))
                return
            if _digest(path) != digest:        # changed while loading: load the newer one
                continue
            self._seen[key] = digest
            self._queue.put(Version(key, path, value))
            return
