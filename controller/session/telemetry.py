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
        self._scale, _ = unit_factors([j.kind for j in joints], units)
        self._n = len(self.names)
        # Per block: time, lateness (BLOCK,) and target, command, measurement (BLOCK, n): a row is five
        # writes of whole rows (no strided ones).
        self._blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._faults: list[list[str]] = []
        self._row = BLOCK                          # the next row in the last block (full: start one)
        self._max_blocks = max(1, -(-max_rows // BLOCK))
        self.dropped = 0
        """Rows dropped from the start of a run longer than ``max_rows``."""

    def write(self, time: float, lateness: float, target: np.ndarray, cmd: np.ndarray, meas: np.ndarray,
              faults: str = "") -> None:
        """One tick's row: time since start (s), lateness (s), target, command and measurement (n,) SI."""
        r = self._row
        if r == BLOCK:
            if len(self._blocks) == self._max_blocks:
                self._blocks.pop(0)
                self._faults.pop(0)
                self.dropped += BLOCK
            n = self._n
            self._blocks.append((np.empty(BLOCK), np.empty(BLOCK), np.empty((BLOCK, n)), np.empty((BLOCK, n)),
                                 np.empty((BLOCK, n))))
            self._faults.append([])
            r = 0
        times, late, targets, cmds, meass = self._blocks[-1]
        times[r] = time
        late[r] = lateness
        targets[r] = target
        cmds[r] = cmd
        meass[r] = meas
        self._faults[-1].append(faults)
        self._row = r + 1

    def latest(self) -> np.ndarray | None:
        """The last row's measured positions, shape (n,), SI (a copy), or None before the first row."""
        if not self._blocks or self._row == 0:
            return None
        return self._blocks[-1][4][self._row - 1].copy()

    def close(self) -> None:
        """Nothing to release (the runner closes every sink)."""

    @property
    def rows(self) -> int:
        """Rows kept."""
        return max(0, (len(self._blocks) - 1) * BLOCK + self._row) if self._blocks else 0

    def columns(self) -> dict[str, np.ndarray]:
        """The rows kept as columns: name -> array of shape (rows,), config units (``faults``: strings)."""
        kept = [tuple(a[:self._row] for a in b) if k == len(self._blocks) - 1 else b
                for k, b in enumerate(self._blocks)]
        n = self._n
        times, late, targets, cmds, meass = ([np.concatenate([b[i] for b in kept]) for i in range(5)] if kept else
                                             [np.empty(0), np.empty(0)] + [np.empty((0, n))] * 3)
        out = {"time": times, "late_ms": late * 1e3}
        scaled = [part * self._scale for part in (targets, cmds, meass)]
        for i, name in enumerate(self.names):
            for part, values in zip(("target", "cmd", "meas"), scaled):
                out[f"{name}.{part}"] = values[:, i]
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
