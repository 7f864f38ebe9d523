"""A recorded run read back from its telemetry CSV (what ``play --telemetry`` writes), for ``preview``.

Columns: ``time,late_ms``, then per joint ``<joint>.cmd`` (the goal written), ``<joint>.meas`` (the position
read) and, in files that have it, ``<joint>.target`` (where the animation says the joint should be at that
tick), and optionally ``faults`` (text, not read here). Times are seconds since the start of the run,
positions in the robot config's units. Anything else is a :class:`UserError` naming file, line and column.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from servotween.controller.errors import UserError

SUFFIXES = ("cmd", "meas", "target")
"""Per-joint columns a telemetry file may have: ``<joint>.<suffix>``."""
TEXT_COLUMNS = ("faults",)
"""Columns that are not numbers (skipped)."""


@dataclass(frozen=True)
class Recording:
    """One run, column by column.

    Attributes:
        path: the file as the user named it.
        time: seconds since the start of the run, shape (m,), increasing.
        reference: joint -> where the run was told to be, shape (m,): the ``.target`` column when the file
            has it, else ``.cmd``.
        measured: joint -> the ``.meas`` column, shape (m,).
        reference_column: ``"target"`` or ``"cmd"``, which column ``reference`` is.
    """

    path: str
    time: np.ndarray
    reference: Mapping[str, np.ndarray]
    measured: Mapping[str, np.ndarray]
    reference_column: str


def read_recording(path: str | os.PathLike, joints: Sequence[str], robot_joints: Sequence[str]) -> Recording:
    """Read the columns of ``joints`` from a telemetry CSV.

    Args:
        joints: the joints to read (each needs ``.meas`` and ``.target`` or ``.cmd``).
        robot_joints: every joint of the robot the run was on; any other joint in the header is an error.

    Raises:
        UserError: unreadable file, a header that is not telemetry, a missing column, an unknown joint, a
            row that is not all numbers, times not increasing, or no rows.
    """
    name = os.fspath(path)
    rows = _rows(path, name)
    header = [h.strip() for h in rows[0]]
    text = [i for i, h in enumerate(header) if h in TEXT_COLUMNS]
    index = _header_index(rows[0], header, text, robot_joints, name)
    ref = "target" if all((j, "target") in index for j in joints) else "cmd"
    for j in joints:
        for suffix in (ref, "meas"):
            if (j, suffix) not in index:
                raise UserError(f"no column '{j}.{suffix}' for joint {j!r} of the animation; expected "
                                f"<joint>.cmd (or .target) and <joint>.meas for every animated joint", name, 1)
    data = _data(rows, header, text, name)
    reference = {j: data[:, index[(j, ref)]] for j in joints}
    measured = {j: data[:, index[(j, "meas")]] for j in joints}
    return Recording(name, data[:, 0], reference, measured, ref)


def _rows(path: str | os.PathLike, name: str) -> list[list[str]]:
    """The file's rows of fields, the header first (at least one field)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (UnicodeDecodeError, csv.Error):
        raise UserError("not a text file; expected a telemetry CSV", name) from None
    except OSError as e:
        raise UserError(f"cannot read telemetry: {e.strerror}", name) from None
    if not rows or not rows[0]:
        raise UserError("empty file; expected a telemetry CSV with the header time,late_ms,<joint>.cmd,"
                        "<joint>.meas,…", name, 1)
    return rows


def _header_index(fields: list[str], header: list[str], text: list[int], robot_joints: Sequence[str], name: str
                  ) -> dict[tuple[str, str], int]:
    """(joint, suffix) -> column of each per-joint column of the header (``fields`` as written, ``header``
    stripped; ``text``: the text columns, skipped)."""
    column = _columns(fields)
    if header[:2] != ["time", "late_ms"]:
        raise UserError(f"header starts with {','.join(header[:2])!r}; expected time,late_ms,<joint>.cmd,"
                        "<joint>.meas,…", name, 1, 1)
    known = set(robot_joints)
    index: dict[tuple[str, str], int] = {}
    for i, h in enumerate(header[2:], start=2):
        if i in text:
            continue
        joint, dot, suffix = h.rpartition(".")
        if not dot or suffix not in SUFFIXES:
            raise UserError(f"column {h!r}: expected <joint>.cmd, <joint>.meas, <joint>.target or faults", name,
                            1, column[i])
        if joint not in known:
            raise UserError(f"column {h!r}: unknown joint {joint!r}; the robot's joints are: "
                            f"{', '.join(robot_joints)}", name, 1, column[i])
        if (joint, suffix) in index:
            raise UserError(f"column {h!r} appears twice", name, 1, column[i])
        index[(joint, suffix)] = i
    return index


def _data(rows: list[list[str]], header: list[str], text: list[int], name: str) -> np.ndarray:
    """The rows after the header as numbers, shape (m, columns) (NaN in the text columns): every field a
    finite number, times increasing, at least one row."""
    data = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:]):
        line = r + 2
        if len(row) != len(header):
            raise UserError(f"{len(row)} fields; the header has {len(header)}", name, line)
        try:
            data[r] = [math.nan if i in text else float(x) for i, x in enumerate(row)]
            bad = not np.all(np.isfinite(np.delete(data[r], text)))
        except ValueError:
            bad = True
        if bad:                                     # find the field, for the message
            col = _columns(row)
            i = next(i for i, x in enumerate(row) if i not in text and not _finite(x))
            raise UserError(f"column {header[i]!r}: expected a number, got {row[i]!r}", name, line, col[i])
        if r and data[r, 0] <= data[r - 1, 0]:
            raise UserError(f"time {row[0]} does not increase (previous row: {data[r - 1, 0]:g})", name, line, 1)
    if not len(data):
        raise UserError("no rows after the header; expected one row per control tick", name, 1)
    return data


def _finite(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


def _columns(fields: Sequence[str]) -> list[int]:
    """1-based column where each field of a comma-separated line starts (telemetry fields are unquoted)."""
    out, at = [], 1
    for f in fields:
        out.append(at)
        at += len(f) + 1
    return out
