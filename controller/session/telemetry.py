"""What a run did, tick by tick, kept in memory as arrays (and written as CSV when asked).

:class:`TelemetryLog` receives the runner's rows (SI) and keeps them in preallocated blocks of a numpy array, in
the robot config's units, so that a run's result carries its telemetry as columns: ``time`` (s since the run
started), ``late_ms``, and per joint ``<joint>.target``, ``<joint>.cmd``, ``<joint>.meas`` (the CSV's names and
meanings, see :mod:`~servotween.controller.engine.telemetry`), and ``faults`` (one string per row). A run that
outlasts :data:`MAX_ROWS` rows keeps its latest ones (the log says how many were dropped). :class:`Tee` feeds
the log and a CSV writer from the same rows.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.runner import TelemetrySink
from servotween.controller.terms import Units, unit_factors

BLOCK = 4096
"""Rows per preallocated block."""
MAX_ROWS = 360_000
"""Rows kept in memory at most (an hour at 100 Hz): a longer run keeps its latest rows."""


class TelemetryLog:
    """Per-tick rows in memory, in config units.

    Args:
        joints: the driven joints, in command order.
        units: the config's units.
        max_rows: at most this many rows are kept (the latest).
    """

    def __init__(self, joints: Sequence[JointSpec], units: Units, max_rows: int = MAX_ROWS):
        self.names = tuple(j.name for j in joints)
        scale, _ = unit_factors([j.kind for j in joints], units)
        n = len(self.names)
        self._scale = np.concatenate([[1.0, 1e3], np.repeat(scale, 3)])
        self._width = 2 + 3 * n
        self._blocks: list[np.ndarray] = []
        self._faults: list[list[str]] = []
        self._row = BLOCK                          # the next row in the last block (full: start one)
        self._max_blocks = max(1, -(-max_rows // BLOCK))
        self.dropped = 0
        """Rows dropped from the start of a run longer than ``max_rows``."""

    def write(self, time: float, lateness: float, target: np.ndarray, cmd: np.ndarray, meas: np.ndarray,
              faults: str = "") -> None:
        """One tick's row: time since start (s), lateness (s), target, command and measurement (n,) SI."""
        if self._row == BLOCK:
            if len(self._blocks) == self._max_blocks:
                self._blocks.pop(0)
                self._faults.pop(0)
                self.dropped += BLOCK
            self._blocks.append(np.empty((BLOCK, self._width)))
            self._faults.append([])
            self._row = 0
        row = self._blocks[-1][self._row]
        row[0] = time
        row[1] = lateness
        row[2::3] = target
        row[3::3] = cmd
        row[4::3] = meas
        self._faults[-1].append(faults)
        self._row += 1

    def latest(self) -> np.ndarray | None:
        """The last row's measured positions, shape (n,), SI (a copy), or None before the first row."""
        if not self._blocks or self._row == 0:
            return None
        return self._blocks[-1][self._row - 1][4::3].copy()

    def close(self) -> None:
        """Nothing to release (the runner closes every sink)."""

    @property
    def rows(self) -> int:
        """Rows kept."""
        return max(0, (len(self._blocks) - 1) * BLOCK + self._row) if self._blocks else 0

    def columns(self) -> dict[str, np.ndarray]:
        """The rows kept as columns: name -> array of shape (rows,), config units (``faults``: strings)."""
        if not self._blocks:
            data = np.empty((0, self._width))
        else:
            data = np.concatenate(self._blocks[:-1] + [self._blocks[-1][: self._row]]) * self._scale
        out = {"time": data[:, 0], "late_ms": data[:, 1]}
        for i, name in enumerate(self.names):
            for k, part in enumerate(("target", "cmd", "meas")):
                out[f"{name}.{part}"] = data[:, 2 + 3 * i + k]
        out["faults"] = np.array([f for block in self._faults for f in block], dtype=object)
        return out


class Tee:
    """One telemetry sink feeding several (the in-memory log and a CSV writer)."""

    def __init__(self, *sinks: TelemetrySink):
        self.sinks = sinks

    def write(self, time: float, lateness: float, target: np.ndarray, cmd: np.ndarray, meas: np.ndarray,
              faults: str = "") -> None:
        for s in self.sinks:
            s.write(time, lateness, target, cmd, meas, faults)

    def close(self) -> None:
        errors = []
        for s in self.sinks:
            try:
                s.close()
            except Exception as e:    # noqa: BLE001 - every sink is closed; the first failure is raised
                errors.append(e)
        if errors:
            raise errors[0]
