"""Where a session's lines for people go: one line each, already worded (``servotween: warning: …``).

The library prints nothing on its own: a :class:`Messages` says where ``info`` lines (what was done: a live
edit applied, a bus budget) and ``warn`` lines (what needs attention: a limit reached, a fault, a note) go.
The default writes both to standard error, as the command line does; a script may collect them instead.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Callable


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


@dataclass(frozen=True)
class Messages:
    """Two sinks of one-line messages.

    Attributes:
        info: what was done (a live edit applied, where a file was written).
        warn: what needs attention (a limit the safety filter enforces, a fault, a note).
    """

    info: Callable[[str], None] = _stderr
    warn: Callable[[str], None] = _stderr
