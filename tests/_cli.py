"""Test helpers for the command line: run ``servotween`` in this process and read what it printed."""

from __future__ import annotations

from servotween.controller.cli.main import main


def run(capsys, *argv) -> tuple[int, str, str]:
    """``servotween ARGV…`` (each argument str()-ed): its exit code, standard output and standard error."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str, *fragments: str) -> str:
    """The one line of an error output (no traceback), which holds every one of ``fragments``."""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]
