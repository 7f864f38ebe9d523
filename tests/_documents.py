"""Test helpers for user documents: write a file, and expect a one-line UserError at a line."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import pytest

from servotween.controller.errors import UserError


def write(tmp_path: Path, text: str, name: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def fails_to_load(load: Callable, path: Path, line: int, *fragments: str) -> UserError:
    """``load(path)`` raises a one-line UserError at ``line`` whose message has every fragment."""
    with pytest.raises(UserError) as info:
        load(path)
    e = info.value
    assert "\n" not in str(e) and str(e).startswith(f"{path}:{line}:"), str(e)
    assert e.file == str(path) and e.line == line
    for fragment in fragments:
        assert fragment in e.message, e.message
    return e
