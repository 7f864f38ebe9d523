"""Opening files servotween writes: never overwrite what a user has without being told to."""

from __future__ import annotations

import os
from typing import TextIO

from .errors import UserError


def open_output(path: str, force: bool = False) -> TextIO:
    """Open ``path`` for writing text; an existing file is an error unless ``force``.

    Raises:
        UserError: the file exists (and not ``force``), or its folder does not.
    """
    mode = "w" if force else "x"
    try:
        return open(path, mode, newline="", encoding="utf-8")
    except FileExistsError:
        raise UserError("file exists; pass --force to overwrite it", file=path) from None
    except FileNotFoundError:
        raise UserError(f"no such folder: {os.path.dirname(path) or '.'}", file=path) from None
    except (IsADirectoryError, PermissionError) as e:
        raise UserError(f"cannot write: {e.strerror}", file=path) from None
