"""Errors a user can act on, and the exit codes of SPEC.md."""

from __future__ import annotations

EXIT_OK = 0
EXIT_VIOLATIONS = 1
EXIT_BAD_INPUT = 2
EXIT_HARDWARE = 3
EXIT_INTERRUPTED = 130


class UserError(Exception):
    """Bad input in a file the user wrote, or in the command line (exit code 2).

    Rendered as one line: ``FILE:LINE:COLUMN: MESSAGE`` (line and column 1-based, omitted when unknown).

    Attributes:
        message: what was wrong and what was expected.
        file: the file's path as the user gave it, or None for command-line arguments.
        line, column: 1-based position in the file, or None.
    """

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 column: int | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.column = column

    def __str__(self) -> str:
        where = [str(p) for p in (self.file, self.line, self.column) if p is not None]
        return f"{':'.join(where)}: {self.message}" if where else self.message
